"""The verdict's named warnings and the real-time line (tools/hctools/runner.py,
docs/scenarios.md "Warnings"), and the sweep table's legend (tools/hctools/sweep.py), on
summaries built here: no process runs, nothing depends on timing.

A drive braked by its own watchdog is a warning (not a failure) unless faults were injected or
the scenario expects DRIVE_AT_REST; a real-time run above 1 % late ticks or sim periods is
starved (a warning, and an unmet expectation says the host may be the cause); lockstep runs
have no real-time judgement. The sweep legend says what `expect met` means and names the
noise floor of normal_force_pp_N."""
import io
import unittest
from contextlib import redirect_stdout

import itutil  # noqa: F401  (sys.path for hctools)

from hctools import summary_print, verdict
from hctools import scenario as scn
from hctools import sweep


def summary(clock='realtime', misses=0, ticks=30000, overruns=0, brake=None, faults=None,
            expect='AT_GOAL'):
    s = {'scenario': 'x', 'clock': clock, 'ok': True, 'failures': [], 'expect': expect,
         'expect_met': True, 'ticks': ticks, 'deadline_misses': misses, 'sim_seconds': 30.0,
         'sim': {'control_hz': 1000, 'overruns': overruns, 'commands_received': ticks,
                 'command_timeouts': 0},
         'faults_injected': faults or {}, 'stop_reason': 'NONE',
         'drive_brake_cause': brake, 'drive_brake_engaged_s': 19.782 if brake else None,
         'drive_brake_episodes': 3 if brake else 0,
         'drive_brake_gaps_ms': {'state': 6.3, 'command': 1.02} if brake else None}
    return s


class Warnings(unittest.TestCase):
    def setUp(self):
        self.sc = scn.load('unmodelled')

    def test_watchdog_brake_is_a_named_warning_with_its_cause(self):
        s = summary(brake='WATCHDOG', misses=20, overruns=35)
        verdict._realtime_figures(s, self.sc)
        self.assertEqual(len(s['warnings']), 1, s['warnings'])
        w = s['warnings'][0]
        self.assertIn('the drive braked by its own watchdog at t = 19.782 s', w)
        self.assertIn('the sim was descheduled', w)
        self.assertTrue(s['realtime_starved'])
        self.assertEqual(s['realtime_starved_why'], ['the drive braked by its watchdog'])

    def test_brake_expected_or_after_injected_faults_is_no_warning(self):
        for kw in ({'faults': {'drop_command': 40}}, {'expect': 'DRIVE_AT_REST'}):
            s = summary(brake='WATCHDOG', **kw)
            verdict._realtime_figures(s, self.sc)
            self.assertFalse(any('watchdog' in w for w in s['warnings']), (kw, s['warnings']))

    def test_starved_above_one_percent_only(self):
        s = summary(misses=300, overruns=299)               # exactly 1 %: not above
        verdict._realtime_figures(s, self.sc)
        self.assertFalse(s['realtime_starved'])
        self.assertEqual(s['warnings'], [])
        s = summary(misses=301, overruns=10)
        verdict._realtime_figures(s, self.sc)
        self.assertTrue(s['realtime_starved'])
        self.assertEqual(len(s['warnings']), 1)
        self.assertIn('starved real-time run: 1 % of ticks missed their deadline', s['warnings'][0])

    def test_lockstep_has_no_realtime_judgement(self):
        s = summary(clock='lockstep', misses=0)
        verdict._realtime_figures(s, scn.load('unmodelled', ['clock=lockstep']))
        self.assertIsNone(s['realtime_starved'])
        self.assertEqual(s['warnings'], [])

    def test_summary_prints_ok_with_warnings_and_the_realtime_line(self):
        s = summary(brake='WATCHDOG', misses=20, overruns=35)
        s.update(messages_published={}, messages_logged={}, messages_match=True,
                 log_file='run.lcmlog', max_tick_us=339, mode_final='AT_GOAL', safe_stops=0,
                 sim_status='DONE', sim_detail='duration reached',
                 scheduling={'firmware': 'fifo 20', 'sim': 'fifo 20'}, rest_after_stop_s=None,
                 drive_braking_at_end=False, drive_rate_at_brake_rad_s=[-0.143, 0.179],
                 drive_stop_angle_rad=[1e-4, 2e-4])
        verdict._realtime_figures(s, self.sc)
        out = io.StringIO()
        with redirect_stdout(out):
            summary_print.print_summary(s)
        text = out.getvalue()
        self.assertIn('x (realtime)   OK with 1 warning(s)', text)
        self.assertIn('realtime        STARVED (the processes were not scheduled in time): 20 '
                      'deadline misses (0.067 % of ticks), 35 sim overruns (0.12 % of periods), '
                      'drive watchdog brake 3 episode(s)', text)
        self.assertIn('35 overruns (periods finished after their deadline)', text)
        self.assertIn('WARNING: the drive braked', text)


class SweepLegend(unittest.TestCase):
    def test_expect_met_and_the_noise_floor_are_explained(self):
        pts = [{'index': i, 'values': {'h0': h}, 'ok': True, 'metric': m, 'failure': None,
                'summary': {'expect': 'NO_SAFE_STOP', 'contact_stable': m < 1}}
               for i, (h, m) in enumerate(((0.0003, 0.1474), (0.0005, 0.1474), (0.0015, 145.0)))]
        sw = {'points': pts, 'metric': 'normal_force_pp_N'}
        text = '\n'.join(sweep.table_legend(sw))
        self.assertIn("expect met: the point's run went through and met its expectation "
                      "(expect = NO_SAFE_STOP); it is not the contact's stability", text)
        self.assertIn('2 point(s) below 0.3 N peak-to-peak: the force sensor\'s noise floor', text)
        self.assertEqual(sweep.metric_label('normal_force_pp_N', pts),
                         'normal force peak-to-peak over the judge window (normal_force_pp_N) [N]')


if __name__ == '__main__':
    unittest.main()
