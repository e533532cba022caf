"""The stopping rule means something (issue 10 item 4): with the defaults (multigrid,
k = 0.98, tol 1e-6) the streamline from S reaches the goal on every map of the checked-in
benchmark set maps/bench (open rooms, a maze, dense clutter, both axes periodic, the arm's
c-space; 64^2, and 128^2 where the solve is quick). At k = 1 the Dirichlet field alone
underflows Q1.30 far from the goal (1 - phi_D < 2^-30 = 9.3e-10 at S on rooms_128: the exact
value is 7.2e-10), so a k = 1 streamline may stall; the test pins that this happens only
where phi at S is exactly 1, i.e. where no stopping rule could help (docs/harmonic_field_solver.md).
No timing assertions."""
import json
import os
import subprocess
import unittest

import itutil

HARMONIC = os.path.join(itutil.ROOT, 'build', 'bin', 'harmonic')
BENCH = os.path.join(itutil.ROOT, 'maps', 'bench')
PERIODIC = ('periodic', 'cspace')
CASES = [(f, 64) for f in ('rooms', 'maze', 'clutter', 'periodic', 'cspace')] + \
        [(f, 128) for f in ('rooms', 'periodic', 'cspace')]


def solve(family, n, *args):
    path = os.path.join(BENCH, '%s_%d.map' % (family, n))
    cmd = [HARMONIC, 'solve', path, '--json', *args] + (['--periodic', 'xy'] if family in PERIODIC else [])
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    return p, (json.loads(p.stdout) if p.returncode == 0 else None)


class BenchMapStreamlines(unittest.TestCase):
    def test_default_streamline_reaches_the_goal_on_every_bench_map(self):
        for family, n in CASES:
            with self.subTest(map='%s_%d' % (family, n)):
                p, d = solve(family, n)
                self.assertEqual(p.returncode, 0, p.stderr)
                self.assertTrue(d['converged'])
                self.assertLessEqual(d['residual'], 1e-6)
                self.assertEqual(d['path_status'], 'at_goal', 'start_phi %r grad %r' % (d['start_phi'], d['start_grad']))

    def test_k1_stalls_only_where_phi_underflows_to_one(self):
        for family, n in CASES:
            with self.subTest(map='%s_%d' % (family, n)):
                p, d = solve(family, n, '--k', '1')
                self.assertEqual(p.returncode, 0, p.stderr)
                if d['path_status'] != 'at_goal':
                    self.assertEqual(d['path_status'], 'stalled')
                    self.assertEqual(d['start_phi'], 1.0)
                    self.assertEqual(d['start_grad'], [0.0, 0.0])


if __name__ == '__main__':
    unittest.main()
