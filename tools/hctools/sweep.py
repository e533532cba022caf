"""tools/sweep: a scenario over a 1-D range or a 2-D grid of key values, on Dask distributed.

Every point is one lockstep `tools/run` (sweep_task.run_point, on a Dask worker); each run
picks its own free LCM port, so points in parallel never share a bus. Everything is
validated before anything starts (range syntax here; values by the scenario's own validator,
`tools/hctools/scenario.py --check`, for the first and the last point, and in-process for
every point). Writes DIR/sweep.json, DIR/stability_map.png and DIR/points/<index>-<key>=<value>/
(one tools/run output folder per point). `tools/sweep --help`; docs/scenarios.md "Sweeps".

Here: the cluster, the output folder, main and the run of the points. The points and their
validation: sweep_grid.py; the metric, stability and the table: sweep_table.py; the map:
sweep_map.py; one point on a worker: sweep_task.py.
"""
import argparse
import datetime
import json
import os
import re
import shutil
import signal
import sys
import time

from . import ROOT
from . import scenario as scn
from .sweep_grid import (NOTHING_TO_SWEEP, PY, SweepError, check, classify, grid, point_dirname,
                         point_overrides, validate)
from .sweep_table import (_fmt_metric, choose_metric, metric_label, metric_value, print_table,
                          stability, table_legend)  # noqa: F401  (table_legend: sweep.table_legend)

RUN = os.path.join(ROOT, 'tools', 'run')
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
# tools/run's own limit is wall_timeout (auto: 60 s + 5 x duration); the task stops a run
# that outlives it by this much (a hung tools/run must not hang the sweep).
TASK_TIMEOUT_MARGIN_S = 120.0


# --- the cluster --------------------------------------------------------------------------

def _start(args):
    """(client, cluster or None, workers). A LocalCluster on 127.0.0.1 only, or a Client of
    --scheduler."""
    import logging
    import warnings
    from distributed import Client, LocalCluster
    if args.scheduler:
        client = Client(args.scheduler, timeout='20s')
        try:
            client.wait_for_workers(1, timeout=60)
        except Exception:
            client.close()
            raise RuntimeError(f'the scheduler at {args.scheduler} has no worker after 60 s')
        nw = len(client.scheduler_info().get('workers', {}))
        return client, None, nw
    n = args.workers or os.cpu_count() or 1
    # silence_logs=CRITICAL: a worker's own log lines (heartbeat errors when an interrupt
    # closes the scheduler under a busy worker) are not the sweep's news; a point whose worker
    # dies still fails with the exception, and the sweep reports it per point.
    # The workers ignore SIGINT (a disposition they inherit): a Ctrl-C at the terminal reaches
    # the whole process group, and the sweep, not each worker, decides what stops (each
    # point's tools/run runs in a session of its own and gets SIGINT from the sweep).
    old_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
        # dashboard_address=None: no dashboard; the scheduler's plain HTTP endpoints
        # (/health, ...) on 127.0.0.1 at a free port (never the ":PORT" form: that binds
        # every interface). Workers and nannies listen on host=127.0.0.1.
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   host='127.0.0.1', dashboard_address=None,
                                   worker_dashboard_address=None,
                                   scheduler_kwargs={'dashboard_address': '127.0.0.1:0'},
                                   silence_logs=logging.CRITICAL)
    finally:
        signal.signal(signal.SIGINT, old_int)
    client = Client(cluster)
    return client, cluster, n


def _stop(client, cluster):
    """Closes the client; a LocalCluster is scaled to no worker first (each worker leaves
    while the scheduler still listens: closing both at once makes the workers log
    heartbeat errors), then closed."""
    import logging
    if cluster is not None:
        try:
            cluster.scale(0)
            end = time.monotonic() + 20
            while time.monotonic() < end and (cluster.workers or
                                              client.scheduler_info().get('workers')):
                time.sleep(0.05)
        except Exception:  # noqa: BLE001  (closing below in any case)
            pass
    # what is left now (a cancelled point's worker, an unreachable scheduler) is not news
    logging.getLogger('distributed').setLevel(logging.CRITICAL)
    try:
        client.close(timeout=10)
    except Exception:  # noqa: BLE001
        pass
    if cluster is not None:
        try:
            cluster.close(timeout=20)
        except Exception:  # noqa: BLE001
            pass


# --- output -------------------------------------------------------------------------------

def _outdir(name, given):
    if given:
        d = os.path.abspath(given)
    else:
        stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
        d = os.path.join(ROOT, 'out', f'sweep-{name}-{stamp}')
        n = 1
        while os.path.exists(d):
            n += 1
            d = os.path.join(ROOT, 'out', f'sweep-{name}-{stamp}-{n}')
    pts = os.path.join(d, 'points')
    if os.path.isdir(pts) and os.listdir(pts):
        if not os.path.exists(os.path.join(d, 'sweep.json')):
            raise SweepError(f"{pts} exists and is not from a sweep (no sweep.json beside it); "
                             f"choose another --out")
        shutil.rmtree(pts)          # an earlier sweep's points: replaced
    for f in ('sweep.json', 'stability_map.png'):
        if os.path.exists(os.path.join(d, f)):
            os.remove(os.path.join(d, f))
    os.makedirs(pts, exist_ok=True)
    return d


# --- main ---------------------------------------------------------------------------------

HELP_EPILOG = f"""\
varied keys (one or two; the other key=value arguments are fixed for every point):
  key=a:b:n        n values from a to b, evenly spaced (torque_noise=0:0.3:4 -> 0, 0.1, 0.2, 0.3)
  key=a:b:n:log    n values from a to b, geometric (a, b > 0); --log makes every range geometric
  key=v1,v2,...    a list, for keys that take one number (torque_noise=0,0.1,0.3)
  key=v1/v2/...    a list, any numeric key; for a pair key the only list form:
                   kp=400,200/800,400 (kp=400,200 alone is a fixed pair, as in tools/run)
  kp=a1,b1:a2,b2:n a range of pairs, each component spaced the same way
  Integer keys round range values to integers (an error if two points collide). Keys that
  cannot be varied: description, waypoints, clock (always lockstep), lcm_port (always 0:
  each run picks its own free LCM port, so points in parallel never share a bus).

every point:
  {os.path.relpath(PY, ROOT)} tools/run SCENARIO fixed... clock=lockstep varied... \\
      --out DIR/points/<index>-<key>=<value>[-<key>=<value>] --no-plot -q
  run as a subprocess by a Dask worker; its stdout/stderr go to run.out/run.err in that folder.
  A failed point (tools/run exit 1, a crash, no summary.json, a timeout) is reported with its
  reason and does not stop the sweep. Ctrl-C (or SIGTERM): points not started are cancelled,
  running ones get SIGINT (tools/run stops its run in order and writes its summary), then
  sweep.json and the map are written with what there is; exit 1.

validation, before anything starts:
  range syntax here; the values by the scenario's own validator (scenario.py --check, same
  messages as tools/run: file:line, "did you mean") for the first and last point, and
  in-process for every point. Bad input: exit 2, nothing started.

cluster:
  default: a Dask LocalCluster with --workers processes (default: os.cpu_count()), one thread
  each, everything listening on 127.0.0.1 only, no dashboard. --scheduler tcp://HOST:PORT
  uses an existing Dask cluster instead: every worker machine needs this repository at the
  same path ({ROOT}), built (make: build/bin/sim, build/bin/firmware) with its .venv, and
  writes the point folders on its own disk (use a shared filesystem to have them in one
  place; sweep.json and the map are written here from what the tasks return). The task
  is shipped by value, so workers need no PYTHONPATH, but the same dask/distributed
  versions (tools/requirements.txt). The sweep itself listens on no address then.

output (default out/sweep-<scenario>-<YYYYmmdd-HHMMSS>/):
  sweep.json         scenario, varied keys and values, fixed overrides, metric, points
                     [{{index, values, ok, failure, out_dir, summary, metric, ...}}], started,
                     finished, wall_seconds, workers
  stability_map.png  1-D: the metric over the varied key, markers by stability (contact_stable:
                     stable / oscillating; failed), the eq. (39) bound (summary h0_bound) as a
                     vertical line when the x key is h0 (named h0, or its values are the
                     summaries' h0); 2-D: the metric as a grid image over
                     the two keys (log colour scale when it spans a decade or more),
                     stability as marker shape, the bound line when the first key is h0
  points/            one tools/run output folder per point
  --metric FIELD     a summary.json field (a.b for nested ones; a per-joint list counts as its
                     max); default normal_force_pp_N when the summaries have it, else
                     max_tracking_err_rad

exit status: 0 every point ran OK, 1 a point failed (everything is still written), 2 bad input.
"""


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog='tools/sweep', formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Run a scenario over a range (1-D) or a grid (2-D) of key values, one '
                    'lockstep tools/run per point, in parallel on Dask distributed; writes '
                    'sweep.json and stability_map.png.',
        epilog=HELP_EPILOG)
    ap.add_argument('scenario', help='a name in scenarios/ or a path to a .scn file')
    ap.add_argument('args', nargs='*', metavar='key=a:b:n | key=value',
                    help='one or two varied keys, and fixed overrides')
    ap.add_argument('--out', metavar='DIR', help='output folder (default '
                    'out/sweep-<scenario>-<time>/)')
    ap.add_argument('--workers', type=int, metavar='N', help='LocalCluster worker processes '
                    '(default: the number of cores)')
    ap.add_argument('--scheduler', metavar='ADDRESS', help='connect to this Dask scheduler '
                    'instead of starting a LocalCluster (see below)')
    ap.add_argument('--log', action='store_true', help='geometric spacing for every a:b:n range')
    ap.add_argument('--metric', metavar='FIELD', help='summary field on the map and in the '
                    'table (default normal_force_pp_N if present, else max_tracking_err_rad)')
    a = ap.parse_intermixed_args(argv)

    def bad(msg):
        print('sweep: error: ' + str(msg).replace('\n', '\nsweep: error: '), file=sys.stderr)
        print('sweep: nothing started (tools/sweep --help; keys: docs/scenarios.md)',
              file=sys.stderr)
        return EXIT_BAD_INPUT

    if a.workers is not None and a.workers < 1:
        return bad(f'--workers {a.workers}: expected a whole number >= 1')
    if a.workers is not None and a.scheduler:
        return bad('--workers and --scheduler: the workers of an existing cluster are its own')
    if a.metric is not None and not re.fullmatch(r'[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*', a.metric):
        return bad(f"--metric '{a.metric}': expected a summary.json field name (a.b for a "
                   f"nested one)")
    try:
        name, path = scn.resolve(a.scenario)
    except scn.ScenarioError as e:
        return bad(e)
    varied, fixed, notes, errors = classify(a.args, a.log)
    if errors or not varied:
        # the fixed overrides alone through the scenario's validator, so that an unknown key
        # (also one given as a range) gets its "did you mean" along with the sweep's errors
        rc, err = check(a.scenario, [*fixed, 'clock=lockstep'])
        if rc != 0:
            errors.insert(0, err or f'scenario check exited {rc}')
        if not errors:
            errors.append(NOTHING_TO_SWEEP)
        return bad('\n'.join(errors))
    try:
        points = grid(varied)
        warnings, timeouts = validate(a.scenario, fixed, varied, points)
    except SweepError as e:
        return bad(e)
    for w in warnings:
        print(f'sweep: warning: {w} (every point)', file=sys.stderr)
    for n_ in notes:
        print(f'sweep: note: {n_}', file=sys.stderr)
    need = [p for p in (os.path.join(ROOT, 'build', 'bin', 'sim'),
                        os.path.join(ROOT, 'build', 'bin', 'firmware'))
            if not os.access(p, os.X_OK)] if not (os.environ.get('HC_SIM_BIN') or
                                                  os.environ.get('HC_FIRMWARE_BIN')) else []
    if need:
        return bad(f"missing {', '.join(os.path.relpath(p, ROOT) for p in need)}; build with "
                   f"`make`")
    try:
        outdir = _outdir(name, a.out)
    except (SweepError, OSError) as e:
        return bad(e)
    # tools/run gets the scenario as the user named it, made absolute if it is a file
    scen_arg = os.path.abspath(a.scenario) if os.path.isfile(a.scenario) else a.scenario
    npts = len(points)
    specs = []
    for (index, idx), tmo in zip(points, timeouts):
        d = os.path.join(outdir, 'points', point_dirname(index, npts, varied, idx))
        specs.append({'index': index, 'cwd': ROOT, 'out_dir': d,
                      'timeout': tmo + TASK_TIMEOUT_MARGIN_S,
                      'argv': [PY, RUN, scen_arg, *fixed, 'clock=lockstep', 'sweep=',
                               *point_overrides(varied, idx), '--out', d, '--no-plot', '-q']})
    records = {}
    started = datetime.datetime.now().astimezone()
    t0 = time.monotonic()
    shape = ' x '.join(str(len(v.values)) for v in varied)
    print(f"sweep: {name}: {npts} points ({shape}: {', '.join(v.key for v in varied)})"
          + (f"; fixed {' '.join(fixed)}" if fixed else '') + f'; out {outdir}', flush=True)
    client = cluster = None
    workers = None
    interrupted = False
    for sig in (signal.SIGTERM, signal.SIGHUP):     # stop like a Ctrl-C
        signal.signal(sig, _as_interrupt)
    try:
        try:
            client, cluster, workers = _start(a)
        except KeyboardInterrupt:
            print('sweep: interrupted while starting the cluster', file=sys.stderr)
            return EXIT_FAILED
        except Exception as e:  # noqa: BLE001  (any failure to get a cluster)
            if a.scheduler:
                return bad(f'cannot use the Dask scheduler at {a.scheduler}: '
                           f'{type(e).__name__}: {e}')
            print(f'sweep: error: cannot start the Dask cluster: {type(e).__name__}: {e}',
                  file=sys.stderr)
            return EXIT_FAILED
        where = a.scheduler or f'LocalCluster on 127.0.0.1, {workers} worker process(es)'
        print(f'sweep: {where}', flush=True)
        records, interrupted = _run_all(client, specs, varied, points, a.metric)
    finally:
        if client is not None:
            old_int = signal.signal(signal.SIGINT, signal.SIG_IGN)   # stopping takes seconds
            try:
                _stop(client, cluster)
            finally:
                signal.signal(signal.SIGINT, old_int)
    finished = datetime.datetime.now().astimezone()
    wall = time.monotonic() - t0
    pts = []
    for (index, idx), spec in zip(points, specs):
        r = records.get(index) or {'ok': False, 'failure': 'not run',
                                   'exit_code': None, 'summary': None, 'out_dir': spec['out_dir'],
                                   'wall_seconds': None, 'stderr_tail': [], 'host': None}
        pts.append({'index': index,
                    'values': {v.key: v.values[i] for v, i in zip(varied, idx)},
                    'ok': r['ok'], 'failure': r['failure'], 'out_dir': r['out_dir'],
                    'summary': r['summary'], 'exit_code': r['exit_code'],
                    'wall_seconds': r['wall_seconds'], 'stderr_tail': r['stderr_tail'],
                    'host': r['host']})
    metric = a.metric or choose_metric(pts)
    for p in pts:
        p['metric'] = metric_value(p['summary'], metric)
        p['stability'] = stability(p)
    if a.metric and all(p['metric'] is None for p in pts):
        print(f"sweep: warning: --metric '{a.metric}' is a number in none of the summaries",
              file=sys.stderr)
    sw = {'scenario': name, 'scenario_file': os.path.relpath(path, ROOT)
          if os.path.abspath(path).startswith(ROOT + os.sep) else os.path.abspath(path),
          'varied': [v.as_json() for v in varied],
          'fixed': dict(f.split('=', 1) for f in fixed if '=' in f),
          'metric': metric, 'metric_label': metric_label(metric, pts),
          'points': pts, 'started': started.isoformat(timespec='seconds'),
          'finished': finished.isoformat(timespec='seconds'), 'wall_seconds': wall,
          'workers': workers, 'scheduler': a.scheduler or 'LocalCluster',
          'interrupted': interrupted,
          'command': ['tools/sweep'] + (argv if argv is not None else sys.argv[1:])}
    sweep_json = os.path.join(outdir, 'sweep.json')
    png = os.path.join(outdir, 'stability_map.png')
    try:
        from . import sweep_map
        sweep_map.draw(png, sw)
        sw['map'] = png
    except Exception as e:  # noqa: BLE001  (the map is a convenience; the data stand)
        print(f'sweep: warning: drawing the map failed: {type(e).__name__}: {e}',
              file=sys.stderr)
        png = None
    with open(sweep_json, 'w') as fh:
        json.dump(sw, fh, indent=1)
        fh.write('\n')
    print_table(sw)
    print(f'sweep.json      {sweep_json}')
    if png:
        print(f'map             {png}')
    ok = all(p['ok'] for p in pts) and not interrupted
    return EXIT_OK if ok else EXIT_FAILED


_TASK = None


def task_module():
    """sweep_task loaded as a module that is not in sys.modules: pickle cannot refer to its
    functions by name, so Dask ships them by value (cloudpickle) and a worker (or a
    scheduler: it unpickles the task graph) needs nothing of this repository on its
    sys.path. (cloudpickle.register_pickle_by_value is not enough: Dask pickles the task
    graph around the function with the standard pickle first.)"""
    global _TASK
    if _TASK is None:
        import types
        from . import sweep_task
        mod = types.ModuleType('hc_sweep_task_by_value')
        mod.__file__ = sweep_task.__file__
        with open(sweep_task.__file__) as fh:
            exec(compile(fh.read(), sweep_task.__file__, 'exec'), mod.__dict__)
        _TASK = mod
    return _TASK


def _as_interrupt(signum, frame):
    raise KeyboardInterrupt


def _run_all(client, specs, varied, points, metric_arg):
    """Submits every point, reports each as it finishes. ({index: record}, interrupted)."""
    from distributed import as_completed
    from tqdm import tqdm
    sweep_task = task_module()
    futs = {}
    for spec in specs:
        f = client.submit(sweep_task.run_point, spec, key=f"sweep-point-{spec['index']}-"
                          f"{os.getpid()}-{time.time_ns()}", pure=False)
        futs[f] = spec
    records = {}
    npts = len(specs)
    bar = tqdm(total=npts, unit='point', file=sys.stderr, disable=None, leave=False,
               dynamic_ncols=True)
    by_index = dict(points)
    try:
        for f in as_completed(list(futs)):
            spec = futs[f]
            try:
                r = f.result()
            except Exception as e:  # noqa: BLE001  (worker died, task error: that point failed)
                r = {'ok': False, 'failure': f'Dask task failed: {type(e).__name__}: {e}',
                     'exit_code': None, 'summary': None, 'out_dir': spec['out_dir'],
                     'wall_seconds': None, 'stderr_tail': [], 'host': None}
            records[spec['index']] = r
            bar.update(1)
            vals = ' '.join(point_overrides(varied, by_index[spec['index']]))
            name = metric_arg or choose_metric([{'summary': r['summary']}])
            m = metric_value(r['summary'], name)
            t = f"{r['wall_seconds']:.1f} s" if r['wall_seconds'] is not None else '-'
            line = (f"[{len(records)}/{npts}] point {spec['index']}  {vals}  "
                    f"{'ok' if r['ok'] else 'FAILED'}  {name} {_fmt_metric(m)}  ({t})")
            if not r['ok']:
                line += f"\n    {r['failure']}"
                for x in r['stderr_tail'][-3:]:
                    line += f'\n    | {x}'
            bar.write(line, file=sys.stdout)
            sys.stdout.flush()
        return records, False
    except KeyboardInterrupt:
        pass
    finally:
        bar.close()
    _interrupt(client, futs, records)
    return records, True


def _interrupt(client, futs, records):
    """Ctrl-C (or SIGTERM): points not started are cancelled, running ones get SIGINT (their
    tools/run stops in order, writes summary.json), and they are waited for, up to 20 s (a
    second Ctrl-C stops waiting)."""
    sweep_task = task_module()
    left = [s for f, s in futs.items() if s['index'] not in records]
    print(f'sweep: interrupted: cancelling {len(left)} point(s) not finished; stopping the '
          f'running ones', file=sys.stderr, flush=True)
    try:
        client.cancel([f for f in futs if not f.done()])
        dirs = [s['out_dir'] for s in left]
        client.run(sweep_task.interrupt_points, dirs, wait=True)
        end = time.monotonic() + 20
        while time.monotonic() < end and any(
                os.path.exists(os.path.join(d, sweep_task.PID_FILE)) for d in dirs):
            time.sleep(0.1)
    except KeyboardInterrupt:
        print('sweep: second interrupt: not waiting for the running points', file=sys.stderr)
    except Exception as e:  # noqa: BLE001  (the cluster may be gone already)
        print(f'sweep: could not stop the running points: {type(e).__name__}: {e}',
              file=sys.stderr)
    for f, s in futs.items():
        if s['index'] in records:
            continue
        if f.status == 'finished':      # done before the interrupt, not yet reported
            try:
                records[s['index']] = f.result(timeout=5)
                continue
            except Exception:  # noqa: BLE001
                pass
        # what an interrupted tools/run wrote, if it is here to read
        path = os.path.join(s['out_dir'], 'summary.json')
        summary = None
        try:
            with open(path) as fh:
                summary = json.load(fh)
        except (OSError, ValueError):
            pass
        rec = {'ok': False, 'exit_code': None, 'summary': summary, 'out_dir': s['out_dir'],
               'wall_seconds': None, 'stderr_tail': [], 'host': None}
        if summary is None:
            started = os.path.exists(os.path.join(s['out_dir'], 'run.err'))
            rec['failure'] = ('interrupted while tools/run was starting' if started
                              else 'not run (the sweep was interrupted)')
        elif summary.get('ok'):         # it went through just before the SIGINT
            rec['ok'], rec['failure'] = True, None
        else:
            why = '; '.join(summary.get('failures') or [])
            rec['failure'] = 'stopped by the interrupt' + (f': {why}' if why else '')
        records[s['index']] = rec
