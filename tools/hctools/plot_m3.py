"""m3_ticks.png of a target=m3 run (docs/m3_target.md): the instructions of every tick the
Cortex-M3 board ran, as the QEMU plugin counted them, against the run's m3_tick_budget.

left    instructions per tick over controller time, the mode shaded, the budget and the worst
        tick marked
middle  their histogram (log scale), the budget and the median
right   field runs: instructions over the cell visits the tick's relaxation spent (ticks with
        a state; the relaxation is bounded by its cost model in M3 instructions, relax_cost,
        so the visits vary at about the same instructions: tools/m3cost fits the model's
        items); other runs: per mode, the median and the worst tick
In place of timing.png, whose wall-clock tick durations say nothing about the board.
"""
import os

import numpy as np

from . import logread, m3ticks
from .plot_common import MODE_COLORS, _pyplot, _save, _shade_modes


def plot_m3(outdir, summary, title):
    """Writes outdir/m3_ticks.png; returns its path, or None without counts."""
    counts_path = os.path.join(outdir, 'm3_ticks.txt')
    try:
        counts = m3ticks._read(counts_path, 2)[:, 1]
        modes = m3ticks._read(counts_path + '.modes', 4)
    except (OSError, ValueError):
        return None
    n = min(len(counts), len(modes))
    if n == 0:
        return None
    counts, modes = counts[:n], modes[:n]
    budget = summary.get('m3_tick_budget') or 60000
    period_s = (summary.get('tick_period_us') or 1000) / 1e6
    t = (modes[:, 0] - 1) * period_s               # controller time of each tick
    plt = _pyplot()
    fig, axs = plt.subplots(1, 3, figsize=(14, 4.2))
    ax = axs[0]
    for code in sorted(set(int(c) for c in modes[:, 1])):
        sel = modes[:, 1] == code
        ax.plot(t[sel], counts[sel], '.', ms=2, color=MODE_COLORS.get(code, 'k'),
                label=f'tick in {logread.MODE_NAMES.get(code, code)}')
    _shade_modes(ax, t, modes[:, 1])
    ax.axhline(budget, color='r', ls='--', lw=1, label=f'budget {budget}')
    i = int(np.argmax(counts))
    ax.plot([t[i]], [counts[i]], 'kx', ms=8, label=f'worst: {counts[i]} (tick {modes[i, 0] - 1})')
    ax.set_yscale('log')
    ax.set_xlabel('controller time [s]')
    ax.set_ylabel('instructions per tick')
    ax.set_title('every tick on the M3 (QEMU plugin)', fontsize=10)
    ax.legend(fontsize=7, loc='best')
    ax = axs[1]
    top = max(int(counts.max()), budget) * 1.1
    ax.hist(counts, bins=np.linspace(0, top, 120), color='#1f77b4', label='ticks')
    ax.axvline(budget, color='r', ls='--', lw=1, label=f'budget {budget}')
    med = int(np.percentile(counts, 50, method='inverted_cdf'))
    ax.axvline(med, color='k', ls=':', lw=1, label=f'median {med}')
    ax.set_yscale('log')
    ax.set_xlabel('instructions per tick')
    ax.set_ylabel('ticks')
    ax.set_title(f'histogram of {n} ticks ({int((counts > budget).sum())} over the budget)',
                 fontsize=10)
    ax.legend(fontsize=8)
    ax = axs[2]
    state = modes[:, 3] == 1          # (a wait tick's line repeats the last relax_work)
    work = np.where(state, modes[:, 2], 0)
    if (work > 0).sum() > 10 and np.ptp(work) > 0:
        ax.plot(work[state], counts[state], '.', ms=2, alpha=0.5, label='tick with a state')
        ax.axhline(budget, color='r', ls='--', lw=1, label=f'budget {budget}')
        ax.set_xlabel('cell visits of the relaxation in the tick')
        ax.set_ylabel('instructions per tick')
        # the relaxation is bounded by its cost model (relax_cost, M3 instructions), not by
        # visits: a tick of few costly cells and one of many cheap ones take the same
        ax.set_title('the relaxation\'s share (bounded by relax_cost:\n'
                     'instructions, not visits; tools/m3cost fits the items)', fontsize=9)
    else:
        names, med_, worst = [], [], []
        for code in sorted(set(int(c) for c in modes[:, 1])):
            sel = modes[:, 1] == code
            names.append(logread.MODE_NAMES.get(code, str(code)))
            med_.append(np.percentile(counts[sel], 50, method='inverted_cdf'))
            worst.append(counts[sel].max())
        xs = np.arange(len(names))
        ax.bar(xs - 0.2, med_, 0.4, label='median')
        ax.bar(xs + 0.2, worst, 0.4, label='worst')
        ax.axhline(budget, color='r', ls='--', lw=1, label=f'budget {budget}')
        ax.set_xticks(xs, names)
        ax.set_xlabel('mode')
        ax.set_ylabel('instructions per tick')
        ax.set_title('per mode', fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    for a in axs[:2]:
        a.grid(alpha=0.3)
    fig.suptitle(f'{title}: instructions per tick on the Cortex-M3 (QEMU netduino2)')
    return _save(fig, os.path.join(outdir, 'm3_ticks.png'))
