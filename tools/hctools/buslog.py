"""buslog: record every message on an LCM bus into an lcm-logger format log file.

    .venv/bin/python -m hctools.buslog --lcm-url URL FILE      (from tools/; tools/run uses it)

Why not lcm-logger: liblcm queues at most 30 received messages per subscription (its
default; lcm-logger has no flag to raise it) and silently drops the rest when its main
loop is late. In lockstep the bus carries ~20 k messages/s, and on a 2-core machine
lcm-logger lost tens of messages in one run out of several, even at SCHED_FIFO; it also
discards what its write thread has not written yet when it gets SIGINT. This logger
subscribes with an unlimited queue, a kernel receive buffer of 8 MB, and on
SIGINT/SIGTERM keeps draining until the bus has been quiet for 0.2 s, then closes the file.
The file is read by lcm.EventLog, lcm-logplayer and lcm-spy like any lcm-logger log.
Time stamps are the wall time (microseconds) at which this process handled the message.

Flush interval (--flush-interval, default 50 ms, as tools/run gives lcm-logger): the events
are written by this process (the lcm-logger format, below) through a buffered file that is
flushed to the kernel at most that long after an event was written, also when the bus goes
quiet. A SIGKILL (nothing runs on it) then loses at most the events of the last flush
interval (plus what liblcm had received and not yet handed over); what was flushed is in the
file, and a partly written last event is ignored by every reader (lcm.EventLog stops there).
lcm.EventLog's own writer never flushes before close.
"""
import argparse
import os
import signal
import struct
import sys
import time

import lcm

READY_LINE = 'buslog: listening'
QUIET_S = 0.2
FLUSH_MS = 50
# lcm-logger's event record: magic, event number, time stamp (us), channel length, data length
_HEAD = struct.Struct('>IqqII')
_MAGIC = 0xEDA1DA01


class LogWriter:
    """An lcm-logger format file, flushed at most flush_ms after each event."""

    def __init__(self, path, flush_ms):
        self.fh = open(path, 'wb')
        self.n = 0
        self.flush_s = flush_ms / 1e3
        self.dirty_since = None
        self._names = {}

    def write_event(self, utime, channel, data):
        ch = self._names.get(channel)
        if ch is None:
            ch = self._names[channel] = channel.encode()
        self.fh.write(_HEAD.pack(_MAGIC, self.n, utime, len(ch), len(data)) + ch + data)
        self.n += 1
        now = time.monotonic()
        if self.dirty_since is None:
            self.dirty_since = now
        elif now - self.dirty_since >= self.flush_s:
            self.fh.flush()
            self.dirty_since = None

    def flush_if_due(self):
        if self.dirty_since is not None and time.monotonic() - self.dirty_since >= self.flush_s:
            self.fh.flush()
            self.dirty_since = None

    def close(self):
        self.fh.close()


def main(argv=None):
    ap = argparse.ArgumentParser(prog='buslog', description=__doc__.split('\n')[0])
    ap.add_argument('--lcm-url', required=True)
    ap.add_argument('--flush-interval', type=float, default=FLUSH_MS, metavar='MS',
                    help=f'flush the file at most MS ms after an event (default {FLUSH_MS})')
    ap.add_argument('file')
    a = ap.parse_args(argv)
    url = a.lcm_url
    if url.startswith('udpm://') and 'recv_buf_size' not in url:
        url += ('&' if '?' in url else '?') + 'recv_buf_size=8388608'
    if not 0 < a.flush_interval <= 10000:
        ap.error(f'--flush-interval {a.flush_interval:g}: allowed 0 < MS <= 10000')
    log = LogWriter(a.file, a.flush_interval)
    lc = lcm.LCM(url)
    n = [0]
    first = [True]

    def on_msg(channel, data):
        log.write_event(int(time.time() * 1e6), channel, data)
        n[0] += 1
        if first[0]:
            first[0] = False
            print(f'{READY_LINE} (first message on {channel})', file=sys.stderr, flush=True)

    sub = lc.subscribe('.*', on_msg)
    sub.set_queue_capacity(0)          # unlimited
    stop = [None]

    def on_signal(signum, frame):
        stop[0] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    print(f'buslog: {url} -> {a.file}', file=sys.stderr, flush=True)
    wait_ms = max(1, int(min(100, a.flush_interval / 2)))
    while stop[0] is None:
        try:
            lc.handle_timeout(wait_ms)
        except OSError:      # EINTR from the signal
            pass
        log.flush_if_due()    # a quiet bus: the last events reach the file in time
    quiet_since = time.monotonic()
    while time.monotonic() - quiet_since < QUIET_S:
        try:
            if lc.handle_timeout(20) > 0:
                quiet_since = time.monotonic()
        except OSError:
            pass
    log.close()
    t = os.times()       # CPU seconds of this process (make bench's wall-clock split)
    print(f'buslog: {n[0]} messages written, stopped by {signal.Signals(stop[0]).name}; '
          f'cpu {t.user + t.system:.3f} s (user {t.user:.3f}, system {t.system:.3f})',
          file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
