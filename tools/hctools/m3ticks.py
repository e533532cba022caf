"""Instructions per tick on the Cortex-M3 (target=m3, docs/m3_target.md).

The QEMU plugin build/m3img/tickcount.so writes one line per tick, `index count` (guest
instructions from pil_tick_begin to pil_tick_end: the decode of the tick's input, loop_step,
the packing and sending of its output); the bridge writes, in the same order, one line per
tick's output, `tick mode relax_work state` (COUNTS.modes). Line k of one goes with line k of
the other. figures() turns both into summary.json's m3_tick_instructions and the verdict.
"""
import os

from . import logread

MODE_NAMES = logread.MODE_NAMES


def _read(path, columns):
    """The whole-number columns of a counts or modes file (# comments), one row per tick."""
    import numpy as np
    t = np.loadtxt(path, dtype=np.int64, comments='#', ndmin=2)
    if t.size and t.shape[1] != columns:
        raise ValueError(f'{path}: {t.shape[1]} columns, expected {columns}')
    return t.reshape(-1, columns)


def _stats(counts, ticks):
    """median / p99 / max (nearest rank: counts a tick really took) and the tick of the max."""
    import numpy as np
    if len(counts) == 0:
        return None
    pct = np.percentile(counts, [50, 99], method='inverted_cdf')
    imax = int(np.argmax(counts))
    return {'ticks': int(len(counts)), 'median': int(pct[0]), 'p99': int(pct[1]),
            'max': int(counts[imax]), 'max_tick': int(ticks[imax])}


def figures(counts_path, budget, final_tick=None):
    """(figures dict, failures list). figures: m3_tick_instructions {all: stats, by_mode:
    {MODE: stats}, relaxing: stats of the ticks that relaxed the field}, m3_tick_budget,
    over_budget (ticks above it)."""
    failures = []
    modes_path = counts_path + '.modes'
    try:
        counts = _read(counts_path, 2)[:, 1]
        modes = _read(modes_path, 4)
    except (OSError, ValueError) as e:
        return ({'m3_tick_budget': budget, 'm3_tick_instructions': None},
                [f'the M3 instruction counts cannot be read: {e}'])
    n = min(len(counts), len(modes))
    if abs(len(counts) - len(modes)) > 1:
        # one line may be missing at the end (QEMU stopped while the last output was sent)
        failures.append(f'the M3 instruction counts ({len(counts)} ticks, {counts_path}) and the '
                        f"board's outputs ({len(modes)}, {modes_path}) do not pair up")
    if final_tick is not None and n + 1 < final_tick:
        failures.append(f'the M3 instruction counts cover {n} ticks of the {final_tick} the '
                        f'board ran: the count stopped half-way')
    counts, modes = counts[:n], modes[:n]
    ticks = modes[:, 0] - 1                    # the output carries l->tick after the tick
    fig = {'all': _stats(counts, ticks), 'by_mode': {}, 'relaxing': None}
    for code in sorted(set(int(c) for c in modes[:, 1])):
        sel = modes[:, 1] == code
        fig['by_mode'][MODE_NAMES.get(code, str(code))] = _stats(counts[sel], ticks[sel])
    sel = modes[:, 2] > 0
    fig['relaxing'] = _stats(counts[sel], ticks[sel])
    if sel.any():
        fig['relax_visits'] = int(modes[sel, 2].sum())
    over = [(int(ticks[i]), int(counts[i]), MODE_NAMES.get(int(modes[i, 1]), str(modes[i, 1])))
            for i in range(n) if counts[i] > budget]
    if over:
        t, c, m = max(over, key=lambda x: x[1])
        failures.append(f'{len(over)} tick(s) over the M3 budget of {budget} instructions; the '
                        f'worst: tick {t} ({m}, t = {t / 1000:.3f} s) took {c}')
    return ({'m3_tick_instructions': fig, 'm3_tick_budget': budget,
             'm3_ticks_over_budget': len(over),
             'm3_counts_file': os.path.relpath(counts_path)}, failures)


def summary_line(s):
    """The summary's m3 line, or None."""
    f = s.get('m3_tick_instructions')
    if not f or not f.get('all'):
        return None
    a = f['all']
    modes = ', '.join(f"{m} {v['median']}/{v['max']}" for m, v in f['by_mode'].items() if v)
    return (f"m3              instructions per tick median {a['median']}, p99 {a['p99']}, max "
            f"{a['max']} (tick {a['max_tick']}) of a budget of {s['m3_tick_budget']}: "
            f"{s['m3_ticks_over_budget']} over; by mode (median/max): {modes}")
