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

if __name__ == '__main__' and not __package__:
    # run as a script (tools/hctools/scenario.py --doc): import its siblings as the package's
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    __package__ = 'hctools'

from .kin import ARM_L1, ARM_L2, fk  # noqa: E402  (the firmware's links, the arm's FK)

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
SCENARIO_DIR = os.path.join(ROOT, 'scenarios')
MAX_WAYPOINTS = 16  # firmware/arm/traj.h TRAJ_MAX_WAYPOINTS
MAX_BOXES = 16      # sim/sim_obstacles.h SIM_OBST_MAX (per key)
BOX_COORD_MAX = 5.0  # m, SIM_OBST_COORD_MAX


def lcm_ttl():
    """The multicast TTL of every LCM URL: 0 (never leaves this host's stack), unless the
    environment says HC_LCM_TTL=1 and this process runs in a private network namespace (the
    two-host test: sim and firmware in two namespaces joined by a veth pair, from which
    nothing can leave; tools/hctools/netns.py). Anything else is refused."""
    v = os.environ.get('HC_LCM_TTL', '0').strip()
    if v == '0':
        return 0
    from .netns import in_private_netns
    if v == '1' and in_private_netns():
        return 1
    raise ScenarioError(f"HC_LCM_TTL = {v!r}: allowed are 0 (the default) and 1 inside a private "
                        f"network namespace only (this process is "
                        f"{'in one' if in_private_netns() else 'in the host namespace'})")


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
                 lo_open=False, hi_open=False, choices=None, lo3=None, hi3=None, preset=False,
                 pair_names=None, per=None, max_items=None, item_names=None):
        self.name, self.kind, self.default = name, kind, default
        self.preset = preset            # default None = the value of the `plant` preset (the sim's)
        self.pair_names = pair_names
        self.lo3, self.hi3 = lo3, hi3   # waypoints: range of q3 when it differs from q1's
        self.meaning, self.maps_to, self.unit = meaning, maps_to, unit
        self.lo, self.hi, self.lo_open, self.hi_open = lo, hi, lo_open, hi_open
        self.choices = choices
        self.per, self.max_items, self.item_names = per, max_items, item_names   # kind 'list'

    # what a valid value looks like, for error messages and the doc
    def allowed(self):
        a = self._allowed()
        if self.preset:
            a = "'preset' (the plant preset's value) or " + a
        return a

    def _allowed(self):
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
            what = self.pair_names or 'joint 1, joint 3'
            return f"two numbers 'a,b' ({what}), each in {rng}{u}"
        if self.kind == 'vec6':
            return f"six numbers '{self.pair_names}', each in {rng}{u}"
        if self.kind == 'vec3':
            return f"three numbers '{self.pair_names}', each in {rng}{u}"
        if self.kind == 'bits':
            return f"0 (exact) or an integer in {rng}{u}"
        if self.kind == 'list':
            n = f"exactly one item" if self.max_items == 1 else f"0 to {self.max_items} items"
            return (f"{n} '{self.item_names}' separated by ';', each number in {rng}{u} "
                    f"(empty: none)")
        if self.kind == 'faults':
            return (f"empty (none) or up to {MAX_FAULTS} windows 'KIND_DIRECTION@START+DURATION"
                    f"[:PARAM]' separated by ';', KIND one of {', '.join(FAULT_KINDS)}, DIRECTION "
                    f"state or command, START in [0, 1e7] s, DURATION in (0, 1e7] s, PARAM as "
                    f"docs/faults.md lists")
        if self.kind == 'text':
            return "any text on one line"
        if self.kind == 'boxes':
            return (f"empty (no boxes) or 1 to {MAX_BOXES} boxes 'x0,y0,x1,y1; x0,y0,x1,y1; ...' "
                    f"(m, axis-aligned in the x-y plane) with x0 < x1, y0 < y1, each coordinate "
                    f"in [-{_fmt_num(BOX_COORD_MAX)}, {_fmt_num(BOX_COORD_MAX)}]")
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
        if self.preset and t == 'preset':
            return None
        if k in ('pair', 'vec6', 'vec3'):
            parts = t.split(',')
            if len(parts) != {'pair': 2, 'vec6': 6, 'vec3': 3}[k]:
                raise ValueError
            v = [_num(p) for p in parts]
            for x in v:
                self._check(x)
            return v
        if k == 'bits':
            if not re.fullmatch(r'\d+', t):
                raise ValueError
            v = int(t)
            if v != 0:
                self._check(v)
            return v
        if k == 'text':
            return t
        if k == 'faults':
            return _parse_faults(t)
        if k == 'list':
            segs = [x for x in t.split(';')]
            if segs and segs[-1].strip() == '':
                segs = segs[:-1]
            if len(segs) > self.max_items:
                raise ValueError
            out = []
            for seg in segs:
                parts = seg.split(',')
                if len(parts) != self.per:
                    raise ValueError
                item = [_num(x) for x in parts]
                for x in item:
                    self._check(x)
                out.append(item)
            return out
        if k == 'boxes':
            return _parse_boxes(t)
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
            return 'preset' if self.preset else 'off'
        if self.kind in ('pair', 'vec6', 'vec3'):
            return ','.join(_fmt_num(x) for x in v)
        if self.kind == 'list':
            return ';'.join(','.join(_fmt_num(x) for x in item) for item in v)
        if self.kind == 'waypoints':
            return ';'.join(','.join(_fmt_num(x) for x in w) for w in v)
        if self.kind == 'boxes':
            return ';'.join(','.join(_fmt_num(x) for x in b) for b in v)
        if self.kind == 'faults':
            return '; '.join(f"{n}@{_fmt_num(t0)}+{_fmt_num(dur)}" +
                             (f":{_fmt_num(p)}" if p is not None else '') for n, t0, dur, p in v)
        if isinstance(v, float):
            return _fmt_num(v)
        return str(v)


# Fault kinds (sim/sim_fault.h): (default PARAM or None for none, lo, hi, integer, lo open)
FAULT_KINDS = {'drop': None, 'loss': (5, 0, 100, False, True), 'delay': (5, 1, 200, True, False),
               'dup': (1, 1, 4, True, False), 'reorder': None,
               'replay': (100, 1, 1023, True, False), 'freeze': None, 'nan': None, 'inf': None,
               'range': None, 'garbage': (64, 1, 256, True, False)}
MAX_FAULTS = 16
FAULT_T_MAX = 1e7


def _parse_faults(t):
    """[[kind_dir, start, duration, param or None], ...] from the faults text; ValueError(reason)."""
    out = []
    items = [x.strip() for x in t.split(';')]
    items = [x for x in items if x]
    if len(items) > MAX_FAULTS:
        raise ValueError(f'{len(items)} fault windows, at most {MAX_FAULTS} allowed')
    for i, item in enumerate(items, 1):
        m = re.fullmatch(r'([a-z]+)_([a-z]+)@([^+:]+)\+([^:]+)(?::(.*))?', item)
        if not m:
            raise ValueError(f"fault {i} ('{item}') is not KIND_DIRECTION@START+DURATION[:PARAM]")
        kind, direction, t0s, durs, ps = m.groups()
        if kind not in FAULT_KINDS or direction not in ('state', 'command'):
            import difflib
            names = [f'{k}_{d}' for k in FAULT_KINDS for d in ('state', 'command')]
            close = difflib.get_close_matches(f'{kind}_{direction}', names, n=1)
            hint = f", did you mean '{close[0]}'" if close else ''
            raise ValueError(f"fault {i} ('{item}'): unknown kind '{kind}_{direction}'{hint}")
        try:
            t0, dur = _num(t0s), _num(durs)
        except ValueError:
            raise ValueError(f"fault {i} ('{item}'): START and DURATION must be numbers") from None
        if not (0 <= t0 <= FAULT_T_MAX and 0 < dur <= FAULT_T_MAX):
            raise ValueError(f"fault {i} ('{item}'): START must be in [0, 1e7] s and DURATION in "
                             f"(0, 1e7] s")
        spec = FAULT_KINDS[kind]
        p = None
        if ps is not None:
            if spec is None:
                raise ValueError(f"fault {i} ('{item}'): {kind} takes no parameter")
            _, lo, hi, integer, lo_open = spec
            try:
                p = _num(ps)
            except ValueError:
                p = None
            ok = p is not None and (p > lo if lo_open else p >= lo) and p <= hi and \
                (not integer or float(p).is_integer())
            if not ok:
                raise ValueError(f"fault {i} ('{item}'): parameter '{ps}' of {kind} must be "
                                 f"{'an integer' if integer else 'a number'} in "
                                 f"{_interval(lo, hi, lo_open)}")
            p = int(p) if integer else float(p)
        out.append([f'{kind}_{direction}', float(t0), float(dur), p])
    return out


def _parse_boxes(t):
    """[[x0, y0, x1, y1], ...] from 'x0,y0,x1,y1; ...' ('' = none); ValueError(reason)."""
    if t == '':
        return []
    segs = t.split(';')
    if segs[-1].strip() == '':
        segs = segs[:-1]           # a trailing ';' is fine
    if len(segs) > MAX_BOXES:
        raise ValueError(f'{len(segs)} boxes, at most {MAX_BOXES}')
    out = []
    for i, seg in enumerate(segs, 1):
        parts = seg.split(',')
        if len(parts) != 4:
            raise ValueError(f"box {i} ('{seg.strip()}') does not have 4 numbers")
        try:
            b = [_num(p) for p in parts]
        except ValueError:
            raise ValueError(f"box {i} ('{seg.strip()}') has a part that is not a number") from None
        if any(abs(c) > BOX_COORD_MAX for c in b):
            raise ValueError(f"box {i} ('{seg.strip()}') has a coordinate beyond "
                             f"{_fmt_num(BOX_COORD_MAX)} m")
        if not b[0] < b[2]:
            raise ValueError(f"box {i} ('{seg.strip()}'): x0 is not below x1")
        if not b[1] < b[3]:
            raise ValueError(f"box {i} ('{seg.strip()}'): y0 is not below y1")
        out.append(b)
    return out


PI = math.pi
# Watchdog of lockstep runs unless state_timeout_ms is given (below resend_ms = 500 ms).
LOCKSTEP_STATE_TIMEOUT_MS = 250

# The schema. Defaults follow docs/interfaces.md (arm parameters, rates, watchdog).
SCHEMA = [
    Key('description', 'text', '', 'what the scenario is for (copied into summary.json)',
        'tools/run only'),
    Key('expect', 'choice', 'NO_SAFE_STOP', 'the outcome the scenario expects; the run is OK only '
        'if the processes ran to the end cleanly AND it happened: NO_SAFE_STOP = no safe stop '
        'at all; AT_GOAL, NO_PATH, CONTACT = the final mode; WRIST_IDENTIFIED = the passive wrist\'s '
        'measured accommodation within wrist_tolerance of the commanded one; '
        'CONTACT_STABLE / CONTACT_OSCILLATING = the contact judgement; SAFE_STOP:<reason> = a '
        'safe stop with that reason; DRIVE_AT_REST = the servo drive braked and the arm came to '
        'rest (summary rest_after_stop_s); RECOVERED = a transport safe stop (STATE_TIMEOUT / '
        'STATE_INVALID) that the firmware recovered from, and no stop at the end (summary '
        'recovered)', 'tools/run only (verdict)',
        choices=['NO_SAFE_STOP', 'AT_GOAL', 'NO_PATH', 'CONTACT', 'CONTACT_STABLE',
                 'CONTACT_OSCILLATING', 'DRIVE_AT_REST', 'RECOVERED',
                 'SAFE_STOP:STATE_TIMEOUT', 'SAFE_STOP:STATE_INVALID',
                 'SAFE_STOP:TRACKING_ERROR', 'SAFE_STOP:OPERATOR', 'WRIST_IDENTIFIED']),
    Key('clock', 'choice', 'realtime',
        'realtime: both processes follow the wall clock; lockstep: the sim waits for the '
        'command answering each state (deterministic, as fast as the machine allows)',
        'sim --clock, firmware --clock', choices=['realtime', 'lockstep']),
    Key('target', 'choice', 'host', 'where the control loop runs: host (build/bin/firmware) '
        'or m3 (the Cortex-M3 board image in QEMU netduino2, build/bin/firmware --target m3 '
        'as the bridge; docs/m3_target.md)', 'firmware --target', choices=['host', 'm3']),
    Key('m3_tick_budget', 'int', 60000, 'target m3: instructions a tick may take on the M3 '
        '(half of a 120 MHz, 1 ms period: room for CPI above 1 and interrupts; '
        'docs/m3_target.md); a tick above it fails the run, naming the tick',
        'tools/run only (verdict)', unit='instructions', lo=1, hi=120000000),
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
    Key('fault_drop_state_at', 'optfloat', None, 'fault injection: from this sim time on '
        'ARM_STATE is dropped on its way to the firmware while the physics keeps stepping '
        '(lockstep: the sim stops waiting for answers; the drive watchdog stops the arm); the '
        'sim exits 1 s of wall time after the duration', 'sim --fault-drop-state-at', unit='s',
        lo=0.0, hi=3600.0),
    Key('fault_kill_firmware_at', 'optfloat', None, 'fault injection: tools/run kills the '
        'firmware (SIGKILL) once the sim reports this sim time (SIM_STATUS, every 100 ms of wall '
        'time); realtime clock only (a lockstep sim waits for answers that cannot come)',
        'tools/run only', unit='s', lo=0.0, hi=3600.0),
    Key('faults', 'faults', [], 'fault injection between sim and firmware (docs/faults.md): '
        "windows 'KIND_DIRECTION@START+DURATION[:PARAM]' separated by ';' (START, DURATION in s "
        'of sim time); DIRECTION state (what the sim publishes on ARM_STATE) or command (what '
        'it receives on ARM_COMMAND); KIND drop, loss (PARAM %, default 5), delay (PARAM '
        'periods, default 5), dup (PARAM extra copies, default 1), reorder, replay (PARAM '
        'periods back, default 100), freeze, nan, inf, range, garbage (PARAM bytes, default 64)',
        'sim --faults'),
    Key('fault_kill_sim_at', 'optfloat', None, 'fault injection: tools/run kills the sim '
        '(SIGKILL) once it reports this sim time (SIM_STATUS, every 100 ms of wall time), then '
        'waits up to state timeout + 2 s of wall time for the firmware to stop before ending the '
        'run', 'tools/run only', unit='s', lo=0.0, hi=3600.0),
    Key('recover_states', 'int', 50, 'a SAFE_STOP caused by the transport (STATE_TIMEOUT, '
        'STATE_INVALID) ends after this many consecutive fresh, valid, in-sequence states, with '
        'the reference re-initialised at the measured pose (joint and field modes; path mode '
        'latches); 0 = such stops latch like the others', 'firmware --recover-states', lo=0,
        hi=100000),
    Key('drive_timeout_periods', 'int', 5, 'servo drive watchdog: this many control periods '
        'without a fresh valid ARM_COMMAND -> dynamic braking until commands resume; 0 = off '
        '(the arm coasts)', 'sim --drive-timeout-periods', lo=0, hi=1000),
    Key('drive_brake', 'pair', [50.0, 10.0], 'dynamic-brake coefficients of the drives '
        '(shorted windings, K^2/R): tau = -b theta_dot while braking (watchdog or '
        'ARM_COMMAND.brake)', 'sim --drive-brake', unit='N m s/rad', lo=0.001, hi=400.0),
    Key('sim_tau_max', 'pair', [150.0, 50.0], 'actuator limits of the simulated motors '
        '(the sim clips what it applies to these)', 'sim --tau-max', unit='N m', lo=0.001,
        hi=1000.0),
    Key('plant', 'choice', 'identified', 'the simulated arm: identified = differs from the '
        "firmware's model the way an identified model does (parameters off by a few %, a tool "
        'the model leaves out, friction, quantised encoders, velocity and current-loop lags, '
        'F/T bias and noise; values in docs/arm.md); exact = the model itself, ideal sensing. '
        "Keys shown as 'preset' take the preset's value", 'sim --plant',
        choices=['identified', 'exact']),
    Key('plant_scale', 'vec6', None, "factors on the model's m1, m2, lc1, lc2, I1, I2 giving the "
        'plant\'s', 'sim --plant-scale', lo=0.5, hi=2.0, preset=True,
        pair_names='m1,m2,lc1,lc2,I1,I2'),
    Key('tool_mass', 'float', None, 'mass beyond the F/T sensor at the end point that the model '
        'leaves out (tool, wrist); the sensor reads its inertial force', 'sim --tool-mass',
        unit='kg', lo=0.0, hi=5.0, preset=True),
    Key('joint_damping', 'pair', None, 'viscous friction of the simulated joints',
        'sim --joint-damping', unit='N m s/rad', lo=0.0, hi=100.0, preset=True),
    Key('coulomb_friction', 'pair', None, 'Coulomb friction of the simulated joints',
        'sim --coulomb-friction', unit='N m', lo=0.0, hi=50.0, preset=True),
    Key('encoder_bits', 'bits', None, 'resolution of the joint angle sensors: theta published '
        'quantised to 2 pi / 2^bits', 'sim --encoder-bits', lo=8, hi=24, preset=True),
    Key('velocity_lag_ms', 'float', None, 'theta_dot as a tracking resolver-to-digital '
        'converter gives it: the true rate through a first-order lag', 'sim --velocity-lag-ms',
        unit='ms', lo=0.0, hi=20.0, preset=True),
    Key('current_lag_ms', 'float', None, 'motor torque follows the command through a '
        'first-order lag (current loop)', 'sim --current-lag-ms', unit='ms', lo=0.0, hi=20.0,
        preset=True),
    Key('wrench_bias', 'pair', None, 'constant offset of the F/T sensor\'s x, y force',
        'sim --wrench-bias', unit='N', lo=-100.0, hi=100.0, preset=True, pair_names='fx, fy'),
    Key('command_delay', 'int', 1, 'sample-and-hold: the torque computed from state n acts from '
        'control period n + command_delay (0 = same period, lockstep only)',
        'sim --command-delay', unit='periods', lo=0, hi=10),
    Key('torque_noise', 'float', 0.0, 'standard deviation of Gaussian noise the sim adds to '
        'the applied torques', 'sim --torque-noise', unit='N m', lo=0.0, hi=100.0),
    Key('wrench_noise', 'float', None, 'standard deviation of Gaussian noise on the sensed '
        'wrench', 'sim --wrench-noise', unit='N, N m', lo=0.0, hi=1000.0, preset=True),
    # --- the wall and the compliance compensator (Kazerooni, Waibel & Kim 1990) ---
    Key('wall_position', 'optfloat', None, "x of the end point when the tool touches the wall "
        "(the wall is the plane x = wall_position, the arm on the x < wall_position side). "
        "Set: the sim builds the wall and the firmware follows the end-point path of "
        "wall_path (waypoints are not used); off: no wall, joint waypoints",
        'sim --wall-x; firmware --path', unit='m', lo=-1.0, hi=1.0),
    Key('wall_stiffness', 'float', 2e5, 'contact stiffness of the wall (tool, sensor and wall '
        'in series), converted to ERP/CFM for the physics step', 'sim --wall-stiffness',
        unit='N/m', lo=0.0, hi=1e8, lo_open=True),
    Key('wall_damping', 'float', 50.0, 'contact damping of the wall (tool, sensor and wall; '
        'damping ratio 0.025 on a 5 kg end point at 2e5 N/m)', 'sim --wall-damping',
        unit='N s/m', lo=0.0, hi=1e5),
    Key('wall_friction', 'float', 0.2, 'Coulomb friction coefficient tool-wall',
        'sim --wall-friction', lo=0.0, hi=2.0),
    Key('wall_max_penetration', 'float', 0.01, 'penetration beyond this stops the sim (BLOWUP)',
        'sim --wall-max-penetration', unit='m', lo=0.0, hi=0.1, lo_open=True),
    Key('wall_path', 'pair', [-0.20, -0.30], 'y where the slide along the wall starts and ends '
        '(the path of Fig. 10: approach from theta0 to approach_gap before the wall, press to '
        'push_depth beyond it, slide, hold)', 'firmware --path', unit='m', lo=-1.0, hi=1.0,
        pair_names='y start, y end'),
    Key('push_depth', 'float', 0.01, 'how far beyond the wall surface the path r is commanded',
        'firmware --path', unit='m', lo=0.0, hi=0.05),
    Key('approach_gap', 'float', 0.02, 'the approach ends this far before the wall',
        'firmware --path', unit='m', lo=0.0, hi=0.5),
    Key('approach_time', 'float', 1.5, 'time from theta0 to the approach point',
        'firmware --path', unit='s', lo=0.05, hi=600.0),
    Key('press_time', 'float', 1.0, 'time from the approach point to push_depth beyond the wall',
        'firmware --path', unit='s', lo=0.05, hi=600.0),
    Key('slide_time', 'float', 4.0, 'time of the slide along the wall', 'firmware --path',
        unit='s', lo=0.05, hi=600.0),
    Key('h0', 'float', 0.0, 'DC gain H0 of the compliance compensator H = H0/(Ts+1) on the '
        'wall-normal force (eq. 40); compare with the eq. (39) bound in summary.json',
        'firmware --h0', unit='m/N', lo=0.0, hi=0.03),
    Key('h_time_constant', 'float', 0.05, 'time constant T of H (the paper: 0.05 s)',
        'firmware --h-time-constant', unit='s', lo=0.0005, hi=10.0),
    Key('contact_force', 'pair', [2.0, 0.5], 'CONTACT mode begins above the first sensed '
        'normal force and ends below the second (hysteresis)', 'firmware --contact-force',
        unit='N', lo=0.0, hi=1000.0, pair_names='on, off'),
    Key('judge_window', 'float', 1.0, 'contact stability is judged over the last this many '
        'seconds of the run (docs/scenarios.md, "Contact stability")', 'tools/run only',
        unit='s', lo=0.05, hi=600.0),
    # --- workspace obstacles and whole-arm force sensing (Connolly & Grupen 1992, §7) ---
    Key('obstacles', 'boxes', [], 'axis-aligned boxes in the workspace that the firmware\'s map '
        'knows too (docs/arm.md, "Obstacles and whole-arm force sensing"); static, tall enough '
        'to meet the links; a start (theta0) where a link overlaps one is refused by the sim',
        'sim --obstacles; firmware --obstacles', unit='m'),
    Key('hidden_obstacles', 'boxes', [], 'boxes physically identical to obstacles but only in '
        'the sim: the controller\'s map lacks them (it can only feel them, ARM_STATE.tau_ext)',
        'sim --hidden-obstacles', unit='m'),
    Key('link_radius', 'pair', [0.03, 0.03], 'radii of the collision capsules along link 1 '
        '(base to elbow) and link 2 (elbow to end point, the tool included)',
        'sim --link-radius', unit='m', lo=0.001, hi=0.2, pair_names='link 1, link 2'),
    Key('obstacle_stiffness', 'float', 5e4, 'contact stiffness of every box (link shell and '
        'box in series), converted to ERP/CFM for the physics step', 'sim --obstacle-stiffness',
        unit='N/m', lo=0.0, hi=1e8, lo_open=True),
    Key('obstacle_damping', 'float', 100.0, 'contact damping of every box',
        'sim --obstacle-damping', unit='N s/m', lo=0.0, hi=1e5),
    Key('obstacle_friction', 'float', 0.2, 'Coulomb friction coefficient link-box',
        'sim --obstacle-friction', lo=0.0, hi=2.0),
    Key('obstacle_max_penetration', 'float', 0.02, 'a link penetrating a box deeper than this '
        'stops the sim (BLOWUP)', 'sim --obstacle-max-penetration', unit='m', lo=0.0, hi=0.1,
        lo_open=True),
    Key('tau_ext_noise', 'float', 0.02, 'standard deviation of Gaussian noise on the sensed '
        'external joint torques ARM_STATE.tau_ext (0 = exact); a noise stream of its own, so '
        'the other noise is the same whatever its value', 'sim --tau-ext-noise', unit='N m',
        lo=0.0, hi=100.0),
    # --- harmonic velocity control (Connolly & Grupen 1992) ---
    Key('goal', 'list', [], "joint-space goals of the harmonic field, each a box of half-width "
        "goal_radius. Set (or goal_ws): the firmware drives the arm along the field from theta0 "
        "(waypoints are not used)", 'firmware --goal', unit='rad', lo=-PI, hi=PI, per=2,
        max_items=4, item_names='q1,q3'),
    Key('goal_ws', 'list', [], 'instead of goal: one workspace goal point; every configuration '
        'whose end point lies within goal_radius of it is a goal (both elbow branches)',
        'firmware --goal-ws', unit='m', lo=-2.0, hi=2.0, per=2, max_items=1, item_names='x,y'),
    Key('goal_radius', 'optfloat', None, "goal region size: rad for goal, m for goal_ws; 'off' = "
        "the firmware's default (0.1 rad, 0.05 m)", 'firmware --goal-radius', lo=0.0, hi=1.0,
        lo_open=True),
    Key('k', 'float', 0.98, 'blend weight of the field: phi = k phi_D + (1 - k) phi_N (the paper '
        'uses 0.98); 1 = repel far from obstacles, 0 = graze them', 'firmware --field-k',
        lo=0.0, hi=1.0),
    Key('field_cells', 'int', 64, 'the c-space grid is field_cells x field_cells over theta1, '
        'theta3 in [-pi, pi) (the Cortex-M3 build holds 64)', 'firmware --field-cells',
        unit='cells', lo=8, hi=256),
    Key('relax_budget', 'int', 4096, 'relaxation work inside each tick (cell visits; 4096 = one '
        'sweep of 64 x 64): the field keeps converging and learned cells propagate while the '
        'arm moves', 'firmware --relax-budget', unit='cell visits', lo=0, hi=10000000),
    Key('relax_cost', 'int', 36000, 'and at most this much of the relaxation\'s cost model per '
        'tick, in Cortex-M3 instructions (firmware/harmonic/harmonic_cost.h; 0 = no limit, else '
        'at least 4610 + 300 x field_cells): sized so that a field tick fits m3_tick_budget on the '
        'board (docs/m3_target.md)', 'firmware --relax-cost', unit='M3 instructions', lo=0,
        hi=10000000),
    Key('admittance', 'list', [[0.05, 0.0, 0.05]], 'the accommodation matrix A of V = V0 + A F '
        '(symmetric positive semidefinite: A11, A12 = A21, A22)', 'firmware --admittance',
        unit='rad/(s N m)', lo=-100.0, hi=100.0, per=3, max_items=1, item_names='a11,a12,a22'),
    Key('speed', 'float', 0.5, 'joint-space speed along the streamline and the equipotential '
        '(slowing within 0.3 rad of the goal)', 'firmware --speed', unit='rad/s', lo=0.0,
        hi=5.0, lo_open=True),
    Key('field_hz', 'int', 2, 'HARMONIC_FIELD publication rate (wall time)', 'firmware --field-hz',
        unit='Hz', lo=1, hi=50),
    Key('sweep', 'text', '', "a family of runs: when set, tools/run hands the scenario to "
        "tools/sweep with these ranges (e.g. 'k=0.99,0.5,0.01'); each point is a lockstep run",
        'tools/run only'),
    Key('sweep_metric', 'text', '', 'the summary field the sweep draws (tools/sweep --metric)',
        'tools/run only'),
    # --- the passive hydraulic wrist (Goswami & Peshkin 1999; docs/wrist.md) ---
    Key('wrist', 'choice', 'rigid', "rigid: no wrist, the tool is rigid on the F/T sensor "
        "(the plant of every other scenario); passive: the hydraulic Stewart wrist on the end "
        "point, its 66 damper values synthesized by the firmware from wrist_task and "
        "wrist_center (WRIST_CONFIG) and acknowledged by the sim (WRIST_STATE)",
        'sim --wrist; firmware --wrist-task, --wrist-center', choices=['rigid', 'passive']),
    Key('wrist_task', 'vec6', [0.05, 0.05, 0.015, 20.0, 20.0, 12.0], 'passive wrist: the '
        'diagonal of the task-space accommodation A_t (translation x, y, z in m/(N s), rotation '
        'about x, y, z in rad/(N m s)), wrist axes (z along the wrist, up)',
        'firmware --wrist-task', unit='SI', lo=0.0, hi=1000.0,
        pair_names='ax,ay,az,arx,ary,arz'),
    Key('wrist_center', 'vec3', [0.0, 0.0, 0.001], 'passive wrist: the task-frame origin (the '
        'centre of accommodation) in the platform frame', 'firmware --wrist-center, sim '
        '--wrist-center', unit='m', lo=-1.0, hi=1.0, pair_names='tx,ty,tz'),
    Key('wrist_identify', 'choice', 'off', 'passive wrist: on = the sim pushes the platform '
        'along each task axis with a known constant wrench (the arm held still) and measures '
        'the steady twists: wrist_At_measured in summary.json', 'sim --wrist-identify',
        choices=['off', 'on']),
    Key('wrist_spring', 'float', 0.0, 'passive wrist: a centring spring along each leg (0 = '
        'the pure damper network of the paper; the identification wants 0)', 'sim --wrist-spring',
        unit='N/m', lo=0.0, hi=1e5),
    Key('wrist_compare', 'choice', 'off', 'passive wrist: rigid = after the run, tools/run '
        'repeats the same scenario with wrist = rigid (into OUT/rigid/) and reports both '
        'contact outcomes in summary.json (wrist_contact_passive, wrist_contact_rigid)',
        'tools/run only', choices=['off', 'rigid']),
    Key('wrist_compare_expect', 'choice', 'CONTACT_OSCILLATING', 'the outcome the rigid repeat '
        'of wrist_compare expects; the run is OK only if both expectations are met',
        'tools/run only', choices=['CONTACT_STABLE', 'CONTACT_OSCILLATING', 'NO_SAFE_STOP']),
    Key('wrist_tolerance', 'float', 0.02, 'WRIST_IDENTIFIED: largest wrist_At_rel_err accepted '
        '(error relative to the largest entry of its block)', 'tools/run only', lo=0.0, hi=1.0,
        lo_open=True),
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
# plant keys and their sim flags (passed only when not 'preset')
PLANT_FLAGS = [('plant_scale', '--plant-scale'), ('tool_mass', '--tool-mass'),
               ('joint_damping', '--joint-damping'), ('coulomb_friction', '--coulomb-friction'),
               ('encoder_bits', '--encoder-bits'), ('velocity_lag_ms', '--velocity-lag-ms'),
               ('current_lag_ms', '--current-lag-ms'), ('wrench_bias', '--wrench-bias'),
               ('wrench_noise', '--wrench-noise')]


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
        return (f"udpm://239.255.76.67:{port if port is not None else self.values['lcm_port']}"
                f"?ttl={lcm_ttl()}")

    def sim_argv(self, binary, url):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        argv = [binary, '--lcm-url', url, '--clock', v['clock'], '--duration', f('duration'),
                '--physics-hz', f('physics_hz'), '--control-hz', f('control_hz'),
                '--theta0', f('theta0'), '--tau-max', f('sim_tau_max'),
                '--torque-noise', f('torque_noise'), '--resend-ms', f('resend_ms'),
                '--give-up-s', f('give_up_s'), '--max-energy', f('max_energy'),
                '--seed', f('seed'), '--plant', v['plant'],
                '--command-delay', f('command_delay'),
                '--drive-timeout-periods', f('drive_timeout_periods'),
                '--drive-brake', f('drive_brake')]
        # plant keys left at 'preset' are not passed: the sim's preset gives them
        for key, flag in PLANT_FLAGS:
            if v[key] is not None:
                argv += [flag, f(key)]
        if v['wall_position'] is not None:
            argv += ['--wall-x', f('wall_position'), '--wall-stiffness', f('wall_stiffness'),
                     '--wall-damping', f('wall_damping'), '--wall-friction', f('wall_friction'),
                     '--wall-max-penetration', f('wall_max_penetration')]
        if v['obstacles'] or v['hidden_obstacles']:
            for key in ('obstacles', 'hidden_obstacles'):
                if v[key]:
                    argv += ['--' + key.replace('_', '-'), f(key)]
            argv += ['--link-radius', f('link_radius'),
                     '--obstacle-stiffness', f('obstacle_stiffness'),
                     '--obstacle-damping', f('obstacle_damping'),
                     '--obstacle-friction', f('obstacle_friction'),
                     '--obstacle-max-penetration', f('obstacle_max_penetration')]
        argv += ['--tau-ext-noise', f('tau_ext_noise')]
        if v['wrist'] == 'passive':   # rigid passes nothing: the sim's command line is unchanged
            argv += ['--wrist', 'passive', '--wrist-center', f('wrist_center'),
                     '--wrist-identify', '1' if v['wrist_identify'] == 'on' else '0',
                     '--wrist-spring', f('wrist_spring')]
        if v['fault_silence_at'] is not None:
            argv += ['--fault-silence-at', f('fault_silence_at')]
        if v['fault_nan_at'] is not None:
            argv += ['--fault-nan-at', f('fault_nan_at')]
        if v['fault_drop_state_at'] is not None:
            argv += ['--fault-drop-state-at', f('fault_drop_state_at')]
        if v['faults']:
            argv += ['--faults', f('faults')]
        return argv

    def firmware_argv(self, binary, url):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        argv = [binary, '--lcm-url', url, '--clock', v['clock'], '--rate-hz', f('control_hz')]
        if v['wall_position'] is not None:
            argv += self.path_args()
        elif self.field_mode():
            argv += self.field_args()
        else:
            argv += ['--waypoints', f('waypoints')]
        if v['wrist'] == 'passive':
            argv += ['--wrist-task', f('wrist_task'), '--wrist-center', f('wrist_center')]
        return argv + ['--kp', f('kp'), '--kv', f('kv'),
                       '--tau-max', f('tau_max'), '--state-timeout-ms', self.state_timeout_arg(),
                       '--track-err-max', f('track_err_max'), '--status-hz', f('status_hz'),
                       '--recover-states', f('recover_states')]

    def field_mode(self):
        return bool(self.values['goal'] or self.values['goal_ws'])

    def field_args(self):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        argv = (['--goal', f('goal')] if v['goal'] else ['--goal-ws', f('goal_ws')])
        if v['goal_radius'] is not None:
            argv += ['--goal-radius', f('goal_radius')]
        argv += ['--field-start', f('theta0'), '--link-radius', f('link_radius')]
        if v['obstacles']:
            argv += ['--obstacles', f('obstacles')]
        return argv + ['--field-k', f('k'), '--field-cells', f('field_cells'),
                       '--relax-budget', f('relax_budget'), '--relax-cost', f('relax_cost'),
                       '--admittance', f('admittance'),
                       '--speed', f('speed'), '--field-hz', f('field_hz')]

    def obstacle_boxes(self, key='obstacles'):
        """The boxes of key 'obstacles' or 'hidden_obstacles' as [(x0, y0, x1, y1), ...] (m),
        e.g. for plots."""
        if key not in ('obstacles', 'hidden_obstacles'):
            raise KeyError(f"{key!r}: expected 'obstacles' or 'hidden_obstacles'")
        return [tuple(b) for b in self.values[key]]

    def has_obstacles(self):
        return bool(self.values['obstacles'] or self.values['hidden_obstacles'])

    def wall_normal(self):
        """Unit wall normal, from the wall towards the arm (the sim's wall is x = const)."""
        return (-1.0, 0.0)

    def end_point_path(self):
        """The end-point path r of a wall scenario: [[x, y, T], ...] (m, m, s from the
        previous point): FK(theta0) -> approach_gap before the wall at y start ->
        push_depth beyond it -> slide to y end. FK with the firmware's link lengths."""
        v = self.values
        t1, t3 = v['theta0']
        _, (x0, y0) = fk(t1, t3)
        xw, (ya, yb) = v['wall_position'], v['wall_path']
        xp = xw + v['push_depth']
        return [[round(x0, 6), round(y0, 6), 0.0],
                [round(xw - v['approach_gap'], 6), ya, v['approach_time']],
                [round(xp, 6), ya, v['press_time']],
                [round(xp, 6), yb, v['slide_time']]]

    def end_point_path_total(self):
        return sum(p[2] for p in self.end_point_path()[1:])

    def path_args(self):
        f = lambda key: KEYS[key].format(self.values[key])
        n = self.wall_normal()
        return ['--path', ';'.join(','.join(_fmt_num(x) for x in p) for p in self.end_point_path()),
                '--elbow', '1', '--wall-normal', f'{_fmt_num(n[0])},{_fmt_num(n[1])}',
                '--h0', f('h0'), '--h-time-constant', f('h_time_constant'),
                '--contact-force', f('contact_force')]

    def state_timeout_arg(self):
        if self.values['clock'] == 'lockstep' and self.origin['state_timeout_ms'] == 'default':
            return str(LOCKSTEP_STATE_TIMEOUT_MS)
        return KEYS['state_timeout_ms'].format(self.values['state_timeout_ms'])

    def wall_timeout(self):
        w = self.values['wall_timeout']
        # target m3: QEMU's USART carries a few kB/s host -> board, a lockstep tick takes
        # 5-30 ms of wall time (docs/m3_target.md)
        per_s = 5.0 if self.values['target'] == 'host' else 60.0
        return w if w > 0 else 60.0 + per_s * self.values['duration']


def _copy(v):
    return [list(x) if isinstance(x, list) else x for x in v] if isinstance(v, list) else v


def _bad_value(where, key, text, reason=''):
    why = f' ({reason})' if reason else ''
    return (f"{where}: key '{key.name}': value '{text}' is not allowed{why}; expected "
            f"{key.allowed()}")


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
            import difflib
            close = difflib.get_close_matches(arg[:-4] if arg.endswith('.scn') else arg,
                                              have, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ''
            raise ScenarioError(f"scenario '{arg}': no such file, and not a name in "
                                f"scenarios/{hint}; have: {', '.join(have) or 'none'}")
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


def load(arg, overrides=(), make_vars=()):
    """Scenario from a name or path plus `key=value` overrides and `NAME=VALUE` variables of
    the make command line (`make sim duration=2`: applied when NAME is a scenario key, refused
    with the SET= hint otherwise). ScenarioError lists every problem found; warnings (not
    errors) end up in Scenario.warnings."""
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
    for mv in make_vars:
        k, _, val = mv.partition('=')
        where = f"make variable {k}"
        if k not in KEYS:
            import difflib
            close = difflib.get_close_matches(k.lower(), KEYS, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ''
            errors.append(f"make command line: variable '{mv}' is neither a scenario key{hint} "
                          f"nor one of the Makefile's (SCENARIO, SET, SAN, CC, CFLAGS, ...); "
                          f"scenario keys given as make variables are applied, or write "
                          f"SET=\"key=value ...\" (keys: docs/scenarios.md)")
            continue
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
    except ValueError as e:
        errors.append(_bad_value(where, key, val, str(e)))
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
    if v['fault_kill_firmware_at'] is not None and v['clock'] != 'realtime':
        errors.append(f"{o['fault_kill_firmware_at']}: key 'fault_kill_firmware_at' is not "
                      f"allowed with clock = {v['clock']} ({o['clock']}); expected clock = "
                      f"realtime (a lockstep sim waits for the answers of a killed firmware)")
    for fw in v['faults']:
        if fw[1] >= v['duration']:
            errors.append(f"{o['faults']}: key 'faults': window '{fw[0]}@{_fmt_num(fw[1])}' is not "
                          f"allowed; expected a START before duration = "
                          f"{KEYS['duration'].format(v['duration'])} s")
    if v['expect'] == 'RECOVERED' and v['recover_states'] == 0:
        errors.append(f"{o['expect']}: key 'expect': value 'RECOVERED' is not allowed with "
                      f"recover_states = 0 ({o['recover_states']}); expected recover_states >= 1")
    for k in ('fault_silence_at', 'fault_nan_at', 'fault_drop_state_at', 'fault_kill_firmware_at',
              'fault_kill_sim_at'):
        if v[k] is not None and v[k] >= v['duration']:
            errors.append(f"{o[k]}: key '{k}': value '{KEYS[k].format(v[k])}' is not allowed; "
                          f"expected 'off' or a time before duration = "
                          f"{KEYS['duration'].format(v['duration'])} s")
    if v['command_delay'] == 0 and v['clock'] == 'realtime':
        errors.append(f"{o['command_delay']}: key 'command_delay': value '0' is not allowed with "
                      f"clock = realtime ({o['clock']}); expected at least 1 (in real time a "
                      f"command cannot act before it is computed) or clock = lockstep")
    if v['contact_force'][1] >= v['contact_force'][0]:
        errors.append(f"{o['contact_force']}: key 'contact_force': value "
                      f"'{KEYS['contact_force'].format(v['contact_force'])}' is not allowed; "
                      f"expected on > off")
    errors += _check_field(sc)
    errors += _check_start_clear(sc)
    if v['wrist'] == 'rigid':
        for k in ('wrist_identify', 'wrist_compare'):
            if v[k] != 'off':
                errors.append(f"{o[k]}: key '{k}': value '{v[k]}' is not allowed with wrist = rigid "
                              f"({o['wrist']}); expected 'off' or wrist = passive")
    if v['expect'] == 'WRIST_IDENTIFIED' and v['wrist_identify'] != 'on':
        errors.append(f"{o['expect']}: key 'expect': value 'WRIST_IDENTIFIED' is not allowed with "
                      f"wrist_identify = {v['wrist_identify']} ({o['wrist_identify']}); expected "
                      f"wrist = passive and wrist_identify = on")
    if v['wall_position'] is not None:
        errors += _check_wall_path(sc)
        period = 1.0 / v['control_hz']
        if v['h_time_constant'] < period / 16:
            errors.append(f"{o['h_time_constant']}: key 'h_time_constant': value "
                          f"'{KEYS['h_time_constant'].format(v['h_time_constant'])}' is not allowed "
                          f"with control_hz = {v['control_hz']}; expected at least 1/16 of the "
                          f"control period ({_fmt_num(period / 16)} s)")
        if o['waypoints'] != 'default':
            sc.warnings.append(f"waypoints ({o['waypoints']}) are not used: wall_position is set, "
                               f"the firmware follows the end-point path")
        tail = v['duration'] - sc.end_point_path_total()
        if tail < v['judge_window']:
            sc.warnings.append(f"the wall path takes {_fmt_num(round(sc.end_point_path_total(), 6))} s and "
                               f"duration = {KEYS['duration'].format(v['duration'])} s: the last "
                               f"judge_window = {KEYS['judge_window'].format(v['judge_window'])} s "
                               f"of the run is not all after the slide")
        return errors
    if sc.field_mode():
        return errors
    if v['expect'] == 'NO_PATH':
        errors.append(f"{o['expect']}: key 'expect': value 'NO_PATH' is not allowed without the "
                      f"harmonic field; expected another outcome (or set goal / goal_ws)")
    if v['expect'] in ('CONTACT_STABLE', 'CONTACT_OSCILLATING', 'CONTACT'):
        errors.append(f"{o['expect']}: key 'expect': value '{v['expect']}' is not allowed without "
                      f"a wall; expected NO_SAFE_STOP, AT_GOAL or SAFE_STOP:<reason> (or set wall_position)")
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


def box_segment_distance(box, a, c):
    """Signed distance (m) in the x-y plane from the segment a-c to the box (x0, y0, x1, y1):
    apart > 0, else minus the depth of the segment's deepest point; sim_box_segment_distance."""
    x0, y0, x1, y1 = box

    def depths(p):
        return [p[0] - x0, x1 - p[0], p[1] - y0, y1 - p[1]]
    f0, f1 = depths(a), depths(c)
    best = max(min(f0), min(f1))
    for i in range(4):
        for j in range(i + 1, 4):
            den = (f1[j] - f0[j]) - (f1[i] - f0[i])
            if den != 0.0:
                t = (f0[i] - f0[j]) / den
                if 0.0 < t < 1.0:
                    best = max(best, min(f0[k] + t * (f1[k] - f0[k]) for k in range(4)))
    if best >= 0.0:
        return -best

    def pt_box(p):
        return math.hypot(max(x0 - p[0], 0.0, p[0] - x1), max(y0 - p[1], 0.0, p[1] - y1))

    def pt_seg(p):
        ux, uy = c[0] - a[0], c[1] - a[1]
        n2 = ux * ux + uy * uy
        t = 0.0 if n2 == 0.0 else min(1.0, max(0.0, ((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / n2))
        return math.hypot(p[0] - a[0] - t * ux, p[1] - a[1] - t * uy)
    return min([pt_box(a), pt_box(c)] + [pt_seg(q) for q in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))])


TOOL_RADIUS = 0.02   # m, sim/sim_wall.h SIM_TOOL_RADIUS


def _check_start_clear(sc):
    """The sim refuses a start where a link overlaps a box: say so first, with the keys."""
    v, o = sc.values, sc.origin
    t1, t3 = v['theta0']
    e, p = fk(t1, t3)
    geoms = [('link 1', (0.0, 0.0), e, v['link_radius'][0]), ('link 2', e, p, v['link_radius'][1]),
             ('the tool', p, p, TOOL_RADIUS)]
    errors = []
    for key in ('obstacles', 'hidden_obstacles'):
        for i, b in enumerate(v[key], 1):
            for name, a, c, r in geoms:
                cl = box_segment_distance(b, a, c) - r
                if cl < 0.0:
                    errors.append(f"{o['theta0']}: key 'theta0': value "
                                  f"'{KEYS['theta0'].format(v['theta0'])}' puts {name} inside box "
                                  f"{i} of {key} ({o[key]}: {KEYS[key].format([b])}; penetration "
                                  f"{-cl:.4f} m with link_radius = "
                                  f"{KEYS['link_radius'].format(v['link_radius'])}); expected a "
                                  f"start where no link overlaps a box")
                    break
    return errors


def _check_field(sc):
    """The field keys among themselves and against the other modes."""
    v, o, errors = sc.values, sc.origin, []
    if v['goal'] and v['goal_ws']:
        errors.append(f"{o['goal_ws']}: key 'goal_ws' is not allowed with goal ({o['goal']}); "
                      f"expected one of them")
    for g in v['goal']:
        if abs(g[1]) > 2.8:
            errors.append(f"{o['goal']}: key 'goal': value '{KEYS['goal'].format(v['goal'])}' is "
                          f"not allowed; expected q3 in [-2.8, 2.8] rad (the joint limit)")
    a = v['admittance'][0] if v['admittance'] else None
    if a is None or a[0] < 0 or a[2] < 0 or a[0] * a[2] < a[1] * a[1]:
        errors.append(f"{o['admittance']}: key 'admittance': value "
                      f"'{KEYS['admittance'].format(v['admittance'])}' is not allowed; expected "
                      f"a symmetric positive semidefinite A: a11 >= 0, a22 >= 0, "
                      f"a11 a22 >= a12^2")
    if sc.field_mode() and v['wall_position'] is not None:
        errors.append(f"{o['wall_position']}: key 'wall_position' is not allowed with the "
                      f"harmonic field ({o['goal'] if v['goal'] else o['goal_ws']}); expected one "
                      f"of the two experiments")
    if sc.field_mode() and v['expect'] in ('CONTACT_STABLE', 'CONTACT_OSCILLATING'):
        errors.append(f"{o['expect']}: key 'expect': value '{v['expect']}' is not allowed with "
                      f"the harmonic field; expected AT_GOAL, NO_PATH, NO_SAFE_STOP or "
                      f"SAFE_STOP:<reason>")
    return errors


# What the firmware's loop_init demands of every sample of the end-point path
# (firmware/loop/loop.c path_ok, firmware/admittance/cart_ref.h): checked here first so that
# a bad wall scenario is refused with its keys named and nothing started.
_DET_MIN = 0.01                      # m^2, CART_REF_DET_MIN
_THETA3_MAX = 2.8 + 0.1              # rad, loop_config_default's accepted range


def _check_wall_path(sc):
    v, o = sc.values, sc.origin
    errors = []
    t1, t3 = v['theta0']
    x0 = fk(t1, t3)[1][0]
    if x0 >= v['wall_position']:
        errors.append(f"{o['theta0']}: key 'theta0': value '{KEYS['theta0'].format(v['theta0'])}' "
                      f"puts the end point at x = {x0:.4f} m, at or beyond the wall "
                      f"(wall_position = {KEYS['wall_position'].format(v['wall_position'])}, "
                      f"{o['wall_position']}); expected a start on the x < wall_position side")
        return errors
    pts = sc.end_point_path()
    names = ['theta0 (start)', 'approach (approach_gap, wall_path y start)',
             'press (push_depth, wall_path y start)', 'slide end (push_depth, wall_path y end)']
    prev = None
    for k in range(1, len(pts)):
        (xa, ya, _), (xb, yb, _) = pts[k - 1], pts[k]
        for i in range(0, 51):
            u = i / 50.0
            x, y = xa + u * (xb - xa), ya + u * (yb - ya)
            where = (f"the end-point path between {names[k - 1]} and {names[k]}, at "
                     f"({x:.4f}, {y:.4f}) m")
            r2 = x * x + y * y
            c3 = (r2 - ARM_L1 ** 2 - ARM_L2 ** 2) / (2 * ARM_L1 * ARM_L2)
            if not -1.0 <= c3 <= 1.0:
                errors.append(f"{o['wall_position']}: {where} is out of reach (distance "
                              f"{math.sqrt(r2):.4f} m from the shoulder; reach "
                              f"[{abs(ARM_L1 - ARM_L2):g}, {ARM_L1 + ARM_L2:g}] m): change "
                              f"wall_position, wall_path, push_depth or theta0")
                return errors
            th3 = math.acos(c3)
            if ARM_L1 * ARM_L2 * math.sin(th3) < _DET_MIN or th3 > _THETA3_MAX:
                errors.append(f"{o['wall_position']}: {where} needs theta3 = {th3:.3f} rad, too "
                              f"close to a singular J (|det J| < {_DET_MIN} m^2) or beyond the "
                              f"joint range {_THETA3_MAX:g} rad: change wall_position, wall_path, "
                              f"push_depth or theta0")
                return errors
            th1 = math.atan2(y, x) - math.atan2(ARM_L2 * math.sin(th3), ARM_L1 + ARM_L2 * c3)
            th1 = math.remainder(th1, 2 * math.pi)
            if prev is not None and abs(th1 - prev) > math.pi:
                errors.append(f"{o['wall_position']}: {where} crosses theta1 = +-pi (the "
                              f"inverse kinematics wraps there): change the wall or theta0")
                return errors
            prev = th1
    return errors


# --- the values the firmware runs (Q15.16) -----------------------------------------------
# Relative difference between a requested and an effective value above which tools/run warns.
QUANT_WARN_FRACTION = 0.001
Q16_ONE = 65536


def q16_round(x):
    """x as firmware/fixed/fixed.c q16_from_f64_bits stores it: nearest multiple of 2^-16,
    ties away from zero (exact arithmetic)."""
    from fractions import Fraction
    f = abs(Fraction(x)) * Q16_ONE
    q = int(f + Fraction(1, 2))
    return (-q if x < 0 else q) / Q16_ONE


def _firmware_fixed_keys(sc):
    """(key, scale, unit) of the keys the firmware converts to Q15.16 (firmware/hal/hal_main.c
    build_config): the value times scale is what is quantised (H0 goes in um/N)."""
    keys = [('kp', 1.0), ('kv', 1.0), ('tau_max', 1.0), ('track_err_max', 1.0)]
    if sc['wall_position'] is not None:
        keys += [('h0', 1e6), ('contact_force', 1.0)]
    else:
        keys += [('waypoints', 1.0)]
    return keys


def _flat(v):
    if isinstance(v, list):
        return [y for x in v for y in (_flat(x) if isinstance(x, list) else [x])]
    return [v]


def effective_values(sc):
    """{key: (effective value as the scenario would write it, largest relative difference)} for
    every fixed-point key whose effective value differs from the requested one. The
    waypoints' first T is not used (0); h_time_constant goes to whole microseconds."""
    out = {}
    for k, scale in _firmware_fixed_keys(sc):
        req = sc[k]
        if k == 'waypoints':
            eff = [[q16_round(a), q16_round(b), q16_round(t)] for a, b, t in req]
            eff[0][2] = 0.0
        elif isinstance(req, list):
            eff = [q16_round(x * scale) / scale for x in req]
        else:
            eff = q16_round(req * scale) / scale
        rel = 0.0
        for r, e in zip(_flat(req), _flat(eff)):
            if r != e:
                rel = max(rel, abs(e - r) / abs(r) if r else math.inf)
        if _flat(req) != _flat(eff):
            out[k] = (KEYS[k].format(eff), rel)
    if sc['wall_position'] is not None:
        t = sc['h_time_constant']
        eff = int(t * 1e6 + 0.5) / 1e6
        if eff != t:
            out['h_time_constant'] = (_fmt_num(eff), abs(eff - t) / t)
    return out


def quantisation_warnings(sc):
    """One line per fixed-point key whose effective value differs by more than
    QUANT_WARN_FRACTION from the requested one."""
    w = []
    for k, (eff, rel) in effective_values(sc).items():
        if rel > QUANT_WARN_FRACTION:
            w.append(f"{sc.origin[k]}: key '{k}': value '{KEYS[k].format(sc[k])}' runs as "
                     f"'{eff}' in the firmware (Q15.16, 2^-16 = 1.526e-05 steps"
                     + (', H0 in um/N' if k == 'h0' else '')
                     + f"): {rel * 100:.3g} % off, more than {QUANT_WARN_FRACTION * 100:g} %")
    return w


def doc_table():
    """Markdown table of every key (the one in docs/scenarios.md)."""
    rows = ['| key | default | allowed | meaning | goes to |', '|---|---|---|---|---|']
    for k in SCHEMA:
        d = KEYS[k.name].format(k.default) if k.default != '' else ''
        d = d if d != '' else '(empty)'
        rows.append(f"| `{k.name}` | `{d}` | {k.allowed()} | {k.meaning} | {k.maps_to} |")
    return '\n'.join(rows) + '\n'


if __name__ == '__main__':
    if sys.argv[1:] in (['-h'], ['--help']):
        print('usage: scenario.py --doc | --update-doc | --check SCENARIO [key=value ...] | '
              '--bound-args SCENARIO [key=value ...]')
        sys.exit(0)
    if sys.argv[1:] == ['--doc']:
        sys.stdout.write(doc_table())
    elif sys.argv[1:] == ['--update-doc']:
        # rewrite the generated table of docs/scenarios.md in place
        doc = os.path.join(ROOT, 'docs', 'scenarios.md')
        with open(doc, encoding='utf-8') as fh:
            text = fh.read()
        begin, end = '<!-- BEGIN KEYS (generated) -->\n', '<!-- END KEYS -->'
        a, b = text.index(begin) + len(begin), text.index(end)
        with open(doc, 'w', encoding='utf-8') as fh:
            fh.write(text[:a] + doc_table() + text[b:])
        print(f'updated {doc}')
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
    elif len(sys.argv) >= 3 and sys.argv[1] == '--bound-args':
        # build/bin/hbound --scenario: the end-point path and gains of a wall scenario,
        # as one line of hbound flags
        try:
            s = load(sys.argv[2], sys.argv[3:])
        except ScenarioError as e:
            print(e, file=sys.stderr)
            sys.exit(2)
        if s['wall_position'] is None:
            print(f"scenario '{s.name}' ({s.path}) has no wall (wall_position = off): no end-point "
                  f"path to bound", file=sys.stderr)
            sys.exit(2)
        import shlex
        a = s.path_args()
        print(shlex.join([a[0], a[1], '--kp', KEYS['kp'].format(s['kp']), '--elbow', '1',
                          '--h0', KEYS['h0'].format(s['h0'])]))
    else:
        print('usage: scenario.py --doc | --update-doc | --check SCENARIO [key=value ...] | '
              '--bound-args SCENARIO [key=value ...]', file=sys.stderr)
        sys.exit(2)
