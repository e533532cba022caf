"""Contact encounters of a field run: the sim's ground truth of physical contact against what
the firmware sensed (its CONTACT mode), from the run's log (issue 17 section 2).

The periods: the logged ARM_STATEs in the order of their seq, the first copy of a re-sent seq
(one per 1 ms control period); each carries the sim's truth_contact (1 if some physics step
of the period had a contact of the arm with a box or the wall) and truth_contact_force (N,
the largest contact force magnitude on the arm over those steps). The firmware's mode of a
period is ARM_COMMAND.mode of the (first) command that answered that state (state_seq = seq);
a period no command answered has none (-1).

An encounter is a maximal run of periods with truth_contact = 1, where runs separated by a
gap shorter than GAP_S (0.3 s, from the last contact period of one run to the first of the
next) belong to the same encounter. Per encounter:

  t_start_s, t_end_s    the times of its first and last contact period (s, sim time)
  peak_force_N          the largest truth_contact_force in it
  separations           the gaps inside it: contact -> no contact -> contact again
  detection_latency_ms  the time of the first period at or after t_start_s whose mode is
                        CONTACT minus the start of the period t_start_s ends (t_start_s less
                        one period: the contact's first physics step lies in that period), in
                        ms: an upper bound, 1 ms for a contact the firmware saw in the first
                        state that shows it; 0 when the firmware was already in CONTACT in the
                        period before; null when it was not in CONTACT at any period from
                        t_start_s to t_end_s + DETECT_AFTER_END_S (0.1 s)
  following_force_N     {p10, p50, p90} of truth_contact_force over the encounter's periods
                        with truth_contact = 1 and mode CONTACT at least FOLLOW_AFTER_S
                        (0.1 s) after t_start_s (the impact and the reflex left out: the force
                        the arm keeps while it follows the obstacle); null with fewer than
                        MIN_FOLLOW_PERIODS (20) such periods
  following_torque_Nm   {p10, p50, p90} of |ARM_STATE.tau_ext| over the same periods (N m: the
                        sim's exact external joint torques, what following_force regulates;
                        null as following_force_N)

and over the run (figures()): contact_encounters (the list), peak_contact_force_N (the largest
peak, null without encounters), false_contacts (the firmware's CONTACT episodes, rising edges
of mode == CONTACT over the answered periods, with no truth_contact period within
FALSE_CONTACT_S = 50 ms before or after their start), contact_sensing and following_force (the
scenario's values: where the firmware's external torques came from, the target contact torque
norm while following, N m, null when the scenario has no such key).

periods(rl) -> dict of arrays; find(t, contact, force, mode) -> the encounters;
false_contacts(t, contact, mode) -> int; figures(rl, contact_sensing, following_force) -> dict.
"""
import numpy as np

GAP_S = 0.3                 # s: a shorter gap without contact does not end an encounter
FOLLOW_AFTER_S = 0.1        # s: following force counted from this long after the start
DETECT_AFTER_END_S = 0.1    # s: a CONTACT this long after the encounter's end still detects it
FALSE_CONTACT_S = 0.05      # s: a CONTACT episode without truth contact this close is false
MIN_FOLLOW_PERIODS = 20     # fewer following periods: no following_force_N
MODE_CONTACT = 2


def periods(rl):
    """The control periods of a log: {'t' s, 'contact' bool, 'force' N, 'mode' (-1: no command
    answered the state), 'tau_ext_hat' N m (norm, NaN where unanswered)} in the order of seq,
    the first copy of a re-sent state; None when the log has no ground truth columns."""
    st, c = rl.state, rl.command
    if 'truth_contact' not in st or 'truth_contact_force' not in st:
        return None
    seq = np.asarray(st['seq'])
    useq, first = np.unique(seq, return_index=True)
    n = len(useq)
    out = {'t': np.asarray(st['utime'])[first] / 1e6,
           'contact': np.asarray(st['truth_contact'])[first] != 0,
           'force': np.asarray(st['truth_contact_force'], dtype=float)[first],
           'mode': np.full(n, -1, dtype=np.int64),
           'tau_ext': (np.linalg.norm(np.asarray(st['tau_ext'], dtype=float)[first], axis=1)
                       if 'tau_ext' in st and len(st['tau_ext']) == len(seq) else np.full(n, np.nan)),
           'tau_ext_hat': np.full(n, np.nan)}
    ss = np.asarray(c.get('state_seq', np.zeros(0, dtype=np.int64)))
    if n == 0 or len(ss) == 0:
        return out
    pos = np.clip(np.searchsorted(useq, ss), 0, n - 1)
    ans = (ss >= 0) & (useq[pos] == ss)
    p = pos[ans]
    up, fi = np.unique(p, return_index=True)          # the first command answering each state
    out['mode'][up] = np.asarray(c['mode'])[ans][fi]
    te = c.get('tau_ext_hat')
    if te is not None and len(te) == len(ss):
        out['tau_ext_hat'][up] = np.linalg.norm(np.asarray(te, dtype=float)[ans][fi], axis=1)
    return out


def _runs(b):
    """(starts, ends) of the runs of True in b, ends inclusive."""
    d = np.diff(np.concatenate([[0], b.astype(np.int8), [0]]))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1


def _pct(x):
    return {f'p{q}': round(float(np.percentile(x, q)), 3) for q in (10, 50, 90)}


def find(t, contact, force, mode, tau_ext=None):
    """The encounters of the periods (arrays in time order; see the module doc)."""
    t, contact = np.asarray(t, dtype=float), np.asarray(contact, dtype=bool)
    force, mode = np.asarray(force, dtype=float), np.asarray(mode)
    tau_ext = np.full(len(t), np.nan) if tau_ext is None else np.asarray(tau_ext, dtype=float)
    starts, ends = _runs(contact)
    if not len(starts):
        return []
    groups = [[starts[0], ends[0], 0]]
    for a, b in zip(starts[1:], ends[1:]):
        g = groups[-1]
        if t[a] - t[g[1]] < GAP_S - 1e-9:
            g[1], g[2] = b, g[2] + 1
        else:
            groups.append([a, b, 0])
    in_contact = mode == MODE_CONTACT
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out = []
    for a, b, sep in groups:
        t0, t1 = float(t[a]), float(t[b])
        lat = None
        k = np.flatnonzero(in_contact[a:] & (t[a:] <= t1 + DETECT_AFTER_END_S + 1e-9))
        if a > 0 and in_contact[a - 1]:
            lat = 0.0
        elif len(k):
            lat = round((float(t[a + k[0]]) - t0 + period) * 1e3, 3)
        sl = slice(a, b + 1)
        fol = contact[sl] & in_contact[sl] & (t[sl] >= t0 + FOLLOW_AFTER_S - 1e-9)
        out.append({'t_start_s': round(t0, 4), 't_end_s': round(t1, 4),
                    'peak_force_N': round(float(np.max(force[sl])), 3),
                    'separations': int(sep), 'detection_latency_ms': lat,
                    'following_force_N': (_pct(force[sl][fol]) if fol.sum() >= MIN_FOLLOW_PERIODS
                                          else None),
                    'following_torque_Nm': (_pct(tau_ext[sl][fol])
                                            if fol.sum() >= MIN_FOLLOW_PERIODS and
                                            np.isfinite(tau_ext[sl][fol]).all() else None)})
    return out


def false_contacts(t, contact, mode):
    """The firmware's CONTACT episodes (rising edges over the periods a command answered)
    with no truth contact period within FALSE_CONTACT_S of their start."""
    t, contact, mode = np.asarray(t, dtype=float), np.asarray(contact, dtype=bool), np.asarray(mode)
    ans = mode >= 0
    m, ta = mode[ans] == MODE_CONTACT, t[ans]
    rise = np.flatnonzero(m & ~np.concatenate([[False], m[:-1]]))
    tc = t[contact]
    n = 0
    for i in rise:
        j = np.searchsorted(tc, ta[i] - FALSE_CONTACT_S - 1e-9)
        if j >= len(tc) or tc[j] > ta[i] + FALSE_CONTACT_S + 1e-9:
            n += 1
    return n


def figures(rl, contact_sensing=None, following_force=None):
    """The summary.json keys of a field run (the module doc); the figures are None when the
    log is missing or has no ground truth."""
    out = {'contact_encounters': None, 'contact_sensing': contact_sensing,
           'following_force': following_force, 'false_contacts': None,
           'peak_contact_force_N': None}
    p = periods(rl) if rl is not None else None
    if p is None:
        return out
    enc = find(p['t'], p['contact'], p['force'], p['mode'], p['tau_ext'])
    out['contact_encounters'] = enc
    out['false_contacts'] = false_contacts(p['t'], p['contact'], p['mode'])
    out['peak_contact_force_N'] = max(e['peak_force_N'] for e in enc) if enc else None
    return out


def summary_line(s):
    """The printed summary's `contact` line of a field run (None when there are no figures)."""
    enc = s.get('contact_encounters')
    if enc is None:
        return None
    parts = [f"{len(enc)} encounter(s)"]
    if enc:
        lat = [e['detection_latency_ms'] for e in enc if e['detection_latency_ms'] is not None]
        und = len(enc) - len(lat)
        fol = [e['following_force_N']['p50'] for e in enc if e['following_force_N']]
        tq = [e['following_torque_Nm'] for e in enc if e.get('following_torque_Nm')]
        rng = lambda v, f: (f.format(min(v)) if min(v) == max(v)
                            else f.format(min(v)) + '-' + f.format(max(v)))
        parts[0] += (f": peak {s['peak_contact_force_N']:.1f} N (max), "
                     f"{sum(e['separations'] for e in enc)} separations, latency "
                     + (rng(lat, '{:.1f}') + ' ms' if lat else 'n/a')
                     + (f" ({und} undetected)" if und else '')
                     + (', following p50 ' + rng(fol, '{:.1f}') + ' N' if fol else '')
                     + (', following torque p10-p90 ' + rng([x['p10'] for x in tq], '{:.1f}') + ' to '
                        + rng([x['p90'] for x in tq], '{:.1f}') + ' N m' if tq else ''))
    tgt = s.get('following_force')
    return ('contact         ' + '; '.join(parts) + f"; {s.get('false_contacts')} false contact(s)"
            + f"; sensing {s.get('contact_sensing')}"
            + (f", target {tgt:g} N m" if tgt else ''))
