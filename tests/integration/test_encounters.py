"""Contact encounters (tools/hctools/encounters.py) on synthetic periods: the sim's ground
truth grouped into encounters across short separations, the firmware's detection latency
(detected, already in CONTACT, detected just after the end, undetected), the false contacts,
the following-force percentiles, the mapping of commands to states of a log, and the printed
line. No processes."""
import unittest

import numpy as np

import itutil  # noqa: F401  (puts tools/ on sys.path)
from hctools import encounters, logread

C, T = encounters.MODE_CONTACT, 1      # CONTACT, TRACKING


def timeline(seconds=10.0):
    """One period per ms: t, truth contact, truth force, the firmware's mode (TRACKING)."""
    n = int(round(seconds * 1000))
    t = np.arange(n) / 1000.0
    return t, np.zeros(n, dtype=bool), np.zeros(n), np.full(n, T, dtype=np.int64)


def span(t, a, b):
    """Periods from a to b s, both included."""
    return (t >= a - 1e-9) & (t <= b + 1e-9)


def scenario():
    t, contact, force, mode = timeline()
    # A: 1.000-1.200, 1.300-1.500, 1.700-2.000 s: gaps of 0.1 and 0.2 s (< 0.3): one encounter,
    # two separations; an impact of 80 N, 40 N during the reflex (the first 0.1 s), then a ramp
    # 0 -> 20 N over the periods it follows the obstacle; the firmware in CONTACT 1.003-2.050
    for a, b in ((1.0, 1.2), (1.3, 1.5), (1.7, 2.0)):
        contact |= span(t, a, b)
    force[span(t, 1.0, 1.099) & contact] = 40.0
    force[span(t, 1.005, 1.005)] = 80.0
    fol = contact & span(t, 1.1, 2.0)
    force[fol] = np.linspace(0.0, 20.0, fol.sum())
    mode[span(t, 1.003, 2.05)] = C
    # B: 3.000-3.050 s, 5 N, 1 s after A (a new encounter): never sensed
    contact |= span(t, 3.0, 3.05)
    force[span(t, 3.0, 3.05)] = 5.0
    # C: 5.000-5.015 s, the firmware in CONTACT since 4.900 (100 ms before any contact: a
    # false contact) and still in it as C begins: latency 0
    contact |= span(t, 5.0, 5.015)
    force[span(t, 5.0, 5.015)] = 7.0
    mode[span(t, 4.9, 5.1)] = C
    # a CONTACT episode at 7.000-7.020 s with no contact at all: false
    mode[span(t, 7.0, 7.02)] = C
    # D: 8.000-8.010 s, sensed at 8.040 (after its end, within 0.1 s; within 50 ms of contact)
    contact |= span(t, 8.0, 8.01)
    force[span(t, 8.0, 8.01)] = 3.0
    mode[span(t, 8.04, 8.06)] = C
    # E: 9.000-9.010 s, CONTACT only at 9.200 (more than 0.1 s after its end): undetected, and
    # that episode is false (190 ms from the last contact)
    contact |= span(t, 9.0, 9.01)
    force[span(t, 9.0, 9.01)] = 2.0
    mode[span(t, 9.2, 9.25)] = C
    return t, contact, force, mode


class Encounters(unittest.TestCase):
    def setUp(self):
        self.t, self.contact, self.force, self.mode = scenario()
        self.enc = encounters.find(self.t, self.contact, self.force, self.mode)

    def test_runs_closer_than_the_gap_are_one_encounter(self):
        self.assertEqual([(e['t_start_s'], e['t_end_s']) for e in self.enc],
                         [(1.0, 2.0), (3.0, 3.05), (5.0, 5.015), (8.0, 8.01), (9.0, 9.01)])
        self.assertEqual([e['separations'] for e in self.enc], [2, 0, 0, 0, 0])
        self.assertEqual([e['peak_force_N'] for e in self.enc], [80.0, 5.0, 7.0, 3.0, 2.0])

    def test_a_gap_of_the_threshold_or_more_separates(self):
        t, contact, force, mode = timeline(2.0)
        contact |= span(t, 0.1, 0.2) | span(t, 0.49, 0.6) | span(t, 0.9, 1.0)
        enc = encounters.find(t, contact, force, mode)
        # 0.2 -> 0.49: 0.29 s, merged; 0.6 -> 0.9: 0.3 s, not shorter than GAP_S: separate
        self.assertEqual([(e['t_start_s'], e['t_end_s'], e['separations']) for e in enc],
                         [(0.1, 0.6, 1), (0.9, 1.0, 0)])

    def test_detection_latency(self):
        # from the start of the period the contact began in (one period before its first
        # state): 3 ms after the first contact state is 4 ms; 0 when already in CONTACT
        self.assertEqual([e['detection_latency_ms'] for e in self.enc],
                         [4.0, None, 0.0, 41.0, None])

    def test_following_force_percentiles(self):
        a = self.enc[0]['following_force_N']
        # the ramp 0 -> 20 N: the reflex's 40 and 80 N left out
        self.assertAlmostEqual(a['p10'], 2.0, places=2)
        self.assertAlmostEqual(a['p50'], 10.0, places=2)
        self.assertAlmostEqual(a['p90'], 18.0, places=2)
        # B never in CONTACT, C, D, E too short
        self.assertEqual([e['following_force_N'] for e in self.enc[1:]], [None] * 4)

    def test_following_needs_contact_and_the_contact_mode_and_twenty_periods(self):
        t, contact, force, mode = timeline(1.0)
        contact |= span(t, 0.1, 0.5)
        force[contact] = 10.0
        force[span(t, 0.3, 0.5)] = 30.0          # in contact, the firmware not in CONTACT
        mode[span(t, 0.1, 0.299)] = C
        e, = encounters.find(t, contact, force, mode)
        self.assertEqual(e['following_force_N'], {'p10': 10.0, 'p50': 10.0, 'p90': 10.0})
        mode[:] = T
        mode[span(t, 0.1, 0.2185)] = C           # 0.200-0.218: 19 periods after the reflex
        e, = encounters.find(t, contact, force, mode)
        self.assertIsNone(e['following_force_N'])
        mode[span(t, 0.1, 0.2195)] = C           # 20
        e, = encounters.find(t, contact, force, mode)
        self.assertIsNotNone(e['following_force_N'])

    def test_false_contacts(self):
        # 4.900 (100 ms before C), 7.000 (no contact), 9.200 (190 ms after E); 1.003, 8.040 true
        self.assertEqual(encounters.false_contacts(self.t, self.contact, self.mode), 3)

    def test_no_contact_at_all(self):
        t, contact, force, mode = timeline(1.0)
        self.assertEqual(encounters.find(t, contact, force, mode), [])
        mode[span(t, 0.5, 0.6)] = C
        self.assertEqual(encounters.false_contacts(t, contact, mode), 1)


def runlog(t, contact, force, mode):
    """A RunLog of the periods: states seq 0.., each answered by one command; state 10 re-sent
    (a second copy, answered again by the same command), state 20 not answered."""
    n = len(t)
    order = list(range(n)) + [10]
    rl = logread.RunLog()
    tau_ext = np.zeros((n, 2))
    tau_ext[:, 1] = -0.4 * np.asarray(force)         # the exact joint torque: 0.4 m of lever
    rl.state = {'seq': np.array(order), 'utime': np.round(np.asarray(t)[order] * 1e6).astype(int),
                'truth_contact': np.asarray(contact, dtype=np.int64)[order],
                'truth_contact_force': np.asarray(force)[order], 'tau_ext': tau_ext[order]}
    ans = [i for i in order if i != 20]
    tau = np.zeros((len(ans), 2))
    tau[:, 0] = np.asarray(force)[ans] * 0.5
    rl.command = {'seq': np.array(ans), 'state_seq': np.array(ans),
                  'mode': np.asarray(mode)[ans], 'tau_ext_hat': tau}
    return rl


class FromTheLog(unittest.TestCase):
    def test_periods_of_a_log(self):
        t, contact, force, mode = scenario()
        mode[20] = C                          # unanswered: no mode in the periods
        rl = runlog(t, contact, force, mode)
        p = encounters.periods(rl)
        self.assertEqual(len(p['t']), len(t))               # the re-sent state counted once
        np.testing.assert_array_equal(p['t'], t)
        self.assertEqual(p['mode'][20], -1)
        self.assertTrue(np.isnan(p['tau_ext_hat'][20]))
        np.testing.assert_array_equal(np.delete(p['mode'], 20), np.delete(mode, 20))
        self.assertAlmostEqual(p['tau_ext_hat'][1005], 40.0)

    def test_figures(self):
        t, contact, force, mode = scenario()
        f = encounters.figures(runlog(t, contact, force, mode), 'observer', 8.0)
        self.assertEqual(len(f['contact_encounters']), 5)
        self.assertEqual(f['peak_contact_force_N'], 80.0)
        self.assertEqual(f['false_contacts'], 3)
        self.assertEqual((f['contact_sensing'], f['following_force']), ('observer', 8.0))
        self.assertEqual(set(f['contact_encounters'][0]),
                         {'t_start_s', 't_end_s', 'peak_force_N', 'separations',
                          'detection_latency_ms', 'following_force_N', 'following_torque_Nm'})
        # |tau_ext| is 0.4 times the force in every period: its percentiles are 0.4 times
        for e in f['contact_encounters']:
            if e['following_force_N'] is None:
                self.assertIsNone(e['following_torque_Nm'])
                continue
            for q in ('p10', 'p50', 'p90'):
                self.assertAlmostEqual(e['following_torque_Nm'][q], 0.4 * e['following_force_N'][q],
                                       places=2)
        line = encounters.summary_line(f)
        self.assertEqual(line, 'contact         5 encounter(s): peak 80.0 N (max), 2 separations, '
                               'latency 0.0-41.0 ms (2 undetected), following p50 10.0 N, '
                               'following torque p10-p90 0.8 to 7.2 N m; '
                               '3 false contact(s); sensing observer, target 8 N m')

    def test_no_log_or_no_ground_truth(self):
        f = encounters.figures(None, 'ideal', None)
        self.assertIsNone(f['contact_encounters'])
        self.assertIsNone(encounters.summary_line(f))
        rl = logread.RunLog()
        rl.state = {'seq': np.arange(3), 'utime': np.arange(3) * 1000}
        self.assertIsNone(encounters.figures(rl)['contact_encounters'])
        t, contact, force, mode = timeline(1.0)
        f = encounters.figures(runlog(t, contact, force, mode), 'ideal', None)
        self.assertEqual(f['contact_encounters'], [])
        self.assertIsNone(f['peak_contact_force_N'])
        self.assertEqual(encounters.summary_line(f),
                         'contact         0 encounter(s); 0 false contact(s); sensing ideal')


if __name__ == '__main__':
    unittest.main()
