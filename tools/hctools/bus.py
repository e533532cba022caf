"""The run's bus: its LCM port (picked free and locked against other runs, or the interactive
one) and the bus recorder's settings (tools/hctools/buslog.py or lcm-logger).

A port counts as free when no socket on this host has bound it (/proc/net/udp) and no other
tools/run holds its lock file in LOCK_DIR; the lock lives as long as the run holds the fd.
"""
import fcntl
import os
import random

from . import ROOT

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
