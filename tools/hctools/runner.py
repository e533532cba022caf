"""tools/run: one scenario end to end (lcm-logger, firmware, sim), summary.json, plots.

Process handling: every child runs in its own session (process group), so a Ctrl-C at the
terminal reaches only tools/run, which then stops the children in order; each child also
gets PR_SET_PDEATHSIG=SIGTERM, so even a SIGKILL of tools/run leaves no orphans. A child
that exits early stops the run (failed, with its exit code and the last lines of its log).

Order: logger (until it demonstrably writes), firmware, sim; when the sim publishes its
final SIM_STATUS (or exits) the firmware gets SIGINT and publishes its final
CONTROLLER_STATUS; then the logger gets SIGINT and closes the log.
"""
import argparse
import ctypes
import datetime
import fcntl
import json
import os
import random
import shlex
import signal
import subprocess
import sys
import time

from . import ROOT, use_generated_types
from . import scenario as scn
from . import signing

# HC_SIM_BIN / HC_FIRMWARE_BIN substitute another program (a command, split like a shell
# would) taking the same flags; tools/bench uses this for its reference run.
SIM_CMD = shlex.split(os.environ.get('HC_SIM_BIN') or os.path.join(ROOT, 'build', 'bin', 'sim'))
FW_CMD = shlex.split(os.environ.get('HC_FIRMWARE_BIN') or
                     os.path.join(ROOT, 'build', 'bin', 'firmware'))
SIM_BIN, FW_BIN = SIM_CMD[0], FW_CMD[0]
LOGGER_BIN = os.path.join(ROOT, '.venv', 'lcm', 'bin', 'lcm-logger')
BUSLOG = os.path.join(ROOT, 'tools', 'hctools', 'buslog.py')
PORT_RANGE = (17000, 19999)
# The interactive port: `make sim` (tools/run --interactive-port) runs there when no other run
# holds it and nothing else publishes on it, so a `make spy` started before, during or after
# the run, and left open across runs, watches each one. Tests and sweeps keep private ports.
INTERACTIVE_PORT = int(os.environ.get('HC_SPY_PORT') or 7667)
# --logger lcm-logger: liblcm queues at most 30 received messages per subscription and
# drops silently beyond (see tools/hctools/buslog.py, the default logger); a higher priority
# (nice -10, root only) makes that rarer, not impossible.
LOGGER_NICE = -10
# Both recorders flush their file to the kernel at most LOGGER_FLUSH_MS after an event
# (lcm-logger --flush-interval, its default is 100; buslog --flush-interval): a recorder that
# is killed (SIGKILL) loses at most that much of the bus, and the file reads back up to there.
LOGGER_FLUSH_MS = 50
# On SIGINT lcm-logger discards what its write thread has not written yet: wait until the
# file has stopped growing (a few flush intervals) before stopping it.
LOGGER_QUIET_S = 0.25
LOCK_DIR = '/tmp/hc-lcm-ports'

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _udp_ports_in_use():
    used = set()
    for f in ('/proc/net/udp', '/proc/net/udp6'):
        try:
            with open(f) as fh:
                next(fh)
                for line in fh:
                    local = line.split()[1]
                    used.add(int(local.rsplit(':', 1)[1], 16))
        except (OSError, StopIteration, ValueError, IndexError):
            pass
    return used


def _lock_port(port):
    """An open file holding an exclusive lock for the port, or None if another run has it."""
    os.makedirs(LOCK_DIR, exist_ok=True)
    fd = os.open(os.path.join(LOCK_DIR, f'{port}.lock'), os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def pick_port(rng=None):
    """(port, lock fd): a UDP port in PORT_RANGE no socket on this host has bound and no
    other tools/run holds."""
    rng = rng or random.Random()
    used = _udp_ports_in_use()
    cands = [p for p in range(PORT_RANGE[0], PORT_RANGE[1] + 1) if p not in used]
    rng.shuffle(cands)
    for p in cands[:200]:
        fd = _lock_port(p)
        if fd is not None:
            if p in _udp_ports_in_use():
                os.close(fd)
                continue
            return p, fd
    raise RuntimeError('no free LCM port in %d-%d' % PORT_RANGE)


_libc = None


def _child_setup(parent_pid, nice=0):
    def fn():
        os.setsid()
        if isinstance(nice, tuple):            # ('fifo', priority): real-time scheduling
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(nice[1]))
            except (OSError, AttributeError):
                pass
        elif nice:
            try:
                os.nice(nice)
            except OSError:
                pass
        try:
            global _libc
            if _libc is None:
                _libc = ctypes.CDLL(None, use_errno=True)
            _libc.prctl(1, signal.SIGTERM, 0, 0, 0)   # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
        if os.getppid() != parent_pid:               # parent already gone
            os._exit(1)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    return fn


class Child:
    def __init__(self, name, argv, logdir, env=None, nice=0):
        self.name, self.argv = name, argv
        self.log_path = os.path.join(logdir, f'{name}.log')
        self.logf = open(self.log_path, 'wb')
        self.logf.write(('$ ' + shlex.join(argv) + '\n').encode())
        self.logf.flush()
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=self.logf,
                                     stderr=subprocess.STDOUT, cwd=ROOT, env=env,
                                     preexec_fn=_child_setup(os.getpid(), nice))
        self.pgid = self.proc.pid
        try:
            pol = os.sched_getscheduler(self.proc.pid)
            self.sched = {os.SCHED_FIFO: 'fifo', os.SCHED_OTHER: 'other'}.get(pol, str(pol))
            if pol == os.SCHED_FIFO:
                self.sched += f' {os.sched_getparam(self.proc.pid).sched_priority}'
            else:
                self.sched += f' nice {os.getpriority(os.PRIO_PROCESS, self.proc.pid)}'
        except (OSError, AttributeError):
            self.sched = 'unknown'
        self.t_start = time.monotonic()
        self.t_exit = None
        self.signals = []

    def poll(self):
        rc = self.proc.poll()
        if rc is not None and self.t_exit is None:
            self.t_exit = time.monotonic()
        return rc

    @property
    def running(self):
        return self.poll() is None

    def signal(self, sig):
        if self.running:
            self.signals.append(signal.Signals(sig).name)
            try:
                os.killpg(self.pgid, sig)
            except ProcessLookupError:
                pass

    def kill_group(self):
        """SIGKILL whatever is left of the child's process group (also after it exited)."""
        try:
            os.killpg(self.pgid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        if self.proc.poll() is None:
            try:
                self.proc.wait(2)
            except subprocess.TimeoutExpired:
                pass
        self.poll()

    def tail(self, n=12):
        try:
            with open(self.log_path, 'rb') as fh:
                lines = fh.read().decode(errors='replace').splitlines()
        except OSError:
            return []
        return lines[1:][-n:]

    def exit_desc(self):
        rc = self.proc.returncode
        if rc is None:
            return 'still running'
        if rc < 0:
            return f'killed by {signal.Signals(-rc).name}'
        return f'exit code {rc}'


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


def build_summary(r, sc):
    from . import logread
    s = {'scenario': sc.name, 'scenario_file': os.path.relpath(sc.path, ROOT)
         if os.path.abspath(sc.path).startswith(ROOT) else sc.path,
         'description': sc['description'], 'clock': sc['clock'], 'lcm_url': r.url,
         'log_file': r.log_file, 'logger': r.logger_kind}
    wall = (r.t_sim_end - r.t_sim_start) if (r.t_sim_start and r.t_sim_end) else None
    fs, fc = r.final_sim, r.final_ctrl
    s['ok'] = False
    s['failures'] = list(r.failures)
    s['exit_codes'] = {n: c.proc.returncode for n, c in r.children.items()}
    s['signals_sent'] = {n: c.signals for n, c in r.children.items()}
    s['scheduling'] = {n: c.sched for n, c in r.children.items()}
    rl = None
    if os.path.exists(r.log_file) and os.path.getsize(r.log_file) > 0:
        try:
            rl = logread.read_log(r.log_file)
        except (OSError, ValueError) as e:
            s['failures'].append(f'cannot read the log: {e}')
    # final status messages: from the log (authoritative), else what tools/run saw live
    if rl is not None:
        fs = rl.final_sim_status() or fs
        fc = rl.final_ctrl_status() or fc
    last_c = fc or r.last_ctrl
    last_s = fs or r.last_sim
    s['sim_seconds'] = (last_s.utime / 1e6) if last_s else None
    s['wall_seconds'] = wall
    s['realtime_factor'] = (s['sim_seconds'] / wall) if (wall and s['sim_seconds']) else None
    s['final_controller_status'] = fc is not None
    s['final_sim_status'] = fs is not None
    if last_c:
        s.update({'ticks': last_c.tick, 'deadline_misses': last_c.deadline_misses,
                  'max_tick_us': last_c.max_tick_us, 'tick_period_us': last_c.tick_period_us,
                  'mode_final': last_c.mode_name or logread.MODE_NAMES.get(last_c.mode),
                  'safe_stops': last_c.safe_stops,
                  'stop_reason': logread.STOP_NAMES.get(last_c.stop_reason, str(last_c.stop_reason)),
                  'stop_detail': last_c.stop_detail,
                  'states_received': last_c.states_received,
                  'states_rejected': last_c.states_rejected,
                  'saturations': last_c.saturations})
    if last_s:
        s['sim_status'] = logread.SIM_STATUS_NAMES.get(last_s.status, str(last_s.status))
        s['sim_detail'] = last_s.detail
        s['sim'] = {'physics_steps': last_s.physics_steps, 'physics_hz': last_s.physics_hz,
                    'control_hz': last_s.control_hz, 'lockstep': last_s.lockstep,
                    'realtime_factor': last_s.realtime_factor,
                    'kinetic_energy': last_s.kinetic_energy,
                    'commands_received': last_s.commands_received,
                    'commands_rejected': last_s.commands_rejected,
                    'command_timeouts': last_s.command_timeouts,
                    'overruns': last_s.overruns}
    pub = {}
    for m in (fc, fs):
        if m is not None:
            for chn, n in zip(m.published_channel, m.published_count):
                pub[chn] = pub.get(chn, 0) + int(n)
    s['messages_published'] = pub
    if rl is not None:
        s.update(logread.figures(rl))
    logged = s.get('messages_logged', {})
    s['messages_match'] = bool(pub) and all(logged.get(k, 0) == v for k, v in pub.items())
    if pub and not s['messages_match']:
        lost = {k: v - logged.get(k, 0) for k, v in pub.items() if logged.get(k, 0) != v}
        s['failures'].append(f'the log is incomplete (published - logged per channel: {lost}; '
                             f'recorder {r.logger_kind})')
    s['logger_flush_interval_ms'] = LOGGER_FLUSH_MS
    s['logger_death'] = _logger_death(r) if r.logger_died_wall_us is not None else None
    if s['logger_death']:
        d = s['logger_death']
        s['failures'].append(
            f"the bus recorder died mid-run ({d['exit']}): the log reads back "
            f"{d['log_events']} events up to {d['log_ends_ms_before_death_noticed']} ms before "
            f"its death was noticed (flush interval {LOGGER_FLUSH_MS} ms)"
            + (f", a partly written last event of {d['log_truncated_tail_bytes']} bytes ignored"
               if d['log_truncated_tail_bytes'] else '')
            if d['log_readable'] else f"the bus recorder died mid-run ({d['exit']}) and the log "
            f"does not read back: {d['log_error']}")
    s['scenario_values'] = {k: scn.KEYS[k].format(v) for k, v in sc.as_dict().items()}
    # what the firmware runs where it differs (Q15.16), with the largest relative difference
    s['scenario_effective_values'] = {k: {'value': e, 'relative_difference': rel}
                                      for k, (e, rel) in scn.effective_values(sc).items()}
    _compliance_figures(s, sc, rl, last_c, last_s)
    _field_figures(s, sc, rl, last_c)
    _obstacle_figures(s, sc, last_s)
    _drive_figures(s, last_s)
    _wrist_figures(s, sc, rl)
    _signed_figures(s, r, last_c, last_s)
    s['target'] = sc['target']
    if sc['target'] == 'm3' and r.m3_counts:
        from . import m3ticks
        fig, fails = m3ticks.figures(r.m3_counts, sc['m3_tick_budget'],
                                     last_c.tick if last_c else None)
        s.update(fig)
        s['failures'] += fails
    # verdict
    ec = s['exit_codes']
    s['firmware_killed_at_s'] = r.fw_killed_at
    s['sim_killed_at_s'] = r.sim_killed_at
    _fault_figures(s, r, rl, last_c, last_s)
    for n in ('sim', 'firmware', 'logger'):
        if n == 'firmware' and r.fw_killed_at is not None:
            continue                      # killed on purpose (fault_kill_firmware_at)
        if n == 'sim' and r.sim_killed_at is not None:
            continue                      # killed on purpose (fault_kill_sim_at)
        if n in ec and ec[n] not in (0, None) and not any(n in f for f in s['failures']):
            s['failures'].append(f'{n} {r.children[n].exit_desc()}')
    if last_s and s.get('sim_status') != 'DONE' and r.sim_killed_at is None:
        s['failures'].append(f"sim status {s['sim_status']}: {s['sim_detail']}")
    if 'sim' in ec and fs is None and r.sim_killed_at is None:
        s['failures'].append('no final SIM_STATUS')
    if 'firmware' in ec and fc is None and r.fw_killed_at is None:
        s['failures'].append('no final CONTROLLER_STATUS')
    s['expect'] = sc['expect']
    s['expect_met'], why = _expectation(s, sc['expect'])
    _brake_diagnosis(s, rl)
    _realtime_figures(s, sc)
    if not s['expect_met']:
        if s.get('realtime_starved'):
            why += ('; the run was starved (the realtime line): the host, not necessarily the '
                    'controller; clock=lockstep runs the same scenario without load effects')
        s['failures'].append(f"expected {sc['expect']}: {why}")
    s['ok'] = not s['failures']
    return s, rl


def _brake_diagnosis(s, rl):
    """The latest drive brake episode against the log: the largest wall-clock gaps (as the
    recorder received them) between consecutive ARM_STATE and between consecutive ARM_COMMAND
    in the 10 ms of sim time before it. A sim that was descheduled publishes no state for a
    while and then catches up back to back, without reading the bus between those periods, so
    its drive's watchdog sees no fresh command (a load effect, the firmware on time); a
    firmware that stopped publishing shows as the command gap."""
    s['drive_brake_gaps_ms'] = None
    t = s.get('drive_brake_engaged_s')
    if t is None or rl is None or not len(rl.state.get('utime', [])) or \
            not len(rl.command.get('utime', [])):
        return
    import numpy as np
    out = {}
    for name, m in (('state', rl.state), ('command', rl.command)):
        u, tl = m['utime'] / 1e6, m['t_log'] / 1e3
        a, b = np.searchsorted(u, t - 0.010), np.searchsorted(u, t, side='right')
        out[name] = round(float(np.max(np.diff(tl[max(0, a - 1):b]))), 2) if b - a >= 1 else None
    s['drive_brake_gaps_ms'] = out


# Above this share of ticks late (firmware deadline misses) or of control periods late (sim
# overruns) a real-time run counts as starved: tools/soak's --miss-threshold, the level at which
# "something is clearly wrong, not a shared VM's ordinary noise" (docs/reliability.md).
STARVED_SHARE = 0.01


def _gap_note(g):
    if not g or g.get('state') is None or g.get('command') is None:
        return ''
    who = ('the sim was descheduled (it catches up without reading the bus)'
           if g['state'] > 2 * g['command'] else
           'the firmware\'s commands stopped' if g['command'] > 2 * g['state'] else
           'both (or the recorder) were late')
    return (f"; before it the largest gap between states was {g['state']:.1f} ms, between "
            f"commands {g['command']:.1f} ms: {who}")


def _realtime_figures(s, sc):
    """Real-time runs: was the run starved (its processes not scheduled in time), and the named
    warnings of the verdict (summary.json `warnings`; the run stays OK, the summary says
    `OK with N warning(s)`; docs/scenarios.md "Warnings"):
      - the drive braked by its own watchdog (no fresh command for its timeout) in a run that
        neither expects it (DRIVE_AT_REST) nor injects faults: the plant stopped obeying the
        controller for a while, so its figures are not the controller's alone;
      - a starved run: deadline misses or sim overruns above STARVED_SHARE, a drive watchdog
        brake, or a STATE_TIMEOUT safe stop."""
    s['warnings'] = []
    inj = any(s.get('faults_injected', {}).values())
    if s.get('drive_brake_cause') == 'WATCHDOG' and not inj and s['expect'] != 'DRIVE_AT_REST':
        s['warnings'].append(
            f"the drive braked by its own watchdog at t = {s['drive_brake_engaged_s']:.3f} s "
            f"({s['drive_brake_episodes']} episode(s)): a command came "
            f"{sc['drive_timeout_periods']} or more control periods late, the arm was braked "
            f"instead of controlled" + _gap_note(s.get('drive_brake_gaps_ms'))
            + ('; the firmware\'s deadline misses and the sim\'s overruns are on the realtime '
               'line (a loaded host starves both)' if sc['clock'] == 'realtime' else ''))
    s['realtime_starved'] = None
    if sc['clock'] != 'realtime' or 'ticks' not in s or not s.get('ticks'):
        return
    ticks, misses = s['ticks'], s.get('deadline_misses') or 0
    periods = round((s.get('sim_seconds') or 0) * ((s.get('sim') or {}).get('control_hz') or 0))
    over = (s.get('sim') or {}).get('overruns') or 0
    s['deadline_miss_share'] = misses / ticks
    s['sim_overrun_share'] = over / periods if periods else None
    why = []
    if misses > STARVED_SHARE * ticks:
        why.append(f'{misses / ticks * 100:.2g} % of ticks missed their deadline')
    if periods and over > STARVED_SHARE * periods:
        why.append(f'{over / periods * 100:.2g} % of sim periods overran')
    if s.get('drive_brake_cause') == 'WATCHDOG' and not inj:
        why.append('the drive braked by its watchdog')
    if s.get('stop_reason') == 'STATE_TIMEOUT' and not inj:
        why.append('the firmware stopped on a state timeout')
    s['realtime_starved'] = bool(why)
    s['realtime_starved_why'] = why
    rest = [w for w in why if 'drive' not in w]       # the brake has its own warning
    if rest:
        s['warnings'].append('starved real-time run: ' + '; '.join(rest)
                             + ' (a loaded host; clock=lockstep separates load from the controller)')


def _signed_figures(s, r, last_c, last_s):
    """Signed messages (docs/signing.md): the key used and, per process, how many signed
    messages it accepted and rejected by reason (its final status)."""
    k = getattr(r, 'bus_key', None)
    s['bus_key'] = {'path': k.path, 'key_id': k.id, 'generated': k.created} if k else None
    sm = {}
    for name, m in (('firmware', last_c), ('sim', last_s)):
        if m is not None and hasattr(m, 'signed_rejected'):
            sm[name] = {'accepted': int(m.signed_accepted),
                        'rejected': {why: int(n) for why, n in zip(signing.REASONS,
                                                                   m.signed_rejected)}}
    s['signed_messages'] = sm


def _logger_death(r):
    """What is left of the log of a recorder that died mid-run: events that read back, the
    wall time of the last one against the moment tools/run saw the recorder dead (within one
    pass of its 10 ms loop), a partly written last event."""
    from . import logread
    d = {'exit': r.children['logger'].exit_desc(), 'noticed_wall_us': r.logger_died_wall_us,
         'flush_interval_ms': LOGGER_FLUSH_MS}
    try:
        n, last_us, tail = logread.tail_info(r.log_file)
    except (OSError, ValueError) as e:
        d.update(log_readable=False, log_error=f'{type(e).__name__}: {e}')
        return d
    d.update(log_readable=True, log_events=n, log_last_event_wall_us=last_us,
             log_truncated_tail_bytes=tail,
             log_ends_ms_before_death_noticed=(round((r.logger_died_wall_us - last_us) / 1e3, 1)
                                               if last_us is not None else None))
    return d


def _expectation(s, expect):
    """(met, why not) for the scenario's `expect` key."""
    mode, reason = s.get('mode_final'), s.get('stop_reason')
    stopped = f"the run ended in a safe stop ({reason}: {s.get('stop_detail')})"
    if expect == 'NO_SAFE_STOP':
        return not s.get('safe_stops'), stopped
    if expect in ('AT_GOAL', 'NO_PATH', 'CONTACT'):
        return mode == expect, f'final mode {mode}' + (f' ({reason}: {s.get("stop_detail")})'
                                                       if mode == 'SAFE_STOP' else '')
    if expect == 'DRIVE_AT_REST':
        rest = s.get('rest_after_stop_s')
        return rest is not None, ('the drive never braked' if s.get('drive_brake_engaged_s') is None
                                  else 'the drive braked but the arm was not at rest by the end')
    if expect == 'RECOVERED':
        n = s.get('recovered') or 0
        return (n > 0 and mode != 'SAFE_STOP',
                'no transport safe stop was recovered from' if n == 0 else
                f'recovered {n} time(s) but the run ended in SAFE_STOP ({reason}: '
                f'{s.get("stop_detail")})')
    if expect.startswith('SAFE_STOP:'):
        want = expect.split(':', 1)[1]
        return (mode == 'SAFE_STOP' and reason == want,
                f'final mode {mode}, stop reason {reason}')
    if expect == 'WRIST_IDENTIFIED':
        e = s.get('wrist_At_rel_err')
        if e is None:
            return False, s.get('wrist_identify_detail', 'no identification in the log')
        return e <= s['wrist_tolerance'], (f"wrist_At_rel_err {e:.3g} > wrist_tolerance "
                                           f"{s['wrist_tolerance']:g}")
    if expect in ('CONTACT_STABLE', 'CONTACT_OSCILLATING'):
        if s.get('safe_stops'):
            return False, stopped
        v = s.get('contact_verdict')
        return v == expect.split('_', 1)[1], f'the contact was judged {v}'
    return False, f'unknown expectation {expect}'


def _compliance_figures(s, sc, rl, last_c, last_s):
    """Wall runs: the compensator, the eq. (39) bound and the contact judgement."""
    if last_c is not None:
        s['h0'] = last_c.h0
        s['h_time_constant'] = last_c.h_time_constant
        s['h0_bound'] = last_c.h0_bound if last_c.path_mode else None
        s['h0_bound_t'] = last_c.h0_bound_t if last_c.path_mode else None
        s['h0_satisfies_bound'] = bool(last_c.h0_satisfies_bound) if last_c.path_mode else None
        s['sigma_min_inf_ticks'] = last_c.sigma_min_inf or None
        s['contact_entries'] = last_c.contact_entries
    if last_s is not None:
        s['max_penetration_m'] = last_s.max_penetration
        s['contact_steps'] = last_s.contact_steps
    if sc['wall_position'] is None or rl is None:
        return
    from . import contact
    s['wall_normal'] = list(sc.wall_normal())
    s.update(contact.judge(rl, sc.wall_normal(), sc['judge_window'], sc['contact_force'][0],
                           sc['contact_force'][1]))


def field_verdict(s):
    """One phrase for a field run's goal: the final mode, and a goal left before the end."""
    if s.get('reached_goal'):
        return 'reached the goal'
    if s.get('no_path'):
        return 'NO PATH'
    if s.get('time_to_goal_s') is not None:
        return (f"reached the goal at t = {s['time_to_goal_s']:.2f} s, then left it "
                f"(final mode {s.get('mode_final')})")
    return 'goal not reached'


def _field_figures(s, sc, rl, last_c):
    """Field runs (harmonic velocity control): goal, path, contact, learning, the field."""
    if not sc.field_mode():
        return
    import numpy as np
    from . import logread
    s['reached_goal'] = s.get('mode_final') == 'AT_GOAL'
    s['no_path'] = s.get('mode_final') == 'NO_PATH'
    s['time_to_goal_s'] = None
    s['path_length_rad'] = None
    if rl is not None and len(rl.command['mode']):
        at = np.flatnonzero(rl.command['mode'] == 3)
        if len(at):
            s['time_to_goal_s'] = round(float(rl.command['utime'][at[0]]) / 1e6, 4)
        th = rl.state['theta']
        ok = np.isfinite(th).all(axis=1)
        if ok.sum() > 1:
            s['path_length_rad'] = round(float(np.sum(np.linalg.norm(np.diff(th[ok], axis=0),
                                                                     axis=1))), 4)
        te = rl.state['tau_ext']
        if len(te):
            s['max_tau_ext_Nm'] = round(float(np.nanmax(np.linalg.norm(te, axis=1))), 4)
            # where the contacts were: the end point's distance to the nearest box while the
            # sensed external torque is above the contact threshold (2 N m), the median over
            # those samples. A contact at the end point keeps it within about the link radius
            # (0.03 m: link 2's capsule covers the 0.02 m tool sphere); several centimetres
            # mean a link body touched
            boxes = list(sc['obstacles']) + list(sc['hidden_obstacles'])
            inc = (np.linalg.norm(te, axis=1) > 2.0) & ok
            s['end_point_clearance_in_contact_m'] = None
            if boxes and inc.any():
                from .scenario import ARM_L1, ARM_L2
                t = th[inc]
                tip = np.stack([ARM_L1 * np.cos(t[:, 0]) + ARM_L2 * np.cos(t[:, 0] + t[:, 1]),
                                ARM_L1 * np.sin(t[:, 0]) + ARM_L2 * np.sin(t[:, 0] + t[:, 1])], 1)
                dmin = np.full(len(tip), np.inf)
                for b in boxes:
                    dx = np.maximum(np.maximum(b[0] - tip[:, 0], 0.0), tip[:, 0] - b[2])
                    dy = np.maximum(np.maximum(b[1] - tip[:, 1], 0.0), tip[:, 1] - b[3])
                    dmin = np.minimum(dmin, np.hypot(dx, dy))
                s['end_point_clearance_in_contact_m'] = round(float(np.median(dmin)), 4)
    if last_c is not None and last_c.field_mode:
        s['final_phi'] = last_c.phi
        s['field_status_final'] = {0: 'OK', 1: 'NO_PATH', 2: 'IN_OBSTACLE', 3: 'AT_GOAL',
                                   4: 'OUTSIDE'}.get(last_c.field_status, str(last_c.field_status))
        s['contacts_sensed'] = last_c.contacts
        s['equipotential_ticks'] = last_c.equipotential_ticks
        s['singular_ticks'] = last_c.singular_ticks
        s['side_flips'] = last_c.side_flips
        s['virtual_blocks'] = last_c.virtual_blocks
        s['learned_cells'] = last_c.learned_cells
        s['field_residual'] = last_c.field_residual
        s['relax_budget'] = last_c.relax_budget
        s['relax_work_max'] = last_c.relax_work_max
        s['relax_ticks'] = last_c.relax_ticks
        s['max_tick_relax_us'] = last_c.max_tick_relax_us
        if last_c.relax_work_max > last_c.relax_budget:
            s['failures'].append(f'a tick spent {last_c.relax_work_max} cell visits on the field, '
                                 f'more than relax_budget = {last_c.relax_budget}')
    f = rl.final_field() if rl is not None else None
    if f is not None:
        s['field_cells'] = [f.rows, f.cols]
        s['learned_cells_logged'] = f.n_learned
DRIVE_CAUSES = {0: None, 1: 'WATCHDOG', 2: 'REQUEST'}


FW_REJECT_FIELDS = ('duplicate', 'stale', 'time', 'invalid', 'frozen', 'malformed')
SIM_REJECT_FIELDS = ('duplicate', 'stale', 'invalid', 'malformed')


def _fault_figures(s, r, rl, last_c, last_s):
    """Fault injection (docs/faults.md): what was injected (the sim's counts by window kind,
    the kills), what each process refused by reason, the worst watchdog latency, recoveries and
    the reference jump at them (from the log: the first command after a SAFE_STOP run whose
    mode is not SAFE_STOP, |theta_d - theta| of the state it answers)."""
    import numpy as np
    inj = {}
    if last_s is not None:
        inj.update({n: int(c) for n, c in zip(last_s.fault_name, last_s.fault_count)})
    if r.fw_killed_at is not None:
        inj['kill_firmware'] = 1
    if r.sim_killed_at is not None:
        inj['kill_sim'] = 1
    s['faults_injected'] = inj
    rej = {}
    if last_c is not None:
        rej['firmware'] = {k: int(getattr(last_c, 'rejected_' + k)) for k in FW_REJECT_FIELDS}
    if last_s is not None:
        rej['sim'] = {k: int(getattr(last_s, 'commands_rejected_' + k)) for k in SIM_REJECT_FIELDS}
    s['rejected_messages'] = rej
    timeout_stop = last_c is not None and last_c.stop_latency_ticks > 0
    s['safe_stop_latency_ticks'] = int(last_c.stop_latency_ticks) if timeout_stop else None
    s['recovered'] = int(last_c.recoveries) if last_c is not None else 0
    s['recover_states'] = int(last_c.recover_states) if last_c is not None else None
    s['reference_jump_avoided_rad'] = (float(last_c.ref_jump_avoided)
                                       if last_c is not None and last_c.recoveries else None)
    s['max_reference_jump_rad'] = None
    if rl is None or not len(rl.command.get('mode', [])) or not s['recovered']:
        return
    cm, st = rl.command, rl.state
    theta_of = {int(q): i for i, q in enumerate(st['seq'].tolist())}
    mode = cm['mode']
    worst = None
    for k in range(1, len(mode)):
        if mode[k - 1] == 5 and mode[k] != 5:
            i = theta_of.get(int(cm['state_seq'][k]))
            if i is None:
                continue
            j = float(np.max(np.abs(cm['theta_d'][k] - st['theta'][i])))
            worst = j if worst is None else max(worst, j)
    s['max_reference_jump_rad'] = worst


def _drive_figures(s, last_s):
    """The servo drive's latest braking episode (sim_drive.h), ground truth from the last
    SIM_STATUS: when it began (sim time) and why, the joint rates then, when every
    |theta_dot| fell below 1e-3 rad/s (rest) and the angle travelled while braking (to rest,
    or to the release when fresh commands ended the episode first). Null fields
    when the drive never braked (or no SIM_STATUS arrived)."""
    s['drive_brake_episodes'] = last_s.drive_brake_episodes if last_s else None
    ep = last_s is not None and last_s.drive_brake_episodes > 0
    s['drive_brake_engaged_s'] = last_s.drive_brake_t if ep else None
    s['drive_brake_cause'] = DRIVE_CAUSES.get(last_s.drive_brake_cause) if ep else None
    s['drive_braking_at_end'] = bool(last_s.drive_braking) if ep else None
    s['drive_rate_at_brake_rad_s'] = list(last_s.drive_rate_at_brake) if ep else None
    rest = ep and last_s.drive_rest_t >= 0.0
    s['rest_after_stop_s'] = (last_s.drive_rest_t - last_s.drive_brake_t) if rest else None
    s['drive_stop_angle_rad'] = list(last_s.drive_stop_angle) if ep else None


OBSTACLE_FIELDS = ('min_clearance_m', 'contacts', 'max_contact_force_N', 'links_touched',
                   'hidden_touched')


def _obstacle_figures(s, sc, last_s):
    """Obstacle ground truth from the last SIM_STATUS (the final one when there is one):
    always present, null when the scenario has no obstacles (or no SIM_STATUS arrived)."""
    for k in OBSTACLE_FIELDS:
        s[k] = None
    if not sc.has_obstacles() or last_s is None:
        return
    s['min_clearance_m'] = last_s.min_clearance
    s['contacts'] = last_s.obstacle_contacts
    s['max_contact_force_N'] = last_s.max_obstacle_force
    s['links_touched'] = [bool(x) for x in last_s.link_touched]
    s['hidden_touched'] = bool(last_s.hidden_touched)


# planar block of the 6 x 6 task accommodation: x, y, rotation about z
WRIST_PLANAR = (0, 1, 5)


def wrist_rel_err(meas, cmd):
    """Largest |meas - cmd| relative to the largest |cmd| of its block (translation 3 x 3,
    rotation 3 x 3, the coupling blocks relative to the geometric mean of the two)."""
    import numpy as np
    meas, cmd = np.asarray(meas, float), np.asarray(cmd, float)
    mt = np.abs(cmd[:3, :3]).max() or 1.0
    mr = np.abs(cmd[3:, 3:]).max() or 1.0
    scale = np.empty((6, 6))
    scale[:3, :3], scale[3:, 3:] = mt, mr
    scale[:3, 3:] = scale[3:, :3] = np.sqrt(mt * mr)
    return float(np.max(np.abs(meas - cmd) / scale))


def _wrist_figures(s, sc, rl):
    """Passive wrist runs: the damper design in force and the identification."""
    if sc['wrist'] != 'passive':
        return
    import numpy as np
    s['wrist'] = 'passive'
    s['wrist_tolerance'] = sc['wrist_tolerance']
    cfg = rl.wrist_config if rl is not None else None
    st = rl.wrist_state[-1] if rl is not None and rl.wrist_state else None
    s['wrist_config_published'] = cfg is not None
    s['wrist_config_seq_acknowledged'] = st.config_seq if st is not None else None
    if cfg is None:
        s['wrist_identify_detail'] = ('no WRIST_CONFIG in the log: the firmware refused the '
                                      'requested accommodation (firmware.log says why)')
        return
    cmd = np.array(cfg.at)
    s['wrist_center'] = list(cfg.center)
    s['wrist_dampers'] = {'own': list(cfg.own), 'parallel': [list(r) for r in cfg.parallel],
                          'cross': [list(r) for r in cfg.cross]}
    s['wrist_Aj'] = [list(r) for r in cfg.aj]
    p = list(WRIST_PLANAR)
    s['wrist_At_commanded'] = {'planar': cmd[np.ix_(p, p)].tolist(), 'full': cmd.tolist()}
    if st is None:
        s['wrist_identify_detail'] = 'no WRIST_STATE in the log'
        return
    s['wrist_end_stop_steps'] = st.end_stop_steps
    s['wrist_At_realised'] = np.array(st.at_realised).tolist()
    if st.identify != 3:
        s['wrist_identify_detail'] = ('identification off (wrist_identify = off)' if st.identify == 0
                                      else f'identification not finished (state {st.identify})')
        return
    meas = np.array(st.at_measured)
    s['wrist_At_measured'] = {'planar': meas[np.ix_(p, p)].tolist(), 'full': meas.tolist()}
    s['wrist_push'] = list(st.push)
    s['wrist_At_rel_err'] = wrist_rel_err(meas, cmd)
    # the planar block alone: x, y against the translational scale, theta_z the rotational one
    e = np.abs(meas - cmd)
    mt, mr = np.abs(cmd[:3, :3]).max() or 1.0, np.abs(cmd[3:, 3:]).max() or 1.0
    sc3 = np.array([[mt, mt, np.sqrt(mt * mr)], [mt, mt, np.sqrt(mt * mr)],
                    [np.sqrt(mt * mr), np.sqrt(mt * mr), mr]])
    s['wrist_At_rel_err_planar'] = float(np.max(e[np.ix_(p, p)] / sc3))
    s['wrist_At_diag_rel_err'] = (np.abs(np.diag(meas) - np.diag(cmd)) / np.abs(np.diag(cmd))).tolist()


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


def _fmt_pair(v, fmt='{:.4f}'):
    return 'n/a' if v is None else ', '.join(fmt.format(x) if x is not None else 'nan' for x in v)


def print_summary(s):
    print('---- summary ' + '-' * 50)
    where = ', on the M3 in QEMU' if s.get('target') == 'm3' else ''
    nw = len(s.get('warnings') or [])
    print(f"scenario        {s['scenario']} ({s['clock']}{where})   "
          f"{'OK' if s['ok'] else 'FAILED'}"
          + (f" with {nw} warning(s)" if nw else ''))
    if s.get('sim_seconds') is not None and s.get('wall_seconds'):
        print(f"time            {s['sim_seconds']:.3f} s simulated in {s['wall_seconds']:.3f} s "
              f"wall (x{s['realtime_factor']:.2f} real time)")
    if 'ticks' in s:
        if s.get('target') == 'm3':
            from . import m3ticks
            line = m3ticks.summary_line(s)
            if line:
                print(line)
        tick = ('tick time on the M3: the m3 line' if s.get('target') == 'm3'
                else f"max tick {s['max_tick_us']} us")
        print(f"firmware        {s['ticks']} ticks, {s['deadline_misses']} deadline misses, "
              f"{tick}, final mode {s['mode_final']}, "
              f"{s['safe_stops']} safe stop(s), stop reason {s['stop_reason']}"
              + (f" ({s['stop_detail']})" if s.get('stop_detail') else '')
              + (f", first SAFE_STOP command at t = {s['first_safe_stop_s']:.3f} s"
                 if s.get('first_safe_stop_s') is not None else ''))
    if 'sim_status' in s:
        sim = s['sim']
        late = (f"{sim['command_timeouts']} lockstep waits timed out" if s['clock'] == 'lockstep'
                else f"{sim.get('overruns', 0)} overruns (periods finished after their deadline)")
        print(f"sim             {s['sim_status']}" + (f" ({s['sim_detail']})" if s['sim_detail'] else '')
              + f", {sim['commands_received']} commands received, {late}")
    if s.get('realtime_starved') is not None:
        sched = s.get('scheduling') or {}
        pol = ', '.join(f'{n} {sched[n]}' for n in ('firmware', 'sim') if n in sched)
        ov = s.get('sim_overrun_share')
        brakes = (f"drive watchdog brake {s['drive_brake_episodes']} episode(s)"
                  if s.get('drive_brake_cause') == 'WATCHDOG' else 'no drive watchdog brake')
        counts = (f"{s['deadline_misses']} deadline misses ({s['deadline_miss_share'] * 100:.2g} % "
                  f"of ticks), {s['sim'].get('overruns', 0)} sim overruns"
                  + (f" ({ov * 100:.2g} % of periods)" if ov is not None else '') + f", {brakes}")
        verdict = ('STARVED (the processes were not scheduled in time): ' + counts
                   + '; the figures show the host\'s load as well as the controller'
                   if s['realtime_starved'] else
                   f"kept real time (late work within {STARVED_SHARE * 100:g} %): {counts}")
        print(f"realtime        {verdict}; scheduling {pol}")
    sm = s.get('signed_messages') or {}
    if any(v['accepted'] or any(v['rejected'].values()) for v in sm.values()):
        print('signed          ' + '; '.join(
            f"{n} {v['accepted']} accepted, {sum(v['rejected'].values())} rejected"
            + (' (' + ', '.join(f'{w} {c}' for w, c in v['rejected'].items() if c) + ')'
               if any(v['rejected'].values()) else '') for n, v in sm.items()))
    mrad = lambda v: None if v is None else [None if x is None else x * 1e3 for x in v]
    print(f"tracking        rms {_fmt_pair(mrad(s.get('tracking_rms_rad')), '{:.3g}')} mrad, "
          f"max {_fmt_pair(mrad(s.get('max_tracking_err_rad')), '{:.3g}')} mrad (joints 1, 3; "
          f"{s.get('tracking_samples', 0)} samples)")
    pub, logd = s['messages_published'], s.get('messages_logged', {})
    chans = sorted(set(pub) | set(logd))
    print('messages        ' + '; '.join(f"{c} {pub.get(c, '-')}/{logd.get(c, 0)}" for c in chans)
          + '  (published/logged)' + ('' if s['messages_match'] else '  MISMATCH'))
    if s.get('h0_bound') is not None:
        print(f"compliance      H0 {s['h0']:.6g} m/N, eq. (39) bound {s['h0_bound']:.4g} m/N "
              f"(inf sigma_min(J Kp^-1 J^T) along the path; {s['sigma_min_inf_ticks'] or 0:.4g} "
              f"over the ticks): H0 {'satisfies' if s['h0_satisfies_bound'] else 'violates'} "
              f"the bound")
    if s.get('contact_verdict') is not None or s.get('normal_force_max_N') is not None:
        mean, pp = s.get('normal_force_mean_N'), s.get('normal_force_pp_N')
        w = s.get('judge_window_s') or [None, None]
        win = f"{w[0]:.2f}-{w[1]:.2f} s" if w[0] is not None else 'n/a'
        print(f"contact         {s.get('contact_verdict')}: normal force over {win} mean "
              + (f"{mean:.2f} N, peak-to-peak {pp:.3f} N" if mean is not None else 'n/a')
              + f"; lost {s.get('contact_lost_count')} time(s), max penetration "
              + (f"{s['max_penetration_m'] * 1e3:.3f} mm" if s.get('max_penetration_m') is not None
                 else 'n/a'))
    if 'reached_goal' in s:
        ttg = s.get('time_to_goal_s')
        print(f"field           {field_verdict(s)}"
              + (f" at t = {ttg:.2f} s" if ttg is not None and s['reached_goal'] else '')
              + f", path {s.get('path_length_rad') or 0:.3f} rad, final phi {s.get('final_phi', 0):.3g}; "
              f"contact sensed {s.get('contacts_sensed', 0)} time(s), equipotential "
              f"{s.get('equipotential_ticks', 0)} ticks ({s.get('singular_ticks', 0)} singular), "
              f"{s.get('learned_cells', 0)} learned cell(s); relaxation at most "
              f"{s.get('relax_work_max', 0)} of {s.get('relax_budget', 0)} cell visits per tick")
    if s.get('drive_brake_engaged_s') is not None:
        rest = (f"at rest {s['rest_after_stop_s']:.3f} s later" if s['rest_after_stop_s'] is not None
                else 'released by fresh commands before it was at rest'
                if s.get('drive_braking_at_end') is False else 'not at rest by the end')
        w, a = s['drive_rate_at_brake_rad_s'], s['drive_stop_angle_rad']
        print(f"drive           braked by {s['drive_brake_cause']} at t = "
              f"{s['drive_brake_engaged_s']:.3f} s from {w[0]:.3f}, {w[1]:.3f} rad/s, {rest}, "
              f"stopping angle {a[0] * 1e3:.1f}, {a[1] * 1e3:.1f} mrad "
              f"({s['drive_brake_episodes']} episode(s))")
    rej = s.get('rejected_messages') or {}
    refused = {p: {k: n for k, n in r.items() if n} for p, r in rej.items()}
    if s.get('faults_injected') or any(refused.values()) or s.get('recovered'):
        inj = ', '.join(f'{k} {n}' for k, n in s.get('faults_injected', {}).items()) or 'none'
        ref = '; '.join(f"{p} " + (', '.join(f'{k} {n}' for k, n in r.items()) or 'none')
                        for p, r in refused.items())
        lat = s.get('safe_stop_latency_ticks')
        jump = s.get('max_reference_jump_rad')
        print(f"faults          injected: {inj}; refused: {ref}"
              + (f"; watchdog stop {lat} tick(s) after the timeout" if lat is not None else '')
              + (f"; recovered {s['recovered']}x, reference jump {jump * 1e3:.4f} mrad"
                 if s.get('recovered') and jump is not None else ''))
    if s.get('min_clearance_m') is not None:
        lt = s['links_touched']
        print(f"obstacles       min clearance {s['min_clearance_m'] * 1e3:.2f} mm, "
              f"{s['contacts']} contact(s), max force {s['max_contact_force_N']:.2f} N, "
              f"touched: link 1 {'yes' if lt[0] else 'no'}, link 2 {'yes' if lt[1] else 'no'}, "
              f"hidden box {'yes' if s['hidden_touched'] else 'no'}")
    if s.get('wrist') == 'passive':
        if s.get('wrist_At_rel_err') is not None:
            dc = [s['wrist_At_commanded']['full'][i][i] for i in range(6)]
            dm = [s['wrist_At_measured']['full'][i][i] for i in range(6)]
            # the accommodation's diagonal: translations x, y, z in m/(N s), rotations in
            # rad/(N m s) (the wrist_task key's units)
            print('wrist           A_t diag [x, y, z m/(N s); rx, ry, rz rad/(N m s)] commanded '
                  + ' '.join(f'{x:.5g}' for x in dc)
                  + '; measured ' + ' '.join(f'{x:.5g}' for x in dm)
                  + f"; rel err {s['wrist_At_rel_err']:.3g} (tolerance {s['wrist_tolerance']:g})")
        else:
            print(f"wrist           passive, {s.get('wrist_identify_detail', 'no identification')}")
    for name in ('passive', 'rigid'):
        c = s.get('wrist_contact_' + name)
        if c:
            mean, pp = c.get('normal_force_mean_N'), c.get('normal_force_pp_N')
            print(f"wrist {name:8s}  contact {c.get('contact_verdict')}"
                  + (f" ({c['clock']})" if c.get('clock') else '')
                  + (f", normal force mean {mean:.2f} N, peak-to-peak {pp:.3f} N" if mean is not None else '')
                  + f"; expect {c['expect']}: {'met' if c['expect_met'] else 'NOT met'}")
    print(f"expect          {s['expect']}: {'met' if s['expect_met'] else 'NOT met'}")
    print(f"log             {s['log_file']}")
    for w in s.get('warnings') or []:
        print(f'WARNING: {w}')
    for f in s['failures']:
        print(f'FAILED: {f}')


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
