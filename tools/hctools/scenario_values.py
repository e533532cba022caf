"""The value kinds of scenario keys: a Key (name, kind, default, allowed range, meaning, where
it goes) parses a value from its text, formats it back and says what a valid one looks like;
the fault windows and the obstacle boxes have their own parsers. The keys themselves:
scenario_schema.py."""
import math
import re

MAX_WAYPOINTS = 16  # firmware/arm/traj.h TRAJ_MAX_WAYPOINTS
MAX_BOXES = 16      # sim/sim_obstacles.h SIM_OBST_MAX (per key)
BOX_COORD_MAX = 5.0  # m, SIM_OBST_COORD_MAX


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
