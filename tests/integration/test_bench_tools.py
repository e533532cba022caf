"""make bench's tools, without timing anything (speed is for make bench itself):
build/bin/tickbench replays a lockstep run's states through the firmware's own code path,
build/bin/busping answers with parseable figures and refuses bad input, the firmware's
HC_RT measures are fail-soft, and tools/bench's aggregator takes the harmonic rows of a
bench_harmonic module (a stand-in here) and refuses malformed ones.
"""
import json
import os
import subprocess
import sys
import types
import unittest

import itutil

BIN = os.path.join(itutil.ROOT, 'build', 'bin')
sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))
from hctools import bench  # noqa: E402


class TestTickbench(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('bench_tick_free_space', 'free_space', 'duration=1.5',
                           'expect=NO_SAFE_STOP')
        assert cls.r.rc == 0, cls.r.describe()

    def test_replays_every_state_to_the_runs_final_mode(self):
        argv = bench.firmware_argv(self.r.outdir)
        p = subprocess.run([os.path.join(BIN, 'tickbench'), os.path.join(self.r.outdir, 'run.lcmlog'),
                            '--'] + bench.without_url(argv), capture_output=True, text=True,
                           timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        words = p.stdout.split()
        ticks = int(words[words.index('ticks') + 1])
        final = words[words.index('final_mode') + 1]
        # one tick per distinct state seq, as the lockstep firmware ticked in the run
        self.assertEqual(ticks, len(set(int(x) for x in self.r.log().state['seq'])))
        self.assertGreater(ticks, 1000)
        self.assertEqual(final, self.r.summary['mode_final'])

    def test_max_ticks_and_bad_arguments(self):
        log = os.path.join(self.r.outdir, 'run.lcmlog')
        args = bench.without_url(bench.firmware_argv(self.r.outdir))
        p = subprocess.run([os.path.join(BIN, 'tickbench'), '--max-ticks', '7', log, '--'] + args,
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn('ticks 7 ', p.stdout)
        for bad, needle in ((['--max-ticks', '0', log, '--'] + args, '--max-ticks'),
                            ([log] + args, 'expected LOG -- FIRMWARE-ARGUMENTS'),
                            ([log, '--', '--kp', 'x'], 'firmware arguments')):
            p = subprocess.run([os.path.join(BIN, 'tickbench')] + bad, capture_output=True,
                               text=True, timeout=60)
            self.assertEqual(p.returncode, 2, (bad, p.stderr))
            self.assertIn(needle, p.stderr)
        p = subprocess.run([os.path.join(BIN, 'tickbench'), '/nonexistent.lcmlog', '--'] + args,
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 1)
        self.assertIn('cannot open the log', p.stderr)


class TestBusping(unittest.TestCase):
    def test_udp_and_sleep_print_ordered_figures(self):
        for args in (['udp', '500'], ['sleep', '1']):
            r = bench.busping(args, timeout=60)
            self.assertEqual(r['n'], 500 if args[0] == 'udp' else 1000)
            self.assertGreaterEqual(r['p99'], r['median'])
            self.assertGreaterEqual(r['max'], r['p99'])
            self.assertGreater(r['median'], 0.0)

    def test_lcm_without_a_firmware_times_out_with_a_reason(self):
        p = subprocess.run([os.path.join(BIN, 'busping'), 'lcm',
                            'udpm://239.255.76.67:19997?ttl=0', '3'], capture_output=True,
                           text=True, timeout=60)
        self.assertEqual(p.returncode, 1)
        self.assertIn('no ARM_COMMAND answering state seq 0', p.stderr)

    def test_bad_arguments(self):
        for args in ([], ['udp'], ['udp', '0'], ['udp', '12x'], ['sleep', '99999'], ['tcp', '5']):
            p = subprocess.run([os.path.join(BIN, 'busping')] + args, capture_output=True,
                               text=True, timeout=30)
            self.assertEqual(p.returncode, 2, (args, p.stderr))


class TestRealtimeKnobs(unittest.TestCase):
    def test_hc_rt_is_fail_soft_and_jitter_is_reported(self):
        r = itutil.run('bench_rt_knobs', 'free_space', 'clock=realtime', 'duration=1',
                       'expect=NO_SAFE_STOP', *itutil.RT_SLACK)
        with open(os.path.join(r.outdir, 'firmware.log')) as fh:
            plain = fh.read()
        self.assertRegex(plain, bench.LATE_RE)
        self.assertNotIn('HC_RT', plain)
        env = dict(os.environ, HC_RT='mlock,nonsense,cpu=99999')
        p = subprocess.run([itutil.PY, itutil.RUN, 'free_space', 'clock=realtime', 'duration=1',
                            'expect=NO_SAFE_STOP', *itutil.RT_SLACK, '--out',
                            os.path.join(itutil.IT_DIR, 'bench_rt_knobs2'), '-q', '--no-plot'],
                           cwd=itutil.ROOT, env=env, capture_output=True, text=True, timeout=120)
        with open(os.path.join(itutil.IT_DIR, 'bench_rt_knobs2', 'firmware.log')) as fh:
            text = fh.read()
        self.assertEqual(p.returncode, 0, p.stdout[-2000:])   # an unknown knob does not stop it
        self.assertIn('HC_RT: nonsense: not applied', text)
        self.assertIn('expected fifo, mlock, cpu=N', text)
        self.assertIn('HC_RT: cpu=99999: not applied', text)
        self.assertRegex(text, r'HC_RT: mlockall: (applied|not applied)')
        self.assertRegex(text, bench.LATE_RE)


class TestAggregator(unittest.TestCase):
    def setUp(self):
        self.saved = sys.modules.get('hctools.bench_harmonic')

    def tearDown(self):
        if self.saved is None:
            sys.modules.pop('hctools.bench_harmonic', None)
        else:
            sys.modules['hctools.bench_harmonic'] = self.saved

    def stand_in(self, rows):
        m = types.ModuleType('hctools.bench_harmonic')
        m.calls = []

        def run(quick, out_dir):
            m.calls.append((quick, out_dir))
            return rows
        m.run = run
        sys.modules['hctools.bench_harmonic'] = m
        return m

    def test_harmonic_rows_pass_through(self):
        good = {'name': 'kernel Ir per cell', 'value': 12.5, 'unit': 'Ir/cell', 'reference': 10.0,
                'ratio': 1.25, 'target': '<= 15', 'met': True}
        m = self.stand_in([good])
        rows, info = [], {}
        bench.section_harmonic(types.SimpleNamespace(quick=True), rows, info)
        self.assertEqual(m.calls, [(True, bench.OUT)])
        self.assertEqual(rows, [good])
        json.dumps(rows)

    def test_malformed_harmonic_row_is_refused(self):
        self.stand_in([{'name': 'x', 'value': 1}])
        with self.assertRaisesRegex(bench.BenchError, r"lacks \['met', 'ratio', 'reference'"):
            bench.section_harmonic(types.SimpleNamespace(quick=False), [], {})

    def test_row_ratio_and_argument_helpers(self):
        r = bench.row('a', 6.0, 'x', 3.0, 't', False)
        self.assertEqual((r['ratio'], r['met']), (2.0, False))
        self.assertIsNone(bench.row('b', 1.0, 'x', 'text', 't', True)['ratio'])
        self.assertEqual(bench.with_arg(['--a', '1', '--b', '2'], '--b', '0'), ['--a', '1', '--b', '0'])
        self.assertEqual(bench.with_arg(['--a', '1'], '--b', '0'), ['--a', '1', '--b', '0'])
        self.assertEqual(bench.without_url(['fw', '--lcm-url', 'u', '--x', '1', '--lcm-url=v']),
                         ['--x', '1'])


if __name__ == '__main__':
    unittest.main()
