"""Lockstep is deterministic: two runs of the same scenario give bit-identical
ARM_COMMAND (and ARM_STATE) payloads, message for message."""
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


if __name__ == '__main__':
    unittest.main()
