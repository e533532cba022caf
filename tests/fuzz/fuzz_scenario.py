#!/usr/bin/env python3
"""Fuzz harness of the scenario parser (tools/hctools/scenario.py load), coverage-guided with
atheris (libFuzzer's engine for Python; pinned in tools/requirements-fuzz.txt, installed into
.venv by `make fuzz`). Takes libFuzzer's flags and corpus folders (tools/fuzz passes them).

The input is the bytes of a scenario file. The parser must either accept it or raise
ScenarioError; any other exception is a finding. An accepted scenario must produce both
process command lines (sim_argv, firmware_argv) as lists of NUL-free strings, its
effective_values and quantisation warnings."""
import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
sys.path.insert(0, os.path.join(ROOT, 'tools'))

import atheris  # noqa: E402

with atheris.instrument_imports():
    from hctools import scenario  # noqa: E402

# One input file, rewritten per execution (libFuzzer ends the process with exit(), past any
# Python cleanup, so nothing temporary is created per run).
_DIR = os.path.join(ROOT, 'build', 'fuzz')
_PATH = os.path.join(_DIR, f'fuzz_scenario_input.{os.getpid()}.scn')
URL = 'udpm://239.255.76.67:7667?ttl=0'


def one_input(data):
    with open(_PATH, 'wb') as fh:
        fh.write(data)
    try:
        sc = scenario.load(_PATH)
    except scenario.ScenarioError as e:
        assert str(e), 'empty ScenarioError'
        return
    for argv in (sc.sim_argv('sim', URL), sc.firmware_argv('firmware', URL)):
        assert all(isinstance(a, str) and '\0' not in a for a in argv), argv
    scenario.effective_values(sc)
    scenario.quantisation_warnings(sc)


def _remove_stale_inputs():
    """Input files of harness processes that have ended (each leaves its one file)."""
    import glob
    for f in glob.glob(os.path.join(_DIR, 'fuzz_scenario_input.*.scn')):
        try:
            os.kill(int(f.split('.')[-2]), 0)
        except (ValueError, ProcessLookupError):
            os.remove(f)
        except PermissionError:
            pass


def main():
    os.makedirs(_DIR, exist_ok=True)
    _remove_stale_inputs()
    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()


if __name__ == '__main__':
    main()
