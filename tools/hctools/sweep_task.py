"""The task tools/sweep runs on a Dask worker: one point = one `tools/run` subprocess.

Standard library only, and shipped to the workers by value (cloudpickle), so a worker needs
nothing of this repository on its sys.path: it needs the repository itself (same path, built
binaries, .venv) because the point is a `tools/run` command line.

run_point(spec) never raises for a failed run: it returns a record
    {ok, failure, exit_code, summary, out_dir, wall_seconds, stderr_tail, host}
where failure is None for a run that went through, else the reason (tools/run's exit code
and the failures its summary.json lists, the last stderr lines, or a missing summary).
"""
import json
import os
import signal
import socket
import subprocess
import time

# the process id of a point's tools/run while it runs (interrupt_points reads it)
PID_FILE = 'run.pid'


def _tail(path, n):
    try:
        with open(path, 'rb') as fh:
            lines = fh.read().decode(errors='replace').splitlines()
    except OSError:
        return []
    return [x for x in lines if x.strip()][-n:]


def _child_setup():
    parent = os.getpid()

    def fn():
        # SIGTERM when the worker thread that waits for us ends (a killed worker takes its
        # points with it; tools/run then stops sim and firmware in order on that SIGTERM).
        try:
            import ctypes
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)  # PDEATHSIG
        except (OSError, AttributeError):
            pass
        if os.getppid() != parent:     # the worker is already gone
            os._exit(1)
        # the sweep's workers ignore SIGINT (the terminal's Ctrl-C is the sweep's); tools/run
        # must not inherit that: it gets SIGINT from interrupt_points
        signal.signal(signal.SIGINT, signal.SIG_DFL)
    return fn


def _kill_group(proc):
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            return
        try:
            proc.wait(10 if sig == signal.SIGTERM else 5)
            return
        except subprocess.TimeoutExpired:
            continue


def run_point(spec):
    """spec: {index, argv, cwd, out_dir, timeout}; returns the record described above."""
    out_dir = spec['out_dir']
    rec = {'ok': False, 'failure': None, 'exit_code': None, 'summary': None,
           'out_dir': out_dir, 'wall_seconds': None, 'stderr_tail': [],
           'host': socket.gethostname()}
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as e:
        rec['failure'] = f'cannot create {out_dir}: {e}'
        return rec
    # Not *.log: tools/run clears the *.log files of its folder before it starts.
    out_path, err_path = os.path.join(out_dir, 'run.out'), os.path.join(out_dir, 'run.err')
    t0 = time.monotonic()
    try:
        with open(out_path, 'wb') as out, open(err_path, 'wb') as err:
            proc = subprocess.Popen(spec['argv'], cwd=spec['cwd'], stdin=subprocess.DEVNULL,
                                    stdout=out, stderr=err, start_new_session=True,
                                    preexec_fn=_child_setup())
            pid_path = os.path.join(out_dir, PID_FILE)
            try:
                with open(pid_path, 'w') as fh:
                    fh.write(f'{proc.pid}\n')
                rc = proc.wait(spec['timeout'])
            except subprocess.TimeoutExpired:
                _kill_group(proc)
                rec['failure'] = (f"tools/run still running after {spec['timeout']:.0f} s "
                                  f"of wall time: stopped")
                rc = proc.returncode
            except BaseException:
                _kill_group(proc)
                raise
            finally:
                try:
                    os.remove(pid_path)
                except OSError:
                    pass
    except OSError as e:
        rec['failure'] = f'cannot start tools/run: {e}'
        return rec
    rec['wall_seconds'] = time.monotonic() - t0
    rec['exit_code'] = rc
    summary_path = os.path.join(out_dir, 'summary.json')
    try:
        with open(summary_path) as fh:
            rec['summary'] = json.load(fh)
    except FileNotFoundError:
        pass
    except (OSError, ValueError) as e:
        rec['failure'] = rec['failure'] or f'cannot read {summary_path}: {e}'
    if rec['failure'] is None:
        if rc == 0 and rec['summary'] is not None and rec['summary'].get('ok'):
            rec['ok'] = True
            return rec
        if rec['summary'] is None:
            rec['failure'] = f'tools/run exit code {rc}, no summary.json'
        else:
            why = '; '.join(rec['summary'].get('failures') or []) or 'summary says not ok'
            rec['failure'] = f'tools/run exit code {rc}: {why}'
    # tools/run's stderr (a traceback, an error) without its scenario warnings, else the end
    # of its stdout (the FAILED lines and the last lines of the failing process's log)
    err = [x for x in _tail(err_path, 40) if not x.startswith('run: warning:')]
    rec['stderr_tail'] = err[-8:] or _tail(out_path, 8)
    return rec


def interrupt_points(dirs):
    """Runs on each worker (Client.run) when the sweep is interrupted: SIGINT to the
    tools/run of every point in `dirs` that this worker runs (it then stops its run in
    order and writes its summary.json, failed: interrupted). Returns the pids signalled."""
    hit = []
    for d in dirs:
        try:
            with open(os.path.join(d, PID_FILE)) as fh:
                pid = int(fh.read().strip())
            # only this worker's own children: every worker on the machine gets the call,
            # and a second SIGINT would make tools/run kill its processes at once
            with open(f'/proc/{pid}/stat') as fh:
                ppid = int(fh.read().rsplit(')', 1)[1].split()[1])
            if ppid != os.getpid():
                continue
            os.killpg(pid, signal.SIGINT)
            hit.append(pid)
        except (OSError, ValueError):
            continue
    return hit
