#!/usr/bin/env python3
"""The collision reflex over the approach speed: peak contact force with the reflex on and off
beside the passive impact estimate v sqrt(k m), from two tools/sweep runs of the same scenario
over `speed` (docs/contact_sensing.md).

Usage: plot_reflex.py SWEEP_ON SWEEP_OFF OUT.png

SWEEP_ON, SWEEP_OFF: the folders (or sweep.json files) of `tools/sweep SCENARIO speed=a:b:n
reflex=on ...` and of the same with reflex=off. Per point: the first impact's peak (the first
of summary.json's contact_encounters: the impact from free motion, the one the passive estimate
describes and the reflex alone decides), the run's peak_contact_force_N (the sim's ground truth,
the largest over all its encounters: later ones come from the arm's own following and
re-approaches) and whether it reached the goal (hollow marker if not). The passive estimate, per point of the reflex-off
sweep: the first physical contact of its log (ARM_STATE.truth_contact), the end point's speed v
in the state before it (J theta_dot) and the arm's effective mass along that velocity,
m = 1 / (u^T J M^-1 J^T u) (M of the firmware's model, arm.h's parameters; the plant's differ by a
few %), k the scenario's obstacle_stiffness: v sqrt(k m) is the peak of a mass m running at v
into a spring k with nothing else acting (an estimate: the contact point is not always the end
point, and the link shell is in series). A table of the points goes to stdout.
"""
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hctools import kin  # noqa: E402  the one copy of the arm's kinematics


def load(path):
    f = os.path.join(path, 'sweep.json') if os.path.isdir(path) else path
    with open(f) as fh:
        return json.load(fh)


def passive_estimate(point, np, logread):
    """v sqrt(k m) at the first contact of the point's log, or None."""
    s = point.get('summary') or {}
    log = s.get('log_file')
    k = float((s.get('scenario_values') or {}).get('obstacle_stiffness', 5e4))
    if not log or not os.path.exists(log):
        return None
    st = logread.read_log(log).state
    idx = np.flatnonzero(np.asarray(st['truth_contact']) != 0)
    if not len(idx) or idx[0] == 0:
        return None
    th, w = st['theta'][idx[0] - 1], st['theta_dot'][idx[0] - 1]
    t1, t3 = th
    J = np.array(kin.jacobian(t1, t3))
    M = np.array(kin.mass(t3))
    v = J @ w
    speed = float(np.hypot(*v))
    if speed <= 0:
        return None
    u = v / speed
    m_eff = 1.0 / float(u @ J @ np.linalg.solve(M, J.T) @ u)
    return speed * math.sqrt(k * m_eff), speed, m_eff


def main(argv):
    if argv[1:] in (['-h'], ['--help']):
        print(__doc__)
        return 0
    if len(argv) != 4:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        on, off = load(argv[1]), load(argv[2])
    except (OSError, ValueError) as e:
        print(f'plot_reflex.py: {e}', file=sys.stderr)
        return 2
    import numpy as np
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from hctools import logread

    def series(sw):
        out = []
        for p in sw['points']:
            s = p.get('summary') or {}
            enc = s.get('contact_encounters') or []
            out.append((p['values']['speed'], s.get('peak_contact_force_N'), bool(p.get('ok')),
                        enc[0]['peak_force_N'] if enc else None))
        return sorted(out)
    s_on, s_off = series(on), series(off)
    est = [(p['values']['speed'], passive_estimate(p, np, logread)) for p in off['points']]
    est = sorted((sp, e) for sp, e in est if e is not None)
    print('| speed rad/s | first impact, reflex on N | first impact, reflex off N | reduction | '
          'run peak, reflex on N | run peak, reflex off N | v at contact m/s | m_eff kg | v sqrt(k m) N |')
    print('|---|---|---|---|---|---|---|---|---|')
    e_of = dict(est)
    f1 = lambda x: '-' if x is None else f'{x:.1f}'
    for (sp, pon, okon, fon), (_, poff, okoff, foff) in zip(s_on, s_off):
        red = f'{100 * (1 - fon / foff):.0f} %' if fon and foff else '-'
        e = e_of.get(sp)
        print(f"| {sp:g} | {f1(fon)} | {f1(foff)} | {red} | {f1(pon)}{'' if okon else ' (goal not reached)'} | "
              f"{f1(poff)}{'' if okoff else ' (goal not reached)'} | "
              + (f"{e[1]:.3f} | {e[2]:.2f} | {e[0]:.1f} |" if e else "- | - | - |"))
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for ser, colour, label in ((s_on, 'tab:blue', 'reflex on'), (s_off, 'tab:red', 'reflex off')):
        x = [a for a, _, _, f in ser if f is not None]
        y = [f for _, _, _, f in ser if f is not None]
        ax.plot(x, y, '-', color=colour, label=f'first impact, {label}')
        x = [a for a, b, _, _ in ser if b is not None]
        y = [b for _, b, _, _ in ser if b is not None]
        ax.plot(x, y, ':', color=colour, label=f'largest peak of the run, {label}')
        for a, b, ok, f in ser:
            for v in (b, f):
                if v is not None:
                    ax.plot(a, v, 'o', color=colour, mfc=colour if ok else 'white')
    if est:
        ax.plot([a for a, _ in est], [e[0] for _, e in est], 'k--',
                label='passive impact v sqrt(k m), first contact (estimate)')
    ax.plot([], [], 'o', color='grey', mfc='white', label='goal not reached')
    ax.set_xlabel('speed (scenario key, joint-space rad/s)')
    ax.set_ylabel('peak contact force (N, sim ground truth)')
    ax.set_title(f"{on.get('scenario', '')}: the collision reflex over the approach speed")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    fig.tight_layout()
    fig.savefig(argv[3], dpi=110)
    print(f'plot: {argv[3]}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
