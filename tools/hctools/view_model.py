"""What the live viewer (tools/view) knows about one run: decoded bus messages, decimated.

Used by hctools.view (the web server). The model is fed raw (channel, payload) pairs, from
the bus or from a log, and hands out JSON-ready frames: the newest state, the end-point
trail and the strip-chart samples since a client's cursor, the newest HARMONIC_FIELD.
Every list it keeps is bounded (TRAIL_MAX, STRIP_MAX); counting a message costs a dict
update, decoding the 1 kHz ARM_STATE / ARM_COMMAND one struct.unpack (both are fixed-size).

Also: the geometry of a run (boxes, goal, wall, wrist) from its folder's scenario.txt, the
run folder that belongs to an LCM port, and an lcm-logger format reader that says what is
wrong with a file that is not a whole log.
"""
import glob
import json
import math
import os
import struct

from . import ROOT, use_generated_types
from .kin import fk
from .logread import MODE_NAMES, STOP_NAMES, SIM_STATUS_NAMES

DT_TRAIL = 0.01                # s of simulated time between trail points
DT_STRIP = 0.01                # s between strip-chart samples
TRAIL_MAX = 60000              # points kept (10 minutes at DT_TRAIL); older ones dropped
STRIP_MAX = 60000
KNOWN_CHANNELS = ('ARM_STATE', 'ARM_COMMAND', 'CONTROLLER_STATUS', 'SIM_STATUS',
                  'HARMONIC_FIELD', 'WRIST_STATE', 'WRIST_CONFIG', 'SIM_CONTROL',
                  'OPERATOR_STOP', 'HC_RUN_PROBE', 'LCM_SELF_TEST')
FIELD_STATUS = {0: 'ok', 1: 'no path', 2: 'in an obstacle cell', 3: 'at a goal', 4: 'outside'}

_STATE = struct.Struct('>qq2d2d6d2d2d2d2ddb')     # arm_state_t after its fingerprint (lcmtypes/)
_COMMAND = struct.Struct('>qqq2d2d2d2d2d2dbib') # arm_command_t after its fingerprint
_LOG_HEAD = struct.Struct('>IqqII')              # lcm-logger event header
_LOG_MAGIC = 0xEDA1DA01


def _fp(cls):
    return cls._get_packed_fingerprint()          # 8 bytes, as on the wire


def _finite(x, nd=4):
    x = float(x)
    return round(x, nd) if math.isfinite(x) else None


class Model:
    """The run as seen so far. feed() from one thread only (the server's event loop)."""

    def __init__(self):
        self.hc = use_generated_types()
        self.fp_state = _fp(self.hc.arm_state_t)
        self.fp_command = _fp(self.hc.arm_command_t)
        # the hand-written layouts above must be the generated types' (a field added to
        # lcmtypes/ without them here would make every message 'not an hc.arm_state_t')
        for name, layout in (('arm_state_t', _STATE), ('arm_command_t', _COMMAND)):
            size = len(getattr(self.hc, name)().encode()) - 8
            if size != layout.size:
                raise RuntimeError(f'view_model: the {name} layout ({layout.size} bytes) is not the '
                                   f'generated type\'s ({size} bytes): update _STATE/_COMMAND')
        self.reset()

    def reset(self):
        self.counts = {}              # channel -> messages received
        self.errors = {}              # channel -> payloads that did not decode
        self.t = 0.0                  # s: simulated time of the newest ARM_STATE
        self.state = None             # dict of the newest ARM_STATE
        self.state_seq = -1
        self.mode = None
        self.cmd_tick_us = 0
        self.ctrl = None              # dict of the newest CONTROLLER_STATUS
        self.sim = None               # dict of the newest SIM_STATUS
        self.wrist = None             # dict of the newest WRIST_STATE
        self.field = None             # JSON-ready newest HARMONIC_FIELD
        self.field_seq = 0            # fields received (a client's field cursor)
        self.ctrl_final = self.sim_final = False
        self.trail, self.trail_base = [], 0        # [t, x, y, th1, th3, mode]
        self.strip, self.strip_base = [], 0        # [t, |F|, F_n, mode, tick_us, phi, f_obst]
        self._t_trail = self._t_strip = -1e9
        self._tick_max = 0
        self.first_state_t = None
        self.instructions = None      # instructions per tick, if a run publishes them

    # -- feeding ---------------------------------------------------------------------------
    def feed(self, channel, data):
        self.counts[channel] = self.counts.get(channel, 0) + 1
        try:
            if channel == 'ARM_STATE':
                self._arm_state(data)
            elif channel == 'ARM_COMMAND':
                self._arm_command(data)
            elif channel == 'CONTROLLER_STATUS':
                self._ctrl(self.hc.controller_status_t.decode(data))
            elif channel == 'SIM_STATUS':
                self._sim(self.hc.sim_status_t.decode(data))
            elif channel == 'HARMONIC_FIELD':
                self._field(self.hc.harmonic_field_t.decode(data))
            elif channel == 'WRIST_STATE':
                w = self.hc.wrist_state_t.decode(data)
                self.wrist = {'pose': [_finite(v, 5) for v in w.pose],
                              'center': [_finite(v, 5) for v in w.center],
                              'config_seq': int(w.config_seq)}
        except (ValueError, struct.error, IndexError, TypeError) as e:
            self.errors[channel] = self.errors.get(channel, 0) + 1
            self.last_error = f'{channel}: {e}'

    def _arm_state(self, data):
        if len(data) != 8 + _STATE.size or data[:8] != self.fp_state:
            raise ValueError('not an hc.arm_state_t (size or fingerprint)')
        v = _STATE.unpack_from(data, 8)
        utime, seq = v[0], v[1]
        th, wr, ep, te = v[2:4], v[6:12], v[14:16], v[16:18]
        self.t = utime / 1e6
        self.state_seq = seq
        self.state = {'theta': th, 'wrench': wr, 'endpoint': ep, 'tau_ext': te}
        if self.first_state_t is None:
            self.first_state_t = self.t
        if self.t - self._t_trail >= DT_TRAIL and all(map(math.isfinite, th)):
            self._t_trail = self.t
            _, (x, y) = fk(th[0], th[1])
            self._push('trail', [round(self.t, 4), round(x, 5), round(y, 5), round(th[0], 5),
                                 round(th[1], 5), self.mode if self.mode is not None else -1])
        if self.t - self._t_strip >= DT_STRIP:
            self._t_strip = self.t
            c = self.ctrl or {}
            tick = self._tick_max if self._tick_max > 0 else c.get('last_tick_us')
            self._tick_max = 0
            fn = c.get('normal_force') if c.get('path_mode') else None
            phi = c.get('phi') if c.get('field_mode') else None
            fo = (self.sim or {}).get('obstacle_force')
            self._push('strip', [round(self.t, 4), _finite(math.hypot(wr[0], wr[1]), 3), fn,
                                 self.mode if self.mode is not None else -1, tick, phi, fo])

    def _push(self, name, item):
        lst = getattr(self, name)
        lst.append(item)
        cap = TRAIL_MAX if name == 'trail' else STRIP_MAX
        if len(lst) > cap:
            drop = len(lst) - cap // 2
            del lst[:drop]
            setattr(self, name + '_base', getattr(self, name + '_base') + drop)

    def _arm_command(self, data):
        if len(data) != 8 + _COMMAND.size or data[:8] != self.fp_command:
            raise ValueError('not an hc.arm_command_t (size or fingerprint)')
        v = _COMMAND.unpack_from(data, 8)
        self.mode = int(v[15])           # after tau, theta_d, theta_dot_d, x_path, x_cmd, tau_ext_hat
        self.cmd_tick_us = int(v[16])
        if self.cmd_tick_us > self._tick_max:
            self._tick_max = self.cmd_tick_us

    def _ctrl(self, m):
        self.mode = int(m.mode)
        self.ctrl = {'tick': int(m.tick), 'mode': int(m.mode),
                     'mode_name': m.mode_name or MODE_NAMES.get(m.mode, str(m.mode)),
                     'stop_reason': STOP_NAMES.get(m.stop_reason, str(m.stop_reason)),
                     'stop_detail': m.stop_detail, 'safe_stops': int(m.safe_stops),
                     'deadline_misses': int(m.deadline_misses),
                     'last_tick_us': int(m.last_tick_us), 'max_tick_us': int(m.max_tick_us),
                     'tick_period_us': int(m.tick_period_us),
                     'path_mode': int(m.path_mode), 'normal_force': _finite(m.normal_force, 3),
                     'field_mode': int(m.field_mode), 'phi': _finite(m.phi, 5),
                     'field_status': FIELD_STATUS.get(m.field_status, str(m.field_status)),
                     'contact': int(m.contact), 'contacts': int(m.contacts),
                     'learned_cells': int(m.learned_cells), 'is_final': int(m.is_final),
                     'published': dict(zip(m.published_channel, map(int, m.published_count)))}
        ipt = getattr(m, 'instructions_per_tick', None)   # a PIL run's counter, when it has one
        if ipt is not None:
            self.instructions = float(ipt)
        if m.is_final:
            self.ctrl_final = True

    def _sim(self, m):
        self.sim = {'status': SIM_STATUS_NAMES.get(m.status, str(m.status)), 'detail': m.detail,
                    'lockstep': int(m.lockstep), 'realtime_factor': _finite(m.realtime_factor, 3),
                    'obstacle_force': _finite(m.obstacle_force, 3),
                    'contact_force': _finite(m.contact_force, 3),
                    'min_clearance': _finite(m.min_clearance, 5), 'is_final': int(m.is_final),
                    'published': dict(zip(m.published_channel, map(int, m.published_count)))}
        if m.is_final:
            self.sim_final = True

    def _field(self, f):
        n = f.rows * f.cols
        if n != f.n_cells or n <= 0 or n > 256 * 256:
            raise ValueError(f'HARMONIC_FIELD: {f.rows} x {f.cols} does not match {f.n_cells} cells')
        self.field_seq += 1
        self.field = {'seq': int(f.seq), 'rows': int(f.rows), 'cols': int(f.cols),
                      'lo': list(f.theta_lo), 'hi': list(f.theta_hi), 'k': f.k,
                      'residual': _finite(f.residual, 9), 'converged': int(f.converged),
                      'cell': ''.join('01234'[c] if 0 <= c <= 4 else '1' for c in f.cell),
                      'phi': [round(v, 4) if math.isfinite(v) else 1.0 for v in f.phi],
                      'learned': [int(i) for i in f.learned],
                      'start': list(f.start), 'theta': list(f.theta), 'is_final': int(f.is_final)}

    # -- frames ----------------------------------------------------------------------------
    def summary(self):
        """The part of a frame every client gets whole."""
        c = self.ctrl or {}
        return {'t': round(self.t, 4), 'counts': dict(self.counts), 'errors': dict(self.errors),
                'unknown': sorted(ch for ch in self.counts if ch not in KNOWN_CHANNELS),
                'state': ({k: [_finite(x, 5) for x in v] for k, v in self.state.items()}
                          if self.state else None),
                'mode': self.mode, 'mode_name': (MODE_NAMES.get(self.mode, str(self.mode))
                                                 if self.mode is not None else None),
                'ctrl': self.ctrl, 'sim': self.sim, 'wrist': self.wrist,
                'tick_us': self.cmd_tick_us or c.get('last_tick_us'),
                'instructions_per_tick': self.instructions,
                'ended': self.sim_final and self.ctrl_final}


# -- the run's geometry -----------------------------------------------------------------------
def _boxes(text):
    out = []
    for item in (text or '').split(';'):
        try:
            v = [float(x) for x in item.split(',')]
        except ValueError:
            continue
        if len(v) in (2, 4) and all(map(math.isfinite, v)):
            out.append(v)
    return out


def read_scenario_txt(path):
    """{key: value} of a run folder's scenario.txt ('key = value    # origin' lines)."""
    vals, name = {}, None
    with open(path, errors='replace') as fh:
        for line in fh:
            line = line.rstrip('\n')
            if line.startswith('# resolved scenario '):
                name = line[len('# resolved scenario '):].split(' ')[0]
                continue
            if line.startswith('#') or ' = ' not in line:
                continue
            k, v = line.split(' = ', 1)
            vals[k.strip()] = v.split('    # ')[0].strip()
    return name, vals


def geometry(run_dir):
    """What the workspace pane draws besides the arm, from the run folder (scenario.txt, or
    summary.json's scenario_values). None if the folder has neither."""
    if not run_dir:
        return None
    name, vals = None, None
    p = os.path.join(run_dir, 'scenario.txt')
    try:
        if os.path.exists(p):
            name, vals = read_scenario_txt(p)
        elif os.path.exists(os.path.join(run_dir, 'summary.json')):
            with open(os.path.join(run_dir, 'summary.json')) as fh:
                s = json.load(fh)
            name, vals = s.get('scenario'), {k: str(v) for k, v in
                                             s.get('scenario_values', {}).items()}
    except (OSError, ValueError, UnicodeError):
        return None
    if vals is None:
        return None

    def num(key, default=None):
        try:
            x = float(vals.get(key, ''))
            return x if math.isfinite(x) else default
        except ValueError:
            return default
    lr = [b for b in _boxes(vals.get('link_radius', '0.03,0.03'))] or [[0.03, 0.03]]
    goal_ws = _boxes(vals.get('goal_ws'))
    return {'scenario': name, 'dir': (os.path.relpath(run_dir, ROOT) if os.path.abspath(run_dir).startswith(ROOT + os.sep)
                    else os.path.abspath(run_dir)),
            'clock': vals.get('clock'), 'duration': num('duration'),
            'known': _boxes(vals.get('obstacles')), 'hidden': _boxes(vals.get('hidden_obstacles')),
            'goal': _boxes(vals.get('goal')), 'goal_ws': goal_ws,
            'goal_radius': num('goal_radius', 0.05 if goal_ws else 0.1),
            'wall_x': num('wall_position'), 'link_radius': lr[0][:2] if len(lr[0]) >= 2 else [0.03, 0.03],
            'wrist': vals.get('wrist', 'rigid'), 'h0': num('h0'),
            'description': vals.get('description', '')}


def url_of_run(run_dir):
    """The LCM URL on the first line of the run folder's firmware.log ('$ ... --lcm-url U')."""
    try:
        with open(os.path.join(run_dir, 'firmware.log'), errors='replace') as fh:
            first = fh.readline()
    except OSError:
        return None
    parts = first.replace("'", ' ').split()
    for i, w in enumerate(parts[:-1]):
        if w == '--lcm-url':
            return parts[i + 1].split('&')[0]
    return None


def port_of_url(url):
    try:
        return int(url.split('://', 1)[1].split('?')[0].rsplit(':', 1)[1])
    except (IndexError, ValueError):
        return None


def find_run_dir(port, roots=None, newer_than=0.0):
    """The newest run folder under roots (out/, build/it/) whose firmware runs on `port`
    and whose firmware.log changed after newer_than (a time.time()); None if none yet."""
    roots = roots or [os.path.join(ROOT, 'out'), os.path.join(ROOT, 'build', 'it')]
    best = None
    for r in roots:
        for fw in glob.glob(os.path.join(r, '*', 'firmware.log')):
            try:
                mt = os.path.getmtime(fw)
            except OSError:
                continue
            if mt < newer_than or (best and mt <= best[0]):
                continue
            d = os.path.dirname(fw)
            if port_of_url(url_of_run(d) or '') == port:
                best = (mt, d)
    return best[1] if best else None


# -- an lcm-logger file ----------------------------------------------------------------------
class LogError(Exception):
    pass


def read_log_events(path, max_bytes=2 << 30):
    """[(timestamp_us, channel, payload)], problem: every whole event of an lcm-logger file,
    and None or a sentence about what is wrong (truncated, garbage after byte N). Raises
    LogError when nothing of it is a log (missing, empty, no event header at byte 0)."""
    try:
        size = os.path.getsize(path)
        if size > max_bytes:
            raise LogError(f'{path}: {size} bytes, more than the viewer loads ({max_bytes})')
        with open(path, 'rb') as fh:
            buf = fh.read()
    except OSError as e:
        raise LogError(f'{path}: cannot read it ({e.strerror or e})') from None
    if not buf:
        raise LogError(f'{path}: the file is empty, not an LCM log')
    events, pos, problem = [], 0, None
    hs = _LOG_HEAD.size
    while pos < len(buf):
        if len(buf) - pos < hs:
            problem = f'truncated: {len(buf) - pos} byte(s) after the last whole event (byte {pos})'
            break
        magic, _, ts, clen, dlen = _LOG_HEAD.unpack_from(buf, pos)
        if magic != _LOG_MAGIC:
            if pos == 0:
                raise LogError(f'{path}: not an LCM log (no event header at byte 0: '
                               f'0x{magic:08x}, expected 0x{_LOG_MAGIC:08x})')
            problem = f'not a log event at byte {pos} of {len(buf)}: the rest is ignored'
            break
        if clen > 256 or pos + hs + clen + dlen > len(buf):
            problem = (f'truncated: the event at byte {pos} needs {hs + clen + dlen} bytes, '
                       f'the file has {len(buf) - pos} more' if clen <= 256 else
                       f'corrupt event at byte {pos} (channel name of {clen} bytes): the rest is ignored')
            break
        ch = buf[pos + hs:pos + hs + clen].decode('utf-8', 'replace')
        events.append((ts, ch, buf[pos + hs + clen:pos + hs + clen + dlen]))
        pos += hs + clen + dlen
    if not events:
        raise LogError(f'{path}: not an LCM log ({problem})')
    return events, problem
