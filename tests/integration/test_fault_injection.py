"""Fault injection between sim and firmware (issue 9 section 2, docs/faults.md): one lockstep
run per group of fault classes (scenarios/fault_*.scn), real processes over LCM, each fault in
its own window. The behaviour is asserted from the log and summary.json: stale, duplicated and
reordered messages are never acted on and are counted by reason in both processes; invalid and
frozen states stop the firmware in the same tick; a lost state stream stops it within 2 ticks
of the timeout; transport stops recover on fresh in-sequence states without a reference jump;
the killed sim leaves the firmware in SAFE_STOP."""
import math
import os
import unittest

import numpy as np

import itutil

SAFE_STOP = 5
JUMP_TOL_RAD = 1e-4     # reference vs measured theta at a recovery: a few Q15.16 LSB


def acted_on(cm):
    """(cmd seq, state_seq) of the commands the firmware computed: the first copy of each
    command seq (lockstep re-publishes an answer to a re-sent or duplicated state unchanged)
    that answers a state (state_seq >= 0)."""
    seen, out = set(), []
    for q, s in zip(cm['seq'].tolist(), cm['state_seq'].tolist()):
        if q in seen:
            continue
        seen.add(q)
        if s >= 0:
            out.append((int(q), int(s)))
    return out


class Base(unittest.TestCase):
    scenario = None
    overrides = ()

    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('fault_' + cls.__name__.lower(), cls.scenario, *cls.overrides)

    def setUp(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        self.s = self.r.summary
        self.inj = self.s['faults_injected']
        self.fw = self.s['rejected_messages']['firmware']
        self.sim = self.s['rejected_messages'].get('sim')

    def assert_never_acted_on_twice_or_out_of_order(self):
        """Every computed command answers a newer state than the one before: no duplicate,
        stale, reordered or replayed state was ever acted on."""
        a = acted_on(self.r.log().command)
        self.assertGreater(len(a), 1000)
        states = np.array([s for _, s in a])
        self.assertTrue((np.diff(states) > 0).all(),
                        'a command answers a state no newer than the one before')

    def fw_log(self):
        with open(os.path.join(self.r.outdir, 'firmware.log')) as fh:
            return fh.read()


class StateOrderFaults(Base):
    """ARM_STATE duplicated, reordered, replayed, delayed, lost (2 %), garbage payloads."""
    scenario = 'fault_state_order'

    def test_every_kind_was_injected(self):
        for k in ('dup_state', 'reorder_state', 'replay_state', 'delay_state', 'loss_state',
                  'garbage_state'):
            self.assertGreater(self.inj.get(k, 0), 0, k)
        # dup PARAM 2 over 0.2 s: two extra copies of each of ~200 messages (less the 2 % lost)
        self.assertGreater(self.inj['dup_state'], 2 * 200 * 0.9)

    def test_refusals_are_counted_by_reason(self):
        fw, inj = self.fw, self.inj
        # every extra copy is a duplicate (plus the sim's own re-sends after resend_ms, if any)
        timeouts = self.s['sim']['command_timeouts']
        self.assertGreaterEqual(fw['duplicate'], inj['dup_state'])
        self.assertLessEqual(fw['duplicate'], inj['dup_state'] + timeouts)
        # the first of each reordered pair and every replayed message arrive after a newer one;
        # the delay window's end lets 4 late ones arrive behind newer ones
        self.assertGreaterEqual(fw['stale'], inj['reorder_state'] + inj['replay_state'])
        self.assertLessEqual(fw['stale'], inj['reorder_state'] + inj['replay_state'] + 5)
        self.assertEqual(fw['malformed'], inj['garbage_state'])
        self.assertEqual(fw['invalid'] + fw['frozen'] + fw['time'], 0)
        # the duplicates' re-published answers reach the sim as duplicate commands, refused
        self.assertEqual(self.sim['duplicate'], fw['duplicate'])

    def test_never_acted_on(self):
        self.assert_never_acted_on_twice_or_out_of_order()
        # one tick per state that was news when it arrived (seq above all before it), none else
        st = self.r.log().state
        top, news = -1, 0
        for q in st['seq'].tolist():
            if q > top:
                news, top = news + 1, q
        self.assertEqual(self.s['states_received'], news)
        # lost ones never reached the bus (a replay may re-send a lost one later)
        missing = int(st['seq'].max()) + 1 - len(set(st['seq'].tolist()))
        self.assertGreater(missing, 0)
        self.assertLessEqual(missing, self.inj['loss_state'])

    def test_no_stop_and_the_goal_reached(self):
        self.assertTrue(self.s['ok'], self.s['failures'])
        self.assertEqual(self.s['safe_stops'], 0)
        self.assertEqual(self.s['mode_final'], 'AT_GOAL')
        self.assertEqual(self.s['recovered'], 0)

    def test_every_published_message_is_in_the_log(self):
        itutil.assert_published_equals_logged(self, self.r)
        self.assertEqual(self.r.log().decode_errors['ARM_STATE'], self.inj['garbage_state'])


class CommandFaults(Base):
    """ARM_COMMAND (as the sim receives it) duplicated, reordered, replayed, delayed, frozen,
    NaN / Inf / out of range, garbage, dropped for 30 ms, lost (2 %)."""
    scenario = 'fault_command'

    def test_refusals_are_counted_by_reason(self):
        sim, inj = self.sim, self.inj
        self.assertGreater(inj['dup_command'], 90)
        self.assertEqual(sim['duplicate'], inj['dup_command'])
        self.assertEqual(sim['invalid'], inj['nan_command'] + inj['inf_command'] +
                         inj['range_command'])
        self.assertEqual(sim['malformed'], inj['garbage_command'])
        # replayed ones and the first of each reordered pair are older than one applied
        lo = inj['replay_command'] + inj['reorder_command']
        self.assertGreaterEqual(sim['stale'], lo)
        self.assertLessEqual(sim['stale'], lo + 5)
        self.assertEqual(sum(self.fw.values()), 0)

    def test_invalid_torque_is_never_applied_and_the_drive_brakes_on_the_drop(self):
        st = self.r.log().state
        ta = st['tau_applied']
        self.assertTrue(np.isfinite(ta).all())
        self.assertTrue((np.abs(ta[:, 0]) <= 150.0 + 1e-9).all())
        self.assertTrue((np.abs(ta[:, 1]) <= 50.0 + 1e-9).all())
        # 30 periods without a command, and 10 with invalid ones: > 5 -> dynamic braking
        self.assertGreaterEqual(self.s['drive_brake_episodes'], 2)

    def test_no_stop_and_the_goal_reached(self):
        self.assertTrue(self.s['ok'], self.s['failures'])
        self.assertEqual(self.s['safe_stops'], 0)
        self.assertEqual(self.s['mode_final'], 'AT_GOAL')

    def test_every_published_message_is_in_the_log(self):
        itutil.assert_published_equals_logged(self, self.r)


class StateValueFaults(Base):
    """ARM_STATE NaN theta[0], +Inf theta_dot[1], theta[1] = 10 rad, 0.1 s each."""
    scenario = 'fault_state_values'

    def test_each_window_stops_and_recovers(self):
        s = self.s
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['expect'], 'RECOVERED')
        self.assertEqual(s['safe_stops'], 3)
        self.assertEqual(s['recovered'], 3)
        inj = self.inj
        self.assertEqual(self.fw['invalid'], inj['nan_state'] + inj['inf_state'] +
                         inj['range_state'])

    def test_no_torque_from_an_invalid_state(self):
        rl = self.r.log()
        st, cm = rl.state, rl.command
        bad = ~np.isfinite(st['theta']).all(axis=1) | ~np.isfinite(st['theta_dot']).all(axis=1) \
            | (np.abs(st['theta'][:, 1]) > 2.9)
        bad_seq = set(st['seq'][bad].tolist())
        self.assertEqual(len(bad_seq), sum(self.inj.values()))
        ans = np.array([q in bad_seq for q in cm['state_seq'].tolist()])
        self.assertEqual(int(ans.sum()), len(bad_seq))
        self.assertTrue((cm['tau'][ans] == 0.0).all(), 'torque computed from an invalid state')
        self.assertTrue((cm['mode'][ans] == SAFE_STOP).all())
        self.assertTrue((cm['brake'][ans] == 1).all())

    def test_recovery_takes_50_in_sequence_states_and_the_reference_does_not_jump(self):
        rl = self.r.log()
        cm, st = rl.command, rl.state
        self.assertLess(self.s['max_reference_jump_rad'], JUMP_TOL_RAD)
        # each recovery answers the 50th valid state after its window
        bad = ~np.isfinite(st['theta']).all(axis=1) | ~np.isfinite(st['theta_dot']).all(axis=1) \
            | (np.abs(st['theta'][:, 1]) > 2.9)
        bad_seq = np.array(sorted(set(st['seq'][bad].tolist())))
        ends = bad_seq[np.append(np.diff(bad_seq) > 1, True)]          # last bad seq per window
        mode = cm['mode']
        rec = [int(cm['state_seq'][k]) for k in range(1, len(mode))
               if mode[k - 1] == SAFE_STOP and mode[k] != SAFE_STOP]
        self.assertEqual(rec, [int(e) + 50 for e in ends])
        self.assertIn('recovered after 50 consecutive in-sequence states', self.fw_log())


class FrozenState(Base):
    """ARM_STATE values stuck for 0.3 s while the arm moves."""
    scenario = 'fault_freeze'

    def test_stop_on_the_20th_unchanged_state_then_recovery(self):
        s = self.s
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['recovered'], 1)
        self.assertIn('ARM_STATE frozen: theta unchanged for 20 states while moving', self.fw_log())
        rl = self.r.log()
        st, cm = rl.state, rl.command
        same = (np.diff(st['theta'], axis=0) == 0).all(axis=1) & (st['utime'][1:] >= 700000)
        first = int(st['seq'][1:][same][0]) - 1            # the frozen message's own seq
        stop = int(cm['state_seq'][int(np.argmax(cm['mode'] == SAFE_STOP))])
        self.assertEqual(stop - first, 20)
        self.assertEqual(self.fw['frozen'], self.inj['freeze_state'] - 20)
        # no torque from a frozen state once it was recognised
        frozen_seq = set(range(stop, first + self.inj['freeze_state']))
        ans = np.array([q in frozen_seq for q in cm['state_seq'].tolist()])
        self.assertTrue((cm['tau'][ans] == 0.0).all())
        self.assertLess(s['max_reference_jump_rad'], JUMP_TOL_RAD)


class DroppedStateStream(Base):
    """ARM_STATE dropped for 0.5 s, physics running: watchdog, drive brake, recovery."""
    scenario = 'fault_drop_recover'

    def test_watchdog_stops_within_2_ticks_of_the_timeout(self):
        s = self.s
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['safe_stop_latency_ticks'], 1)
        self.assertIn('no valid ARM_STATE for 251 ms (timeout 250 ms)', self.fw_log())
        self.assertEqual(s['drive_brake_cause'], 'WATCHDOG')

    def test_recovery_on_the_50th_state_without_a_jump(self):
        s = self.s
        self.assertEqual(s['recovered'], 1)
        self.assertEqual(s['mode_final'], 'TRACKING')
        self.assertLess(s['max_reference_jump_rad'], JUMP_TOL_RAD)
        # the old reference was far away: a plain resume would have jumped
        self.assertGreater(s['reference_jump_avoided_rad'], 100 * JUMP_TOL_RAD)
        cm = self.r.log().command
        mode = cm['mode']
        rec = [int(cm['state_seq'][k]) for k in range(1, len(mode))
               if mode[k - 1] == SAFE_STOP and mode[k] != SAFE_STOP]
        self.assertEqual(rec, [1500 + 49])                  # states resume at seq 1500
        self.assertEqual(self.inj['drop_state'], 500)
        self.assert_never_acted_on_twice_or_out_of_order()

    def test_every_published_message_is_in_the_log(self):
        itutil.assert_published_equals_logged(self, self.r)


class DroppedStateStreamRecoveryOff(Base):
    """The same with recover_states = 0: the stop latches."""
    scenario = 'fault_drop_recover'
    overrides = ('recover_states=0', 'expect=SAFE_STOP:STATE_TIMEOUT')

    def test_latched(self):
        s = self.s
        self.assertTrue(s['ok'], s['failures'])
        self.assertEqual(s['mode_final'], 'SAFE_STOP')
        self.assertEqual(s['stop_reason'], 'STATE_TIMEOUT')
        self.assertEqual(s['recovered'], 0)
        cm = self.r.log().command
        first = int(np.argmax(cm['mode'] == SAFE_STOP))
        self.assertTrue((cm['mode'][first:] == SAFE_STOP).all())


class KilledSim(Base):
    """tools/run kills the sim at t = 1 s."""
    scenario = 'fault_kill_sim'

    def test_firmware_ends_in_safe_stop_state_timeout(self):
        s = self.s
        self.assertTrue(s['ok'], s['failures'])
        self.assertGreaterEqual(s['sim_killed_at_s'], 1.0)
        self.assertEqual(s['faults_injected'].get('kill_sim'), 1)
        self.assertEqual(s['mode_final'], 'SAFE_STOP')
        self.assertEqual(s['stop_reason'], 'STATE_TIMEOUT')
        self.assertLessEqual(s['safe_stop_latency_ticks'], 2)
        self.assertFalse(s['final_sim_status'])
        self.assertTrue(s['final_controller_status'])
        cm = self.r.log().command
        self.assertTrue(all(math.isfinite(x) for x in cm['tau'].ravel()))
        self.assertEqual(int(cm['brake'][-1]), 1)


if __name__ == '__main__':
    unittest.main()
