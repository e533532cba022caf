"""Free-space tracking, real processes (sim + firmware + logger over LCM), lockstep.

On the default plant (`plant = identified`: parameters off by a few %, a 0.25 kg tool the
model leaves out, viscous and Coulomb joint friction, 16-bit encoders, velocity and
current-loop lags, one period of command delay; docs/arm.md "The plant") the error is set
by the Coulomb friction, which eq. (29) has no term for: at rest the PD must hold it, an
error of tau_c / Kp = 0.5/400 = 1.25e-3 rad (joint 1) and 0.2/200 = 1.0e-3 rad (joint 3),
exactly what a run ends with. Measured over the 10 s of scenarios/free_space.scn: RMS
1.44e-3 / 1.15e-3 rad, max 2.05e-3 / 1.77e-3 rad. Bounds: RMS < 3e-3 rad, max < 4e-3 rad
(about 2x the measurement, and still 1.5x below a controller without the feedforward,
whose PD alone must produce the ~2.5 N m peak torque: 6e-3 rad).

On the exact plant (`plant = exact`, `command_delay = 0`: the firmware's own model, ideal
sensing, no delay) the feedforward cancels the dynamics: RMS 6e-6 / 5e-6 rad, max 1.8e-5 /
1.4e-5 rad, about one LSB of Q15.16 (1.5e-5 rad); bounds RMS < 1e-4, max < 5e-4 rad.
"""
import os
import unittest

import itutil

RMS_MAX_RAD = 3e-3          # identified plant (the default)
ERR_MAX_RAD = 4e-3
FRICTION_ERR_RAD = (0.5 / 400, 0.2 / 200)   # tau_c / Kp: the static error at the goal
EXACT_RMS_MAX_RAD = 1e-4    # exact plant, no command delay
EXACT_ERR_MAX_RAD = 5e-4
PLOTS = ('joints.png', 'tracking_error.png', 'torques.png', 'wrench.png', 'timing.png',
         'workspace.png')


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

    def test_error_at_the_goal_is_the_coulomb_friction_over_kp(self):
        # the last command: the arm holds the goal against static friction
        rl = self.r.log()
        ci, si = itutil.logread.match_commands(rl)
        err = rl.command['theta_d'][ci[-1]] - rl.state['theta'][si[-1]]
        for j in range(2):
            self.assertLessEqual(abs(err[j]), FRICTION_ERR_RAD[j] * 1.05, f'joint {j}: {err}')
            self.assertGreater(abs(err[j]), FRICTION_ERR_RAD[j] * 0.5, f'joint {j}: {err}')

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


    def test_every_mode_has_a_plot_colour(self):
        from hctools import logread, plot
        self.assertEqual(set(plot.MODE_COLORS), set(logread.MODE_NAMES))

    def test_lockstep_timing_histogram_counts_every_tick(self):
        from hctools import plot
        us, cnt = plot.firmware_histogram(os.path.join(self.r.outdir, 'firmware.log'))
        self.assertEqual(int(cnt.sum()), self.r.summary['messages_published']['ARM_STATE'])

    def test_waypoints_for_the_plot_with_their_times(self):
        from hctools import plot
        w = plot._waypoints(self.r.summary['scenario_values'])
        self.assertEqual(w[0], (0.0, (0.0, 1.2)))
        self.assertAlmostEqual(w[-1][0], 9.5)


class FreeSpaceExactPlant(unittest.TestCase):
    """The same scenario on the firmware's own model (plant = exact, no command delay)."""

    def test_feedforward_cancels_the_exact_model_to_about_one_lsb(self):
        r = itutil.run('free_space_exact', 'free_space', 'plant=exact', 'command_delay=0')
        self.assertEqual(r.rc, 0, r.describe())
        s = r.summary
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['tracking_samples'], 10000)
        for j in range(2):
            self.assertLess(s['tracking_rms_rad'][j], EXACT_RMS_MAX_RAD, f'joint {j}')
            self.assertLess(s['max_tracking_err_rad'][j], EXACT_ERR_MAX_RAD, f'joint {j}')
        with open(os.path.join(r.outdir, 'sim.log')) as fh:
            self.assertIn('plant exact', fh.read())
        print(f"\n    exact plant: rms {s['tracking_rms_rad']} rad, max {s['max_tracking_err_rad']} rad",
              end=' ')


class FreeSpaceRealtimeSmoke(unittest.TestCase):
    """2 s on the real-time clock: the default mode of `make sim` works end to end.
    Nothing about timing is asserted (the machine is shared); deadline misses are printed."""

    def test_realtime_run_completes_and_logs_everything(self):
        # The sanitized sim overran 540 of 20,000 physics steps in CI and starved the firmware
        # for 21 ms (timeout 20 ms): under make integration-san the watchdog gets 250 ms, the
        # value lockstep runs use, so the run still checks everything but keeping up.
        r = itutil.run('free_space_rt', 'free_space', 'clock=realtime', 'duration=2',
                       'expect=NO_SAFE_STOP', *itutil.RT_SLACK)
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
