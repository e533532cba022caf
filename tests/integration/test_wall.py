"""The wall experiments of Kazerooni, Waibel & Kim (1990), run by the physics: real sim
(identified plant, ODE wall contact), firmware (compliance compensator, eq. 29) and logger
over LCM, lockstep.

H0 = 0.0003 satisfies the eq. (39) bound (about 3.9e-4 m/N along the path) and is stable;
H0 = 0.0015 violates it and the contact force oscillates; H0 = 0.0005 violates it and is
stable: the bound is sufficient, not necessary. The verdict is the rule of
tools/hctools/contact.py applied to the logged force, not the scenario name: the same
scenario with other keys gives other verdicts (the sweep shows the threshold).
"""
import math
import os
import unittest

import numpy as np

import itutil

L1, L2 = 0.50, 0.45
KP = (400.0, 200.0)


def _ik(x, y):
    c3 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    t3 = math.acos(c3)
    return math.atan2(y, x) - math.atan2(L2 * math.sin(t3), L1 + L2 * math.cos(t3)), t3


def _compliance(t1, t3):
    j = np.array([[-L1 * math.sin(t1) - L2 * math.sin(t1 + t3), -L2 * math.sin(t1 + t3)],
                  [L1 * math.cos(t1) + L2 * math.cos(t1 + t3), L2 * math.cos(t1 + t3)]])
    return j @ np.diag([1 / KP[0], 1 / KP[1]]) @ j.T


def path_bound(points, n=201):
    """inf sigma_min(J Kp^-1 J^T) over n samples of the min-jerk end-point path (numpy)."""
    total = sum(p[2] for p in points[1:])
    best = math.inf
    for t in np.linspace(0.0, total, n):
        acc, k = 0.0, 1
        while k < len(points) - 1 and acc + points[k][2] < t:
            acc += points[k][2]
            k += 1
        u = min(1.0, max(0.0, (t - acc) / points[k][2]))
        s = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
        x = points[k - 1][0] + s * (points[k][0] - points[k - 1][0])
        y = points[k - 1][1] + s * (points[k][1] - points[k - 1][1])
        best = min(best, np.linalg.eigvalsh(_compliance(*_ik(x, y)))[0])
    return best


class WallExperiments(unittest.TestCase):
    CASES = {'0.0003': ('STABLE', True), '0.0015': ('OSCILLATING', False),
             '0.0005': ('STABLE', False)}

    @classmethod
    def setUpClass(cls):
        cls.r = {h: itutil.run(f'wall_{h}', f'wall_h0_{h}', plot=(h == '0.0015'))
                 for h in cls.CASES}

    def test_runs_complete_and_meet_their_expectation(self):
        for h, r in self.r.items():
            self.assertEqual(r.rc, 0, f'H0 {h}: ' + r.describe())
            s = r.summary
            self.assertTrue(s['ok'], s['failures'])
            self.assertTrue(s['expect_met'])
            self.assertEqual(s['safe_stops'], 0)
            itutil.assert_published_equals_logged(self, r)

    def test_verdicts_and_the_bound(self):
        for h, (verdict, satisfies) in self.CASES.items():
            s = self.r[h].summary
            self.assertEqual(s['contact_verdict'], verdict, f'H0 {h}')
            self.assertEqual(s['h0_satisfies_bound'], satisfies, f'H0 {h}')
            self.assertAlmostEqual(s['h0'], float(h), places=9)
            print(f"\n    H0 {h}: {s['contact_verdict']}, normal force mean "
                  f"{s['normal_force_mean_N']:.2f} N p-p {s['normal_force_pp_N']:.3f} N, "
                  f"lost {s['contact_lost_count']}, bound {s['h0_bound']:.4g} m/N", end=' ')

    def test_bound_matches_an_independent_computation_along_the_path(self):
        s = self.r['0.0003'].summary
        v = s['scenario_values']
        t1, t3 = (float(x) for x in v['theta0'].split(','))
        xw, push, gap = float(v['wall_position']), float(v['push_depth']), float(v['approach_gap'])
        ya, yb = (float(x) for x in v['wall_path'].split(','))
        pts = [[L1 * math.cos(t1) + L2 * math.cos(t1 + t3), L1 * math.sin(t1) + L2 * math.sin(t1 + t3), 0],
               [xw - gap, ya, float(v['approach_time'])], [xw + push, ya, float(v['press_time'])],
               [xw + push, yb, float(v['slide_time'])]]
        want = path_bound(pts)
        self.assertLess(abs(s['h0_bound'] - want) / want, 2e-3, f'{s["h0_bound"]} vs {want}')
        self.assertTrue(3e-4 < want < 5e-4)

    def test_hbound_cli_gives_the_firmwares_bound_for_the_scenario(self):
        import json
        import subprocess
        p = subprocess.run([os.path.join(itutil.ROOT, 'build', 'bin', 'hbound'), '--scenario',
                            'wall_h0_0.0003', '--json'], cwd=itutil.ROOT, capture_output=True,
                           text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        j = json.loads(p.stdout)
        s = self.r['0.0003'].summary
        # the same function (arm_bound_along_path), the same 201 samples: the same q16 value
        self.assertAlmostEqual(j['inf_sigma_min'], s['h0_bound'], delta=1e-9)
        self.assertTrue(j['h0_satisfies_bound'])

    def test_stable_force_matches_the_static_prediction(self):
        # at rest against a stiff wall, eq. (37): f = (e - x0) / c_nn with e = r - H0 f, so
        # f = push / (c_nn + H0 + 1/k_wall), c_nn the arm's servo compliance along the normal
        for h in ('0.0003', '0.0005'):
            r = self.r[h]
            rl = r.log()
            th = rl.state['theta'][-1]
            cnn = _compliance(th[0], th[1])[0, 0]
            v = r.summary['scenario_values']
            want = float(v['push_depth']) / (cnn + float(h) + 1 / float(v['wall_stiffness']))
            got = r.summary['normal_force_mean_N']
            # 5 % (0.5 % measured): a lost or sign-flipped H would be off by 40-100 %
            self.assertLess(abs(got - want) / want, 0.05, f'H0 {h}: {got:.2f} N vs {want:.2f} N')
        self.assertGreater(self.r['0.0003'].summary['normal_force_mean_N'],
                           self.r['0.0005'].summary['normal_force_mean_N'])

    def test_oscillation_loses_contact_again_and_again_stable_ones_settle(self):
        self.assertGreaterEqual(self.r['0.0015'].summary['contact_lost_count'], 10)
        for h in ('0.0003', '0.0005'):
            self.assertLessEqual(self.r[h].summary['contact_lost_count'], 3, h)
        for r in self.r.values():
            # the bouncing of H0 = 0.0015 peaks near 150 N: 0.75 mm into 2e5 N/m
            self.assertLess(r.summary['max_penetration_m'], 2e-3)
            self.assertGreater(r.summary['max_penetration_m'], 0.0)

    def test_contact_plots_are_written(self):
        for p in ('contact_force.png', 'wall_path.png', 'bound.png'):
            path = os.path.join(self.r['0.0015'].outdir, p)
            self.assertTrue(os.path.isfile(path), p)
            self.assertGreater(os.path.getsize(path), 10000, p)


class WallSweepOnDask(unittest.TestCase):
    """tools/sweep of H0 over 4 points on a 2-worker Dask LocalCluster, on a shortened wall
    path (0.5 s approach, 0.5 s press, 1 s slide, 1.5 s hold): below the bound and just above
    it stable, far above it oscillating; the map carries the bound."""

    def test_four_point_h0_sweep_draws_the_stability_map(self):
        import json
        import shutil
        import subprocess
        out = os.path.join(itutil.IT_DIR, 'wall_sweep')
        shutil.rmtree(out, ignore_errors=True)
        itutil.lo_route()
        p = subprocess.run([itutil.PY, os.path.join(itutil.ROOT, 'tools', 'sweep'), 'wall',
                            'h0=0.0003,0.0005,0.0015,0.002', 'expect=NO_SAFE_STOP',
                            'approach_time=0.5', 'press_time=0.5', 'slide_time=1',
                            'duration=3.5', '--workers', '2', '--out', out],
                           cwd=itutil.ROOT, capture_output=True, text=True, timeout=300)
        self.assertEqual(p.returncode, 0, p.stdout[-3000:] + p.stderr[-3000:])
        with open(os.path.join(out, 'sweep.json')) as fh:
            j = json.load(fh)
        pts = sorted(j['points'], key=lambda q: q['index'])
        self.assertEqual(len(pts), 4)
        got = [(q['values']['h0'], q['summary']['contact_verdict'],
                q['summary']['h0_satisfies_bound']) for q in pts]
        self.assertEqual([g[1] for g in got], ['STABLE', 'STABLE', 'OSCILLATING', 'OSCILLATING'],
                         got)
        self.assertEqual([g[2] for g in got], [True, False, False, False], got)
        with open(os.path.join(out, 'stability_map.png'), 'rb') as fh:
            self.assertEqual(fh.read(8), b'\x89PNG\r\n\x1a\n')


class FirmwarePathFlags(unittest.TestCase):
    """build/bin/firmware refuses bad path-mode input with exit 2 and a reason, before it
    opens the bus."""
    FW = os.environ.get('HC_FIRMWARE_BIN') or os.path.join(itutil.ROOT, 'build', 'bin', 'firmware')
    GOOD = '0.40,-0.20,0;0.46,-0.20,1'

    def fw(self, *args):
        import subprocess
        return subprocess.run([self.FW, '--lcm-url', 'udpm://239.255.76.67:17999?ttl=0', *args],
                              capture_output=True, text=True, timeout=20)

    def test_bad_path_mode_input_exits_2_with_the_reason(self):
        cases = [
            (['--waypoints', '0,1.2,0', '--h0', '0.001'], '--h0 applies to the end-point path only'),
            (['--path', self.GOOD, '--h0', '0.05'], '--h0: bad value'),
            (['--path', self.GOOD, '--wall-normal', '1,1'], '--wall-normal: bad value'),
            (['--path', self.GOOD, '--contact-force', '1,2'], '--contact-force: bad value'),
            (['--path', '0.9,0.9,0;0.95,0.9,1'], 'refused by loop_init'),
            (['--path', '0.12,0,0;0.12,0.01,1'], 'inside the joint'),
            (['--path', self.GOOD, '--rate-hz', '100', '--h-time-constant', '0.0005'],
             '--h-time-constant: bad value'),
            (['--path', self.GOOD, '--waypoints', '0,1.2,0'], 'both given'),
        ]
        for args, want in cases:
            p = self.fw(*args)
            self.assertEqual(p.returncode, 2, f'{args}: {p.stderr}')
            self.assertIn(want, p.stderr, args)


class WallScenarioInput(unittest.TestCase):
    """Wall scenarios that cannot run are refused by tools/run (exit 2, nothing started)."""

    def test_impossible_wall_scenarios_are_refused_before_anything_starts(self):
        import subprocess
        cases = [
            (['wall_position=0.3'], "puts the end point at x = 0.4000 m, at or beyond the wall"),
            (['wall_path=-0.9,-0.9'], 'is out of reach'),
            (['wall_position=0.95'], 'is out of reach'),
            (['control_hz=100', 'h_time_constant=0.0005'], "key 'h_time_constant'"),
            (['command_delay=0'], "key 'command_delay': value '0' is not allowed with clock = realtime"),
            (['wall_position=off', 'expect=CONTACT_STABLE'], 'is not allowed without a wall'),
            (['contact_force=1,2'], 'expected on > off'),
        ]
        for args, want in cases:
            out = os.path.join(itutil.IT_DIR, 'wall_bad')
            p = subprocess.run([itutil.PY, itutil.RUN, 'wall', *args, '--out', out, '-q'],
                               cwd=itutil.ROOT, capture_output=True, text=True, timeout=60)
            self.assertEqual(p.returncode, 2, f'{args}: {p.stdout} {p.stderr}')
            self.assertIn(want, p.stderr, args)
            self.assertIn('nothing started', p.stderr, args)


class WallPenetrationLimit(unittest.TestCase):
    def test_a_soft_wall_pushed_too_deep_stops_the_sim_with_the_reason(self):
        r = itutil.run('wall_soft', 'wall_h0_0.0003', 'wall_stiffness=500', 'push_depth=0.03',
                       'duration=4')
        self.assertEqual(r.rc, 1, r.describe())
        s = r.summary
        self.assertFalse(s['ok'])
        self.assertEqual(s['sim_status'], 'BLOWUP')
        self.assertIn('wall penetration', s['sim_detail'])
        self.assertIn('--wall-max-penetration', s['sim_detail'])
        itutil.assert_published_equals_logged(self, r)


if __name__ == '__main__':
    unittest.main()
