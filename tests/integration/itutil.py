"""Shared helpers of the integration tests: run tools/run as a user would, read its output.

Every run uses lockstep, its own free LCM port (tools/run picks one, lcm_port=0) and its
own output folder under build/it/.
"""
import json
import os
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
PY = os.path.join(ROOT, '.venv', 'bin', 'python')
RUN = os.path.join(ROOT, 'tools', 'run')
IT_DIR = os.path.join(ROOT, 'build', 'it')
sys.path.insert(0, os.path.join(ROOT, 'tools'))

from hctools import logread  # noqa: E402

_route_done = False


def lo_route():
    """tools/lo-route once per test process (keeps the multicast group on lo; warns if not root)."""
    global _route_done
    if not _route_done:
        subprocess.run([os.path.join(ROOT, 'tools', 'lo-route'), '--quiet'], check=False)
        _route_done = True


class Run:
    def __init__(self, rc, stdout, stderr, outdir, wall):
        self.rc, self.stdout, self.stderr, self.outdir, self.wall = rc, stdout, stderr, outdir, wall
        path = os.path.join(outdir, 'summary.json')
        self.summary = None
        if os.path.exists(path):
            with open(path) as fh:
                self.summary = json.load(fh)
        self._log = None

    def log(self):
        if self._log is None:
            self._log = logread.read_log(os.path.join(self.outdir, 'run.lcmlog'), keep_raw=True)
        return self._log

    def describe(self):
        return (f'rc={self.rc}\n--- stdout\n{self.stdout[-3000:]}\n--- stderr\n'
                f'{self.stderr[-3000:]}')


def run(name, scenario, *overrides, plot=False, timeout=150):
    """tools/run SCENARIO [clock=lockstep] OVERRIDES --out build/it/NAME -q [--no-plot]."""
    lo_route()
    outdir = os.path.join(IT_DIR, name)
    clock = [] if any(o.startswith('clock=') for o in overrides) else ['clock=lockstep']
    argv = [PY, RUN, scenario, *clock, *overrides, '--out', outdir, '-q']
    if not plot:
        argv.append('--no-plot')
    t0 = time.monotonic()
    p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    return Run(p.returncode, p.stdout, p.stderr, outdir, time.monotonic() - t0)


def assert_published_equals_logged(tc, r):
    """Every channel the processes report publishing was logged exactly that many times."""
    pub = r.summary['messages_published']
    logged = r.summary['messages_logged']
    tc.assertTrue({'ARM_STATE', 'ARM_COMMAND', 'CONTROLLER_STATUS', 'SIM_STATUS'} <= set(pub),
                  f'published channels {sorted(pub)}')
    for ch, n in pub.items():
        tc.assertEqual(logged.get(ch, 0), n, f'{ch}: published {n}, logged {logged.get(ch, 0)}')
