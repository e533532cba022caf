"""A headless Chromium on the viewer's page, driven over the DevTools protocol (CDP).

    .venv/bin/python tools/hctools/view_check.py URL [--until STATE] [--timeout S]
                                                [--screenshot FILE]

Opens URL in Debian's chromium (headless, no sandbox, no network beyond 127.0.0.1: the flags
below), waits until the page's status is STATE (e.g. ended, replay) and its frames keep
coming, then prints the page's counters (window.hcView) as JSON and saves a screenshot.
The browser tests (tests/integration/test_view.py) use the Browser class; a person uses the
command to watch a run with a page connected without a display (docs/viewer.md).
"""
import argparse
import asyncio
import base64
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

CHROMIUM = os.environ.get('HC_CHROMIUM', 'chromium')
# without these Chromium on this machine tries the (closed) network at start
FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync',
         '--disable-extensions', '--disable-default-apps', '--hide-scrollbars',
         '--remote-debugging-address=127.0.0.1', '--remote-debugging-port=0']


class BrowserError(Exception):
    pass


class Browser:
    def __init__(self, url, width=1100, height=1700, log_path=None, timeout=60):
        from tornado.websocket import websocket_connect
        self.tmp = tempfile.mkdtemp(prefix='hc-chromium-')
        self.log_path = log_path or os.path.join(self.tmp, 'chromium.log')
        self._log = open(self.log_path, 'w')
        argv = [CHROMIUM, *FLAGS, f'--user-data-dir={self.tmp}/profile',
                f'--window-size={width},{height}', 'about:blank']
        try:
            self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=self._log,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        except OSError as e:
            self.close()
            raise BrowserError(f'cannot start {CHROMIUM} ({e}); `make deps` installs chromium')
        port_file = os.path.join(self.tmp, 'profile', 'DevToolsActivePort')
        end = time.monotonic() + timeout
        port = None
        while time.monotonic() < end and port is None:
            if self.proc.poll() is not None:
                self.close()
                raise BrowserError(f'chromium exited ({self.proc.returncode}); {self.log_path}')
            try:
                with open(port_file) as fh:
                    port = int(fh.readline())
            except (OSError, ValueError):
                time.sleep(0.1)
        if port is None:
            self.close()
            raise BrowserError(f'chromium opened no DevTools port within {timeout} s')
        targets = []
        while time.monotonic() < end and not any(t.get('type') == 'page' for t in targets):
            try:
                with urllib.request.urlopen(f'http://127.0.0.1:{port}/json/list', timeout=5) as r:
                    targets = json.load(r)
            except OSError:
                time.sleep(0.2)
        page = [t for t in targets if t.get('type') == 'page']
        if not page:
            self.close()
            raise BrowserError('chromium has no page target')
        self.loop = asyncio.new_event_loop()
        asyncio.set_event_loop(self.loop)

        async def connect():
            return await websocket_connect(page[0]['webSocketDebuggerUrl'],
                                           max_message_size=1 << 28)
        self.conn = self.loop.run_until_complete(connect())
        self.n = 0
        self.call('Emulation.setDeviceMetricsOverride', width=width, height=height,
                  deviceScaleFactor=1, mobile=False)
        self.call('Page.enable')
        self.call('Page.navigate', url=url)

    def call(self, method, timeout=30, **params):
        self.n += 1
        me = self.n
        async def answer():
            await self.conn.write_message(json.dumps({'id': me, 'method': method,
                                                      'params': params}))
            while True:
                msg = await self.conn.read_message()
                if msg is None:
                    raise BrowserError('the DevTools connection closed')
                m = json.loads(msg)
                if m.get('id') == me:
                    return m
        m = self.loop.run_until_complete(asyncio.wait_for(answer(), timeout))
        if 'error' in m:
            raise BrowserError(f'{method}: {m["error"]}')
        return m.get('result', {})

    def eval(self, expr):
        r = self.call('Runtime.evaluate', expression=expr, returnByValue=True)
        if 'exceptionDetails' in r:
            return None
        return r.get('result', {}).get('value')

    def wait(self, expr, timeout):
        """Polls the expression until it is truthy; its last value (None after the timeout)."""
        end = time.monotonic() + timeout
        while True:
            v = self.eval(expr)
            if v or time.monotonic() > end:
                return v or None
            time.sleep(0.2)

    def view(self):
        return self.eval('JSON.parse(JSON.stringify({...window.hcView, control: undefined}))')

    def rects(self):
        """The three canvases' rectangles in page pixels {ws, cs, strip: [x, y, w, h]}."""
        return self.eval("Object.fromEntries(['ws','cs','strip'].map(id => {"
                         "const r = document.getElementById(id).getBoundingClientRect();"
                         "return [id, [r.x, r.y, r.width, r.height]]; }))")

    def screenshot(self, path):
        r = self.call('Page.captureScreenshot', format='png', captureBeyondViewport=True)
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, 'wb') as fh:
            fh.write(base64.b64decode(r['data']))
        return path

    def close(self):
        try:
            if getattr(self, 'conn', None) is not None:
                self.conn.close()
        except Exception:   # noqa: BLE001
            pass
        p = getattr(self, 'proc', None)
        if p is not None and p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(5)
            except (OSError, subprocess.TimeoutExpired):
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except OSError:
                    pass
                p.wait(5)
        if getattr(self, 'loop', None) is not None:
            self.loop.close()
        self._log.close()
        shutil.rmtree(self.tmp, ignore_errors=True)


def pane_pixels(png_path, rects):
    """{pane: (pixels that are not the canvas background, distinct colours)} per canvas."""
    from PIL import Image
    im = Image.open(png_path).convert('RGB')
    out = {}
    for k, (x, y, w, h) in rects.items():
        crop = im.crop((int(x) + 2, int(y) + 2, int(x + w) - 2, int(y + h) - 2))
        px = list(crop.get_flattened_data() if hasattr(crop, 'get_flattened_data')
                  else crop.getdata())
        out[k] = (sum(1 for p in px if p != (255, 255, 255)), len(set(px)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('url')
    ap.add_argument('--until', default='ended', help="page status to wait for (default ended; "
                    "'replay-end' waits for a replay's end)")
    ap.add_argument('--timeout', type=float, default=120)
    ap.add_argument('--screenshot', help='PNG to write when done')
    a = ap.parse_args(argv)
    try:
        b = Browser(a.url)
    except BrowserError as e:
        print(f'view_check: {e}', file=sys.stderr)
        return 2
    try:
        if a.until == 'replay-end':
            cond = "window.hcView && hcView.source && hcView.source.kind === 'replay' && " \
                   "hcView.source.fed === hcView.source.events && hcView.source.events > 0"
        else:
            cond = f"window.hcView && hcView.status && hcView.status.state === {json.dumps(a.until)}"
        ok = b.wait(cond, a.timeout)
        time.sleep(0.5)
        v = b.view()
        if a.screenshot:
            b.screenshot(a.screenshot)
            v['screenshot'] = a.screenshot
        print(json.dumps(v, indent=1, sort_keys=True))
        return 0 if ok else 1
    finally:
        b.close()


if __name__ == '__main__':
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
    sys.exit(main())
