"""The plots of a run: every file the README names, a colour for every mode, and a lockstep
timing histogram that counts every tick (the firmware's own histogram in firmware.log)."""
import os
import unittest

import itutil
from hctools import logread, plot


class Plots(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('plots', 'free_space', 'duration=1', 'expect=NO_SAFE_STOP', plot=True)

    def test_every_png_is_written(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        for f in ('joints.png', 'tracking_error.png', 'torques.png', 'wrench.png', 'timing.png',
                  'workspace.png'):
            self.assertTrue(os.path.getsize(os.path.join(self.r.outdir, f)) > 0, f)

    def test_every_mode_has_a_colour(self):
        self.assertEqual(set(plot.MODE_COLORS), set(logread.MODE_NAMES))

    def test_lockstep_histogram_counts_every_tick(self):
        us, cnt = plot.firmware_histogram(os.path.join(self.r.outdir, 'firmware.log'))
        self.assertEqual(int(cnt.sum()), self.r.summary['messages_published']['ARM_STATE'])

    def test_waypoints_are_read_with_their_times(self):
        w = plot._waypoints(self.r.summary['scenario_values'])
        self.assertEqual(w[0], (0.0, (0.0, 1.2)))
        self.assertAlmostEqual(w[-1][0], 9.5)


if __name__ == '__main__':
    unittest.main()
