"""The contact stability rule (tools/hctools/contact.py) on synthetic logs: what it calls
STABLE, OSCILLATING and NO_CONTACT, the smoothing of sensor noise, the window, the count of
contact losses, and the sim-clock mapping of the firmware's modes."""
import unittest

import numpy as np

import itutil  # noqa: F401  (puts tools/ on sys.path)
from hctools import contact, logread

NORMAL = (-1.0, 0.0)


def synthetic(force, modes=None, cmd_utime_offset_us=0):
    """A RunLog with one state per ms carrying wrench x = -force (pushing on the wall) and
    one command answering each state (mode CONTACT where force > 2 N unless given)."""
    n = len(force)
    rl = logread.RunLog()
    w = np.zeros((n, 6))
    w[:, 0] = -np.asarray(force)
    rl.state = {'seq': np.arange(n), 'utime': np.arange(n) * 1000, 'wrench': w,
                'theta': np.zeros((n, 2))}
    if modes is None:
        modes = np.where(np.asarray(force) > 2.0, contact.MODE_CONTACT, 1)
    rl.command = {'seq': np.arange(n), 'state_seq': np.arange(n), 'mode': np.asarray(modes),
                  'utime': np.arange(n) * 1000 + cmd_utime_offset_us}
    return rl


def judge(rl):
    return contact.judge(rl, NORMAL, 1.0, 2.0, 0.5)


class ContactRule(unittest.TestCase):
    def test_steady_force_with_sensor_noise_is_stable(self):
        rng = np.random.default_rng(1)
        f = np.concatenate([np.zeros(1000), 10.0 + 0.05 * rng.standard_normal(3000)])
        j = judge(synthetic(f))
        self.assertEqual(j['contact_verdict'], 'STABLE')
        self.assertTrue(j['contact_stable'])
        self.assertAlmostEqual(j['normal_force_mean_N'], 10.0, delta=0.01)
        self.assertLess(j['normal_force_pp_N'], 0.2)          # noise through the 5 ms mean
        self.assertEqual(j['contact_lost_count'], 0)
        self.assertAlmostEqual(j['first_contact_s'], 1.0, places=3)
        self.assertAlmostEqual(j['judge_window_s'][0], 2.999, places=6)
        self.assertAlmostEqual(j['judge_window_s'][1], 3.999, places=6)

    def test_ripple_above_ten_percent_is_oscillating_even_in_contact(self):
        t = np.arange(4000) / 1000.0
        f = 10.0 + 0.6 * np.sin(2 * np.pi * 8 * t)            # 1.2 N p-p = 12 % of 10 N
        j = judge(synthetic(f))
        self.assertEqual(j['contact_verdict'], 'OSCILLATING')
        self.assertFalse(j['contact_stable'])
        self.assertGreater(j['normal_force_pp_N'], 1.0)
        f = 10.0 + 0.4 * np.sin(2 * np.pi * 8 * t)            # 0.8 N p-p = 8 %: stable
        self.assertEqual(judge(synthetic(f))['contact_verdict'], 'STABLE')

    def test_bouncing_loses_contact_and_is_oscillating(self):
        t = np.arange(4000) / 1000.0
        f = np.maximum(0.0, 40.0 * np.sin(2 * np.pi * 6 * t))  # lifts off every cycle
        j = judge(synthetic(f))
        self.assertEqual(j['contact_verdict'], 'OSCILLATING')
        self.assertGreaterEqual(j['contact_lost_count'], 20)

    def test_no_force_in_the_window_is_no_contact(self):
        f = np.concatenate([np.zeros(1000), 10.0 * np.ones(1000), np.zeros(2000)])
        j = judge(synthetic(f))
        self.assertEqual(j['contact_verdict'], 'NO_CONTACT')
        self.assertFalse(j['contact_stable'])
        self.assertEqual(j['contact_lost_count'], 1)

    def test_only_the_window_counts(self):
        # a violent start that settles before the last second is stable
        t = np.arange(4000) / 1000.0
        f = 10.0 + np.where(t < 2.5, 8.0 * np.sin(2 * np.pi * 10 * t), 0.0)
        self.assertEqual(judge(synthetic(f))['contact_verdict'], 'STABLE')

    def test_modes_are_placed_by_the_state_they_answer_not_the_firmware_clock(self):
        # the realtime firmware's utime runs 15 ms ahead of the sim: a CONTACT exit 10 ms
        # before the window must not count in it
        n = 4000
        f = 10.0 * np.ones(n)
        modes = np.full(n, contact.MODE_CONTACT)
        modes[2990] = 1                                      # exit at state 2989 -> 2990
        rl = synthetic(f, modes, cmd_utime_offset_us=15000)
        self.assertEqual(judge(rl)['contact_verdict'], 'STABLE')
        modes[3010] = 1                                      # an exit inside the window
        rl = synthetic(f, modes, cmd_utime_offset_us=15000)
        self.assertEqual(judge(rl)['contact_verdict'], 'OSCILLATING')


if __name__ == '__main__':
    unittest.main()
