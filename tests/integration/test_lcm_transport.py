"""LCM transport robustness: crafted UDP packets at the running firmware and sim, on the run's
own multicast group and port (udpm://239.255.76.67:PORT?ttl=0, routed via lo), while a lockstep
scenario runs. LCM 1.5.3 udpm wire format (lcm/udpm_util.h): a short message is
'LC02' magic, u32 seqno, the channel NUL-terminated, the payload; a fragment of a long one is
'LC03' magic, u32 seqno, u32 msg_size, u32 fragment_offset, u16 fragment_no,
u16 fragments_in_msg, then (fragment 0 only) the channel NUL-terminated, then its bytes.

Sent: truncated headers, bad magic, an unterminated / over-long channel name, fragments out of
order, duplicated fragments, an oversized msg_size, a fragment beyond the message, and the
fragment-offset wrap of lcm-proj/lcm pull request #628 (fragment_offset 0xFFFFFFF0 + 32 bytes
wraps the uint32 bounds check; Debian's liblcm 1.3.1 receiver writes 4 GiB past its buffer),
each on the channels the processes consume (ARM_STATE, ARM_COMMAND, SIM_CONTROL), so their
fragment buffers really are created. None of them is a complete message, so none may reach a
handler or the log.

Checked against a clean run of the same scenario: both processes ran to the end (exit 0, sim
DONE, final statuses), the same verdict, not one malformed or rejected message counted, and the
logged ARM_COMMAND and ARM_STATE payloads byte for byte the same (lockstep is deterministic).
Traffic stays on this host: group 239.255.76.67, TTL 0, multicast loop on, sent from 127.0.0.1."""
import os
import socket
import struct
import subprocess
import sys
import threading
import time
import unittest

import itutil

sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))
import lcm  # noqa: E402
from hctools import runner, use_generated_types  # noqa: E402

arm_command_t = use_generated_types().arm_command_t

GROUP = '239.255.76.67'
SHORT, LONG = 0x4c433032, 0x4c433033
SCENARIO = ('free_space', 'duration=3', 'expect=NO_SAFE_STOP')
CHANNELS = (b'ARM_STATE', b'ARM_COMMAND', b'SIM_CONTROL')


def _frag(seq, size, off, no, n, body):
    return struct.pack('>IIIIHH', LONG, seq, size, off, no, n) + body


def attack_packets(seq):
    """One round of crafted packets, seqnos from seq on; (packets, next seq). None of them
    completes a message in LCM 1.5.3's reassembly (every fragmented message lacks a fragment
    that was never sent)."""
    p = []
    p += [b'', b'L', b'LC0', struct.pack('>I', SHORT), struct.pack('>I', SHORT) + b'\x00\x00\x01',
          struct.pack('>II', LONG, seq), struct.pack('>IIIIH', LONG, seq, 100, 0, 0)]  # truncated
    for ch in CHANNELS:
        seq += 1
        p.append(struct.pack('>II', 0x58433032, seq) + ch + b'\0' + b'\x00' * 40)   # bad magic
        p.append(struct.pack('>II', 0x4c433034, seq) + ch + b'\0' + b'\x00' * 40)
        p.append(struct.pack('>II', SHORT, seq) + b'X' * 300)        # channel longer than 63 bytes
        seq += 1                                                      # and never NUL-terminated
        # out of order: fragment 2 of 3, then fragment 0; fragment 1 never comes
        p.append(_frag(seq, 3000, 2000, 2, 3, b'C' * 1000))
        p.append(_frag(seq, 3000, 0, 0, 3, ch + b'\0' + b'A' * 1000))
        seq += 1
        # duplicated: fragment 0 of 3 twice; fragments 1 and 2 never come. (liblcm 1.5.3 counts
        # a duplicate towards completion: fragment 0 three times would deliver the message with
        # the rest of its buffer uninitialised; the HAL decoders would then see it.)
        for _ in range(2):
            p.append(_frag(seq, 3000, 0, 0, 3, ch + b'\0' + b'A' * 900))
        seq += 1
        # PR #628: fragment_offset near UINT32_MAX, 32 bytes: offset + size wraps to 0x10
        p.append(_frag(seq, 1024, 0, 0, 2, ch + b'\0' + b'A' * 100))
        p.append(_frag(seq, 1024, 0xFFFFFFF0, 1, 2, b'W' * 32))
        seq += 1
        p.append(_frag(seq, 1024, 0, 0, 2, ch + b'\0' + b'A' * 100))
        p.append(_frag(seq, 1024, 2000, 1, 2, b'F' * 100))           # beyond the message
        seq += 1
        p.append(_frag(seq, 0xFFFFFFFF, 0, 0, 2, ch + b'\0' + b'A' * 100))   # huge msg_size
        seq += 1
        p.append(_frag(seq, 1024, 0, 0, 0, ch + b'\0' + b'A' * 100))   # zero fragments in msg
        seq += 1
        p.append(_frag(seq, 200, 0, 0, 2, ch + b'\0' + b'A' * 300))    # fragment 0 beyond size
    return p, seq + 1


class Attacker:
    """Sends attack rounds to the group on port from one socket (liblcm keys fragment buffers by
    sender): loopback only, TTL 0. Paced by the run, not the wall clock: pace(state_seq), called
    on each ARM_COMMAND the test sees, sends one round per EVERY states the firmware has
    answered (catching up on answers the watcher's queue dropped), so however slowly a loaded
    machine runs the scenario, the rounds meet a running firmware and sim."""
    EVERY = 50

    def __init__(self, port):
        self.port = port
        self.sent, self.rounds, self.times = 0, 0, []
        self.seq = 1
        self.s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        self.s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
        self.s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton('127.0.0.1'))
        self.s.bind(('127.0.0.1', 0))

    def pace(self, state_seq):
        while self.rounds < (state_seq + self.EVERY // 2) // self.EVERY:
            pkts, self.seq = attack_packets(self.seq)
            for b in pkts:
                self.s.sendto(b, (GROUP, self.port))
            self.sent += len(pkts)
            self.rounds += 1
            self.times.append(time.time())      # the recorder's clock (lcm-logger's timestamps)

    def close(self):
        self.s.close()


def payloads(outdir, channel):
    log = lcm.EventLog(os.path.join(outdir, 'run.lcmlog'), 'r')
    out = [bytes(ev.data) for ev in log if ev.channel == channel]
    log.close()
    return out


class LcmTransport(unittest.TestCase):

    def run_scenario(self, name, attack):
        itutil.lo_route()
        port, fd = runner.pick_port()
        try:
            outdir = os.path.join(itutil.IT_DIR, name)
            argv = [itutil.PY, itutil.RUN, *SCENARIO, 'clock=lockstep', f'lcm_port={port}',
                    '--out', outdir, '-q', '--no-plot']
            watch = lcm.LCM(f'udpm://{GROUP}:{port}?ttl=0')    # when the firmware answers
            answers = []
            atk = Attacker(port) if attack else None

            def on_command(ch, d):
                answers.append(time.monotonic())
                if atk:
                    atk.pace(arm_command_t.decode(d).state_seq)
            watch.subscribe('ARM_COMMAND', on_command)
            p = subprocess.Popen(argv, cwd=itutil.ROOT, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
            reader = threading.Thread(target=lambda: self._out.append(p.communicate(timeout=150)))
            self._out = []
            reader.start()
            while reader.is_alive():
                watch.handle_timeout(20)
            if atk:
                atk.close()
            out, err = self._out[0]
            return itutil.Run(p.returncode, out, err, outdir, 0.0), atk, answers
        finally:
            os.close(fd)

    def test_crafted_packets_change_nothing(self):
        clean, _, _ = self.run_scenario('transport_clean', attack=False)
        self.assertEqual(clean.rc, 0, clean.describe())
        hit, atk, answers = self.run_scenario('transport_attacked', attack=True)
        self.assertEqual(hit.rc, 0, hit.describe())
        # the attack overlapped the run: rounds sent between the first and the last ARM_COMMAND
        # the run's recorder logged (its receive time stamps: when the firmware was really
        # answering; the test's watcher may lag behind the run and drop answers on a loaded
        # machine, then catches up in one burst, so its own times are no measure). One round
        # per 50 answered states of the 3000: 59 or 60 in all; at least half of them must have
        # met the running processes (a watcher lagging more than 1,500 states behind a lockstep
        # run would be needed to miss that: one run of five under load had its last 11 rounds in
        # such a burst, counted against the watcher's times)
        self.assertTrue(answers, 'no ARM_COMMAND seen')
        log = lcm.EventLog(os.path.join(hit.outdir, 'run.lcmlog'), 'r')
        stamps = [ev.timestamp / 1e6 for ev in log if ev.channel == 'ARM_COMMAND']
        log.close()
        during = [t for t in atk.times if stamps[0] <= t <= stamps[-1]]
        self.assertGreaterEqual(len(during), 30, f'{len(during)} of {atk.rounds} attack rounds '
                                f'while the firmware answered')
        print(f'\ntransport: {atk.sent} crafted packets in {atk.rounds} rounds, '
              f'{len(during)} rounds while the firmware answered', file=sys.stderr)
        s, c = hit.summary, clean.summary
        for k in ('ok', 'failures', 'expect_met', 'mode_final', 'safe_stops', 'sim_status',
                  'states_received', 'states_rejected', 'messages_match',
                  'commands_answering_a_state', 'exit_codes'):
            self.assertEqual(s[k], c[k], f'{k}: attacked {s[k]!r}, clean {c[k]!r}')
        # the status channels publish at a wall-clock rate: their counts follow the wall time
        for ch in ('ARM_STATE', 'ARM_COMMAND'):
            self.assertEqual(s['messages_published'][ch], c['messages_published'][ch], ch)
            self.assertEqual(s['messages_logged'][ch], c['messages_logged'][ch], ch)
        self.assertEqual(set(s['messages_logged']), set(c['messages_logged']),
                         'a crafted packet was delivered on some channel')
        self.assertTrue(s['ok'] and s['final_controller_status'] and s['final_sim_status'])
        self.assertEqual(s['states_rejected'], 0)
        with open(os.path.join(hit.outdir, 'sim.log')) as fh:
            self.assertIn('0 rejected (0 malformed)', fh.read())
        for ch in ('ARM_COMMAND', 'ARM_STATE'):
            a, b = payloads(hit.outdir, ch), payloads(clean.outdir, ch)
            self.assertEqual(len(a), len(b), ch)
            diff = [i for i, (x, y) in enumerate(zip(a, b)) if x != y]
            self.assertEqual(diff[:5], [], f'{ch}: {len(diff)} payloads differ')


if __name__ == '__main__':
    unittest.main()
