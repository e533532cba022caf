"""Scenario files: format, the one schema of keys, validation, mapping to process flags.

Format (docs/scenarios.md): plain text, one `key = value` per line, `#` starts a comment
(anywhere on a line), blank lines ignored, a line ending in `\\` continues on the next one.
Every key may appear at most once. Keys not given take the schema default.
Command-line overrides `key=value` go through the same validation ("command line" in place
of file:line).

`python3 tools/hctools/scenario.py --doc` prints the key table of docs/scenarios.md.
"""
import math
import os
import re
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
SCENARIO_DIR = os.path.join(ROOT, 'scenarios')
MAX_WAYPOINTS = 16  # firmware/arm/traj.h TRAJ_MAX_WAYPOINTS


class ScenarioError(Exception):
    """Bad scenario input; str() is the full message (one error per line)."""


# --- value kinds ---------------------------------------------------------------

def _num(text):
    t = text.strip()
    if not re.fullmatch(r'[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?', t):
        raise ValueError
    v = float(t)
    if not math.isfinite(v):
        raise ValueError
    return v


def _fmt_num(v):
    if isinstance(v, int):
        return str(v)
    r = repr(float(v))
    return r[:-2] if r.endswith('.0') else r


def _fmt_bound(v):
    if isinstance(v, float) and abs(abs(v) - math.pi) < 1e-12:
        return '-pi' if v < 0 else 'pi'
    return _fmt_num(v)


def _interval(lo, hi, lo_open=False, hi_open=False):
    return f"{'(' if lo_open else '['}{_fmt_bound(lo)}, {_fmt_bound(hi)}{')' if hi_open else ']'}"


def _in_range(v, lo, hi, lo_open, hi_open):
    if lo is not None and (v < lo or (lo_open and v == lo)):
        return False
    if hi is not None and (v > hi or (hi_open and v == hi)):
        return False
    return True


class Key:
    """One scenario key: name, kind, default, allowed range, meaning, where it goes."""

    def __init__(self, name, kind, default, meaning, maps_to, unit='', lo=None, hi=None,
                 lo_open=False, hi_open=False, choices=None, lo3=None, hi3=None):
        self.name, self.kind, self.default = name, kind, default
        self.lo3, self.hi3 = lo3, hi3   # waypoints: range of q3 when it differs from q1's
        self.meaning, self.maps_to, self.unit = meaning, maps_to, unit
        self.lo, self.hi, self.lo_open, self.hi_open = lo, hi, lo_open, hi_open
        self.choices = choices

    # what a valid value looks like, for error messages and the doc
    def allowed(self):
        u = f" ({self.unit})" if self.unit else ''
        rng = _interval(self.lo, self.hi, self.lo_open, self.hi_open) if self.lo is not None else ''
        if self.kind == 'choice':
            return ' or '.join(self.choices)
        if self.kind == 'int':
            return f"an integer in {rng}{u}"
        if self.kind == 'float':
            return f"a number in {rng}{u}"
        if self.kind == 'optfloat':
            return f"'off' or a number in {rng}{u}"
        if self.kind == 'pair':
            return f"two numbers 'a,b' (joint 1, joint 3), each in {rng}{u}"
        if self.kind == 'text':
            return "any text on one line"
        if self.kind == 'waypoints':
            return (f"1 to {MAX_WAYPOINTS} waypoints 'q1,q3,T; q1,q3,T; ...' with q1 in "
                    f"{rng} rad, q3 in {_interval(self.lo3, self.hi3)} rad and T in (0, 600] s "
                    f"(time from the previous waypoint; T of the first is ignored)")
        raise AssertionError(self.kind)

    def _check(self, v):
        if not _in_range(v, self.lo, self.hi, self.lo_open, self.hi_open):
            raise ValueError

    def parse(self, text):
        """Value from its text; ValueError when not allowed."""
        t = text.strip()
        k = self.kind
        if k == 'text':
            return t
        if k == 'choice':
            if t not in self.choices:
                raise ValueError
            return t
        if k == 'int':
            if not re.fullmatch(r'[+-]?\d+', t):
                raise ValueError
            v = int(t)
            self._check(v)
            return v
        if k == 'float':
            v = _num(t)
            self._check(v)
            return v
        if k == 'optfloat':
            if t.lower() in ('off', 'none', ''):
                return None
            v = _num(t)
            self._check(v)
            return v
        if k == 'pair':
            parts = t.split(',')
            if len(parts) != 2:
                raise ValueError
            v = [_num(p) for p in parts]
            for x in v:
                self._check(x)
            return v
        if k == 'waypoints':
            segs = [s for s in t.split(';')]
            if segs and segs[-1].strip() == '':
                segs = segs[:-1]           # a trailing ';' is fine
            if not 1 <= len(segs) <= MAX_WAYPOINTS:
                raise ValueError
            out = []
            for i, s in enumerate(segs):
                parts = s.split(',')
                if len(parts) != 3:
                    raise ValueError
                q1, q3, dur = (_num(p) for p in parts)
                self._check(q1)
                if not _in_range(q3, self.lo3, self.hi3, False, False):
                    raise ValueError
                if i == 0:
                    dur = 0.0
                elif not 0.0 < dur <= 600.0:
                    raise ValueError
                out.append([q1, q3, dur])
            return out
        raise AssertionError(k)

    def format(self, v):
        """Text of a value, as it goes on a process command line (and parses back)."""
        if v is None:
            return 'off'
        if self.kind == 'pair':
            return ','.join(_fmt_num(x) for x in v)
        if self.kind == 'waypoints':
            return ';'.join(','.join(_fmt_num(x) for x in w) for w in v)
        if isinstance(v, float):
            return _fmt_num(v)
        return str(v)


PI = math.pi
# Watchdog of lockstep runs unless state_timeout_ms is given (below resend_ms = 500 ms).
LOCKSTEP_STATE_TIMEOUT_MS = 250

# The schema. Defaults follow docs/interfaces.md (arm parameters, rates, watchdog).
SCHEMA = [
    Key('description', 'text', '', 'what the scenario is for (copied into summary.json)',
        'tools/run only'),
    Key('clock', 'choice', 'realtime',
        'realtime: both processes follow the wall clock; lockstep: the sim waits for the '
        'command answering each state (deterministic, as fast as the machine allows)',
        'sim --clock, firmware --clock', choices=['realtime', 'lockstep']),
    Key('duration', 'float', 10.0, 'simulated time, then the sim publishes its final '
        'SIM_STATUS and exits', 'sim --duration', unit='s', lo=0.0, hi=3600.0, lo_open=True),
    Key('physics_hz', 'int', 10000, 'ODE step rate; a multiple of control_hz', 'sim --physics-hz',
        unit='Hz', lo=100, hi=100000),
    Key('control_hz', 'int', 1000, 'state publication rate = firmware tick rate; divides '
        '1000000 (whole-microsecond period)',
        'sim --control-hz, firmware --rate-hz', unit='Hz', lo=10, hi=10000),
    Key('theta0', 'pair', [0.0, 1.2], 'initial joint angles of the simulated arm (theta1 '
        'absolute, theta3 relative to link 1); normally equal to the first waypoint',
        'sim --theta0', unit='rad', lo=-PI, hi=PI),
    Key('waypoints', 'waypoints', [[0.0, 1.2, 0.0]],
        'joint-space waypoints joined by minimum-jerk segments, each reached at rest; the '
        'reference holds the last one', 'firmware --waypoints', lo=-PI, hi=PI,
        lo3=-2.8, hi3=2.8),
    # kp, kv: the firmware's defaults (firmware/arm/arm.c arm_gains_default, docs/arm.md).
    Key('kp', 'pair', [400.0, 200.0], 'position gains of eq. (29)', 'firmware --kp',
        unit='N m/rad', lo=0.0, hi=10000.0),
    Key('kv', 'pair', [40.0, 15.0], 'velocity gains of eq. (29)', 'firmware --kv',
        unit='N m s/rad', lo=0.0, hi=1000.0),
    Key('tau_max', 'pair', [150.0, 50.0], 'torque limits of the firmware output',
        'firmware --tau-max', unit='N m', lo=0.0, hi=1000.0, lo_open=True),
    Key('state_timeout_ms', 'int', 20, 'watchdog: no valid state for this long (wall time, '
        'after the first) -> SAFE_STOP with STATE_TIMEOUT. When not set, lockstep runs use '
        f'{LOCKSTEP_STATE_TIMEOUT_MS} ms instead: there a late state means a descheduled '
        'process on a busy machine, not a late plant, and the sim re-sends after resend_ms',
        'firmware --state-timeout-ms',
        unit='ms', lo=1, hi=10000),
    Key('track_err_max', 'float', 0.35, '|theta_d - theta| above this on either joint -> '
        'SAFE_STOP with TRACKING_ERROR', 'firmware --track-err-max', unit='rad', lo=0.0,
        hi=3.14, lo_open=True),
    Key('status_hz', 'int', 50, 'CONTROLLER_STATUS rate', 'firmware --status-hz', unit='Hz',
        lo=1, hi=1000),
    Key('fault_silence_at', 'optfloat', None, 'fault injection: from this sim time on the sim '
        'stops publishing ARM_STATE (watchdog test); it exits 1 s of wall time later',
        'sim --fault-silence-at', unit='s', lo=0.0, hi=3600.0),
    Key('fault_nan_at', 'optfloat', None, 'fault injection: from this sim time on the sim '
        'publishes NaN in theta[0] (input validation test)', 'sim --fault-nan-at', unit='s',
        lo=0.0, hi=3600.0),
    Key('sim_tau_max', 'pair', [150.0, 50.0], 'actuator limits of the simulated motors '
        '(the sim clips what it applies to these)', 'sim --tau-max', unit='N m', lo=0.001,
        hi=1000.0),
    Key('joint_damping', 'pair', [0.0, 0.0], 'viscous friction of the simulated joints',
        'sim --joint-damping', unit='N m s/rad', lo=0.0, hi=100.0),
    Key('torque_noise', 'float', 0.0, 'standard deviation of Gaussian noise the sim adds to '
        'the applied torques', 'sim --torque-noise', unit='N m', lo=0.0, hi=100.0),
    Key('wrench_noise', 'float', 0.0, 'standard deviation of Gaussian noise on the sensed '
        'wrench', 'sim --wrench-noise', unit='N, N m', lo=0.0, hi=1000.0),
    Key('resend_ms', 'float', 500.0, 'lockstep: the sim re-publishes a state not answered '
        'within this wall time', 'sim --resend-ms', unit='ms', lo=1.0, hi=60000.0),
    Key('give_up_s', 'float', 10.0, 'lockstep: the sim gives up (status ERROR, exit 4) after '
        'this long without an answer', 'sim --give-up-s', unit='s', lo=0.01, hi=3600.0),
    Key('max_energy', 'float', 1000.0, 'blow-up detection: kinetic energy above this stops '
        'the sim with BLOWUP (exit 3)', 'sim --max-energy', unit='J', lo=0.0, hi=1e9,
        lo_open=True),
    Key('seed', 'int', 1, 'seed of the sim\'s random numbers (sensor / torque noise)',
        'sim --seed', lo=0, hi=2**31 - 1),
    Key('rt_priority', 'int', 20, 'realtime clock only: run sim and firmware with SCHED_FIFO at '
        'this priority (needs root, else ignored; 0 = ordinary scheduling). Keeps a loaded '
        'machine from delaying ARM_STATE past the watchdog (both sleep between ticks)',
        'tools/run (sched_setscheduler of both processes)', lo=0, hi=50),
    Key('lcm_port', 'int', 0, 'UDP port of the LCM URL udpm://239.255.76.67:PORT?ttl=0; 0 picks '
        'a free port in 17000-19999 for each run', 'every process --lcm-url', lo=0, hi=65535),
    Key('wall_timeout', 'float', 0.0, 'stop the run as failed after this much wall time; 0 = '
        'automatic (60 s + 5 x duration)', 'tools/run only', unit='s', lo=0.0, hi=86400.0),
]
KEYS = {k.name: k for k in SCHEMA}


class Scenario:
    """Resolved values with where each came from ("file:line", "command line", "default")."""

    def __init__(self, name, path):
        self.name, self.path = name, path
        self.values = {k.name: _copy(k.default) for k in SCHEMA}
        self.origin = {k.name: 'default' for k in SCHEMA}
        self.warnings = []

    def __getitem__(self, key):
        return self.values[key]

    def as_dict(self):
        return {k: self.values[k] for k in KEYS}

    def lcm_url(self, port=None):
        return f"udpm://239.255.76.67:{port if port is not None else self.values['lcm_port']}?ttl=0"

    def sim_argv(self, binary, url):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        argv = [binary, '--lcm-url', url, '--clock', v['clock'], '--duration', f('duration'),
                '--physics-hz', f('physics_hz'), '--control-hz', f('control_hz'),
                '--theta0', f('theta0'), '--tau-max', f('sim_tau_max'),
                '--joint-damping', f('joint_damping'), '--torque-noise', f('torque_noise'),
                '--wrench-noise', f('wrench_noise'), '--resend-ms', f('resend_ms'),
                '--give-up-s', f('give_up_s'), '--max-energy', f('max_energy'),
                '--seed', f('seed')]
        if v['fault_silence_at'] is not None:
            argv += ['--fault-silence-at', f('fault_silence_at')]
        if v['fault_nan_at'] is not None:
            argv += ['--fault-nan-at', f('fault_nan_at')]
        return argv

    def firmware_argv(self, binary, url):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        return [binary, '--lcm-url', url, '--clock', v['clock'], '--rate-hz', f('control_hz'),
                '--waypoints', f('waypoints'), '--kp', f('kp'), '--kv', f('kv'),
                '--tau-max', f('tau_max'), '--state-timeout-ms', self.state_timeout_arg(),
                '--track-err-max', f('track_err_max'), '--status-hz', f('status_hz')]

    def state_timeout_arg(self):
        if self.values['clock'] == 'lockstep' and self.origin['state_timeout_ms'] == 'default':
            return str(LOCKSTEP_STATE_TIMEOUT_MS)
        return KEYS['state_timeout_ms'].format(self.values['state_timeout_ms'])

    def wall_timeout(self):
        w = self.values['wall_timeout']
        return w if w > 0 else 60.0 + 5.0 * self.values['duration']


def _copy(v):
    return [list(x) if isinstance(x, list) else x for x in v] if isinstance(v, list) else v


def _bad_value(where, key, text):
    return f"{where}: key '{key.name}': value '{text}' is not allowed; expected {key.allowed()}"


def _unknown(where, name):
    import difflib
    close = difflib.get_close_matches(name, KEYS, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ''
    return f"{where}: unknown key '{name}'{hint}; known keys: {', '.join(KEYS)}"


def resolve(arg):
    """(name, path) of a scenario given as a name in scenarios/ or a path; ScenarioError else."""
    if os.path.isfile(arg):
        path = arg
    else:
        path = os.path.join(SCENARIO_DIR, arg if arg.endswith('.scn') else arg + '.scn')
        if not os.path.isfile(path):
            have = sorted(f[:-4] for f in os.listdir(SCENARIO_DIR) if f.endswith('.scn')) \
                if os.path.isdir(SCENARIO_DIR) else []
            raise ScenarioError(f"scenario '{arg}': no such file, and not a name in "
                                f"scenarios/ (have: {', '.join(have) or 'none'})")
    name = os.path.basename(path)
    name = name[:-4] if name.endswith('.scn') else name
    return name, path


def _logical_lines(text):
    """(line number, text) with comments stripped and `\\` continuations joined."""
    out, buf, start = [], '', None
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split('#', 1)[0].rstrip()
        if start is None:
            start = n
        if line.endswith('\\'):
            buf += line[:-1] + ' '
            continue
        buf += line
        if buf.strip():
            out.append((start, buf.strip()))
        buf, start = '', None
    if buf.strip():
        out.append((start, buf.strip()))
    return out


def load(arg, overrides=()):
    """Scenario from a name or path plus `key=value` overrides. ScenarioError lists every
    problem found; warnings (not errors) end up in Scenario.warnings."""
    name, path = resolve(arg)
    sc = Scenario(name, path)
    shown = os.path.relpath(path) if not os.path.relpath(path).startswith('..') else path
    errors = []
    try:
        with open(path, encoding='utf-8') as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{shown}: cannot read: {e}")
    seen = {}
    for n, line in _logical_lines(text):
        where = f"{shown}:{n}"
        if '=' not in line:
            errors.append(f"{where}: expected 'key = value', got '{line}'")
            continue
        k, val = (s.strip() for s in line.split('=', 1))
        _set(sc, k, val, where, seen, n, errors)
    seen_cl = {}
    for ov in overrides:
        where = 'command line'
        if '=' not in ov:
            errors.append(f"{where}: expected 'key=value', got '{ov}'")
            continue
        k, val = (s.strip() for s in ov.split('=', 1))
        _set(sc, k, val, where, seen_cl, None, errors)
    if not errors:
        errors += _cross_check(sc)
    if errors:
        raise ScenarioError('\n'.join(errors))
    return sc


def _set(sc, k, val, where, seen, lineno, errors):
    if k not in KEYS:
        errors.append(_unknown(where, k))
        return
    if k in seen:
        first = f"first set on line {seen[k]}" if seen[k] is not None else \
            'already set earlier on the command line'
        errors.append(f"{where}: duplicate key '{k}' ({first})")
        return
    seen[k] = lineno
    key = KEYS[k]
    try:
        sc.values[k] = key.parse(val)
    except ValueError:
        errors.append(_bad_value(where, key, val))
        return
    sc.origin[k] = where


def _cross_check(sc):
    v, o, errors = sc.values, sc.origin, []
    if v['physics_hz'] % v['control_hz'] != 0 or v['physics_hz'] < v['control_hz']:
        errors.append(f"{o['physics_hz']}: key 'physics_hz': value '{v['physics_hz']}' is not "
                      f"allowed with control_hz = {v['control_hz']} ({o['control_hz']}); "
                      f"expected a multiple of control_hz")
    if 1000000 % v['control_hz'] != 0:
        errors.append(f"{o['control_hz']}: key 'control_hz': value '{v['control_hz']}' is not "
                      f"allowed; expected a divisor of 1000000 (whole-microsecond period)")
    if v['status_hz'] > v['control_hz']:
        errors.append(f"{o['status_hz']}: key 'status_hz': value '{v['status_hz']}' is not "
                      f"allowed; expected at most control_hz = {v['control_hz']}")
    for k in ('fault_silence_at', 'fault_nan_at'):
        if v[k] is not None and v[k] >= v['duration']:
            errors.append(f"{o[k]}: key '{k}': value '{KEYS[k].format(v[k])}' is not allowed; "
                          f"expected 'off' or a time before duration = "
                          f"{KEYS['duration'].format(v['duration'])} s")
    w0 = v['waypoints'][0]
    if max(abs(w0[0] - v['theta0'][0]), abs(w0[1] - v['theta0'][1])) > 1e-3:
        sc.warnings.append(f"theta0 = {KEYS['theta0'].format(v['theta0'])} differs from the first "
                           f"waypoint {_fmt_num(w0[0])},{_fmt_num(w0[1])}: the reference starts "
                           f"with a step")
    total = sum(w[2] for w in v['waypoints'][1:])
    if total > v['duration']:
        sc.warnings.append(f"the waypoints take {_fmt_num(total)} s, longer than duration = "
                           f"{KEYS['duration'].format(v['duration'])} s")
    return errors


def doc_table():
    """Markdown table of every key (the one in docs/scenarios.md)."""
    rows = ['| key | default | allowed | meaning | goes to |', '|---|---|---|---|---|']
    for k in SCHEMA:
        d = KEYS[k.name].format(k.default) if k.default != '' else '(empty)'
        rows.append(f"| `{k.name}` | `{d}` | {k.allowed()} | {k.meaning} | {k.maps_to} |")
    return '\n'.join(rows) + '\n'


if __name__ == '__main__':
    if sys.argv[1:] == ['--doc']:
        sys.stdout.write(doc_table())
    elif len(sys.argv) >= 3 and sys.argv[1] == '--check':
        try:
            s = load(sys.argv[2], sys.argv[3:])
        except ScenarioError as e:
            print(e, file=sys.stderr)
            sys.exit(2)
        for w in s.warnings:
            print('warning:', w, file=sys.stderr)
        for k in KEYS:
            print(f"{k} = {KEYS[k].format(s[k])}    # {s.origin[k]}")
    else:
        print('usage: scenario.py --doc | --check SCENARIO [key=value ...]', file=sys.stderr)
        sys.exit(2)
