"""Fault injection through the sim, observed on the bus: the firmware's watchdog and
its input validation end in SAFE_STOP with the right reason, and no torque is ever
computed from an invalid state."""
import math
import unittest

import numpy as np

import itutil


class StateSilence(unittest.TestCase):
    """scenarios/silence_fault.scn: ARM_STATE stops at t = 2 s."""

    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('silence', 'silence_fault')

    def setUp(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        self.s = self.r.summary

    def test_safe_stop_with_state_timeout(self):
        s = self.s
        self.assertEqual(s['mode_final'], 'SAFE_STOP')
        self.assertEqual(s['stop_reason'], 'STATE_TIMEOUT')
        self.assertEqual(s['safe_stops'], 1)

    def test_no_state_after_the_silence_and_zero_torque_once_stopped(self):
        rl = self.r.log()
        self.assertLess(rl.state['utime'].max(), 2_000_000)
        cm = rl.command
        stopped = cm['mode'] == 5
        self.assertTrue(stopped.any(), 'no ARM_COMMAND in SAFE_STOP')
        first = int(np.argmax(stopped))
        self.assertTrue(stopped[first:].all(), 'SAFE_STOP did not latch')
        # the stop is announced by a command that answers no state
        self.assertEqual(int(cm['state_seq'][first]), -1)
        self.assertTrue((cm['tau'][first:] == 0.0).all())

    def test_every_published_message_is_in_the_log(self):
        itutil.assert_published_equals_logged(self, self.r)


class NanState(unittest.TestCase):
    """scenarios/nan_fault.scn: theta[0] is NaN from t = 2 s."""

    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('nan', 'nan_fault')

    def setUp(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        self.s = self.r.summary

    def test_safe_stop_with_state_invalid(self):
        s = self.s
        self.assertEqual(s['mode_final'], 'SAFE_STOP')
        self.assertEqual(s['stop_reason'], 'STATE_INVALID')
        self.assertEqual(s['safe_stops'], 1)
        self.assertGreaterEqual(s['states_rejected'], 1000)

    def test_no_nonzero_torque_answers_a_nan_state(self):
        rl = self.r.log()
        nan_seq = set(rl.state['seq'][np.isnan(rl.state['theta'][:, 0])].tolist())
        self.assertGreaterEqual(len(nan_seq), 1000)
        self.assertEqual(min(nan_seq), 2000)
        cm = rl.command
        answers = np.array([s in nan_seq for s in cm['state_seq'].tolist()])
        self.assertEqual(int(answers.sum()), len(nan_seq))
        self.assertTrue((cm['tau'][answers] == 0.0).all(), 'torque computed from a NaN state')
        self.assertTrue((cm['mode'][answers] == 5).all())
        # and every command from the first NaN on is zero torque, finite
        first = int(np.argmax(answers))
        self.assertTrue((cm['tau'][first:] == 0.0).all())
        self.assertTrue(all(math.isfinite(x) for x in cm['tau'].ravel()))
        # the sim applied no motor torque from then on either: the SAFE_STOP answers carry
        # brake = 1, so from period 2000 the drive brakes dynamically (sim_drive.h) and all
        # it applies is -b theta_dot, dissipative (test_drive_brake.py has the figures)
        later = rl.state['seq'] > 2000
        self.assertTrue((cm['brake'][first:] == 1).all())
        ta, w = rl.state['tau_applied'][later], rl.state['theta_dot'][later]
        self.assertTrue((ta * w <= 1e-12).all(), 'a torque that is not the brake')

    def test_every_published_message_is_in_the_log(self):
        itutil.assert_published_equals_logged(self, self.r)


if __name__ == '__main__':
    unittest.main()
