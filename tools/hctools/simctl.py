"""tools/simctl: SIM_CONTROL for the simulator of a run in progress (pause, step, resume,
reset, quit), then the sim's answer as its next SIM_STATUS shows it; and the operator stop
(`tools/simctl stop`: OPERATOR_STOP to the firmware, which enters SAFE_STOP and brakes the arm),
then the firmware's answer as its next CONTROLLER_STATUS shows it.

The bus: the interactive port 7667 of `make sim` (HC_SPY_PORT, as tools/spy) unless --port or
--lcm-url names another (tools/run prints each run's bus). The firmware's watchdog sees a paused
sim as a silent plant: after state_timeout_ms of wall time it enters SAFE_STOP, as it should;
to pause a run for a look, give it a long watchdog (`make sim clock=lockstep
state_timeout_ms=10000`). Every message is signed with the bus key (docs/signing.md: --bus-key,
else $HC_BUS_KEY, else the default key file, which must be the run's).
"""
import argparse
import os
import sys
import time

from . import use_generated_types
from . import signing

COMMANDS = {'pause': 'CMD_PAUSE', 'resume': 'CMD_RESUME', 'step': 'CMD_STEP',
            'reset': 'CMD_RESET', 'quit': 'CMD_QUIT', 'stop': None}
EXIT_OK, EXIT_NO_SIM, EXIT_BAD_INPUT = 0, 1, 2
STATUS_WAIT_S = 1.0
SETTLE_S = 0.15


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog='tools/simctl', description='Send SIM_CONTROL to the sim of a run in progress: '
        'pause, step [N] (while paused: N control periods), resume, reset (to the initial '
        'state), quit; then print the sim time and state from its next SIM_STATUS. '
        'stop: the operator stop (OPERATOR_STOP) to the firmware, which enters SAFE_STOP '
        '(reason OPERATOR) and brakes the arm; then print its mode from its next '
        'CONTROLLER_STATUS. Every message is signed with the bus key (docs/signing.md).',
        epilog='Exit status: 0 sent and a sim (stop: the firmware) answered, 1 no SIM_STATUS '
        f'(stop: CONTROLLER_STATUS) on the bus within {STATUS_WAIT_S:g} s (no run there?), or '
        'a stop the firmware did not act on, 2 bad input or a bad key file. The bus defaults to '
        'the interactive port of `make sim` (7667, environment HC_SPY_PORT).')
    ap.add_argument('command', choices=list(COMMANDS), help='what the sim should do')
    ap.add_argument('count', nargs='?', type=int, default=1,
                    help='step only: how many control periods (default 1)')
    g = ap.add_mutually_exclusive_group()
    g.add_argument('--port', type=int, metavar='N', help='the run\'s LCM port')
    g.add_argument('--lcm-url', metavar='URL', help='the run\'s LCM URL (must have ttl=0)')
    ap.add_argument('--bus-key', metavar='PATH', help='the bus key file (default $HC_BUS_KEY, '
                    'else $XDG_CONFIG_HOME or ~/.config /harmonic-compliance/bus.key)')
    a = ap.parse_args(argv)
    if a.command != 'step' and a.count != 1:
        ap.error(f"a count is only allowed after 'step', not after '{a.command}'")
    if not 1 <= a.count <= 100000:
        ap.error(f'step count {a.count} is not allowed; expected an integer in [1, 100000]')
    if a.port is not None and not 1 <= a.port <= 65535:
        ap.error(f'--port {a.port} is not allowed; expected an integer in [1, 65535]')
    port = a.port if a.port is not None else int(os.environ.get('HC_SPY_PORT') or 7667)
    url = a.lcm_url or f'udpm://239.255.76.67:{port}?ttl=0'
    if 'ttl=0' not in url.split('?', 1)[-1].split('&'):
        ap.error(f"--lcm-url '{url}' is not allowed; expected udpm://...?ttl=0 (the project's "
                 f"traffic stays on this host)")
    try:
        key = signing.load_key(a.bus_key, create=False)
    except signing.BusKeyError as e:
        print(f'simctl: --bus-key: {e}', file=sys.stderr)
        return EXIT_BAD_INPUT
    signer = signing.Signer(key)
    import lcm
    hc = use_generated_types()
    lc = lcm.LCM(url)
    if a.command == 'stop':
        return _stop(lc, hc, signer, url)
    status = []        # (arrival, message)
    lc.subscribe('SIM_STATUS', lambda ch, data: status.append((time.monotonic(),
                                                               hc.sim_status_t.decode(data))))
    n = a.count if a.command == 'step' else 1
    for i in range(n):
        m = hc.sim_control_t()
        m.utime = int(time.time() * 1e6)
        m.seq = i
        m.command = getattr(hc.sim_control_t, COMMANDS[a.command])
        m.scenario = ''
        lc.publish('SIM_CONTROL', signer.encode('SIM_CONTROL', m))
    # The sim publishes SIM_STATUS at 10 Hz: one that arrives SETTLE_S after the command
    # shows its effect (an earlier one may predate it).
    sent = time.monotonic()
    end = sent + STATUS_WAIT_S
    while time.monotonic() < end and not any(t - sent >= SETTLE_S for t, _ in status):
        lc.handle_timeout(50)
    what = f"{a.command}{f' {n}' if a.command == 'step' else ''}"
    if not status:
        print(f'simctl: {what} sent to {url}, but no SIM_STATUS came back within '
              f'{STATUS_WAIT_S:g} s: no sim on this bus (make sim runs on port 7667; tools/run '
              f'prints its bus)', file=sys.stderr)
        return EXIT_NO_SIM
    s = status[-1][1]
    names = {0: 'RUNNING', 1: 'DONE', 2: 'BLOWUP', 3: 'ERROR'}
    print(f"simctl: {what} sent to {url}; sim at t = {s.utime / 1e6:.3f} s, "
          f"{names.get(s.status, s.status)}{f' ({s.detail})' if s.detail else ''}")
    return EXIT_OK


def _stop(lc, hc, signer, url):
    """OPERATOR_STOP, then the firmware's mode as its CONTROLLER_STATUS shows it."""
    status = []
    lc.subscribe('CONTROLLER_STATUS', lambda ch, data: status.append(
        (time.monotonic(), hc.controller_status_t.decode(data))))
    m = hc.operator_stop_t()
    m.utime = int(time.time() * 1e6)
    m.seq = 0
    lc.publish('OPERATOR_STOP', signer.encode('OPERATOR_STOP', m))
    sent = time.monotonic()
    end = sent + STATUS_WAIT_S
    while time.monotonic() < end and not any(t - sent >= SETTLE_S for t, _ in status):
        lc.handle_timeout(50)
    if not status:
        print(f'simctl: stop sent to {url}, but no CONTROLLER_STATUS came back within '
              f'{STATUS_WAIT_S:g} s: no firmware on this bus', file=sys.stderr)
        return EXIT_NO_SIM
    c = status[-1][1]
    # SAFE_STOP is latched: a firmware stopped earlier for another reason stays so
    stopped = c.mode_name == 'SAFE_STOP'
    print(f"simctl: stop sent to {url}; firmware at tick {c.tick}, {c.mode_name}"
          f"{f' ({c.stop_detail})' if c.stop_detail else ''}"
          f"{'' if stopped else '; NOT stopped: the firmware rejected the request (another '}"
          f"{'' if stopped else 'key? its log names the reason)'}")
    return EXIT_OK if stopped else EXIT_NO_SIM
