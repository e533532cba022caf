"""tools/soak: a short soak passes with its figures in soak.json, and its checker fails a log
with one message taken out (a sequence gap and a drop) or one message doubled.

The short run (free_space, 4 s of the real-time clock) is the soak's plumbing, not a soak:
`make soak` is the long run. The checker cases rewrite that run's log and call the soak's
analysis on it, as it runs on a real log.
"""
import json
import os
import shutil
import subprocess
import sys
import unittest

import itutil

sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))
from hctools import soak  # noqa: E402

OUT = os.path.join(itutil.IT_DIR, 'soak')


def _rewrite(src, dst, channel, index, action):
    """A copy of the log src in dst with the index-th message on channel dropped or doubled."""
    import lcm
    r, w = lcm.EventLog(src, 'r'), lcm.EventLog(dst, 'w', overwrite=True)
    k = 0
    for ev in r:
        if ev.channel == channel:
            if k == index and action == 'drop':
                k += 1
                continue
            if k == index and action == 'double':
                w.write_event(ev.timestamp, ev.channel, ev.data)
            k += 1
        w.write_event(ev.timestamp, ev.channel, ev.data)
    r.close()
    w.close()


class Soak(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        itutil.lo_route()
        shutil.rmtree(OUT, ignore_errors=True)
        cls.p = subprocess.run([itutil.PY, os.path.join(itutil.ROOT, 'tools', 'soak'),
                                '--duration', '4', '--scenario', 'free_space', '--out', OUT],
                               cwd=itutil.ROOT, capture_output=True, text=True, timeout=300)
        with open(os.path.join(OUT, 'soak.json')) as fh:
            cls.s = json.load(fh)
        with open(os.path.join(OUT, 'summary.json')) as fh:
            cls.summary = json.load(fh)

    def test_short_soak_passes_with_its_figures(self):
        s = self.s
        self.assertEqual(self.p.returncode, 0, self.p.stdout[-3000:] + self.p.stderr[-2000:])
        self.assertTrue(s['passed'], s['fail_reasons'])
        for ch in ('ARM_STATE', 'ARM_COMMAND', 'CONTROLLER_STATUS', 'SIM_STATUS'):
            c = s['channels'][ch]
            self.assertTrue(c['seq_checked'], ch)
            self.assertEqual(c['seq_missing'], 0, ch)
            self.assertEqual(c['dropped'], 0, ch)
            self.assertEqual(c['published'], c['logged'], ch)
        self.assertEqual(s['channels']['ARM_STATE']['logged'], 4000)
        self.assertGreater(s['tick_jitter_samples'], 1000)
        for k in ('p50', 'p99', 'max'):
            self.assertIn(k, s['tick_jitter_us'])
        self.assertIn('RcvbufErrors', s['udp_delta'])
        self.assertIn('InErrors', s['udp_delta'])
        self.assertGreater(s['udp_delta']['InDatagrams'], 8000)
        self.assertIsNotNone(s['deadline_miss_pct'])
        self.assertEqual(s['deadline_miss_threshold_pct'], 1.0)
        self.assertTrue(os.path.exists(os.path.join(OUT, 'soak.png')))
        self.assertIn('verdict         PASS', self.p.stdout)

    def test_own_namespace_when_root(self):
        if netns_why():
            self.skipTest(netns_why())
        self.assertIn('own network namespace', self.s['udp_counters_scope'])
        self.assertTrue(self.s['network_namespace'].startswith('hc-soak-'))
        out = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
        self.assertNotIn(self.s['network_namespace'], out, 'the namespace was not deleted')

    def _analyse(self, name, channel, index, action):
        d = os.path.join(itutil.IT_DIR, f'soak_{name}')
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        _rewrite(os.path.join(OUT, 'run.lcmlog'), os.path.join(d, 'run.lcmlog'), channel, index,
                 action)
        for f in ('firmware.log', 'sim.log'):
            shutil.copy(os.path.join(OUT, f), d)
        s, _ = soak.analyse(d, 0, self.summary, {}, {}, False, 1.0, 4.0)
        return s

    def test_a_missing_message_is_a_gap_and_a_drop(self):
        s = self._analyse('gap', 'ARM_STATE', 1234, 'drop')
        c = s['channels']['ARM_STATE']
        self.assertFalse(s['passed'])
        self.assertEqual(c['seq_missing'], 1)
        self.assertEqual(c['seq_first_gaps'], [[1233, 1235]])
        self.assertEqual(c['dropped'], 1)
        self.assertTrue(any('sequence gaps' in r for r in s['fail_reasons']), s['fail_reasons'])
        self.assertEqual(s['channels']['ARM_COMMAND']['seq_missing'], 0)

    def test_a_doubled_message_fails(self):
        s = self._analyse('double', 'SIM_STATUS', 5, 'double')
        c = s['channels']['SIM_STATUS']
        self.assertFalse(s['passed'])
        self.assertEqual(c['seq_repeated_or_backward'], 1)
        self.assertEqual(c['dropped'], -1)

    def test_the_untouched_log_passes_the_same_analysis(self):
        s = self._analyse('same', 'ARM_STATE', -1, 'drop')
        self.assertTrue(s['passed'], s['fail_reasons'])


def netns_why():
    return soak.nsmod.unavailable()


if __name__ == '__main__':
    unittest.main()
