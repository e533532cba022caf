"""tools/contact-compare: the contact figures of field scenarios with and without the momentum
observer and the collision reflex (docs/contact_sensing.md), one lockstep tools/run per case and
variant, a table on stdout and compare.json. With --seeds each case and variant runs once per
noise seed (the sim's sensor and torque noise: in lockstep it changes the contact history as the
real-time clock does), and a second table sums each case and variant over the seeds.

Each case (a scenario and its overrides) runs in four variants: contact_sensing = observer or
ideal, reflex = on or off. Per run the table gives the verdict, the time to the goal, the
contact encounters of summary.json (tools/hctools/encounters.py): their number, the largest peak
force, the first encounter's peak (the impact from free motion, which the reflex alone
decides), the separations (in all and the most in one encounter), the largest detection
latency, and the false contacts. Runs go two at a time (--jobs); each run's folder is OUT/<case>-<variant>/.
"""
import argparse
import concurrent.futures as cf
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PY = os.path.join(ROOT, '.venv', 'bin', 'python')

# label -> (scenario, overrides): the two hidden-obstacle scenarios and two placements of the
# hidden box that no scenario file has (held out: the controller's parameters were not tuned on
# them): the issue's (0.58, 0.02)-(0.76, 0.22) and one lower and nearer the base.
CASES = {
    'unmodelled': ('unmodelled', []),
    'chair': ('chair', []),
    'unmodelled_box_moved': ('unmodelled', ['hidden_obstacles=0.58,0.02,0.76,0.22']),
    'unmodelled_box_low': ('unmodelled', ['hidden_obstacles=0.45,-0.05,0.60,0.10']),
}
VARIANTS = [('observer', 'on'), ('observer', 'off'), ('ideal', 'on'), ('ideal', 'off')]


def run_one(label, scenario, overrides, sensing, reflex, out, extra, seed=None):
    d = os.path.join(out, f'{label}-{sensing}-reflex_{reflex}' + ('' if seed is None else f'-seed{seed}'))
    argv = [PY, os.path.join(ROOT, 'tools', 'run'), scenario, 'clock=lockstep',
            f'contact_sensing={sensing}', f'reflex={reflex}', *overrides, *extra,
            *([] if seed is None else [f'seed={seed}']), '--out', d, '--no-plot', '-q']
    t0 = time.monotonic()
    p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    try:
        with open(os.path.join(d, 'summary.json')) as fh:
            s = json.load(fh)
    except (OSError, ValueError):
        s = {}
    enc = s.get('contact_encounters') or []
    lat = [e['detection_latency_ms'] for e in enc if e.get('detection_latency_ms') is not None]
    return {'case': label, 'seed': seed, 'scenario': scenario, 'overrides': overrides, 'sensing': sensing,
            'reflex': reflex, 'rc': p.returncode, 'dir': d, 'wall_s': round(time.monotonic() - t0, 1),
            'verdict': s.get('verdict') or ('OK' if p.returncode == 0 else 'FAILED'),
            'mode_final': s.get('mode_final'), 'time_to_goal_s': s.get('time_to_goal_s'),
            'encounters': len(enc), 'peak_N': s.get('peak_contact_force_N'),
            'first_peak_N': enc[0]['peak_force_N'] if enc else None,
            'separations': sum(e['separations'] for e in enc),
            'separations_max': max([e['separations'] for e in enc] or [0]),
            'latency_max_ms': max(lat) if lat else None,
            'undetected': sum(1 for e in enc if e.get('detection_latency_ms') is None),
            'false_contacts': s.get('false_contacts'), 'learned': s.get('learned_cells')}


def _f(x, fmt):
    return '-' if x is None else format(x, fmt)


def table(rows):
    lines = ['| case | sensing | reflex | result | goal s | encounters | peak N | first impact N | '
             'separations (max per encounter) | latency max ms | undetected | false contacts |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        res = 'OK' if r['rc'] == 0 else f"FAILED ({r['mode_final']})"
        lines.append(f"| {r['case']} | {r['sensing']} | {r['reflex']} | {res} | "
                     f"{_f(r['time_to_goal_s'], '.2f')} | {r['encounters']} | {_f(r['peak_N'], '.1f')} | "
                     f"{_f(r.get('first_peak_N'), '.1f')} | "
                     f"{r['separations']} ({r['separations_max']}) | {_f(r['latency_max_ms'], '.0f')} | "
                     f"{r['undetected']} | {_f(r['false_contacts'], 'd')} |")
    return '\n'.join(lines)


def seeds_table(rows):
    """Per case and variant over the seeds: how many reached the goal, the range of their times,
    the largest peak and first impact, the encounters' and separations' ranges."""
    groups = {}
    for r in rows:
        groups.setdefault((r['case'], r['sensing'], r['reflex']), []).append(r)
    rng = lambda v, f: '-' if not v else (format(min(v), f) if min(v) == max(v)
                                          else format(min(v), f) + '-' + format(max(v), f))
    top = lambda v: max([x for x in v if x is not None] or [None])
    lines = ['| case | sensing | reflex | reached the goal | goal s | peak N (max) | first impact N '
             '(max) | encounters | separations |', '|---|---|---|---|---|---|---|---|---|']
    for (case, sensing, reflex), g in groups.items():
        ok = [r for r in g if r['rc'] == 0]
        lines.append(f"| {case} | {sensing} | {reflex} | {len(ok)}/{len(g)} | "
                     f"{rng([r['time_to_goal_s'] for r in ok if r['time_to_goal_s'] is not None], '.2f')} | "
                     f"{_f(top([r['peak_N'] for r in g]), '.1f')} | "
                     f"{_f(top([r['first_peak_N'] for r in g]), '.1f')} | "
                     f"{rng([r['encounters'] for r in g], 'd')} | {rng([r['separations'] for r in g], 'd')} |")
    return '\n'.join(lines)


def parse_seeds(text):
    """'1:4' -> [1, 2, 3, 4]; '1,5,9' -> [1, 5, 9]; None on anything else."""
    try:
        if ':' in text:
            a, b = (int(x) for x in text.split(':'))
            return list(range(a, b + 1)) if 0 <= a <= b and b - a < 1000 else None
        v = [int(x) for x in text.split(',')]
        return v if v and all(x >= 0 for x in v) else None
    except ValueError:
        return None


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/contact-compare', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog='cases: ' + ', '.join(f"{k} ({' '.join([v[0]] + v[1])})"
                                                              for k, v in CASES.items()))
    ap.add_argument('cases', nargs='*', help='cases to run (default: all); key=value arguments '
                    'are overrides for every run')
    ap.add_argument('--out', default=None, help='output folder (default out/contact-compare-<time>/)')
    ap.add_argument('--jobs', type=int, default=2, help='runs at a time (default 2)')
    ap.add_argument('--variants', default=None, help="the variants to run, e.g. 'observer/on,ideal/off' "
                    "(default: all four)")
    ap.add_argument('--seeds', default=None, help="noise seeds, 'A:B' or 'A,B,...' (default: the "
                    "scenario's own seed, one run per case and variant)")
    a = ap.parse_args(argv)
    names = [c for c in a.cases if '=' not in c]
    extra = [c for c in a.cases if '=' in c]
    for n in names:
        if n not in CASES:
            print(f"contact-compare: unknown case '{n}'; allowed: {', '.join(CASES)}", file=sys.stderr)
            return 2
    if a.jobs < 1:
        print('contact-compare: --jobs must be at least 1', file=sys.stderr)
        return 2
    names = names or list(CASES)
    variants = VARIANTS
    if a.variants:
        variants = [tuple(v.split('/', 1)) for v in a.variants.split(',')]
        bad = [v for v in variants if v not in VARIANTS]
        if bad:
            print(f"contact-compare: --variants: {'/'.join(bad[0])} is not one of "
                  f"{', '.join('/'.join(v) for v in VARIANTS)}", file=sys.stderr)
            return 2
    seeds = [None]
    if a.seeds is not None:
        seeds = parse_seeds(a.seeds)
        if seeds is None:
            print(f"contact-compare: --seeds '{a.seeds}': expected A:B or A,B,... of integers >= 0",
                  file=sys.stderr)
            return 2
    out = a.out or os.path.join(ROOT, 'out', time.strftime('contact-compare-%Y%m%d-%H%M%S'))
    os.makedirs(out, exist_ok=True)
    jobs = [(n, *CASES[n], s, r, sd) for n in names for s, r in variants for sd in seeds]
    rows = []
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = [ex.submit(run_one, n, scn, ov, s, r, out, extra, sd) for n, scn, ov, s, r, sd in jobs]
        for k, f in enumerate(cf.as_completed(futs), 1):
            r = f.result()
            rows.append(r)
            print(f"contact-compare: {k}/{len(jobs)} {r['case']} {r['sensing']} reflex {r['reflex']}"
                  + ('' if r['seed'] is None else f" seed {r['seed']}") + ": "
                  f"{'OK' if r['rc'] == 0 else 'FAILED'}, peak {_f(r['peak_N'], '.1f')} N "
                  f"({r['wall_s']} s)", file=sys.stderr, flush=True)
    order = {(n, s, r, sd): i for i, (n, _, _, s, r, sd) in enumerate(jobs)}
    rows.sort(key=lambda r: order[(r['case'], r['sensing'], r['reflex'], r['seed'])])
    with open(os.path.join(out, 'compare.json'), 'w') as fh:
        json.dump(rows, fh, indent=1)
    print(table(rows) if seeds == [None] else seeds_table(rows))
    print(f'compare.json: {os.path.join(out, "compare.json")}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
