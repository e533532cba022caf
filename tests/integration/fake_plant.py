#!/usr/bin/env python3
"""fake_plant.py - a tiny stand-in for build/bin/sim, to exercise build/bin/firmware alone.

A tool, not a test: it starts the firmware on a private LCM URL, plays a rigid 2R arm
(the model of docs/interfaces.md, double precision, 10 sub-steps per control period with
the newest command held) and prints one JSON summary of what it saw.

  .venv/bin/python tests/integration/fake_plant.py --clock lockstep --duration 3 \
      --waypoints '0,1.2,0;0.5,1.5,2' [--silence-at 1] [--nan-at 1] [--dup-every 10]

  --silence-at S   stop publishing ARM_STATE at plant time S (watchdog check); keep
                   listening for --tail seconds of wall time
  --nan-at S       from plant time S on, theta[0] = NaN (validation check)
  --dup-every N    lockstep: send every N-th state twice (duplicate seq check)
Needs PYTHONPATH with build/gen/python (set here from the repository layout).
"""
import argparse
import json
import math
import os
import select
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'build', 'gen', 'python'))

import lcm  # noqa: E402
from hc import arm_command_t, arm_state_t, controller_status_t  # noqa: E402

MODES = ['IDLE', 'TRACKING', 'CONTACT', 'AT_GOAL', 'NO_PATH', 'SAFE_STOP']


class Arm:
    """Planar 2R, theta1 absolute, theta3 relative (docs/interfaces.md)."""
    l1, m1, m2, lc1, lc2, i1, i2 = 0.50, 7.0, 3.5, 0.20, 0.30, 0.37, 0.12

    def __init__(self, th):
        self.th = list(th)
        self.w = [0.0, 0.0]

    def step(self, tau, dt):
        c3, s3 = math.cos(self.th[1]), math.sin(self.th[1])
        m11 = self.i1 + self.i2 + self.m1 * self.lc1 ** 2 + \
            self.m2 * (self.l1 ** 2 + self.lc2 ** 2 + 2 * self.l1 * self.lc2 * c3)
        m12 = self.i2 + self.m2 * (self.lc2 ** 2 + self.l1 * self.lc2 * c3)
        m22 = self.i2 + self.m2 * self.lc2 ** 2
        h = self.m2 * self.l1 * self.lc2 * s3
        w1, w3 = self.w
        r1 = tau[0] + h * (2 * w1 * w3 + w3 * w3)
        r3 = tau[1] - h * w1 * w1
        det = m11 * m22 - m12 * m12
        a1, a3 = (m22 * r1 - m12 * r3) / det, (-m12 * r1 + m11 * r3) / det
        self.w = [w1 + dt * a1, w3 + dt * a3]
        self.th = [self.th[0] + dt * self.w[0], self.th[1] + dt * self.w[1]]


class Plant:
    def __init__(self, a):
        self.a = a
        self.lc = lcm.LCM(a.url)
        self.arm = Arm(a.theta0)
        self.tau = [0.0, 0.0]
        self.cmds = []            # (wall, msg)
        self.statuses = []
        self.final = None
        self.lc.subscribe('ARM_COMMAND', self.on_cmd)
        self.lc.subscribe('CONTROLLER_STATUS', self.on_status)
        self.seq = 0
        self.t_us = 0
        self.nan_states = set()

    def on_cmd(self, ch, data):
        m = arm_command_t.decode(data)
        self.cmds.append((time.monotonic(), m))

    def on_status(self, ch, data):
        m = controller_status_t.decode(data)
        self.statuses.append(m)
        if m.is_final:
            self.final = m

    def pump(self, timeout):
        r, _, _ = select.select([self.lc.fileno()], [], [], max(0.0, timeout))
        if r:
            self.lc.handle()
            return True
        return False

    def state_msg(self):
        s = arm_state_t()
        s.utime = self.t_us
        s.seq = self.seq
        s.theta = list(self.arm.th)
        s.theta_dot = list(self.arm.w)
        if self.a.nan_at is not None and self.t_us >= self.a.nan_at * 1e6:
            s.theta[0] = float('nan')
            self.nan_states.add(self.seq)
        s.wrench = [0.0] * 6
        s.tau_applied = list(self.tau)
        s.endpoint = [0.0, 0.0]
        return s

    def advance(self):
        dt = self.a.period / 10
        for _ in range(10):
            self.arm.step(self.tau, dt)
        self.t_us += int(round(self.a.period * 1e6))
        self.seq += 1

    def silent(self):
        return self.a.silence_at is not None and self.t_us >= self.a.silence_at * 1e6

    def run_lockstep(self):
        end_us = self.a.duration * 1e6
        while self.t_us < end_us and not self.silent():
            s = self.state_msg()
            n = 2 if self.a.dup_every and self.seq % self.a.dup_every == 0 else 1
            for _ in range(n):
                self.lc.publish('ARM_STATE', s.encode())
            deadline = time.monotonic() + 0.5
            got = None
            while got is None and time.monotonic() < deadline:
                self.pump(deadline - time.monotonic())
                for _, c in reversed(self.cmds[-4:]):
                    if c.state_seq == s.seq:
                        got = c
                        break
            if got is None:
                raise SystemExit(f'fake_plant: no ARM_COMMAND for state {s.seq} within 500 ms')
            self.tau = list(got.tau)
            self.advance()

    def run_realtime(self):
        end_us = self.a.duration * 1e6
        nxt = time.monotonic()
        while self.t_us < end_us and not self.silent():
            self.lc.publish('ARM_STATE', self.state_msg().encode())
            nxt += self.a.period
            while self.pump(nxt - time.monotonic()):
                pass
            if self.cmds:
                c = self.cmds[-1][1]
                self.tau = list(c.tau)
            self.advance()

    def tail(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.pump(end - time.monotonic())


def summary(p, fw_rc, fw_err):
    modes = []
    for _, c in p.cmds:
        if not modes or modes[-1][0] != MODES[c.mode]:
            modes.append((MODES[c.mode], c.utime, c.state_seq))
    nan_answers = [c for _, c in p.cmds if c.state_seq in p.nan_states]
    f = p.final
    out = {
        'firmware_exit': fw_rc,
        'commands': len(p.cmds),
        'modes': [{'mode': m, 'utime': u, 'state_seq': s} for m, u, s in modes],
        'max_abs_tau': [max((abs(c.tau[i]) for _, c in p.cmds), default=0.0) for i in range(2)],
        'nan_states_sent': len(p.nan_states),
        'nan_answers_nonzero_tau': sum(1 for c in nan_answers if c.tau[0] != 0 or c.tau[1] != 0),
        'cmds_after_stop_nonzero_tau_without_fresh_state':
            sum(1 for _, c in p.cmds if c.mode == 5 and c.state_seq < 0 and (c.tau[0] or c.tau[1])),
        'statuses': len(p.statuses),
        'final_theta': p.arm.th,
        'tick_us_max_in_commands': max((c.tick_us for _, c in p.cmds), default=0),
        'stderr_tail': fw_err.strip().splitlines()[-6:],
    }
    if f is not None:
        out['final_status'] = {k: getattr(f, k) for k in (
            'tick', 'mode_name', 'stop_reason', 'stop_detail', 'safe_stops', 'deadline_misses',
            'last_tick_us', 'max_tick_us', 'tick_period_us', 'states_received', 'states_rejected',
            'saturations', 'tracking_err', 'published_channel', 'published_count', 'is_final')}
    else:
        out['final_status'] = None
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--url', default='udpm://239.255.76.67:18777?ttl=0')
    ap.add_argument('--clock', choices=['lockstep', 'realtime'], default='lockstep')
    ap.add_argument('--duration', type=float, default=3.0, help='plant seconds')
    ap.add_argument('--rate-hz', type=int, default=1000)
    ap.add_argument('--theta0', default='0,1.2')
    ap.add_argument('--waypoints', default='0,1.2,0;0.5,1.5,2')
    ap.add_argument('--silence-at', type=float)
    ap.add_argument('--nan-at', type=float)
    ap.add_argument('--dup-every', type=int, default=0)
    ap.add_argument('--tail', type=float, default=0.3, help='wall s to listen after the end')
    ap.add_argument('--firmware', default=os.path.join(ROOT, 'build', 'bin', 'firmware'))
    ap.add_argument('fw_args', nargs='*', help='extra firmware flags (after --)')
    a = ap.parse_args()
    a.theta0 = [float(x) for x in a.theta0.split(',')]
    a.period = 1.0 / a.rate_hz

    p = Plant(a)
    cmd = [a.firmware, '--lcm-url', a.url, '--clock', a.clock, '--rate-hz', str(a.rate_hz),
           '--waypoints', a.waypoints] + a.fw_args
    fw = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    p.tail(0.3)                                   # let it subscribe
    t0 = time.monotonic()
    try:
        p.run_lockstep() if a.clock == 'lockstep' else p.run_realtime()
        p.tail(a.tail)
    finally:
        wall = time.monotonic() - t0
        fw.send_signal(signal.SIGINT)
        end = time.monotonic() + 3
        while p.final is None and time.monotonic() < end:
            p.pump(0.05)
        try:
            rc = fw.wait(timeout=3)
        except subprocess.TimeoutExpired:
            fw.kill()
            rc = fw.wait()
        err = fw.stderr.read()
    out = summary(p, rc, err)
    out['wall_s'] = round(wall, 3)
    print(json.dumps(out, indent=1))


if __name__ == '__main__':
    main()
