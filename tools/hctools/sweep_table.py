"""What a sweep reports per point: the metric (a summary.json field), the stability class,
and the table tools/sweep prints with its legend."""
import math

from .sweep_grid import fmt_value

DEFAULT_METRICS = ('normal_force_pp_N', 'max_tracking_err_rad')


def field(summary, name):
    cur = summary
    for part in name.split('.'):
        if isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            return None
    return cur


def metric_value(summary, name):
    """The metric of one summary: a number, a bool as 0/1, a list (per joint) as its max;
    None when absent or not a number."""
    if not summary:
        return None
    v = field(summary, name)
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, list):
        nums = [float(x) for x in v if isinstance(x, (int, float)) and not isinstance(x, bool)
                and math.isfinite(x)]
        return max(nums) if nums else None
    return None


def choose_metric(points):
    for name in DEFAULT_METRICS:
        if any(metric_value(p['summary'], name) is not None for p in points):
            return name
    return DEFAULT_METRICS[-1]


_UNITS = (('_rad', 'rad'), ('_N', 'N'), ('_us', 'us'), ('_s', 's'), ('_J', 'J'))


def metric_label(name, points):
    unit = {'h0': 'm/N', 'h0_bound': 'm/N'}.get(name.split('.')[-1])
    for suf, u in _UNITS:
        if unit is None and name.endswith(suf):
            unit = u
    per_joint = any(isinstance(field(p['summary'] or {}, name), list) for p in points)
    words = METRIC_WORDS.get(name.split('.')[-1])
    return ((f'{words} ({name})' if words else name) + (', max over joints' if per_joint else '')
            + (f' [{unit}]' if unit else ''))


def stability(point):
    """'failed', 'stable', 'oscillating' (contact_stable in the summary) or 'ok'."""
    if not point['ok']:
        return 'failed'
    cs = (point['summary'] or {}).get('contact_stable')
    if cs is None:
        return 'ok'
    return 'stable' if cs else 'oscillating'


def _fmt_metric(v):
    return '-' if v is None else f'{v:.4g}'


def _values_text(p):
    return ' '.join(f'{k}={fmt_value(v)}' for k, v in p['values'].items())


# what a metric column holds, for the table's legend and the map's axis (the summary field's
# name follows in parentheses); a field not listed here is shown by its name and unit
METRIC_WORDS = {
    'normal_force_pp_N': 'normal force peak-to-peak over the judge window',
    'normal_force_mean_N': 'normal force mean over the judge window',
    'max_tracking_err_rad': 'largest tracking error',
    'tracking_rms_rad': 'RMS tracking error',
    'max_penetration_m': 'deepest wall penetration',
    'min_clearance_m': 'smallest link-obstacle clearance',
    'max_contact_force_N': 'largest obstacle contact force',
    'time_to_goal_s': 'time to the goal',
    'path_length_rad': 'joint path length',
    'max_tick_us': 'longest firmware tick',
    'deadline_misses': 'firmware deadline misses',
}
# normal_force_pp_N of a stable contact is the sensor noise, ~0.15 N for wrench_noise 0.05 N
# (docs/scenarios.md, the contact rule): the table says so when values sit there
NOISE_FLOOR_PP_N = 0.3


def table_legend(sw):
    """The lines under the sweep table: what `expect met` and the metric mean."""
    pts = sw['points']
    exp = sorted({(p['summary'] or {}).get('expect') for p in pts} - {None})
    out = [f"expect met: the point's run went through and met its expectation "
           f"(expect = {', '.join(exp) or '?'}); it is not the contact's stability, which is "
           f"the `stable` column (the contact rule, docs/scenarios.md): an oscillating point "
           f"can meet expect = NO_SAFE_STOP"]
    m = sw['metric']
    words = METRIC_WORDS.get(m)
    if words:
        out.append(f"{m}: {words}")
    if m == 'normal_force_pp_N':
        low = [p for p in pts if p['metric'] is not None and p['metric'] < NOISE_FLOOR_PP_N]
        if low:
            out.append(f"{len(low)} point(s) below {NOISE_FLOOR_PP_N:g} N peak-to-peak: the "
                       f"force sensor's noise floor (wrench_noise 0.05 N gives ~0.15 N over the "
                       f"window), so stable points show (nearly) the same value; not a bug")
    return out


def print_table(sw):
    pts = sw['points']
    nok = sum(p['ok'] for p in pts)
    metric = sw['metric']
    print(f"---- sweep {sw['scenario']}: {len(pts)} points, {nok} ok, {len(pts) - nok} failed, "
          f"{sw['workers']} worker(s), {sw['wall_seconds']:.1f} s wall " + '-' * 10)
    keys = [v['key'] for v in sw['varied']]
    cols = ['#'] + [f"{k} ({sw['varied'][i]['unit']})" if sw['varied'][i]['unit'] else k
                    for i, k in enumerate(keys)] + ['expect met', metric, 'stable']
    has_bound = any((p['summary'] or {}).get('h0_satisfies_bound') is not None for p in pts)
    if has_bound:
        cols.append('h0 < bound')
    rows = []
    for p in pts:
        s = p['summary'] or {}
        cs = s.get('contact_stable')
        r = [str(p['index'])] + [fmt_value(p['values'][k]) for k in keys] + \
            ['yes' if p['ok'] else 'FAILED', _fmt_metric(p['metric']),
             '-' if cs is None else ('yes' if cs else 'no')]
        if has_bound:
            hb = s.get('h0_satisfies_bound')
            r.append('-' if hb is None else ('yes' if hb else 'no'))
        rows.append(r)
    w = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(cols)]
    print('  '.join(c.ljust(w[i]) for i, c in enumerate(cols)).rstrip())
    for r in rows:
        print('  '.join(x.ljust(w[i]) for i, x in enumerate(r)).rstrip())
    for line in table_legend(sw):
        print(line)
    for p in pts:
        if not p['ok']:
            print(f"FAILED: point {p['index']} ({_values_text(p)}): {p['failure']}")
