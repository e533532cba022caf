"""build/bin/accdesign as a user runs it: accommodation synthesis for the hydraulic wrist of
Goswami & Peshkin (IJRR 1999), computed by firmware/wrist. Eq. (20) and the Fig. 11 damper
values, the --json contract, the refusal of a non-dominant request (exit 3, the failing row
and its deficit against numpy), bad input (exit 2, naming the argument), --help (exit 0),
--task-matrix, stewart6, and the Fig. 10 region (its area, a parallelogram of area sqrt(3)
for the unit wrist, numpy agreement away from the boundary, --png)."""
import json
import os
import subprocess
import tempfile
import unittest

import numpy as np

import itutil

ACCDESIGN = os.environ.get('HC_ACCDESIGN_BIN', os.path.join(itutil.ROOT, 'build', 'bin', 'accdesign'))
Q = np.sqrt(3.0) / 2.0
JLEG = np.array([[0.5, Q, -Q / 2], [-0.5, Q, -Q / 2], [0.5, Q, Q / 2]])   # eq. (18), exact
# The firmware's A_j is within 64 LSB (1e-3) of binary64 on the exact geometry
# (tests/unit/test_wrist.c); the paper prints two decimals.
TOL_AJ = 1e-3
TOL_PAPER = 0.0075
EQ20 = [[1.79, 1.08, 0.65], [1.08, 5.53, -3.18], [0.65, -3.18, 4.01]]


def run(*args):
    p = subprocess.run([ACCDESIGN, *args], capture_output=True, text=True, timeout=60)
    d = json.loads(p.stdout) if '--json' in args and p.returncode in (0, 3) else None
    return p, d


def numpy_aj(diag, tx, ty):
    joff = np.array([[1, 0, ty], [0, 1, -tx], [0, 0, 1.0]])
    j = JLEG @ joff
    return j @ np.diag(diag) @ j.T


def margins(a):
    return np.diag(a) - (np.abs(a).sum(axis=1) - np.abs(np.diag(a)))


class AccdesignCli(unittest.TestCase):
    def test_eq20_and_fig11(self):
        p, d = run('--wrist', 'planar3', '--task', '3,1,6', '--center', '0.1,0.6', '--json')
        self.assertEqual(p.returncode, 0, p.stderr)
        for key in ('At', 'Aj', 'dominant', 'margins', 'dampers', 'basis_coeffs'):
            self.assertIn(key, d)
        self.assertNotIn('reason', d)
        aj = np.array(d['Aj'])
        np.testing.assert_allclose(aj, numpy_aj([3, 1, 6], 0.1, 0.6), atol=TOL_AJ)
        np.testing.assert_allclose(aj, EQ20, atol=TOL_PAPER)
        self.assertTrue(d['dominant'])
        dm = d['dampers']
        np.testing.assert_allclose(dm['own'], [0.06, 1.27, 0.18], atol=0.015)
        self.assertAlmostEqual(dm['cross'][0][1], 2.16, delta=0.015)
        self.assertAlmostEqual(dm['cross'][0][2], 1.30, delta=0.015)
        self.assertAlmostEqual(dm['parallel'][1][2], 6.36, delta=0.015)
        self.assertEqual(dm['parallel'][0][1], 0)
        self.assertEqual(dm['cross'][1][2], 0)
        # n^2 = 9 coefficients, eq. (4): sum alpha_i A_i = A_j
        self.assertEqual(len(d['basis_coeffs']), 9)
        a = d['basis_coeffs']
        rec = np.diag(a[:3]).astype(float)
        k = 3
        for i in range(3):
            for j in range(i + 1, 3):
                for s, al in ((1, a[k]), (-1, a[k + 1])):
                    rec[i, i] += al
                    rec[j, j] += al
                    rec[i, j] += s * al
                    rec[j, i] += s * al
                k += 2
        np.testing.assert_array_equal(rec, aj)

    def test_non_dominant_refused_with_row_and_deficit(self):
        p, d = run('--wrist', 'planar3', '--task', '3,1,6', '--center', '1.0,0.6', '--json')
        self.assertEqual(p.returncode, 3, p.stderr)
        self.assertFalse(d['dominant'])
        self.assertIsNone(d['dampers'])
        m = margins(numpy_aj([3, 1, 6], 1.0, 0.6))
        np.testing.assert_allclose(d['margins'], m, atol=3 * TOL_AJ)
        self.assertEqual(d['failing_row'], int(np.argmin(m)) + 1)
        self.assertAlmostEqual(d['deficit'], -m.min(), delta=3 * TOL_AJ)
        self.assertIn('row %d' % (np.argmin(m) + 1), d['reason'])
        p, _ = run('--wrist', 'planar3', '--task', '3,1,6', '--center', '1.0,0.6')
        self.assertEqual(p.returncode, 3)
        self.assertIn('not dominant', p.stdout)

    def test_bad_input_exit_2_names_the_argument(self):
        cases = [
            (['--wrist', 'planar4', '--task', '3,1,6', '--center', '0,0'], '--wrist'),
            (['--wrist', 'planar3', '--task', '3,1', '--center', '0,0'], '--task'),
            (['--wrist', 'planar3', '--task', '3,-1,6', '--center', '0,0'], '--task'),
            (['--wrist', 'planar3', '--task', '3,1,6', '--center', '0,0,1'], '--center'),
            (['--wrist', 'planar3', '--task', '3,1,6', '--center', 'a,b'], '--center'),
            (['--wrist', 'planar3', '--task', '3,1,6'], '--center'),
            (['--wrist', 'stewart6', '--task', '3,1,6', '--center', '0,0'], '--task'),
            (['--bogus'], '--bogus'),
            (['region', '--wrist', 'planar3', '--task', '3,1,6'], 'G'),
        ]
        for args, word in cases:
            p, _ = run(*args)
            self.assertEqual(p.returncode, 2, (args, p.stdout, p.stderr))
            self.assertIn(word, p.stderr, args)

    def test_help_exit_0(self):
        p, _ = run('--help')
        self.assertEqual(p.returncode, 0)
        self.assertIn('usage: accdesign', p.stdout)

    def test_task_matrix_and_asymmetric(self):
        with tempfile.TemporaryDirectory() as tmp:
            f = os.path.join(tmp, 'at.txt')
            with open(f, 'w') as fh:
                fh.write('# full A_t\n3, 0.2, 0\n0.2 1 0\n0 0 6\n')
            p, d = run('--wrist', 'planar3', '--task-matrix', f, '--center', '0.1,0.6', '--json')
            self.assertIn(p.returncode, (0, 3), p.stderr)
            at = np.array([[3, 0.2, 0], [0.2, 1, 0], [0, 0, 6.0]])
            j = JLEG @ np.array([[1, 0, 0.6], [0, 1, -0.1], [0, 0, 1.0]])
            np.testing.assert_allclose(d['Aj'], j @ at @ j.T, atol=TOL_AJ)
            with open(f, 'w') as fh:
                fh.write('3 0.2 0\n0.1 1 0\n0 0 6\n')
            p, _ = run('--wrist', 'planar3', '--task-matrix', f, '--center', '0.1,0.6')
            self.assertEqual(p.returncode, 2)
            self.assertIn('symmetric', p.stderr)

    def test_stewart6_dominant_design(self):
        p, d = run('--wrist', 'stewart6', '--task', '0.05,0.05,0.015,20,20,12', '--center', '0,0,0.001',
                   '--json')
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertEqual(len(d['basis_coeffs']), 36)
        self.assertTrue(all(m >= 0 for m in d['margins']))
        self.assertEqual(len(d['dampers']['parallel']), 6)

    def test_region_fig10(self):
        with tempfile.TemporaryDirectory() as tmp:
            png = os.path.join(tmp, 'region.png')
            p = subprocess.run([ACCDESIGN, 'region', '--wrist', 'planar3', '--task', '3,1,G', '--grid', '81',
                                '--png', png, '--json'], capture_output=True, text=True, timeout=120)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertGreater(os.path.getsize(png), 10000)
        d = json.loads(p.stdout)
        n, ext = d['grid'], d['extent']
        inside = np.array([[c == '1' for c in row] for row in d['inside']])
        xs = np.linspace(-ext, ext, n)
        cell = xs[1] - xs[0]
        # the unit wrist's parallelogram has area sqrt(3) (sides along legs 1, 3 and parallel to leg 2)
        self.assertAlmostEqual(d['area'], np.sqrt(3), delta=0.08)
        # numpy agrees on every cell whose worst margin (over the sampled G) is clear of zero
        gam = [8.0 * k / 16 for k in range(1, 17)]
        disagree = 0
        for iy, ty in enumerate(xs):
            for ix, tx in enumerate(xs):
                worst = min(margins(numpy_aj([3, 1, g], tx, ty)).min() for g in gam)
                if abs(worst) > 0.01:
                    disagree += (worst >= 0) != inside[iy, ix]
        self.assertEqual(disagree, 0)
        ix, iy = int(round((0.1 + ext) / cell)), int(round((0.6 + ext) / cell))
        self.assertTrue(inside[iy, ix])


if __name__ == '__main__':
    unittest.main()
