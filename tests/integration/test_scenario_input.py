"""Bad scenario input: exit status 2, the message names file:line (or "command line"),
the value and what is allowed, and nothing is started. Also: every shipped scenario
parses, and docs/scenarios.md carries the schema's current key table."""
import json
import os
import shutil
import stat
import subprocess
import tempfile
import unittest

import itutil
from hctools import scenario as scn


class BadInputStartsNothing(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix='hc-it-input-')
        # Stand-ins for the two binaries: if tools/run started either, the marker appears.
        cls.marker = os.path.join(cls.tmp, 'started')
        cls.fake = os.path.join(cls.tmp, 'fake-bin')
        with open(cls.fake, 'w') as fh:
            fh.write(f'#!/bin/sh\necho "$0 $*" >> {cls.marker}\n')
        os.chmod(cls.fake, stat.S_IRWXU)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def run_tool(self, *args):
        out = os.path.join(self.tmp, 'out')
        env = dict(os.environ, HC_SIM_BIN=self.fake, HC_FIRMWARE_BIN=self.fake)
        p = subprocess.run([itutil.PY, itutil.RUN, *args, '--out', out], cwd=itutil.ROOT,
                           env=env, capture_output=True, text=True, timeout=60)
        self.assertFalse(os.path.exists(out), 'an output folder was created')
        self.assertFalse(os.path.exists(self.marker), 'a process was started')
        return p

    def write(self, name, text):
        path = os.path.join(self.tmp, name)
        with open(path, 'w') as fh:
            fh.write(text)
        return path

    def test_bad_value_exits_2_naming_file_line_value_and_allowed(self):
        path = self.write('bad_value.scn', '# comment\nclock = lockstep\n\nkp = 800\n')
        p = self.run_tool(path)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn('bad_value.scn:4', p.stderr)
        self.assertIn("'800'", p.stderr)
        self.assertIn("two numbers 'a,b'", p.stderr)

    def test_unknown_key_exits_2_with_line_and_suggestion(self):
        path = self.write('unknown.scn', 'clock = lockstep\nkpp = 1,2\n')
        p = self.run_tool(path)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("unknown.scn:2: unknown key 'kpp'", p.stderr)
        self.assertIn("did you mean 'kp'", p.stderr)

    def test_duplicate_key_exits_2_naming_both_lines(self):
        path = self.write('dup.scn', 'duration = 2\nclock = lockstep\nduration = 3\n')
        p = self.run_tool(path)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("dup.scn:3: duplicate key 'duration' (first set on line 1)", p.stderr)

    def test_every_error_of_a_file_is_listed(self):
        path = self.write('many.scn', 'clock = sometimes\nduration = -1\nnonsense\n')
        p = self.run_tool(path)
        self.assertEqual(p.returncode, 2, p.stderr)
        for frag in ("many.scn:1: key 'clock': value 'sometimes'", 'realtime or lockstep',
                     "many.scn:2: key 'duration': value '-1'", '(0, 3600]',
                     "many.scn:3: expected 'key = value'"):
            self.assertIn(frag, p.stderr)

    def test_bad_override_on_the_command_line_exits_2(self):
        p = self.run_tool('free_space', 'fault_nan_at=soon')
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("command line: key 'fault_nan_at': value 'soon'", p.stderr)

    def test_cross_key_error_fault_after_the_end(self):
        p = self.run_tool('free_space', 'duration=2', 'fault_silence_at=5')
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("key 'fault_silence_at': value '5'", p.stderr)

    def test_missing_scenario_name_exits_2_listing_what_exists(self):
        p = self.run_tool('no_such_scenario')
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn('free_space', p.stderr)


# make as a user's shell starts it: no outer make's variables or flags (`make test-repeat
# N=5` exports N=5 to every make below it through MAKEFLAGS)
MAKE_ENV = {k: v for k, v in os.environ.items()
            if k not in ('MAKEFLAGS', 'MFLAGS', 'MAKEOVERRIDES', 'MAKELEVEL')}


class MakeVariables(unittest.TestCase):
    """`make sim duration=2`: a scenario key given as a make variable reaches tools/run;
    anything else is refused with the SET= hint; a misspelt SCENARIO gets a suggestion."""

    def make(self, *args):
        return subprocess.run(['make', '--no-print-directory', '-s', 'sim', *args],
                              cwd=itutil.ROOT, env=MAKE_ENV, capture_output=True, text=True,
                              timeout=300)

    def test_key_as_make_variable_is_forwarded_to_tools_run(self):
        p = subprocess.run(['make', '-n', 'sim', 'duration=2', 'waypoints=0,1.2,0; 0.5,1,2',
                            'SAN='], cwd=itutil.ROOT, env=MAKE_ENV, capture_output=True, text=True,
                           timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        line = [x for x in p.stdout.splitlines() if 'tools/run' in x][-1]
        self.assertIn("--make-var 'duration=2'", line)
        self.assertIn("--make-var 'waypoints=0,1.2,0; 0.5,1,2'", line)
        self.assertNotIn('SAN', line)

    def test_noplot_and_v_are_the_makefiles_own(self):
        """NOPLOT=1 is tools/run --no-plot; NOPLOT and V are not forwarded as scenario keys, nor
        the variables of the Makefile's other targets (N and LOAD of test-repeat, PORT of view)."""
        p = subprocess.run(['make', '-n', 'sim', 'NOPLOT=1', 'V=1'], cwd=itutil.ROOT, env=MAKE_ENV,
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        line = [x for x in p.stdout.splitlines() if 'tools/run' in x][-1]
        self.assertIn(' --no-plot ', line)
        self.assertNotIn('--make-var', line)
        p = subprocess.run(['make', '-n', 'sim', 'N=5', 'LOAD=cpu', 'PORT=7700'], cwd=itutil.ROOT,
                           env=MAKE_ENV, capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertNotIn('--make-var', [x for x in p.stdout.splitlines() if 'tools/run' in x][-1])
        p = subprocess.run(['make', '-n', 'sim'], cwd=itutil.ROOT, env=MAKE_ENV,
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertNotIn('--no-plot', [x for x in p.stdout.splitlines() if 'tools/run' in x][-1])

    def test_forwarded_key_is_validated_as_a_make_variable(self):
        p = self.make('duration=-1')
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("make variable duration: key 'duration': value '-1' is not allowed; "
                      "expected a number in (0, 3600] (s)", p.stderr)
        self.assertIn('nothing started', p.stderr)

    def test_unknown_make_variable_is_refused_with_the_set_hint(self):
        p = self.make('durration=2')
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("variable 'durration=2' is neither a scenario key (did you mean "
                      "'duration'?)", p.stderr)
        self.assertIn('SET="key=value ..."', p.stderr)

    def test_make_variable_and_set_of_the_same_key_is_a_duplicate(self):
        p = self.make('duration=2', 'SET=duration=3')
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("duplicate key 'duration'", p.stderr)

    def test_misspelt_scenario_gets_did_you_mean(self):
        p = self.make('SCENARIO=fre_space')
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("scenario 'fre_space': no such file, and not a name in scenarios/ "
                      "(did you mean 'free_space'?)", p.stderr)


class EffectiveValues(unittest.TestCase):
    """A fixed-point value is recorded beside the value the firmware runs (Q15.16), with a
    warning past scenario.QUANT_WARN_FRACTION."""

    def test_quantisation_of_firmware_values(self):
        self.assertEqual(scn.q16_round(0.00001), 1 / 65536)
        self.assertEqual(scn.q16_round(-1.5 / 65536), -2 / 65536)     # ties away from zero
        self.assertEqual(scn.q16_round(400.0), 400.0)
        sc = scn.load('free_space', ['track_err_max=0.00001'])
        eff = scn.effective_values(sc)
        self.assertEqual(eff['track_err_max'][0], '1.52587890625e-05')
        self.assertNotIn('kp', eff)
        w = scn.quantisation_warnings(sc)
        self.assertEqual(len(w), 1, w)
        self.assertIn("command line: key 'track_err_max': value '1e-05' runs as "
                      "'1.52587890625e-05'", w[0])
        self.assertFalse(scn.quantisation_warnings(scn.load('free_space')))

    def test_scenario_txt_and_summary_record_the_effective_value(self):
        tmp = tempfile.mkdtemp(prefix='hc-it-eff-')
        try:
            env = dict(os.environ, HC_SIM_BIN='/bin/false', HC_FIRMWARE_BIN='/bin/false')
            p = subprocess.run([itutil.PY, itutil.RUN, 'free_space', 'clock=lockstep',
                                'track_err_max=0.00001', '--out', tmp, '-q', '--no-plot'],
                               cwd=itutil.ROOT, env=env, capture_output=True, text=True,
                               timeout=60)
            self.assertIn("runs as '1.52587890625e-05' in the firmware", p.stderr)
            with open(os.path.join(tmp, 'scenario.txt')) as fh:
                line = [x for x in fh if x.startswith('track_err_max =')][0]
            self.assertIn('track_err_max = 1e-05    # command line; the firmware runs '
                          '1.52587890625e-05 (+52.6 % off)', line)
            with open(os.path.join(tmp, 'summary.json')) as fh:
                s = json.load(fh)
            self.assertEqual(s['scenario_effective_values']['track_err_max']['value'],
                             '1.52587890625e-05')
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


class ShippedScenariosAndDocs(unittest.TestCase):
    def test_every_shipped_scenario_parses_without_warnings(self):
        names = sorted(f[:-4] for f in os.listdir(scn.SCENARIO_DIR) if f.endswith('.scn'))
        self.assertIn('free_space', names)
        for n in names:
            s = scn.load(n)
            self.assertEqual(s.warnings, [], n)

    def test_values_reach_the_process_command_lines_and_parse_back(self):
        s = scn.load('free_space', ['kp=410.5,205', 'fault_nan_at=1.25', 'clock=lockstep'])
        fw = s.firmware_argv('fw', 'URL')
        sim = s.sim_argv('sim', 'URL')
        self.assertEqual(fw[fw.index('--kp') + 1], '410.5,205')
        self.assertEqual(sim[sim.index('--fault-nan-at') + 1], '1.25')
        self.assertEqual(fw[fw.index('--clock') + 1], 'lockstep')
        wp = scn.KEYS['waypoints']
        self.assertEqual(wp.parse(fw[fw.index('--waypoints') + 1]), s['waypoints'])
        self.assertNotIn('--fault-silence-at', sim)

    def test_docs_scenarios_md_has_the_current_key_table(self):
        with open(os.path.join(itutil.ROOT, 'docs', 'scenarios.md')) as fh:
            doc = fh.read()
        self.assertIn(scn.doc_table(), doc,
                      'docs/scenarios.md is stale: regenerate the table with '
                      '`.venv/bin/python tools/hctools/scenario.py --doc`')


if __name__ == '__main__':
    unittest.main()
