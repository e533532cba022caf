"""tools/replay: a lockstep run's logged ARM_STATE fed into the firmware again gives
bit-identical ARM_COMMAND; a firmware that computes differently is caught at its first tick."""
import os
import shutil
import stat
import subprocess
import tempfile
import unittest

import itutil

REPLAY = os.path.join(itutil.ROOT, 'tools', 'replay')
FIRMWARE = os.environ.get('HC_FIRMWARE_BIN') or os.path.join(itutil.ROOT, 'build', 'bin',
                                                             'firmware')


class Replay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.source = itutil.run('replay_source', 'free_space', 'duration=1', 'expect=NO_SAFE_STOP')
        cls.tmp = tempfile.mkdtemp(prefix='hc-it-replay-')

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def replay(self, *args):
        return subprocess.run([itutil.PY, REPLAY, self.source.outdir, *args], cwd=itutil.ROOT,
                              capture_output=True, text=True, timeout=120)

    def test_unchanged_firmware_is_bit_identical(self):
        self.assertEqual(self.source.rc, 0, self.source.describe())
        p = self.replay('-q')
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn('1000 states, 1000 commands compared: bit-identical to the log', p.stdout)

    def test_changed_firmware_names_the_first_differing_tick(self):
        # "another firmware": the same binary with joint 1's Kp 400 -> 401 N m/rad
        wrapper = os.path.join(self.tmp, 'firmware-kp401')
        with open(wrapper, 'w') as fh:
            fh.write('#!/usr/bin/env python3\nimport os, sys\n'
                     'a = sys.argv[1:]\ni = a.index("--kp")\n'
                     'a[i + 1] = "401," + a[i + 1].split(",")[1]\n'
                     f'os.execv({FIRMWARE!r}, [{FIRMWARE!r}] + a)\n')
        os.chmod(wrapper, stat.S_IRWXU)
        p = self.replay('--firmware', wrapper, '-q')
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        self.assertRegex(p.stdout, r'first difference at tick \d+ \(state seq \d+, t = [0-9.]+ '
                                   r's\): tau logged')
        self.assertRegex(p.stdout, r'1000 states, 1000 commands compared: \d+ of 1000 differ')

    def test_realtime_run_is_refused(self):
        fake = os.path.join(self.tmp, 'rt')
        os.makedirs(fake, exist_ok=True)
        shutil.copy(os.path.join(self.source.outdir, 'run.lcmlog'), fake)
        with open(os.path.join(self.source.outdir, 'firmware.log')) as fh:
            first = fh.readline().replace('--clock lockstep', '--clock realtime')
        with open(os.path.join(fake, 'firmware.log'), 'w') as fh:
            fh.write(first)
        p = subprocess.run([itutil.PY, REPLAY, fake], capture_output=True, text=True,
                           timeout=60)
        self.assertEqual(p.returncode, 2)
        self.assertIn('firmware.log:1: the run\'s firmware ran with --clock realtime; replay '
                      'needs a lockstep run', p.stderr)


if __name__ == '__main__':
    unittest.main()
