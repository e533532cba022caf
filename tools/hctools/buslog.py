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
"""
import argparse
import os
import signal
import sys
import time

import lcm

READY_LINE = 'buslog: listening'
QUIET_S = 0.2


def main(argv=None):
    ap = argparse.ArgumentParser(prog='buslog', description=__doc__.split('\n')[0])
    ap.add_argument('--lcm-url', required=True)
    ap.add_argument('file')
    a = ap.parse_args(argv)
    url = a.lcm_url
    if url.startswith('udpm://') and 'recv_buf_size' not in url:
        url += ('&' if '?' in url else '?') + 'recv_buf_size=8388608'
    log = lcm.EventLog(a.file, 'w', overwrite=True)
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
    while stop[0] is None:
        try:
            lc.handle_timeout(100)
        except OSError:      # EINTR from the signal
            pass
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
