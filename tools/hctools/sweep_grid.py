"""The points of a sweep: the varied keys' ranges and lists (key=a:b:n[:log], v1,v2,... or
v1/v2/...), the grid over one or two of them, each point's overrides and folder name, and
their validation by the scenario's own validator before anything starts."""
import itertools
import math
import os
import re
import subprocess

from . import ROOT
from . import scenario as scn

PY = os.path.join(ROOT, '.venv', 'bin', 'python')
CHECK = os.path.join(ROOT, 'tools', 'hctools', 'scenario.py')
VARIABLE_KINDS = ('int', 'float', 'optfloat', 'pair')
MAX_VARIED = 2
MAX_POINTS = 10000

RANGE_HELP = ("a range is key=a:b:n (n >= 2 values from a to b, evenly spaced) or "
              "key=a:b:n:log (geometric, a and b > 0); a list is key=v1,v2,... for a "
              "single-number key or key=v1/v2/... for any key (pairs: kp=400,200/800,400); "
              "a pair key takes a range of pairs, kp=100,50:800,400:4")


class SweepError(Exception):
    """Bad sweep input; str() is the message (one error per line)."""


# --- values ------------------------------------------------------------------------------

_NUM = re.compile(r'[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?')


def _number(text):
    t = text.strip()
    if not _NUM.fullmatch(t):
        raise ValueError(t)
    v = float(t)
    if not math.isfinite(v):
        raise ValueError(t)
    return v


def _round(v):
    """12 significant digits: linspace(0, 0.3, 4) gives 0.1, not 0.09999999999999999."""
    return float(f'{v:.12g}')


def _fmt_scalar(v):
    if isinstance(v, int):
        return str(v)
    if float(v).is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


def fmt_value(v):
    """Text of a varied value as it goes on the tools/run command line."""
    if isinstance(v, (list, tuple)):
        return ','.join(_fmt_scalar(x) for x in v)
    return _fmt_scalar(v)


class Varied:
    """One varied key: the argument as given, how it is spaced, the values."""

    def __init__(self, key, spec, spacing, values):
        self.key, self.spec, self.spacing, self.values = key, spec, spacing, values
        self.texts = [fmt_value(v) for v in values]
        self.unit = scn.KEYS[key].unit
        self.is_pair = scn.KEYS[key].kind == 'pair'

    def as_json(self):
        return {'key': self.key, 'unit': self.unit, 'spec': self.spec, 'spacing': self.spacing,
                'values': self.values}


def _parse_end(text, key, arg, which):
    k = scn.KEYS[key]
    parts = text.split(',')
    want = 2 if k.kind == 'pair' else 1
    if len(parts) != want:
        raise SweepError(f"argument '{arg}': range {which} '{text}' is not "
                         f"{'two numbers a,b (joint 1, joint 3)' if want == 2 else 'a number'}"
                         f"; {RANGE_HELP}")
    try:
        v = [_number(p) for p in parts]
    except ValueError:
        raise SweepError(f"argument '{arg}': range {which} '{text}' is not "
                         f"{'two numbers' if want == 2 else 'a number'}; {RANGE_HELP}")
    return v if want == 2 else v[0]


def _parse_range(key, value, arg, log_all):
    parts = value.split(':')
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].strip() not in ('log', 'lin')):
        raise SweepError(f"argument '{arg}': expected a:b:n or a:b:n:log, got '{value}'; "
                         f"{RANGE_HELP}")
    a = _parse_end(parts[0], key, arg, 'start')
    b = _parse_end(parts[1], key, arg, 'end')
    n_text = parts[2].strip()
    if not re.fullmatch(r'\d+', n_text) or int(n_text) < 2:
        raise SweepError(f"argument '{arg}': the number of values n = '{parts[2]}' must be a "
                         f"whole number >= 2 (a single value is key=value); {RANGE_HELP}")
    n = int(n_text)
    if n > MAX_POINTS:
        raise SweepError(f"argument '{arg}': n = {n} values; at most {MAX_POINTS}")
    spacing = parts[3].strip() if len(parts) == 4 else ('log' if log_all else 'lin')
    spacing = 'log' if spacing == 'log' else 'linear'
    av, bv = (a, b) if isinstance(a, list) else ([a], [b])
    if spacing == 'log' and any(x <= 0 for x in av + bv):
        raise SweepError(f"argument '{arg}': geometric spacing (':log'"
                         f"{' or --log' if log_all else ''}) needs a and b > 0")
    cols = []
    for x0, x1 in zip(av, bv):
        if spacing == 'log':
            col = [x0 * (x1 / x0) ** (i / (n - 1)) for i in range(n)]
        else:
            col = [x0 + (x1 - x0) * i / (n - 1) for i in range(n)]
        col[0], col[-1] = x0, x1
        cols.append([_round(c) for c in col])
    values = [list(t) for t in zip(*cols)] if len(cols) == 2 else cols[0]
    notes = []
    if scn.KEYS[key].kind == 'int':
        rounded = [int(round(v)) for v in values]
        if rounded != values:
            if len(set(rounded)) != len(rounded):
                raise SweepError(f"argument '{arg}': key '{key}' takes integers and the values "
                                 f"{', '.join(fmt_value(v) for v in values)} round to repeated "
                                 f"integers; choose fewer points or a wider range")
            notes.append(f"key '{key}' takes integers: {', '.join(fmt_value(v) for v in values)} "
                         f"rounded to {', '.join(str(v) for v in rounded)}")
        values = rounded
    return Varied(key, value, spacing, values), notes


def _parse_list(key, value, arg):
    k = scn.KEYS[key]
    sep = '/' if ('/' in value or k.kind == 'pair') else ','
    elems = [e.strip() for e in value.split(sep)]
    if len(elems) < 2 or any(e == '' for e in elems):
        raise SweepError(f"argument '{arg}': a list needs two or more values separated by "
                         f"'{sep}', none empty; {RANGE_HELP}")
    values = []
    for e in elems:
        parts = e.split(',')
        want = 2 if k.kind == 'pair' else 1
        try:
            if len(parts) != want:
                raise ValueError(e)
            v = [_number(p) for p in parts]
        except ValueError:
            raise SweepError(f"argument '{arg}': list value '{e}' is not "
                             f"{'two numbers a,b (joint 1, joint 3)' if want == 2 else 'a number'}"
                             f" (a varied value must be a number; 'off' cannot be varied)")
        if want == 1:
            v = v[0]
            if k.kind == 'int' and v.is_integer() and re.fullmatch(r'[+-]?\d+', e):
                v = int(v)
        values.append(v)
    if len(set(fmt_value(v) for v in values)) != len(values):
        raise SweepError(f"argument '{arg}': a value appears twice in the list")
    return Varied(key, value, 'list', values)


FORCED = {'clock': 'lockstep'}


def classify(args, log_all):
    """(varied, fixed, notes, errors) from the command-line key=value arguments.
    fixed: the key=value texts passed through to every point, unknown keys and arguments
    without '=' included (the scenario validator reports those, with its 'did you mean')."""
    varied, fixed, notes, errors = [], [], [], []
    seen = {}
    for arg in args:
        if '=' not in arg:
            fixed.append(arg)               # the validator says "expected 'key=value'"
            continue
        key, value = (s.strip() for s in arg.split('=', 1))
        k = scn.KEYS.get(key)
        if k is None:
            fixed.append(arg)
            continue
        if key in seen:
            errors.append(f"argument '{arg}': key '{key}' given twice (first '{seen[key]}')")
            continue
        seen[key] = arg
        is_range = ':' in value and k.kind != 'text'
        is_list = not is_range and (
            (k.kind == 'pair' and '/' in value) or
            (k.kind in ('int', 'float', 'optfloat', 'choice') and (',' in value or '/' in value)))
        if not (is_range or is_list):
            if key == 'clock' and value != 'lockstep':
                errors.append(f"argument '{arg}': every point of a sweep runs with "
                              f"clock=lockstep (deterministic, as fast as the machine allows)")
            elif key == 'lcm_port' and value.strip() not in ('0', '+0', '-0'):
                errors.append(f"argument '{arg}': points run in parallel and each must pick its "
                              f"own LCM port; leave lcm_port at 0")
            elif key not in FORCED:
                fixed.append(f'{key}={value}')
            continue
        if k.kind not in VARIABLE_KINDS or key == 'lcm_port':
            errors.append(f"argument '{arg}': key '{key}' cannot be varied (a sweep varies keys "
                          f"that take numbers or pairs of numbers)")
            continue
        try:
            if is_range:
                v, nn = _parse_range(key, value, arg, log_all)
                notes += nn
            else:
                v = _parse_list(key, value, arg)
        except SweepError as e:
            errors.append(str(e))
            continue
        varied.append(v)
    if len(varied) > MAX_VARIED:
        errors.append(f"{len(varied)} varied keys ({', '.join(v.key for v in varied)}); at most "
                      f"{MAX_VARIED} (a 1-D sweep or a 2-D grid)")
    elif varied:
        npts = math.prod(len(v.values) for v in varied)
        if npts > MAX_POINTS:
            errors.append(f"{npts} points; at most {MAX_POINTS}")
    return varied, fixed, notes, errors


NOTHING_TO_SWEEP = "nothing to sweep: give one or two varied keys, key=a:b:n; " + RANGE_HELP


def grid(varied):
    """[(index, [value of each varied key])]: the first key outer, the second inner."""
    return list(enumerate(itertools.product(*(range(len(v.values)) for v in varied))))


def point_overrides(varied, idx):
    return [f'{v.key}={v.texts[i]}' for v, i in zip(varied, idx)]


def point_dirname(index, npts, varied, idx):
    w = len(str(npts - 1))
    return f'{index:0{w}d}-' + '-'.join(f'{v.key}={v.texts[i]}' for v, i in zip(varied, idx))


# --- validation ---------------------------------------------------------------------------

def check(scenario, overrides):
    """The scenario's validator as a command: (exit status, stderr)."""
    p = subprocess.run([PY, CHECK, '--check', scenario, *overrides], capture_output=True,
                       text=True)
    return p.returncode, p.stderr.strip()


def validate(scenario, fixed, varied, points):
    """The scenario's own validator for the first and the last point (its messages, with
    file:line and 'did you mean'), then every point in-process. Returns (warnings, the
    wall timeout of each point); SweepError with the validator's message otherwise."""
    warnings = []
    ends = [points[0]] + ([points[-1]] if len(points) > 1 else [])
    for index, idx in ends:
        rc, err = check(scenario, [*fixed, 'clock=lockstep', *point_overrides(varied, idx)])
        if rc != 0:
            msg = err or f'scenario check exited {rc}'
            what = 'first' if index == 0 else 'last'
            ov = ' '.join(point_overrides(varied, idx))
            raise SweepError(f"{msg}\n(scenario check of the {what} point: {ov})")
        for line in err.splitlines():
            line = line.strip()
            if line.startswith('warning: '):
                line = line[len('warning: '):]
            if line and line not in warnings:
                warnings.append(line)
    timeouts, errors = [], []
    for index, idx in points:
        ov = point_overrides(varied, idx)
        try:
            sc = scn.load(scenario, [*fixed, 'clock=lockstep', *ov])
        except scn.ScenarioError as e:
            errors.append(f"point {index} ({' '.join(ov)}): {e}")
            continue
        timeouts.append(sc.wall_timeout())
        for w in sc.warnings:
            if w not in warnings:
                warnings.append(w)
    if errors:
        raise SweepError('\n'.join(errors))
    return warnings, timeouts
