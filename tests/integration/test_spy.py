"""tools/spy: listens where `make sim` runs (the interactive port), so a spy started before a
run sees it, and the next one; refuses without a display and without ttl=0. A listener on
the spy's URL stands in for the lcm-spy window (no X display in the tests)."""
import json
import os
import subprocess
import threading
import unittest

import lcm

import itutil
from hctools import runner

SPY = os.path.join(itutil.ROOT, 'tools', 'spy')


class Spy(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        itutil.lo_route()
        port, fd = runner.pick_port()
        os.close(fd)
        cls.port = port
        cls.env = dict(os.environ, HC_SPY_PORT=str(port))

    def spy(self, *args, env=None):
        return subprocess.run([SPY, *args], capture_output=True, text=True, timeout=60,
                              env=env or self.env)

    def run_interactive(self, name):
        out = os.path.join(itutil.IT_DIR, name)
        p = subprocess.run([itutil.PY, itutil.RUN, '--interactive-port', 'free_space',
                            'clock=lockstep', 'duration=0.2', 'expect=NO_SAFE_STOP',
                            '--out', out, '-q', '--no-plot'], cwd=itutil.ROOT, env=self.env,
                           capture_output=True, text=True, timeout=120)
        with open(os.path.join(out, 'summary.json')) as fh:
            return p, json.load(fh)

    def test_without_display_one_line_and_exit_2(self):
        env = {k: v for k, v in self.env.items() if k != 'DISPLAY'}
        p = self.spy(env=env)
        self.assertEqual(p.returncode, 2)
        self.assertEqual(len(p.stderr.strip().splitlines()), 1, p.stderr)
        self.assertIn('DISPLAY', p.stderr)

    def test_url_without_ttl_0_is_refused(self):
        p = self.spy('--lcm-url', 'udpm://239.255.76.67:7667', '--print-url')
        self.assertEqual(p.returncode, 2)
        self.assertIn('ttl=0', p.stderr)

    def test_spy_started_first_sees_this_run_and_the_next(self):
        p = self.spy('--print-url')
        self.assertEqual(p.returncode, 0, p.stderr)
        url = p.stdout.strip()
        self.assertEqual(url, f'udpm://239.255.76.67:{self.port}?ttl=0')
        lc = lcm.LCM(url)
        seen = []
        lc.subscribe('ARM_STATE', lambda ch, data: seen.append(ch))
        stop = threading.Event()

        def listen():
            while not stop.is_set():
                lc.handle_timeout(50)
        t = threading.Thread(target=listen, daemon=True)
        t.start()
        try:
            counts = []
            for i in range(2):
                r, s = self.run_interactive(f'spy_run{i}')
                self.assertEqual(s['lcm_url'], url, r.stderr)
                self.assertEqual(s['messages_published'].get('ARM_STATE'), 200)
                counts.append(len(seen))
        finally:
            stop.set()
            t.join(5)
        self.assertGreater(counts[0], 0, 'the listener saw nothing of the first run')
        self.assertGreater(counts[1], counts[0], 'the listener saw nothing of the second run')

    def test_second_run_while_the_port_is_held_gets_a_private_port(self):
        fd = runner._lock_port(self.port)
        self.assertIsNotNone(fd)
        try:
            r, s = self.run_interactive('spy_taken')
        finally:
            os.close(fd)
        self.assertNotEqual(s['lcm_url'], f'udpm://239.255.76.67:{self.port}?ttl=0')
        self.assertIn(f'interactive port {self.port} is taken by another run', r.stderr)


if __name__ == '__main__':
    unittest.main()
