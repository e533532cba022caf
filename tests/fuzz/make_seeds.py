#!/usr/bin/env python3
"""Writes the checked-in seed corpora tests/fuzz/corpus/<harness>/ (small files; run again
after a type or a scenario changes: .venv/bin/python tests/fuzz/make_seeds.py). Seeds are
valid inputs the processes really see (encoded messages, the argv tools/run builds for every
scenario, the example maps and scenario files); regression seeds of findings (regress-*) are
kept as they are."""
import glob
import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
sys.path.insert(0, os.path.join(ROOT, 'build', 'gen', 'python'))
sys.path.insert(0, os.path.join(ROOT, 'tools'))
from hc import (arm_command_t, arm_state_t, operator_stop_t, sim_control_t,  # noqa: E402
                wrist_config_t)
from hctools import scenario, signing  # noqa: E402

# fuzz_operator_stop's fixed key (bytes 0..31), so a seed carries a valid signature
FUZZ_KEY = signing.BusKey(bytes(range(32)))

CORPUS = os.path.join(ROOT, 'tests', 'fuzz', 'corpus')
URL = 'udpm://239.255.76.67:7667?ttl=0'


def put(harness, name, data):
    d = os.path.join(CORPUS, harness)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), 'wb') as fh:
        fh.write(data if isinstance(data, bytes) else data.encode())


def main():
    for d in glob.glob(os.path.join(CORPUS, '*')):
        for f in glob.glob(os.path.join(d, 'seed-*')):
            os.remove(f)
    s = arm_state_t()
    put('fuzz_arm_state', 'seed-zero', s.encode())
    s.utime, s.seq, s.theta, s.theta_dot = 1000, 1, [0.1, 1.2], [0.5, -0.25]
    s.wrench, s.tau_ext = [1.0, -2.0, 0.0, 0.0, 0.0, 0.5], [0.01, -0.02]
    s.tau_motor, s.truth_contact_force, s.truth_contact = [3.5, -1.25], 12.5, 1
    put('fuzz_arm_state', 'seed-typical', s.encode())
    s.theta = [float('nan'), 1e300]
    put('fuzz_arm_state', 'seed-nan-huge', s.encode())
    c = arm_command_t()
    put('fuzz_arm_command', 'seed-zero', c.encode())
    c.seq, c.state_seq, c.tau, c.mode, c.tick_us = 5, 4, [12.5, -3.0], 1, 90
    put('fuzz_arm_command', 'seed-typical', c.encode())
    for cmd in range(6):
        m = sim_control_t()
        m.seq, m.command, m.scenario = cmd, cmd, '' if cmd % 2 else 'free_space'
        put('fuzz_sim_control', f'seed-cmd{cmd}', m.encode())
    m = sim_control_t()       # signed layout, string length 2 GiB: refused before decoding
    m.command, m.scenario = sim_control_t.CMD_QUIT, 'x' * 8
    huge = bytearray(m.encode())
    huge[25:29] = (0x7fffffff).to_bytes(4, 'big')
    put('fuzz_sim_control', 'seed-huge-length', bytes(huge))
    o = operator_stop_t()
    put('fuzz_operator_stop', 'seed-unsigned', o.encode())
    o.utime, o.seq = 1700000000000000, 3
    put('fuzz_operator_stop', 'seed-signed', signing.seal(FUZZ_KEY, 'OPERATOR_STOP', o.encode(),
                                                         signing.now_counter()))
    put('fuzz_operator_stop', 'seed-other-channel',
        signing.seal(FUZZ_KEY, 'SIM_CONTROL', o.encode(), signing.now_counter()))
    w = wrist_config_t()
    put('fuzz_wrist_config', 'seed-zero', w.encode())
    w.seq, w.n, w.own = 1, 6, [0.1] * 6
    w.parallel = [[0.01 * (i + k) for k in range(6)] for i in range(6)]
    put('fuzz_wrist_config', 'seed-typical', w.encode())
    names = sorted(os.path.basename(p)[:-4] for p in glob.glob(os.path.join(ROOT, 'scenarios',
                                                                            '*.scn')))
    for n in names:
        sc = scenario.load(n)
        put('fuzz_hal_args', f'seed-{n}', '\n'.join(sc.firmware_argv('firmware', URL)[1:]))
        put('fuzz_sim_args', f'seed-{n}', '\n'.join(sc.sim_argv('sim', URL)[1:]))
        with open(os.path.join(ROOT, 'scenarios', n + '.scn'), 'rb') as fh:
            put('fuzz_scenario', f'seed-{n}', fh.read())
    put('fuzz_hal_args', 'seed-help', '--help')
    put('fuzz_sim_args', 'seed-help', '--help')
    for m in ('maze', 'no_path', 'two_goals', 'k_effect', 'arm_box'):
        with open(os.path.join(ROOT, 'maps', m + '.map'), 'rb') as fh:
            put('fuzz_map', f'seed-{m}', fh.read())
    put('fuzz_map', 'seed-tiny', 'S.G\n.#.\r\n...\n\n')
    put('fuzz_map', 'seed-one', 'G')


if __name__ == '__main__':
    main()
