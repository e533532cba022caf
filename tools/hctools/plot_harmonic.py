"""Field runs (harmonic velocity control): the two-pane figure of Connolly & Grupen (1992),
Figs. 15-19, and an animation of the run, from the run's LCM log.

harmonic.png   left: the workspace with the obstacles (the map's grey, hidden ones red and
               hatched: the controller's map lacks them), the goal, the arm at intervals
               (coloured by the instant, on a colour bar) and the end-point path (blue
               streamline following, orange equipotential following);
               right: the c-space of (theta1, theta3) in rad with the firmware's field as it was
               at the end of the run (from the last HARMONIC_FIELD): obstacle cells grey, goal
               cells black, cells learned from contact red with a circle (Fig. 19), free cells
               without a path dark; equipotentials as contours, streamlines of -grad phi thin,
               the joint path thick. Every mark is in the legend under its pane.
               below, over simulated time: the contact force on the arm (the sim's ground
               truth, ARM_STATE.truth_contact_force) and the norm of the external joint
               torques the firmware used (ARM_COMMAND.tau_ext_hat), the firmware's mode shaded,
               each contact encounter (encounters.py) a hatched span.
harmonic.gif   the same two panes over time (one frame per 0.25 s of simulated time, at most
               40 frames), the field as last published before each frame.
"""
import os

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from .kin import ARM_L1 as L1, ARM_L2 as L2, fk  # noqa: E402

CELL_COLORS = ['white', '#b0b0b0', 'black', '#d62728', '#505050']   # free obstacle goal learned no-path
# the legend's name of each cell class (harmonic_field_t.CELL_*)
CELL_NAMES = ['free cell (white)',
              'obstacle cell: map, joint limits, singular band |det J| small (light grey)',
              'goal cell (black)', 'learned from contact (red, circled)',
              'free, no path to the goal: cut off by obstacle cells (dark grey)']
EQUI_COLOR, STREAM_COLOR = '#2ca02c', '#1f77b4'


def _boxes(text):
    out = []
    for item in (text or '').split(';'):
        item = item.strip()
        if item:
            out.append([float(x) for x in item.split(',')])
    return out


def _arm_points(t1, t3):
    e, p = fk(t1, t3, np)
    return np.array(e), np.array(p)


def _field_arrays(f):
    cells = np.array(f.cell, dtype=int).reshape(f.rows, f.cols)
    phi = np.array(f.phi, dtype=float).reshape(f.rows, f.cols)
    return cells, phi


def _axes_c(f):
    lo, hi = f.theta_lo, f.theta_hi
    x = lo[0] + (np.arange(f.cols) + 0.5) * (hi[0] - lo[0]) / f.cols
    y = lo[1] + (np.arange(f.rows) + 0.5) * (hi[1] - lo[1]) / f.rows
    return x, y


def _break_wraps(a):
    """NaN between samples that jump by more than pi (theta1 across +-pi)."""
    a = np.array(a, dtype=float)
    if len(a) < 2:
        return a
    jump = np.flatnonzero(np.abs(np.diff(a[:, 0])) > np.pi) + 1
    return np.insert(a, jump, np.nan, axis=0)


def _draw_cspace(ax, f, th, mode, upto=None, streams=True):
    cells, phi = _field_arrays(f)
    x, y = _axes_c(f)
    lo, hi = f.theta_lo, f.theta_hi
    ext = (lo[0], hi[0], lo[1], hi[1])
    ax.imshow(cells, origin='lower', extent=ext, cmap=ListedColormap(CELL_COLORS), vmin=0,
              vmax=4, interpolation='nearest', aspect='auto')
    free = cells == 0
    if free.sum() > 4:
        vals = phi[free]
        levels = np.unique(np.quantile(vals, np.linspace(0.05, 0.95, 12)))
        if len(levels) > 1:
            ax.contour(x, y, np.where(free | (cells == 2), phi, np.nan), levels=levels,
                       colors=EQUI_COLOR, linewidths=0.6, alpha=0.8)
        if streams:
            gy, gx = np.gradient(np.where(free | (cells == 2), phi, 1.0))
            n = np.hypot(gx, gy)
            n[n == 0] = 1
            u, v = -gx / n, -gy / n
            u[~free] = np.nan
            v[~free] = np.nan
            try:
                ax.streamplot(x, y, u, v, density=0.7, color=STREAM_COLOR, linewidth=0.4,
                              arrowsize=0.5)
            except ValueError:
                pass
    for i in f.learned:
        r, c = divmod(int(i), f.cols)
        ax.add_patch(Circle((x[c], y[r]), radius=0.9 * (hi[0] - lo[0]) / f.cols, fill=False,
                            color='#d62728', lw=1.0))
    k = len(th) if upto is None else upto
    if k > 1:
        p = _break_wraps(th[:k])
        ax.plot(p[:, 0], p[:, 1], color='#ff7f0e', lw=2.0, label='joint path')
        ct = np.flatnonzero(mode[:k] == 2)
        if len(ct):
            ax.plot(th[ct, 0], th[ct, 1], '.', color='#d62728', ms=2, label='equipotential following')
    if len(th):
        ax.plot(th[0, 0], th[0, 1], 'o', color='#ff7f0e', mec='k', ms=7, label='start')
        ax.plot(th[k - 1, 0], th[k - 1, 1], 's', color='yellow', mec='k', ms=6,
                label='end of the run' if upto is None else 'now')
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(r'$\theta_1$ [rad]')
    ax.set_ylabel(r'$\theta_3$ [rad]')
    sec = ax.secondary_xaxis('top', functions=(lambda t: (t - lo[0]) / (hi[0] - lo[0]) * f.cols,
                                               lambda c: lo[0] + c / f.cols * (hi[0] - lo[0])))
    sec.set_xlabel('cell', fontsize=7)
    sec.tick_params(labelsize=6)


def _cspace_legend(ax, f, streams=True):
    """Every mark of the c-space pane: the cell classes present, the field's lines, the path's
    marks (from the pane's labelled artists), outside the axes below them."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    cells, _ = _field_arrays(f)
    present = set(np.unique(cells).tolist())
    hs, ls = ax.get_legend_handles_labels()
    extra = []
    for v in (1, 2, 4):
        if v in present:
            extra.append((Patch(facecolor=CELL_COLORS[v], edgecolor='k', lw=0.5), CELL_NAMES[v]))
    if len(f.learned) or 3 in present:
        extra.append(((Line2D([], [], ls='', marker='s', ms=5, mfc='#d62728', mec='#d62728'),
                       Line2D([], [], ls='', marker='o', ms=10, mfc='none', mec='#d62728')),
                      CELL_NAMES[3]))
    if (cells == 0).sum() > 4:
        extra.append((Line2D([], [], color=EQUI_COLOR, lw=0.8), 'equipotentials of $\\phi$'))
        if streams:
            extra.append((Line2D([], [], color=STREAM_COLOR, lw=0.8),
                          'streamlines of $-\\nabla\\phi$ (the commanded direction)'))
    h = [e[0] for e in extra] + hs
    lab = [e[1] for e in extra] + ls
    from matplotlib.legend_handler import HandlerTuple
    ax.legend(h, lab, loc='upper center', bbox_to_anchor=(0.5, -0.09), ncol=2, fontsize=7,
              frameon=False, handler_map={tuple: HandlerTuple(ndivide=1)})


def _draw_workspace(ax, known, hidden, goal_ws, goal_joint, goal_r, th, ep, mode, upto=None,
                    snap_end=None):
    for b in known:
        ax.add_patch(Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1], color='#b0b0b0',
                               label='obstacle in the map' if b is known[0] else None))
    for b in hidden:
        ax.add_patch(Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1], facecolor='#f4b6b6',
                               edgecolor='#d62728', hatch='//', lw=1.0,
                               label='obstacle NOT in the map' if b is hidden[0] else None))
    for g in goal_ws:
        ax.add_patch(Circle((g[0], g[1]), goal_r, color='black', label='goal'))
    for n, g in enumerate(goal_joint):
        _, p = _arm_points(g[0], g[1])
        ax.plot(p[0], p[1], '*', color='black', ms=12, label='goal' if n == 0 else None)
        e, _ = _arm_points(g[0], g[1])
        ax.plot([0, e[0], p[0]], [0, e[1], p[1]], '-', color='black', lw=1, alpha=0.35,
                label='the arm at the goal' if n == 0 else None)
    k = len(th) if upto is None else upto
    if k > 1:
        pe = ep[:k]
        tr = np.where(mode[:k, None] == 2, np.nan, pe)
        co = np.where(mode[:k, None] == 2, pe, np.nan)
        ax.plot(tr[:, 0], tr[:, 1], color='#1f77b4', lw=1.4, label='end point: streamline')
        ax.plot(co[:, 0], co[:, 1], color='#ff7f0e', lw=2.0, label='end point: equipotential')
    if upto is None:
        # the arm at 7 instants of the motion (up to the goal when it was reached)
        last = len(th) - 1 if snap_end is None else min(len(th) - 1, snap_end)
        idx = np.linspace(0, max(0, last), 7).astype(int) if len(th) else []
    else:
        idx = [max(0, k - 1)] if len(th) else []
    cmap = plt.get_cmap('viridis')
    for n, i in enumerate(idx):
        e, p = _arm_points(th[i, 0], th[i, 1])
        c = cmap(n / max(1, len(idx) - 1)) if upto is None else '#333333'
        ax.plot([0, e[0], p[0]], [0, e[1], p[1]], '-o', color=c, lw=3, ms=4, alpha=0.85)
    ax.plot([0], [0], 'ks', ms=7, label='base (joint 1)')
    reach = L1 + L2
    circ = np.linspace(0, 2 * np.pi, 200)
    ax.plot(reach * np.cos(circ), reach * np.sin(circ), ':', color='grey', lw=0.7,
            label=f'reach {reach:.2f} m')
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylim(-1.0, 1.0)
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(alpha=0.25)
    return idx


def _inputs(rl, summary):
    sv = summary.get('scenario_values', {})
    known, hidden = _boxes(sv.get('obstacles')), _boxes(sv.get('hidden_obstacles'))
    goal_ws, goal_joint = _boxes(sv.get('goal_ws')), _boxes(sv.get('goal'))
    gr = sv.get('goal_radius', 'off')
    goal_r = float(gr) if gr not in ('off', None, '') else (0.05 if goal_ws else 0.1)
    st = rl.state
    ok = np.isfinite(st['theta']).all(axis=1)
    th = st['theta'][ok]
    t = st['utime'][ok] / 1e6
    ep = np.array([_arm_points(a, b)[1] for a, b in th]) if len(th) else np.zeros((0, 2))
    # mode per state: the command that answered it
    from . import logread
    ci, si = logread.match_commands(rl)
    mode = np.zeros(len(st['theta']), dtype=int)
    if len(ci):
        mode[si] = rl.command['mode'][ci]
    mode = mode[ok]
    return known, hidden, goal_ws, goal_joint, goal_r, th, t, ep, mode


def plot_harmonic(outdir, rl, summary, title, gif=True):
    f = rl.final_field()
    if f is None:
        return []
    known, hidden, goal_ws, goal_joint, goal_r, th, t, ep, mode = _inputs(rl, summary)
    files = []
    fig = plt.figure(figsize=(13, 10.8))
    gs = fig.add_gridspec(2, 2, height_ratios=[3.4, 1.0])
    a1, a2, a3 = fig.add_subplot(gs[0, 0]), fig.add_subplot(gs[0, 1]), fig.add_subplot(gs[1, :])
    at_goal = np.flatnonzero(mode == 3)
    idx = _draw_workspace(a1, known, hidden, goal_ws, goal_joint, goal_r, th, ep, mode,
                          snap_end=int(at_goal[0]) if len(at_goal) else None)
    a1.set_title('workspace')
    a1.legend(loc='upper center', bbox_to_anchor=(0.5, -0.09), ncol=2, fontsize=7,
              frameon=False)
    if len(idx) > 1:
        # the arm's colour: the instant it is drawn at (viridis, start dark, end yellow)
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import BoundaryNorm
        ti = t[np.asarray(idx)]
        bounds = np.concatenate([[-0.5], np.arange(len(ti)) + 0.5])
        sm = ScalarMappable(norm=BoundaryNorm(bounds, plt.get_cmap('viridis', len(ti)).N),
                            cmap=plt.get_cmap('viridis', len(ti)))
        cax = a1.inset_axes([1.02, 0.1, 0.03, 0.8])      # beside the pane, its aspect kept
        cb = fig.colorbar(sm, cax=cax, ticks=np.arange(len(ti)))
        cb.ax.set_yticklabels([f'{x:.1f}' for x in ti], fontsize=7)
        cb.set_label('the arm drawn at t [s]' + (' (up to the goal)' if len(at_goal) else ''),
                     fontsize=8)
    _draw_cspace(a2, f, th, mode)
    a2.set_title(f'c-space: field {f.rows}x{f.cols}, k = {f.k:.3g}, residual {f.residual:.2g}, '
                 f'{f.n_learned} learned cell(s)', fontsize=9)
    _cspace_legend(a2, f)
    _draw_contact_time(a3, rl, summary)
    from .verdict import field_verdict
    verdict = field_verdict(summary)
    fig.suptitle(f"{title}: {verdict}; {summary.get('contacts_sensed', 0)} contact(s) sensed, "
                 f"{summary.get('equipotential_ticks', 0)} ticks on the equipotential")
    fig.tight_layout()
    p = os.path.join(outdir, 'harmonic.png')
    fig.savefig(p, dpi=110)
    plt.close(fig)
    from .plot_common import saved
    files.append(saved(p))
    if gif and len(th) > 1:
        files += _animate(outdir, rl, known, hidden, goal_ws, goal_joint, goal_r, th, t, ep, mode,
                          title)
    return files


ENCOUNTER_STYLE = {'facecolor': 'none', 'edgecolor': '#d62728', 'hatch': '////', 'lw': 0,
                   'alpha': 0.45}


def _draw_contact_time(ax, rl, summary):
    """The time pane: the sim's contact force (ground truth) and the norm of the external
    torques the firmware used (ARM_COMMAND.tau_ext_hat) over simulated time, the firmware's
    mode shaded (plot_common), each contact encounter (encounters.py) a hatched span."""
    from . import encounters
    from .plot_common import _shade_modes
    p = encounters.periods(rl)
    if p is None or not len(p['t']):
        ax.set_axis_off()
        return
    t = p['t']
    _shade_modes(ax, t, p['mode'])
    enc = summary.get('contact_encounters')
    if enc is None:
        enc = encounters.find(t, p['contact'], p['force'], p['mode'])
    for n, e in enumerate(enc):
        ax.axvspan(e['t_start_s'], e['t_end_s'], **ENCOUNTER_STYLE,
                   label='physical contact (sim truth): an encounter' if n == 0 else None)
    ax.plot(t, p['force'], color='black', lw=0.8,
            label='contact force on the arm (sim truth, ARM_STATE.truth_contact_force)')
    ax.set_ylabel('force [N]')
    ax.set_xlabel('simulated time [s]')
    ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.25)
    tw = ax.twinx()
    tw.plot(t, p['tau_ext_hat'], color='#1f77b4', lw=2.2, alpha=0.55,
            label='|external joint torques| the firmware used (ARM_COMMAND.tau_ext_hat)')
    tw.set_ylabel('torque [N m]')
    tw.set_ylim(bottom=0)
    ax.set_ylim(bottom=0)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = tw.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc='upper center', bbox_to_anchor=(0.5, -0.28), ncol=3,
              fontsize=7, frameon=False)
    ax.set_zorder(tw.get_zorder() + 1)          # the truth force over the firmware's torque
    ax.patch.set_visible(False)
    ax.set_title(f"contact: {len(enc)} encounter(s) (sim truth) against the firmware's "
                 f"CONTACT mode; contact_sensing {summary.get('contact_sensing', 'n/a')}, "
                 f"{summary.get('false_contacts', 'n/a')} false contact(s)", fontsize=9)


def _animate(outdir, rl, known, hidden, goal_ws, goal_joint, goal_r, th, t, ep, mode, title):
    """Static backgrounds drawn once; per frame only the arm, the paths and (when a newer
    HARMONIC_FIELD was published) the cell image and the learned-cell circles change."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    step = max(0.25, (t[-1] - t[0]) / 40.0)
    frames = sorted(set(min(int(i), len(t) - 1) for i in
                        np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, step))) | {len(t) - 1})
    fields = rl.field
    fut = np.array([m.utime for m in fields]) / 1e6
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.8))
    _draw_workspace(a1, known, hidden, goal_ws, goal_joint, goal_r, th[:1], ep[:1], mode[:1], upto=1)
    arm, = a1.plot([], [], '-o', color='#333333', lw=3, ms=4)
    path_ws, = a1.plot([], [], color='#1f77b4', lw=1.4)
    f0 = fields[0]
    cells0, _ = _field_arrays(f0)
    lo, hi = f0.theta_lo, f0.theta_hi
    img = a2.imshow(cells0, origin='lower', extent=(lo[0], hi[0], lo[1], hi[1]),
                    cmap=ListedColormap(CELL_COLORS), vmin=0, vmax=4, interpolation='nearest',
                    aspect='auto')
    path_c, = a2.plot([], [], color='#ff7f0e', lw=2.0)
    cont_c, = a2.plot([], [], '.', color='#d62728', ms=2)
    a2.plot(th[0, 0], th[0, 1], 'o', color='#ff7f0e', mec='k', ms=7)
    now_c, = a2.plot([], [], 's', color='yellow', mec='k', ms=6)
    a2.set_xlim(lo[0], hi[0])
    a2.set_ylim(lo[1], hi[1])
    a2.set_xlabel(r'$\theta_1$ [rad]')
    a2.set_ylabel(r'$\theta_3$ [rad]')
    x, y = _axes_c(f0)
    circles = []
    shown = [-1]

    def draw(i):
        e, p = _arm_points(th[i, 0], th[i, 1])
        arm.set_data([0, e[0], p[0]], [0, e[1], p[1]])
        path_ws.set_data(ep[:i + 1, 0], ep[:i + 1, 1])
        pc = _break_wraps(th[:i + 1])
        path_c.set_data(pc[:, 0], pc[:, 1])
        ct = np.flatnonzero(mode[:i + 1] == 2)
        cont_c.set_data(th[ct, 0], th[ct, 1])
        now_c.set_data([th[i, 0]], [th[i, 1]])
        j = max(0, int(np.searchsorted(fut, t[i], side='right')) - 1)
        if j != shown[0]:
            shown[0] = j
            img.set_data(_field_arrays(fields[j])[0])
            for c in circles:
                c.remove()
            circles.clear()
            for k in fields[j].learned:
                r, c = divmod(int(k), fields[j].cols)
                circles.append(a2.add_patch(Circle((x[c], y[r]), radius=0.9 * (hi[0] - lo[0]) /
                                                   fields[j].cols, fill=False, color='#d62728')))
            a2.set_title(f'c-space, {fields[j].n_learned} learned cell(s)', fontsize=9)
        a1.set_title(f'{title}  t = {t[i]:.2f} s', fontsize=9)
        return []

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    p = os.path.join(outdir, 'harmonic.gif')
    from .plot_common import frame, saved
    anim.save(p, writer=PillowWriter(fps=8), dpi=60,
              progress_callback=lambda i, n: frame(p, i, n))
    plt.close(fig)
    return [saved(p)]
