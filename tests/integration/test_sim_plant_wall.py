"""build/bin/sim alone on the bus, answered by this test in lockstep: the command delay as the
plant applies it (tau_applied of each state), the wall as SIM_STATUS and the force sensor report
it, the penetration blow-up (exit 3, final BLOWUP status), the banner and the command line."""
import math
import os
import subprocess
import sys
import time
import unittest

import itutil

sys.path.insert(0, os.path.join(itutil.ROOT, 'build', 'gen', 'python'))
sys.path.insert(0, os.path.join(itutil.ROOT, 'tools'))

import lcm  # noqa: E402
from hc import arm_command_t, arm_state_t, sim_status_t  # noqa: E402
from hctools import runner  # noqa: E402

SIM = os.environ.get('HC_SIM_BIN') or os.path.join(itutil.ROOT, 'build', 'bin', 'sim')
WAIT_S = 20.0
L1, L2 = 0.50, 0.45   # m (docs/interfaces.md)


def jt(th, f):
    """tau = J^T f at theta (the motors push on the environment with f at the end point)."""
    s1, c1 = math.sin(th[0]), math.cos(th[0])
    s13, c13 = math.sin(th[0] + th[1]), math.cos(th[0] + th[1])
    j = [[-L1 * s1 - L2 * s13, -L2 * s13], [L1 * c1 + L2 * c13, L2 * c13]]
    return [j[0][0] * f[0] + j[1][0] * f[1], j[0][1] * f[0] + j[1][1] * f[1]]


class LockstepSim:
    """Starts the sim with flags, answers every ARM_STATE with answer(state) -> tau."""

    def __init__(self, name, flags, answer):
        itutil.lo_route()
        self.port, self.fd = runner.pick_port()
        self.url = f'udpm://239.255.76.67:{self.port}?ttl=0'
        self.lc = lcm.LCM(self.url)
        self.states, self.status = [], []
        self.answer = answer
        self.lc.subscribe('ARM_STATE', self._on_state)
        self.lc.subscribe('SIM_STATUS', lambda ch, d: self.status.append(sim_status_t.decode(d)))
        os.makedirs(itutil.IT_DIR, exist_ok=True)
        self.log_path = os.path.join(itutil.IT_DIR, name + '.log')
        self.out = open(self.log_path, 'w+')
        self.p = subprocess.Popen([SIM, '--lcm-url', self.url, '--clock', 'lockstep', *flags],
                                  stdout=self.out, stderr=subprocess.STDOUT)

    def _on_state(self, ch, data):
        s = arm_state_t.decode(data)
        if self.states and self.states[-1].seq == s.seq:
            return  # a re-send: the answer is already on its way
        self.states.append(s)
        c = arm_command_t()
        c.utime, c.seq, c.state_seq = s.utime, s.seq, s.seq
        c.tau = self.answer(s)
        c.theta_d, c.theta_dot_d = [0.0, 0.0], [0.0, 0.0]
        self.lc.publish('ARM_COMMAND', c.encode())

    def run(self):
        end = time.monotonic() + WAIT_S
        while self.p.poll() is None and time.monotonic() < end:
            self.lc.handle_timeout(20)
        rc = self.p.wait(5)
        t = time.monotonic() + 2.0
        while not any(s.is_final for s in self.status) and time.monotonic() < t:
            self.lc.handle_timeout(20)
        self.out.seek(0)
        self.text = self.out.read()
        self.out.close()
        os.close(self.fd)
        return rc

    def final(self):
        fin = [s for s in self.status if s.is_final]
        return fin[-1] if fin else None


def tau_of(seq):
    """A distinct small torque per state (N m), so each applied torque names its state."""
    return [0.01 * (seq % 97) - 0.3, -0.002 * (seq % 89)]


class CommandDelayOnTheBus(unittest.TestCase):
    """--plant exact (no current lag): state n+1 reports the torque applied during period n,
    which must be the answer to state n - N, zero during the first N periods."""

    def check(self, n_delay):
        sim = LockstepSim(f'delay_{n_delay}', ['--plant', 'exact', '--command-delay',
                                               str(n_delay), '--duration', '0.2'],
                          lambda s: tau_of(s.seq))
        self.assertEqual(sim.run(), 0, sim.text)
        st = sim.states
        self.assertEqual(len(st), 200)
        for s in st[1:]:
            n = s.seq - 1                       # the period this torque was applied in
            want = tau_of(n - n_delay) if n >= n_delay else [0.0, 0.0]
            self.assertEqual(list(s.tau_applied), want, f'state {s.seq}, delay {n_delay}')
        self.assertIn(f'command delay {n_delay} period', sim.text)

    def test_delay_0_applies_the_answer_to_the_same_state(self):
        self.check(0)

    def test_delay_1_applies_the_previous_answer(self):
        self.check(1)

    def test_delay_3(self):
        self.check(3)


class WallOnTheBus(unittest.TestCase):
    """A wall at the start's end point; the 'controller' pushes with constant torques J^T F."""

    def push(self, name, flags, force, duration):
        th0 = [0.3, 1.83]
        x0 = L1 * math.cos(th0[0]) + L2 * math.cos(th0[0] + th0[1])
        tau = jt(th0, [force, 0.0])
        sim = LockstepSim(name, ['--plant', 'exact', '--theta0', f'{th0[0]},{th0[1]}',
                                 '--wall-x', repr(x0), '--duration', str(duration), *flags],
                          lambda s: tau)
        return sim, sim.run()

    def test_settled_push_reads_minus_f_and_status_has_the_contact(self):
        sim, rc = self.push('wall_push', [], 20.0, 1.0)
        self.assertEqual(rc, 0, sim.text)
        fin = sim.final()
        self.assertIsNotNone(fin)
        last = sim.states[-1]
        print(f"\n    wall: wrench x {last.wrench[0]:.4f} N, contact force {fin.contact_force:.4f} N,"
              f" max penetration {fin.max_penetration:.3e} m, {fin.contact_steps} contact steps",
              end=' ')
        self.assertAlmostEqual(last.wrench[0], -20.0, delta=0.05)
        self.assertAlmostEqual(fin.contact_force, 20.0, delta=0.05)
        self.assertGreater(fin.max_penetration, 1.0e-4)    # the first push overshoots F/K
        self.assertLess(fin.max_penetration, 2.0e-4)       # but by less than 2 F/K
        self.assertGreater(fin.contact_steps, 9990)
        self.assertIn('wall at end-point x', sim.text)
        self.assertIn('wall: max penetration', sim.text)

    def test_without_a_wall_the_fields_are_zero(self):
        sim = LockstepSim('no_wall', ['--duration', '0.05'], lambda s: [0.0, 0.0])
        self.assertEqual(sim.run(), 0, sim.text)
        fin = sim.final()
        self.assertEqual((fin.max_penetration, fin.contact_force, fin.contact_steps), (0.0, 0.0, 0))
        self.assertIn('no wall', sim.text)

    def test_penetration_beyond_the_limit_is_a_blowup(self):
        sim, rc = self.push('wall_blowup', ['--wall-stiffness', '1000',
                                            '--wall-max-penetration', '0.005'], 20.0, 2.0)
        self.assertEqual(rc, 3, sim.text)
        fin = sim.final()
        self.assertIsNotNone(fin, 'no final SIM_STATUS')
        self.assertEqual(fin.status, sim_status_t.STATUS_BLOWUP)
        self.assertIn('wall penetration', fin.detail)
        self.assertIn('beyond --wall-max-penetration 0.005 m', fin.detail)
        self.assertGreater(fin.max_penetration, 0.005)
        self.assertLess(fin.max_penetration, 0.0051)      # stopped at the step it went beyond
        self.assertIn('BLOWUP', sim.text)


class CommandLine(unittest.TestCase):
    def test_banner_prints_the_resolved_identified_plant(self):
        sim = LockstepSim('banner', ['--duration', '0.01', '--tool-mass', '0.4'],
                          lambda s: [0.0, 0.0])
        self.assertEqual(sim.run(), 0, sim.text)
        banner = sim.text.splitlines()[0]
        for want in ('plant identified', '1.04,0.96,0.98,1.05,1.06,0.95', 'tool mass +0.4 kg',
                     'joint damping 0.3,0.1', 'coulomb friction 0.5,0.2', 'encoder 16 bits',
                     'velocity lag 0.5 ms', 'current lag 0.3 ms', 'wrench bias 0.1,-0.05',
                     'wrench noise 0.05', 'command delay 1 period', 'no wall'):
            self.assertIn(want, banner)

    def test_realtime_with_delay_0_exits_2_and_help_lists_the_presets(self):
        p = subprocess.run([SIM, '--command-delay', '0'], capture_output=True, text=True)
        self.assertEqual(p.returncode, 2)
        self.assertIn("bad value '0' for --command-delay with --clock realtime", p.stderr)
        h = subprocess.run([SIM, '--help'], capture_output=True, text=True)
        self.assertEqual(h.returncode, 0)
        self.assertIn('plant presets', h.stdout)
        self.assertIn('identified', h.stdout)
        self.assertIn('exact', h.stdout)


if __name__ == '__main__':
    unittest.main()
