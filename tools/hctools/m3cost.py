"""tools/m3cost RUN: the relaxation's cost model (firmware/harmonic/harmonic_cost.h) against
what the Cortex-M3 took, tick by tick, in a target=m3 lockstep field run.

The board's counts (RUN/m3_ticks.txt, the tickcount plugin) say how many instructions each
tick took; the model's items of each tick (row steps, runs, simple cells swept and checked,
other cells, labelling cells, learned obstacles) come from replaying the run's states into the
host firmware with HC_COST_TRACE (the same code, so the same items: the replay also checks
that the commands are bit-identical). A least-squares fit of the counts on the items gives
what each item costs on the M3; the table puts it beside the model's constant. The model is
safe where the constant is at least the measured cost. The last line is the check that
matters for the budget: the most a tick took beyond its modelled relaxation cost, which must
stay below m3_tick_budget - relax_cost.

  tools/m3cost RUN [--budget N]

Exit status: 0 the table printed and the rest of every tick fits (budget - relax_cost);
1 it does not; 2 bad input (not an m3 field run, the replay failed).
"""
import argparse
import os
import re
import subprocess
import sys

from . import ROOT

ITEMS = [('rows', 'HCOST_ROW', 'row steps'),
         ('runs', 'HCOST_RUN', 'runs of simple or skipped cells'),
         ('simple', 'HCOST_SIMPLE', 'simple cells swept (SOR)'),
         ('simple_check', 'HCOST_SIMPLE_CHECK', 'simple cells checked'),
         ('other', 'HCOST_OTHER', 'other cells (ring, next to an obstacle)'),
         ('label', 'HCOST_LABEL', 'cells of the resumable labelling'),
         ('learn', None, 'learned obstacles (local update)')]


class BadInput(Exception):
    pass


def model_constants(path=os.path.join(ROOT, 'firmware', 'harmonic', 'harmonic_cost.h')):
    """The #define NAME value lines of harmonic_cost.h, as ints."""
    with open(path) as fh:
        return {m.group(1): int(m.group(2))
                for m in re.finditer(r'^#define (HCOST_\w+) (\d+)', fh.read(), re.M)}


def _rows(path, width):
    out = []
    with open(path) as fh:
        for line in fh:
            if line.startswith('#'):
                continue
            f = line.split()
            if len(f) == width:          # (a line cut by a run that stopped mid-write is skipped)
                out.append([int(x) for x in f])
    return out


def analyse(run, budget=None, quiet=False):
    import numpy as np
    counts = os.path.join(run, 'm3_ticks.txt')
    modes = counts + '.modes'
    if not (os.path.isfile(counts) and os.path.isfile(modes)):
        raise BadInput(f'{run}: no m3_ticks.txt(.modes): not a target=m3 run')
    c = _rows(counts, 2)
    m = _rows(modes, 4)
    n = min(len(c), len(m))
    y = np.array([c[k][1] for k in range(n) if m[k][3] == 1], dtype=float)
    trace = os.path.join(run, 'cost_trace.txt')
    env = dict(os.environ, HC_COST_TRACE=trace)
    p = subprocess.run([sys.executable, os.path.join(ROOT, 'tools', 'replay'), '-q',
                        '--max-states', str(len(y)), run], env=env, capture_output=True,
                       text=True, timeout=1800)
    if p.returncode != 0:
        raise BadInput(f'tools/replay {run} failed (exit {p.returncode}): '
                       f'{(p.stdout + p.stderr)[-600:]}')
    t = np.array(_rows(trace, 9), dtype=np.int64)
    if len(t) == 0:
        raise BadInput(f'{run}: the replay wrote no cost trace (not a field run?)')
    d = np.diff(np.vstack([np.zeros(t.shape[1], dtype=np.int64), t]), axis=0)
    x = d[t[:, 1] == 1][:, 2:].astype(float)    # the state ticks, as the board's
    k = min(len(x), len(y))
    x, y = x[1:k], y[1:k]                       # (the first tick also finishes the start)
    used = [j for j in range(len(ITEMS)) if x[:, j].sum() > 0]
    a = np.hstack([np.ones((len(y), 1)), x[:, used]])
    coef = np.linalg.lstsq(a, y, rcond=None)[0]
    const = model_constants()
    learn_model = const['HCOST_LEARN_BASE'] + const['HCOST_LEARN_PER_COL'] * 64
    model = np.array([const[ITEMS[j][1]] if ITEMS[j][1] else learn_model
                      for j in range(len(ITEMS))], dtype=float)
    modelled = x @ model
    rest = y - modelled
    budget = budget or 60000
    relax_cost = _relax_cost(run)
    lines = [f'm3cost: {run}: {len(y)} state ticks, {int((x.sum(axis=1) > 0).sum())} of them '
             f'with relaxation work',
             f'  {"item":44s} {"count":>10s} {"model":>7s} {"M3 (fit)":>9s}',
             f'  {"base: the rest of a field tick":44s} {len(y):10d} {"-":>7s} {coef[0]:9.1f}']
    worst_ratio = 0.0
    for i, j in enumerate(used):
        name, key, what = ITEMS[j]
        fit = coef[1 + i]
        worst_ratio = max(worst_ratio, fit / model[j])
        lines.append(f'  {what:44s} {int(x[:, j].sum()):10d} {int(model[j]):7d} {fit:9.1f}')
    ok = rest.max() <= budget - relax_cost
    lines.append(f'  tick instructions less the modelled relaxation: median {np.median(rest):.0f}, '
                 f'max {rest.max():.0f} (tick {int(np.argmax(rest)) + 2} of the state ticks); '
                 f'must stay <= m3_tick_budget - relax_cost = {budget} - {relax_cost} = '
                 f'{budget - relax_cost}: {"yes" if ok else "NO"}')
    lines.append(f'  worst tick {int(y.max())} instructions, its model cost {int(modelled[np.argmax(y)])}; '
                 f'largest fit/model ratio {worst_ratio:.2f}')
    if not quiet:
        print('\n'.join(lines))
    return {'ok': bool(ok), 'rest_max': float(rest.max()), 'fit': dict(zip(
        ['base'] + [ITEMS[j][0] for j in used], [float(v) for v in coef])), 'lines': lines}


def _relax_cost(run):
    """--relax-cost of the run's firmware command line (firmware.log's first line), or the
    default 36000."""
    try:
        with open(os.path.join(run, 'firmware.log')) as fh:
            m = re.search(r'--relax-cost (\d+)', fh.readline())
        return int(m.group(1)) if m else 36000
    except OSError:
        return 36000


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/m3cost', description=__doc__.split('\n\n', 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('run', help='an output folder of `tools/run SCENARIO target=m3 clock=lockstep`')
    ap.add_argument('--budget', type=int, help='m3_tick_budget (default 60000)')
    a = ap.parse_args(argv)
    try:
        r = analyse(a.run, a.budget)
    except BadInput as e:
        print(f'm3cost: {e}', file=sys.stderr)
        return 2
    return 0 if r['ok'] else 1
