"""build/bin/hbound as a user runs it: the eq. (39) bound of Kazerooni, Waibel & Kim along a
Cartesian path. The JSON contract, values against an independent numpy computation (double
minimum-jerk path, double IK, numpy eigenvalues of J Kp^-1 J^T), the H0 verdict, exit codes
0 / 2 (bad input, naming the flag) / 4 (the path leaves the workspace, saying where), --png,
and --scenario with a stand-in for `scenario.py --bound-args` (HC_SCENARIO_SCRIPT)."""
import json
import os
import subprocess
import tempfile
import unittest

import numpy as np

import itutil

HBOUND = os.environ.get('HC_HBOUND_BIN', os.path.join(itutil.ROOT, 'build', 'bin', 'hbound'))
L1, L2 = 0.50, 0.45                  # m, arm_params_default (docs/arm.md)
WALL = '0.45,0.10,0; 0.45,0.35,2'    # the wall path of docs/arm.md
# Tolerances vs numpy: the firmware module is within 1e-3 (sigma_min, |sin theta3| >= 0.2 on
# these paths) and 2e-4 (sigma_max) relative of double at the same q16 angles
# (tests/unit/test_arm_bound.c); the q16 rounding of waypoints (<= 7.6e-6 m) and of the
# sample times (<= 7.6e-6 s) moves the values far less than that.
REL_MIN = 1e-3
REL_MAX = 1e-3
TOL_XY = 1e-4      # m
TOL_ANGLE = 1e-3   # rad
SAMPLE_FIELDS = ['t', 'x', 'y', 'theta1', 'theta3', 'sigma_min', 'sigma_max']
TOP_FIELDS = ['samples', 'inf_sigma_min', 't_inf', 'sup_sigma_max', 'kp', 'elbow', 'h0',
              'h0_satisfies_bound']


def hbound(*args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    p = subprocess.run([HBOUND, *args], capture_output=True, text=True, timeout=60, env=e)
    d = json.loads(p.stdout) if p.returncode == 0 and '--json' in args else None
    return p, d


def parse_path(text):
    wp = [[float(v) for v in item.split(',')] for item in text.split(';') if item.strip()]
    wp[0][2] = 0.0
    return wp


def minjerk_point(wp, t):
    """End point at time t on minimum-jerk straight segments through wp = [[x, y, T], ...]."""
    start = 0.0
    for k in range(1, len(wp)):
        T = wp[k][2]
        if t <= start + T or k == len(wp) - 1:
            u = min(max((t - start) / T, 0.0), 1.0)
            s = u ** 3 * (10 - 15 * u + 6 * u * u)
            a, b = np.array(wp[k - 1][:2]), np.array(wp[k][:2])
            return a + (b - a) * s
        start += T
    return np.array(wp[0][:2])


def numpy_bound(wp, kp, elbow, n):
    """Independent reference: (t, x, y, theta1, theta3, sigma_min, sigma_max) per sample."""
    total = sum(w[2] for w in wp[1:])
    rows = []
    for t in np.linspace(0.0, total, n):
        x, y = minjerk_point(wp, t)
        c3 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
        t3 = elbow * np.arccos(np.clip(c3, -1, 1))
        t1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(t3), L1 + L2 * np.cos(t3))
        t1 = np.arctan2(np.sin(t1), np.cos(t1))
        J = np.array([[-L1 * np.sin(t1) - L2 * np.sin(t1 + t3), -L2 * np.sin(t1 + t3)],
                      [L1 * np.cos(t1) + L2 * np.cos(t1 + t3), L2 * np.cos(t1 + t3)]])
        ev = np.linalg.eigvalsh(J @ np.diag(1.0 / np.asarray(kp, float)) @ J.T)
        rows.append((t, x, y, t1, t3, ev[0], ev[1]))
    return np.array(rows)


class HboundCli(unittest.TestCase):
    def check_against_numpy(self, d, path, kp, elbow, n):
        ref = numpy_bound(parse_path(path), kp, elbow, n)
        self.assertEqual(len(d['samples']), n)
        got = np.array([[s[f] for f in SAMPLE_FIELDS] for s in d['samples']])
        np.testing.assert_allclose(got[:, 0], ref[:, 0], atol=2e-5)
        np.testing.assert_allclose(got[:, 1:3], ref[:, 1:3], atol=TOL_XY)
        np.testing.assert_allclose(got[:, 3:5], ref[:, 3:5], atol=TOL_ANGLE)
        np.testing.assert_allclose(got[:, 5], ref[:, 5], rtol=REL_MIN)
        np.testing.assert_allclose(got[:, 6], ref[:, 6], rtol=REL_MAX)
        inf_ref, sup_ref = ref[:, 5].min(), ref[:, 6].max()
        self.assertAlmostEqual(d['inf_sigma_min'] / inf_ref, 1.0, delta=REL_MIN)
        self.assertAlmostEqual(d['sup_sigma_max'] / sup_ref, 1.0, delta=REL_MAX)
        # t_inf: a sample whose numpy value is the infimum within the tolerance
        i = int(np.argmin(np.abs(ref[:, 0] - d['t_inf'])))
        self.assertLessEqual(ref[i, 5], inf_ref * (1 + 2 * REL_MIN))
        self.assertEqual(d['inf_sigma_min'], min(s['sigma_min'] for s in d['samples']))
        return inf_ref, ref[int(np.argmin(ref[:, 5])), 0]

    def test_json_fields_and_values_vs_numpy_on_the_wall_path(self):
        p, d = hbound('--path', WALL, '--json')
        self.assertEqual(p.returncode, 0, p.stderr)
        for f in TOP_FIELDS:
            self.assertIn(f, d)
        for f in SAMPLE_FIELDS:
            self.assertIn(f, d['samples'][0])
        self.assertEqual(d['kp'], [400, 200])
        self.assertEqual(d['elbow'], 1)
        self.assertIsNone(d['h0'])
        self.assertIsNone(d['h0_satisfies_bound'])
        inf_ref, t_ref = self.check_against_numpy(d, WALL, [400, 200], 1, 201)
        print(f"\n    wall path: inf sigma_min {d['inf_sigma_min']:.4e} m/N at t = {d['t_inf']:.3f} s "
              f"(numpy {inf_ref:.4e} at {t_ref:.3f} s), sup sigma_max {d['sup_sigma_max']:.4e}")
        # the paper's two H0 values straddle it
        self.assertGreater(d['inf_sigma_min'], 3e-4)
        self.assertLess(d['inf_sigma_min'], 5e-4)

    def test_three_segments_elbow_minus_one_other_gains_vs_numpy(self):
        path = '0.60,-0.20,0; 0.30,0.25,1.5; -0.10,0.55,1.0;'
        p, d = hbound('--path', path, '--kp', '300,150', '--elbow', '-1', '--samples', '51', '--json')
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(d['kp'], [300, 150])
        self.assertEqual(d['elbow'], -1)
        self.assertTrue(all(s['theta3'] < 0 for s in d['samples']))
        self.check_against_numpy(d, path, [300, 150], -1, 51)

    def test_h0_verdict_is_in_the_output_and_exit_is_0_either_way(self):
        p, d = hbound('--path', WALL, '--h0', '0.0003', '--json')
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(d['h0'], 0.0003)
        self.assertIs(d['h0_satisfies_bound'], True)
        p, d = hbound('--path', WALL, '--h0', '0.0005', '--json')
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIs(d['h0_satisfies_bound'], False)
        p, _ = hbound('--path', WALL, '--h0', '0.0003')
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn('H0 = 0.0003 m/N satisfies the bound', p.stdout)
        p, _ = hbound('--path', WALL, '--h0', '0.0005')
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn('H0 = 0.0005 m/N violates the bound (H0 >= inf sigma_min)', p.stdout)

    def test_text_output_every_10th_sample_and_the_bound_line(self):
        p, _ = hbound('--path', WALL)
        self.assertEqual(p.returncode, 0, p.stderr)
        lines = p.stdout.splitlines()
        rows = [ln for ln in lines if ln[:1] == ' ' and ln.split()[0][0].isdigit()]
        self.assertEqual(len(rows), 21)   # samples 0, 10, ..., 200
        self.assertEqual(float(rows[-1].split()[0]), 2.0)
        bound = [ln for ln in lines if ln.startswith('bound: inf sigma_min = ')]
        self.assertEqual(len(bound), 1)
        self.assertRegex(bound[0], r'^bound: inf sigma_min = \d\.\d\de-0\d m/N at t = \d+\.\d{3} s '
                                   r'\(-?\d+\.\d{3}, -?\d+\.\d{3}\); sup sigma_max = \d\.\d\de-0\d m/N$')
        self.assertNotIn('H0', p.stdout)

    def test_bad_input_exits_2_and_names_the_flag(self):
        cases = [
            (['--path', '0.45,0.1,0; 0.45,0.2,1; abc,0.3,1'], "--path: waypoint 3: x = 'abc' is not a number"),
            (['--path', '0.45,0.1,0; 0.45,0.2'], '--path: waypoint 2: 2 fields, expected 3'),
            (['--path', '0.45,0.1,0; 0.45,0.2,0'], '--path: waypoint 2: T = 0 s outside (0, 600]'),
            (['--path', ''], '--path: waypoint 1 is empty'),
            (['--path', WALL, '--kp', '400'], "--kp: '400' (allowed: two gains a,b"),
            (['--path', WALL, '--kp', '10,10'], "--kp: '10,10' (allowed: two gains a,b in N m/rad, each in [40, 10000]"),
            (['--path', WALL, '--elbow', '0'], "--elbow: '0' (allowed: 1"),
            (['--path', WALL, '--samples', '1'], "--samples: '1' (allowed: an integer in [2, 100000])"),
            (['--path', WALL, '--h0', '-1e-4'], "--h0: '-1e-4' (allowed: the compensator gain H0 in m/N, in [0, 0.03])"),
            (['--path', WALL, '--h0', '0.031'], "--h0: '0.031' (allowed: the compensator gain H0 in m/N, in [0, 0.03])"),
            (['--path', WALL, '--wat'], "unknown flag '--wat'"),
            (['--path', WALL, '--kp'], '--kp needs a value'),
            (['--kp', '400,200'], 'needs --path'),
            (['--path', WALL, 'kp=1,2'], "unexpected argument 'kp=1,2'"),
            (['--scenario', 'x', '--path', WALL], '--scenario: --path cannot be combined'),
        ]
        for args, msg in cases:
            with self.subTest(args=args):
                p, _ = hbound('--json', *args)
                self.assertEqual(p.returncode, 2, p.stderr)
                self.assertIn(msg, p.stderr)
                self.assertEqual(p.stdout, '')

    def test_unreachable_exits_4_and_says_where(self):
        # beyond l1 + l2 = 0.95 m: |p| = 0.95 where x = sqrt(0.95^2 - 0.1^2)
        p, _ = hbound('--path', '0.45,0.1,0; 1.2,0.1,1', '--json')
        self.assertEqual(p.returncode, 4, p.stderr)
        self.assertEqual(p.stdout, '')
        x_out = np.sqrt(0.95 ** 2 - 0.1 ** 2)
        s = (x_out - 0.45) / 0.75
        us = np.linspace(0, 1, 200001)
        t_out = us[np.searchsorted(us ** 3 * (10 - 15 * us + 6 * us * us), s)]
        self.assertIn('leaves the reachable workspace', p.stderr)
        self.assertIn(f't = {t_out:.3f} s', p.stderr)
        self.assertIn(f'point ({x_out:.3f}, 0.100)', p.stderr)
        self.assertIn('from waypoint 1 to 2', p.stderr)
        # through the hole |p| < |l1 - l2| = 0.05 m between reachable ends, even with 2 samples
        p, _ = hbound('--path', '-0.2,0.01,0; 0.2,0.01,1', '--samples', '2')
        self.assertEqual(p.returncode, 4, p.stderr)
        self.assertIn('inside the hole', p.stderr)
        # the first waypoint itself
        p, _ = hbound('--path', '1.2,0.1,0; 0.45,0.1,1')
        self.assertEqual(p.returncode, 4, p.stderr)
        self.assertIn('t = 0.000 s, point (1.200, 0.100): waypoint 1 itself', p.stderr)

    def test_png_creates_a_nonempty_png_and_its_folder(self):
        with tempfile.TemporaryDirectory(prefix='hc-it-hbound-') as tmp:
            out = os.path.join(tmp, 'new', 'folder', 'fig11.png')
            p, d = hbound('--path', WALL, '--h0', '0.0003', '--png', out, '--json')
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertTrue(d['h0_satisfies_bound'])
            self.assertGreater(os.path.getsize(out), 1000)
            with open(out, 'rb') as fh:
                self.assertEqual(fh.read(8), b'\x89PNG\r\n\x1a\n')

    def test_scenario_line_goes_through_the_command_line_parser(self):
        with tempfile.TemporaryDirectory(prefix='hc-it-hbound-') as tmp:
            fake = os.path.join(tmp, 'fake_scenario.py')
            with open(fake, 'w') as fh:
                fh.write(
                    'import shlex, sys\n'
                    'assert sys.argv[1] == "--bound-args", sys.argv\n'
                    'name, over = sys.argv[2], sys.argv[3:]\n'
                    'if name == "bad":\n'
                    '    print("scenarios/bad.scn:3: kp = \'x\' is not a pair", file=sys.stderr)\n'
                    '    sys.exit(2)\n'
                    'if name == "badkp":\n'
                    '    print("--path 0.45,0.1,0 --kp 1,2")\n'
                    '    sys.exit(0)\n'
                    'h0 = dict(o.split("=", 1) for o in over).get("h0", "0.0003")\n'
                    'print(shlex.join(["--path", "0.45,0.10,0; 0.45,0.35,2", "--kp", "400,200",\n'
                    '                  "--elbow", "1", "--h0", h0]))\n')
            env = {'HC_SCENARIO_SCRIPT': fake}
            p, d = hbound('--scenario', 'wall', '--json', env=env)
            self.assertEqual(p.returncode, 0, p.stderr)
            _, direct = hbound('--path', WALL, '--h0', '0.0003', '--json')
            self.assertEqual(d['samples'], direct['samples'])
            self.assertEqual(d['inf_sigma_min'], direct['inf_sigma_min'])
            self.assertIs(d['h0_satisfies_bound'], True)
            self.assertEqual(d['scenario'], 'wall')
            p, d = hbound('--scenario', 'wall', 'h0=0.0005', '--json', env=env)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertIs(d['h0_satisfies_bound'], False)
            p, _ = hbound('--scenario', 'bad', env=env)
            self.assertEqual(p.returncode, 2)
            self.assertIn("scenarios/bad.scn:3: kp = 'x' is not a pair", p.stderr)
            p, _ = hbound('--scenario', 'badkp', env=env)
            self.assertEqual(p.returncode, 2)
            self.assertIn("scenario.py --bound-args badkp printed: --kp: '1,2'", p.stderr)


if __name__ == '__main__':
    unittest.main()
