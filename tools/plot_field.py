#!/usr/bin/env python3
"""Draw a harmonic field written by `build/bin/harmonic solve MAP --png OUT`.

Usage: plot_field.py FIELD.json OUT.png

FIELD.json (written by the CLI, everything computed by the firmware module):
  rows, cols, k, solver, map, wrap, cells (row-major: 0 free, 1 obstacle,
  2 goal, 3 free without a path), phi (blended potential per cell),
  streamlines (lists of [row, col] points from a lattice of seeds),
  optionally start [r, c], path (points), path_status, clearance.

Drawn like Connolly & Grupen's Figs. 2-4: obstacles light grey, goals black,
free cells without a path dark grey, equipotentials (quantile levels of phi
over the free cells, so the flat Dirichlet regions still show contours),
streamlines thin, the path from S thick red.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402


def main(argv):
    if argv[1:] in (["-h"], ["--help"]):
        print(__doc__)
        return 0
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        d = json.load(f)
    rows, cols = d["rows"], d["cols"]
    cells = np.array(d["cells"], dtype=int).reshape(rows, cols)
    phi = np.array(d["phi"], dtype=float).reshape(rows, cols)

    scale = 7.0 / max(rows, cols)
    fig, ax = plt.subplots(figsize=(max(3.0, cols * scale) + 1.2, max(3.0, rows * scale) + 0.8), dpi=130)

    free = (cells == 0)
    # field: 1 - phi on a log scale shows both the Dirichlet and Neumann structure
    u = np.where(free, np.clip(1.0 - phi, 1e-10, 1.0), np.nan)
    im = ax.imshow(np.log10(u), origin="upper", cmap="viridis", interpolation="nearest",
                   extent=(-0.5, cols - 0.5, rows - 0.5, -0.5), vmin=-10, vmax=0)
    cb = fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02)
    cb.set_label("log10(1 - phi)")

    overlay = np.full((rows, cols), np.nan)
    overlay[cells == 1] = 0
    overlay[cells == 2] = 1
    overlay[cells == 3] = 2
    ax.imshow(overlay, origin="upper", cmap=ListedColormap(["#c8c8c8", "#000000", "#505050"]),
              vmin=0, vmax=2, interpolation="nearest", extent=(-0.5, cols - 0.5, rows - 0.5, -0.5))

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
    title = f"{d['map']}  k = {d['k']:g}  ({d['solver']})"
    if "start" in d:
        draw(d.get("path", []), color="red", linewidth=2.0)
        sr, sc = d["start"]
        ax.text(sc, sr, "S", color="red", ha="center", va="center", fontsize=11, fontweight="bold",
                bbox=dict(boxstyle="circle,pad=0.1", fc="white", ec="red", lw=0.8))
        title += f"\npath: {d['path_status']}, min clearance {d['clearance']:.2f} cells"
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("column (theta1)")
    ax.set_ylabel("row (theta3)")
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_aspect("equal")
    fig.tight_layout()
    try:
        parent = os.path.dirname(argv[2])
        if parent:
            os.makedirs(parent, exist_ok=True)   # like tools/run: the output folder is made
        fig.savefig(argv[2])
    except OSError as e:
        print(f"plot_field.py: cannot write {argv[2]}: {e.strerror or e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
