"""A trivial stand-in for build/bin/firmware, for tools/bench's reference run.

Takes the firmware's command line (ignores all but --lcm-url), answers every ARM_STATE
at once with a zero-torque ARM_COMMAND (state_seq = seq, mode TRACKING) and publishes a
final CONTROLLER_STATUS (is_final = 1, publish counts) on SIGINT/SIGTERM. No control law,
no clock: what is left of a lockstep run is the sim, the bus and the logger.
"""
import os
import signal
import sys
import time

import lcm

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..',
                                'build', 'gen', 'python'))
import hc  # noqa: E402


def main(argv):
    if '-h' in argv or '--help' in argv:
        print('usage: responder.py [--lcm-url URL] [any firmware flag, ignored]')
        print(__doc__)
        return 0
    url = None
    for i, a in enumerate(argv):
        if a == '--lcm-url':
            url = argv[i + 1]
        elif a.startswith('--lcm-url='):
            url = a.split('=', 1)[1]
    lc = lcm.LCM(url) if url else lcm.LCM()
    pub = {'ARM_COMMAND': 0, 'CONTROLLER_STATUS': 0}
    cmd = hc.arm_command_t()
    cmd.mode = 1
    n = [0]

    def on_state(ch, data):
        s = hc.arm_state_t.decode(data)
        cmd.utime, cmd.seq, cmd.state_seq = s.utime, pub['ARM_COMMAND'], s.seq
        cmd.theta_d = list(s.theta)
        lc.publish('ARM_COMMAND', cmd.encode())
        pub['ARM_COMMAND'] += 1
        n[0] += 1

    lc.subscribe('ARM_STATE', on_state).set_queue_capacity(0)
    stop = []
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    while not stop:
        try:
            lc.handle_timeout(100)
        except OSError:
            pass
    st = hc.controller_status_t()
    st.utime = int(time.monotonic() * 1e6)
    st.tick = st.states_received = n[0]
    st.mode, st.mode_name, st.stop_detail = 1, 'TRACKING', ''
    st.tick_period_us = 1000
    pub['CONTROLLER_STATUS'] += 1
    st.num_published = len(pub)
    st.published_channel = list(pub)
    st.published_count = [pub[k] for k in pub]
    st.is_final = 1
    lc.publish('CONTROLLER_STATUS', st.encode())
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
