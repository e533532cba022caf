"""Killing the bus recorder mid-run (SIGKILL, nothing runs on it) loses at most its flush
interval, the log still reads back, and the run says FAILED with the recorder's death and
what is left of the log, never OK with a silently short log.

Both recorders tools/run knows: lcm-logger 1.5.3 (--flush-interval=50, set explicitly by
tools/run; its default is 100 ms) and buslog (the default, --flush-interval 50). Real-time
clock: the flush interval is wall time, and a real-time run keeps publishing at 1 kHz while
the recorder dies. The kill comes from outside, as a crash or an OOM kill would: this test
finds the recorder among tools/run's children and sends it SIGKILL once the log holds about
a second of the run.

The bound checked: the last event that reads back was received no earlier than the kill
minus the flush interval minus SCHED_ALLOWANCE_MS, the time a descheduled writer thread on
a loaded 2-core machine may add before it gets to its next flush. Measured here (unloaded):
the log ends 3-10 ms before the kill.
"""
import json
import os
import signal
import subprocess
import sys
import time
import unittest

import itutil

sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))
from hctools.soak import descendants  # noqa: E402

SCHED_ALLOWANCE_MS = 50.0
KILL_AFTER_BYTES = 350_000       # about a second of free_space traffic (350 kB/s)


def _cmdline(pid):
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as fh:
            return fh.read().split(b'\0')
    except OSError:
        return []


class LoggerKill(unittest.TestCase):
    def _kill_run(self, logger, marker):
        itutil.lo_route()
        out = os.path.join(itutil.IT_DIR, f'logger_kill_{logger}')
        log = os.path.join(out, 'run.lcmlog')
        if os.path.exists(log):
            os.remove(log)
        argv = [itutil.PY, itutil.RUN, 'free_space', 'clock=realtime', 'duration=6',
                'expect=NO_SAFE_STOP', *itutil.RT_SLACK, '--logger', logger, '--out', out, '-q', '--no-plot']
        p = subprocess.Popen(argv, cwd=itutil.ROOT, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
        pid, t_kill = None, None
        try:
            end = time.monotonic() + 60
            while time.monotonic() < end and p.poll() is None:
                if pid is None:
                    for c in descendants(p.pid):
                        cl = _cmdline(c)
                        if log.encode() in cl and any(marker in x for x in cl):
                            pid = c
                if pid is not None and os.path.exists(log) and \
                        os.path.getsize(log) >= KILL_AFTER_BYTES:
                    os.kill(pid, signal.SIGKILL)
                    t_kill = time.time()
                    break
                time.sleep(0.005)
            stdout, _ = p.communicate(timeout=120)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
        self.assertIsNotNone(t_kill, f'the recorder ({logger}) was not found or the run ended '
                             f'first (pid {pid})')
        with open(os.path.join(out, 'summary.json')) as fh:
            summary = json.load(fh)
        return p.returncode, stdout, summary, log, t_kill

    def _check(self, logger, marker):
        rc, stdout, s, log, t_kill = self._kill_run(logger, marker)
        why = f'rc={rc}\n{stdout[-3000:]}'
        # the run says what happened
        self.assertEqual(rc, 1, why)
        self.assertFalse(s['ok'], why)
        self.assertEqual(s['exit_codes']['logger'], -signal.SIGKILL, why)
        death = s['logger_death']
        self.assertIsNotNone(death, why)
        self.assertEqual(death['exit'], 'killed by SIGKILL')
        self.assertTrue(any('recorder died mid-run (killed by SIGKILL)' in f
                            for f in s['failures']), s['failures'])
        self.assertIn('recorder died mid-run', stdout)
        self.assertFalse(s['messages_match'], 'a short log must not match the published counts')
        self.assertEqual(s['logger_flush_interval_ms'], 50)
        # the log reads back, every message from the first one on, without a gap
        self.assertTrue(death['log_readable'], death)
        rl = itutil.logread.read_log(log)
        self.assertEqual(sum(rl.counts.values()), death['log_events'])
        for ch in ('state', 'command'):
            seq = getattr(rl, ch)['seq'].tolist()
            self.assertGreater(len(seq), 500, f'{ch}: {len(seq)} messages before the kill')
            self.assertEqual(seq, list(range(len(seq))), f'{ch}: a gap in the log')
        # ... up to within the flush interval of the kill
        lost_ms = (t_kill * 1e6 - death['log_last_event_wall_us']) / 1e3
        bound = s['logger_flush_interval_ms'] + SCHED_ALLOWANCE_MS
        self.assertLessEqual(lost_ms, bound, f'{logger}: the log ends {lost_ms:.1f} ms before '
                             f'the kill, more than {bound:g} ms')
        print(f'\n  {logger}: killed after {death["log_events"]} events; the log ends '
              f'{lost_ms:.1f} ms before the kill (flush interval '
              f'{s["logger_flush_interval_ms"]} ms), partial tail '
              f'{death["log_truncated_tail_bytes"]} bytes; published - logged '
              f'{ {k: v - s["messages_logged"].get(k, 0) for k, v in s["messages_published"].items()} }',
              flush=True)

    def test_lcm_logger_sigkill(self):
        self._check('lcm-logger', b'lcm-logger')

    def test_buslog_sigkill(self):
        self._check('buslog', b'buslog.py')


if __name__ == '__main__':
    unittest.main()
