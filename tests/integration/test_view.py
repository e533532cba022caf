"""tools/view in a real browser: Debian's chromium, headless, driven over the DevTools protocol
(tools/hctools/view_check.py). A viewer waits on a private port ("no run on the bus"), a
lockstep run starts there, the page turns live and ends with the run; its counters equal what
the run published, and the screenshot has the arm and the field in their panes. The same for
a replayed log (and a seek back), a file that is not a log, a truncated log, and a bus whose
run dies mid-view with an unknown channel and a malformed message on it. Screenshots: out/view/.
No timed assertion: every wait is generous, then properties are checked."""
import json
import os
import select
import signal
import subprocess
import time
import unittest
import urllib.request

import lcm

import itutil
from hctools import runner, use_generated_types
from hctools import view_check as vc

VIEW = os.path.join(itutil.ROOT, 'tools', 'view')
SHOTS = os.path.join(itutil.ROOT, 'out', 'view')
PUBLISHED = ('ARM_STATE', 'ARM_COMMAND', 'CONTROLLER_STATUS', 'SIM_STATUS', 'HARMONIC_FIELD')


class Viewer:
    def __init__(self, *args):
        self.err_path = os.path.join(itutil.IT_DIR, f'view-{os.getpid()}-{time.monotonic_ns()}.err')
        os.makedirs(itutil.IT_DIR, exist_ok=True)
        self.err = open(self.err_path, 'w+')
        self.p = subprocess.Popen([itutil.PY, VIEW, '--http-port', '0', *args], cwd=itutil.ROOT,
                                  stdout=subprocess.PIPE, stderr=self.err, text=True)
        self.url = None
        end = time.monotonic() + 30
        while time.monotonic() < end and self.url is None and self.p.poll() is None:
            if select.select([self.p.stdout], [], [], 0.5)[0]:
                line = self.p.stdout.readline()
                if line.startswith('view: http://'):
                    self.url = line.split()[1]
        if self.url is None:
            self.stop()
            raise AssertionError(f'the viewer printed no URL: {self.stderr()}')

    def status(self):
        with urllib.request.urlopen(self.url + 'status.json', timeout=10) as r:
            return json.load(r)

    def stderr(self):
        self.err.flush()
        with open(self.err_path) as fh:
            return fh.read()

    def stop(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(10)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.p.stdout.close()
        self.err.close()
        return self.p.returncode


class View(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        itutil.lo_route()
        os.makedirs(SHOTS, exist_ok=True)

    def open(self, viewer):
        b = vc.Browser(viewer.url, log_path=os.path.join(itutil.IT_DIR, 'view-chromium.log'))
        self.addCleanup(b.close)
        self.assertTrue(b.wait('window.hcView && hcView.frames > 0', 60), 'no frame reached the page')
        return b

    def drawn(self, b, shot):
        """The screenshot's panes: something beside the background, and in colours."""
        path = b.screenshot(os.path.join(SHOTS, shot))
        px = vc.pane_pixels(path, b.rects())
        return px

    def test_live_run_from_waiting_to_ended(self):
        port, fd = runner.pick_port()
        self.addCleanup(os.close, fd)
        v = Viewer('--port', str(port))
        self.addCleanup(v.stop)
        b = self.open(v)
        self.assertEqual(b.eval('hcView.status.state'), 'waiting')
        self.assertIn('no run on the bus', b.eval("document.getElementById('badge').textContent"))
        b.screenshot(os.path.join(SHOTS, 'live-waiting.png'))
        r = itutil.run('view_live', 'unmodelled', 'duration=3', f'lcm_port={port}',
                       'expect=NO_SAFE_STOP')
        self.assertEqual(r.rc, 0, r.describe())
        pub = r.summary['messages_published']
        want = pub['ARM_STATE']
        self.assertTrue(b.wait("hcView.status.state === 'ended' && "
                               f"hcView.counts.ARM_STATE === {want}", 60), b.view())
        time.sleep(0.5)                      # a frame or two after the last message
        hv = b.view()
        for ch in PUBLISHED:
            self.assertEqual(hv['counts'].get(ch), pub[ch], f'{ch}: page {hv["counts"]}, run {pub}')
        self.assertGreater(hv['frames'], 1)
        self.assertGreaterEqual(hv['fields'], 1)
        self.assertEqual((hv['armDrawn'], hv['fieldDrawn']), (1, 1))
        self.assertIn('run ended: sim DONE', hv['status']['text'])
        self.assertIn('view_live', b.eval("document.getElementById('scenario').textContent"))
        px = self.drawn(b, 'live.png')
        self.assertGreater(px['ws'][0], 3000, px)      # links, trail, hidden box, grid
        self.assertGreater(px['cs'][1], 40, px)        # the field's colour map
        self.assertGreater(px['strip'][0], 3000, px)
        self.assertIn('run 1 on the bus', v.stderr())
        self.assertIn('run ended', v.stderr())

    def test_replayed_log_and_a_seek_back(self):
        r = itutil.run('view_replay', 'unmodelled', 'duration=2', 'expect=NO_SAFE_STOP')
        self.assertEqual(r.rc, 0, r.describe())
        v = Viewer('--log', os.path.join(r.outdir, 'run.lcmlog'), '--speed', '5')
        self.addCleanup(v.stop)
        b = self.open(v)
        end = "hcView.source.fed === hcView.source.events && hcView.status.text.includes('end of')"
        self.assertTrue(b.wait(end, 60), b.view())
        time.sleep(0.5)
        hv = b.view()
        for ch, n in r.summary['messages_published'].items():
            self.assertEqual(hv['counts'].get(ch), n, ch)
        for ch, n in r.summary['messages_logged'].items():
            self.assertEqual(hv['counts'].get(ch), n, ch)
        self.assertEqual((hv['armDrawn'], hv['fieldDrawn']), (1, 1))
        self.assertIn('run ended', hv['status']['text'])
        px = self.drawn(b, 'replay.png')
        self.assertGreater(px['ws'][0], 3000, px)
        self.assertGreater(px['cs'][1], 40, px)
        # seek back to 0.5 s (paused): the model is rebuilt up to there
        b.eval("hcView.control({type: 'pause'}); hcView.control({type: 'seek', t: 0.5})")
        self.assertTrue(b.wait('hcView.source.t <= 0.5 && !hcView.source.playing && '
                               f'hcView.counts.ARM_STATE < {r.summary["messages_published"]["ARM_STATE"]}',
                               30), b.view())
        n = b.eval('hcView.counts.ARM_STATE')
        self.assertTrue(400 <= n <= 600, n)            # 1 kHz states up to 0.5 s
        self.assertEqual(v.status()['status']['state'], 'replay')

    def test_bad_logs_a_message_and_the_server_keeps_serving(self):
        bad = os.path.join(itutil.IT_DIR, 'view_not_a_log.lcmlog')
        with open(bad, 'wb') as fh:
            fh.write(b'this is not an LCM log\n' * 200)
        v = Viewer('--log', bad)
        self.addCleanup(v.stop)
        b = self.open(v)
        self.assertTrue(b.wait("hcView.status.state === 'error'", 30), b.view())
        banner = b.eval("document.getElementById('banner').textContent")
        self.assertIn('not an LCM log', banner)
        self.assertIn('not an LCM log', v.stderr())
        b.screenshot(os.path.join(SHOTS, 'bad_log.png'))
        self.assertEqual(v.status()['status']['state'], 'error')   # still serving
        self.assertIsNone(v.p.poll())
        # a truncated log: its whole events play, with a warning
        src = os.path.join(itutil.IT_DIR, 'view_replay', 'run.lcmlog')
        if not os.path.exists(src):
            self.assertEqual(itutil.run('view_replay', 'unmodelled', 'duration=2',
                                        'expect=NO_SAFE_STOP').rc, 0)
        cut = os.path.join(itutil.IT_DIR, 'view_truncated.lcmlog')
        with open(src, 'rb') as fh, open(cut, 'wb') as out:
            out.write(fh.read(200000 + 77))
        v2 = Viewer('--log', cut, '--speed', '20')
        self.addCleanup(v2.stop)
        b2 = self.open(v2)
        self.assertTrue(b2.wait("hcView.source.fed === hcView.source.events && "
                                "hcView.status.text.includes('end of')", 60), b2.view())
        self.assertIn('truncated', b2.eval("document.getElementById('banner').textContent"))
        self.assertIn('cut short', b2.eval('hcView.status.text'))
        self.assertIn('truncated', v2.stderr())
        b2.screenshot(os.path.join(SHOTS, 'truncated_log.png'))

    def test_a_run_that_dies_unknown_channels_and_malformed_payloads(self):
        hc = use_generated_types()
        port, fd = runner.pick_port()
        self.addCleanup(os.close, fd)
        v = Viewer('--port', str(port))
        self.addCleanup(v.stop)
        b = self.open(v)
        lc = lcm.LCM(f'udpm://239.255.76.67:{port}?ttl=0')
        for i in range(200):
            s = hc.arm_state_t()
            s.utime, s.seq, s.theta = i * 1000, i, [0.3 + i * 0.002, 1.0]
            lc.publish('ARM_STATE', s.encode())
            time.sleep(0.0005)
        lc.publish('SOMEONE_ELSES', b'\x01\x02\x03')
        lc.publish('ARM_STATE', b'\x00' * 31)              # not an arm_state_t
        lc.publish('CONTROLLER_STATUS', b'garbage')
        self.assertTrue(b.wait("hcView.counts.ARM_STATE === 201 && "
                               "hcView.status.state === 'silent'", 60), b.view())
        banner = b.eval("document.getElementById('banner').textContent")
        self.assertIn('SOMEONE_ELSES', banner)
        self.assertIn('ARM_STATE 1', banner)
        self.assertIn('without its final status', banner)
        hv = b.view()
        self.assertEqual(hv['errors'], {'ARM_STATE': 1, 'CONTROLLER_STATUS': 1})
        self.assertEqual(hv['armDrawn'], 1)
        b.screenshot(os.path.join(SHOTS, 'run_died.png'))
        err = v.stderr()
        self.assertIn("unknown channel 'SOMEONE_ELSES'", err)
        self.assertIn('stopped without its final status', err)
        self.assertIsNone(v.p.poll())
        self.assertEqual(v.stop(), 0)


if __name__ == '__main__':
    unittest.main()
