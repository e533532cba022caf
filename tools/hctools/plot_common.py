"""What every plot module shares: matplotlib.pyplot imported on first use (a fast --help),
the firmware's mode as background bands, and saving a file with progress reporting
(tools/run prints a line per file; plot.plot_run sets the callback)."""
import numpy as np

from . import logread

plt = None     # matplotlib.pyplot, imported by _pyplot() when a plot is drawn (a fast --help)

# every mode of logread.MODE_NAMES: IDLE, TRACKING, CONTACT, AT_GOAL, NO_PATH, SAFE_STOP
MODE_COLORS = {0: '#7f7f7f', 1: '#1f77b4', 2: '#ff7f0e', 3: '#2ca02c', 4: '#9467bd',
               5: '#d62728'}
MODE_ALPHA = 0.10


def _shade_modes(ax, t, mode):
    """Background bands of the firmware's mode, one colour per mode (MODE_COLORS)."""
    if len(t) == 0:
        return
    edges = np.flatnonzero(np.diff(mode)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(t) - 1]])
    labelled = set()
    for a, b in zip(starts, ends):
        m = int(mode[a])
        if m in MODE_COLORS:
            lab = logread.MODE_NAMES[m] if m not in labelled else None
            labelled.add(m)
            ax.axvspan(t[a], t[b], color=MODE_COLORS[m], alpha=MODE_ALPHA, lw=0,
                       label=f'mode {lab}' if lab else None)


def _pyplot():
    global plt
    if plt is None:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as p
        plt = p
    return plt


_progress = None
_t_last = 0.0


def report_progress(fn):
    """Sends each file written from now on to fn (None: to nobody); see saved()."""
    global _progress, _t_last
    import time
    _progress, _t_last = fn, time.monotonic()


def saved(path):
    """Every plot module calls this after writing a file (reports progress)."""
    global _t_last
    import time
    now = time.monotonic()
    if _progress is not None:
        _progress(path, now - _t_last)
    _t_last = now
    return path


def frame(path, i, n):
    """Animations call this per frame (progress every 10 frames)."""
    if _progress is not None and (i + 1) % 10 == 0 and i + 1 < n:
        _progress(path, None, (i + 1, n))


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return saved(path)
