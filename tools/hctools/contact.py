"""Contact with the wall: the normal force of a run and the one stability rule.

The rule (docs/scenarios.md, "Contact stability"), applied to the sensed normal force
f_n = n . wrench (ARM_STATE, n the wall normal towards the arm, >= 0 when pushing),
smoothed by a 5-sample (5 ms) moving average to take the sensor's white noise out
(the contact oscillation of wall_h0_0.0015 is a 6 Hz bounce with 20-30 ms impacts and passes it nearly unchanged):

  over the judgement window (the last judge_window seconds of the run) the contact is
  STABLE if the arm was in contact the whole window (every smoothed sample above the
  CONTACT off-threshold, no CONTACT exit in the firmware's modes there) and the
  peak-to-peak of the smoothed force is below 10 % of its mean; else OSCILLATING
  (or NO_CONTACT when the window never reached the on-threshold).

contact_lost_count: CONTACT -> other mode transitions of the firmware (ARM_COMMAND.mode of the
commands that answered a state, in the order of those states) over the whole run.
"""
import numpy as np

SMOOTH_SAMPLES = 5          # moving average of the judged force, samples (= ms at 1 kHz)
PP_FRACTION = 0.10          # peak-to-peak below this fraction of the mean: stable
MODE_CONTACT = 2


def normal_force(rl, normal):
    """(t s, f_n N) of every logged state (first copy of a re-sent seq)."""
    st = rl.state
    if len(st['seq']) == 0:
        return np.zeros(0), np.zeros(0)
    _, first = np.unique(st['seq'], return_index=True)
    first = np.sort(first)
    w = st['wrench'][first]
    f = normal[0] * w[:, 0] + normal[1] * w[:, 1]
    return st['utime'][first] / 1e6, f


def smooth(f, n=SMOOTH_SAMPLES):
    if len(f) < n:
        return f.copy()
    k = np.ones(n) / n
    return np.convolve(f, k, mode='valid')


def judge(rl, normal, window_s, force_on, force_off):
    """The contact figures of summary.json (see the module doc)."""
    t, f = normal_force(rl, normal)
    out = {'contact_stable': None, 'contact_verdict': None, 'normal_force_mean_N': None,
           'normal_force_pp_N': None, 'normal_force_max_N': None, 'contact_lost_count': None,
           'first_contact_s': None, 'judge_window_s': [None, None]}
    if len(t) == 0:
        return out
    out['normal_force_max_N'] = float(np.max(f))
    # the firmware's modes on the sim's clock: each command at the time of the state it
    # answered (ARM_COMMAND.utime is the firmware's own tick time on the realtime clock)
    c = rl.command
    st_seq, st_first = np.unique(rl.state['seq'], return_index=True)
    pos = np.searchsorted(st_seq, c['state_seq'])
    pos = np.clip(pos, 0, max(len(st_seq) - 1, 0))
    answers = (c['state_seq'] >= 0) & (len(st_seq) > 0) & (st_seq[pos] == c['state_seq'])
    modes = c['mode'][answers]
    c_t = rl.state['utime'][st_first[pos[answers]]] / 1e6
    in_contact = modes == MODE_CONTACT
    if in_contact.any():
        first = int(np.argmax(in_contact))
        out['first_contact_s'] = float(c_t[first])
        exits = np.flatnonzero(in_contact[:-1] & ~in_contact[1:])
        out['contact_lost_count'] = int(len(exits))
    else:
        out['contact_lost_count'] = 0
    t_end = float(t[-1])
    t0 = t_end - window_s
    out['judge_window_s'] = [t0, t_end]
    fs = smooth(f)
    ts = t[SMOOTH_SAMPLES - 1:] if len(f) >= SMOOTH_SAMPLES else t
    sel = ts >= t0
    if not sel.any():
        return out
    w = fs[sel]
    mean, pp = float(np.mean(w)), float(np.max(w) - np.min(w))
    out['normal_force_mean_N'], out['normal_force_pp_N'] = mean, pp
    cm_sel = c_t >= t0
    exits_in_window = 0
    if cm_sel.any():
        m = in_contact[cm_sel]
        exits_in_window = int(np.sum(m[:-1] & ~m[1:]))
    if np.max(w) < force_on and not in_contact[cm_sel].any():
        out['contact_verdict'] = 'NO_CONTACT'
        out['contact_stable'] = False
        return out
    held = bool(np.min(w) > force_off) and exits_in_window == 0
    stable = held and pp < PP_FRACTION * mean
    out['contact_stable'] = bool(stable)
    out['contact_verdict'] = 'STABLE' if stable else 'OSCILLATING'
    return out
