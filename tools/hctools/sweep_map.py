"""stability_map.png of a sweep (tools/sweep): the metric over one or two varied keys.

1-D: x = the varied key, y = the metric, markers by stability (summary contact_stable:
stable / oscillating; failed runs), the eq. (39) bound (summary h0_bound) as a vertical line
when the x key is h0. 2-D: the metric as a grid image over the two keys (log colour scale
when it spans a decade or more), stability as marker shape, the bound line when the
first key is h0.
"""
import math
import textwrap

import numpy as np

from . import scenario as scn

STYLE = {   # stability -> (marker, colour, legend)
    'stable': ('o', 'tab:green', 'contact stable'),
    'oscillating': ('^', 'tab:orange', 'oscillating (contact_stable false)'),
    'ok': ('o', 'tab:blue', 'run OK'),
    'failed': ('X', 'tab:red', 'failed run'),
}
DECADES_FOR_LOG = 1.0   # log scale when max/min >= 10


def _fmt(v):
    if isinstance(v, (list, tuple)):
        return ','.join(_fmt(x) for x in v)
    return f'{v:.6g}' if isinstance(v, float) else str(v)


def _coords(var):
    """Axis coordinates of a varied key's values, axis label, log axis?, tick labels."""
    key, unit, values = var['key'], var['unit'], var['values']
    is_pair = scn.KEYS[key].kind == 'pair' if key in scn.KEYS else isinstance(values[0], list)
    suffix, c = '', None
    if not is_pair:
        c = [float(v) for v in values]
    else:
        for j, name in ((0, 'joint 1'), (1, 'joint 3')):
            cc = [float(v[j]) for v in values]
            if len(set(cc)) == len(cc):
                c, suffix = cc, f', {name}'
                break
    ticks = None
    if c is None or len(set(c)) != len(c):          # nothing tells them apart: the index
        c = list(range(len(values)))
        suffix = ' (point order)'
        ticks = [_fmt(v) for v in values]
    elif is_pair and len(values) <= 12:
        ticks = [_fmt(v) for v in values]
    pos = [x for x in c if x > 0]
    log = var['spacing'] == 'log' or (
        len(pos) == len(c) and ticks is None and var['spacing'] == 'list'
        and math.log10(max(pos) / min(pos)) >= DECADES_FOR_LOG)
    label = f"{key}{suffix}" + (f' ({unit})' if unit else '')
    return np.array(c, float), label, log, ticks


def _spans_decades(vals):
    v = [x for x in vals if x is not None and math.isfinite(x)]
    return bool(v) and min(v) > 0 and math.log10(max(v) / min(v)) >= DECADES_FOR_LOG


def _is_h0_axis(var, points, axis):
    """The x key is h0: named so, or every summary's h0 equals the point's x value."""
    if var['key'] == 'h0':
        return True
    hit = 0
    for p in points:
        h0 = (p['summary'] or {}).get('h0')
        x = p['values'][var['key']]
        if h0 is None or isinstance(x, list):
            continue
        if not math.isclose(float(h0), float(x), rel_tol=1e-6, abs_tol=1e-12):
            return False
        hit += 1
    return hit > 0


def _bounds(points):
    b = sorted({float(f'{(p["summary"] or {})["h0_bound"]:.6g}') for p in points
                if isinstance((p['summary'] or {}).get('h0_bound'), (int, float))})
    return b


def _title(sw):
    fixed = ' '.join(f'{k}={v}' for k, v in sw['fixed'].items())
    t = f"{sw['scenario']}: " + ' x '.join(v['key'] for v in sw['varied']) + ' sweep, lockstep'
    if fixed:
        t += '\n' + '\n'.join(textwrap.wrap('fixed: ' + fixed, 90))
    return t


def _edges(c, log):
    """Cell edges around sorted coordinates c (geometric midpoints on a log axis)."""
    t = np.log10(c) if log else np.asarray(c, float)
    if len(t) == 1:
        e = np.array([t[0] - 0.5, t[0] + 0.5])
    else:
        mid = (t[1:] + t[:-1]) / 2
        e = np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])
    return 10 ** e if log else e


def draw(path, sw):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.lines import Line2D

    pts = sw['points']
    var = sw['varied']
    metric, mlabel = sw['metric'], sw.get('metric_label') or sw['metric']
    fig, ax = plt.subplots(figsize=(8.5, 5.5) if len(var) == 1 else (8.5, 6.5), dpi=110)
    bounds = _bounds(pts)
    present = set()

    if len(var) == 1:
        x, xlabel, xlog, ticks = _coords(var[0])
        vals = var[0]['values']
        key = var[0]['key']
        pos = {_fmt(v): i for i, v in enumerate(vals)}
        xs = np.array([x[pos[_fmt(p['values'][key])]] for p in pts])
        ys = np.array([np.nan if p['metric'] is None else p['metric'] for p in pts])
        order = np.argsort(xs)
        good = np.array([p['ok'] for p in pts])
        line = order[good[order] & np.isfinite(ys[order])]
        if len(line) > 1:
            ax.plot(xs[line], ys[line], '-', color='0.75', lw=1, zorder=1,
                    label='the points in order (runs that went through)')
        for cls, (mk, col, lab) in STYLE.items():
            sel = np.array([p['stability'] == cls for p in pts])
            fin = sel & np.isfinite(ys)
            if fin.any():
                ax.scatter(xs[fin], ys[fin], marker=mk, color=col, s=60, zorder=3,
                           edgecolors='k', linewidths=0.5, label=lab)
                present.add(cls)
            nom = sel & ~np.isfinite(ys)
            if nom.any():   # no metric (a failed run without summary): on the x axis
                ax.scatter(xs[nom], np.full(nom.sum(), 0.02), marker=mk, color=col, s=60,
                           zorder=3, edgecolors='k', linewidths=0.5,
                           transform=ax.get_xaxis_transform(), clip_on=False,
                           label=f'{lab}, no {metric}')
                # a blended transform does not count for autoscaling: the x range must
                ax.update_datalim(np.column_stack([xs[nom], np.full(nom.sum(), np.nanmax(ys))
                                                   if np.isfinite(ys).any()
                                                   else np.zeros(nom.sum())]), updatey=False)
        if xlog:
            ax.set_xscale('log')
        ax.autoscale_view()
        if _spans_decades(ys.tolist()):
            ax.set_yscale('log')
        if ticks is not None:
            ax.set_xticks(x)
            ax.set_xticklabels(ticks, rotation=30, ha='right')
        ax.set_xlabel(xlabel)
        ax.set_ylabel('\n'.join(textwrap.wrap(mlabel, 45)))
        if metric == 'normal_force_pp_N' and np.isfinite(ys).any():
            # docs/scenarios.md: wrench_noise 0.05 N alone gives ~0.15 N over the window
            ax.axhline(0.15, color='tab:green', ls=':', lw=1,
                       label='sensor noise floor ~0.15 N (wrench_noise 0.05 N)')
        if bounds and _is_h0_axis(var[0], pts, 'x'):
            for i, b in enumerate(bounds):
                ax.axvline(b, color='k', ls='--', lw=1.2,
                           label='eq. (39) bound' if i == 0 else None)
        if not np.isfinite(ys).any():
            ax.text(0.5, 0.5, f'{metric}: in no summary', transform=ax.transAxes,
                    ha='center', va='center', color='0.4')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    else:
        (cx, xlabel, xlog, xticks), (cy, ylabel, ylog, yticks) = _coords(var[0]), _coords(var[1])
        kx, ky = var[0]['key'], var[1]['key']
        posx = {_fmt(v): i for i, v in enumerate(var[0]['values'])}
        posy = {_fmt(v): i for i, v in enumerate(var[1]['values'])}
        ox, oy = np.argsort(cx), np.argsort(cy)
        rankx, ranky = np.empty_like(ox), np.empty_like(oy)
        rankx[ox], ranky[oy] = np.arange(len(ox)), np.arange(len(oy))
        C = np.full((len(cy), len(cx)), np.nan)
        for p in pts:
            i, j = posx[_fmt(p['values'][kx])], posy[_fmt(p['values'][ky])]
            if p['metric'] is not None:
                C[ranky[j], rankx[i]] = p['metric']
        ex, ey = _edges(cx[ox], xlog), _edges(cy[oy], ylog)
        fin = C[np.isfinite(C)]
        if fin.size and _spans_decades(fin.tolist()):
            norm = LogNorm(vmin=fin.min(), vmax=fin.max())
        elif fin.size:
            lo, hi = float(fin.min()), float(fin.max())
            norm = Normalize(vmin=lo, vmax=hi if hi > lo else lo + (abs(lo) or 1.0) * 1e-6)
        else:
            norm = Normalize(0, 1)
        cmap = matplotlib.colormaps['viridis'].copy()
        cmap.set_bad('0.85')
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(C), cmap=cmap, norm=norm,
                             shading='flat', edgecolors='w', linewidth=0.5)
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label('\n'.join(textwrap.wrap(mlabel, 45)))
        for cls, (mk, col, lab) in STYLE.items():
            sel = [p for p in pts if p['stability'] == cls]
            if not sel:
                continue
            present.add(cls)
            px = [cx[posx[_fmt(p['values'][kx])]] for p in sel]
            py = [cy[posy[_fmt(p['values'][ky])]] for p in sel]
            ax.scatter(px, py, marker=mk, facecolors='w' if cls != 'failed' else col,
                       edgecolors='k', s=55, linewidths=0.8, zorder=3, label=lab)
        if xlog:
            ax.set_xscale('log')
        if ylog:
            ax.set_yscale('log')
        if xticks is not None:
            ax.set_xticks(cx)
            ax.set_xticklabels(xticks, rotation=30, ha='right')
        if yticks is not None:
            ax.set_yticks(cy)
            ax.set_yticklabels(yticks)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if bounds and _is_h0_axis(var[0], pts, 'x'):
            for i, b in enumerate(bounds):
                ax.axvline(b, color='r', ls='--', lw=1.5,
                           label='eq. (39) bound' if i == 0 else None)
        handles, labels = ax.get_legend_handles_labels()
        if np.isnan(C).any():
            handles.append(Line2D([], [], marker='s', ls='', color='0.85', markersize=10))
            labels.append(f'no {metric}')
        ax.legend(handles, labels, loc='upper left', bbox_to_anchor=(0, -0.14), ncol=3,
                  fontsize=8, frameon=False)
    ax.set_title(_title(sw), fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
