"""`--help` and `-h` on every binary and tool: usage on stdout, exit 0. With no arguments,
a command that needs some prints its usage on stderr and exits 2. A new binary in build/bin
or a new tool in tools/ fails this test until it is listed below."""
import glob
import os
import subprocess
import unittest

import itutil

ROOT = itutil.ROOT
# path relative to the repository -> needs arguments (True: usage + exit 2 on none)
COMMANDS = {
    'build/bin/firmware': True,
    'build/bin/harmonic': True,
    'build/bin/hbound': True,
    'build/bin/accdesign': True,
    'build/bin/sim': False,            # every flag has a default
    'build/bin/busping': True,
    'build/bin/tickbench': True,
    'tools/run': True,
    'tools/sweep': True,
    'tools/plot': True,
    'tools/replay': True,
    'tools/m3cost': True,             # RUN: a target=m3 run's folder
    'tools/simctl': True,
    'tools/soak': False,              # no arguments: a 10-minute soak
    'tools/spy': False,
    'tools/bench': False,
    'tools/deps': False,
    'tools/firmware-size': False,
    'tools/lint': False,
    'tools/fuzz': False,              # no arguments: every harness, the bounded pass
    'tools/lo-route': False,
    'tools/arm_numbers.py': False,
    'tools/plot_field.py': True,
    'tools/plot_bound.py': True,
    'tools/plot_region.py': True,
    'tools/hctools/scenario.py': True,
    'tools/hctools/buslog.py': True,
    'tools/hctools/responder.py': False,
    'tools/view': False,              # no arguments: live on the interactive port
    'tools/pil': False,               # no arguments: the whole PIL set (make pil)
    'tools/m3cost': True,             # RUN: the board's counts against the cost model
    'tools/hctools/view_check.py': True,
    'tools/test-repeat': False,       # no arguments: make test 5 times, no load
    'tools/test-skips': True,
    'tools/contact-compare': False,   # no arguments: every case in four variants
    'tools/plot_reflex.py': True,     # SWEEP_ON SWEEP_OFF OUT.png
    'tools/contact-timeline': True,   # RUN: a run's folder
    'tools/hctools/contact_compare.py': False,   # tools/contact-compare's module
}
# Subcommands have their own --help too.
SUBCOMMANDS = [['build/bin/harmonic', 'solve'], ['build/bin/harmonic', 'cspace'],
               ['build/bin/harmonic', 'bench']]


def discovered():
    found = set()
    for p in glob.glob(os.path.join(ROOT, 'build', 'bin', '*')):
        found.add(os.path.relpath(p, ROOT))
    for p in glob.glob(os.path.join(ROOT, 'tools', '*')):
        if os.path.isfile(p) and (os.access(p, os.X_OK) or p.endswith('.py')):
            found.add(os.path.relpath(p, ROOT))
    for p in glob.glob(os.path.join(ROOT, 'tools', 'hctools', '*.py')):
        with open(p) as fh:
            if "__name__ == '__main__'" in fh.read():
                found.add(os.path.relpath(p, ROOT))
    return found


def argv_of(rel):
    path = os.path.join(ROOT, rel)
    return [itutil.PY, path] if rel.endswith('.py') else [path]


def run(argv):
    return subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)


def run_all(argvs):
    """The commands at once (each only prints its usage: start-up time, mostly Python's)."""
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=6) as ex:
        return dict(zip(map(tuple, argvs), ex.map(run, argvs)))


class HelpEverywhere(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        argvs = [argv_of(rel) + [flag] for rel in sorted(COMMANDS) for flag in ('--help', '-h')
                 if os.path.exists(os.path.join(ROOT, rel))]
        argvs += [argv_of(c[0]) + c[1:] + ['--help'] for c in SUBCOMMANDS]
        argvs += [argv_of(rel) for rel, needs in sorted(COMMANDS.items()) if needs and
                  os.path.exists(os.path.join(ROOT, rel))]
        cls.results = run_all(argvs)

    def result(self, argv):
        return self.results[tuple(argv)]

    def test_every_command_is_listed(self):
        missing = discovered() - set(COMMANDS)
        self.assertFalse(missing, f'commands without a --help entry in this test: {missing}')

    def test_help_and_h_print_usage_and_exit_0(self):
        for rel in sorted(COMMANDS):
            if not os.path.exists(os.path.join(ROOT, rel)):
                self.fail(f'{rel} does not exist (build with make)')
            for flag in ('--help', '-h'):
                with self.subTest(cmd=rel, flag=flag):
                    p = self.result(argv_of(rel) + [flag])
                    self.assertEqual(p.returncode, 0, f'{rel} {flag}: {p.stderr[-800:]}')
                    self.assertIn('usage', p.stdout.lower(), f'{rel} {flag}: {p.stdout[:400]}')

    def test_subcommand_help_exits_0(self):
        for cmd in SUBCOMMANDS:
            with self.subTest(cmd=cmd):
                p = self.result(argv_of(cmd[0]) + cmd[1:] + ['--help'])
                self.assertEqual(p.returncode, 0, p.stderr[-800:])
                self.assertIn('usage', p.stdout.lower())

    def test_no_arguments_where_required_is_usage_and_exit_2(self):
        for rel, needs in sorted(COMMANDS.items()):
            if not needs:
                continue
            with self.subTest(cmd=rel):
                p = self.result(argv_of(rel))
                self.assertEqual(p.returncode, 2, f'{rel}: rc {p.returncode}\n{p.stderr[-800:]}')
                self.assertIn('usage', p.stderr.lower(), f'{rel}: {p.stderr[:400]}')


if __name__ == '__main__':
    unittest.main()
