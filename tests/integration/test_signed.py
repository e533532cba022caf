"""Signed control messages (docs/signing.md) against the real processes, lockstep, each run on
its own port, with a per-test bus key (HC_BUS_KEY in a temporary directory).

1. 10^5 forged or replayed messages at a running firmware and sim (free_space): on SIM_CONTROL
   (the sim) QUITs that are unsigned, have a wrong MAC, another key's signature, a signature
   for another channel, an old counter (a message of an earlier run), and replays of one
   genuine harmless command (CMD_NONE) the sim accepted; on OPERATOR_STOP (the firmware) stops
   of the same kinds (no stop is ever accepted there, so its replays are stale ones). Checked:
   not one forged message accepted (firmware 0, sim exactly the 1 genuine CMD_NONE), every one
   counted under its reason, and the run's result unchanged against a clean run of the same
   scenario: same verdict and mode, no safe stop, the logged ARM_STATE and ARM_COMMAND payloads
   byte for byte the same (lockstep is deterministic). The blast is paced by the run
   (Blaster.pace): whenever the run is ahead of the blast's schedule the test pauses the sim
   with a genuine signed CMD_PAUSE and resumes it once the blast has caught up, so on a loaded
   machine the run waits for the blast instead of ending before it (the pauses and resumes
   are counted as the sim's accepted messages, the only ones it may accept).
2. WRIST_CONFIG (wrist_identify): forgeries of the same kinds, and replays of the firmware's
   own genuine messages captured from the bus, at the sim: 0 accepted beyond the firmware's
   genuine ones, all counted, the identification still met.
3. One genuine signed operator stop stops the moving arm: SAFE_STOP, reason OPERATOR, the
   drive brakes on request and the arm comes to rest; a forged one (another key) sent first
   does not; tools/simctl stop then sends a second one (accepted, the stop is latched).
4. A bad key file is a clear error and nothing starts.
"""
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import itutil

sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))
import lcm  # noqa: E402
from hctools import runner, signing, use_generated_types  # noqa: E402

hc = use_generated_types()
GROUP = '239.255.76.67'
N_BLAST = 100000
BATCH = 250            # messages per burst
# Flow control: a burst goes out only while each receiver has counted (its live
# CONTROLLER_STATUS / SIM_STATUS signed_* totals) all but WINDOW of what was sent to it, so the
# rate follows what the receivers manage on a loaded machine instead of overflowing socket
# buffers (with a load average of 12 on 2 cores, blasting at full speed lost 12 % in the
# kernel). STALL_S without progress ends the blast (the test then fails on the counts).
# The bus recorder is a third receiver: it logs every flood message too (nothing may be lost,
# tools/run fails a run whose log is short), so its count, read from the log file it flushes
# every 50 ms, is held within WINDOW + LOG_SLACK of what was sent (a loaded machine starved the
# Python recorder into dropping 20 % of an unthrottled flood in the kernel).
WINDOW, STALL_S = 1500, 60.0
LOG_SLACK = 1500
# Pacing (the run waits for the blast, never the other way round): the blast starts at the
# 200th ARM_COMMAND and is due to be complete when the firmware answers state PACE_END of the
# run's 40000 (duration=40); while the answered state is more than AHEAD periods ahead of the
# schedule (the blast sent less than its share), the sim is paused (a genuine signed CMD_PAUSE
# on SIM_CONTROL) and resumed once the blast is back within AHEAD / 2. A pause is resumed after
# PAUSE_MAX_S whatever the blast did and not requested again before the firmware has answered
# a later state, so the firmware never goes state_timeout_ms (10 s in FLOOD_KEYS) without a
# state: in lockstep a pause changes no payload (the firmware's wait ticks advance only its
# watchdog clock). The 10000 periods after PACE_END leave the messages still in the sockets'
# queues time to be counted, however late the sim acts on a pause.
PACE_START, PACE_END, AHEAD, PAUSE_MAX_S = 200, 30000, 500, 2.0
_LOG_HEAD = struct.Struct('>IqqII')   # lcm-logger event: magic, number, utime, channel, data


class LogCounter:
    """Counts the events on the given channels of a growing lcm-logger file, incrementally."""

    def __init__(self, path, channels):
        self.path, self.channels = path, {c.encode() for c in channels}
        self.off, self.n, self.buf = 0, 0, b''

    def count(self):
        try:
            with open(self.path, 'rb') as fh:
                fh.seek(self.off)
                chunk = fh.read()
        except OSError:
            return self.n
        self.off += len(chunk)
        b, i = self.buf + chunk, 0
        while len(b) - i >= _LOG_HEAD.size:
            _, _, _, lc, ld = _LOG_HEAD.unpack_from(b, i)
            end = i + _LOG_HEAD.size + lc + ld
            if end > len(b):
                break
            if b[i + _LOG_HEAD.size:i + _LOG_HEAD.size + lc] in self.channels:
                self.n += 1
            i = end
        self.buf = b[i:]
        return self.n
RECEIVER = {'OPERATOR_STOP': 'firmware', 'SIM_CONTROL': 'sim', 'WRIST_CONFIG': 'sim'}
# Both runs of test 1 get a 5 s watchdog and a 3 s lockstep re-send: the flood costs the
# 2-core machine (five sockets read every datagram) stalls of the lockstep exchange beyond the
# 250 ms lockstep watchdog (measured: one of 251 ms, sent without flow control), which would stop
# the arm, as it should when the bus is flooded (a denial of service signing cannot prevent,
# docs/signing.md). The test measures the signatures, not the machine's load.
# duration=40: the flood must meet a running firmware and sim from start to end; at a
# lockstep real-time factor of 3 (a quiet machine) 10 s of free_space lasted 4 s of wall time,
# shorter than 10^5 messages take at the ~10^4/s the receivers and the recorder keep up with.
# On a loaded machine the pacing (PACE_*) holds the run back until the blast is done; the
# watchdog's 10 s (its maximum) is five times the longest pause (PAUSE_MAX_S).
FLOOD_KEYS = ('state_timeout_ms=10000', 'resend_ms=3000', 'duration=40')
SIMCTL = os.path.join(itutil.ROOT, 'tools', 'simctl')


def _udp_rcvbuf_errors():
    """The kernel's UDP RcvbufErrors (/proc/net/snmp): datagrams dropped for a full buffer."""
    with open('/proc/net/snmp') as fh:
        rows = [ln.split() for ln in fh if ln.startswith('Udp:')]
    return int(rows[1][rows[0].index('RcvbufErrors')])


class Forger:
    """Builds the forged and replayed payloads of each kind for a channel's signed type."""

    def __init__(self, key, other_key):
        self.key, self.other = key, other_key
        self.signer, self.other_signer = signing.Signer(key), signing.Signer(other_key)

    def kinds(self, channel, msg, replay_payload=None):
        """{kind: (payload factory, expected reason)}; every factory gives a fresh payload."""
        bad_mac = lambda: (lambda b: b[:-16] + bytes(16 - i for i in range(16)))(
            self.signer.encode(channel, msg))
        old = signing.now_counter() - 10 * 60 * 100000     # 10 min ago: an earlier run's
        k = {
            'unsigned': (lambda: msg.encode(), 'unsigned'),          # key id 0, zero MAC
            'wrong_mac': (bad_mac, 'mac'),
            'other_key': (lambda: self.other_signer.encode(channel, msg), 'key_id'),
            'other_channel': (lambda: self.signer.encode(channel + '_2', msg), 'mac'),
            'stale': (lambda: signing.seal(self.key, channel, msg.encode(), old), 'stale'),
        }
        if replay_payload is not None:
            k['replay'] = (lambda: replay_payload, 'replay')
        return k


def _quit():
    m = hc.sim_control_t()
    m.command, m.scenario = hc.sim_control_t.CMD_QUIT, 'forged'
    return m


def _stop():
    m = hc.operator_stop_t()
    m.utime, m.seq = 1, 1
    return m


class Blaster(threading.Thread):
    """Once started, publishes the genuine CMD_NONE (if any), then N_BLAST messages cycling
    over (channel, kind), built before the run, in batches; counts what it sent per channel and
    expected reason."""

    def __init__(self, port, plan, genuine=None, signer=None):
        super().__init__(daemon=True)
        self.port, self.genuine = port, genuine
        self.signer = signer                       # signs the pacing's CMD_PAUSE / CMD_RESUME
        self.answered = -1                         # newest state seq the firmware answered
        self.paused_at = None                      # monotonic time of the pause in force
        self.resumed_from = -1                     # answered state at the last forced resume
        self.genuine_sent = 0                      # genuine SIM_CONTROL published (accepted)
        self.pauses = 0
        self.counted = {'firmware': 0, 'sim': 0}   # updated by the watcher from the statuses
        self.to = {'firmware': 0, 'sim': 0}        # sent to each receiver
        self.log = None                            # LogCounter of the recorder's file, if set
        self.waits = 0
        self.msgs = []
        for n in range(N_BLAST):
            ch, (make, why) = plan[n % len(plan)]
            self.msgs.append((ch, make(), why))
        self.go = threading.Event()
        self.sent = {}           # channel -> {reason: n}
        self.t_start = self.t_end = None
        self.error = None

    def control(self, lc, command):
        """Publishes a genuine signed SIM_CONTROL command (counted as sent to the sim)."""
        m = hc.sim_control_t()
        m.command, m.scenario = command, 'pacing'
        lc.publish('SIM_CONTROL', self.signer.encode('SIM_CONTROL', m))
        self.genuine_sent += 1
        self.to['sim'] += 1

    def pace(self, lc, sent):
        """Pauses the sim while the run is ahead of the blast's schedule, resumes it when the
        blast has caught up (or the pause is PAUSE_MAX_S old)."""
        if self.signer is None:
            return
        due_at = PACE_START + sent * (PACE_END - PACE_START) / N_BLAST
        ahead = self.answered - due_at
        if self.paused_at is None:
            if ahead > AHEAD and self.answered > self.resumed_from:
                self.control(lc, hc.sim_control_t.CMD_PAUSE)
                self.paused_at = time.monotonic()
                self.pauses += 1
        elif ahead <= AHEAD / 2 or time.monotonic() - self.paused_at > PAUSE_MAX_S:
            if ahead > AHEAD / 2:
                self.resumed_from = self.answered
            self.control(lc, hc.sim_control_t.CMD_RESUME)
            self.paused_at = None

    def run(self):
        lc = None
        try:
            lc = lcm.LCM(f'udpm://{GROUP}:{self.port}?ttl=0')
            if not self.go.wait(120):
                return
            if self.genuine:
                ch, payload = self.genuine
                lc.publish(ch, payload)
                self.genuine_sent += 1
                time.sleep(0.05)
            self.t_start = time.monotonic()
            if self.genuine:
                self.to['sim'] += 1
            for i in range(0, N_BLAST, BATCH):
                self.pace(lc, i)
                last_progress = time.monotonic()
                seen = dict(self.counted, log=self.log.n if self.log else 0)
                def behind():
                    if any(self.to[p] - self.counted[p] > WINDOW for p in self.to):
                        return True
                    return (self.log is not None and
                            sum(self.to.values()) - self.log.count() > WINDOW + LOG_SLACK)
                while behind():
                    self.waits += 1
                    time.sleep(0.002)
                    self.pace(lc, i)
                    now_seen = dict(self.counted, log=self.log.n if self.log else 0)
                    if now_seen != seen:
                        last_progress, seen = time.monotonic(), now_seen
                    if time.monotonic() - last_progress > STALL_S:
                        raise RuntimeError(f'the receivers stopped counting: sent {self.to}, '
                                           f'counted {self.counted}')
                for ch, payload, why in self.msgs[i:i + BATCH]:
                    lc.publish(ch, payload)
                    d = self.sent.setdefault(ch, {})
                    d[why] = d.get(why, 0) + 1
                    self.to[RECEIVER[ch]] += 1
            self.t_end = time.monotonic()
        except Exception as e:   # reported by the test
            self.error = e
        finally:
            if lc is not None and self.paused_at is not None:   # never leave the run paused
                self.control(lc, hc.sim_control_t.CMD_RESUME)
                self.paused_at = None


class Signed(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix='hc-signed-')
        cls.key_path = os.path.join(cls.tmp, 'bus.key')
        cls.env = dict(os.environ, HC_BUS_KEY=cls.key_path)
        signing.create_key(cls.key_path)
        cls.key = signing.load_key(cls.key_path)
        other = os.path.join(cls.tmp, 'other.key')
        while True:      # another key with another id (1 in 255 share it)
            if os.path.exists(other):
                os.unlink(other)
            signing.create_key(other)
            cls.other = signing.load_key(other)
            if cls.other.id != cls.key.id:
                break

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def start(self, name, scenario, port):
        outdir = os.path.join(itutil.IT_DIR, name)
        argv = [itutil.PY, itutil.RUN, *scenario, f'lcm_port={port}', '--out', outdir, '-q',
                '--no-plot']
        p = subprocess.Popen(argv, cwd=itutil.ROOT, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=self.env)
        return p, outdir

    def watch_run(self, name, scenario, on_command=None, on_wrist=None, counted=None,
                  timeout=300, on_idle=None):
        """Runs scenario on a fresh port while a watcher handles the bus; on_command(port,
        message count) on each ARM_COMMAND, on_wrist(raw payload) on each WRIST_CONFIG; the
        signed messages each process has counted so far go into counted (a dict)."""
        itutil.lo_route()
        port, fd = runner.pick_port()
        try:
            watch = lcm.LCM(f'udpm://{GROUP}:{port}?ttl=0')
            seen = {'cmd': 0, 'last_cmd_t': None}

            def cmd(ch, data):
                seen['cmd'] += 1
                seen['last_cmd_t'] = time.monotonic()
                if on_command:
                    on_command(port, seen['cmd'], data)
            watch.subscribe('ARM_COMMAND', cmd)
            if on_wrist:
                watch.subscribe('WRIST_CONFIG', lambda ch, data: on_wrist(bytes(data)))
            if counted is not None:
                def status(name_, cls):
                    def f(ch, data):
                        m = cls.decode(data)
                        counted[name_] = max(counted[name_], int(m.signed_accepted)
                                             + sum(int(x) for x in m.signed_rejected))
                    return f
                watch.subscribe('CONTROLLER_STATUS', status('firmware', hc.controller_status_t))
                watch.subscribe('SIM_STATUS', status('sim', hc.sim_status_t))
            p, outdir = self.start(name, scenario, port)
            out = []
            reader = threading.Thread(target=lambda: out.append(p.communicate(timeout=timeout)))
            reader.start()
            while reader.is_alive():
                watch.handle_timeout(20)
                if on_idle:
                    on_idle()
            return itutil.Run(p.returncode, out[0][0], out[0][1], outdir, 0.0), seen
        finally:
            os.close(fd)

    # -- 1 ------------------------------------------------------------------------------
    def test_1e5_forged_or_replayed_accepted_none_counted_all_result_unchanged(self):
        scenario = ('free_space', 'clock=lockstep', *FLOOD_KEYS)
        clean, _ = self.watch_run('signed_clean', scenario)
        self.assertEqual(clean.rc, 0, clean.describe())

        f = Forger(self.key, self.other)
        none = hc.sim_control_t()
        none.command, none.scenario = hc.sim_control_t.CMD_NONE, 'genuine'
        genuine = f.signer.encode('SIM_CONTROL', none)
        plan = [('SIM_CONTROL', v) for v in f.kinds('SIM_CONTROL', _quit(), genuine).values()]
        plan += [('OPERATOR_STOP', v) for v in f.kinds('OPERATOR_STOP', _stop()).values()]
        blast = Blaster(None, plan, genuine=('SIM_CONTROL', genuine), signer=f.signer)
        blast.log = LogCounter(os.path.join(itutil.IT_DIR, 'signed_attacked', 'run.lcmlog'),
                               ('SIM_CONTROL', 'OPERATOR_STOP'))

        def on_command(port, n, data):
            blast.answered = max(blast.answered, hc.arm_command_t.decode(data).state_seq)
            if n == 200 and not blast.is_alive():
                blast.port = port
                blast.start()
                blast.go.set()
        drops0 = _udp_rcvbuf_errors()
        hit, seen = self.watch_run('signed_attacked', scenario, on_command=on_command,
                                   counted=blast.counted)
        drops = _udp_rcvbuf_errors() - drops0
        blast.join(5)
        self.assertIsNone(blast.error)
        self.assertIsNotNone(blast.t_end, 'the blast did not finish')
        print(f'\nsigned: {N_BLAST} messages in {blast.t_end - blast.t_start:.2f} s; kernel UDP '
              f'receive-buffer drops meanwhile (whole host) {drops}', file=sys.stderr)
        self.assertEqual(hit.rc, 0, hit.describe())
        self.assertLess(blast.t_end, seen['last_cmd_t'],
                        'the run ended before the blast did: the messages did not all meet a '
                        'running firmware and sim')
        total = sum(sum(d.values()) for d in blast.sent.values())
        self.assertEqual(total, N_BLAST)
        rate = total / (blast.t_end - blast.t_start)
        print(f'\nsigned: {total} forged/replayed messages in {blast.t_end - blast.t_start:.2f} s '
              f'({rate:.0f}/s, {blast.waits} flow-control waits of 2 ms, the run paused '
              f'{blast.pauses} time(s) for the blast to catch up); kernel UDP '
              f'receive-buffer drops meanwhile (whole host) {drops}; sent {blast.sent}',
              file=sys.stderr)

        s, c = hit.summary, clean.summary
        sm = s['signed_messages']
        # not one accepted: the firmware none, the sim only the genuine CMD_NONE and the
        # pacing's genuine pauses and resumes
        self.assertEqual(sm['firmware']['accepted'], 0, sm)
        self.assertEqual(sm['sim']['accepted'], blast.genuine_sent, sm)
        # every one counted, under the reason of its kind
        for proc, ch in (('firmware', 'OPERATOR_STOP'), ('sim', 'SIM_CONTROL')):
            want = {r: blast.sent[ch].get(r, 0) for r in signing.REASONS}
            self.assertEqual(sm[proc]['rejected'], want,
                             f'{proc} ({ch}): counted {sm[proc]["rejected"]}, sent {want}; '
                             f'kernel drops {drops}')
        self.assertEqual(c['signed_messages']['sim']['accepted'], 0)
        # the run's result unchanged
        for k in ('ok', 'failures', 'expect_met', 'mode_final', 'safe_stops', 'stop_reason',
                  'sim_status', 'states_received', 'states_rejected', 'messages_match',
                  'exit_codes', 'tracking_rms_rad', 'max_tracking_err_rad'):
            self.assertEqual(s.get(k), c.get(k), f'{k}: attacked {s.get(k)!r}, clean {c.get(k)!r}')
        self.assertTrue(s['ok'], hit.describe())
        for ch in ('ARM_STATE', 'ARM_COMMAND'):   # a lockstep re-send repeats a payload
            pa, pc = _dedup(_payloads(hit.outdir, ch)), _dedup(_payloads(clean.outdir, ch))
            self.assertEqual(len(pa), len(pc), ch)
            diff = [i for i, (x, y) in enumerate(zip(pa, pc)) if x != y]
            self.assertEqual(diff[:5], [], f'{ch}: {len(diff)} payloads differ')
        with open(os.path.join(hit.outdir, 'firmware.log')) as fh:
            fw = fh.read()
        self.assertIn('OPERATOR_STOP: rejected a', fw)
        self.assertNotIn('operator stop accepted', fw)
        self.assertIn(f"signed OPERATOR_STOP: 0 accepted (0 stop(s)), "
                      f"{sum(blast.sent['OPERATOR_STOP'].values())} rejected", fw)

    # -- 2 ------------------------------------------------------------------------------
    def test_wrist_config_forgeries_and_replays_rejected(self):
        f = Forger(self.key, self.other)
        captured = []       # the firmware's genuine WRIST_CONFIG payloads, as they pass
        bad = hc.wrist_config_t()
        bad.n, bad.seq = 6, 99
        bad.own = [1.0] * 6     # far from the design: accepted, it would spoil the identification
        plan = [('WRIST_CONFIG', v) for v in f.kinds('WRIST_CONFIG', bad).values()]
        sent = {}
        state = {'done': False}

        def on_command(port, n, data):
            if n % 25 or state['done'] or len(captured) < 3:
                return
            if 'lc' not in state:
                state['lc'] = lcm.LCM(f'udpm://{GROUP}:{port}?ttl=0')
            lc = state['lc']
            for ch, (make, why) in plan + [('WRIST_CONFIG', (lambda: captured[-2], 'replay'))]:
                for _ in range(20):
                    lc.publish(ch, make())
                    sent[why] = sent.get(why, 0) + 1
            if sum(sent.values()) >= 2500:
                state['done'] = True
        def on_wrist(p):
            """Keeps the firmware's own messages: a valid MAC and a counter above every one
            kept so far (our stale forgeries and replays fail the one or the other)."""
            c = int.from_bytes(p[-24:-16], 'big', signed=True)
            if signing.verify(self.key, 'WRIST_CONFIG', p) and (not captured or c > state['c']):
                captured.append(p)
                state['c'] = c
        r, _ = self.watch_run('signed_wrist', ('wrist_identify', 'clock=lockstep', 'duration=3'),
                              on_command=on_command, on_wrist=on_wrist)
        self.assertEqual(r.rc, 0, r.describe())
        self.assertTrue(state['done'], f'only {sum(sent.values())} sent during the run')
        s = r.summary
        self.assertTrue(s['ok'] and s['expect_met'], r.describe())
        sm = s['signed_messages']['sim']
        self.assertEqual(sm['rejected'], {k: sent.get(k, 0) for k in signing.REASONS}, sm)
        # the firmware's own messages in the log (the watcher's 30-message queue drops some)
        genuine, last = [], None
        for p in _payloads(r.outdir, 'WRIST_CONFIG'):
            c = int.from_bytes(p[-24:-16], 'big', signed=True)
            if signing.verify(self.key, 'WRIST_CONFIG', p) and (last is None or c > last):
                genuine.append(p)
                last = c
        self.assertLessEqual(sm['accepted'], len(genuine))
        self.assertGreater(sm['accepted'], 0)
        print(f'\nsigned: WRIST_CONFIG {sum(sent.values())} forged/replayed, sim rejected '
              f'{sm["rejected"]}, accepted {sm["accepted"]} (genuine seen {len(genuine)})',
              file=sys.stderr)

    # -- 3 ------------------------------------------------------------------------------
    def test_genuine_operator_stop_stops_and_brakes_forged_does_not(self):
        state = {}

        def on_command(port, n, data):
            if n == 1000 and 'forged' not in state:       # t = 1 s: forged (another key)
                lc = lcm.LCM(f'udpm://{GROUP}:{port}?ttl=0')
                lc.publish('OPERATOR_STOP', signing.Signer(self.other).encode('OPERATOR_STOP',
                                                                                _stop()))
                state['forged'] = port
            if n == 1250 and 'stopped' not in state:      # t = 1.25 s, mid-segment: genuine
                m = hc.arm_command_t.decode(data)
                state['mode_before'] = m.mode
                lc = lcm.LCM(f'udpm://{GROUP}:{port}?ttl=0')
                lc.publish('OPERATOR_STOP', signing.Signer(self.key).encode('OPERATOR_STOP',
                                                                              _stop()))
                state['stopped'] = 1
            if n == 1300 and 'genuine' not in state:      # then the CLI: a second, latched stop
                # The run waits for the CLI (a Python process that takes seconds to start on
                # a loaded machine): the sim is paused (a genuine signed CMD_PAUSE) until
                # tools/simctl has exited and the firmware has counted its stop, then resumed
                state['lc'] = lcm.LCM(f'udpm://{GROUP}:{port}?ttl=0')
                state['signer'] = signing.Signer(self.key)
                control(hc.sim_control_t.CMD_PAUSE)
                state['genuine'] = subprocess.Popen(
                    [itutil.PY, SIMCTL, 'stop', '--port', str(port)], cwd=itutil.ROOT,
                    env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

        def control(command):
            m = hc.sim_control_t()
            m.command, m.scenario = command, 'test'
            state['lc'].publish('SIM_CONTROL', state['signer'].encode('SIM_CONTROL', m))

        def on_idle():
            p = state.get('genuine')
            if p is None or 'resumed' in state or p.poll() is None:
                return
            # the firmware counted the CLI's stop (its live CONTROLLER_STATUS), or the CLI
            # failed (the test then fails on the counts): go on
            if counted['firmware'] >= 3 or p.returncode != 0:
                control(hc.sim_control_t.CMD_RESUME)
                state['resumed'] = 1
        counted = {'firmware': 0, 'sim': 0}
        # the stop lands at a wall time, a few hundred ms of plant time after t = 2 s; the 10 s
        # watchdog (its maximum) outlasts the pause while tools/simctl starts
        r, _ = self.watch_run('signed_stop', ('free_space', 'clock=lockstep',
                                              'expect=SAFE_STOP:OPERATOR',
                                              'state_timeout_ms=10000'),
                              on_command=on_command, counted=counted, on_idle=on_idle)
        self.assertIn('genuine', state, r.describe())
        out, err = state['genuine'].communicate(timeout=30)
        self.assertEqual(r.rc, 0, r.describe())
        s = r.summary
        self.assertEqual(state['mode_before'], 1, 'the forged stop stopped the arm (mode at 1.25 s '
                         f'{state["mode_before"]}, 1 = TRACKING)')
        self.assertEqual((s['mode_final'], s['stop_reason']), ('SAFE_STOP', 'OPERATOR'), s)
        self.assertEqual(s['safe_stops'], 1)
        self.assertTrue(s['expect_met'] and s['ok'], r.describe())
        fw = s['signed_messages']['firmware']
        self.assertEqual(fw['accepted'], 2, fw)         # ours and tools/simctl's
        self.assertEqual(fw['rejected']['key_id'], 1, fw)
        self.assertEqual(s['drive_brake_cause'], 'REQUEST', s)
        self.assertIsNotNone(s['rest_after_stop_s'], 'the arm was not at rest by the end')
        self.assertGreater(s['drive_brake_engaged_s'], 1.249)
        self.assertEqual(s['drive_brake_episodes'], 1)
        self.assertGreater(abs(s['drive_rate_at_brake_rad_s'][0]), 0.05, 'the arm was not moving')
        self.assertIn('simctl: stop sent', out + err)
        print(f'\nsigned: {out.strip()}', file=sys.stderr)
        print(f"\nsigned: operator stop: braking from t = {s['drive_brake_engaged_s']:.3f} s at "
              f"{s['drive_rate_at_brake_rad_s']} rad/s, at rest {s['rest_after_stop_s']:.3f} s "
              f"later", file=sys.stderr)

    # -- 4 ------------------------------------------------------------------------------
    def test_bad_key_file_is_a_clear_error(self):
        bad = os.path.join(self.tmp, 'bad.key')
        cases = [(b'x' * 32, 0o644, 'mode 0644'), (b'x' * 31, 0o600, '31 bytes; expected exactly 32')]
        for data, mode, text in cases:
            with open(bad, 'wb') as fh:
                fh.write(data)
            os.chmod(bad, mode)
            env = dict(os.environ, HC_BUS_KEY=bad)
            p = subprocess.run([itutil.PY, itutil.RUN, 'free_space', 'clock=lockstep',
                                'duration=0.1', '--out', os.path.join(itutil.IT_DIR, 'signed_bad'),
                                '-q', '--no-plot'], cwd=itutil.ROOT, env=env,
                               capture_output=True, text=True, timeout=60)
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn(text, p.stderr)
            self.assertIn('nothing started', p.stderr)
            fwb = os.environ.get('HC_FIRMWARE_BIN') or os.path.join(itutil.ROOT, 'build', 'bin',
                                                                      'firmware')
            p = subprocess.run([*fwb.split(), '--waypoints', '0,1.2,0', '--bus-key', bad,
                                '--lcm-url', 'udpm://239.255.76.67:17998?ttl=0'],
                               capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 2, p.stderr)
            self.assertIn(f'firmware: --bus-key: bus key {bad}: ', p.stderr)
            self.assertIn(text, p.stderr)
            simb = os.environ.get('HC_SIM_BIN') or os.path.join(itutil.ROOT, 'build', 'bin', 'sim')
            p = subprocess.run([*simb.split(), '--bus-key', bad, '--duration', '0.01',
                                '--lcm-url', 'udpm://239.255.76.67:17998?ttl=0'],
                               capture_output=True, text=True, timeout=30)
            self.assertEqual(p.returncode, 1, p.stderr)
            self.assertIn('sim: --bus-key', p.stderr)
            self.assertIn(text, p.stderr)
        p = subprocess.run([itutil.PY, SIMCTL, 'stop', '--port', '17998', '--bus-key', bad],
                           cwd=itutil.ROOT, capture_output=True, text=True, timeout=30)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn('31 bytes', p.stderr)


def _dedup(payloads):
    """Without consecutive repeats (a lockstep re-send of a state, and its re-published answer)."""
    return [p for i, p in enumerate(payloads) if i == 0 or p != payloads[i - 1]]


def _payloads(outdir, channel):
    log = lcm.EventLog(os.path.join(outdir, 'run.lcmlog'), 'r')
    out = [bytes(ev.data) for ev in log if ev.channel == channel]
    log.close()
    return out


if __name__ == '__main__':
    unittest.main()
