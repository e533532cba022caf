"""tools/view (`make view`): the run live in a browser, or replayed from its log.

    tools/view                      live, the interactive port 7667 (where `make sim` runs)
    tools/view --port N             live, a run on a private port (the `bus` line of tools/run)
    tools/view --run out/<run>      live, the run of that folder (its port from firmware.log)
    tools/view --log out/<run>/run.lcmlog [--speed X] [--paused]    replay a log

A web server (tornado, pinned in tools/requirements.txt) on 127.0.0.1 only (--http-port,
default 8767; 0 = any free port), printing its URL. The page (tools/viewer/: static files, no
build step, nothing from outside) gets frames over a WebSocket at up to --fps per second:
the two panes of Connolly & Grupen's figures (workspace, c-space with the HARMONIC_FIELD),
strip charts, the mode and the stop reason in words, message counters.

It only listens: one LCM subscription with a bounded queue (QUEUE messages) on a socket with
an 8 MB buffer, no publishing; its process runs at nice +10 (--nice). A client gets a new
frame only when its previous one has been written out and it has acknowledged the one before:
a slow page gets fewer frames, never a longer queue. docs/viewer.md.
"""
import argparse
import json
import os
import signal
import struct
import sys
import time

from . import ROOT
from . import view_model as vm

STATIC = os.path.join(ROOT, 'tools', 'viewer')
DEFAULT_HTTP_PORT = 8767
INTERACTIVE_PORT = int(os.environ.get('HC_SPY_PORT') or 7667)
GROUP = '239.255.76.67'
QUEUE = 200000          # messages liblcm may queue for the viewer before it drops (bounded)
CHUNK = 4000            # trail / strip items per frame at most (a late page catches up)


def say(msg):
    print(f'view: {msg}', file=sys.stderr, flush=True)


class Live:
    """A run on the bus. A new run starts when a message arrives after `gap` s of silence or
    CONTROLLER_STATUS.seq goes back (a new firmware); the model is then reset."""
    kind = 'live'

    def __init__(self, url, run_dir=None, gap=1.0):
        import lcm
        self.url, self.fixed_dir, self.gap = url, run_dir, gap
        self.model = vm.Model()
        self.run_id = 0
        self.seen = False
        self.last_msg = None
        self.run_wall = time.time()
        self.run_dir = run_dir
        self.geom = None
        self.geom_version = 0
        self._next_geom = 0.0
        self._ctrl_seq = -1
        self._said = set()
        self._last_state = None
        self.port = vm.port_of_url(url)
        self.lc = lcm.LCM(url + '&recv_buf_size=8388608')
        self.sub = self.lc.subscribe('.*', self._on)
        self.sub.set_queue_capacity(QUEUE)
        self.error = None

    def attach(self, loop):
        from tornado.ioloop import IOLoop
        loop.add_handler(self.lc.fileno(), self._readable, IOLoop.READ)

    def _readable(self, fd, events):
        for _ in range(5000):            # then back to the loop (frames, pages); level-triggered
            try:
                if self.lc.handle_timeout(0) <= 0:
                    break
            except OSError:
                break

    def _new_run(self, why):
        self.model.reset()
        self.run_id += 1
        self.run_wall = time.time()
        self._said.clear()
        if not self.fixed_dir:
            self.run_dir, self.geom = None, None
            self.geom_version += 1
        say(f'run {self.run_id} on the bus ({why})')

    def _on(self, ch, data):
        now = time.monotonic()
        if not self.seen:
            self.seen = True
            self._new_run('first message')
        elif self.last_msg is not None and now - self.last_msg > self.gap:
            self._new_run(f'after {now - self.last_msg:.1f} s of silence')
        if ch == 'CONTROLLER_STATUS' and len(data) >= 24:
            seq = struct.unpack_from('>q', data, 16)[0]
            if seq < self._ctrl_seq:
                self._new_run('CONTROLLER_STATUS seq went back: a new firmware')
            self._ctrl_seq = seq
        self.last_msg = now
        self.model.feed(ch, data)
        if ch not in vm.KNOWN_CHANNELS and ch not in self._said:
            self._said.add(ch)
            say(f"unknown channel '{ch}' on the bus: counted, not drawn")
        if ch in self.model.errors and ('err', ch) not in self._said:
            self._said.add(('err', ch))
            say(f'a message that does not decode: {getattr(self.model, "last_error", ch)}')

    def poll(self):
        """Geometry discovery and the state's transitions on stderr (called a few times a s)."""
        if self.seen and self.geom is None and time.monotonic() >= self._next_geom \
                and time.time() - self.run_wall < 60:
            self._next_geom = time.monotonic() + 0.5
            d = self.fixed_dir or vm.find_run_dir(self.port, newer_than=self.run_wall - 30)
            g = vm.geometry(d) if d else None
            if g:
                self.run_dir, self.geom = d, g
                self.geom_version += 1
        st = self.status()
        if st['state'] != self._last_state:
            self._last_state = st['state']
            if st['state'] != 'live':
                say(st['text'])

    def status(self):
        m = self.model
        if not self.seen:
            return {'state': 'waiting', 'text': f'no run on the bus (listening on {self.url}): '
                                                f'start one with `make sim`'}
        age = time.monotonic() - self.last_msg
        fin = _final_words(m)
        if m.sim_final and m.ctrl_final:
            return {'state': 'ended', 'text': f'run ended: {fin}' +
                    ('; waiting for the next run' if age > self.gap else '')}
        if age > self.gap:
            half = (' (only the sim sent its final status)' if m.sim_final else
                    ' (only the firmware sent its final status)' if m.ctrl_final else '')
            return {'state': 'silent',
                    'text': f'no message for {age:.0f} s: the run stopped without its final '
                            f'status{half} (killed, crashed or paused?); waiting for the next run'}
        return {'state': 'live', 'text': 'live'}

    def source(self):
        return {'kind': 'live', 'url': self.url, 'run_dir': self.run_dir}

    def control(self, msg):
        pass

    def close(self):
        pass


class Replay:
    """A log played on simulated time (the newest ARM_STATE.utime before each event)."""
    kind = 'replay'

    def __init__(self, path, speed=1.0, paused=False):
        self.path = path
        self.model = vm.Model()
        self.run_id = 1
        self.geom, self.geom_version = None, 1
        self.error = self.warning = None
        self.events, self.simt = [], []
        self.idx, self.t, self.t0, self.t1 = 0, 0.0, 0.0, 0.0
        self.speed, self.playing = speed, not paused
        self._last = time.monotonic()
        try:
            self.events, problem = vm.read_log_events(path)
        except vm.LogError as e:
            self.error = str(e)
            say(self.error + '; the server keeps serving')
            return
        if problem:
            self.warning = f'{os.path.basename(path)}: {problem}; replaying its {len(self.events)} whole events'
            say(self.warning)
        t, first = None, None
        fp = self.model.fp_state
        for ts, ch, data in self.events:
            if ch == 'ARM_STATE' and len(data) >= 16 and data[:8] == fp:
                t = struct.unpack_from('>q', data, 8)[0] / 1e6
                if first is None:
                    first = t
            self.simt.append(t)
        first = first or 0.0
        self.simt = [first if x is None else x for x in self.simt]
        self.t0, self.t1 = first, self.simt[-1]
        self.t = self.t0
        self.geom = vm.geometry(os.path.dirname(os.path.abspath(path)))
        nch = len({ch for _, ch, _ in self.events})
        say(f'{path}: {len(self.events)} events on {nch} channel(s), simulated '
            f'{self.t0:.3f} .. {self.t1:.3f} s' +
            ('' if self.geom else '; no scenario.txt or summary.json beside it: the workspace '
                                  'shows the arm without obstacles'))
        self._feed_to(self.t0)

    def attach(self, loop):
        pass

    def _feed_to(self, t):
        n = len(self.events)
        while self.idx < n and self.simt[self.idx] <= t:
            _, ch, data = self.events[self.idx]
            self.model.feed(ch, data)
            self.idx += 1

    def poll(self):
        now = time.monotonic()
        dt, self._last = now - self._last, now
        if not self.playing or self.error:
            return
        self.t = min(self.t1, self.t + dt * self.speed)
        self._feed_to(self.t)
        if self.idx >= len(self.events):
            self.t, self.playing = self.t1, False

    def control(self, msg):
        kind = msg.get('type')
        if kind == 'play':
            if self.idx >= len(self.events):
                self.seek(self.t0)
            self.playing = True
        elif kind == 'pause':
            self.playing = False
        elif kind == 'speed':
            v = float(msg.get('value', 1))
            if 0.01 <= v <= 1000:
                self.speed = v
        elif kind == 'seek':
            self.seek(float(msg.get('t', self.t0)))

    def seek(self, t):
        t = max(self.t0, min(self.t1, t))
        if t < self.t:
            self.model.reset()
            self.idx = 0
            self.run_id += 1
        self.t = t
        self._feed_to(t)

    def status(self):
        if self.error:
            return {'state': 'error', 'text': self.error}
        end = self.idx >= len(self.events)
        text = ('end of the log' if end else 'playing' if self.playing else 'paused') + \
            f': {os.path.relpath(self.path, ROOT) if self.path.startswith(ROOT) else self.path}'
        if end and self.model.sim_final and self.model.ctrl_final:
            text += f' (run ended: {_final_words(self.model)})'
        elif end:
            text += ' (the log has no final status of ' + \
                    ('the firmware' if self.model.sim_final else 'the sim' if self.model.ctrl_final
                     else 'either process') + ': the run was cut short)'
        return {'state': 'replay', 'text': text, 'warning': self.warning}

    def source(self):
        return {'kind': 'replay', 'log': self.path, 't': round(self.t, 4), 't0': self.t0,
                't1': self.t1, 'playing': self.playing, 'speed': self.speed,
                'events': len(self.events), 'fed': self.idx}

    def close(self):
        pass


def _final_words(m):
    s, c = m.sim or {}, m.ctrl or {}
    words = []
    if s:
        words.append(f"sim {s.get('status')}" + (f" ({s['detail']})" if s.get('detail') else ''))
    if c:
        words.append(f"firmware final mode {c.get('mode_name')}, stop reason {c.get('stop_reason')}"
                     + (f" ({c['stop_detail']})" if c.get('stop_detail') else ''))
    return '; '.join(words) or 'no status'


class Client:
    def __init__(self, ws):
        self.ws = ws
        self.run_id = None
        self.trail = self.strip = 0
        self.field_seq = -1
        self.geom_version = -1
        self.sent = self.acked = 0
        self.dropped = 0
        self.pending = None


def make_app(src, fps, quiet=False):
    import tornado.web
    import tornado.websocket
    clients = set()
    stats = {'frames_sent': 0, 'frames_dropped': 0, 'pages': 0}

    class Socket(tornado.websocket.WebSocketHandler):
        def check_origin(self, origin):
            return origin.startswith(('http://127.0.0.1', 'http://localhost'))

        def open(self):
            self.client = Client(self)
            clients.add(self.client)
            stats['pages'] += 1

        def on_message(self, text):
            try:
                msg = json.loads(text)
            except ValueError:
                return
            if not isinstance(msg, dict):
                return
            if msg.get('type') == 'ack':
                self.client.acked = max(self.client.acked, int(msg.get('seq') or 0))
            else:
                try:
                    src.control(msg)
                except (ValueError, TypeError) as e:
                    say(f'page sent a control it cannot apply ({msg!r}: {e})')

        def on_close(self):
            clients.discard(self.client)

    class Status(tornado.web.RequestHandler):
        def get(self):
            self.set_header('Content-Type', 'application/json')
            self.set_header('Cache-Control', 'no-store')
            self.write(json.dumps({'status': src.status(), 'source': src.source(),
                                   'counts': src.model.counts, 'errors': src.model.errors,
                                   'run_id': src.run_id, 'pages': len(clients), **stats}))

    class NoCache(tornado.web.StaticFileHandler):
        def set_extra_headers(self, path):
            self.set_header('Cache-Control', 'no-store')

    def frame(c):
        m = src.model
        f = {'type': 'frame', 'seq': c.sent + 1, 'run_id': src.run_id, 'status': src.status(),
             'source': src.source(), 'dropped': c.dropped, **m.summary()}
        if c.run_id != src.run_id:
            c.run_id, c.trail, c.strip, c.field_seq = src.run_id, 0, 0, -1
            f['reset'] = True
        if c.geom_version != src.geom_version:
            c.geom_version = src.geom_version
            f['geometry'] = src.geom or {}
        for name in ('trail', 'strip'):
            base, lst = getattr(m, name + '_base'), getattr(m, name)
            cur = max(getattr(c, name), base)
            part = lst[cur - base:cur - base + CHUNK]
            f[name] = part
            setattr(c, name, cur + len(part))
        if m.field is not None and c.field_seq != m.field_seq:
            c.field_seq = m.field_seq
            f['field'] = m.field
            f['fields_received'] = m.field_seq
        return f

    def push():
        try:
            src.poll()
        except Exception as e:      # noqa: BLE001  the server keeps serving whatever happens
            say(f'internal error while polling the source: {type(e).__name__}: {e}')
        for c in list(clients):
            if (c.pending is not None and not c.pending.done()) or c.sent - c.acked >= 2:
                c.dropped += 1
                stats['frames_dropped'] += 1
                continue
            try:
                f = frame(c)
                c.pending = c.ws.write_message(json.dumps(f, separators=(',', ':'),
                                                          allow_nan=False))
                c.sent += 1
                stats['frames_sent'] += 1
            except tornado.websocket.WebSocketClosedError:
                clients.discard(c)
            except (ValueError, TypeError) as e:
                say(f'cannot encode a frame ({e}); skipped')

    app = tornado.web.Application([
        (r'/ws', Socket),
        (r'/status.json', Status),
        (r'/()', NoCache, {'path': STATIC, 'default_filename': 'index.html'}),
        (r'/(.*)', NoCache, {'path': STATIC}),
    ], websocket_max_message_size=1 << 16)
    return app, push


def _check_url(url):
    if not url.startswith('udpm://') or 'ttl=0' not in url.split('?', 1)[-1].split('&'):
        raise SystemExit(f"view: URL '{url}' is not allowed; expected udpm://...?ttl=0 (the "
                         f"project's traffic stays on this host)")
    return url


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/view', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog='docs/viewer.md')
    g = ap.add_mutually_exclusive_group()
    g.add_argument('--port', type=int, help=f'LCM port of a live run (default {INTERACTIVE_PORT}, '
                   f'the interactive port of `make sim`)')
    g.add_argument('--lcm-url', help='LCM URL of a live run (udpm://...?ttl=0 only)')
    g.add_argument('--run', metavar='DIR', help='the run of this folder (out/<run>): its port '
                   'from its firmware.log, its geometry from its scenario.txt')
    g.add_argument('--log', metavar='FILE', help='replay this log instead (play/pause, speed, '
                   'time slider on the page)')
    ap.add_argument('--http-port', type=int, default=DEFAULT_HTTP_PORT,
                    help=f'web server port on 127.0.0.1 (default {DEFAULT_HTTP_PORT}; 0: any free one)')
    ap.add_argument('--fps', type=float, default=20.0, help='frames per second at most (default 20)')
    ap.add_argument('--speed', type=float, default=1.0, help='replay speed (default 1: real time)')
    ap.add_argument('--paused', action='store_true', help='replay: start paused')
    ap.add_argument('--gap', type=float, default=1.0,
                    help='live: seconds of silence that end a run (default 1)')
    ap.add_argument('--nice', type=int, default=10, help='niceness to add (default 10)')
    a = ap.parse_args(argv)
    if not (0.5 <= a.fps <= 60):
        ap.error('--fps must be in [0.5, 60]')
    if not (0.01 <= a.speed <= 1000):
        ap.error('--speed must be in [0.01, 1000]')
    if not (0 <= a.http_port <= 65535):
        ap.error('--http-port must be in [0, 65535]')
    if a.port is not None and not (1 <= a.port <= 65535):
        ap.error('--port must be in [1, 65535]')
    try:
        import tornado.ioloop
        import tornado.netutil
    except ImportError:
        raise SystemExit('view: needs tornado in the project venv: run `make deps`') from None
    import logging
    logging.getLogger('tornado.access').setLevel(logging.WARNING)   # no line per request
    if a.nice:
        try:
            os.nice(a.nice)
        except OSError:
            pass
    if a.log:
        src = Replay(a.log, speed=a.speed, paused=a.paused)
    else:
        run_dir = None
        if a.run:
            run_dir = os.path.abspath(a.run)
            if not os.path.isdir(run_dir):
                raise SystemExit(f'view: --run {a.run}: no such folder')
            url = None
            for _ in range(50):          # a run just started may not have written it yet
                url = vm.url_of_run(run_dir)
                if url:
                    break
                time.sleep(0.1)
            if not url:
                raise SystemExit(f'view: --run {a.run}: its firmware.log has no --lcm-url line '
                                 f'(not a tools/run folder, or the firmware never started)')
        elif a.lcm_url:
            url = a.lcm_url
        else:
            url = f'udpm://{GROUP}:{a.port or INTERACTIVE_PORT}?ttl=0'
        url = _check_url(url)
        try:
            src = Live(url, run_dir=run_dir, gap=a.gap)
        except OSError as e:
            raise SystemExit(f'view: cannot open the LCM URL {url}: {e}') from None
    app, push = make_app(src, a.fps)
    try:
        socks = tornado.netutil.bind_sockets(a.http_port, address='127.0.0.1')
    except OSError as e:
        raise SystemExit(f'view: cannot listen on 127.0.0.1:{a.http_port} ({e.strerror}); '
                         f'another viewer? try --http-port 0') from None
    import tornado.httpserver
    server = tornado.httpserver.HTTPServer(app)
    server.add_sockets(socks)
    port = socks[0].getsockname()[1]
    loop = tornado.ioloop.IOLoop.current()
    src.attach(loop)
    pc = tornado.ioloop.PeriodicCallback(push, 1000.0 / a.fps)
    pc.start()
    what = (f'replaying {a.log}' if a.log else f'live from {src.url}' +
            (f' (run folder {a.run})' if a.run else ''))
    print(f'view: http://127.0.0.1:{port}/  ({what}; Ctrl-C stops)', flush=True)

    def stop(signum, frame):
        loop.add_callback_from_signal(loop.stop)
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, stop)
    loop.start()
    say('stopped')
    return 0
