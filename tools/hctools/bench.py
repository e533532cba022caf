"""tools/bench: the performance figures (make bench), each against a reference measured in
the same invocation, as a table and out/bench/bench.json (docs/performance.md).

sections (--only picks some; --quick is make bench QUICK=1: shorter runs, one repeat)
  harmonic  the relaxation kernel and multigrid rows of tools/hctools/bench_harmonic.py (when
            that module exists): its run(quick, out_dir) returns rows in this format
  tick      instructions per loop_step (valgrind callgrind on build/bin/tickbench, the
            firmware's own hal_main.c replaying the ARM_STATE of lockstep runs): waypoints
            (free_space), path + compliance (wall), field following + admittance + lookup
            (unmodelled), and per cell visit of the relaxation budget; Cortex-M3 flash and RAM
            (tools/firmware-size)
  lockstep  real-time factor of lockstep runs (free_space, wall, wall_wrist) and a trivial
            zero-torque responder in place of the firmware (the sim + bus + recorder floor);
            the wall clock split by CPU time per process (sim, firmware: GNU time; recorder:
            buslog's own count) and, with perf, the sim's physics (libode) share
  bus       ARM_STATE -> ARM_COMMAND round trip through a lockstep firmware (build/bin/busping
            lcm) beside a plain UDP ping-pong (busping udp), >= 10,000 round trips each
  m3        instructions per tick on the Cortex-M3 board in QEMU (target=m3, lockstep, the
            tickcount plugin; docs/m3_target.md): waypoints, path + compliance, field (worst
            tick and where), per cell visit of the relaxation (the slope of a tick's
            instructions over its visits), each beside the x86 callgrind figure of the tick
            section when it ran
  realtime  free_space on the real-time clock: deadline misses and tick-start jitter from the
            firmware's exit line, plain and with HC_RT=fifo,mlock,cpu=1; a bare 1 kHz
            clock_nanosleep loop (busping sleep) as the reference

Every row: name, value, unit, reference (the same-run reference figure, or a text), ratio
(value / reference where both are numbers), target (text), met (bool). Rows that only report
(a split, a max) have target 'report' and met true. bench.json also records the load average,
the CPU count and the time each section took.
"""
import argparse
import importlib
import json
import os
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import time

from . import ROOT

PY = sys.executable
RUN = os.path.join(ROOT, 'tools', 'run')
RESPONDER = os.path.join(ROOT, 'tools', 'hctools', 'responder.py')
BIN = os.path.join(ROOT, 'build', 'bin')
OUT = os.path.join(ROOT, 'out', 'bench')
SECTIONS = ('harmonic', 'lockstep', 'tick', 'm3', 'bus', 'realtime')
TICK_TARGET = 3000          # instructions per control tick (issue 10 item 5)
FLASH_TARGET = 32768        # bytes
RTF_TARGET = 20.0
RTT_MEDIAN_TARGET_US, RTT_P99_TARGET_US = 30.0, 200.0
MISS_TARGET_PCT = 0.1
RT_ENV = 'fifo,mlock,cpu=1'


class BenchError(Exception):
    pass


def row(name, value, unit, reference, target, met, ratio=None):
    if ratio is None and isinstance(value, (int, float)) and isinstance(reference, (int, float)) \
            and reference:
        ratio = value / reference
    return {'name': name, 'value': value, 'unit': unit, 'reference': reference,
            'ratio': None if ratio is None else float(ratio), 'target': target, 'met': bool(met)}


def load():
    try:
        return list(os.getloadavg())
    except OSError:
        return None


def say(msg):
    print(f'bench: {msg}', flush=True)


# ---- runs through tools/run ------------------------------------------------------------------

def one_run(name, scenario, clock, duration, env_extra=None, sets=(), allow_fail=False):
    out = os.path.join(OUT, 'runs', name)
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, **(env_extra or {}))
    argv = [PY, RUN, scenario, f'clock={clock}', f'duration={duration}', 'expect=NO_SAFE_STOP',
            *sets, '--out', out, '-q', '--no-plot']
    p = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    try:
        with open(os.path.join(out, 'summary.json')) as fh:
            s = json.load(fh)
    except (OSError, ValueError):
        raise BenchError(f'run {name} ({scenario}) wrote no summary (exit {p.returncode}):\n'
                         f'{p.stdout[-1500:]}{p.stderr[-1500:]}')
    if (p.returncode != 0 or not s.get('ok')) and not allow_fail:
        raise BenchError(f'run {name} ({scenario}) failed (exit {p.returncode}): '
                         f'{s.get("failures")}\n{p.stdout[-1500:]}')
    s['_outdir'] = out
    return s


_RUNS = {}


def cached_run(name, scenario, clock, duration, env_extra=None):
    """one_run, or an earlier successful run of this invocation with the same scenario, clock
    and duration (its log serves the callgrind replay)."""
    key = (scenario, clock, float(duration))
    if key not in _RUNS:
        _RUNS[key] = one_run(name, scenario, clock, duration, env_extra)
    return _RUNS[key]


def firmware_argv(outdir):
    """The firmware's command line of a run (first line of firmware.log), program first."""
    with open(os.path.join(outdir, 'firmware.log')) as fh:
        first = fh.readline()
    if not first.startswith('$ '):
        raise BenchError(f'{outdir}/firmware.log: no command line on its first line')
    argv = shlex.split(first[2:])
    while argv and os.path.basename(argv[0]) != 'firmware':
        argv.pop(0)                  # a wrapper (GNU time) in front
    if not argv:
        raise BenchError(f'{outdir}/firmware.log: the command line names no firmware')
    return argv


def with_arg(argv, flag, value):
    """argv with flag's value replaced (or flag value appended)."""
    out, k = list(argv), 0
    while k < len(out):
        if out[k] == flag and k + 1 < len(out):
            out[k + 1] = value
            return out
        k += 1
    return out + [flag, value]


def without_url(argv):
    out, skip = [], False
    for a in argv[1:]:
        if skip:
            skip = False
        elif a == '--lcm-url':
            skip = True
        elif not a.startswith('--lcm-url='):
            out.append(a)
    return out


TIME_FMT = 'HCBENCH_CPU %U %S %e'
TIME_RE = re.compile(r'HCBENCH_CPU ([0-9.]+) ([0-9.]+) ([0-9.]+)')


def cpu_of(logfile):
    """(user + system) CPU seconds GNU time reported in a process log, or None."""
    try:
        with open(logfile) as fh:
            m = TIME_RE.findall(fh.read())
    except OSError:
        return None
    return float(m[-1][0]) + float(m[-1][1]) if m else None


def recorder_cpu(outdir):
    try:
        with open(os.path.join(outdir, 'logger.log')) as fh:
            m = re.findall(r'cpu ([0-9.]+) s', fh.read())
    except OSError:
        return None
    return float(m[-1]) if m else None


def timed_env(extra=None):
    t = shutil.which('time') and '/usr/bin/time'
    if not t or not os.path.exists(t):
        return dict(extra or {})
    env = {'HC_SIM_BIN': f'{t} -f "{TIME_FMT}" {os.path.join(BIN, "sim")}'}
    fw = (extra or {}).get('HC_FIRMWARE_BIN') or os.path.join(BIN, 'firmware')
    env['HC_FIRMWARE_BIN'] = f'{t} -f "{TIME_FMT}" {fw}'
    return env


def perf_physics_share(duration):
    """Fraction of the sim's CPU samples in ODE (libode) and in the sim's own code + libm, and
    the rest (kernel, libc, liblcm: mostly the bus), from one perf-recorded lockstep run; None
    when perf is missing or not permitted."""
    perf = shutil.which('perf')
    if not perf:
        return None
    data = os.path.join(OUT, 'sim.perf')
    env = {'HC_SIM_BIN': f'{perf} record -q -F 2000 -o {data} {os.path.join(BIN, "sim")}'}
    try:
        one_run('perf_free_space', 'free_space', 'lockstep', duration, env)
        p = subprocess.run([perf, 'report', '-i', data, '--no-children', '--sort', 'dso',
                            '--stdio', '-g', 'none'], capture_output=True, text=True, timeout=300)
    except (BenchError, OSError, subprocess.SubprocessError) as e:
        say(f'perf profile skipped: {str(e)[:200]}')
        return None
    share = {}
    for line in p.stdout.splitlines():
        m = re.match(r'\s*([0-9.]+)%\s+(\S+)', line)
        if m:
            share[m.group(2)] = float(m.group(1)) / 100.0
    if not share:
        return None
    ode = sum(v for k, v in share.items() if k.startswith('libode'))
    own = sum(v for k, v in share.items() if k in ('sim', 'libm.so.6', 'libstdc++.so.6'))
    return {'ode': ode, 'sim_code': own, 'other': max(0.0, 1.0 - ode - own), 'dso': share}


def section_lockstep(a, rows, info):
    repeat = 1 if a.quick else a.repeat
    dur = {'free_space': 3 if a.quick else 10, 'wall': 3 if a.quick else 9.5,
           'wall_wrist': 3 if a.quick else 9.5}
    fw, ref = [], []
    split = []
    for i in range(repeat):
        s = one_run(f'free_space_{i}', 'free_space', 'lockstep', dur['free_space'], timed_env())
        _RUNS.setdefault(('free_space', 'lockstep', float(dur['free_space'])), s)
        fw.append(s)
        r = one_run(f'responder_{i}', 'free_space', 'lockstep', dur['free_space'],
                    timed_env({'HC_FIRMWARE_BIN': f'{PY} {RESPONDER}'}))
        ref.append(r)
        say(f'lockstep round {i + 1}/{repeat}: free_space x{s["realtime_factor"]:.2f}, '
            f'responder x{r["realtime_factor"]:.2f} (load {load()})')
        split.append((s['wall_seconds'], cpu_of(os.path.join(s['_outdir'], 'sim.log')),
                      cpu_of(os.path.join(s['_outdir'], 'firmware.log')),
                      recorder_cpu(s['_outdir']), s['ticks'] or 1))
    med = statistics.median
    rtf = med(x['realtime_factor'] for x in fw)
    rtf_ref = med(x['realtime_factor'] for x in ref)
    rows.append(row('lockstep free_space real-time factor', rtf, 'x', rtf_ref,
                    f'>= {RTF_TARGET:g} (reference: sim + trivial Python responder)',
                    rtf >= RTF_TARGET))
    info['lockstep_runs'] = [{'name': os.path.basename(x['_outdir']), 'wall_s': x['wall_seconds'],
                              'sim_s': x['sim_seconds'], 'rtf': x['realtime_factor']}
                             for x in fw + ref]
    for sc in ('wall', 'wall_wrist'):
        s = one_run(f'{sc}_0', sc, 'lockstep', dur[sc], timed_env(),
                    sets=('wrist_compare=off',) if sc == 'wall_wrist' else ())
        _RUNS.setdefault((sc, 'lockstep', float(dur[sc])), s)
        rows.append(row(f'lockstep {sc} real-time factor', s['realtime_factor'], 'x', rtf,
                        f'>= {RTF_TARGET:g} (reference: free_space above)',
                        s['realtime_factor'] >= RTF_TARGET))
        info['lockstep_runs'].append({'name': sc, 'wall_s': s['wall_seconds'],
                                      'sim_s': s['sim_seconds'], 'rtf': s['realtime_factor']})
    # the wall-clock split of the median free_space run, per control tick
    wall, sim_cpu, fw_cpu, rec_cpu, ticks = sorted(split)[len(split) // 2]
    us = lambda sec: None if sec is None else 1e6 * sec / ticks  # noqa: E731
    prof = perf_physics_share(3)
    info['sim_perf_share'] = prof
    wall_us = us(wall)
    parts = []
    if sim_cpu is not None and prof is not None:
        parts.append(('physics (ODE + sim model, perf share of sim CPU)',
                      us(sim_cpu * (prof['ode'] + prof['sim_code']))))
        parts.append(('sim bus + kernel (rest of sim CPU)', us(sim_cpu * prof['other'])))
    elif sim_cpu is not None:
        parts.append(('sim CPU (physics + bus; no perf for the split)', us(sim_cpu)))
    if fw_cpu is not None:
        parts.append(('firmware CPU (loop_step + LCM)', us(fw_cpu)))
    if rec_cpu is not None:
        parts.append(('recorder CPU (buslog)', us(rec_cpu)))
    for name, v in parts:
        rows.append(row(f'lockstep split: {name}', v, 'us/tick', wall_us, 'report', True))
    crit = (sim_cpu or 0) + (fw_cpu or 0)
    rows.append(row('lockstep split: wall not spent in sim or firmware CPU (waiting, wake-ups)',
                    us(max(0.0, wall - crit)), 'us/tick', wall_us, 'report', True))


# ---- tick: callgrind -----------------------------------------------------------------------

def callgrind(log, fw_argv, tag, extra=(), max_ticks=None, toggle='loop_step'):
    """(Ir inclusive of loop_step, Ir inclusive of hnav_relax_tick, ticks, relax_work)."""
    out = os.path.join(OUT, f'callgrind.{tag}')
    cmd = ['valgrind', '--tool=callgrind', f'--callgrind-out-file={out}', '--collect-atstart=no',
           os.path.join(BIN, 'tickbench')]
    if max_ticks:
        cmd += ['--max-ticks', str(max_ticks)]
    cmd += [log, '--'] + without_url(fw_argv) + list(extra)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    m = re.search(r'tickbench: ticks (\d+) relax_work (\d+) final_mode (\S+)', p.stdout)
    if p.returncode != 0 or not m:
        raise BenchError(f'callgrind {tag} failed (exit {p.returncode}): {p.stderr[-1500:]}')
    ann = subprocess.run(['callgrind_annotate', '--inclusive=yes', '--threshold=100', out],
                         capture_output=True, text=True, timeout=300).stdout
    tot = re.search(r'^\s*([0-9,]+)(?: \([0-9.]+%\))?\s+PROGRAM TOTALS', ann, re.M)
    relax = re.search(r'^\s*([0-9,]+)(?: \([0-9.]+%\))?\s+\S*:hnav_relax_tick\b', ann, re.M)
    num = lambda x: int(x.group(1).replace(',', '')) if x else 0  # noqa: E731
    return num(tot), num(relax), int(m.group(1)), int(m.group(2))


def section_tick(a, rows, info):
    if not shutil.which('valgrind'):
        raise BenchError('valgrind not found (tools/deps installs it)')
    quick_ticks = 2000 if a.quick else None
    cases = [('waypoints (free_space)', 'free_space', 10), ('path + compliance (wall)', 'wall', 9.5),
             ('field + admittance + lookup (unmodelled)', 'unmodelled', 15)]
    info['tick'] = {}
    for label, sc, dur in cases:
        s = cached_run(f'tick_{sc}', sc, 'lockstep', min(dur, 3) if a.quick else dur)
        fw_argv = firmware_argv(s['_outdir'])
        extra = ()
        if sc == 'unmodelled':       # the relaxation is counted on its own below
            extra = ('--relax-budget', '0')
        ir, ir_relax, ticks, _ = callgrind(s['log_file'],
                                           with_arg(fw_argv, *extra) if extra else fw_argv, sc,
                                           (), quick_ticks)
        per = (ir - ir_relax) / ticks
        rows.append(row(f'tick instructions: {label}', per, 'Ir/tick', TICK_TARGET,
                        f'<= {TICK_TARGET} (callgrind, loop_step inclusive'
                        + (', relaxation off' if extra else '') + ')', per <= TICK_TARGET))
        info['tick'][sc] = {'ir': ir, 'ir_relax': ir_relax, 'ticks': ticks}
        if sc == 'unmodelled':
            n = 300 if a.quick else 1000
            ir, ir_relax, ticks, work = callgrind(s['log_file'], fw_argv, 'relax', (), n)
            info['tick']['relax'] = {'ir': ir, 'ir_relax': ir_relax, 'ticks': ticks, 'work': work}
            if work > 0:
                rows.append(row('tick instructions: relaxation, per cell visit of the budget',
                                ir_relax / work, 'Ir/cell', None, 'report (kernel: harmonic rows)',
                                True))
                rows.append(row('tick instructions: field tick with its relaxation budget',
                                ir / ticks, 'Ir/tick', TICK_TARGET,
                                f'report ({work / ticks:.0f} cell visits/tick)', True))
    p = subprocess.run([os.path.join(ROOT, 'tools', 'firmware-size')], capture_output=True,
                       text=True, timeout=600, cwd=ROOT)
    m = re.search(r'flash \(text \+ data\): (\d+)', p.stdout)
    r = re.search(r'RAM\s+\(data \+ bss\):\s+(\d+)', p.stdout)
    plain = re.search(r'flash without LTO:\s+(\d+)', p.stdout)
    if p.returncode != 0 or not m:
        raise BenchError(f'tools/firmware-size failed: {p.stderr[-1500:]}')
    flash = int(m.group(1))
    rows.append(row('Cortex-M3 flash (LTO)', flash, 'bytes', int(plain.group(1)) if plain else None,
                    f'<= {FLASH_TARGET} (reference: the same objects linked without LTO)',
                    flash <= FLASH_TARGET))
    rows.append(row('Cortex-M3 RAM (data + bss)', int(r.group(1)), 'bytes', 131072,
                    'report (of 128 KiB; + 8 KiB stack reserve)', True))


# ---- the Cortex-M3 in QEMU ---------------------------------------------------------------

def section_m3(a, rows, info):
    import numpy as np
    from . import m3ticks
    # the field case with the hidden box in the arm's way (tools/pil's learn run): contact, a
    # learned cell and the relaxation after it within 1 s (the start is converged to 1e-7)
    cases = [('waypoints (free_space)', 'free_space', 2, 0.5, ()),
             ('path + compliance (wall)', 'wall', 2, 0.4, ()),
             ('field + relaxation + a learned cell (unmodelled)', 'unmodelled', 1, 1,
              ('hidden_obstacles=0.60,-0.28,0.75,-0.12',))]
    info['m3'] = {}
    x86 = info.get('tick', {})
    for label, sc, dur, qdur, extra in cases:
        s = one_run(f'm3_{sc}', sc, 'lockstep', qdur if a.quick else dur,
                    sets=('target=m3',) + extra,
                    allow_fail=True)          # a field tick over the budget fails the run
        f = (s.get('m3_tick_instructions') or {}).get('all')
        if not f:
            raise BenchError(f'm3 run {sc}: no instruction counts ({s.get("failures")})')
        budget = s['m3_tick_budget']
        ref = x86.get(sc)
        ref_per = (ref['ir'] / ref['ticks']) if ref and ref.get('ticks') else None
        worst = next((m for m, v in s['m3_tick_instructions']['by_mode'].items()
                      if v and v['max'] == f['max']), '?')
        rows.append(row(f'M3 instructions per tick: {label}, median', f['median'], 'instr/tick',
                        ref_per if ref_per else 'x86 Ir/tick of the tick section (not run)',
                        f'report (p99 {f["p99"]}; x86 reference: loop_step alone, the M3 '
                        f'figure also decodes the input and sends the output)', True))
        rows.append(row(f'M3 instructions per tick: {label}, worst', f['max'], 'instr/tick',
                        budget, f'<= {budget} (tick {f["max_tick"]}, {worst}; '
                        f'{s["m3_ticks_over_budget"]} of {f["ticks"]} ticks over)',
                        f['max'] <= budget))
        info['m3'][sc] = {'all': f, 'over': s['m3_ticks_over_budget'], 'run': s['_outdir']}
        if sc == 'unmodelled':
            from . import m3cost
            try:
                mc = m3cost.analyse(s['_outdir'], budget, quiet=True)
            except m3cost.BadInput as e:
                raise BenchError(f'm3 cost model on {sc}: {e}')
            lim = budget - m3cost._relax_cost(s['_outdir'])
            rows.append(row('M3 field tick less its modelled relaxation (tools/m3cost), worst',
                            mc['rest_max'], 'instr/tick', lim,
                            f'<= m3_tick_budget - relax_cost = {lim} (the model bounds the '
                            f'relaxation; this is the rest of the tick)', mc['rest_max'] <= lim))
            const = m3cost.model_constants()
            for item, key, what in m3cost.ITEMS:
                if key and item in mc['fit']:
                    rows.append(row(f'M3 instructions per {what} (fit) / harmonic_cost.h',
                                    mc['fit'][item], 'instr', const[key],
                                    'report (least squares over the run\'s ticks; a ratio above '
                                    '1 is covered while the row above holds)', True))
            counts = m3ticks._read(os.path.join(s['_outdir'], 'm3_ticks.txt'), 2)[:, 1]
            modes = m3ticks._read(os.path.join(s['_outdir'], 'm3_ticks.txt.modes'), 4)
            n = min(len(counts), len(modes))
            work = modes[:n, 2].astype(float)
            if (work > 0).sum() > 10 and np.ptp(work) > 0:
                slope = float(np.polyfit(work, counts[:n].astype(float), 1)[0])
                host = x86.get('relax')
                href = host['ir_relax'] / host['work'] if host and host.get('work') else None
                rows.append(row('M3 instructions per relaxed cell visit (slope over the ticks)',
                                slope, 'instr/cell', href if href else 'x86 Ir/cell (not run)',
                                'report (x86 reference: the AVX2 kernel; the M3 runs the scalar '
                                'C kernel)', True))


# ---- bus -----------------------------------------------------------------------------------

BUSPING_RE = re.compile(r'busping: (\w+) n (\d+) median_us ([0-9.]+) p99_us ([0-9.]+) '
                        r'max_us ([0-9.]+)')


def busping(args, timeout=300):
    p = subprocess.run([os.path.join(BIN, 'busping')] + args, capture_output=True, text=True,
                       timeout=timeout)
    m = BUSPING_RE.search(p.stdout)
    if p.returncode != 0 or not m:
        raise BenchError(f'busping {args[0]} failed (exit {p.returncode}): {p.stderr[-800:]}')
    return {'n': int(m.group(2)), 'median': float(m.group(3)), 'p99': float(m.group(4)),
            'max': float(m.group(5))}


def section_bus(a, rows, info):
    from .bus import pick_port
    n = 10000
    s = cached_run('bus_template', 'free_space', 'lockstep', 3 if a.quick else 10)
    port, lock_fd = pick_port()
    url = f'udpm://239.255.76.67:{port}?ttl=0'
    fw_log = open(os.path.join(OUT, 'bus_firmware.log'), 'w')
    fw = subprocess.Popen([os.path.join(BIN, 'firmware'), '--lcm-url', url] +
                          without_url(firmware_argv(s['_outdir'])), stdout=fw_log,
                          stderr=subprocess.STDOUT)
    try:
        time.sleep(0.3)
        lc = busping(['lcm', url, str(n)])
        udp = busping(['udp', str(n)])
    finally:
        fw.terminate()
        try:
            fw.wait(10)
        except subprocess.TimeoutExpired:
            fw.kill()
        fw_log.close()
        os.close(lock_fd)
    info['bus'] = {'lcm': lc, 'udp': udp}
    rows.append(row('bus round trip ARM_STATE -> ARM_COMMAND, median', lc['median'], 'us',
                    udp['median'], f'<= {RTT_MEDIAN_TARGET_US:g} (reference: UDP ping-pong '
                    f'median), n = {lc["n"]}', lc['median'] <= RTT_MEDIAN_TARGET_US))
    rows.append(row('bus round trip, p99', lc['p99'], 'us', udp['p99'],
                    f'<= {RTT_P99_TARGET_US:g} (reference: UDP p99)', lc['p99'] <= RTT_P99_TARGET_US))
    rows.append(row('bus round trip, max', lc['max'], 'us', udp['max'],
                    'report (reference: UDP max)', True))


# ---- real time -----------------------------------------------------------------------------

LATE_RE = re.compile(r'tick start late us: p50 (\d+) p99 (\d+) p999 (\d+) max (\d+) \((\d+) ticks\)')
EXIT_RE = re.compile(r'firmware: exit: .*?deadline misses (\d+) \(releases skipped (\d+)\).*?'
                     r'\((\d+) timed\)')


def realtime_run(name, duration, env_extra):
    # a run the loaded machine starves into a safe stop (the sim late past the state timeout)
    # still measured every tick: its figures count, its failure is recorded beside them
    s = one_run(name, 'free_space', 'realtime', duration, env_extra, allow_fail=True)
    with open(os.path.join(s['_outdir'], 'firmware.log')) as fh:
        text = fh.read()
    late, ex = LATE_RE.search(text), EXIT_RE.search(text)
    if not late or not ex:
        raise BenchError(f'{name}: no tick-start or exit line in firmware.log')
    applied = re.findall(r'HC_RT: (.*)', text)
    return {'p50': int(late.group(1)), 'p99': int(late.group(2)), 'p999': int(late.group(3)),
            'max': int(late.group(4)), 'ticks': int(late.group(5)), 'misses': int(ex.group(1)),
            'skipped': int(ex.group(2)), 'timed': int(ex.group(3)), 'rt': applied,
            'sim_overruns': s.get('sim_overruns'), 'load': load(),
            'run_ok': bool(s.get('ok')), 'run_failures': s.get('failures')}


def section_realtime(a, rows, info):
    dur = 5 if a.quick else 30
    ref = busping(['sleep', str(min(dur, 5))], timeout=120)
    info['sleep_loop'] = ref
    info['realtime'] = {}
    for tag, env in (('plain', {}), ('HC_RT', {'HC_RT': RT_ENV})):
        r = realtime_run(f'realtime_{tag}', dur, env)
        info['realtime'][tag] = r
        pct = 100.0 * r['misses'] / max(1, r['timed'])
        what = 'plain' if not env else f'HC_RT={RT_ENV}'
        note = '' if r['run_ok'] else f'; the run failed: {"; ".join(r["run_failures"] or [])[:120]}'
        rows.append(row(f'real time 1 kHz {dur} s ({what}): deadline misses', pct, '%', None,
                        f'<= {MISS_TARGET_PCT:g} % of {r["timed"]} ticks{note}',
                        pct <= MISS_TARGET_PCT))
        for k in ('p50', 'p99', 'max'):
            rows.append(row(f'real time ({what}): tick-start jitter {k}', float(r[k]), 'us',
                            ref[k if k != 'p50' else 'median'],
                            'report (reference: bare clock_nanosleep loop)', True))


# ---- harmonic (the kernel helper's module) ---------------------------------------------------

def section_harmonic(a, rows, info):
    try:
        mod = importlib.import_module('hctools.bench_harmonic')
    except ImportError as e:
        if 'bench_harmonic' in str(e):
            info['harmonic'] = 'tools/hctools/bench_harmonic.py not present: no harmonic rows'
            say(info['harmonic'])
            return
        raise
    got = mod.run(a.quick, OUT)
    for r in got:
        missing = {'name', 'value', 'unit', 'reference', 'ratio', 'target', 'met'} - set(r)
        if missing:
            raise BenchError(f'bench_harmonic row {r.get("name")!r} lacks {sorted(missing)}')
        rows.append(row(r['name'], r['value'], r['unit'], r['reference'], r['target'], r['met'],
                        ratio=r['ratio']))


# ---- table ---------------------------------------------------------------------------------

def fmt(v):
    if v is None:
        return '-'
    if isinstance(v, str):
        return v
    if isinstance(v, int) or (isinstance(v, float) and v.is_integer() and abs(v) >= 100):
        return f'{int(v):,}'
    return f'{v:.3g}' if abs(v) < 100 else f'{v:,.0f}'


def print_table(rows):
    w = max([len(r['name']) for r in rows] + [10])
    print(f"\n{'figure':{w}s} {'value':>10s} {'unit':8s} {'reference':>10s} {'ratio':>7s}  "
          f"{'met':4s} target")
    for r in rows:
        print(f"{r['name']:{w}s} {fmt(r['value']):>10s} {r['unit']:8s} "
              f"{fmt(r['reference']) if not isinstance(r['reference'], str) else '(text)':>10s} "
              f"{fmt(r['ratio']):>7s}  {'yes' if r['met'] else 'NO':4s} {r['target']}")


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/bench', description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs (make bench QUICK=1)')
    ap.add_argument('--repeat', type=int, default=3, help='free_space lockstep rounds (median)')
    ap.add_argument('--only', default=','.join(SECTIONS),
                    help=f'comma-separated sections of {",".join(SECTIONS)}')
    a = ap.parse_args(argv)
    only = [x for x in a.only.split(',') if x]
    bad = [x for x in only if x not in SECTIONS]
    if bad or a.repeat < 1:
        ap.error(f'--only: unknown section(s) {bad}; expected some of {",".join(SECTIONS)}'
                 if bad else '--repeat: expected an integer >= 1')
    os.makedirs(OUT, exist_ok=True)
    rows, info = [], {'quick': a.quick, 'cpus': os.cpu_count(), 'load_start': load(),
                      'section_seconds': {}, 'errors': {}}
    t_all = time.monotonic()
    for sec in SECTIONS:
        if sec not in only:
            continue
        t0 = time.monotonic()
        say(f'{sec} ... (load {load()})')
        try:
            globals()[f'section_{sec}'](a, rows, info)
        except BenchError as e:
            info['errors'][sec] = str(e)
            say(f'{sec}: ERROR: {e}')
        info['section_seconds'][sec] = round(time.monotonic() - t0, 1)
    info['load_end'] = load()
    info['total_seconds'] = round(time.monotonic() - t_all, 1)
    print_table(rows)
    res = {'rows': rows, 'info': info}
    path = os.path.join(OUT, 'bench.json')
    with open(path, 'w') as fh:
        json.dump(res, fh, indent=2)
    print(f'\nbench: {len(rows)} figures, {sum(not r["met"] for r in rows)} target(s) missed, '
          f'{len(info["errors"])} section error(s); load {info["load_start"]} -> {info["load_end"]} '
          f'on {info["cpus"]} CPUs; {info["total_seconds"]} s -> {os.path.relpath(path, ROOT)}')
    return 1 if info['errors'] else 0
