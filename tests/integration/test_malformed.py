"""Malformed LCM payloads (another type's fingerprint, truncated) on the channels the firmware
and the sim consume: dropped before they reach the control code, counted in the status
messages, described once on stderr; neither process crashes, and none of them makes the
firmware tick or publish a torque. SIM_CONTROL is signed (docs/signing.md): its malformed
payloads here carry a valid signature over their bad bytes, so they pass the signature check
and meet the decoder's own guard (sim/sim_wire.h); unsigned ones are test_signed.py's."""
import os
import tempfile
import signal
import subprocess
import sys
import time
import unittest

import itutil

sys.path.insert(0, os.path.join(itutil.ROOT, 'build', 'gen', 'python'))
sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))

import lcm  # noqa: E402
from hc import (arm_command_t, arm_state_t, controller_status_t, sim_control_t,  # noqa: E402
                sim_status_t)
from hctools import runner, signing  # noqa: E402

_KEY_DIR = tempfile.TemporaryDirectory(prefix='hc-malformed-')
KEY_PATH = os.path.join(_KEY_DIR.name, 'bus.key')
signing.create_key(KEY_PATH)
KEY = signing.load_key(KEY_PATH)


def _signed(channel, payload):
    """payload + a 25-byte trailer, signed: a valid signature over whatever payload is."""
    return signing.seal(KEY, channel, bytes(payload) + bytes(signing.TRAILER_LEN),
                        signing.Signer(KEY).next_counter())

FW = os.path.join(itutil.ROOT, 'build', 'bin', 'firmware')
SIM = os.path.join(itutil.ROOT, 'build', 'bin', 'sim')
WAIT_S = 10.0     # generous upper bound for each expected message (no timing is asserted)


def _state(seq):
    m = arm_state_t()
    m.utime, m.seq = seq * 1000, seq
    m.theta, m.theta_dot = [0.0, 1.2], [0.0, 0.0]
    m.wrench, m.tau_applied, m.endpoint = [0.0] * 6, [0.0, 0.0], [0.0, 0.0]
    return m


class Bus:
    def __init__(self, port_fd_holder):
        self.port, self.fd = runner.pick_port()
        port_fd_holder.append(self.fd)
        self.url = f'udpm://239.255.76.67:{self.port}?ttl=0'
        self.lc = lcm.LCM(self.url)
        self.got = {}

    def listen(self, channel, cls):
        self.got[channel] = []
        self.lc.subscribe(channel, lambda ch, data: self.got[ch].append(cls.decode(data)))

    def until(self, pred, seconds=WAIT_S):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.lc.handle_timeout(20)
            if pred():
                return True
        return False


class FirmwareDropsMalformedState(unittest.TestCase):

    def setUp(self):
        itutil.lo_route()
        self.fds = []
        self.bus = Bus(self.fds)
        self.bus.listen('ARM_COMMAND', arm_command_t)
        self.bus.listen('CONTROLLER_STATUS', controller_status_t)
        os.makedirs(itutil.IT_DIR, exist_ok=True)
        self.err = open(os.path.join(itutil.IT_DIR, 'malformed_firmware.log'), 'w+')
        self.p = subprocess.Popen([FW, '--lcm-url', self.bus.url, '--clock', 'lockstep',
                                   '--waypoints', '0,1.2,0', '--state-timeout-ms', '10000',
                                   '--bus-key', KEY_PATH],
                                  stdout=self.err, stderr=subprocess.STDOUT)

    def tearDown(self):
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait()
        self.err.close()
        for fd in self.fds:
            os.close(fd)

    def test_wrong_fingerprint_and_truncated_state_are_counted_not_ticked(self):
        b = self.bus
        self.assertTrue(b.until(lambda: b.got['CONTROLLER_STATUS']), 'firmware not up')
        good = _state(0).encode()
        b.lc.publish('ARM_STATE', sim_control_t().encode())   # another type's fingerprint
        b.lc.publish('ARM_STATE', good[:len(good) - 9])        # truncated
        b.lc.publish('ARM_STATE', b'\x00' * 3)                 # shorter than a fingerprint
        self.assertTrue(b.until(lambda: any(s.states_rejected == 3
                                            for s in b.got['CONTROLLER_STATUS'])),
                        'the malformed states were not counted')
        seen = [s for s in b.got['CONTROLLER_STATUS'] if s.states_rejected == 3][0]
        self.assertEqual(seen.tick, 0, 'a malformed message made the loop tick')
        self.assertEqual(seen.states_received, 0)
        self.assertEqual(b.got['ARM_COMMAND'], [], 'a command answered a malformed state')
        b.lc.publish('ARM_STATE', good)                        # then one valid state
        self.assertTrue(b.until(lambda: any(c.state_seq == 0 for c in b.got['ARM_COMMAND'])),
                        'no answer to the valid state')
        self.p.send_signal(signal.SIGINT)
        self.assertTrue(b.until(lambda: any(s.is_final for s in b.got['CONTROLLER_STATUS'])))
        self.assertEqual(self.p.wait(WAIT_S), 0)
        fin = [s for s in b.got['CONTROLLER_STATUS'] if s.is_final][-1]
        self.assertEqual(fin.states_received, 1)
        self.assertEqual(fin.states_rejected, 3)
        self.assertEqual([c.state_seq for c in b.got['ARM_COMMAND']][:1], [0])
        self.err.seek(0)
        text = self.err.read()
        self.assertEqual(text.count('not a valid hc.arm_state_t'), 1, text)
        self.assertIn('3 rejected (3 malformed)', text)


class SimDropsMalformedCommandAndControl(unittest.TestCase):

    def setUp(self):
        itutil.lo_route()
        self.fds = []
        self.bus = Bus(self.fds)
        self.bus.listen('ARM_STATE', arm_state_t)
        self.bus.listen('SIM_STATUS', sim_status_t)
        os.makedirs(itutil.IT_DIR, exist_ok=True)
        self.out = open(os.path.join(itutil.IT_DIR, 'malformed_sim.log'), 'w+')
        self.p = subprocess.Popen([SIM, '--lcm-url', self.bus.url, '--clock', 'lockstep',
                                   '--duration', '5', '--bus-key', KEY_PATH], stdout=self.out,
                                  stderr=subprocess.STDOUT)

    def tearDown(self):
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait()
        self.out.close()
        for fd in self.fds:
            os.close(fd)

    def test_garbage_is_no_answer_and_no_control_and_is_counted(self):
        b = self.bus
        self.assertTrue(b.until(lambda: b.got['ARM_STATE']), 'sim not up')
        cmd = arm_command_t()
        cmd.state_seq = 0
        enc = cmd.encode()
        b.lc.publish('ARM_COMMAND', enc[:-1])                     # truncated answer to seq 0
        b.lc.publish('ARM_COMMAND', arm_state_t().encode())       # wrong type
        quit_ = sim_control_t()
        quit_.command, quit_.scenario = sim_control_t.CMD_QUIT, 'x' * 100
        body = quit_.encode()[:-signing.TRAILER_LEN]              # without its signature
        b.lc.publish('SIM_CONTROL', _signed('SIM_CONTROL', body[:-20]))   # truncated QUIT
        huge = bytearray(body)                                    # a QUIT whose scenario length
        huge[25:29] = (0x7fffffff).to_bytes(4, 'big')             # says 2 GiB: refused before
        b.lc.publish('SIM_CONTROL', _signed('SIM_CONTROL', huge))  # decoding (sim/sim_wire.h)
        long_ = sim_control_t()
        long_.command, long_.scenario = sim_control_t.CMD_QUIT, 'x' * 256   # over the maximum
        b.lc.publish('SIM_CONTROL', _signed('SIM_CONTROL', long_.encode()[:-signing.TRAILER_LEN]))
        b.lc.publish('SIM_CONTROL', quit_.encode())               # an unsigned QUIT: rejected
        # the sim is still waiting for the answer to seq 0: garbage answered nothing
        self.assertFalse(b.until(lambda: any(s.commands_received for s in b.got['SIM_STATUS']),
                                 0.3))
        self.assertIsNone(self.p.poll(), 'sim exited on a malformed message')
        b.lc.publish('SIM_CONTROL', _signed('SIM_CONTROL', body))   # a real, signed QUIT ends it
        self.assertEqual(self.p.wait(WAIT_S), 0)
        b.until(lambda: any(s.is_final for s in b.got['SIM_STATUS']), 2.0)
        fin = [s for s in b.got['SIM_STATUS'] if s.is_final][-1]
        self.assertEqual(fin.commands_rejected, 2)
        self.assertEqual(fin.commands_received, 0)
        self.assertEqual(fin.physics_steps, 0, 'garbage was taken as an answer')
        self.out.seek(0)
        text = self.out.read()
        self.assertEqual(text.count('not a valid hc.arm_command_t'), 1, text)
        self.assertEqual(text.count('not a valid hc.sim_control_t'), 1, text)
        self.assertIn('2 rejected (2 malformed)', text)
        self.assertIn('signed SIM_CONTROL: 4 accepted, 1 rejected: unsigned 1,', text)
        self.assertEqual(list(fin.signed_rejected), [1, 0, 0, 0, 0])


if __name__ == '__main__':
    unittest.main()
