"""tools/simctl on a run in progress: pause (the sim says so and its time stops), step N
(exactly N control periods while paused), resume, quit (the run ends early, DONE)."""
import os
import re
import subprocess
import unittest

import itutil
from hctools import runner

SIMCTL = os.path.join(itutil.ROOT, 'tools', 'simctl')


class SimCtl(unittest.TestCase):
    def ctl(self, *args):
        p = subprocess.run([itutil.PY, SIMCTL, *args, '--port', str(self.port)],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        m = re.search(r'sim at t = ([0-9.]+) s, (\w+)(?: \((.*)\))?', p.stdout)
        self.assertIsNotNone(m, p.stdout)
        return float(m.group(1)), m.group(2), m.group(3) or ''

    def test_pause_step_resume_quit(self):
        itutil.lo_route()
        port, fd = runner.pick_port()
        os.close(fd)
        self.port = port
        out = os.path.join(itutil.IT_DIR, 'simctl')
        run = subprocess.Popen([itutil.PY, itutil.RUN, 'free_space', 'clock=lockstep',
                                'duration=600', f'lcm_port={port}', 'state_timeout_ms=10000',
                                'expect=NO_SAFE_STOP', '--out', out, '-q', '--no-plot'],
                               cwd=itutil.ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        try:
            for _ in range(100):                        # until the sim answers
                p = subprocess.run([itutil.PY, SIMCTL, 'resume', '--port', str(port)],
                                   capture_output=True, text=True, timeout=60)
                if p.returncode == 0:
                    break
            t1, st, detail = self.ctl('pause')
            self.assertEqual((st, detail), ('RUNNING', 'paused'))
            t2, _, _ = self.ctl('pause')
            self.assertEqual(t1, t2, 'the sim time moved while paused')
            t3, _, detail = self.ctl('step', '5')
            self.assertEqual(detail, 'paused')
            self.assertAlmostEqual(t3 - t2, 0.005, places=6)
            self.ctl('resume')
            self.ctl('quit')
            stdout, stderr = run.communicate(timeout=60)
        finally:
            if run.poll() is None:
                run.kill()
                run.wait()
        self.assertIn('quit requested on SIM_CONTROL', stdout + stderr)


if __name__ == '__main__':
    unittest.main()
