#!/usr/bin/env python3
"""Draw a harmonic field written by `build/bin/harmonic solve MAP --png OUT`.

Usage: plot_field.py FIELD.json OUT.png

FIELD.json (written by the CLI, everything computed by the firmware module):
  rows, cols, k, solver, map, wrap, cells (row-major: 0 free, 1 obstacle,
  2 goal, 3 free without a path), phi (blended potential per cell),
  streamlines (lists of [row, col] points from a lattice of seeds),
  optionally start [r, c], path (points), path_status, clearance.

Drawn like Connolly & Grupen's Figs. 2-4: obstacles light grey, goals green,
free cells without a path dark grey, equipotentials (quantile levels of phi
over the free cells, so the flat Dirichlet regions still show contours),
streamlines thin, the path from S thick red; a legend names each. The colour
scale is log10(1 - phi) over the free cells, from the field's smallest value to
its largest. Axes: theta1 (columns) and theta3 (rows) in rad, the grid read as
a c-space over theta_range = [lo1, hi1, lo3, hi3] (from FIELD.json when given,
else [-pi, pi) on both axes, `harmonic cspace`'s default; cell k's centre is at
lo + (k + 0.5) (hi - lo) / n, firmware/harmonic/harmonic_cspace.c); cell
indices on the top and right axes.
"""
import json
import os
import sys

# matplotlib and numpy are imported in main, after the arguments are checked (a fast --help)


def main(argv):
    if argv[1:] in (["-h"], ["--help"]):
        print(__doc__)
        return 0
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    global plt, np, ListedColormap
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import ListedColormap
    with open(argv[1]) as f:
        d = json.load(f)
    rows, cols = d["rows"], d["cols"]
    cells = np.array(d["cells"], dtype=int).reshape(rows, cols)
    phi = np.array(d["phi"], dtype=float).reshape(rows, cols)

    scale = 7.0 / max(rows, cols)
    fig, ax = plt.subplots(figsize=(max(3.0, cols * scale) + 1.2, max(3.0, rows * scale) + 0.8), dpi=130)

    free = (cells == 0)
    # field: 1 - phi on a log scale shows both the Dirichlet and Neumann structure; the colour
    # scale spans the values the free cells have (1 - phi = 0 exactly is shown as the floor)
    u = np.where(free, 1.0 - phi, np.nan)
    pos = u[np.isfinite(u) & (u > 0)]
    lo_u = max(float(pos.min()), 1e-12) if pos.size else 1e-10
    hi_u = float(pos.max()) if pos.size else 1.0
    vmin, vmax = np.log10(lo_u), np.log10(hi_u)
    if vmax - vmin < 1e-6:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    im = ax.imshow(np.log10(np.clip(u, lo_u, None)), origin="upper", cmap="viridis",
                   interpolation="nearest", extent=(-0.5, cols - 0.5, rows - 0.5, -0.5),
                   vmin=vmin, vmax=vmax)
    cb = fig.colorbar(im, ax=ax, fraction=0.04, pad=0.08)
    cb.set_label("log10(1 - phi), free cells")

    colours = {1: ("#c8c8c8", "obstacle (phi = 1)"), 2: ("#2ca02c", "goal (phi = 0)"),
               3: ("#505050", "free, no path (phi = 1)")}
    overlay = np.full((rows, cols), np.nan)
    for v, k in enumerate((1, 2, 3)):
        overlay[cells == k] = v
    ax.imshow(overlay, origin="upper", cmap=ListedColormap([colours[k][0] for k in (1, 2, 3)]),
              vmin=0, vmax=2, interpolation="nearest", extent=(-0.5, cols - 0.5, rows - 0.5, -0.5))
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    handles = [Patch(fc=colours[k][0], ec="k", lw=0.3, label=colours[k][1]) for k in (1, 2, 3)
               if (cells == k).any()]
    handles.append(Line2D([], [], color="white", lw=0.8, label="equipotentials"))

    vals = phi[free & (phi < 1.0)]
    if vals.size > 10:
        levels = np.unique(np.quantile(vals, np.linspace(0.05, 0.95, 12)))
        if levels.size >= 2:
            ax.contour(np.arange(cols), np.arange(rows), np.where(free | (cells == 2), phi, np.nan),
                       levels=levels, colors="white", linewidths=0.4, alpha=0.6)

    def draw(pts, **kw):
        if len(pts) < 2:
            return
        p = np.array(pts)
        # break the line where it wraps around a periodic axis
        jumps = np.where(np.abs(np.diff(p, axis=0)).max(axis=1) > 2.0)[0]
        start = 0
        for j in list(jumps) + [len(p) - 1]:
            seg = p[start:j + 1]
            if len(seg) >= 2:
                ax.plot(seg[:, 1], seg[:, 0], **kw)
            start = j + 1

    for s in d.get("streamlines", []):
        draw(s, color="#80c0ff", linewidth=0.6, alpha=0.9)
    if d.get("streamlines"):
        handles.append(Line2D([], [], color="#80c0ff", lw=0.8, label="streamlines (-grad phi)"))
    title = f"{d['map']}  k = {d['k']:g}  ({d['solver']})"
    if "start" in d:
        draw(d.get("path", []), color="red", linewidth=2.0)
        sr, sc = d["start"]
        ax.text(sc, sr, "S", color="red", ha="center", va="center", fontsize=11, fontweight="bold",
                bbox=dict(boxstyle="circle,pad=0.1", fc="white", ec="red", lw=0.8))
        title += f"\npath: {d['path_status']}, min clearance {d['clearance']:.2f} cells"
        handles.append(Line2D([], [], color="red", lw=2, label="path from S"))
    ax.set_title(title, fontsize=9)
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_aspect("equal")
    # radians on the bottom / left (the c-space reading), cell indices on top / right
    tr = d.get("theta_range") or [-np.pi, np.pi, -np.pi, np.pi]

    def rad_ticks(lo, hi, n):
        vals = [v for v in np.arange(-2, 2.01, 0.5) * np.pi if lo - 1e-9 <= v <= hi + 1e-9]
        names = {-2.0: "-2π", -1.5: "-3π/2", -1.0: "-π", -0.5: "-π/2", 0.0: "0", 0.5: "π/2",
                 1.0: "π", 1.5: "3π/2", 2.0: "2π"}
        pos = [(v - lo) * n / (hi - lo) - 0.5 for v in vals]
        return pos, [names[round(v / np.pi, 2)] for v in vals]
    xp, xl = rad_ticks(tr[0], tr[1], cols)
    yp, yl = rad_ticks(tr[2], tr[3], rows)
    sec_x = ax.secondary_xaxis("top")
    sec_y = ax.secondary_yaxis("right")
    sec_x.set_xlabel("column (cell)", fontsize=8)
    sec_y.set_ylabel("row (cell)", fontsize=8)
    sec_x.tick_params(labelsize=7)
    sec_y.tick_params(labelsize=7)
    ax.set_xticks(xp, xl)
    ax.set_yticks(yp, yl)
    ax.set_xlabel("theta1 [rad]")
    ax.set_ylabel("theta3 [rad]")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3,
              fontsize=7, facecolor="#bbbbbb", framealpha=1.0)
    fig.tight_layout()
    try:
        parent = os.path.dirname(argv[2])
        if parent:
            os.makedirs(parent, exist_ok=True)   # like tools/run: the output folder is made
        fig.savefig(argv[2], bbox_inches="tight")
    except OSError as e:
        print(f"plot_field.py: cannot write {argv[2]}: {e.strerror or e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
