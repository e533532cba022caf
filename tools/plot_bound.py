#!/usr/bin/env python3
"""Draw the eq. (39) bound along a path written by `build/bin/hbound ... --png OUT`.

Usage: plot_bound.py BOUND.json OUT.png

BOUND.json (written by the CLI, everything computed by the firmware module
firmware/arm/arm_bound.c): links [l1, l2] (m), path ([x, y, T] waypoints), samples (list of
{t, x, y, theta1, theta3, sigma_min, sigma_max}, m/N), inf_sigma_min, t_inf,
xy_inf, sup_sigma_max, kp, elbow, h0 (or null), h0_satisfies_bound (or null).

Drawn like Kazerooni, Waibel & Kim 1990, Fig. 11: sigma_max and sigma_min of
J Kp^-1 J^T along the trajectory (time on the x axis, m/N on a log scale), H0
as a horizontal line when given, the infimum (the eq. (39) bound) marked and
annotated; a small second panel shows the path in the x-y plane.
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
    global plt, np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    with open(argv[1]) as f:
        d = json.load(f)
    s = d["samples"]
    t = np.array([p["t"] for p in s])
    x = np.array([p["x"] for p in s])
    y = np.array([p["y"] for p in s])
    smin = np.array([p["sigma_min"] for p in s])
    smax = np.array([p["sigma_max"] for p in s])
    inf, t_inf = d["inf_sigma_min"], d["t_inf"]
    x_inf, y_inf = d["xy_inf"]
    h0 = d.get("h0")
    L1, L2 = d["links"]

    fig, (ax, axp) = plt.subplots(1, 2, figsize=(10.0, 4.6), dpi=130,
                                  gridspec_kw={"width_ratios": [2.6, 1.0]})
    ax.semilogy(t, smax, color="#1f77b4", lw=1.6, label=r"$\sigma_{max}(J K_p^{-1} J^T)$")
    ax.semilogy(t, smin, color="#d62728", lw=1.6, label=r"$\sigma_{min}(J K_p^{-1} J^T)$")
    ax.plot([t_inf], [inf], "o", color="#d62728", ms=7, mfc="white", mew=1.6, zorder=5)
    ax.annotate(f"inf $\\sigma_{{min}}$ = {inf:.2e} m/N\nat t = {t_inf:.3f} s ({x_inf:.3f}, {y_inf:.3f})",
                xy=(t_inf, inf), xytext=(0.5, 0.12), textcoords="axes fraction", ha="center", fontsize=8,
                arrowprops=dict(arrowstyle="->", color="#444444", lw=0.8),
                bbox=dict(boxstyle="round,pad=0.3", fc="white", ec="#bbbbbb"))
    lo = min(smin.min(), h0 if h0 else smin.min())
    hi = max(smax.max(), h0 if h0 else smax.max())
    if h0:
        verdict = "satisfies" if d.get("h0_satisfies_bound") else "violates"
        ax.axhline(h0, color="#2ca02c", lw=1.2, ls="--", label=f"$H_0$ = {h0:g} m/N ({verdict} eq. (39))")
    ax.set_ylim(lo / 2.0, hi * 2.0)
    if t[-1] > t[0]:
        ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("time along the path (s)")
    ax.set_ylabel("m/N")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8, loc="upper left")
    kp = d["kp"]
    ax.set_title(f"Eq. (39) along the path: Kp = {kp[0]:g}, {kp[1]:g} N m/rad, elbow {d['elbow']:+d}, "
                 f"{len(s)} samples", fontsize=9)

    # the path in the x-y plane, with the reachable annulus and the arm at the infimum
    a = np.linspace(0, 2 * np.pi, 361)
    for r in (L1 + L2, abs(L1 - L2)):
        axp.plot(r * np.cos(a), r * np.sin(a), color="#cccccc", lw=0.8)
    axp.plot(x, y, color="#333333", lw=1.6)
    wp = np.array(d["path"])
    axp.plot(wp[:, 0], wp[:, 1], "s", color="#333333", ms=4)
    hit = np.flatnonzero(smin == inf)   # the first sample attaining it (same printed value)
    i = int(hit[0]) if hit.size else int(np.argmin(smin))
    th1, th3 = s[i]["theta1"], s[i]["theta3"]
    ex, ey = L1 * np.cos(th1), L1 * np.sin(th1)
    axp.plot([0, ex, x_inf], [0, ey, y_inf], color="#d62728", lw=1.0, alpha=0.7)
    axp.plot([x_inf], [y_inf], "o", color="#d62728", ms=6, mfc="white", mew=1.4)
    axp.plot([0], [0], "k^", ms=6)
    pad = 0.1
    xs = np.concatenate([x, [0.0, ex]])
    ys = np.concatenate([y, [0.0, ey]])
    axp.set_xlim(xs.min() - pad, xs.max() + pad)
    axp.set_ylim(ys.min() - pad, ys.max() + pad)
    axp.set_aspect("equal")
    axp.set_xlabel("x (m)")
    axp.set_ylabel("y (m)")
    axp.set_title("path (arm at the infimum)", fontsize=9)
    axp.grid(True, alpha=0.25)
    fig.tight_layout()
    try:
        parent = os.path.dirname(argv[2])
        if parent:
            os.makedirs(parent, exist_ok=True)   # like plot_field.py: the output folder is made
        fig.savefig(argv[2])
    except OSError as e:
        print(f"plot_bound.py: cannot write {argv[2]}: {e.strerror or e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
