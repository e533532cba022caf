"""Workspace obstacles and whole-arm force sensing on the bus: build/bin/sim in lockstep with a
scripted joint PD controller (this test) that turns link 2 into a hidden box (the Fig. 18 case
of Connolly & Grupen 1992: a link, not the end point, meets an obstacle the map lacks), the
ARM_STATE.tau_ext it reports, the SIM_STATUS ground truth, the blow-up and start-up refusals;
then the real firmware through tools/run with the same hidden box (summary.json)."""
import math
import os
import statistics
import subprocess
import sys
import unittest

import itutil
from test_sim_plant_wall import SIM, LockstepSim

sys.path.insert(0, os.path.join(itutil.ROOT, 'build', 'gen', 'python'))
from hc import sim_status_t  # noqa: E402
from hctools import scenario as scn  # noqa: E402

# Link 2 at theta3 = 1.2 rad runs from the elbow (0.5, 0) at 1.2 rad; the box is 0.07 m to its
# left (counter-clockwise): turning theta3 towards 1.6 rad brings link 2 (not the end point)
# against the box's corner (0.52, 0.25) at theta3 ~ 1.41 rad.
BOX = '0.45,0.25,0.52,0.35'
NOISE = 0.02        # N m: the default --tau-ext-noise


def pd_to(q3):
    """Joint PD: theta1 held at 0, theta3 driven towards q3 (N m)."""
    return lambda s: [200.0 * (0.0 - s.theta[0]) - 20.0 * s.theta_dot[0],
                      20.0 * (q3 - s.theta[1]) - 2.0 * s.theta_dot[1]]


class HiddenBoxOnLink2(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.sim = LockstepSim('obstacles_hidden', ['--duration', '1.5', '--hidden-obstacles', BOX],
                              pd_to(1.6))
        cls.rc = cls.sim.run()

    def test_run_completes(self):
        self.assertEqual(self.rc, 0, self.sim.text)
        self.assertEqual(len(self.sim.states), 1500)

    def test_tau_ext_is_noise_before_and_pushes_link_2_back_after_contact(self):
        st = self.sim.states
        before = [s for s in st if s.theta[1] < 1.3]          # well before the contact
        self.assertGreater(len(before), 20)
        for s in before:
            self.assertLess(max(abs(x) for x in s.tau_ext), 6 * NOISE, f'state {s.seq}')
        last = st[-1]
        print(f"\n    at rest on the box: theta {last.theta[0]:.4f}, {last.theta[1]:.4f} rad, "
              f"tau_ext {last.tau_ext[0]:.3f}, {last.tau_ext[1]:.3f} N m, motor "
              f"{last.tau_applied[0]:.3f}, {last.tau_applied[1]:.3f} N m", end=' ')
        self.assertGreater(last.theta[1], 1.35)               # stopped by the box, short of 1.6
        self.assertLess(last.theta[1], 1.45)
        # the box turns link 2 back (clockwise) and, through link 2, joint 1 too
        self.assertLess(last.tau_ext[1], -2.0)
        self.assertLess(last.tau_ext[0], -2.0)
        # at rest the sensed torque balances the motors up to the identified plant's Coulomb
        # friction (0.5, 0.2 N m) and the noise
        self.assertAlmostEqual(last.tau_ext[0], -last.tau_applied[0], delta=0.5 + 6 * NOISE)
        self.assertAlmostEqual(last.tau_ext[1], -last.tau_applied[1], delta=0.2 + 6 * NOISE)
        # the F/T sensor at the end point does not see a contact on link 2
        self.assertLess(math.hypot(last.wrench[0], last.wrench[1]), 1.0)

    def test_sim_status_ground_truth(self):
        fin = self.sim.final()
        self.assertIsNotNone(fin)
        print(f"\n    min clearance {fin.min_clearance * 1e3:.3f} mm, {fin.obstacle_contacts} "
              f"contact(s), {fin.obstacle_contact_steps} steps, max force "
              f"{fin.max_obstacle_force:.1f} N, last {fin.obstacle_force:.2f} N", end=' ')
        self.assertEqual(tuple(fin.link_touched), (0, 1))
        self.assertEqual(fin.hidden_touched, 1)
        self.assertGreaterEqual(fin.obstacle_contacts, 1)
        self.assertGreater(fin.obstacle_contact_steps, 5000)    # resting on it from ~0.3 s on
        # a pressed soft contact penetrates (F/K ~ 15 N / 5e4 N/m = 0.3 mm), within the limit
        self.assertLess(fin.min_clearance, 0.0)
        self.assertGreater(fin.min_clearance, -0.02)
        self.assertGreater(fin.obstacle_force, 1.0)
        self.assertGreaterEqual(fin.max_obstacle_force, fin.obstacle_force)

    def test_banner_and_summary_line(self):
        banner = self.sim.text.splitlines()[0]
        self.assertIn(f'obstacles: 0 known [], 1 hidden [{BOX}], link radius 0.03,0.03 m', banner)
        self.assertIn('stiffness 50000 N/m', banner)
        self.assertIn('tau_ext noise 0.02 N m', banner)
        self.assertIn('obstacles: min clearance', self.sim.text)
        self.assertIn('links touched 0,1, hidden touched 1', self.sim.text)


class Deterministic(unittest.TestCase):
    def test_two_runs_with_a_hidden_box_are_bit_identical(self):
        runs = []
        for i in (1, 2):
            sim = LockstepSim(f'obstacles_det_{i}', ['--duration', '0.5', '--hidden-obstacles',
                                                      BOX], pd_to(1.6))
            self.assertEqual(sim.run(), 0, sim.text)
            runs.append([s.encode() for s in sim.states])
        self.assertEqual(len(runs[0]), 500)
        self.assertEqual(runs[0], runs[1])


class NoObstacles(unittest.TestCase):
    def test_tau_ext_is_only_noise(self):
        sim = LockstepSim('obstacles_none', ['--duration', '1.0'], pd_to(1.6))
        self.assertEqual(sim.run(), 0, sim.text)
        for j in (0, 1):
            x = [s.tau_ext[j] for s in sim.states]
            m, sd = statistics.fmean(x), statistics.pstdev(x)
            print(f"\n    joint {'13'[j]}: tau_ext mean {m:.5f}, std {sd:.5f} N m over {len(x)}",
                  end=' ')
            self.assertLess(abs(m), 5 * NOISE / math.sqrt(len(x)))
            self.assertAlmostEqual(sd, NOISE, delta=0.15 * NOISE)   # 5 sigma of the std
        fin = sim.final()
        self.assertEqual(fin.min_clearance, 1e9)
        self.assertEqual((tuple(fin.link_touched), fin.hidden_touched, fin.obstacle_contacts),
                         ((0, 0), 0, 0))
        self.assertIn('no obstacles; tau_ext noise 0.02 N m', sim.text.splitlines()[0])

    def test_noise_0_gives_exact_zeros(self):
        sim = LockstepSim('obstacles_none_exact', ['--duration', '0.2', '--tau-ext-noise', '0'],
                          pd_to(1.6))
        self.assertEqual(sim.run(), 0, sim.text)
        self.assertTrue(all(tuple(s.tau_ext) == (0.0, 0.0) for s in sim.states))


class Limits(unittest.TestCase):
    def test_penetration_beyond_the_limit_is_a_blowup(self):
        sim = LockstepSim('obstacles_blowup', ['--duration', '2', '--hidden-obstacles', BOX,
                                               '--obstacle-stiffness', '1000',
                                               '--obstacle-max-penetration', '0.005'], pd_to(1.6))
        self.assertEqual(sim.run(), 3, sim.text)
        fin = sim.final()
        self.assertIsNotNone(fin, 'no final SIM_STATUS')
        self.assertEqual(fin.status, sim_status_t.STATUS_BLOWUP)
        for want in ('obstacle penetration', 'of link 2 into hidden box 1 (0.45,0.25,0.52,0.35)',
                     'beyond --obstacle-max-penetration 0.005 m at t='):
            self.assertIn(want, fin.detail)
        self.assertLess(fin.min_clearance, -0.005)
        self.assertGreater(fin.min_clearance, -0.0052)    # stopped at the step it went beyond

    def test_start_inside_a_box_exits_2_naming_link_and_box(self):
        p = subprocess.run([SIM, '--clock', 'lockstep', '--obstacles',
                            '0,0,0.1,0.1;0.2,-0.1,0.3,0.1'], capture_output=True, text=True,
                           timeout=10)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("bad value '0,1.2' for --theta0 with --obstacles: link 1 starts inside "
                      "known box 1 (0,0,0.1,0.1)", p.stderr)

    def test_bad_box_exits_2_naming_flag_box_and_value(self):
        p = subprocess.run([SIM, '--hidden-obstacles', '0,0,1,1;0.5,0.2,0.4,0.3'],
                           capture_output=True, text=True, timeout=10)
        self.assertEqual(p.returncode, 2)
        self.assertIn("bad value '0,0,1,1;0.5,0.2,0.4,0.3' for --hidden-obstacles: box 2 "
                      "('0.5,0.2,0.4,0.3'): x0 is not below x1; allowed", p.stderr)


class ScenarioKeys(unittest.TestCase):
    def write(self, name, text):
        os.makedirs(itutil.IT_DIR, exist_ok=True)
        path = os.path.join(itutil.IT_DIR, name + '.scn')
        with open(path, 'w') as fh:
            fh.write(text)
        return path

    def test_bad_box_named_with_file_line_and_reason(self):
        path = self.write('obst_bad', 'duration = 1\n# a comment\nhidden_obstacles = '
                          '0.45,0.25,0.52,0.35; 0.5,0.2,0.4,0.3\n')
        with self.assertRaises(scn.ScenarioError) as e:
            scn.load(path)
        msg = str(e.exception)
        self.assertIn("obst_bad.scn:3: key 'hidden_obstacles'", msg)
        self.assertIn("box 2 ('0.5,0.2,0.4,0.3'): x0 is not below x1", msg)
        self.assertIn('x0 < x1, y0 < y1', msg)

    def test_start_inside_a_box_refused_before_anything_starts(self):
        with self.assertRaises(scn.ScenarioError) as e:
            scn.load('free_space', ['obstacles=0.2,-0.1,0.3,0.1'])
        self.assertIn("key 'theta0'", str(e.exception))
        self.assertIn('puts link 1 inside box 1 of obstacles', str(e.exception))

    def test_sim_argv_and_boxes(self):
        plain = scn.load('free_space').sim_argv('sim', 'url')
        self.assertNotIn('--link-radius', plain)           # no boxes: no obstacle flags
        self.assertEqual(plain[-2:], ['--tau-ext-noise', '0.02'])
        sc = scn.load('free_space', [f'hidden_obstacles={BOX};', 'link_radius=0.02,0.04',
                                     'tau_ext_noise=0'])
        argv = sc.sim_argv('sim', 'url')
        self.assertEqual(argv[argv.index('--hidden-obstacles') + 1], BOX)
        self.assertNotIn('--obstacles', argv)
        self.assertEqual(argv[argv.index('--link-radius') + 1], '0.02,0.04')
        self.assertEqual(argv[argv.index('--tau-ext-noise') + 1], '0')
        self.assertEqual(sc.obstacle_boxes('hidden_obstacles'), [(0.45, 0.25, 0.52, 0.35)])
        self.assertEqual(sc.obstacle_boxes(), [])
        # the Python distance is the sim's (docs/arm.md §14)
        self.assertAlmostEqual(scn.box_segment_distance((1, 1, 2, 3), (2.5, 0), (3, 0.5)),
                               0.75 * math.sqrt(2), places=12)
        self.assertAlmostEqual(scn.box_segment_distance((1, 1, 2, 3), (0, 4), (4, 0)), -0.5,
                               places=12)


class FirmwareThroughToolsRun(unittest.TestCase):
    """The real firmware (which knows nothing of the box) tracks waypoints that turn link 2
    through the hidden box: the box stops it, summary.json reports the contact."""

    def test_summary_reports_the_hidden_contact(self):
        r = itutil.run('obstacles_fw', 'free_space', 'duration=2', 'waypoints=0,1.2,0;0,1.6,1.0',
                       f'hidden_obstacles={BOX}', 'expect=NO_SAFE_STOP')
        self.assertEqual(r.rc, 0, r.describe())
        s = r.summary
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['links_touched'], [False, True])
        self.assertIs(s['hidden_touched'], True)
        self.assertGreaterEqual(s['contacts'], 1)
        self.assertLess(s['min_clearance_m'], 0.0)
        self.assertGreater(s['max_contact_force_N'], 10.0)
        with open(os.path.join(r.outdir, 'sim.log')) as fh:
            self.assertIn('--hidden-obstacles', fh.readline())
        itutil.assert_published_equals_logged(self, r)

    def test_without_obstacles_the_fields_are_null(self):
        r = itutil.run('obstacles_fw_none', 'free_space', 'duration=0.3', 'expect=NO_SAFE_STOP')
        self.assertEqual(r.rc, 0, r.describe())
        for k in ('min_clearance_m', 'contacts', 'max_contact_force_N', 'links_touched',
                  'hidden_touched'):
            self.assertIn(k, r.summary)
            self.assertIsNone(r.summary[k], k)


if __name__ == '__main__':
    unittest.main()
