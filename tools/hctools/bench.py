"""tools/bench: how fast a lockstep run goes, as ratios against references measured in the
same invocation (runs interleaved, medians of --repeat), so the figures mean something on
a shared or different machine.

rows
  firmware run   scenario free_space, clock=lockstep: sim + firmware + logger over LCM
  responder run  the same with build/bin/firmware replaced by a trivial zero-torque Python
                 responder (tools/hctools/responder.py): the sim + bus + logger floor
  cpu loop       a fixed pure-Python integer loop (machine speed at that moment)
  firmware tick  loop_step + publish as the firmware measures it (CONTROLLER_STATUS
                 last_tick_us, sampled at the status rate; lockstep puts 0 on the wire)
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from . import ROOT
from . import logread

PY = sys.executable
RUN = os.path.join(ROOT, 'tools', 'run')
RESPONDER = os.path.join(ROOT, 'tools', 'hctools', 'responder.py')
OUT = os.path.join(ROOT, 'build', 'bench')
CPU_LOOP_N = 2_000_000


def cpu_loop(n=CPU_LOOP_N):
    t0 = time.perf_counter()
    x = 1
    for _ in range(n):
        x = (x * 1103515245 + 12345) & 0x7FFFFFFF
    return time.perf_counter() - t0


def one_run(name, duration, env_extra=None):
    out = os.path.join(OUT, name)
    env = dict(os.environ, **(env_extra or {}))
    # expect=NO_SAFE_STOP: the reference responder never reaches free_space's goal
    p = subprocess.run([PY, RUN, 'free_space', 'clock=lockstep', f'duration={duration}',
                        'expect=NO_SAFE_STOP',
                        '--out', out, '-q', '--no-plot'], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=600)
    with open(os.path.join(out, 'summary.json')) as fh:
        s = json.load(fh)
    if p.returncode != 0 or not s['ok']:
        raise SystemExit(f'bench: run {name} failed (exit {p.returncode}): {s["failures"]}\n'
                         f'{p.stdout[-2000:]}')
    s['_outdir'] = out
    return s


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/bench', description=__doc__.split('\n')[0])
    ap.add_argument('--repeat', type=int, default=3, help='runs of each kind (median)')
    ap.add_argument('--duration', type=float, default=10.0, help='simulated seconds per run')
    a = ap.parse_args(argv)
    os.makedirs(OUT, exist_ok=True)
    fw, ref, cpu, ticks, ticks_max = [], [], [], [], []
    resp_env = {'HC_FIRMWARE_BIN': f'{PY} {RESPONDER}'}
    for i in range(a.repeat):
        cpu.append(cpu_loop())
        s = one_run(f'firmware_{i}', a.duration)
        fw.append(s['wall_seconds'])
        rl = logread.read_log(s['log_file'])
        ticks += [m.last_tick_us for m in rl.ctrl_status if not m.is_final and m.tick > 0]
        ticks_max.append(s['max_tick_us'])
        r = one_run(f'responder_{i}', a.duration, resp_env)
        ref.append(r['wall_seconds'])
        print(f'bench: round {i + 1}/{a.repeat}: firmware run {fw[-1]:.3f} s, responder run '
              f'{ref[-1]:.3f} s, cpu loop {cpu[-1]:.3f} s', flush=True)
    cpu.append(cpu_loop())
    med = statistics.median
    n_ticks = int(round(a.duration * 1000))
    fw_m, ref_m, cpu_m = med(fw), med(ref), med(cpu)
    rows = [
        ('firmware run (sim + firmware + logger)', fw_m, a.duration / fw_m, 1e6 * fw_m / n_ticks),
        ('responder run (sim + trivial responder)', ref_m, a.duration / ref_m,
         1e6 * ref_m / n_ticks),
        (f'cpu loop ({CPU_LOOP_N:,} iterations)', cpu_m, None, None),
    ]
    print()
    print(f"{'what':44s} {'wall s':>8s} {'sim/wall':>9s} {'us/tick':>8s}")
    for name, w, rtf, us in rows:
        print(f"{name:44s} {w:8.3f} " + (f'{rtf:9.2f} {us:8.1f}' if rtf else f"{'-':>9s} {'-':>8s}"))
    tick_med = med(ticks) if ticks else float('nan')
    print(f"{'firmware tick (loop_step + publish)':44s} {'':8s} {'':9s} {tick_med:8.1f}"
          f"   median of {len(ticks)} samples, worst {max(ticks_max)} us")
    print()
    print(f'ratios (medians of {a.repeat}): firmware run / responder run = {fw_m / ref_m:.2f}; '
          f'firmware run / cpu loop = {fw_m / cpu_m:.2f}; '
          f'responder run / cpu loop = {ref_m / cpu_m:.2f}')
    res = {'duration': a.duration, 'repeat': a.repeat, 'firmware_run_wall_s': fw,
           'responder_run_wall_s': ref, 'cpu_loop_s': cpu,
           'firmware_tick_us_samples': len(ticks), 'firmware_tick_us_median': tick_med,
           'firmware_max_tick_us': ticks_max,
           'ratio_firmware_to_responder': fw_m / ref_m, 'ratio_firmware_to_cpu_loop': fw_m / cpu_m,
           'sim_per_wall_firmware': a.duration / fw_m}
    with open(os.path.join(OUT, 'bench.json'), 'w') as fh:
        json.dump(res, fh, indent=2)
    print(f'bench: {os.path.join(OUT, "bench.json")}')
    return 0
