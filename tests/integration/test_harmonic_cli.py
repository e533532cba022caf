"""build/bin/harmonic as a user runs it (issue 3): the JSON contract, exit codes 0/4/2,
map errors naming line and column, the k effect of Connolly & Grupen Figs. 5-7 (minimum
clearance shrinks as k goes from 1 to 0), and a 256x256 multigrid solve to tol 1e-6.
No timing assertions: `seconds` is only reported."""
import json
import os
import subprocess
import tempfile
import unittest

import itutil

HARMONIC = os.path.join(itutil.ROOT, 'build', 'bin', 'harmonic')
MAPS = os.path.join(itutil.ROOT, 'maps')
ISSUE_FIELDS = ['rows', 'cols', 'solver', 'k', 'sweeps', 'residual', 'converged', 'seconds']
START_FIELDS = ['start_phi', 'start_grad', 'path_found', 'path_cells', 'path_length']


def solve(*args):
    p = subprocess.run([HARMONIC, 'solve', *args], capture_output=True, text=True, timeout=120)
    return p, (json.loads(p.stdout) if p.returncode in (0, 4) and '--json' in args else None)


class HarmonicCli(unittest.TestCase):
    def test_json_has_every_field_of_the_spec(self):
        p, d = solve(os.path.join(MAPS, 'k_effect.map'), '--json')
        self.assertEqual(p.returncode, 0, p.stderr)
        for f in ISSUE_FIELDS + START_FIELDS:
            self.assertIn(f, d)
        self.assertTrue(d['converged'])
        self.assertTrue(d['path_found'])
        self.assertEqual(len(d['start_grad']), 2)
        self.assertEqual(d['path_cells'][0], d['start'])

    def test_k_moves_paths_from_repel_to_graze(self):
        clear = {}
        for k in ('1', '0.5', '0'):
            p, d = solve(os.path.join(MAPS, 'k_effect.map'), '--k', k, '--json')
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertTrue(d['path_found'], f'k={k}: no path')
            clear[k] = d['min_clearance']
        print(f"\n    k_effect.map minimum clearance (cells): k=1 {clear['1']:.2f}, "
              f"k=0.5 {clear['0.5']:.2f}, k=0 {clear['0']:.2f}")
        self.assertGreater(clear['1'], clear['0.5'])
        self.assertGreater(clear['0.5'], clear['0'])

    def test_no_path_exits_4_and_reports_it(self):
        p, d = solve(os.path.join(MAPS, 'no_path.map'), '--json')
        self.assertEqual(p.returncode, 4, p.stderr)
        self.assertFalse(d['path_found'])
        self.assertEqual(d['start_phi'], 1)
        self.assertEqual(d['start_grad'], [0, 0])

    def test_bad_map_names_line_and_column(self):
        with tempfile.NamedTemporaryFile('w', suffix='.map', delete=False) as fh:
            fh.write('..G\n.x.\n')
        try:
            p, _ = solve(fh.name, '--json')
            self.assertEqual(p.returncode, 2)
            self.assertIn(f'{fh.name}:2:2', p.stderr)
            self.assertEqual(p.stdout, '')
        finally:
            os.unlink(fh.name)

    def test_multigrid_256_reaches_tol_1e6(self):
        p, d = solve(os.path.join(MAPS, 'rooms_256.map'), '--solver', 'multigrid',
                     '--tol', '1e-6', '--json')
        self.assertIn(p.returncode, (0, 4), p.stderr)
        self.assertEqual((d['rows'], d['cols']), (256, 256))
        self.assertTrue(d['converged'])
        self.assertLessEqual(d['residual'], 1e-6)
        print(f"\n    rooms_256 multigrid: {d['vcycles']} W-cycles ({d['sweeps']} sweep "
              f"equivalents), {d['seconds']:.3f} s")


if __name__ == '__main__':
    unittest.main()
