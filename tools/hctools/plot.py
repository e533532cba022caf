"""Plots of one run from its LCM log: PNGs next to summary.json.

joints.png          commanded (theta_d) vs actual joint angles, both joints, the waypoints
tracking_error.png  theta_d - theta of each command against the state it answered
torques.png         commanded torque vs torque the sim applied, the firmware's and the
                    motors' torque limits
wrench.png          the sensed end-point wrench (ARM_STATE.wrench): forces and torques
m3_ticks.png        target m3 only, in place of timing.png: the board's instructions per
                    tick (plot_m3.py)
timing.png          per-tick duration histogram and over time, cumulative deadline misses
                    (realtime: ARM_COMMAND.tick_us of every tick; lockstep, where tick_us
                    is 0 on the wire: the firmware's own histogram of every tick from
                    firmware.log)
Every plot over simulated time shades the firmware's mode (each mode its colour, in the
legend); timing.png is over wall time.
workspace.png       end-point path (actual and commanded) with the arm drawn at a few instants
wrist.png           passive wrist runs only: the six leg forces and velocities (WRIST_STATE)
contact_force.png, wall_path.png, bound.png   wall runs only (plot_contact.py; needs the
                    run's summary.json next to the log)
harmonic.png, harmonic.gif   field runs only (plot_harmonic.py: workspace and c-space with the
                    firmware's field, the paper's two-pane figure, a time pane of the contact
                    encounters under it, and its animation)
"""
import os

import numpy as np

plt = None     # matplotlib.pyplot, imported by _pyplot() when a plot is drawn (a fast --help)

from . import kin, logread  # noqa: E402
from .kin import ARM_L1 as L1, ARM_L2 as L2  # noqa: E402  m, the firmware's links
from . import plot_common  # noqa: E402
from .plot_common import MODE_COLORS, _save, _shade_modes, report_progress  # noqa: E402,F401

JOINTS = ('joint 1 ($\\theta_1$)', 'joint 3 ($\\theta_3$)')


def fk(theta):
    elbow, tip = kin.fk(theta[:, 0], theta[:, 1], np)
    return np.stack(elbow, axis=1), np.stack(tip, axis=1)


def _pyplot():
    global plt
    plt = plot_common._pyplot()
    return plt


def plot_run(outdir, rl=None, title=None, progress=None):
    """Writes the PNGs into outdir (reads outdir/run.lcmlog unless rl is given); returns paths.
    progress: called as each file is written (see plot_common.saved())."""
    report_progress(progress)
    try:
        return _plot_run(outdir, rl, title)
    finally:
        report_progress(None)


def _plot_run(outdir, rl, title):
    _pyplot()
    if rl is None:
        rl = logread.read_log(os.path.join(outdir, 'run.lcmlog'))
    title = title or os.path.basename(os.path.normpath(outdir))
    st, cm = rl.state, rl.command
    summary = {}
    summary_path = os.path.join(outdir, 'summary.json')
    if os.path.isfile(summary_path):
        import json
        with open(summary_path) as fh:
            summary = json.load(fh)
    vals = summary.get('scenario_values', {})
    files = []
    tr = logread.tracking(rl)
    ts = st['utime'] / 1e6
    if tr is not None:
        tc = tr['t']
        ci = tr['ci']
        mode_c = cm['mode'][ci]
    else:
        tc, ci, mode_c = np.zeros(0), np.zeros(0, dtype=int), np.zeros(0, dtype=int)

    # joints
    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j, ax in enumerate(axs):
        ax.plot(ts, st['theta'][:, j], label='actual $\\theta$ (ARM_STATE)', lw=1.4)
        if len(ci):
            ax.plot(tc, cm['theta_d'][ci, j], '--', label='commanded $\\theta_d$ (ARM_COMMAND)',
                    lw=1.2)
        for k, (tw_, q) in enumerate(_waypoints(vals)):
            ax.plot([tw_], [q[j]], 'kD', ms=5, label='waypoint (reached at rest)' if k == 0
                    else None)
        _shade_modes(ax, tc, mode_c)
        ax.set_ylabel(f'{JOINTS[j]} [rad]')
        ax.grid(alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    axs[-1].set_xlabel('simulated time [s]')
    axs[0].set_title(f'{title}: joint angles, commanded vs actual')
    files.append(_save(fig, os.path.join(outdir, 'joints.png')))

    # tracking error
    fig, ax = plt.subplots(figsize=(9, 4))
    if tr is not None:
        for j in range(2):
            ax.plot(tc, 1e3 * tr['err'][:, j], label=f'{JOINTS[j]}', lw=1.0)
        _shade_modes(ax, tc, mode_c)
    ax.set_xlabel('simulated time [s]')
    ax.set_ylabel('$\\theta_d - \\theta$ [mrad]')
    ax.set_title(f'{title}: tracking error (command vs the state it answered)')
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    files.append(_save(fig, os.path.join(outdir, 'tracking_error.png')))

    # torques
    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j, ax in enumerate(axs):
        if len(ci):
            ax.plot(tc, cm['tau'][ci, j], label='commanded $\\tau$ (ARM_COMMAND)', lw=1.2)
        ax.plot(ts, st['tau_applied'][:, j], '--', label='applied (ARM_STATE.tau_applied)',
                lw=1.0)
        ylim = ax.get_ylim()
        far = False
        for key, style, what in (('tau_max', ':', 'firmware limit tau_max'),
                                 ('sim_tau_max', '-.', 'motor limit sim_tau_max')):
            lim = _pair(vals.get(key))
            if lim is not None:
                # a limit far beyond the torques stays off the axis (named in the legend)
                off = lim[j] > 3 * max(abs(ylim[0]), abs(ylim[1]))
                far = far or off
                ax.axhline(lim[j], color='k', ls=style, lw=0.8,
                           label=f'{what} $\\pm${lim[j]:g} N m' + (' (off scale)' if off else ''))
                ax.axhline(-lim[j], color='k', ls=style, lw=0.8)
        if far:
            ax.set_ylim(ylim)
        _shade_modes(ax, tc, mode_c)
        ax.set_ylabel(f'{JOINTS[j]} [N m]')
        ax.grid(alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    axs[-1].set_xlabel('simulated time [s]')
    axs[0].set_title(f'{title}: joint torques, commanded vs applied')
    files.append(_save(fig, os.path.join(outdir, 'torques.png')))

    # wrench
    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    w = st['wrench']
    if len(w):
        for k, n in enumerate(('$f_x$', '$f_y$', '$f_z$')):
            axs[0].plot(ts, w[:, k], lw=0.8, label=n)
        for k, n in enumerate(('$\\tau_x$', '$\\tau_y$', '$\\tau_z$')):
            axs[1].plot(ts, w[:, 3 + k], lw=0.8, label=n)
    for ax in axs:
        _shade_modes(ax, tc, mode_c)
        ax.grid(alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    axs[0].set_ylabel('force [N]')
    axs[1].set_ylabel('torque [N m]')
    axs[-1].set_xlabel('simulated time [s]')
    axs[0].set_title(f'{title}: sensed end-point wrench (ARM_STATE.wrench, world frame)')
    files.append(_save(fig, os.path.join(outdir, 'wrench.png')))

    # timing (target m3: the board's instructions per tick instead, plot_m3.py)
    if summary.get('target') == 'm3':
        from .plot_m3 import plot_m3
        path = plot_m3(outdir, summary, title)
        if path:
            files.append(path)
    else:
        files.append(_plot_timing(outdir, rl, title, summary.get('clock')))

    # workspace
    fig, ax = plt.subplots(figsize=(7, 7))
    ok = np.isfinite(st['theta']).all(axis=1)
    th = st['theta'][ok]
    if len(th):
        elbow, tip = fk(th)
        ep = st['endpoint'][ok]
        off = np.zeros(2)
        if np.isfinite(ep).all() and np.abs(ep).sum() > 0:
            d = ep - tip
            if np.std(d, axis=0).max() < 1e-3:      # same kinematics, maybe another base
                off = d.mean(axis=0)
            ax.plot(ep[:, 0], ep[:, 1], lw=1.6, label='end point (ARM_STATE.endpoint)')
        else:
            ax.plot(tip[:, 0] + off[0], tip[:, 1] + off[1], lw=1.6,
                    label='end point (forward kinematics of $\\theta$)')
        if len(ci):
            okd = np.isfinite(cm['theta_d'][ci]).all(axis=1)
            _, tipd = fk(cm['theta_d'][ci][okd])
            ax.plot(tipd[:, 0] + off[0], tipd[:, 1] + off[1], '--', lw=1.0,
                    label='commanded (forward kinematics of $\\theta_d$)')
        idx = np.linspace(0, len(th) - 1, 6).astype(int)
        cmap = plt.get_cmap('viridis')
        tsok = ts[ok]
        for n, i in enumerate(idx):
            c = cmap(n / max(1, len(idx) - 1))
            xs = [off[0], elbow[i, 0] + off[0], tip[i, 0] + off[0]]
            ys = [off[1], elbow[i, 1] + off[1], tip[i, 1] + off[1]]
            ax.plot(xs, ys, '-o', color=c, lw=3, ms=5, alpha=0.8, label=f'arm at t = {tsok[i]:.1f} s')
        ax.plot([off[0]], [off[1]], 'ks', ms=8)
    reach = L1 + L2
    circ = np.linspace(0, 2 * np.pi, 200)
    ax.plot(reach * np.cos(circ), reach * np.sin(circ), ':', color='grey', lw=0.8,
            label=f'reach {reach:.2f} m')
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title(f'{title}: end-point path in the workspace')
    ax.grid(alpha=0.3)
    ax.legend(loc='lower left', fontsize=7)
    files.append(_save(fig, os.path.join(outdir, 'workspace.png')))
    if summary:
        from . import plot_contact
        files += plot_contact.plot_contact(outdir, rl, summary, title)
        if rl.field:
            from . import plot_harmonic
            files += plot_harmonic.plot_harmonic(outdir, rl, summary, title)
    if rl.wrist_state:
        files.append(_plot_wrist(outdir, rl, title))
    return files


def _plot_timing(outdir, rl, title, clock=None):
    """timing.png: tick durations (histogram, over time) and the deadline misses (a run
    without any says so in words instead of an empty axis)."""
    import textwrap
    st, cm = rl.state, rl.command
    fig, axs = plt.subplots(1, 3, figsize=(13, 4.4))
    tick = cm['tick_us']
    t0 = min([x[0] for x in (cm['t_log'], st['t_log']) if len(x)] or [0])
    tw = (cm['t_log'] - t0) / 1e6
    period = rl.ctrl_status[-1].tick_period_us if rl.ctrl_status else 0
    tsw = (np.array(rl.ctrl_status_t_log, dtype=float) - t0) / 1e6
    src = 'ARM_COMMAND.tick_us, every tick'
    hist_src = f'{len(tick)} ticks, ARM_COMMAND.tick_us'
    hist = None               # (us, count) of every tick
    if len(tick) and (tick > 0).any():
        hist = np.unique(tick, return_counts=True)
    else:
        # lockstep: tick_us is 0 on the wire (bit-identical logs); every tick's duration is in
        # the firmware's histogram (firmware.log), the over-time panel samples the status
        hist = firmware_histogram(os.path.join(outdir, 'firmware.log'))
        hist_src = (f'{int(hist[1].sum())} ticks, firmware.log histogram; '
                    f'ticks of 2000 us or more in the last bin' if hist is not None
                    else 'no per-tick durations (no firmware.log)')
        tick = np.array([s.last_tick_us for s in rl.ctrl_status]) if rl.ctrl_status else \
            np.zeros(0)
        tw = tsw
        src = 'CONTROLLER_STATUS.last_tick_us, one sample per status message'
    if hist is not None and len(hist[0]):
        us, cnt = hist
        top = max(int(us.max()), period, 1) * 1.05
        axs[0].hist(us, bins=np.linspace(0, top, 100), weights=cnt, color='#1f77b4',
                    label=f'ticks per {top / 99:.0f} us bin')
        axs[0].set_yscale('log')
    if len(tick):
        axs[1].plot(tw, tick, '.', ms=2, label='tick duration')
    if rl.ctrl_status:
        axs[1].plot(tsw, [s.max_tick_us for s in rl.ctrl_status], '-', color='#ff7f0e', lw=1,
                    label='max so far')
        axs[0].axvline(period, color='r', ls='--', lw=1, label=f'period {period} us')
        axs[1].axhline(period, color='r', ls='--', lw=1, label=f'period {period} us')
        for ax in axs[:2]:
            ax.legend(fontsize=8)
    misses = [s.deadline_misses for s in rl.ctrl_status]
    if misses and max(misses) > 0:
        axs[2].step(tsw, misses, where='post', label='deadline misses so far')
        axs[2].legend(fontsize=8)
        axs[2].set_xlabel('wall time since start [s]')
        axs[2].set_ylabel('deadline misses (cumulative)')
        axs[2].grid(alpha=0.3)
    else:
        # nothing to draw: say so instead of a flat line on a -0.04..0.04 axis
        ticks = rl.ctrl_status[-1].tick if rl.ctrl_status else 0
        why = ('\n\nlockstep: the firmware ticks once per\nARM_STATE, it has no deadline to miss'
               if clock == 'lockstep' else '')
        axs[2].axis('off')
        axs[2].text(0.5, 0.5, (f'no deadline misses\nin {ticks} ticks' if rl.ctrl_status else
                               'no CONTROLLER_STATUS in the log') + why,
                    ha='center', va='center', fontsize=11, transform=axs[2].transAxes)
    wrap = lambda t: '\n'.join(textwrap.wrap(t, 48))
    axs[0].set_xlabel('tick duration [us]')
    axs[0].set_ylabel('ticks')
    axs[0].set_title(wrap(f'tick duration histogram ({hist_src})'), fontsize=8)
    axs[1].set_xlabel('wall time since start [s]')
    axs[1].set_ylabel('tick duration [us]')
    axs[1].set_title(wrap(f'tick duration over time ({src})'), fontsize=8)
    axs[2].set_title('deadline misses (CONTROLLER_STATUS)', fontsize=8)
    for ax in axs[:2]:
        ax.grid(alpha=0.3)
    fig.suptitle(f'{title}: firmware tick timing')
    return _save(fig, os.path.join(outdir, 'timing.png'))


def _plot_wrist(outdir, rl, title):
    """wrist.png: the passive wrist's six leg forces and leg velocities (WRIST_STATE)."""
    ws = rl.wrist_state
    t = np.array([m.utime for m in ws]) / 1e6
    f = np.array([m.leg_force for m in ws])
    v = np.array([m.leg_velocity for m in ws])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i in range(6):
        a1.plot(t, f[:, i], lw=1, label=f'leg {i + 1}')
        a2.plot(t, v[:, i] * 1e3, lw=1, label=f'leg {i + 1}')
    tr = logread.tracking(rl)
    a1.set_ylabel('leg force [N]')
    a1.set_title(f'{title}: passive wrist, leg forces and velocities (WRIST_STATE)')
    a2.set_ylabel('leg velocity [mm/s]')
    a2.set_xlabel('simulated time [s]')
    for a in (a1, a2):
        if tr is not None:
            _shade_modes(a, tr['t'], rl.command['mode'][tr['ci']])
        a.grid(alpha=0.3)
        a.legend(fontsize=7, ncol=4, loc='upper right')
    return _save(fig, os.path.join(outdir, 'wrist.png'))


def _pair(text):
    try:
        a, b = (float(x) for x in text.split(','))
        return a, b
    except (AttributeError, ValueError):
        return None


def _waypoints(vals):
    """[(time reached, (q1, q3))] of a joint-waypoint run (none with a wall or in field mode,
    where the waypoints key is not used)."""
    if vals.get('wall_position', 'off') != 'off' or not vals.get('waypoints'):
        return []
    if vals.get('goal') or vals.get('goal_ws'):
        return []
    out, t = [], 0.0
    try:
        for i, w in enumerate(vals['waypoints'].split(';')):
            q1, q3, dur = (float(x) for x in w.split(','))
            t += dur if i else 0.0
            out.append((t, (q1, q3)))
    except ValueError:
        return []
    return out


def firmware_histogram(path):
    """(us, count) arrays from the firmware's exit line 'tick histogram us:count ...', or None."""
    try:
        with open(path, errors='replace') as fh:
            lines = [x for x in fh if 'tick histogram us:count' in x]
    except OSError:
        return None
    if not lines:
        return None
    pairs = [p.split(':') for p in lines[-1].split('us:count', 1)[1].split()]
    try:
        us = np.array([int(a) for a, _ in pairs])
        cnt = np.array([int(b) for _, b in pairs])
    except ValueError:
        return None
    return us, cnt


def main(argv=None):
    import argparse
    import sys
    ap = argparse.ArgumentParser(prog='tools/plot', description='PNG plots of a run from its '
                                 'LCM log, written next to summary.json')
    ap.add_argument('path', help='a run folder (with run.lcmlog) or an LCM log file')
    ap.add_argument('--out', help='folder for the PNGs (default: the run folder / the log\'s folder)')
    a = ap.parse_args(argv)
    if os.path.isdir(a.path):
        log = os.path.join(a.path, 'run.lcmlog')
        outdir = a.out or a.path
    else:
        log = a.path
        outdir = a.out or os.path.dirname(os.path.abspath(a.path))
    if not os.path.isfile(log):
        print(f'plot: error: no LCM log at {log}', file=sys.stderr)
        return 2
    os.makedirs(outdir, exist_ok=True)
    rl = logread.read_log(log)
    if not rl.counts:
        print(f'plot: error: {log} holds no messages', file=sys.stderr)
        return 1
    plot_run(outdir, rl, title=os.path.basename(os.path.normpath(
        a.path if os.path.isdir(a.path) else os.path.dirname(os.path.abspath(a.path)))),
        progress=lambda f, sec, fr=None: print(f if fr is None else
                                               f'{f}: frame {fr[0]} of {fr[1]} ...', flush=True))
    return 0
