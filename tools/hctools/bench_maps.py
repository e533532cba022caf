"""Generator of the harmonic multigrid benchmark map set, maps/bench/ (checked in).

    PYTHONPATH=tools .venv/bin/python -m hctools.bench_maps [--out maps/bench]

Families, each at 64, 128 and 256 cells a side (deterministic: fixed seeds):
  rooms_N      open rooms: the four-room layout of maps/rooms_N.map (copied)
  maze_N       a perfect maze (depth-first, seed 1) with corridors and walls
               N/32 cells wide: 16 x 16 maze cells, one long winding path
  clutter_N    dense random clutter: 35 % of 2 x 2 blocks obstacles (seed 2),
               goal top right, start bottom left, a path exists (checked)
  periodic_N   both axes periodic (solve with --periodic xy): sparse random
               square posts (seed 3), goal and start half a period apart
  cspace_N     the arm's c-space (harmonic cspace, the command documented for
               maps/arm_box.map, at N x N; solve with --periodic xy)
Which maps are periodic: MAPS[name]["periodic"] below, read by bench_harmonic.
"""
import argparse
import os
import random
import shutil
import subprocess
import sys

SIZES = (64, 128, 256)
FAMILIES = ("rooms", "maze", "clutter", "periodic", "cspace")
ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))


def periodic(family):
    return family in ("periodic", "cspace")


def _grid(n, ch="."):
    return [[ch] * n for _ in range(n)]


def _connected(g, wrap, a, b):
    n = len(g)
    seen = {a}
    stack = [a]
    while stack:
        r, c = stack.pop()
        if (r, c) == b:
            return True
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr, cc = r + dr, c + dc
            if wrap:
                rr %= n
                cc %= n
            if 0 <= rr < n and 0 <= cc < n and g[rr][cc] != "#" and (rr, cc) not in seen:
                seen.add((rr, cc))
                stack.append((rr, cc))
    return False


def maze(n):
    rng = random.Random(1)
    m = 16                      # maze cells per side
    w = n // (2 * m)            # corridor and wall width in grid cells
    g = _grid(n, "#")
    seen = {(0, 0)}
    stack = [(0, 0)]

    def carve(r0, c0, r1, c1):
        for r in range(r0, r1):
            for c in range(c0, c1):
                g[r][c] = "."
    carve(w // 2, w // 2, w // 2 + w, w // 2 + w)
    while stack:
        r, c = stack[-1]
        nbrs = [(r + dr, c + dc) for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= r + dr < m and 0 <= c + dc < m and (r + dr, c + dc) not in seen]
        if not nbrs:
            stack.pop()
            continue
        rr, cc = rng.choice(nbrs)
        seen.add((rr, cc))
        y0, x0 = w // 2 + 2 * w * min(r, rr), w // 2 + 2 * w * min(c, cc)
        y1, x1 = w // 2 + 2 * w * max(r, rr) + w, w // 2 + 2 * w * max(c, cc) + w
        carve(y0, x0, y1, x1)
        stack.append((rr, cc))
    gr = gc = w // 2 + 2 * w * (m - 1)
    for r in range(gr, gr + w):
        for c in range(gc, gc + w):
            g[r][c] = "G"
    g[w // 2][w // 2] = "S"
    return g


def clutter(n):
    rng = random.Random(2)
    while True:
        g = _grid(n)
        for r in range(0, n, 2):
            for c in range(0, n, 2):
                if rng.random() < 0.35:
                    for rr in (r, r + 1):
                        for cc in (c, c + 1):
                            g[rr][cc] = "#"
        a, b = (n - 3, 2), (2, n - 3)
        for (r, c) in (a, b):
            for rr in range(r - 2, r + 3):
                for cc in range(c - 2, c + 3):
                    g[rr][cc] = "."
        if _connected(g, False, a, b):
            break
    g[b[0]][b[1]] = "G"
    g[a[0]][a[1]] = "S"
    return g


def periodic_map(n):
    rng = random.Random(3)
    while True:
        g = _grid(n)
        s = max(2, n // 32)
        for _ in range(n * n // (s * s * 6)):
            r, c = rng.randrange(n), rng.randrange(n)
            for rr in range(r, r + s):
                for cc in range(c, c + s):
                    g[rr % n][cc % n] = "#"
        a, b = (n // 2, n // 2), (0, 0)
        g[a[0]][a[1]] = "."
        g[b[0]][b[1]] = "."
        if _connected(g, True, a, b):
            break
    g[b[0]][b[1]] = "G"
    g[a[0]][a[1]] = "S"
    return g


def cspace(n, out):
    exe = os.path.join(ROOT, "build", "bin", "harmonic")
    subprocess.run([exe, "cspace", "--rows", str(n), "--cols", str(n), "--box", "0.35,0.25,0.6,0.45",
                    "--goal-ws", "0.2,0.7,0.08", "--det-min", "0.02", "--start", "-0.6,-1.2", "--out", out],
                   check=True, stderr=subprocess.DEVNULL)


def write(g, path):
    with open(path, "w") as f:
        for row in g:
            f.write("".join(row) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(ROOT, "maps", "bench"))
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    for n in SIZES:
        shutil.copyfile(os.path.join(ROOT, "maps", "rooms_%d.map" % n), os.path.join(a.out, "rooms_%d.map" % n))
        write(maze(n), os.path.join(a.out, "maze_%d.map" % n))
        write(clutter(n), os.path.join(a.out, "clutter_%d.map" % n))
        write(periodic_map(n), os.path.join(a.out, "periodic_%d.map" % n))
        cspace(n, os.path.join(a.out, "cspace_%d.map" % n))
    return 0


if __name__ == "__main__":
    sys.exit(main())
