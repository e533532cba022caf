"""Lockstep is deterministic: two runs of the same scenario give bit-identical
ARM_COMMAND (and ARM_STATE) payloads, message for message; with the passive wrist too
(WRIST_CONFIG goes out just ahead of the first ARM_COMMAND, so the dampers are set before the
first physics step in every run, not whenever a wall-clock status period falls)."""
import unittest

import itutil


class LockstepDeterminism(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.runs = [itutil.run(f'determinism_{i}', 'free_space', 'duration=3',
                               'expect=NO_SAFE_STOP') for i in (1, 2)]

    def test_both_runs_succeed(self):
        for r in self.runs:
            self.assertEqual(r.rc, 0, r.describe())
            self.assertTrue(r.summary['ok'], r.summary['failures'])

    def test_arm_command_payloads_identical(self):
        a, b = (r.log().raw['ARM_COMMAND'] for r in self.runs)
        self.assertEqual(len(a), 3000)
        self.assertEqual(len(a), len(b))
        diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
        self.assertEqual(diff, [], f'{len(diff)} ARM_COMMAND payloads differ, first at {diff[:5]}')

    def test_arm_state_payloads_identical(self):
        a, b = (r.log().raw['ARM_STATE'] for r in self.runs)
        self.assertEqual(len(a), 3000)
        self.assertEqual(a, b)

    def test_every_published_message_is_in_the_log(self):
        for r in self.runs:
            itutil.assert_published_equals_logged(self, r)


class LockstepDeterminismWrist(unittest.TestCase):
    """wall_wrist (passive wrist on the stiff wall, then the rigid comparison run), 3.5 s each:
    contact starts at ~2.1 s, so the last 1.4 s are pressing on the wall through the wrist."""
    @classmethod
    def setUpClass(cls):
        cls.runs = [itutil.run(f'determinism_wrist_{i}', 'wall_wrist', 'clock=lockstep',
                               'duration=3.5', 'expect=NO_SAFE_STOP',
                               'wrist_compare_expect=NO_SAFE_STOP') for i in (1, 2)]

    def test_both_runs_succeed(self):
        for r in self.runs:
            self.assertEqual(r.rc, 0, r.describe())
            self.assertTrue(r.summary['ok'], r.summary['failures'])

    def test_payloads_identical(self):
        logs = [r.log() for r in self.runs]
        for ch, n in (('ARM_STATE', 3500), ('ARM_COMMAND', 3500), ('WRIST_STATE', 351)):
            a, b = ((log.raw[ch] if ch != 'WRIST_STATE' else
                     [m.encode() for m in log.wrist_state]) for log in logs)
            self.assertEqual(len(a), n, ch)
            diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
            self.assertEqual((len(b), diff[:5]), (len(a), []),
                             f'{len(diff)} {ch} payloads differ')

    def test_dampers_set_before_the_first_state(self):
        """The first WRIST_STATE (after the first control period) acknowledges the config."""
        for r in self.runs:
            self.assertEqual(r.log().wrist_state[0].config_seq, 1, r.describe())

    def test_in_contact(self):
        """The compared stretch includes contact (what amplifies any difference)."""
        for r in self.runs:
            fx = [abs(w[0]) for w in r.log().state['wrench']]
            self.assertGreater(max(fx[2500:]), 1.0, r.describe())

if __name__ == '__main__':
    unittest.main()
