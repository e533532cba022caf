"""tools/sweep: scenario points as lockstep runs on a 2-worker Dask LocalCluster, and through
a separately started `dask scheduler` and `dask worker` (--scheduler), to the same results.

A 4-point 1-D sweep of free_space (torque_noise over 0..0.3 N m, 0.5 s each), a 2 x 2 grid
where half the points fail at run time (max_energy = 1e-9 J trips the sim's blow-up
detection in the first milliseconds, a value the validator accepts), and bad input that
starts nothing. Each sweep process carries a unique environment variable, inherited by the
cluster's processes and every run: once the sweep has exited, no process may still have it.
"""
import json
import os
import shutil
import subprocess
import time
import unittest
import uuid

import itutil
from hctools import sweep as sw

SWEEP = os.path.join(itutil.ROOT, 'tools', 'sweep')
TAG_VAR = 'HC_SWEEP_TEST_TAG'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


class Sweep:
    def __init__(self, rc, stdout, stderr, outdir, wall, tag):
        self.rc, self.stdout, self.stderr, self.outdir = rc, stdout, stderr, outdir
        self.wall, self.tag = wall, tag
        path = os.path.join(outdir, 'sweep.json')
        self.json = None
        if os.path.exists(path):
            with open(path) as fh:
                self.json = json.load(fh)

    def describe(self):
        return (f'rc={self.rc}\n--- stdout\n{self.stdout[-4000:]}\n--- stderr\n'
                f'{self.stderr[-4000:]}')


def run_sweep(name, *args, timeout=150):
    itutil.lo_route()
    outdir = os.path.join(itutil.IT_DIR, name)
    shutil.rmtree(outdir, ignore_errors=True)
    tag = uuid.uuid4().hex
    env = dict(os.environ, **{TAG_VAR: tag})
    t0 = time.monotonic()
    p = subprocess.run([itutil.PY, SWEEP, *args, '--out', outdir], cwd=itutil.ROOT, env=env,
                       capture_output=True, text=True, timeout=timeout)
    return Sweep(p.returncode, p.stdout, p.stderr, outdir, time.monotonic() - t0, tag)


def processes_with(tag, wait=5.0):
    """PIDs of processes whose environment holds TAG_VAR=tag (polls up to `wait` s for
    them to be gone)."""
    needle = f'{TAG_VAR}={tag}'.encode()
    end = time.monotonic() + wait
    while True:
        found = []
        for pid in os.listdir('/proc'):
            if not pid.isdigit():
                continue
            try:
                with open(f'/proc/{pid}/environ', 'rb') as fh:
                    if needle in fh.read().split(b'\0'):
                        found.append(int(pid))
            except OSError:
                pass
        if not found or time.monotonic() > end:
            return found
        time.sleep(0.2)


def cmdline(pid):
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as fh:
            return fh.read().replace(b'\0', b' ').decode(errors='replace')
    except OSError:
        return '?'


class CleanExit:
    """Mixin: the cluster is gone and stderr carries only the sweep's own lines."""

    def test_no_process_of_the_sweep_is_left(self):
        left = processes_with(self.r.tag)
        self.assertEqual(left, [], 'left running: ' + '; '.join(f'{p}: {cmdline(p)}'
                                                                for p in left))

    def test_stderr_has_only_the_sweeps_own_lines(self):
        # no Dask log lines, warnings or tracebacks at start-up or shutdown
        lines = [x for x in self.r.stderr.splitlines() if x.strip()]
        self.assertEqual([x for x in lines if not x.startswith('sweep: ')], [],
                         self.r.describe())


class OneKeySweep(CleanExit, unittest.TestCase):
    """torque_noise = 0, 0.1, 0.2, 0.3 N m on free_space, 0.5 s each, 2 workers."""

    @classmethod
    def setUpClass(cls):
        cls.r = run_sweep('sweep-1d', 'free_space', 'torque_noise=0:0.3:4', 'duration=0.5',
                          'expect=NO_SAFE_STOP',
                          '--workers', '2')
        print(f'\n    4-point sweep on 2 workers: {cls.r.wall:.1f} s wall', end=' ', flush=True)

    def setUp(self):
        self.assertEqual(self.r.rc, 0, self.r.describe())
        self.j = self.r.json

    def test_four_points_each_ok_with_a_summary(self):
        pts = self.j['points']
        self.assertEqual([p['index'] for p in pts], [0, 1, 2, 3])
        for p in pts:
            self.assertTrue(p['ok'], p)
            self.assertIsNone(p['failure'])
            self.assertEqual(p['exit_code'], 0)
            s = p['summary']
            self.assertIsNotNone(s)
            self.assertTrue(s['ok'], s['failures'])
            self.assertEqual(s['clock'], 'lockstep')
            self.assertAlmostEqual(s['sim_seconds'], 0.5, places=3)
            self.assertTrue(s['messages_match'])

    def test_values_are_the_linspace_and_reach_each_run(self):
        want = [0.0, 0.1, 0.2, 0.3]
        self.assertEqual([v['key'] for v in self.j['varied']], ['torque_noise'])
        self.assertEqual(self.j['varied'][0]['spacing'], 'linear')
        for got, w in zip(self.j['varied'][0]['values'], want):
            self.assertAlmostEqual(got, w, places=12)
        for p, w in zip(self.j['points'], want):
            self.assertAlmostEqual(p['values']['torque_noise'], w, places=12)
            self.assertAlmostEqual(float(p['summary']['scenario_values']['torque_noise']), w,
                                   places=12)
            self.assertEqual(p['summary']['scenario_values']['duration'], '0.5')
        self.assertEqual(self.j['fixed'], {'duration': '0.5', 'expect': 'NO_SAFE_STOP'})

    def test_each_point_in_its_own_folder_on_its_own_bus(self):
        names = sorted(os.listdir(os.path.join(self.r.outdir, 'points')))
        self.assertEqual(names, ['0-torque_noise=0', '1-torque_noise=0.1',
                                 '2-torque_noise=0.2', '3-torque_noise=0.3'])
        for p in self.j['points']:
            self.assertTrue(os.path.isfile(os.path.join(p['out_dir'], 'summary.json')))
            self.assertTrue(os.path.isfile(os.path.join(p['out_dir'], 'run.lcmlog')))
        urls = [p['summary']['lcm_url'] for p in self.j['points']]
        self.assertEqual(len(set(urls)), 4, urls)

    def test_metric_is_the_max_tracking_error_and_grows_with_the_noise(self):
        self.assertEqual(self.j['metric'], 'max_tracking_err_rad')
        m = [p['metric'] for p in self.j['points']]
        for p in self.j['points']:
            self.assertEqual(p['metric'], max(p['summary']['max_tracking_err_rad']))
        self.assertLess(m[0], m[-1])

    def test_sweep_json_has_the_run_record(self):
        j = self.j
        self.assertEqual(j['scenario'], 'free_space')
        self.assertEqual(j['workers'], 2)
        self.assertGreater(j['wall_seconds'], 0)
        for k in ('started', 'finished'):
            self.assertRegex(j[k], r'^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d')

    def test_stability_map_is_a_png(self):
        path = os.path.join(self.r.outdir, 'stability_map.png')
        with open(path, 'rb') as fh:
            self.assertEqual(fh.read(8), PNG_MAGIC)
        self.assertGreater(os.path.getsize(path), 10000)

    def test_a_line_per_point_then_the_table_and_the_paths(self):
        out = self.r.stdout
        for i in range(4):
            self.assertRegex(out, rf'\[\d/4\] point {i}  torque_noise=\S+  ok  '
                                  r'max_tracking_err_rad ')
        self.assertIn('4 points, 4 ok, 0 failed, 2 worker(s)', out)
        self.assertIn(os.path.join(self.r.outdir, 'sweep.json'), out)
        self.assertIn(os.path.join(self.r.outdir, 'stability_map.png'), out)


class GridWithFailingPoints(CleanExit, unittest.TestCase):
    """max_energy x torque_noise, 2 x 2; the max_energy = 1e-9 J points end in BLOWUP."""

    @classmethod
    def setUpClass(cls):
        cls.r = run_sweep('sweep-2d-fail', 'free_space', 'max_energy=1e-9:1000:2',
                          'torque_noise=0,0.3', 'duration=0.5', 'expect=NO_SAFE_STOP',
                          '--workers', '2')

    def setUp(self):
        self.assertIsNotNone(self.r.json, self.r.describe())
        self.j = self.r.json

    def test_exit_1_after_writing_everything(self):
        self.assertEqual(self.r.rc, 1, self.r.describe())
        with open(os.path.join(self.r.outdir, 'stability_map.png'), 'rb') as fh:
            self.assertEqual(fh.read(8), PNG_MAGIC)
        self.assertEqual(len(self.j['points']), 4)

    def test_failed_points_carry_the_reason_and_the_others_finish(self):
        for p in self.j['points']:
            v = p['values']
            if v['max_energy'] == 1e-9:
                self.assertFalse(p['ok'])
                self.assertEqual(p['exit_code'], 1)
                self.assertIn('BLOWUP', p['failure'])
                self.assertEqual(p['stability'], 'failed')
                self.assertIn(f"point {p['index']} (max_energy=1e-09 ", self.r.stdout)
            else:
                self.assertTrue(p['ok'], p['failure'])
                self.assertEqual(p['summary']['sim_status'], 'DONE')
        self.assertIn('4 points, 2 ok, 2 failed', self.r.stdout)

    def test_grid_order_first_key_outer(self):
        got = [(p['values']['max_energy'], p['values']['torque_noise'])
               for p in self.j['points']]
        self.assertEqual(got, [(1e-9, 0), (1e-9, 0.3), (1000, 0), (1000, 0.3)])
        self.assertEqual(self.j['varied'][1]['spacing'], 'list')


class Interrupted(CleanExit, unittest.TestCase):
    """SIGTERM (as Ctrl-C) while points run: the running ones are stopped through their
    tools/run, the rest cancelled, everything written, exit 1, nothing left running."""

    @classmethod
    def setUpClass(cls):
        itutil.lo_route()
        outdir = os.path.join(itutil.IT_DIR, 'sweep-interrupted')
        shutil.rmtree(outdir, ignore_errors=True)
        tag = uuid.uuid4().hex
        env = dict(os.environ, **{TAG_VAR: tag})
        t0 = time.monotonic()
        p = subprocess.Popen([itutil.PY, SWEEP, 'free_space', 'torque_noise=0:0.3:6',
                              'duration=20', '--workers', '2', '--out', outdir],
                             cwd=itutil.ROOT, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        pts = os.path.join(outdir, 'points')
        # wait until a point's sim runs (tools/run has started its processes), then stop
        end = time.monotonic() + 60
        while time.monotonic() < end and p.poll() is None:
            if os.path.isdir(pts) and any(os.path.exists(os.path.join(pts, d, 'sim.log'))
                                          for d in os.listdir(pts)):
                break
            time.sleep(0.1)
        time.sleep(0.3)
        p.terminate()
        out, err = p.communicate(timeout=90)
        cls.r = Sweep(p.returncode, out, err, outdir, time.monotonic() - t0, tag)

    def test_everything_written_exit_1(self):
        self.assertEqual(self.r.rc, 1, self.r.describe())
        j = self.r.json
        self.assertTrue(j['interrupted'])
        self.assertEqual(len(j['points']), 6)
        stopped = [p for p in j['points'] if (p['failure'] or '').startswith('stopped by')]
        self.assertGreaterEqual(len(stopped), 1, [p['failure'] for p in j['points']])
        for p in stopped:   # tools/run stopped its run in order and said why
            self.assertIn('interrupted', p['summary']['failures'])
            self.assertLess(p['summary']['sim_seconds'] or 0, 20)   # None: before the sim
        self.assertTrue(any(p['failure'] == 'not run (the sweep was interrupted)'
                            for p in j['points']))
        self.assertTrue(os.path.exists(os.path.join(self.r.outdir, 'stability_map.png')))


class BadInputStartsNothing(unittest.TestCase):
    def run_bad(self, *args):
        r = run_sweep('sweep-bad', 'free_space', *args, '--workers', '2', timeout=60)
        self.assertEqual(r.rc, 2, r.describe())
        self.assertFalse(os.path.exists(r.outdir), 'an output folder was created')
        self.assertIn('sweep: nothing started', r.stderr)
        self.assertEqual(processes_with(r.tag, wait=0), [])
        return r

    def test_unknown_key_exits_2_with_did_you_mean(self):
        r = self.run_bad('torqe_noise=0:0.3:4', 'duration=0.5')
        self.assertIn("unknown key 'torqe_noise' (did you mean 'torque_noise'?)", r.stderr)
        r = self.run_bad('torque_noise=0:0.3:4', 'duratoin=0.5')
        self.assertIn("did you mean 'duration'", r.stderr)

    def test_bad_range_exits_2_naming_the_argument(self):
        for arg, frag in (('torque_noise=0:0.3', "expected a:b:n or a:b:n:log"),
                          ('torque_noise=0:0.3:1', 'must be a whole number >= 2'),
                          ('torque_noise=0:0.3:x', 'must be a whole number >= 2'),
                          ('torque_noise=0:abc:4', "range end 'abc' is not a number"),
                          ('torque_noise=0:0.3:4:log', 'needs a and b > 0'),
                          ('kp=100:800:4', "range start '100' is not two numbers"),
                          ('waypoints=0:1:2', "key 'waypoints' cannot be varied"),
                          ('seed=1:3:5', 'round to repeated integers')):
            with self.subTest(arg=arg):
                r = self.run_bad(arg)
                self.assertIn(f"argument '{arg}'", r.stderr)
                self.assertIn(frag, r.stderr)

    def test_value_outside_the_key_range_gets_the_scenarios_message(self):
        r = self.run_bad('torque_noise=0:200:3')
        self.assertIn("command line: key 'torque_noise': value '200' is not allowed; "
                      "expected a number in [0, 100] (N m)", r.stderr)
        self.assertIn('last point', r.stderr)

    def test_three_varied_keys_or_none_exit_2(self):
        r = self.run_bad('torque_noise=0:1:2', 'seed=1:2:2', 'wrench_noise=0:1:2')
        self.assertIn('at most 2', r.stderr)
        r = self.run_bad('kp=400,200')      # a pair is a fixed value, not a list
        self.assertIn('nothing to sweep', r.stderr)

    def test_realtime_clock_is_refused(self):
        r = self.run_bad('torque_noise=0:1:2', 'clock=realtime')
        self.assertIn('clock=lockstep', r.stderr)


class ArgumentForms(unittest.TestCase):
    """How key=value arguments are read (in-process, nothing runs)."""

    def test_pairs_pass_through_lists_and_ranges_vary(self):
        varied, fixed, notes, errors = sw.classify(
            ['kp=400,200', 'torque_noise=0,0.1,0.3', 'kv=10,5:40,20:4'], False)
        self.assertEqual(errors, [])
        self.assertEqual(fixed, ['kp=400,200'])
        self.assertEqual([v.key for v in varied], ['torque_noise', 'kv'])
        self.assertEqual(varied[0].values, [0.0, 0.1, 0.3])
        self.assertEqual(varied[1].values, [[10, 5], [20, 10], [30, 15], [40, 20]])
        self.assertEqual(varied[1].texts, ['10,5', '20,10', '30,15', '40,20'])

    def test_pair_lists_and_geometric_ranges(self):
        varied, fixed, _, errors = sw.classify(['kp=400,200/800,400', 'h=1'], True)
        self.assertEqual(errors, [])
        self.assertEqual(varied[0].values, [[400, 200], [800, 400]])
        self.assertEqual(fixed, ['h=1'])          # unknown: left to the validator
        varied, _, _, errors = sw.classify(['max_energy=1:1000:4:log'], False)
        self.assertEqual(errors, [])
        self.assertEqual(varied[0].values, [1, 10, 100, 1000])
        varied, _, _, errors = sw.classify(['max_energy=1:1000:4'], True)   # --log
        self.assertEqual(varied[0].values, [1, 10, 100, 1000])

    def test_integer_keys_round(self):
        varied, _, notes, errors = sw.classify(['seed=1:10:4'], False)
        self.assertEqual(errors, [])
        self.assertEqual(varied[0].values, [1, 4, 7, 10])
        self.assertEqual(varied[0].texts, ['1', '4', '7', '10'])
        varied, _, notes, errors = sw.classify(['physics_hz=1000:2000:3'], False)
        self.assertEqual(varied[0].values, [1000, 1500, 2000])


class SweepThroughASchedulerEqualsLocal(unittest.TestCase):
    """tools/sweep --scheduler ADDRESS: a real `dask scheduler` and a `dask worker`, each a
    process of its own started here from the .venv (distributed as pinned in
    tools/requirements.txt), both on 127.0.0.1 only, no dashboard. The same 3-point sweep
    (torque_noise over 0..0.3 N m, free_space, 0.5 s) runs through them and on a local
    1-worker cluster; lockstep runs are deterministic (the noise is seeded), so every point
    must give the same result: values, verdict, metric, every summary field that does not
    depend on the wall clock or the run's place, the logged ARM_STATE / ARM_COMMAND payloads
    byte for byte. The scheduler and the worker are stopped (SIGTERM to their process
    groups, SIGKILL after 20 s) and must be gone, with every process they started."""
    ARGS = ('free_space', 'torque_noise=0:0.3:3', 'duration=0.5', 'expect=NO_SAFE_STOP')
    # summary keys that follow the wall clock or where the run happened (test_two_hosts.py)
    WALL_KEYS = {'lcm_url', 'log_file', 'wall_seconds', 'realtime_factor', 'ticks',
                 'max_tick_us', 'messages_published', 'messages_logged', 'sim', 'signals_sent',
                 'out_dir', 'started', 'finished'}
    DASK = os.path.join(itutil.ROOT, '.venv', 'bin', 'dask')

    @classmethod
    def setUpClass(cls):
        import tempfile
        cls.tmp = tempfile.mkdtemp(prefix='hc-sweep-sched-')
        cls.tag = uuid.uuid4().hex
        env = dict(os.environ, **{TAG_VAR: cls.tag})
        cls.procs = []
        cls.addClassCleanup(shutil.rmtree, cls.tmp, ignore_errors=True)
        cls.addClassCleanup(cls._stop_cluster)
        sched_file = os.path.join(cls.tmp, 'scheduler.json')

        def start(name, *argv):
            log = open(os.path.join(cls.tmp, f'{name}.log'), 'w')
            p = subprocess.Popen([cls.DASK, *argv], cwd=cls.tmp, env=env, stdout=log,
                                 stderr=subprocess.STDOUT, start_new_session=True)
            cls.procs.append((name, p, log))
            return p
        sched = start('scheduler', 'scheduler', '--host', '127.0.0.1', '--port', '0',
                      '--no-dashboard', '--dashboard-address', '127.0.0.1:0', '--no-show',
                      '--scheduler-file', sched_file)
        cls.address = wait_for_address(sched, sched_file)
        start('worker', 'worker', cls.address, '--host', '127.0.0.1', '--nworkers', '1',
              '--nthreads', '1', '--no-dashboard', '--dashboard-address', '127.0.0.1:0',
              '--name', 'hc-test-worker')
        cls.remote = run_sweep('sweep-scheduler', *cls.ARGS, '--scheduler', cls.address,
                               timeout=300)
        cls.listen = {name: listening(p.pid) for name, p, _ in cls.procs}
        with open(os.path.join(cls.tmp, 'worker.log')) as fh:
            cls.worker_log = fh.read()
        cls.local = run_sweep('sweep-scheduler-local', *cls.ARGS, '--workers', '1',
                              timeout=300)

    @classmethod
    def _stop_cluster(cls):
        import signal
        for name, p, log in reversed(cls.procs):        # the worker first, then the scheduler
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
                try:
                    p.wait(20)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait()
            log.close()

    def test_the_sweep_used_the_scheduler_and_its_worker(self):
        self.assertEqual(self.remote.rc, 0, self.remote.describe())
        j = self.remote.json
        self.assertEqual(j['scheduler'], self.address)
        self.assertEqual(j['workers'], 1)
        self.assertEqual(self.local.json['scheduler'], 'LocalCluster')
        self.assertIn('hc-test-worker', self.worker_log)
        # the scheduler and the worker (with its nanny) listen, on 127.0.0.1 only
        for name in ('scheduler', 'worker'):
            self.assertTrue(self.listen[name], f'{name}: no listening socket found')
            for addr in self.listen[name]:
                self.assertTrue(addr.startswith('127.0.0.1:'), f'{name} listens on {addr}')

    def test_every_point_equals_the_local_sweep(self):
        self.assertEqual(self.remote.rc, 0, self.remote.describe())
        self.assertEqual(self.local.rc, 0, self.local.describe())
        a, b = self.remote.json['points'], self.local.json['points']
        self.assertEqual(len(a), 3)
        self.assertEqual(len(a), len(b))
        for pa, pb in zip(a, b):
            for k in ('index', 'values', 'ok', 'failure', 'exit_code', 'metric'):
                self.assertEqual(pa.get(k), pb.get(k), f'point {pa["index"]}: {k}')
            sa, sb = pa['summary'], pb['summary']
            keys = (set(sa) | set(sb)) - self.WALL_KEYS
            self.assertGreater(len(keys), 30)
            for k in sorted(keys):
                self.assertEqual(sa.get(k), sb.get(k), f'point {pa["index"]}: summary {k}')
            for ch in ('ARM_STATE', 'ARM_COMMAND'):
                la, lb = payloads(pa['out_dir'], ch), payloads(pb['out_dir'], ch)
                self.assertEqual(len(la), 500, ch)
                self.assertTrue(la == lb, f'point {pa["index"]}: {ch} payloads differ')
        m = [p['metric'] for p in a]
        self.assertLess(m[0], m[-1])        # the points differ: the comparison is not vacuous

    def test_no_process_of_the_cluster_is_left_after_it_is_stopped(self):
        self._stop_cluster()
        left = processes_with(self.tag, wait=30)
        self.assertEqual(left, [], 'left running: ' + '; '.join(f'{p}: {cmdline(p)}'
                                                                for p in left))


def wait_for_address(proc, path):
    """The scheduler's address from its --scheduler-file, once it has written it (polled as
    long as the scheduler runs; a generous 120 s bound against a hang)."""
    end = time.monotonic() + 120
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise AssertionError(f'dask scheduler exited {proc.returncode}')
        try:
            with open(path) as fh:
                return json.load(fh)['address']
        except (OSError, ValueError, KeyError):
            time.sleep(0.1)
    raise AssertionError('dask scheduler wrote no address in 120 s')


def listening(pid):
    """'ip:port' of the TCP sockets in LISTEN state owned by pid or its descendants."""
    pids = {pid}
    for _ in range(3):
        for p in os.listdir('/proc'):
            if p.isdigit():
                try:
                    with open(f'/proc/{p}/stat') as fh:
                        if int(fh.read().rsplit(')', 1)[1].split()[1]) in pids:
                            pids.add(int(p))
                except (OSError, ValueError, IndexError):
                    pass
    inodes = set()
    for p in pids:
        try:
            for fd in os.listdir(f'/proc/{p}/fd'):
                try:
                    t = os.readlink(f'/proc/{p}/fd/{fd}')
                except OSError:
                    continue
                if t.startswith('socket:['):
                    inodes.add(t[8:-1])
        except OSError:
            pass
    out = []
    for table in ('/proc/net/tcp', '/proc/net/tcp6'):
        with open(table) as fh:
            for ln in list(fh)[1:]:
                f = ln.split()
                if f[3] == '0A' and f[9] in inodes:           # 0A: LISTEN
                    ip, port = f[1].split(':')
                    if len(ip) == 8:
                        ip = socket_ip4(ip)
                    out.append(f'{ip}:{int(port, 16)}')
    return out


def socket_ip4(hexip):
    return '.'.join(str(int(hexip[i:i + 2], 16)) for i in (6, 4, 2, 0))


def payloads(outdir, channel):
    import lcm
    log = lcm.EventLog(os.path.join(outdir, 'run.lcmlog'), 'r')
    out = [bytes(ev.data) for ev in log if ev.channel == channel]
    log.close()
    return out


if __name__ == '__main__':
    unittest.main()
