"""tools/contact-timeline: a contact encounter of a field run, period by period (issue 17):
what the sim measured and what the firmware did in the milliseconds around an impact.

For the encounter chosen (--encounter K, the K-th of summary.json's contact_encounters, 1 by
default) the table has one row per control period from --before periods before its start to
--after periods after it: the time (ms from the encounter's start), the sim's truth contact
force (N, the largest over the period's physics steps), the joint rates (rad/s), the motor
torques the drives measured (N m), the torques the firmware commanded in answer to that state
(N m), the firmware's mode and its external-torque estimate tau^ (N m). The command answering
state k acts from period k + 1 on (the sim's one period of command delay) through the drives'
0.3 ms current loop, so a command shows in the measured motor torque two rows later.
"""
import argparse
import json
import os
import sys

import numpy as np

from hctools import encounters, logread

MODES = {0: 'IDLE', 1: 'TRACKING', 2: 'CONTACT', 3: 'AT_GOAL', 4: 'NO_PATH', 5: 'SAFE_STOP'}


def rows(rl, t_start_s, before, after):
    """The table's rows (dicts) around t_start_s."""
    st, c = rl.state, rl.command
    seq = np.asarray(st['seq'])
    _, first = np.unique(seq, return_index=True)
    t = np.asarray(st['utime'])[first] / 1e6
    ss = np.asarray(c['state_seq'])
    cmd_of = {}
    for k, s in enumerate(ss):
        cmd_of.setdefault(int(s), k)          # the first command answering each state
    i0 = int(np.searchsorted(t, t_start_s - 1e-9))
    out = []
    for i in range(max(0, i0 - before), min(len(first), i0 + after + 1)):
        j = first[i]
        k = cmd_of.get(int(seq[j]))
        out.append({'t_ms': round((t[i] - t_start_s) * 1e3, 3),
                    'force_N': float(st['truth_contact_force'][j]),
                    'theta_dot': [float(x) for x in st['theta_dot'][j]],
                    'tau_motor': [float(x) for x in st['tau_motor'][j]],
                    'tau_cmd': None if k is None else [float(x) for x in c['tau'][k]],
                    'mode': None if k is None else MODES.get(int(c['mode'][k]), str(int(c['mode'][k]))),
                    'tau_ext_hat': None if k is None else [float(x) for x in c['tau_ext_hat'][k]]})
    return out


def table(rs):
    pair = lambda v, f: '-' if v is None else ', '.join(format(x, f) for x in v)
    lines = ['| t ms | force N | theta_dot rad/s | tau measured N m | tau commanded N m | mode | tau^ N m |',
             '|---|---|---|---|---|---|---|']
    for r in rs:
        lines.append(f"| {r['t_ms']:+.0f} | {r['force_N']:.1f} | {pair(r['theta_dot'], '+.3f')} | "
                     f"{pair(r['tau_motor'], '+.1f')} | {pair(r['tau_cmd'], '+.1f')} | {r['mode'] or '-'} | "
                     f"{pair(r['tau_ext_hat'], '+.1f')} |")
    return '\n'.join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/contact-timeline', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('run', help="a run's folder (with run.lcmlog and summary.json)")
    ap.add_argument('--encounter', type=int, default=1, help='which encounter, from 1 (default 1)')
    ap.add_argument('--before', type=int, default=2, help='periods before its start (default 2)')
    ap.add_argument('--after', type=int, default=12, help='periods after its start (default 12)')
    a = ap.parse_args(argv)
    log, summ = os.path.join(a.run, 'run.lcmlog'), os.path.join(a.run, 'summary.json')
    for p in (log, summ):
        if not os.path.exists(p):
            print(f'contact-timeline: {p}: no such file (give a folder tools/run wrote)', file=sys.stderr)
            return 2
    if a.before < 0 or a.after < 0:
        print('contact-timeline: --before and --after must be at least 0', file=sys.stderr)
        return 2
    with open(summ) as fh:
        enc = json.load(fh).get('contact_encounters') or []
    if not 1 <= a.encounter <= len(enc):
        print(f'contact-timeline: --encounter {a.encounter}: the run has {len(enc)} encounter(s)',
              file=sys.stderr)
        return 2
    e = enc[a.encounter - 1]
    rl = logread.read_log(log)
    if encounters.periods(rl) is None:
        print(f'contact-timeline: {log}: the log has no ground-truth contact columns', file=sys.stderr)
        return 2
    print(f"encounter {a.encounter} of {len(enc)}: t = {e['t_start_s']:.3f}-{e['t_end_s']:.3f} s, "
          f"peak {e['peak_force_N']:.1f} N, {e['separations']} separation(s)")
    print(table(rows(rl, e['t_start_s'], a.before, a.after)))
    return 0
