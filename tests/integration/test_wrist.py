"""The passive hydraulic wrist end to end (real sim + firmware + recorder over LCM, lockstep):
the firmware synthesizes the 66 damper values for a requested task-space accommodation
(firmware/wrist, Goswami & Peshkin 1999 eq. 17 and eqs. 2-3) and publishes WRIST_CONFIG; the sim
builds the network, acknowledges it in WRIST_STATE and, with the arm held still, pushes the
platform along each task axis and measures the steady twists (scenarios/wrist_identify.scn).

Tolerance: measured vs commanded A_t within WRIST_TOL = 1e-2, relative to the largest entry
of its block (tools/hctools/runner.py wrist_rel_err). Sources: the q16 rounding of A_j and the
dampers (amplified by |J^-1|^2 ~ 100 in the rotational block: ~1e-4), the platform moving
~0.1 mm / 1 mrad during a push (J off nominal by ~1e-3), the settling tail of the 0.08 s push
(e^-8 ~ 3e-4), the arm's base moving under the reactions. Measured: 8e-4.

Also: a non-dominant request is refused by the firmware (reason with the row on its stderr) and
nothing reaches the plant (no WRIST_CONFIG on the bus, the sim's network stays the locked
default, config_seq 0); the rigid default passes no wrist flag to either process; lcm-spy's type
database (build/hc_types.jar) decodes both new channels from the run's log."""
import json
import os
import subprocess
import unittest

import itutil

from hctools import scenario as scn

WRIST_TOL = 1e-2


class WristIdentifyLockstep(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('wrist_identify', 'wrist_identify', 'wrist_tolerance=0.01')

    def setUp(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        self.s = self.r.summary

    def test_measured_accommodation_matches_commanded(self):
        s = self.s
        self.assertTrue(s['ok'], s['failures'])
        self.assertTrue(s['expect_met'])
        self.assertLessEqual(s['wrist_At_rel_err'], WRIST_TOL)
        self.assertLessEqual(s['wrist_At_rel_err_planar'], WRIST_TOL)
        cmd, meas = s['wrist_At_commanded'], s['wrist_At_measured']
        self.assertEqual(len(cmd['planar']), 3)
        self.assertEqual(len(meas['full']), 6)
        for i, d in enumerate([0.05, 0.05, 0.015, 20, 20, 12]):
            self.assertAlmostEqual(cmd['full'][i][i], d, delta=1e-4 * d)
            self.assertAlmostEqual(meas['full'][i][i], d, delta=WRIST_TOL * (0.05 if i < 3 else 20))
        print(f"\nwrist_identify: wrist_At_rel_err {s['wrist_At_rel_err']:.3g}, planar "
              f"{s['wrist_At_rel_err_planar']:.3g}, lockstep real-time factor {s['realtime_factor']:.3g}")

    def test_config_acknowledged_and_every_message_logged(self):
        s = self.s
        self.assertTrue(s['wrist_config_published'])
        self.assertEqual(s['wrist_config_seq_acknowledged'], 1)
        self.assertEqual(s['wrist_end_stop_steps'], 0)
        itutil.assert_published_equals_logged(self, self.r)
        self.assertGreater(s['messages_published'].get('WRIST_STATE', 0), 50)
        self.assertGreater(s['messages_logged'].get('WRIST_CONFIG', 0), 0)

    def test_lcm_spy_type_database_decodes_the_wrist_channels(self):
        """The class lcm-spy picks by fingerprint (lcm.spy.LCMTypeDatabase over the project jar)
        decodes a logged WRIST_CONFIG and WRIST_STATE."""
        raw = itutil.first_payloads(os.path.join(self.r.outdir, 'run.lcmlog'),
                                    ('WRIST_CONFIG', 'WRIST_STATE'))
        self.assertEqual(set(raw), {'WRIST_CONFIG', 'WRIST_STATE'})
        self.assertIsNotNone(self.r.log().wrist_config)
        rc, lines, err = itutil.spy_decode([raw['WRIST_CONFIG'], raw['WRIST_STATE']])
        self.assertEqual(rc, 0, err)
        self.assertEqual([x.split()[0] for x in lines], ['hc.wrist_config_t', 'hc.wrist_state_t'])
        self.assertEqual(lines[0], 'hc.wrist_config_t 1')


class WristRefused(unittest.TestCase):
    def test_non_dominant_request_refused_nothing_sent(self):
        # isotropic A_t at 3 cm: A_j has every row failing (accdesign --wrist stewart6 shows it)
        r = itutil.run('wrist_refused', 'wrist_identify', 'wrist_task=0.5,0.5,0.5,20,20,20',
                       'wrist_center=0,0,0.03', 'duration=0.4', 'expect=NO_SAFE_STOP')
        self.assertEqual(r.rc, 0, r.describe())
        s = r.summary
        self.assertFalse(s['wrist_config_published'])
        self.assertNotIn('WRIST_CONFIG', s['messages_logged'])
        self.assertEqual(s['wrist_config_seq_acknowledged'], 0)
        self.assertIsNone(s.get('wrist_At_rel_err'))
        with open(os.path.join(r.outdir, 'firmware.log')) as fh:
            fw = fh.read()
        self.assertIn('REFUSED', fw)
        self.assertIn('not dominant: row', fw)


class WristRigidDefault(unittest.TestCase):
    def test_rigid_passes_no_wrist_flag(self):
        for name in ('free_space', 'wall'):
            s = scn.load(name)
            self.assertEqual(s['wrist'], 'rigid')
            sim, fw = s.sim_argv('sim', 'URL'), s.firmware_argv('fw', 'URL')
            self.assertFalse([a for a in sim if a.startswith('--wrist')], sim)
            self.assertFalse([a for a in fw if a.startswith('--wrist')], fw)


if __name__ == '__main__':
    unittest.main()


class WallWristLockstep(unittest.TestCase):
    """scenarios/wall_wrist.scn: H0 = 0.0015 m/N (violates eq. 39): through the passive wrist the
    contact is STABLE, the same push with the wrist rigid OSCILLATES (the contact rule of
    docs/scenarios.md, both runs in one summary). Measured: passive mean 4.23 N, peak-to-peak
    0.15 N (the sensor noise); rigid mean 9.2 N, peak-to-peak 145 N."""

    def test_passive_stable_where_rigid_oscillates(self):
        r = itutil.run('wall_wrist', 'wall_wrist')
        self.assertEqual(r.rc, 0, r.describe())
        self.__class__.r_set = r
        s = r.summary
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['wrist_contact_passive']['contact_verdict'], 'STABLE')
        self.assertEqual(s['wrist_contact_rigid']['contact_verdict'], 'OSCILLATING')
        self.assertGreater(s['wrist_contact_passive']['normal_force_mean_N'], 1.0)
        self.assertEqual(s['wrist_end_stop_steps'], 0)

    def test_z_rigid_repeat_takes_the_make_variables(self):
        """`make sim SCENARIO=wall_wrist clock=lockstep` (tools/run --make-var clock=lockstep):
        the rigid repeat runs on the same clock as the first run, writes its own scenario.txt
        (the make variable named as the origin) and its plots, and its contact figures equal
        those of the same repeat with clock=lockstep as an override (lockstep is deterministic)."""
        out = os.path.join(itutil.IT_DIR, 'wall_wrist_make_var')
        p = subprocess.run([itutil.PY, itutil.RUN, 'wall_wrist', '--make-var', 'clock=lockstep',
                            '--out', out], cwd=itutil.ROOT, capture_output=True, text=True,
                           timeout=300)
        self.assertEqual(p.returncode, 0, p.stdout[-3000:] + p.stderr[-3000:])
        with open(os.path.join(out, 'rigid', 'summary.json')) as fh:
            s2 = json.load(fh)
        self.assertEqual(s2['clock'], 'lockstep')
        with open(os.path.join(out, 'rigid', 'scenario.txt')) as fh:
            txt = fh.read()
        self.assertIn('clock = lockstep    # make variable clock', txt)
        self.assertIn('wrist = rigid    # wrist_compare: the rigid repeat', txt)
        for f in ('contact_force.png', 'timing.png', 'wall_path.png'):
            self.assertTrue(os.path.isfile(os.path.join(out, 'rigid', f)), f)
        self.assertIn('plots           rigid/contact_force.png', p.stdout)
        self.assertIn('wrist rigid     contact OSCILLATING (lockstep)', p.stdout)
        ref = getattr(self, 'r_set', None)
        if ref is not None and ref.rc == 0:
            self.assertEqual(s2['normal_force_pp_N'],
                             ref.summary['wrist_contact_rigid']['normal_force_pp_N'])
