"""Harmonic velocity control in the closed loop (Connolly & Grupen 1992, sections 5-8), run
by the physics: the real sim (identified plant, ODE boxes, whole-arm torque sensing), the
firmware in field mode (the c-space field built and relaxed in it, V = V0 + A F integrated
into the eq. (29) reference) and the recorder over LCM, lockstep.

Each outcome is read from what ran (the final CONTROLLER_STATUS, SIM_STATUS's ground truth,
the logged states and HARMONIC_FIELD), not from the scenario: the modes are entered by the
physics.
"""
import concurrent.futures
import os
import unittest

import numpy as np

import itutil

RUNS = {
    # name: (scenario, overrides)
    'reach': ('reach', ('duration=9',)),
    'unmodelled': ('unmodelled', ('duration=17',)),
    # the noise seed that walled the arm in (NO_PATH) when learning took the last tick's F
    'unmodelled_seed7': ('unmodelled', ('duration=17', 'seed=7')),
    # the same first impact without the collision reflex (on by default)
    'unmodelled_no_reflex': ('unmodelled', ('duration=3', 'reflex=off')),
    'chair': ('chair', ('duration=13',)),
    'no_path': ('no_path', ('duration=1.5',)),
    'two_goal': ('two_goal', ('duration=6',)),
    'k_high': ('reach', ('duration=9', 'k=0.99')),
    'k_low': ('reach', ('duration=9', 'k=0.01')),
}
_results = {}


def result(name):
    """The runs go two at a time (2 cores); each test waits for the one it reads."""
    if not _results:
        pool = concurrent.futures.ThreadPoolExecutor(max_workers=2)
        for n, (scn, ov) in RUNS.items():
            _results[n] = pool.submit(itutil.run, f'field_{n}', scn, *ov, timeout=300)
        pool.shutdown(wait=False)
    return _results[name].result()


class FieldVerdict(unittest.TestCase):
    """The summary's one-line goal verdict never contradicts the figures beside it."""

    def test_a_goal_reached_then_left_says_both(self):
        from hctools.verdict import field_verdict
        self.assertEqual(field_verdict({'reached_goal': True, 'time_to_goal_s': 3.1}),
                         'reached the goal')
        self.assertEqual(field_verdict({'reached_goal': False, 'no_path': True}), 'NO PATH')
        left = field_verdict({'reached_goal': False, 'no_path': False, 'time_to_goal_s': 3.1,
                              'mode_final': 'SAFE_STOP'})
        self.assertIn('reached the goal at t = 3.10 s', left)
        self.assertIn('SAFE_STOP', left)
        self.assertEqual(field_verdict({'reached_goal': False, 'no_path': False,
                                        'time_to_goal_s': None}), 'goal not reached')


class FieldRun(unittest.TestCase):
    def ok(self, name):
        r = result(name)
        self.assertIsNotNone(r.summary, r.describe())
        return r, r.summary


class Reach(FieldRun):
    def test_arrives_without_touching(self):
        r, s = self.ok('reach')
        self.assertEqual(r.rc, 0, r.describe())
        self.assertTrue(s['reached_goal'], s['failures'])
        self.assertEqual(s['contacts'], 0)
        self.assertGreater(s['min_clearance_m'], 0.0)
        self.assertEqual(s['learned_cells'], 0)
        self.assertLess(s['time_to_goal_s'], 9.0)
        self.assertEqual(s['contact_encounters'], [])
        self.assertIsNone(s['peak_contact_force_N'])
        itutil.assert_published_equals_logged(self, r)

    def test_the_field_is_on_the_bus_and_the_budget_holds(self):
        r, s = self.ok('reach')
        log = r.log()
        self.assertGreater(log.counts['HARMONIC_FIELD'], 0)
        f = log.final_field()
        self.assertEqual((f.rows, f.cols), (64, 64))
        self.assertEqual(f.n_cells, 64 * 64)
        self.assertTrue(f.is_final)
        cells = np.array(f.cell)
        self.assertGreater((cells == 1).sum(), 0)            # the box, limits and band
        self.assertGreater((cells == 2).sum(), 0)            # the goal
        phi = np.array(f.phi)
        self.assertTrue(((phi >= 0) & (phi <= 1)).all())
        self.assertLessEqual(s['relax_work_max'], s['relax_budget'])
        self.assertGreater(s['relax_work_max'], 0)           # the tick relaxed (1e-5 -> 1e-7)
        self.assertLessEqual(f.residual, 1e-7 * 1.01)


    def test_lcm_spy_decodes_the_field_channels(self):
        r, _ = self.ok('reach')
        raw = itutil.first_payloads(os.path.join(r.outdir, 'run.lcmlog'),
                                    ('HARMONIC_FIELD', 'CONTROLLER_STATUS'))
        self.assertEqual(set(raw), {'HARMONIC_FIELD', 'CONTROLLER_STATUS'})
        rc, lines, err = itutil.spy_decode([raw['HARMONIC_FIELD'], raw['CONTROLLER_STATUS']])
        self.assertEqual(rc, 0, err)
        self.assertEqual([x.split()[0] for x in lines],
                         ['hc.harmonic_field_t', 'hc.controller_status_t'])


class Unmodelled(FieldRun):
    def test_touches_follows_the_equipotential_learns_and_arrives(self):
        r, s = self.ok('unmodelled')
        self.assertEqual(r.rc, 0, r.describe())
        self.assertTrue(s['hidden_touched'])
        self.assertGreaterEqual(s['contacts_sensed'], 1)
        self.assertGreater(s['equipotential_ticks'], 100)
        self.assertGreaterEqual(s['learned_cells'], 1)
        self.assertTrue(s['reached_goal'], s['failures'])
        self.assertEqual(s['safe_stops'], 0)
        self.assertLess(s['end_point_clearance_in_contact_m'], 0.04)     # the end point touched

    def test_learned_cells_are_in_the_published_field(self):
        r, s = self.ok('unmodelled')
        f = r.log().final_field()
        self.assertEqual(f.n_learned, s['learned_cells'])
        cells = np.array(f.cell)
        self.assertEqual(sorted(np.flatnonzero(cells == 3).tolist()), sorted(f.learned))
        # learned where the hidden box is in c-space (learned_in_obstacle below)
        inside = learned_in_obstacle(self, s, f)
        print(f'\n    learned cells: {len(inside)}, their squares inside the hidden box\'s '
              f'c-space obstacle (fraction of each): '
              f'{ {i: round(x, 2) for i, x in sorted(inside.items())} }', end=' ')
        v = s['scenario_values']
        in_obstacle = _in_obstacle_fn(s, f)
        lo, hi = np.array(f.theta_lo), np.array(f.theta_hi)
        size = (hi - lo) / np.array([f.cols, f.rows])
        # the check can fail: the start's and the goal's cells are far from the box
        cell_of = lambda th: (int((th[1] - lo[1]) // size[1]) * f.cols
                              + int((th[0] - lo[0]) // size[0]))
        for key in ('theta0', 'goal'):
            th = [float(x) for x in v[key].split(',')]
            self.assertEqual(in_obstacle(cell_of(th), 1), 0.0, key)


def _in_obstacle_fn(s, f):
    """in_obstacle(cell, grow): the fraction of cell's square (grown by `grow` cells on every
    side; 16 x 16 samples per cell) whose configurations put a link into the scenario's
    hidden box. The c-space obstacle is computed here, independently of the firmware and the
    sim: a configuration is in it when a link capsule (axis from joint to joint, radius
    link_radius; the 0.02 m tool sphere lies inside link 2's 0.03 m end cap) overlaps the box
    hidden_obstacles, in the plane."""
    v = s['scenario_values']
    box = [float(x) for x in v['hidden_obstacles'].split(',')]
    radius = [float(x) for x in v['link_radius'].split(',')]
    lo, hi = np.array(f.theta_lo), np.array(f.theta_hi)
    size = (hi - lo) / np.array([f.cols, f.rows])

    def in_obstacle(cell, grow):
        rr, cc = divmod(cell, f.cols)
        u = (np.arange(-grow * 16, (1 + grow) * 16) + 0.5) / 16
        t1, t3 = np.meshgrid(lo[0] + (cc + u) * size[0], lo[1] + (rr + u) * size[1])
        return float((_link_box_clearance(t1, t3, box, radius) <= 0).mean())
    return in_obstacle


def learned_in_obstacle(test, s, f):
    """Asserts every learned cell of the final field f lies in the hidden box's c-space
    obstacle within one cell, the grid's resolution: the firmware learns the neighbour of the
    arm's own cell on the -F side, rounded to one of the 8 directions
    (docs/harmonic_navigation.md section 5), and the arm in contact is on the obstacle's
    boundary, so a learned cell may lie just outside it, never further than a cell. Returns
    {cell: fraction of its square inside}."""
    in_obstacle = _in_obstacle_fn(s, f)
    inside = {i: in_obstacle(i, 0) for i in f.learned}
    for i in f.learned:
        test.assertGreater(in_obstacle(i, 1), 0.0,
                           f'learned cell {i} is more than a cell outside the hidden box '
                           f'in c-space (inside fractions {inside})')
    return inside


L1, L2 = 0.50, 0.45     # m: link lengths (docs/arm.md; the plant's are the model's)


def _link_box_clearance(t1, t3, box, radius):
    """Per configuration (arrays t1, t3, rad): the smaller of the two links' clearances to the
    axis-aligned box (x0, y0, x1, y1): distance from the link's axis (201 points from joint to
    joint, 2.5 mm apart) to the box, minus the link's radius; <= 0 where the link overlaps it."""
    x0, y0, x1, y1 = box
    elbow = np.stack([L1 * np.cos(t1), L1 * np.sin(t1)], -1)
    end = elbow + np.stack([L2 * np.cos(t1 + t3), L2 * np.sin(t1 + t3)], -1)
    u = np.linspace(0.0, 1.0, 201)[:, None]
    out = None
    for a, b, r in ((np.zeros_like(elbow), elbow, radius[0]), (elbow, end, radius[1])):
        pts = a[..., None, :] + u * (b - a)[..., None, :]
        dx = np.maximum(np.maximum(x0 - pts[..., 0], pts[..., 0] - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - pts[..., 1], pts[..., 1] - y1), 0.0)
        c = np.hypot(dx, dy).min(-1) - r
        out = c if out is None else np.minimum(out, c)
    return out


class UnmodelledOtherSeed(FieldRun):
    def test_a_bouncing_contact_does_not_wall_the_arm_in(self):
        """Seed 7 changes the sensor noise and so the contact history. Learning from the last
        tick's F of a bouncing contact marked free cells there and closed the arm into a pocket
        against the singular band (NO_PATH at 28 s); from the dwell's mean F it learns the box
        (docs/harmonic_navigation.md section 5)."""
        r, s = self.ok('unmodelled_seed7')
        self.assertEqual(r.rc, 0, r.describe())
        self.assertFalse(s['no_path'])
        self.assertTrue(s['reached_goal'], s['failures'])
        self.assertGreaterEqual(s['learned_cells'], 1)
        learned_in_obstacle(self, s, r.log().final_field())


def passive_peak(log, k):
    """v sqrt(k m): the peak of the arm's effective mass m at the first contact running at the end
    point's speed v into a spring k with nothing else acting (tools/plot_reflex.py's estimate;
    the firmware's model M, hctools.kin)."""
    from hctools import kin
    st = log.state
    i = int(np.flatnonzero(np.asarray(st['truth_contact']) != 0)[0])
    t1, t3 = st['theta'][i - 1]
    J, M = np.array(kin.jacobian(t1, t3)), np.array(kin.mass(t3))
    v = J @ st['theta_dot'][i - 1]
    u = v / np.hypot(*v)
    return float(np.hypot(*v)) * np.sqrt(k / float(u @ J @ np.linalg.solve(M, J.T) @ u))


class Reflex(FieldRun):
    def test_the_reflex_takes_a_third_off_the_first_impact(self):
        """The collision reflex (on by default, firmware/loop/loop_reflex.c) stops the arm from
        the first state that shows the contact. Its first impact against the passive estimate
        v sqrt(k m) of the same approach (measured 78.9 N against 140 N: 44 % below) and against
        the same run without the reflex (114.7 N: the following's normal damping alone;
        docs/contact_sensing.md). The runs are lockstep: the physics is the same whatever the
        load."""
        r_on, on = self.ok('unmodelled')
        r_off, off = self.ok('unmodelled_no_reflex')
        self.assertEqual((on['scenario_values']['reflex'], off['scenario_values']['reflex']),
                         ('on', 'off'))
        first_on, first_off = on['contact_encounters'][0], off['contact_encounters'][0]
        # the same approach: the same first touch (to the period)
        self.assertAlmostEqual(first_on['t_start_s'], first_off['t_start_s'], delta=0.0011)
        passive = passive_peak(r_on.log(), float(on['scenario_values']['obstacle_stiffness']))
        self.assertGreater(passive, 120.0)
        self.assertLess(first_on['peak_force_N'], 0.65 * passive, (first_on, passive))
        self.assertLess(first_on['peak_force_N'], 0.8 * first_off['peak_force_N'],
                        (first_on, first_off))
        self.assertLessEqual(first_on['detection_latency_ms'], 2.0)


class Chair(FieldRun):
    def test_a_link_not_the_end_point_is_deflected(self):
        r, s = self.ok('chair')
        self.assertEqual(r.rc, 0, r.describe())
        self.assertTrue(s['hidden_touched'])
        self.assertEqual(s['links_touched'], [False, True])
        # the end point stayed clear of the post while the link pressed on it: the median
        # distance in contact is several cm (an end-point contact keeps it within the 0.03 m
        # link radius, as in unmodelled)
        self.assertGreater(s['end_point_clearance_in_contact_m'], 0.05)
        self.assertGreater(s['equipotential_ticks'], 0)
        self.assertTrue(s['reached_goal'], s['failures'])

    def test_contact_encounters_against_the_truth(self):
        """summary.json's contact encounters (tools/hctools/encounters.py) of a run whose
        link 2 meets the hidden post: their structure, every one sensed (ideal sensing) but a
        graze lighter than the threshold, the peak against the sim's own maximum, the printed line."""
        r, s = self.ok('chair')
        enc = s['contact_encounters']
        self.assertGreaterEqual(len(enc), 1)
        self.assertEqual(s['contact_sensing'], s['scenario_values']['contact_sensing'])
        self.assertIn('following_force', s)
        keys = {'t_start_s', 't_end_s', 'peak_force_N', 'separations', 'detection_latency_ms',
                'following_force_N', 'following_torque_Nm'}
        prev_end = -1.0
        for e in enc:
            self.assertEqual(set(e), keys)
            self.assertLessEqual(e['t_start_s'], e['t_end_s'])
            self.assertGreaterEqual(e['t_start_s'] - prev_end, 0.3)     # GAP_S apart
            prev_end = e['t_end_s']
            self.assertGreater(e['peak_force_N'], 0.0)
            self.assertIsInstance(e['separations'], int)
            self.assertGreaterEqual(e['separations'], 0)
            if e['detection_latency_ms'] is None:
                # a graze below what the 2 N m threshold can sense (about 4-5 N at the link's
                # 0.4-0.5 m of lever) may pass unsensed; nothing heavier
                self.assertLess(e['peak_force_N'], 4.0, e)
                continue
            self.assertLess(e['detection_latency_ms'], 50.0, e)
            fol = e['following_force_N']
            if fol is not None:
                self.assertLessEqual(fol['p10'], fol['p50'])
                self.assertLessEqual(fol['p50'], fol['p90'])
                self.assertLessEqual(fol['p90'], e['peak_force_N'])
                tq = e['following_torque_Nm']
                self.assertLessEqual(tq['p10'], tq['p50'])
                self.assertLessEqual(tq['p50'], tq['p90'])
        self.assertTrue(any(e['following_force_N'] for e in enc), enc)
        self.assertEqual(s['peak_contact_force_N'], max(e['peak_force_N'] for e in enc))
        # the sim's final SIM_STATUS keeps its own maximum over the physics steps
        self.assertAlmostEqual(s['peak_contact_force_N'], s['max_contact_force_N'],
                               delta=0.01 * s['max_contact_force_N'])
        self.assertEqual(s['false_contacts'], 0)
        self.assertIn(f"contact         {len(enc)} encounter(s): peak ", r.stdout)


class NoPath(FieldRun):
    def test_reports_no_path_and_does_not_move(self):
        r, s = self.ok('no_path')
        self.assertEqual(r.rc, 0, r.describe())
        self.assertTrue(s['no_path'])
        self.assertEqual(s['mode_final'], 'NO_PATH')
        modes = set(r.log().command['mode'].tolist())
        self.assertEqual(modes, {4}, f'modes seen {modes}: NO_PATH from the first tick')
        th = r.log().state['theta']
        self.assertLess(np.abs(th - th[0]).max(), 2e-3)      # a few encoder counts of settling
        self.assertEqual(s['final_phi'], 1.0)


class TwoGoal(FieldRun):
    def test_one_of_the_goals(self):
        r, s = self.ok('two_goal')
        self.assertEqual(r.rc, 0, r.describe())
        self.assertTrue(s['reached_goal'], s['failures'])
        th = r.log().state['theta'][-1]
        goals = np.array([[1.6, 1.2], [-1.6, 1.2]])
        self.assertLess(np.min(np.linalg.norm(goals - th, axis=1)), 0.25)


class KOrdering(FieldRun):
    def test_clearance_grows_with_k(self):
        _, hi = self.ok('k_high')
        _, lo = self.ok('k_low')
        self.assertTrue(hi['reached_goal'] and lo['reached_goal'])
        # Dirichlet-heavy fields repel from the box, Neumann-heavy ones graze it
        self.assertGreater(hi['min_clearance_m'], lo['min_clearance_m'] + 0.01,
                           f"k = 0.99: {hi['min_clearance_m']}, k = 0.01: {lo['min_clearance_m']}")


if __name__ == '__main__':
    unittest.main()
