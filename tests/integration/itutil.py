"""Shared helpers of the integration tests: run tools/run as a user would, read its output.

Every run uses lockstep, its own free LCM port (tools/run picks one, lcm_port=0) and its
own output folder under build/it/.
"""
import json
import os
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
PY = os.path.join(ROOT, '.venv', 'bin', 'python')
RUN = os.path.join(ROOT, 'tools', 'run')
IT_DIR = os.path.join(ROOT, 'build', 'it')
sys.path.insert(0, os.path.join(ROOT, 'tools'))

from hctools import logread  # noqa: E402

# make integration-san sets HC_SANITIZED=1: sim and firmware are the ASan + UBSan builds, two to
# three times slower per tick. Tests on the real-time clock then loosen what depends on keeping
# up (the watchdog timeout), never what they check about memory, logs or results.
SANITIZED = os.environ.get('HC_SANITIZED') == '1'
# scenario overrides for real-time runs that expect no safe stop: 250 ms is what lockstep uses
RT_SLACK = ['state_timeout_ms=250'] if SANITIZED else []

_route_done = False


def lo_route():
    """tools/lo-route once per test process (keeps the multicast group on lo; warns if not root)."""
    global _route_done
    if not _route_done:
        subprocess.run([os.path.join(ROOT, 'tools', 'lo-route'), '--quiet'], check=False)
        _route_done = True


class Run:
    def __init__(self, rc, stdout, stderr, outdir, wall):
        self.rc, self.stdout, self.stderr, self.outdir, self.wall = rc, stdout, stderr, outdir, wall
        path = os.path.join(outdir, 'summary.json')
        self.summary = None
        if os.path.exists(path):
            with open(path) as fh:
                self.summary = json.load(fh)
        self._log = None

    def log(self):
        if self._log is None:
            self._log = logread.read_log(os.path.join(self.outdir, 'run.lcmlog'), keep_raw=True)
        return self._log

    def describe(self):
        return (f'rc={self.rc}\n--- stdout\n{self.stdout[-3000:]}\n--- stderr\n'
                f'{self.stderr[-3000:]}')


def run(name, scenario, *overrides, plot=False, timeout=150):
    """tools/run SCENARIO [clock=lockstep] OVERRIDES --out build/it/NAME -q [--no-plot]."""
    lo_route()
    outdir = os.path.join(IT_DIR, name)
    clock = [] if any(o.startswith('clock=') for o in overrides) else ['clock=lockstep']
    argv = [PY, RUN, scenario, *clock, *overrides, '--out', outdir, '-q']
    if not plot:
        argv.append('--no-plot')
    t0 = time.monotonic()
    p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    return Run(p.returncode, p.stdout, p.stderr, outdir, time.monotonic() - t0)


def assert_published_equals_logged(tc, r):
    """Every channel the processes report publishing was logged exactly that many times."""
    pub = r.summary['messages_published']
    logged = r.summary['messages_logged']
    tc.assertTrue({'ARM_STATE', 'ARM_COMMAND', 'CONTROLLER_STATUS', 'SIM_STATUS'} <= set(pub),
                  f'published channels {sorted(pub)}')
    for ch, n in pub.items():
        tc.assertEqual(logged.get(ch, 0), n, f'{ch}: published {n}, logged {logged.get(ch, 0)}')


_SPY_DECODE_JAVA = '''
import java.io.*;
import java.nio.file.*;
public class SpyDecode {
    public static void main(String[] a) throws Exception {
        lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
        for (String f : a) {
            byte[] b = Files.readAllBytes(Paths.get(f));
            long fp = new DataInputStream(new ByteArrayInputStream(b)).readLong();
            Class<?> c = db.getClassByFingerprint(fp);
            Object o = c.getConstructor(DataInput.class).newInstance(
                new DataInputStream(new ByteArrayInputStream(b)));
            System.out.println(c.getName() + " " + o.getClass().getField("seq").get(o));
        }
    }
}
'''


def first_payloads(log_path, channels):
    """{channel: payload bytes of its first message} for the channels found in the log."""
    import lcm
    raw = {}
    ev_log = lcm.EventLog(log_path, 'r')
    for ev in ev_log:
        if ev.channel in channels and ev.channel not in raw:
            raw[ev.channel] = bytes(ev.data)
    ev_log.close()
    return raw


def spy_decode(payloads):
    """Decodes each payload with the class lcm-spy picks for it by fingerprint
    (lcm.spy.LCMTypeDatabase over build/hc_types.jar); returns (returncode, ['class seq', ...],
    stderr); lines other than the decoded ones (the class scan's ClassDiscoverer noise) are
    dropped."""
    import tempfile
    cp = os.pathsep.join([os.path.join(ROOT, 'build', 'hc_types.jar'),
                          os.path.join(ROOT, '.venv', 'lcm', 'share', 'java', 'lcm.jar')])
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, 'SpyDecode.java'), 'w') as fh:
            fh.write(_SPY_DECODE_JAVA)
        files = []
        for i, b in enumerate(payloads):
            p = os.path.join(tmp, f'msg_{i}')
            with open(p, 'wb') as fh:
                fh.write(b)
            files.append(p)
        c = subprocess.run(['javac', '-nowarn', '-cp', cp, '-d', tmp,
                            os.path.join(tmp, 'SpyDecode.java')],
                           capture_output=True, text=True, timeout=120)
        if c.returncode != 0:
            return c.returncode, [], c.stderr
        p = subprocess.run(['java', '-cp', os.pathsep.join([cp, tmp]), 'SpyDecode', *files],
                           capture_output=True, text=True, timeout=120)
        return p.returncode, [x for x in p.stdout.split('\n') if x.startswith('hc.')], p.stderr
