#!/usr/bin/env python3
"""Draw the centre-of-accommodation region written by `build/bin/accdesign region ... --png OUT`.

Usage: plot_region.py REGION.json OUT.png

REGION.json (written by the CLI, every cell decided by the firmware module
firmware/wrist/wrist.c): task ([a, b, "G"]), gamma_max, extent (m), grid (N), inside (N strings
of N '0'/'1', row iy from ty = -extent upwards, column ix from tx = -extent), cells_inside, area,
Jleg (3 x 3), base and platform attachment points (m, platform frame).

Drawn like Goswami & Peshkin 1999, Fig. 10: the shaded set of task-frame origins (tx, ty) where
A_j = J A_t J^T is dominant for every sampled G in (0, gamma_max], the wrist in its nominal
configuration (base, platform, the three cylinders), the axes of the left and right cylinders
and lines parallel to the middle one through the region's extreme points (the paper's
parallelogram EC, CF, FB, BE), and the worked example centre (0.1, 0.6) of eq. (20).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(argv):
    if argv[1:] in (["-h"], ["--help"]):
        print(__doc__)
        return 0
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        d = json.load(f)
    n, ext = d["grid"], d["extent"]
    inside = np.array([[c == "1" for c in row] for row in d["inside"]], dtype=float)
    xs = np.linspace(-ext, ext, n)
    base, plat = np.array(d["base"]), np.array(d["platform"])

    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=130)
    h = xs[1] - xs[0]
    ax.imshow(inside, origin="lower", extent=(-ext - h / 2, ext + h / 2, -ext - h / 2, ext + h / 2),
              cmap="Greys", vmin=0, vmax=2.2, interpolation="nearest", zorder=1)
    if inside.any():
        ax.contour(xs, xs, inside, levels=[0.5], colors="#444444", linewidths=1.0, zorder=2)
    # the wrist: base plate, platform plate, cylinders (leg i from base[i] to platform[i])
    bx = [base[:, 0].min(), base[:, 0].max()]
    ax.plot(bx, [base[0, 1], base[0, 1]], color="#1f3b73", lw=5, solid_capstyle="butt", zorder=4)
    px = [plat[:, 0].min(), plat[:, 0].max()]
    ax.plot(px, [plat[0, 1], plat[0, 1]], color="#1f3b73", lw=5, solid_capstyle="butt", zorder=4)
    names = ["1 (left)", "2 (middle)", "3 (right)"]
    for i in range(3):
        ax.plot([base[i, 0], plat[i, 0]], [base[i, 1], plat[i, 1]], color="#d62728", lw=3, zorder=5)
        m = (base[i] + plat[i]) / 2
        ax.annotate(names[i], m, xytext=(6, -4), textcoords="offset points", fontsize=7, color="#d62728", zorder=6)
    # cylinder axes extended: legs 1 and 3 (the parallelogram's EC and FB)
    for i in (0, 2):
        dvec = plat[i] - base[i]
        dvec = dvec / np.linalg.norm(dvec)
        p0, p1 = base[i] - 3 * ext * dvec, base[i] + 3 * ext * dvec
        ax.plot([p0[0], p1[0]], [p0[1], p1[1]], ls="--", lw=0.8, color="#d62728", zorder=3)
    # lines parallel to the middle cylinder through the region's extreme points along its normal
    if inside.any():
        d2 = plat[1] - base[1]
        d2 = d2 / np.linalg.norm(d2)
        nrm = np.array([-d2[1], d2[0]])
        X, Y = np.meshgrid(xs, xs)
        sel = inside > 0.5
        proj = X[sel] * nrm[0] + Y[sel] * nrm[1]
        for c in (proj.min(), proj.max()):
            p = c * nrm
            p0, p1 = p - 3 * ext * d2, p + 3 * ext * d2
            ax.plot([p0[0], p1[0]], [p0[1], p1[1]], ls=":", lw=0.9, color="#2ca02c", zorder=3)
    ax.plot([0.1], [0.6], "o", color="#ff7f0e", ms=6, mec="black", zorder=7)
    ax.annotate("eq. (20) example (0.1, 0.6)", (0.1, 0.6), xytext=(8, 6), textcoords="offset points", fontsize=7,
                zorder=7)
    ax.plot([0], [0], "+", color="black", ms=9, zorder=7)
    task = ", ".join(str(v) for v in d["task"])
    ax.set_title(f"Centre of accommodation region, A_t = diag({task}), G in (0, {d['gamma_max']:g}]\n"
                 f"{d['cells_inside']} of {n * n} grid centres, area {d['area']:.3g} m$^2$ "
                 "(Goswami & Peshkin 1999, Fig. 10)", fontsize=9)
    ax.set_xlabel("$t_x$ (m, platform frame)")
    ax.set_ylabel("$t_y$ (m, platform frame)")
    ax.set_xlim(-ext, ext)
    ax.set_ylim(-ext, ext)
    ax.set_aspect("equal")
    ax.grid(alpha=0.25, zorder=0)
    fig.tight_layout()
    fig.savefig(argv[2])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
