"""Free-space tracking, real processes (sim + firmware + logger over LCM), lockstep.

Bounds on the tracking error, from what a run measures (10 s of scenarios/free_space.scn,
min-jerk waypoints, default gains): RMS 6e-6 / 5e-6 rad and max 1.8e-5 / 1.4e-5 rad on
joints 1 / 3, i.e. about one LSB of the firmware's Q15.16 angles (1.5e-5 rad): the eq. (29)
feedforward matches the simulated plant. Without the feedforward, the PD part alone would
have to produce the ~2.5 N m peak torque of this trajectory, an error near 2.5/400 = 6 mrad.
The bounds, RMS < 1e-4 rad and max < 5e-4 rad, leave 15-25x margin over the measurement
and still fail an order of magnitude below a controller without working feedforward.
"""
import os
import unittest

import itutil

RMS_MAX_RAD = 1e-4
ERR_MAX_RAD = 5e-4
PLOTS = ('joints.png', 'tracking_error.png', 'torques.png', 'timing.png', 'workspace.png')


class FreeSpaceLockstep(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('free_space', 'free_space', plot=True)

    def setUp(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        self.s = self.r.summary

    def test_run_completes_10_simulated_seconds_and_reports_its_speed(self):
        s = self.s
        self.assertTrue(s['ok'], s['failures'])
        self.assertAlmostEqual(s['sim_seconds'], 10.0, places=3)
        self.assertEqual(s['clock'], 'lockstep')
        self.assertEqual(s['sim_status'], 'DONE')
        self.assertEqual(s['exit_codes'], {'logger': 0, 'firmware': 0, 'sim': 0})
        # lockstep: every state answered exactly once, no re-sends
        self.assertEqual(s['sim']['commands_received'], 10000)
        self.assertEqual(s['sim']['command_timeouts'], 0)
        print(f"\n    free_space lockstep: {s['sim_seconds']:.1f} s simulated in "
              f"{s['wall_seconds']:.2f} s wall, sim/wall = {s['realtime_factor']:.1f} "
              f"(wall < sim: {s['wall_seconds'] < s['sim_seconds']})", end=' ')

    def test_tracking_error_within_bounds_on_both_joints(self):
        s = self.s
        self.assertEqual(s['tracking_samples'], 10000)
        for j in range(2):
            self.assertLess(s['tracking_rms_rad'][j], RMS_MAX_RAD, f'joint {j}')
            self.assertLess(s['max_tracking_err_rad'][j], ERR_MAX_RAD, f'joint {j}')
        print(f"\n    tracking rms {s['tracking_rms_rad']} rad, max {s['max_tracking_err_rad']} rad",
              end=' ')

    def test_no_safe_stop_and_goal_reached(self):
        s = self.s
        self.assertEqual(s['safe_stops'], 0)
        self.assertEqual(s['stop_reason'], 'NONE')
        self.assertEqual(s['mode_at_sim_end'], 'AT_GOAL')
        self.assertIn(s['mode_final'], ('AT_GOAL', 'TRACKING'))
        self.assertEqual(s['states_rejected'], 0)

    def test_every_published_message_is_in_the_log(self):
        itutil.assert_published_equals_logged(self, self.r)

    def test_plots_are_written(self):
        for p in PLOTS:
            path = os.path.join(self.r.outdir, p)
            self.assertTrue(os.path.isfile(path), p)
            self.assertGreater(os.path.getsize(path), 10000, p)


class FreeSpaceRealtimeSmoke(unittest.TestCase):
    """2 s on the real-time clock: the default mode of `make sim` works end to end.
    Nothing about timing is asserted (the machine is shared); deadline misses are printed."""

    def test_realtime_run_completes_and_logs_everything(self):
        r = itutil.run('free_space_rt', 'free_space', 'clock=realtime', 'duration=2')
        self.assertEqual(r.rc, 0, r.describe())
        s = r.summary
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['clock'], 'realtime')
        self.assertAlmostEqual(s['sim_seconds'], 2.0, places=3)
        self.assertEqual(s['safe_stops'], 0)
        itutil.assert_published_equals_logged(self, r)
        print(f"\n    realtime: {s['wall_seconds']:.2f} s wall for 2 s, {s['ticks']} ticks, "
              f"{s['deadline_misses']} deadline misses, max tick {s['max_tick_us']} us, "
              f"rms {s['tracking_rms_rad']} rad", end=' ')


if __name__ == '__main__':
    unittest.main()
