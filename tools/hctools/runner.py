"""tools/run: one scenario end to end (lcm-logger, firmware, sim), summary.json, plots.

Process handling: every child runs in its own session (process group), so a Ctrl-C at the
terminal reaches only tools/run, which then stops the children in order; each child also
gets PR_SET_PDEATHSIG=SIGTERM, so even a SIGKILL of tools/run leaves no orphans. A child
that exits early stops the run (failed, with its exit code and the last lines of its log).

Order: logger (until it demonstrably writes), firmware, sim; when the sim publishes its
final SIM_STATUS (or exits) the firmware gets SIGINT and publishes its final
CONTROLLER_STATUS; then the logger gets SIGINT and closes the log.

Here: the sequence (Runner), the output folder, the wrist_compare repeat, the plots and main.
Elsewhere: the port and the recorder's settings (bus.py), the child processes (children.py),
summary.json (summary.py), the verdict (verdict.py), the printed summary (summary_print.py).
"""
import argparse
import datetime
import json
import os
import shlex
import signal
import subprocess
import sys
import time

from . import ROOT, use_generated_types
from . import scenario as scn
from . import signing
from .bus import (BUSLOG, INTERACTIVE_PORT, LOGGER_BIN, LOGGER_FLUSH_MS, LOGGER_NICE,
                  LOGGER_QUIET_S, _lock_port, _udp_ports_in_use, pick_port)
from .children import Child
from .summary import build_summary
from .summary_print import print_summary

# HC_SIM_BIN / HC_FIRMWARE_BIN substitute another program (a command, split like a shell
# would) taking the same flags; tools/bench uses this for its reference run.
SIM_CMD = shlex.split(os.environ.get('HC_SIM_BIN') or os.path.join(ROOT, 'build', 'bin', 'sim'))
FW_CMD = shlex.split(os.environ.get('HC_FIRMWARE_BIN') or
                     os.path.join(ROOT, 'build', 'bin', 'firmware'))
SIM_BIN, FW_BIN = SIM_CMD[0], FW_CMD[0]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class Runner:
    def __init__(self, sc, outdir, quiet=False, logger_kind='buslog', interactive=False,
                 bus_key=None):
        self.sc, self.outdir, self.quiet = sc, outdir, quiet
        self.bus_key = bus_key          # signing.BusKey: passed to firmware and sim (--bus-key)
        self.interactive = interactive
        self.logger_kind = logger_kind
        self.children = {}
        self.interrupts = 0
        self.failures = []
        self.last_sim = None
        self.last_ctrl = None
        self.final_sim = None
        self.final_ctrl = None
        self.fw_ready = False
        self.m3_counts = None
        self.fw_killed_at = None        # sim time (s) when fault_kill_firmware_at struck
        self.sim_killed_at = None       # sim time (s) when fault_kill_sim_at struck
        self.logger_died_wall_us = None  # wall time (us) at which the recorder was seen dead
        self.port_fd = None
        self.hc = use_generated_types()

    # -- signals ------------------------------------------------------------------------
    def _on_signal(self, signum, frame):
        self.interrupts += 1
        if self.interrupts == 1:
            self.say(f'run: {signal.Signals(signum).name}: stopping the run')
        else:
            self.say('run: second interrupt: killing every child')
            for c in self.children.values():
                c.kill_group()

    def say(self, msg):
        if not self.quiet:
            print(msg, flush=True)

    # -- bus -------------------------------------------------------------------------------
    def _on_ctrl(self, ch, data):
        try:
            m = self.hc.controller_status_t.decode(data)
        except ValueError:
            return
        self.fw_ready = True
        self.last_ctrl = m
        if m.is_final:
            self.final_ctrl = m

    def _on_sim(self, ch, data):
        try:
            m = self.hc.sim_status_t.decode(data)
        except ValueError:
            return
        self.last_sim = m
        if m.is_final:
            self.final_sim = m

    def _handle(self, ms):
        try:
            return self.lc.handle_timeout(ms)
        except OSError:      # EINTR: a signal arrived; the handler has noted it
            return 0

    def pump(self, seconds):
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self._handle(max(1, int(min(left, 0.1) * 1000)))

    def _wait(self, child, seconds):
        """Waits up to `seconds` for the child to exit, handling bus traffic meanwhile."""
        end = time.monotonic() + seconds
        while child.running and time.monotonic() < end:
            self._handle(20)
        return not child.running

    def _stop(self, child, first_sig, grace):
        if child is None:
            return
        if child.running:
            child.signal(first_sig)
            if not self._wait(child, grace):
                child.signal(signal.SIGTERM)
                if not self._wait(child, 2.0):
                    child.signal(signal.SIGKILL)
                    self._wait(child, 2.0)
        child.kill_group()

    def _early_exit(self, who):
        c = self.children[who]
        if who == 'logger' and self.logger_died_wall_us is None:
            self.logger_died_wall_us = int(time.time() * 1e6)
        why = ''
        try:                                  # the process's own last words (its refusal)
            with open(c.log_path, 'rb') as fh:
                lines = [ln for ln in fh.read().decode(errors='replace').splitlines()
                         if ln.strip() and not ln.startswith('$ ')]
            if lines:
                why = f': {lines[-1].strip()}'
        except OSError:
            pass
        self.failures.append(f'{who} exited early ({c.exit_desc()}){why}')
        return False

    # -- the run ---------------------------------------------------------------------------
    def run(self):
        import lcm
        sc = self.sc
        if sc['lcm_port']:
            self.port = sc['lcm_port']
            if self.port in _udp_ports_in_use():
                self.say(f'run: warning: UDP port {self.port} is already bound on this host; '
                         f'another LCM process may share the bus')
        elif self.interactive and self._interactive_port_free(lcm):
            self.port = INTERACTIVE_PORT
        else:
            self.port, self.port_fd = pick_port()
        self.url = sc.lcm_url(self.port)
        self.log_file = os.path.join(self.outdir, 'run.lcmlog')
        # its own socket gets every datagram of the bus too (it reads two channels): a big
        # buffer, so a tools/run descheduled for a second does not overflow it (the kernel
        # counts that in /proc/net/snmp RcvbufErrors, which make soak reports)
        self.lc = lcm.LCM(self.url + ('&' if '?' in self.url else '?') + 'recv_buf_size=8388608')
        self.lc.subscribe('CONTROLLER_STATUS', self._on_ctrl)
        self.lc.subscribe('SIM_STATUS', self._on_sim)
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM,
                                                              signal.SIGHUP)}
        self.t_sim_start = self.t_sim_end = None
        try:
            self._sequence()
        finally:
            self._shutdown()
            for s, h in old.items():
                signal.signal(s, h)
            if self.port_fd is not None:
                os.close(self.port_fd)

    def _interactive_port_free(self, lcm):
        """Takes the interactive port's lock (self.port_fd) if no other tools/run holds it and
        nothing publishes there for 0.3 s (a spy only listens); says why not otherwise."""
        fd = _lock_port(INTERACTIVE_PORT)
        url = self.sc.lcm_url(INTERACTIVE_PORT)
        if fd is None:
            print(f'run: warning: the interactive port {INTERACTIVE_PORT} is taken by another run; '
                  f'this one gets a private port (tools/spy --port N watches it, N on the bus '
                  f'line)', file=sys.stderr, flush=True)
            return False
        seen = []
        lc = lcm.LCM(url)
        lc.subscribe('.*', lambda ch, data: seen.append(ch)
                     if ch not in ('LCM_SELF_TEST',) else None)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            try:
                lc.handle_timeout(50)
            except OSError:
                pass
        del lc
        if seen:
            os.close(fd)
            print(f'run: warning: something already publishes on the interactive port '
                  f'{INTERACTIVE_PORT} (channel {seen[0]}); this run gets a private port',
                  file=sys.stderr, flush=True)
            return False
        self.port_fd = fd
        return True

    def _prio(self):
        p = self.sc['rt_priority']
        return ('fifo', p) if p > 0 and self.sc['clock'] == 'realtime' else 0

    def _alive(self, names):
        for n in names:
            if not self.children[n].running:
                return self._early_exit(n)
        if self.interrupts:
            self.failures.append('interrupted')
            return False
        return True

    def _sequence(self):
        sc = self.sc
        self.say(f"run: scenario {sc.name} ({sc.path}), clock {sc['clock']}, "
                 f"{scn.KEYS['duration'].format(sc['duration'])} s, bus {self.url}")
        self.say(f'run: output {self.outdir}')
        # A big receive buffer: in lockstep the bus runs at ~20 kHz and a logger that is
        # descheduled for a moment must not drop datagrams (capped by net.core.rmem_max).
        logger_url = self.url + ('&' if '?' in self.url else '?') + 'recv_buf_size=8388608'
        if self.logger_kind == 'lcm-logger':
            argv = [LOGGER_BIN, f'--lcm-url={logger_url}', '-f',
                    f'--flush-interval={LOGGER_FLUSH_MS}', self.log_file]
            # Above sim and firmware when they run SCHED_FIFO: a recorder preempted by them
            # for 30 ms overflows liblcm's 30-message queue (seen under load in make test).
            prio = self._prio()
            nice = ('fifo', prio[1] + 1) if prio else LOGGER_NICE
        else:
            argv = [sys.executable, BUSLOG, '--lcm-url', logger_url,
                    '--flush-interval', str(LOGGER_FLUSH_MS), self.log_file]
            # its receive thread (liblcm, C) fills an unlimited queue from an 8 MB socket
            # buffer; a higher priority (root only) on the realtime clock keeps the Python
            # writer from falling seconds behind on a loaded machine
            nice = LOGGER_NICE if self.sc['clock'] == 'realtime' else 0
        logger = self.children['logger'] = Child('logger', argv, self.outdir, nice=nice)
        # The logger listens once it has seen a probe message (in its file or its output).
        from .logread import PROBE_CHANNEL
        from .buslog import READY_LINE
        t_end = time.monotonic() + 10.0
        while True:
            self.lc.publish(PROBE_CHANNEL, b'tools/run')
            self.pump(0.05)
            if self.logger_kind == 'lcm-logger':
                if os.path.exists(self.log_file) and os.path.getsize(self.log_file) > 0:
                    break
            elif any(READY_LINE in line for line in logger.tail(5)):
                break
            if not self._alive(['logger']):
                return
            if time.monotonic() > t_end:
                self.failures.append('the bus recorder saw no probe message within 10 s')
                return
        key_arg = ['--bus-key', self.bus_key.path] if self.bus_key else []
        # A 4 MB receive buffer (capped by net.core.rmem_max) for firmware and sim too: a burst
        # on the bus (e.g. 1e5 forged messages, tests/integration/test_signed.py) must not
        # overflow the default ~200 kB one and drop a state in lockstep (docs/signing.md).
        child_url = self.url + ('&' if '?' in self.url else '?') + 'recv_buf_size=4194304'
        m3_arg = []
        if sc['target'] == 'm3':
            # the bridge runs QEMU; the plugin writes every tick's instructions here
            self.m3_counts = os.path.join(self.outdir, 'm3_ticks.txt')
            m3_arg = ['--target', 'm3', '--m3-counts', self.m3_counts]
        self.children['firmware'] = Child('firmware', FW_CMD[:-1] + sc.firmware_argv(FW_CMD[-1],
                                                                                    child_url)
                                          + key_arg + m3_arg, self.outdir, nice=self._prio())
        # until its first status, at most this long (on the M3 in QEMU loop_init, with the
        # field's start relaxation, runs before the first status: seconds)
        t_end = time.monotonic() + (0.5 if sc['target'] == 'host' else 300.0)
        while not self.fw_ready and time.monotonic() < t_end:
            self._handle(20)
            if not self._alive(['logger', 'firmware']):
                return
        if not self._alive(['logger', 'firmware']):
            return
        self.children['sim'] = Child('sim', SIM_CMD[:-1] + sc.sim_argv(SIM_CMD[-1], child_url)
                                     + key_arg, self.outdir, nice=self._prio())
        self.t_sim_start = time.monotonic()
        timeout = sc.wall_timeout()
        next_progress = self.t_sim_start + 1.0
        sim = self.children['sim']
        while True:
            self._handle(10)
            now = time.monotonic()
            if self.final_sim is not None and self.children['firmware'].running \
                    and not self.children['firmware'].signals:
                # The plant is done: stop the firmware before its watchdog sees the silence.
                self.children['firmware'].signal(signal.SIGINT)
            ks = self.sc['fault_kill_sim_at']
            if ks is not None and self.sim_killed_at is None and self.last_sim is not None \
                    and self.last_sim.utime >= ks * 1e6 and sim.running:
                # fault injection: the sim dies mid-run (SIGKILL: no final status)
                sim.signal(signal.SIGKILL)
                self.sim_killed_at = self.last_sim.utime / 1e6
            if not sim.running:
                self.t_sim_end = sim.t_exit
                if self.sim_killed_at is not None:
                    self._await_firmware_stop()
                break
            if not self._alive(['logger']):
                return
            fw = self.children['firmware']
            ka = self.sc['fault_kill_firmware_at']
            if ka is not None and self.fw_killed_at is None and self.last_sim is not None \
                    and self.last_sim.utime >= ka * 1e6 and fw.running:
                # fault injection: the firmware dies mid-run (SIGKILL: no final status)
                fw.signal(signal.SIGKILL)
                self.fw_killed_at = self.last_sim.utime / 1e6
            if not fw.running and not fw.signals:
                self._early_exit('firmware')
                return
            if self.interrupts:
                self.failures.append('interrupted')
                return
            if now - self.t_sim_start > timeout:
                self.failures.append(f'wall timeout: the sim was still running after '
                                     f'{timeout:.0f} s')
                return
            if now >= next_progress:
                next_progress += 1.0
                self._progress(now)
        self._progress(time.monotonic(), final=True)

    def _await_firmware_stop(self):
        """After fault_kill_sim_at: the firmware's watchdog must see the silence; wait for
        a CONTROLLER_STATUS in SAFE_STOP (at most state timeout + 2 s of wall time)."""
        end = time.monotonic() + float(self.sc.state_timeout_arg()) / 1e3 + 2.0
        while time.monotonic() < end:
            self._handle(20)
            c = self.last_ctrl
            if c is not None and c.mode == 5 or not self.children['firmware'].running:
                break

    def _progress(self, now, final=False):
        s, c = self.last_sim, self.last_ctrl
        t = f'{s.utime / 1e6:6.2f}' if s else '  -   '
        mode = c.mode_name if c else '-'
        err = ''
        if c:
            # mrad, as the plots and the summary line (summary.json keeps rad, in its names)
            err = (f'  err {c.tracking_err[0] * 1e3:+.3f} {c.tracking_err[1] * 1e3:+.3f} mrad '
                   f'(joints 1, 3)')
            if c.stop_reason:
                err += f'  stop {c.stop_detail or c.stop_reason}'
        rtf = f'  x{s.realtime_factor:.2f} real time' if s else ''
        wall = now - self.t_sim_start
        self.say(f"run: wall {wall:5.1f} s  sim {t} / "
                 f"{scn.KEYS['duration'].format(self.sc['duration'])} s  {mode}{rtf}{err}"
                 + ('  (sim finished)' if final else ''))

    def _logger_drain(self, logger, limit=10.0):
        """Returns once the log file has not grown for LOGGER_QUIET_S (or after limit s)."""
        end = time.monotonic() + limit
        size, since = -1, time.monotonic()
        while time.monotonic() < end and logger.running and self.interrupts < 2:
            try:
                now_size = os.path.getsize(self.log_file)
            except OSError:
                now_size = -1
            if now_size != size:
                size, since = now_size, time.monotonic()
            elif time.monotonic() - since >= LOGGER_QUIET_S:
                return
            self.pump(0.05)

    def _shutdown(self):
        ch = self.children
        if 'sim' in ch:
            self._stop(ch['sim'], signal.SIGINT, 3.0)
            if self.t_sim_end is None:
                self.t_sim_end = ch['sim'].t_exit or time.monotonic()
        if 'firmware' in ch:
            self._stop(ch['firmware'], signal.SIGINT, 5.0)
            if self.final_ctrl is None:
                self.pump(0.1)        # its final status may still wait in the socket
        if 'logger' in ch:
            if ch['logger'].running and self.logger_kind == 'lcm-logger':
                self._logger_drain(ch['logger'])
            self._stop(ch['logger'], signal.SIGINT, 5.0)
        for c in ch.values():
            c.kill_group()
            c.logf.close()


def _outdir(name, given):
    if given:
        d = given
    else:
        stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
        d = os.path.join(ROOT, 'out', f'{name}-{stamp}')
        n = 1
        while os.path.exists(d):
            n += 1
            d = os.path.join(ROOT, 'out', f'{name}-{stamp}-{n}')
    os.makedirs(d, exist_ok=True)
    for f in os.listdir(d):
        if f in ('run.lcmlog', 'summary.json', 'scenario.txt') or f.endswith(('.png', '.log')):
            os.remove(os.path.join(d, f))
    return os.path.abspath(d)


CONTACT_FIELDS = ('contact_verdict', 'normal_force_mean_N', 'normal_force_pp_N',
                  'contact_lost_count', 'max_penetration_m')


def _wrist_compare(s, sc, a, outdir, bus_key=None):
    """wrist_compare = rigid: the same scenario again with the wrist rigid, into OUT/rigid/
    (its own scenario.txt, summary.json and, unless --no-plot, plots); both contact outcomes
    into s; the run is OK only if the repeat met wrist_compare_expect. Returns (out2, the
    repeat's log or None).

    The repeat is loaded from the same file with the same command-line overrides and make
    variables (`make sim clock=lockstep`), only the keys below replaced; every other resolved
    value (derived defaults included) must equal the first run's, else the repeat is not run
    and the run fails."""
    # the repeat's own keys replace the caller's (a command-line expect= is the passive run's)
    mine = ('wrist', 'wrist_compare', 'expect')
    keep = lambda kv: kv.split('=', 1)[0].strip() not in mine
    over = [o for o in a.overrides if keep(o)]
    over += ['wrist=rigid', 'wrist_compare=off', f"expect={sc['wrist_compare_expect']}"]
    mvars = [m for m in a.make_var if keep(m)]
    out2 = _outdir(sc.name + '-rigid', os.path.join(outdir, 'rigid'))
    sc2 = scn.load(a.scenario, over, mvars)
    for k in mine:
        sc2.origin[k] = 'wrist_compare: the rigid repeat'
    differ = [f'{k} = {scn.KEYS[k].format(sc2[k])} (first run {scn.KEYS[k].format(sc[k])})'
              for k in scn.KEYS if k not in mine and sc2[k] != sc[k]]
    if differ:
        s['failures'].append('the rigid repeat (wrist_compare) would not run with the first '
                             'run\'s settings: ' + '; '.join(differ))
        s['ok'] = False
        return out2, None
    write_scenario_txt(sc2, out2, header=f'# the rigid repeat of {outdir} (wrist_compare = rigid): '
                       f'the same values but wrist, wrist_compare and expect\n')
    if not a.quiet:
        print(f"run: wrist_compare: the same scenario with wrist = rigid, clock {sc2['clock']}, "
              f"into {out2}", flush=True)
    r2 = Runner(sc2, out2, quiet=a.quiet, logger_kind=a.logger, interactive=a.interactive_port,
                bus_key=bus_key)
    try:
        r2.run()
    except Exception as e:
        r2.failures.append(f'tools/run: {type(e).__name__}: {e}')
    s2, rl2 = build_summary(r2, sc2)
    with open(os.path.join(out2, 'summary.json'), 'w') as fh:
        json.dump(s2, fh, indent=2, sort_keys=False)
        fh.write('\n')
    s['wrist_contact_passive'] = {k: s.get(k) for k in CONTACT_FIELDS}
    s['wrist_contact_passive'].update({'expect': s['expect'], 'expect_met': s['expect_met']})
    s['wrist_contact_rigid'] = {k: s2.get(k) for k in CONTACT_FIELDS}
    s['wrist_contact_rigid'].update({'expect': s2['expect'], 'expect_met': s2['expect_met'],
                                     'ok': s2['ok'], 'clock': s2['clock'],
                                     'summary': os.path.join(out2, 'summary.json')})
    if not s2['ok']:
        s['failures'].append('the rigid repeat (wrist_compare): ' + '; '.join(s2['failures']))
        s['ok'] = False
    return out2, rl2


def _shown(path):
    """path relative to the working directory when it is below it, else absolute."""
    rel = os.path.relpath(path)
    return path if rel.startswith('..') else rel


class _SkipPlots(BaseException):
    """Raised by the SIGINT handler while the plots are drawn (not an Exception: a plot
    module's `except Exception` must not swallow it)."""


def draw_plots(runs, top, quiet=False):
    """The plots of each (folder, log) in runs, a line per file as it is written (the GIF a
    line every 10 frames); a Ctrl-C skips the rest (the file being drawn is removed, the run's
    verdict stands) and says how to draw them later. A plotting error is a warning."""
    from . import plot
    say = (lambda m: None) if quiet else (lambda m: print(m, flush=True))
    done, t0 = [], time.time() - 1.0

    def progress(path, sec, fr=None):
        name = os.path.relpath(path, top)
        if fr is not None:
            say(f'plots           {name}: frame {fr[0]} of {fr[1]} ...')
        else:
            done.append(path)
            say(f'plots           {name} ({sec:.1f} s)')

    def on_int(signum, frame):
        raise _SkipPlots()

    say(f'plots           drawing them from the log (Ctrl-C skips them; '
        f'`tools/plot {_shown(top)}` draws them later)')
    old = signal.signal(signal.SIGINT, on_int)
    try:
        for d, log in runs:
            try:
                plot.plot_run(d, log, progress=progress)
            except Exception as e:  # plots are a convenience; the run's verdict stands
                print(f'run: warning: plotting {os.path.relpath(d, top)} failed: '
                      f'{type(e).__name__}: {e}', file=sys.stderr, flush=True)
    except _SkipPlots:
        signal.signal(signal.SIGINT, old)
        # a file the interrupt caught half-written must not pass for a plot
        for d, _ in runs:
            for f in os.listdir(d):
                p = os.path.join(d, f)
                if f.endswith(('.png', '.gif')) and p not in done and \
                        os.path.getmtime(p) >= t0:
                    os.remove(p)
        print(f'plots           skipped (Ctrl-C) after {len(done)} file(s); '
              + ' and '.join(f'`tools/plot {_shown(d)}`' for d, _ in runs)
              + ' draws them', flush=True)
    finally:
        signal.signal(signal.SIGINT, old)


def write_scenario_txt(sc, outdir, header=''):
    """outdir/scenario.txt: every key of the resolved scenario, its value and origin, and for
    a fixed-point value the firmware quantises, the value it runs."""
    with open(os.path.join(outdir, 'scenario.txt'), 'w') as fh:
        fh.write(f'# resolved scenario {sc.name} ({sc.path}); origin of each value on the right;\n'
                 f'# for a fixed-point value the firmware quantises, the value it runs '
                 f'(Q15.16)\n' + header)
        eff = scn.effective_values(sc)
        for k in scn.KEYS:
            note = (f'; the firmware runs {eff[k][0]} ({eff[k][1] * 100:+.3g} % off)'
                    if k in eff else '')
            fh.write(f'{k} = {scn.KEYS[k].format(sc[k])}    # {sc.origin[k]}{note}\n')


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/run', description='Run a scenario: lcm-logger, '
                                 'firmware and sim on a private LCM port; writes DIR/run.lcmlog, '
                                 'DIR/summary.json and plots.',
                                 epilog='Exit status: 0 the run went through, 1 it failed (a '
                                 'process crashed or exited early, blow-up, timeout, Ctrl-C), '
                                 '2 bad input (nothing started). Scenario keys: docs/scenarios.md.')
    ap.add_argument('scenario', help='a name in scenarios/ or a path to a .scn file')
    ap.add_argument('overrides', nargs='*', metavar='key=value', help='override a scenario key')
    ap.add_argument('--out', metavar='DIR', help='output folder (default out/<scenario>-<time>/)')
    ap.add_argument('--no-plot', action='store_true', help='do not draw the plots')
    ap.add_argument('-q', '--quiet', action='store_true', help='no progress lines')
    ap.add_argument('--logger', choices=['auto', 'buslog', 'lcm-logger'], default='auto',
                    help='what records the bus: auto (default) = buslog '
                    '(tools/hctools/buslog.py: unlimited subscription queue, 8 MB socket '
                    'buffer) on both clocks; lcm-logger drops messages beyond liblcm\'s '
                    '30-message subscription queue whenever it is descheduled (lockstep, ~20 k '
                    'messages/s; and realtime on a loaded machine: 517 of 10000 ARM_STATE lost '
                    'in a measured run); published vs logged counts are checked either way')
    ap.add_argument('--make-var', action='append', default=[], metavar='NAME=VALUE',
                    help='a variable of the make command line (`make sim duration=2` passes '
                    'it): a scenario key is applied like key=value, anything else is refused')
    ap.add_argument('--interactive-port', action='store_true',
                    help=f'run on the interactive LCM port {INTERACTIVE_PORT} (environment '
                    f'HC_SPY_PORT), where tools/spy listens, unless another run holds it or '
                    f'something else publishes there (then a private port, as without this '
                    f'flag); `make sim` passes it. lcm_port = N overrides both')
    ap.add_argument('--bus-key', metavar='PATH',
                    help='the bus key file that signs and verifies SIM_CONTROL, WRIST_CONFIG and '
                    'OPERATOR_STOP (default $HC_BUS_KEY, else $XDG_CONFIG_HOME or ~/.config '
                    '/harmonic-compliance/bus.key; generated if missing; docs/signing.md)')
    a = ap.parse_intermixed_args(argv)
    try:
        sc = scn.load(a.scenario, a.overrides, a.make_var)
        scn.lcm_ttl()                   # HC_LCM_TTL: refused outside a private namespace
    except scn.ScenarioError as e:
        print(f'run: error: {e}'.replace('\n', '\nrun: error: '), file=sys.stderr)
        print('run: nothing started (keys and values: docs/scenarios.md)', file=sys.stderr)
        return EXIT_BAD_INPUT
    for w in sc.warnings + scn.quantisation_warnings(sc):
        print(f'run: warning: {w}', file=sys.stderr)
    if sc['sweep']:
        # the scenario is a family of runs (e.g. k_sweep): tools/sweep runs them
        argv = [sys.executable, os.path.join(ROOT, 'tools', 'sweep'), a.scenario,
                *sc['sweep'].split(), *a.overrides]
        if sc['sweep_metric']:
            argv += ['--metric', sc['sweep_metric']]
        if a.out:
            argv += ['--out', a.out]
        print(f"run: {sc.name} is a sweep ({sc['sweep']}): {' '.join(argv[1:])}", flush=True)
        return subprocess.call(argv)
    if a.logger == 'auto':
        a.logger = 'buslog'
    need = [SIM_BIN, FW_BIN] + ([LOGGER_BIN] if a.logger == 'lcm-logger' else [])
    missing = [p for p in need if not os.access(p, os.X_OK)]
    if missing:
        print(f"run: error: missing {', '.join(os.path.relpath(p, ROOT) for p in missing)}; "
              f"build with `make` (or `make deps` for lcm-logger); nothing started",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    try:    # signed messages: the bus key, generated on first use (docs/signing.md)
        key = signing.load_key(a.bus_key, create=True)
    except (signing.BusKeyError, OSError) as e:
        print(f'run: error: --bus-key: {e}; nothing started (docs/signing.md)', file=sys.stderr)
        return EXIT_BAD_INPUT
    if key.created:
        print(f'run: generated the bus key {key.path} (32 random bytes, mode 0600, key id '
              f'{key.id}); SIM_CONTROL, WRIST_CONFIG and OPERATOR_STOP are signed with it',
              file=sys.stderr)
    outdir = _outdir(sc.name, a.out)
    write_scenario_txt(sc, outdir)
    r = Runner(sc, outdir, quiet=a.quiet, logger_kind=a.logger, interactive=a.interactive_port,
               bus_key=key)
    try:
        r.run()
    except Exception as e:   # a bug here must not leave children behind (run() cleaned up)
        r.failures.append(f'tools/run: {type(e).__name__}: {e}')
    s, rl = build_summary(r, sc)
    rigid = None                        # (folder, log) of the wrist_compare repeat
    if sc['wrist'] == 'passive' and sc['wrist_compare'] == 'rigid':
        if r.interrupts:
            s['failures'].append('the rigid repeat (wrist_compare) was not run: interrupted')
            s['ok'] = False
        else:
            rigid = _wrist_compare(s, sc, a, outdir, bus_key=key)
    with open(os.path.join(outdir, 'summary.json'), 'w') as fh:
        json.dump(s, fh, indent=2, sort_keys=False)
        fh.write('\n')
    print_summary(s)
    for n, c in r.children.items():
        if c.proc.returncode not in (0, None) or (n == 'sim' and not s['ok']):
            tail = c.tail()
            if tail:
                print(f'---- last lines of {c.log_path} ({c.exit_desc()})')
                print('\n'.join('  ' + x for x in tail))
    if not a.no_plot:
        todo = [(outdir, rl)] + ([rigid] if rigid is not None else [])
        draw_plots([(d, log) for d, log in todo if log is not None], outdir, quiet=a.quiet)
    print(f'summary         {os.path.join(outdir, "summary.json")}')
    return EXIT_OK if s['ok'] else EXIT_FAILED
