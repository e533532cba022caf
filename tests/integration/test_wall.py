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


Q16 = 1.0 / 65536            # one LSB of the firmware's q16 (Q15.16) numbers
N_BOUND = 201                # the firmware's samples along the path (LOOP_BOUND_SAMPLES)


def _sigma_min(j):
    """sigma_min(J Kp^-1 J^T) of a 2x2 J in closed form (binary64): the smaller eigenvalue of
    the symmetric [[a, b], [b, c]], (a + c) / 2 - hypot((a - c) / 2, b), no numpy."""
    a = j[0][0] ** 2 / KP[0] + j[0][1] ** 2 / KP[1]
    b = j[0][0] * j[1][0] / KP[0] + j[0][1] * j[1][1] / KP[1]
    c = j[1][0] ** 2 / KP[0] + j[1][1] ** 2 / KP[1]
    return (a + c) / 2 - math.hypot((a - c) / 2, b)


def _jacobian(t1, t3):
    return [[-L1 * math.sin(t1) - L2 * math.sin(t1 + t3), -L2 * math.sin(t1 + t3)],
            [L1 * math.cos(t1) + L2 * math.cos(t1 + t3), L2 * math.cos(t1 + t3)]]


def _sigma_at(x, y):
    return _sigma_min(_jacobian(*_ik(x, y)))


def _point(points, t):
    """The minimum-jerk end-point path at t s (points: [x, y, segment duration])."""
    acc, k = 0.0, 1
    while k < len(points) - 1 and acc + points[k][2] < t:
        acc += points[k][2]
        k += 1
    u = min(1.0, max(0.0, (t - acc) / points[k][2]))
    s = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
    return (points[k - 1][0] + s * (points[k][0] - points[k - 1][0]),
            points[k - 1][1] + s * (points[k][1] - points[k - 1][1]))


def path_bound(points, n=N_BOUND):
    """(inf sigma_min(J Kp^-1 J^T), t of the infimum) over the firmware's n sample instants of
    the min-jerk end-point path (arm_bound.h: t_i = round(i T / (n - 1)) us on the
    microsecond grid, T the path's end), in binary64."""
    t_us = round(1e6 * sum(p[2] for p in points[1:]))
    best = (math.inf, None)
    for i in range(n):
        t = round(i * t_us / (n - 1)) * 1e-6
        best = min(best, (_sigma_at(*_point(points, t)), t))
    return best


def q16_error_bound(x, y):
    """Worst-case error of the firmware's q16 sigma_min at end point (x, y) against binary64,
    to first order, from the error sources arm_bound.h and arm.h state: the end point (q16, 1
    LSB per coordinate: waypoint rounding and traj_eval), the IK angles (1 LSB each), every
    Jacobian entry (2 LSB: formed from q16 sin / cos and lengths), and the output rounding
    (0.5 LSB of q16 um/N). Each source's effect is its sensitivity (central difference)
    times its bound, summed with absolute values (no cancellation assumed)."""
    h = 1e-7
    tol = 0.5 * Q16 * 1e-6
    for dx, dy in ((h, 0), (0, h)):
        tol += abs(_sigma_at(x + dx, y + dy) - _sigma_at(x - dx, y - dy)) / (2 * h) * Q16
    t1, t3 = _ik(x, y)
    for d1, d3 in ((h, 0), (0, h)):
        tol += abs(_sigma_min(_jacobian(t1 + d1, t3 + d3))
                   - _sigma_min(_jacobian(t1 - d1, t3 - d3))) / (2 * h) * Q16
    j = _jacobian(t1, t3)
    for r in range(2):
        for c in range(2):
            jp = [row[:] for row in j]
            jm = [row[:] for row in j]
            jp[r][c] += h
            jm[r][c] -= h
            tol += abs(_sigma_min(jp) - _sigma_min(jm)) / (2 * h) * 2 * Q16
    return tol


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
        # Reference: sigma_min(J Kp^-1 J^T) in binary64 and closed form (no numpy, nothing of
        # the firmware's), at the firmware's own 201 sample instants of the min-jerk path, so
        # the only difference left is the firmware's q16 arithmetic. Tolerance: the
        # first-order worst case of that arithmetic's stated error sources at the infimum
        # (q16_error_bound: end point and angles 1 LSB, Jacobian entries 2 LSB, output 0.5
        # LSB), about 1e-4 of the bound here; arm.h's unit-tested limit, 1e-3 away from the
        # singularity, is ten times looser. A bound computed from the wrong path, gains or
        # sample instants is off by far more (the next sample is 0.03 s away).
        s = self.r['0.0003'].summary
        v = s['scenario_values']
        t1, t3 = (float(x) for x in v['theta0'].split(','))
        xw, push, gap = float(v['wall_position']), float(v['push_depth']), float(v['approach_gap'])
        ya, yb = (float(x) for x in v['wall_path'].split(','))
        pts = [[round(L1 * math.cos(t1) + L2 * math.cos(t1 + t3), 6),
                round(L1 * math.sin(t1) + L2 * math.sin(t1 + t3), 6), 0],
               [round(xw - gap, 6), ya, float(v['approach_time'])],
               [round(xw + push, 6), ya, float(v['press_time'])],
               [round(xw + push, 6), yb, float(v['slide_time'])]]
        want, t_want = path_bound(pts)
        tol = max(q16_error_bound(*_point(pts, t_want)),
                  q16_error_bound(*_point(pts, s['h0_bound_t'])))
        got = s['h0_bound']
        print(f'\n    bound: firmware {got:.9g} m/N at t = {s["h0_bound_t"]:.4f} s, binary64 '
              f'{want:.9g} m/N at t = {t_want:.4f} s, difference {got - want:.3g} '
              f'({(got - want) / want:.2g} relative), tolerance {tol:.3g} ({tol / want:.2g})',
              end=' ')
        self.assertLessEqual(abs(got - want), tol, f'{got} vs {want} (tolerance {tol:.3g})')
        self.assertLess(tol / want, 1e-3)           # the check is as tight as stated
        # the firmware's infimum is at the reference's sample (t_inf is q16 s: 0.5 LSB), or at
        # one whose reference value is as low within the tolerance
        if abs(s['h0_bound_t'] - t_want) > Q16:
            self.assertLessEqual(_sigma_at(*_point(pts, s['h0_bound_t'])) - want, 2 * tol)
        # the experiment's design: H0 = 0.0003 below the bound, 0.0005 above it
        self.assertTrue(3e-4 < want < 5e-4, want)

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

    def test_contact_plots_show_the_runs_data(self):
        """The three PNGs the run wrote are the figures plot_contact draws from this run's log
        and summary (drawn again here, in-process, to the same pixels), and those figures
        hold what their names say: the sensed normal force of the log, the logged commanded
        path, command and end point beside the wall at wall_position, and sigma_min /
        sigma_max of J Kp^-1 J^T along the logged angles (closed form here) with the
        summary's bound and H0."""
        import tempfile
        import matplotlib.image as mpimg
        from hctools import contact, plot_contact
        r = self.r['0.0015']
        rl, s = r.log(), r.summary
        v = s['scenario_values']
        figs = {}
        orig = plot_contact._save

        def keep(fig, path):
            figs[os.path.basename(path)] = [
                [(ln.get_label(), np.asarray(ln.get_xdata(), float),
                  np.asarray(ln.get_ydata(), float)) for ln in ax.get_lines()]
                for ax in fig.axes] + [[ax.get_title() for ax in fig.axes]]
            return orig(fig, path)
        with tempfile.TemporaryDirectory() as tmp:
            plot_contact._save = keep
            try:
                files = plot_contact.plot_contact(tmp, rl, s, os.path.basename(r.outdir))
            finally:
                plot_contact._save = orig
            names = ['contact_force.png', 'wall_path.png', 'bound.png']
            self.assertEqual([os.path.basename(f) for f in files], names)
            for n in names:
                mine = mpimg.imread(os.path.join(tmp, n))
                run = mpimg.imread(os.path.join(r.outdir, n))
                self.assertEqual(mine.shape, run.shape, n)
                self.assertTrue(np.array_equal(mine, run), f'{n}: the run wrote another figure')

        def line(fig, label):
            got = [(x, y) for lab, x, y in figs[fig][0] if lab.startswith(label)]
            self.assertEqual(len(got), 1, f'{fig}: one line labelled {label!r}: {figs[fig][0]}')
            return got[0]

        # contact_force.png: the log's normal force n . wrench over time, and the verdict
        t, f = contact.normal_force(rl, tuple(s.get('wall_normal') or (-1.0, 0.0)))
        x, y = line('contact_force.png', 'sensed')
        self.assertTrue(np.array_equal(x, t) and np.array_equal(y, f))
        self.assertGreater(len(y), 1000)
        self.assertGreater(np.ptp(y), 100.0)          # the 145 N peak-to-peak oscillation
        self.assertIn(s['contact_verdict'], figs['contact_force.png'][-1][0])
        # wall_path.png: commanded path, command and end point from the log
        cm, st = rl.command, rl.state
        for label, want in (('commanded path', cm['x_path']), ('tracked command', cm['x_cmd']),
                            ('actual end point', st['endpoint'])):
            x, y = line('wall_path.png', label)
            ok = np.isfinite(want).all(axis=1)
            self.assertTrue(np.array_equal(x, want[ok, 0] if label.startswith('actual')
                                           else want[:, 0]), label)
            self.assertTrue(np.array_equal(y, want[ok, 1] if label.startswith('actual')
                                           else want[:, 1]), label)
        xw = float(v['wall_position'])
        self.assertTrue(any(np.allclose(x, xw) for _, x, _ in figs['wall_path.png'][0]),
                        'no line at the wall position')
        # the end point reaches the wall (0.75 mm into it at most: max_penetration_m)
        self.assertGreater(np.nanmax(st['endpoint'][:, 0]), xw)
        # bound.png: sigma values along the logged angles, the bound and H0
        th = st['theta'][np.isfinite(st['theta']).all(axis=1)]
        sig = np.array([_sigma_min(_jacobian(a, b)) for a, b in th])
        x, y = line('bound.png', '$\\sigma_{min}$ (binary64)')
        self.assertTrue(np.allclose(y, sig, rtol=1e-9, atol=0), 'sigma_min is not the logged path')
        self.assertTrue(np.array_equal(x, st['utime'][np.isfinite(st['theta']).all(axis=1)] / 1e6))
        flat = {lab.split(':')[0]: yy for lab, _, yy in figs['bound.png'][0] if len(set(yy)) == 1}
        self.assertAlmostEqual(flat['eq. (39) bound'][0], s['h0_bound'], delta=1e-15)
        self.assertAlmostEqual(next(yy[0] for k, yy in flat.items() if 'H_0' in k), s['h0'],
                               delta=1e-15)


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
