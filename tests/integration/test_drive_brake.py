"""The servo drive's watchdog and dynamic braking (sim/sim_drive.h, issue 9 section 1): the arm
comes to rest, with the physics still running, after the firmware dies, after the state stream
stops and after a NaN state. Each scenario stops the arm mid-motion, 0.5 s into its 1.5 s
return leg (|theta_dot| about 0.50, 0.30 rad/s).

Stated bounds (physics time, not wall time): the arm is at rest (every true |theta_dot| below
1e-3 rad/s, SIM_DRIVE_REST_RATE) within REST_BOUND_S of the brake engaging, having moved less
than ANGLE_BOUND_RAD per joint. The brake's time constant is about M_11 / b1 = 2.3 / 50 = 46 ms
on joint 1 and M_22 / b3 = 0.435 / 10 = 44 ms on joint 3 (docs/arm.md section 13): 0.5 rad/s
falls to 1e-3 in ln(500) * 46 ms = 0.29 s on the brake alone; the plant's Coulomb friction
(0.5, 0.3 N m) ends it sooner (measured 0.258 s)."""
import os
import unittest

import numpy as np

import itutil

REST_BOUND_S = 0.5          # s of sim time from the brake engaging to rest
ANGLE_BOUND_RAD = 0.1       # rad per joint travelled meanwhile
B = (50.0, 10.0)            # N m s/rad: the default drive_brake
STARVED_RUNS = 3            # real-time runs before a starved one is accepted as a skip


class _Common:
    """What every case shows: one braking episode (lockstep; realtime may add short ones
    before, a command gap of 5 ms on this shared machine), when and why, then rest."""
    cause = None
    exact_episodes = True
    # rad/s: joint 1's rate when the brake engaged is at least this (the arm was moving). The
    # lockstep cases reach -0.50 rad/s by then; on the real-time clock of a loaded machine the
    # start-up and any brief brake before the kill leave the arm slower at the kill, so that
    # case asks only for clear motion.
    moving_rate = 0.4

    def setUp(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        self.s = self.r.summary

    def test_the_drive_brakes_once_and_the_arm_comes_to_rest_in_time(self):
        s = self.s
        if self.exact_episodes and not self.descheduled():
            self.assertEqual(s['drive_brake_episodes'], 1)
        else:
            self.assertGreaterEqual(s['drive_brake_episodes'], 1)
        self.assertEqual(s['drive_brake_cause'], self.cause)
        self.assertTrue(s['drive_braking_at_end'])
        w = s['drive_rate_at_brake_rad_s']
        if abs(w[0]) <= self.moving_rate and self.starved():
            self.skipTest(f'the machine starved this real-time run ({self.starved()}; '
                          f'{getattr(self, "attempts", 1)} run(s) in a row): the arm '
                          f'was at {w[0]:.3g} rad/s when the brake engaged, nothing to stop')
        self.assertGreater(abs(w[0]), self.moving_rate,
                           'the arm was not moving when the brake engaged')
        self.assertIsNotNone(s['rest_after_stop_s'], 'the arm never came to rest')
        self.assertLessEqual(s['rest_after_stop_s'], REST_BOUND_S)
        for a in s['drive_stop_angle_rad']:
            self.assertLess(a, ANGLE_BOUND_RAD)
        self.assertLess(s['sim']['kinetic_energy'], 1e-9)

    def test_every_published_message_is_in_the_log(self):
        itutil.assert_published_equals_logged(self, self.r)

    def descheduled(self):
        """Lockstep: True when a process was descheduled long enough for the sim to re-send a
        state (resend_ms) or for the firmware's 250 ms watchdog: an earlier stop, and its brake
        episode, of its own (seen in CI with the sanitized binaries at load 10)."""
        s = self.r.summary
        return bool((s.get('sim') or {}).get('command_timeouts')) or s.get('safe_stops', 0) > 1

    def starved(self):
        """On the real-time clock: '<overruns> overruns of <periods> periods' when the sim missed
        more than 5 % of its periods (a shared machine's CPU steal), else ''. Lockstep: ''."""
        return _starved(self.r)


def _starved(r):
    """_Common.starved for a run r."""
    if (r.summary or {}).get('clock') != 'realtime':
        return ''
    import re
    try:
        with open(os.path.join(r.outdir, 'sim.log')) as fh:
            m = re.search(r'states (\d+), .*?(\d+) overruns', fh.read())
    except OSError:
        return ''
    if m and int(m.group(2)) > 0.05 * int(m.group(1)):
        return f'{m.group(2)} overruns of {m.group(1)} periods'
    return ''


class NanStateBrakeRequest(_Common, unittest.TestCase):
    """nan_fault (lockstep): the firmware answers the first NaN state with SAFE_STOP and
    brake = 1; the drive brakes from that period on, the firmware never sees a valid state
    again (so its own damping brake cannot run)."""
    cause = 'REQUEST'

    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('drive_nan', 'nan_fault')

    def test_brake_request_from_the_first_nan_answer(self):
        self.assertEqual(self.s['expect_met'], True)
        self.assertEqual(self.s['drive_brake_engaged_s'], 2.0)
        rl = self.r.log()
        cm = rl.command
        stopped = cm['mode'] == 5
        self.assertTrue((cm['brake'][stopped] == 1).all())
        self.assertTrue((cm['brake'][~stopped] == 0).all())

    def test_the_plant_only_feels_the_brake_afterwards(self):
        rl = self.r.log()
        st = rl.state
        later = st['seq'] > 2000
        ta, w = st['tau_applied'][later], st['theta_dot'][later]
        self.assertTrue((ta * w <= 1e-12).all(), 'the applied torque is not dissipative')
        for i in range(2):
            self.assertTrue((np.abs(ta[:, i]) <= B[i] * 0.6).all())
        rest = st['utime'] >= (self.s['drive_brake_engaged_s'] + REST_BOUND_S) * 1e6
        self.assertTrue(rest.any())
        self.assertTrue((np.abs(st['theta_dot'][rest]) < 1e-3).all())


class DroppedStateDriveWatchdog(_Common, unittest.TestCase):
    """drop_fault (lockstep): ARM_STATE is dropped from t = 2 s, the physics keeps stepping;
    no command can answer, so the drive brakes in the 5th period without one (t = 2.004 s),
    before the firmware's own watchdog has even fired."""
    cause = 'WATCHDOG'

    @classmethod
    def setUpClass(cls):
        cls.r = itutil.run('drive_drop', 'drop_fault')

    def test_watchdog_after_five_periods_then_the_firmware_stops_too(self):
        s = self.s
        self.assertTrue(s['expect_met'], s['failures'])
        self.assertEqual(s['drive_brake_engaged_s'], 2.004)
        self.assertEqual(s['stop_reason'], 'STATE_TIMEOUT')
        self.assertEqual(s['sim_seconds'], 4.0)           # the physics ran to the end
        rl = self.r.log()
        self.assertEqual(int(rl.state['seq'].max()), 1999)  # nothing published from 2 s on


class KilledFirmwareDriveWatchdog(_Common, unittest.TestCase):
    """kill_fault (realtime: a lockstep sim cannot step without its firmware): tools/run
    kills the firmware with SIGKILL once the sim reports t = 2 s; the sim keeps publishing
    states nobody answers and the drive brakes 5 periods after the last command."""
    cause = 'WATCHDOG'
    exact_episodes = False
    moving_rate = 0.05

    @classmethod
    def setUpClass(cls):
        # sanitized binaries: the 250 ms watchdog, or the slow firmware stops on a 21 ms gap
        # at start-up and its brake requests hold one episode from then on (CI: braked at
        # 0.452 s, 19 episodes, STATE_TIMEOUT at 0.415 s)
        # A run the machine starved (_starved) is run again, at most STARVED_RUNS in all: the
        # load lengthens the test; only a machine that starves every one of them skips the
        # moving-arm check (listed at the end of make test; .ci/allowed-skips).
        for cls.attempts in range(1, STARVED_RUNS + 1):
            cls.r = itutil.run('drive_kill', 'kill_fault', 'clock=realtime', *itutil.RT_SLACK)
            if not _starved(cls.r):
                break

    def test_killed_then_braked_then_at_rest(self):
        s = self.s
        self.assertTrue(s['expect_met'], s['failures'])
        self.assertIsNotNone(s['firmware_killed_at_s'])
        self.assertEqual(s['exit_codes']['firmware'], -9)
        # the brake follows the kill (SIM_STATUS, which triggers it, comes every 100 ms)
        self.assertGreaterEqual(s['drive_brake_engaged_s'], s['firmware_killed_at_s'])
        self.assertLess(s['drive_brake_engaged_s'], s['firmware_killed_at_s'] + 0.3)
        rl = self.r.log()
        st = rl.state
        rest = st['utime'] >= (s['drive_brake_engaged_s'] + REST_BOUND_S) * 1e6
        self.assertTrue(rest.any())
        self.assertTrue((np.abs(st['theta_dot'][rest]) < 1e-3).all())

    def test_every_published_message_is_in_the_log(self):
        # a SIGKILLed firmware sends no final CONTROLLER_STATUS with its counters: the sim's
        # channels are checked, and the recorder has the firmware's commands up to the kill
        s = self.s
        self.assertTrue(s['messages_match'], s['failures'])
        for ch in ('ARM_STATE', 'SIM_STATUS'):
            self.assertEqual(s['messages_published'][ch], s['messages_logged'][ch])
        # and the firmware ran for most of the 2 s before the kill (on a loaded machine it
        # starts up to a few hundred ms after the sim)
        self.assertGreater(s['messages_logged']['ARM_COMMAND'], 1000)


if __name__ == '__main__':
    unittest.main()
