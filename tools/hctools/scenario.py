"""Scenario files: format, loading, the resolved Scenario, the values the firmware runs.

Format (docs/scenarios.md): plain text, one `key = value` per line, `#` starts a comment
(anywhere on a line), blank lines ignored, a line ending in `\\` continues on the next one.
Every key may appear at most once. Keys not given take the schema default.
Command-line overrides `key=value` go through the same validation ("command line" in place
of file:line).

`python3 tools/hctools/scenario.py --doc` prints the key table of docs/scenarios.md.

The parts: the value kinds (scenario_values.py), the schema of keys (scenario_schema.py), the
checks across keys (scenario_checks.py), the process command lines (scenario_argv.py); this
module loads a file with its overrides and is what the tools import (`scenario as scn`).
"""
import math
import os
import sys

if __name__ == '__main__' and not __package__:
    # run as a script (tools/hctools/scenario.py --doc): import its siblings as the package's
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    __package__ = 'hctools'

from .scenario_argv import ProcessArgs  # noqa: E402
from .scenario_checks import _cross_check, box_segment_distance  # noqa: E402,F401 (scn.)
from .scenario_schema import KEYS, SCHEMA, doc_table  # noqa: E402
from .scenario_values import _fmt_num  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
SCENARIO_DIR = os.path.join(ROOT, 'scenarios')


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


class Scenario(ProcessArgs):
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

    def field_mode(self):
        return bool(self.values['goal'] or self.values['goal_ws'])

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
    """(key, scale, unit) of the keys the firmware converts to Q15.16 (firmware/hal/hal_config.c
    hal_build_config): the value times scale is what is quantised (H0 goes in um/N)."""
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
