"""Reading a run's LCM log (lcm-logger format) into numpy arrays, and the run's figures.

read_log(path) -> RunLog   (decoded messages of the project's channels + counts per channel)
figures(runlog) -> dict    (the log-derived part of summary.json)
"""
import collections

import lcm
import numpy as np

from . import use_generated_types

MODE_NAMES = {0: 'IDLE', 1: 'TRACKING', 2: 'CONTACT', 3: 'AT_GOAL', 4: 'NO_PATH', 5: 'SAFE_STOP'}
STOP_NAMES = {0: 'NONE', 1: 'STATE_TIMEOUT', 2: 'STATE_INVALID', 3: 'TRACKING_ERROR',
              4: 'SATURATION', 5: 'OPERATOR'}
SIM_STATUS_NAMES = {0: 'RUNNING', 1: 'DONE', 2: 'BLOWUP', 3: 'ERROR'}
# Modes in which the firmware follows its reference: the tracking error counts there.
CONTROLLING_MODES = (1, 2, 3)
PROBE_CHANNEL = 'HC_RUN_PROBE'   # published by tools/run to see that the logger listens


class RunLog:
    """Decoded content of one log. Arrays are empty (shape (0, ...)) when a channel is absent."""

    def __init__(self):
        self.counts = collections.Counter()     # channel -> events in the log
        self.state = {}      # seq, utime, theta, theta_dot, wrench, tau_applied, endpoint, t_log
        self.command = {}    # seq, state_seq, utime, tau, theta_d, theta_dot_d, mode, tick_us,
        #                      x_path, x_cmd, t_log
        self.ctrl_status = []   # hc.controller_status_t in log order
        self.ctrl_status_t_log = []   # their log time stamps, microseconds (wall)
        self.field = []         # hc.harmonic_field_t in log order (field mode)
        self.sim_status = []    # hc.sim_status_t in log order
        self.sim_status_t_log = []
        self.raw = collections.defaultdict(list)   # channel -> payload bytes (ARM_* only)
        self.wrist_config = None   # the last hc.wrist_config_t (passive wrist runs)
        self.wrist_state = []      # hc.wrist_state_t in log order
        self.decode_errors = collections.Counter()

    def final_ctrl_status(self):
        fin = [s for s in self.ctrl_status if s.is_final]
        return fin[-1] if fin else None

    def final_field(self):
        """The last HARMONIC_FIELD (the final one when the firmware exited cleanly)."""
        return self.field[-1] if self.field else None

    def final_sim_status(self):
        fin = [s for s in self.sim_status if s.is_final]
        return fin[-1] if fin else None


# Fields of the per-tick messages kept as columns (plus t_log, the recorder's time stamp).
STATE_FIELDS = ('seq', 'utime', 'theta', 'theta_dot', 'wrench', 'tau_applied', 'endpoint',
                'tau_ext', 'tau_motor', 'truth_contact_force', 'truth_contact')
COMMAND_FIELDS = ('seq', 'state_seq', 'utime', 'tau', 'theta_d', 'theta_dot_d', 'mode',
                  'tick_us', 'x_path', 'x_cmd', 'tau_ext_hat', 'brake')


def _collect(cols, msg, fields, t_log):
    for f in fields:
        cols[f].append(getattr(msg, f))
    cols['t_log'].append(t_log)


def read_log(path, keep_raw=False):
    hc = use_generated_types()
    log = lcm.EventLog(path, 'r')
    out = RunLog()
    st = collections.defaultdict(list)
    cm = collections.defaultdict(list)
    for ev in log:
        ch = ev.channel
        out.counts[ch] += 1
        try:
            if ch == 'ARM_STATE':
                _collect(st, hc.arm_state_t.decode(ev.data), STATE_FIELDS, ev.timestamp)
            elif ch == 'ARM_COMMAND':
                _collect(cm, hc.arm_command_t.decode(ev.data), COMMAND_FIELDS, ev.timestamp)
            elif ch == 'CONTROLLER_STATUS':
                out.ctrl_status.append(hc.controller_status_t.decode(ev.data))
                out.ctrl_status_t_log.append(ev.timestamp)
            elif ch == 'HARMONIC_FIELD':
                out.field.append(hc.harmonic_field_t.decode(ev.data))
            elif ch == 'SIM_STATUS':
                out.sim_status.append(hc.sim_status_t.decode(ev.data))
                out.sim_status_t_log.append(ev.timestamp)
            elif ch == 'WRIST_CONFIG':
                out.wrist_config = hc.wrist_config_t.decode(ev.data)
            elif ch == 'WRIST_STATE':
                out.wrist_state.append(hc.wrist_state_t.decode(ev.data))
            else:
                continue
        except ValueError:
            out.decode_errors[ch] += 1
            continue
        if keep_raw and ch in ('ARM_STATE', 'ARM_COMMAND'):
            out.raw[ch].append(bytes(ev.data))
    log.close()
    shapes = {'theta': 2, 'theta_dot': 2, 'wrench': 6, 'tau_applied': 2, 'endpoint': 2, 'tau_ext': 2,
              'tau_motor': 2, 'tau': 2, 'theta_d': 2, 'theta_dot_d': 2, 'x_path': 2, 'x_cmd': 2,
              'tau_ext_hat': 2}
    for src, dst in ((st, out.state), (cm, out.command)):
        keys = STATE_FIELDS + ('t_log',) if src is st else COMMAND_FIELDS + ('t_log',)
        for k in keys:
            if k in shapes:
                dst[k] = np.array(src[k], dtype=float).reshape(-1, shapes[k])
            elif k == 'truth_contact_force':        # the one scalar double column
                dst[k] = np.array(src[k], dtype=float)
            elif k in ('mode', 'tick_us', 'truth_contact'):
                dst[k] = np.array(src[k], dtype=np.int64)
            else:
                dst[k] = np.array(src[k], dtype=np.int64)
    return out


def tail_info(path):
    """(events, time stamp of the last event in us or None, bytes after the last whole
    event): how much of a log reads back. A recorder killed mid-write leaves a partly
    written last event, which lcm.EventLog (and lcm-logplayer) stop before."""
    log = lcm.EventLog(path, 'r')
    n, last = 0, None
    for ev in log:
        n += 1
        last = ev.timestamp
    tail = log.size() - log.tell()
    log.close()
    return n, last, int(tail)


def match_commands(rl):
    """Indices (ci, si): command ci answered the state si (state_seq == seq). When a state
    seq appears more than once (lockstep re-send) the first copy is used; they are equal.
    A command re-published unchanged for a re-sent state (same command seq) is one tick
    and counts once."""
    s_seq = rl.state['seq']
    first = {}
    for i, s in enumerate(s_seq.tolist()):
        first.setdefault(s, i)
    ci, si = [], []
    seen = set()
    for i, (c, s) in enumerate(zip(rl.command['seq'].tolist(), rl.command['state_seq'].tolist())):
        j = first.get(s)
        if j is not None and c not in seen:
            seen.add(c)
            ci.append(i)
            si.append(j)
    return np.array(ci, dtype=np.int64), np.array(si, dtype=np.int64)


def tracking(rl):
    """Tracking error theta_d - theta of every command against the state it answered, over
    the commands in a controlling mode (TRACKING, CONTACT, AT_GOAL)."""
    ci, si = match_commands(rl)
    if len(ci) == 0:
        return None
    err = rl.command['theta_d'][ci] - rl.state['theta'][si]
    t = rl.state['utime'][si] / 1e6
    ctrl = np.isin(rl.command['mode'][ci], CONTROLLING_MODES)
    return {'t': t, 'err': err, 'controlling': ctrl, 'ci': ci, 'si': si}


def _f(x):
    x = float(x)
    return x if np.isfinite(x) else None


def figures(rl):
    """The log-derived figures of summary.json."""
    fig = {'messages_logged': dict(sorted(rl.counts.items())),
           'decode_errors': dict(rl.decode_errors)}
    tr = tracking(rl)
    if tr is not None and tr['controlling'].any():
        e = tr['err'][tr['controlling']]
        ok = np.isfinite(e).all(axis=1)
        e = e[ok]
        fig['tracking_samples'] = int(len(e))
        fig['tracking_rms_rad'] = [_f(v) for v in np.sqrt(np.mean(e ** 2, axis=0))]
        fig['max_tracking_err_rad'] = [_f(v) for v in np.max(np.abs(e), axis=0)]
    else:
        fig['tracking_samples'] = 0
        fig['tracking_rms_rad'] = None
        fig['max_tracking_err_rad'] = None
    if len(rl.state['utime']):
        fig['sim_seconds_from_states'] = float(rl.state['utime'][-1]) / 1e6
        fig['states_logged_unique'] = int(len(np.unique(rl.state['seq'])))
    c = rl.command
    if len(c['seq']):
        fig['commands_answering_a_state'] = int(np.sum(c['state_seq'] >= 0))
        ticks = c['tick_us'][c['tick_us'] > 0]
        if len(ticks):
            fig['tick_us_mean'] = float(np.mean(ticks))
            fig['tick_us_p99'] = float(np.percentile(ticks, 99))
            fig['tick_us_max_logged'] = int(np.max(ticks))
        last = int(np.argmax(c['state_seq'])) if (c['state_seq'] >= 0).any() else len(c['seq']) - 1
        fig['mode_at_sim_end'] = MODE_NAMES.get(int(c['mode'][last]), str(int(c['mode'][last])))
        fig['max_abs_tau_cmd'] = [_f(v) for v in np.max(np.abs(c['tau']), axis=0)]
        stopped = np.flatnonzero(c['mode'] == 5)
        # ARM_COMMAND.utime: the answered state's sim time in lockstep, firmware time else
        fig['first_safe_stop_s'] = float(c['utime'][stopped[0]]) / 1e6 if len(stopped) else None
    return fig
