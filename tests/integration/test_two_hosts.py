"""Two hosts: the sim and the firmware in two network namespaces joined by a veth pair, LCM
crossing the veth, a lockstep scenario to the same result as on one host.

Namespace a holds tools/run, the recorder and the sim; namespace b the firmware (tools/run
starts it through `ip netns exec b`, HC_FIRMWARE_BIN). The recorder runs in a, where it sees
the sim's datagrams (multicast loopback on the sending host) and the firmware's (arriving
over the veth); a datagram from a to b or back has to cross the veth. Inside the pair every
URL carries ttl=1 (HC_LCM_TTL=1; a ttl=0 datagram never leaves its host's stack, and
tools/run refuses ttl=1 outside such a namespace); each namespace has nothing but lo and
its veth end, addresses from 10.76.67.0/30, no default route (checked before the run), so
nothing can leave the pair. Names are unique per run, and the namespaces (and with them the
veth pair) are deleted after the test, also when it fails.

The same scenario runs once on one host (the host namespace, ttl=0), and the two runs are
compared as tests/integration/test_determinism.py compares two one-host runs: ARM_STATE and
ARM_COMMAND payloads bit for bit, and the summary figures.
"""
import os
import subprocess
import sys
import time
import unittest

import itutil

sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))
from hctools import netns  # noqa: E402

SCENARIO = ('free_space', 'duration=3', 'expect=NO_SAFE_STOP')
# summary.json keys that depend on the wall clock or the run's place, not on the physics and
# the controller (status messages go out at 50 Hz / 10 Hz of wall time; the firmware's tick
# counter and tick times, the real-time factor; whether tools/run's shutdown found the
# firmware still running and sent it a second SIGINT); every other key must be equal
WALL_KEYS = {'lcm_url', 'log_file', 'wall_seconds', 'realtime_factor', 'ticks', 'max_tick_us',
             'messages_published', 'messages_logged', 'sim', 'signals_sent'}
SIM_WALL_KEYS = {'realtime_factor'}

WHY_NOT = netns.unavailable()


@unittest.skipIf(WHY_NOT, f'two network namespaces cannot be made here: {WHY_NOT}')
class TwoHosts(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.pair = netns.VethPair.create('hc2h')
        cls.addClassCleanup(cls.pair.delete)
        cls.pair.assert_isolated()
        fw = os.environ.get('HC_FIRMWARE_BIN') or os.path.join(itutil.ROOT, 'build', 'bin',
                                                                 'firmware')
        env = dict(os.environ, HC_LCM_TTL='1',
                   HC_FIRMWARE_BIN=' '.join(cls.pair.b.exec_argv([fw])))
        out = os.path.join(itutil.IT_DIR, 'two_hosts')
        argv = cls.pair.a.exec_argv([itutil.PY, itutil.RUN, *SCENARIO, 'clock=lockstep',
                                     '--out', out, '-q', '--no-plot'])
        t0 = time.monotonic()
        p = subprocess.run(argv, cwd=itutil.ROOT, env=env, capture_output=True, text=True,
                           timeout=150)
        cls.two = itutil.Run(p.returncode, p.stdout, p.stderr, out, time.monotonic() - t0)
        cls.one = itutil.run('two_hosts_one_host', *SCENARIO)

    def test_the_pair_is_isolated_and_named_uniquely(self):
        self.pair.assert_isolated()
        self.assertNotEqual(self.pair.a.name, self.pair.b.name)
        self.assertIn(str(os.getpid()), self.pair.a.name)

    def test_both_runs_succeed(self):
        for r in (self.one, self.two):
            self.assertEqual(r.rc, 0, r.describe())
            self.assertTrue(r.summary['ok'], r.summary['failures'])

    def test_the_two_host_run_crossed_the_veth(self):
        s = self.two.summary
        self.assertIn('?ttl=1', s['lcm_url'])
        self.assertIn('?ttl=0', self.one.summary['lcm_url'])
        with open(os.path.join(self.two.outdir, 'firmware.log')) as fh:
            first = fh.readline()
        self.assertIn(f'netns exec {self.pair.b.name} ', first)
        # the firmware answered every state: its commands came over the veth
        self.assertEqual(s['sim']['commands_received'], 3000, s['sim'])

    def test_same_payloads_as_on_one_host(self):
        for ch in ('ARM_STATE', 'ARM_COMMAND'):
            a, b = (r.log().raw[ch] for r in (self.one, self.two))
            self.assertEqual(len(a), 3000, ch)
            self.assertEqual(len(a), len(b), ch)
            diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
            self.assertEqual(diff, [], f'{ch}: {len(diff)} payloads differ, first at {diff[:5]}')

    def test_same_summary_figures(self):
        a, b = self.one.summary, self.two.summary
        self.assertEqual(set(a), set(b))
        for k in sorted(set(a) - WALL_KEYS):
            self.assertEqual(a[k], b[k], k)
        for k in sorted(set(a['sim']) - SIM_WALL_KEYS):
            self.assertEqual(a['sim'][k], b['sim'][k], f'sim.{k}')
        for k in ('ARM_STATE', 'ARM_COMMAND'):
            self.assertEqual(a['messages_published'][k], b['messages_published'][k], k)
            self.assertEqual(a['messages_logged'][k], b['messages_logged'][k], k)

    def test_every_published_message_is_in_the_log(self):
        for r in (self.one, self.two):
            itutil.assert_published_equals_logged(self, r)


class TtlOutsideANamespace(unittest.TestCase):
    def test_ttl_1_refused_in_the_host_namespace(self):
        if netns.in_private_netns():
            self.skipTest('this test process itself runs in a private namespace')
        p = subprocess.run([itutil.PY, itutil.RUN, 'free_space', 'duration=0.1', '-q',
                            '--no-plot'], cwd=itutil.ROOT, capture_output=True, text=True,
                           env=dict(os.environ, HC_LCM_TTL='1'), timeout=60)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn('HC_LCM_TTL', p.stderr)
        self.assertIn('nothing started', p.stderr)


if __name__ == '__main__':
    unittest.main()
