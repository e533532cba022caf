"""Plots of a wall run (Kazerooni, Waibel & Kim 1990, Figs. 10-17), next to summary.json.

contact_force.png   sensed normal force vs time (Figs. 12-17), smoothed as judged, the
                    judgement window, the CONTACT thresholds and the verdict
wall_path.png       Fig. 10: the commanded path r, the command e = r - H(f) and the actual
                    end point against the wall
bound.png           Fig. 11: sigma_min and sigma_max of J Kp^-1 J^T along the actual
                    trajectory (binary64 from the logged theta) with the firmware's own
                    fixed-point sigma_min (CONTROLLER_STATUS), the eq. (39) bound along the
                    planned path and H0
"""
import os

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import contact  # noqa: E402
from . import kin  # noqa: E402


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    from .plot_common import saved
    return saved(path)


def sigmas(theta, kp):
    """sigma_min, sigma_max of J Kp^-1 J^T per row of theta (binary64)."""
    t1, t3 = theta[:, 0], theta[:, 1]
    j = np.moveaxis(np.array(kin.jacobian(t1, t3, np)), (0, 1), (1, 2))   # (n, 2, 2)
    c = j @ np.diag(1.0 / np.asarray(kp, dtype=float)) @ np.transpose(j, (0, 2, 1))
    ev = np.linalg.eigvalsh(c)
    return ev[:, 0], ev[:, 1]


def plot_contact(outdir, rl, summary, title):
    vals = summary.get('scenario_values', {})
    if vals.get('wall_position', 'off') == 'off':
        return []
    xw = float(vals['wall_position'])
    normal = tuple(summary.get('wall_normal') or (-1.0, 0.0))
    on, off = (float(x) for x in vals['contact_force'].split(','))
    kp = [float(x) for x in vals['kp'].split(',')]
    h0 = summary.get('h0')
    bound = summary.get('h0_bound')
    files = []
    # the firmware's mode as background bands, as on every time plot (plot.py)
    from . import logread
    from .plot_common import _shade_modes
    tr = logread.tracking(rl)
    shade = ((lambda ax: _shade_modes(ax, tr['t'], rl.command['mode'][tr['ci']]))
             if tr is not None else (lambda ax: None))

    # normal force (Figs. 12-17)
    t, f = contact.normal_force(rl, normal)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(t, f, lw=0.6, color='#9ecae1', label='sensed $n \\cdot$ wrench (ARM_STATE)')
    fs = contact.smooth(f)
    ts = t[contact.SMOOTH_SAMPLES - 1:] if len(f) >= contact.SMOOTH_SAMPLES else t
    ax.plot(ts, fs, lw=1.2, color='#08519c',
            label=f'{contact.SMOOTH_SAMPLES}-sample mean (judged)')
    w = summary.get('judge_window_s') or [None, None]
    if w[0] is not None:
        # hatched, so it does not read as one of the mode bands
        ax.axvspan(w[0], w[1], facecolor='none', edgecolor='#7f7f7f', hatch='///', lw=0.8,
                   label='judgement window')
    shade(ax)
    ax.axhline(on, color='#31a354', ls=':', lw=1, label=f'CONTACT on {on:g} N / off {off:g} N')
    ax.axhline(off, color='#31a354', ls=':', lw=1)
    verdict = summary.get('contact_verdict')
    mean, pp = summary.get('normal_force_mean_N'), summary.get('normal_force_pp_N')
    txt = f'{verdict}' + (f': mean {mean:.2f} N, peak-to-peak {pp:.3f} N' if mean is not None else '')
    hb = ''
    if h0 is not None and bound:
        hb = (f'H0 = {h0:g} m/N {"<" if summary.get("h0_satisfies_bound") else ">="} '
              f'bound {bound:.3g} m/N')
    ax.set_title(f'{title}: normal contact force\n{hb}   {txt}', fontsize=10)
    ax.set_xlabel('simulated time [s]')
    ax.set_ylabel('normal force on the wall [N]')
    ax.grid(alpha=0.3)
    ax.legend(loc='upper left', fontsize=8)
    files.append(_save(fig, os.path.join(outdir, 'contact_force.png')))

    # path against the wall (Fig. 10)
    cm, st = rl.command, rl.state
    fig, ax = plt.subplots(figsize=(7, 7))
    if len(cm['seq']):
        ax.plot(cm['x_path'][:, 0], cm['x_path'][:, 1], '--', lw=1.2, color='#636363',
                label='commanded path r (ARM_COMMAND.x_path)')
        ax.plot(cm['x_cmd'][:, 0], cm['x_cmd'][:, 1], '-', lw=1.0, color='#e6550d',
                label='tracked command e = r - H(f) (x_cmd)')
    ok = np.isfinite(st['endpoint']).all(axis=1)
    ax.plot(st['endpoint'][ok, 0], st['endpoint'][ok, 1], lw=2.0, color='#3182bd', zorder=4,
            label='actual end point (ARM_STATE.endpoint)')
    ys = st['endpoint'][ok, 1] if ok.any() else np.array([-0.5, 0.5])
    lo, hi = float(np.min(ys)) - 0.03, float(np.max(ys)) + 0.03
    ax.fill_betweenx([lo, hi], xw, xw + 0.03, color='#bdbdbd', alpha=0.6, label='wall', zorder=1)
    ax.axvline(xw, color='k', lw=0.6, zorder=2)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title(f'{title}: end-point path at the wall (top view, Fig. 10)', fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    files.append(_save(fig, os.path.join(outdir, 'wall_path.png')))

    # singular values along the actual trajectory (Fig. 11)
    okt = np.isfinite(st['theta']).all(axis=1)
    if okt.any():
        smin, smax = sigmas(st['theta'][okt], kp)
        tt = st['utime'][okt] / 1e6
        fig, ax = plt.subplots(figsize=(9, 4.5))
        ax.semilogy(tt, smax, lw=1.2, label='$\\sigma_{max}(J K_p^{-1} J^T)$ (binary64, logged $\\theta$)')
        ax.semilogy(tt, smin, lw=1.2, label='$\\sigma_{min}$ (binary64)')
        cs = [(s.utime / 1e6, s.sigma_min_now) for s in rl.ctrl_status if s.sigma_min_now > 0]
        if cs:
            ct, cv = zip(*cs)
            # CONTROLLER_STATUS utime is the firmware's clock; in realtime it starts before the sim
            ax.semilogy(ct, cv, '.', ms=3, color='#d62728',
                        label='$\\sigma_{min}$ of the firmware (fixed point, CONTROLLER_STATUS)')
        if bound:
            ax.axhline(bound, color='#756bb1', ls='--', lw=1,
                       label=f'eq. (39) bound: inf over the planned path {bound:.3g} m/N')
        if h0:
            ax.axhline(h0, color='k', lw=1.2, label=f'$H_0$ = {h0:g} m/N')
        shade(ax)
        ax.set_xlabel('simulated time [s]')
        ax.set_ylabel('m/N')
        ax.set_title(f'{title}: singular values of the servo compliance along the trajectory '
                     f'(Fig. 11)', fontsize=10)
        ax.grid(alpha=0.3, which='both')
        ax.legend(loc='best', fontsize=7)
        files.append(_save(fig, os.path.join(outdir, 'bound.png')))
    return files
