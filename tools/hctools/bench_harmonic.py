"""Harmonic-field benchmark figures (issue 10 items 1-3) for `make bench`.

    run(quick, out_dir) -> list of figure dicts
      {"name", "value", "unit", "reference", "ratio", "target", "met"}

Standalone:  PYTHONPATH=tools .venv/bin/python -m hctools.bench_harmonic [--quick] [--out DIR]

1. Kernel: instructions per relaxed-cell update of one sweep, counted by
   valgrind callgrind over exactly the sweeps (`harmonic kernel`, whose sweeps
   run inside kernel_sweeps(); --toggle-collect), for Jacobi, red-black
   Gauss-Seidel and SOR, phi_D alone (k = 1) and the blend (k = 0.98, both
   fields); and wall-clock updates/s as a fraction of a memcpy of the same
   field(s) in the same process (the memory-bandwidth limit of touching every
   cell once).
2. Multigrid: W-cycles to the default tolerance (residual 1e-6) on every map of
   maps/bench (hctools/bench_maps.py), k = 1 and 0.98; runs are capped at
   CAP_SWEEPS sweep equivalents (a non-converged run reports the W-cycles it
   did and met = False).
3. SciPy: the same linear systems (built here from the map, the operator of
   firmware/harmonic/harmonic.h) solved by scipy.sparse.linalg.spsolve (one per
   relaxed field), timed against `harmonic solve --solver multigrid` (its own
   "seconds": the relaxation, not the file parsing), and the max |phi - phi_scipy|;
   256^2 (quick: 128^2, rooms only).
Quick: callgrind and wall clock on maps/rooms_128.map (Jacobi and red-black
Gauss-Seidel, k = 1 and 0.98, 2 sweeps), multigrid on the 64^2 maps only.
Needs build/bin/harmonic; callgrind rows are skipped (met False, value NaN)
when valgrind is missing, SciPy rows when SciPy is missing
(tools/requirements-bench.txt).
"""
import argparse
import collections
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
EXE = os.path.join(ROOT, "build", "bin", "harmonic")
BENCH_MAPS = os.path.join(ROOT, "maps", "bench")
FAMILIES = ("rooms", "maze", "clutter", "periodic", "cspace")
PERIODIC = ("periodic", "cspace")
CAP_SWEEPS = 600          # sweep equivalents per multigrid run (~55 W-cycles at k = 0.98)
KERNEL_TARGET = 15.0      # instructions per update
VCYCLE_TARGET = 30
SCIPY_TARGET = 20.0


def _fig(name, value, unit, reference, ratio, target, met):
    return {"name": name, "value": float(value), "unit": unit, "reference": reference,
            "ratio": None if ratio is None else float(ratio), "target": target, "met": bool(met)}


def _map(family, n):
    return os.path.join(BENCH_MAPS, "%s_%d.map" % (family, n))


def _wrap_args(family):
    return ["--periodic", "xy"] if family in PERIODIC else []


# --- 1. kernel ---------------------------------------------------------------

def _callgrind_ir(args, out_dir, tag):
    out = os.path.join(out_dir, "callgrind.%s.out" % tag)
    p = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=kernel_sweeps*",
                        "--callgrind-out-file=" + out, EXE] + args,
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, check=True)
    info = json.loads(p.stdout.strip().splitlines()[-1])
    ir = None
    with open(out) as f:
        for line in f:
            m = re.match(r"^(summary|totals):\s+(\d+)", line)
            if m:
                ir = int(m.group(2))
    return ir, info


def kernel_figures(quick, out_dir):
    figs = []
    mp = os.path.join(ROOT, "maps", "rooms_128.map" if quick else "rooms_256.map")
    mname = os.path.basename(mp)
    runs = ((("jacobi", 1.0), ("jacobi", 0.98), ("gs", 1.0), ("gs", 0.98)) if quick else
            tuple((s, k) for s in ("jacobi", "gs", "sor") for k in (1.0, 0.98)))
    have_vg = shutil.which("valgrind") is not None
    for solver, k in runs:
        if True:
            args = ["kernel", mp, "--solver", solver, "--k", str(k)]
            label = "%s k=%g (%s)" % ({"gs": "red-black gs", "sor": "red-black sor"}.get(solver, solver), k,
                                      "phi_D" if k == 1 else "phi_D + phi_N")
            if have_vg:
                ir, info = _callgrind_ir(args + ["--sweeps", "2" if quick else "4"], out_dir,
                                         "%s_%g" % (solver, k))
                per = ir / info["updates"]
                figs.append(_fig("harmonic kernel %s, %s" % (label, mname), per, "instr/update",
                                 "callgrind Ir of the sweeps / relaxed-cell updates", None,
                                 "<= %g instr/update" % KERNEL_TARGET, per <= KERNEL_TARGET))
            else:
                figs.append(_fig("harmonic kernel %s, %s" % (label, mname), float("nan"), "instr/update",
                                 "callgrind (valgrind not installed)", None,
                                 "<= %g instr/update" % KERNEL_TARGET, False))
            p = subprocess.run([EXE] + args + ["--sweeps", "10" if quick else "50"],
                               stdout=subprocess.PIPE, text=True, check=True)
            info = json.loads(p.stdout.strip().splitlines()[-1])
            ratio = info["updates_per_s"] / info["memcpy_cells_per_s"] if info["memcpy_cells_per_s"] else None
            figs.append(_fig("harmonic kernel %s, %s: updates/s" % (label, mname), info["updates_per_s"],
                             "updates/s", "memcpy of the same field(s), cells/s, same process", ratio,
                             "report (fraction of the memcpy rate)", True))
    return figs


# --- 2. multigrid ------------------------------------------------------------

def solve(mp, family, k, extra=()):
    p = subprocess.run([EXE, "solve", mp, "--solver", "multigrid", "--k", str(k), "--json",
                        "--max-sweeps", str(CAP_SWEEPS)] + _wrap_args(family) + list(extra),
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    return json.loads(p.stdout.strip().splitlines()[0])


def multigrid_figures(quick):
    figs = []
    sizes = (64,) if quick else (64, 128, 256)
    for n in sizes:
        for family in FAMILIES:
            for k in (1.0, 0.98):
                d = solve(_map(family, n), family, k)
                v = d["vcycles"]
                conv = bool(d["converged"])
                # the cycle is a W-cycle (MG_GAMMA 2, harmonic_mg_internal.h); the target is the issue's
                # "30 V-cycles (or the equivalent work)", the sweep equivalents say the work
                figs.append(_fig("harmonic multigrid W-cycles to 1e-6, %s_%d k=%g (%.0f sweep eq.)%s" %
                                 (family, n, k, d["sweep_equivalent"], "" if conv else
                                  " (not converged within %d sweep equivalents)" % CAP_SWEEPS),
                                 v, "W-cycles", "residual <= 1e-6 (the data are in [0, 1]: relative)",
                                 None, "<= %d cycles" % VCYCLE_TARGET, conv and v <= VCYCLE_TARGET))
    return figs


# --- 3. SciPy ------------------------------------------------------------------

def read_map(path):
    with open(path) as f:
        rows = [ln.rstrip("\r\n") for ln in f if ln.strip("\r\n")]
    return rows


def scipy_solve(rows, wrap, k):
    """phi (list of rows of floats) and seconds spent in spsolve."""
    import numpy as np
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl
    R, C = len(rows), len(rows[0])
    t = [[rows[r][c] for c in range(C)] for r in range(R)]
    src = None
    for r in range(R):
        for c in range(C):
            if t[r][c] == "S":
                src = (r, c)
                t[r][c] = "."

    def nbrs(r, c):
        out = []
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if wrap:
                rr %= R
                cc %= C
            out.append((rr, cc) if 0 <= rr < R and 0 <= cc < C else None)
        return out
    reached = [[False] * C for _ in range(R)]
    dq = collections.deque()
    for r in range(R):
        for c in range(C):
            if t[r][c] == "G":
                reached[r][c] = True
                dq.append((r, c))
    while dq:
        r, c = dq.popleft()
        for q in nbrs(r, c):
            if q is not None and t[q[0]][q[1]] == "." and not reached[q[0]][q[1]]:
                reached[q[0]][q[1]] = True
                dq.append(q)
    secs = 0.0
    fields = {}
    for f, w in (("D", k), ("N", 1.0 - k)):
        if w <= 0:
            continue
        idx = {}
        for r in range(R):
            for c in range(C):
                if t[r][c] == "." and reached[r][c] and not (f == "N" and (r, c) == src):
                    idx[(r, c)] = len(idx)
        I, J, V = [], [], []
        b = np.zeros(len(idx))
        for (r, c), i in idx.items():
            den = 0
            for q in nbrs(r, c):
                if q is None:
                    if f == "D":
                        den += 1
                        b[i] += 1.0
                    continue
                tq = t[q[0]][q[1]]
                if tq == "#":
                    if f == "D":
                        den += 1
                        b[i] += 1.0
                    continue
                den += 1
                if q in idx:
                    I.append(i)
                    J.append(idx[q])
                    V.append(-1.0)
                elif tq == "G":
                    pass
                else:   # the source (phi_N = 1) or, for phi_D, nothing else is unrelaxed and free
                    b[i] += 1.0
            I.append(i)
            J.append(i)
            V.append(float(den))
        A = sp.csc_matrix((V, (I, J)), shape=(len(idx), len(idx)))
        t0 = time.perf_counter()
        x = spl.spsolve(A, b)
        secs += time.perf_counter() - t0
        phi = [[1.0 if t[r][c] != "G" else 0.0 for c in range(C)] for r in range(R)]
        if f == "N" and src is not None:
            phi[src[0]][src[1]] = 1.0
        for (r, c), i in idx.items():
            phi[r][c] = float(x[i])
        fields[f] = phi
    out = [[0.0] * C for _ in range(R)]
    for r in range(R):
        for c in range(C):
            out[r][c] = sum(w * fields[f][r][c] for f, w in (("D", k), ("N", 1.0 - k)) if f in fields)
    return out, secs


def scipy_figures(quick, out_dir):
    try:
        import scipy  # noqa: F401
    except ImportError:
        return [_fig("harmonic multigrid vs scipy spsolve (SciPy not installed: tools/requirements-bench.txt)",
                     float("nan"), "x", "scipy.sparse.linalg.spsolve", None, ">= %gx" % SCIPY_TARGET, False)]
    figs = []
    fams = ("rooms",) if quick else FAMILIES
    n = 128 if quick else 256
    for family in fams:
        for k in (1.0, 0.98):
            mp = _map(family, n)
            csv = os.path.join(out_dir, "harmonic_%s_%d_%g.csv" % (family, n, k))
            d = solve(mp, family, k, ["--csv", csv])
            ref, ts = scipy_solve(read_map(mp), family in PERIODIC, k)
            err = 0.0
            with open(csv) as f:
                for r, line in enumerate(f):
                    for c, v in enumerate(line.strip().split(",")):
                        err = max(err, abs(float(v) - ref[r][c]))
            tm = d["seconds"]
            ratio = ts / tm if tm > 0 else None
            conv = bool(d["converged"])
            figs.append(_fig("harmonic multigrid %d^2 to 1e-6 vs scipy spsolve, %s k=%g (max |phi - phi_scipy| "
                             "%.2e%s)" % (n, family, k, err, "" if conv else ", multigrid not converged"), tm, "s",
                             "scipy.sparse.linalg.spsolve (%.4f s)" % ts, ratio, ">= %gx (goal 50x)" % SCIPY_TARGET,
                             conv and ratio is not None and ratio >= SCIPY_TARGET))
            figs.append(_fig("harmonic multigrid %d^2 max error vs scipy spsolve, %s k=%g" % (n, family, k), err, "",
                             "scipy.sparse.linalg.spsolve solution", None, "report", True))
    return figs


def run(quick, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    if not os.path.exists(EXE):
        raise RuntimeError("bench_harmonic: %s is missing (make all)" % EXE)
    return kernel_figures(quick, out_dir) + multigrid_figures(quick) + scipy_figures(quick, out_dir)


def main(argv=None):
    ap = argparse.ArgumentParser(description="harmonic benchmark figures")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench", "harmonic"))
    a = ap.parse_args(argv)
    t0 = time.time()
    figs = run(a.quick, a.out)
    for fg in figs:
        ratio = "" if fg["ratio"] is None else " ratio %.3g" % fg["ratio"]
        print("%-5s %s: %.4g %s%s [%s; target %s]" % ("ok" if fg["met"] else "MISS", fg["name"], fg["value"],
                                                      fg["unit"], ratio, fg["reference"], fg["target"]))
    with open(os.path.join(a.out, "harmonic.json"), "w") as f:
        json.dump(figs, f, indent=1)
    print("bench_harmonic: %d figures in %.1f s" % (len(figs), time.time() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
