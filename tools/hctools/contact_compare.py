"""tools/contact-compare: the contact figures of field scenarios with and without the momentum
observer and the collision reflex (docs/contact_sensing.md), one lockstep tools/run per case and
variant, a table on stdout and compare.json.

Each case (a scenario and its overrides) runs in four variants: contact_sensing = observer or
ideal, reflex = on or off. Per run the table gives the verdict, the time to the goal, the
contact encounters of summary.json (tools/hctools/encounters.py): their number, the largest peak
force, the separations (in all and the most in one encounter), the largest detection latency,
and the false contacts. Runs go two at a time (--jobs); each run's folder is OUT/<case>-<variant>/.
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


def run_one(label, scenario, overrides, sensing, reflex, out, extra):
    d = os.path.join(out, f'{label}-{sensing}-reflex_{reflex}')
    argv = [PY, os.path.join(ROOT, 'tools', 'run'), scenario, 'clock=lockstep',
            f'contact_sensing={sensing}', f'reflex={reflex}', *overrides, *extra,
            '--out', d, '--no-plot', '-q']
    t0 = time.monotonic()
    p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    try:
        with open(os.path.join(d, 'summary.json')) as fh:
            s = json.load(fh)
    except (OSError, ValueError):
        s = {}
    enc = s.get('contact_encounters') or []
    lat = [e['detection_latency_ms'] for e in enc if e.get('detection_latency_ms') is not None]
    return {'case': label, 'scenario': scenario, 'overrides': overrides, 'sensing': sensing,
            'reflex': reflex, 'rc': p.returncode, 'dir': d, 'wall_s': round(time.monotonic() - t0, 1),
            'verdict': s.get('verdict') or ('OK' if p.returncode == 0 else 'FAILED'),
            'mode_final': s.get('mode_final'), 'time_to_goal_s': s.get('time_to_goal_s'),
            'encounters': len(enc), 'peak_N': s.get('peak_contact_force_N'),
            'separations': sum(e['separations'] for e in enc),
            'separations_max': max([e['separations'] for e in enc] or [0]),
            'latency_max_ms': max(lat) if lat else None,
            'undetected': sum(1 for e in enc if e.get('detection_latency_ms') is None),
            'false_contacts': s.get('false_contacts'), 'learned': s.get('learned_cells')}


def _f(x, fmt):
    return '-' if x is None else format(x, fmt)


def table(rows):
    lines = ['| case | sensing | reflex | result | goal s | encounters | peak N | separations '
             '(max per encounter) | latency max ms | undetected | false contacts |',
             '|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        res = 'OK' if r['rc'] == 0 else f"FAILED ({r['mode_final']})"
        lines.append(f"| {r['case']} | {r['sensing']} | {r['reflex']} | {res} | "
                     f"{_f(r['time_to_goal_s'], '.2f')} | {r['encounters']} | {_f(r['peak_N'], '.1f')} | "
                     f"{r['separations']} ({r['separations_max']}) | {_f(r['latency_max_ms'], '.0f')} | "
                     f"{r['undetected']} | {_f(r['false_contacts'], 'd')} |")
    return '\n'.join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/contact-compare', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog='cases: ' + ', '.join(f"{k} ({' '.join([v[0]] + v[1])})"
                                                              for k, v in CASES.items()))
    ap.add_argument('cases', nargs='*', help='cases to run (default: all); key=value arguments '
                    'are overrides for every run')
    ap.add_argument('--out', default=None, help='output folder (default out/contact-compare-<time>/)')
    ap.add_argument('--jobs', type=int, default=2, help='runs at a time (default 2)')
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
    out = a.out or os.path.join(ROOT, 'out', time.strftime('contact-compare-%Y%m%d-%H%M%S'))
    os.makedirs(out, exist_ok=True)
    jobs = [(n, *CASES[n], s, r) for n in names for s, r in VARIANTS]
    rows = []
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = [ex.submit(run_one, n, scn, ov, s, r, out, extra) for n, scn, ov, s, r in jobs]
        for k, f in enumerate(cf.as_completed(futs), 1):
            r = f.result()
            rows.append(r)
            print(f"contact-compare: {k}/{len(jobs)} {r['case']} {r['sensing']} reflex {r['reflex']}: "
                  f"{'OK' if r['rc'] == 0 else 'FAILED'}, peak {_f(r['peak_N'], '.1f')} N "
                  f"({r['wall_s']} s)", file=sys.stderr, flush=True)
    order = {(n, s, r): i for i, (n, _, _, s, r) in enumerate(jobs)}
    rows.sort(key=lambda r: order[(r['case'], r['sensing'], r['reflex'])])
    with open(os.path.join(out, 'compare.json'), 'w') as fh:
        json.dump(rows, fh, indent=1)
    print(table(rows))
    print(f'compare.json: {os.path.join(out, "compare.json")}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
