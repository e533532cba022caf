"""The run's child processes (logger, firmware, sim): each in its own session (process group),
with PR_SET_PDEATHSIG=SIGTERM so that even a SIGKILL of tools/run leaves no orphans, its
output in DIR/<name>.log, the signals it was sent and how it ended."""
import ctypes
import os
import shlex
import signal
import subprocess
import time

from . import ROOT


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
