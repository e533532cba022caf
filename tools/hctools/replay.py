"""tools/replay LOG: a logged lockstep run's ARM_STATE, one at a time, into the firmware built
now; each answer compared byte for byte with the ARM_COMMAND the run logged for that state.

The firmware gets the run's own command line (the first line of firmware.log next to the log,
written by tools/run), on a private LCM port. Lockstep: state n goes out, the replay waits for
the command answering it (state_seq == n), compares, sends n + 1, so the firmware sees exactly
the inputs it saw in the run. An unchanged firmware gives bit-identical commands; otherwise
the replay names the first differing tick, the fields that differ, and how many differ.
Commands that answer no state (state_seq -1: the watchdog's wait ticks when the sim fell
silent) depend on wall time and are not compared.

Exit status: 0 identical, 1 a difference (or the firmware did not answer), 2 bad input.
"""
import argparse
import os
import shlex
import signal
import subprocess
import sys
import time

from . import ROOT, use_generated_types

EXIT_SAME, EXIT_DIFFERENT, EXIT_BAD_INPUT = 0, 1, 2
ANSWER_TIMEOUT_S = 5.0      # wall time the firmware gets to answer one state
FIELDS = ('utime', 'seq', 'state_seq', 'tau', 'theta_d', 'theta_dot_d', 'x_path', 'x_cmd',
          'mode', 'tick_us')


class BadInput(Exception):
    pass


def _paths(arg):
    log = os.path.join(arg, 'run.lcmlog') if os.path.isdir(arg) else arg
    if not os.path.isfile(log):
        raise BadInput(f"{arg}: no such file (expected a run's run.lcmlog or its folder)")
    fwlog = os.path.join(os.path.dirname(os.path.abspath(log)), 'firmware.log')
    return log, fwlog


def firmware_argv(fwlog):
    """The run's firmware flags (without the binary and --lcm-url), from firmware.log line 1."""
    try:
        with open(fwlog, errors='replace') as fh:
            first = fh.readline().rstrip('\n')
    except OSError as e:
        raise BadInput(f'{fwlog}: cannot read ({e.strerror}); replay needs the firmware.log '
                       f'that tools/run writes next to run.lcmlog')
    if not first.startswith('$ '):
        raise BadInput(f"{fwlog}:1: expected the firmware's command line ('$ build/bin/firmware "
                       f"...'), got '{first[:80]}'")
    argv = shlex.split(first[2:])[1:]
    out, i = [], 0
    while i < len(argv):
        # the URL is the replay's own; where the loop ran is chosen by --target
        if argv[i] in ('--lcm-url', '--target', '--m3-counts', '--m3-image'):
            i += 2
            continue
        if argv[i].startswith('--lcm-url='):
            i += 1
            continue
        out.append(argv[i])
        i += 1
    clock = out[out.index('--clock') + 1] if '--clock' in out[:-1] else 'realtime'
    if clock != 'lockstep':
        raise BadInput(f"{fwlog}:1: the run's firmware ran with --clock {clock}; replay needs a "
                       f"lockstep run (clock=lockstep), where each command answers exactly one "
                       f"state and does not depend on the wall clock")
    return out


def read_log(log, hc):
    """(states [(seq, utime, payload)], {state_seq: first logged answer payload})."""
    import lcm
    try:
        ev_log = lcm.EventLog(log, 'r')
    except (OSError, IOError) as e:
        raise BadInput(f'{log}: cannot open as an LCM log: {e}')
    states, answers, seen = [], {}, set()
    n = 0
    try:
        for ev in ev_log:
            n += 1
            if ev.channel == 'ARM_STATE':
                try:
                    m = hc.arm_state_t.decode(ev.data)
                except ValueError:
                    raise BadInput(f'{log}: event {n} on ARM_STATE is not an hc.arm_state_t')
                if m.seq in seen:           # a lockstep re-send: the firmware saw it twice
                    continue
                seen.add(m.seq)
                states.append((m.seq, m.utime, ev.data))
            elif ev.channel == 'ARM_COMMAND':
                try:
                    m = hc.arm_command_t.decode(ev.data)
                except ValueError:
                    raise BadInput(f'{log}: event {n} on ARM_COMMAND is not an hc.arm_command_t')
                if m.state_seq >= 0 and m.state_seq not in answers:
                    answers[m.state_seq] = ev.data
    except (OSError, IOError, ValueError) as e:
        raise BadInput(f'{log}: not a readable LCM log after event {n}: {e}')
    if not states:
        raise BadInput(f'{log}: no ARM_STATE messages (not a run log?)')
    return states, answers


def _differences(hc, a, b):
    ma, mb = hc.arm_command_t.decode(a), hc.arm_command_t.decode(b)
    out = []
    for f in FIELDS:
        va, vb = getattr(ma, f), getattr(mb, f)
        if isinstance(va, (list, tuple)):
            va, vb = list(va), list(vb)
        if va != vb:
            out.append(f'{f} logged {va} replayed {vb}')
    return out


def replay(log, firmware_cmd, quiet=False, max_states=None, target='host'):
    hc = use_generated_types()
    import lcm
    from .bus import pick_port
    from .children import _child_setup
    log, fwlog = _paths(log)
    flags = firmware_argv(fwlog)
    if target == 'm3':   # the loop on the Cortex-M3 board in QEMU (docs/m3_target.md)
        flags += ['--target', 'm3']
    states, answers = read_log(log, hc)
    if max_states:
        states = states[:max_states]
    port, lock_fd = pick_port()
    url = f'udpm://239.255.76.67:{port}?ttl=0'
    lc = lcm.LCM(url)
    got = {}
    ready = []

    def on_cmd(ch, data):
        try:
            m = hc.arm_command_t.decode(data)
        except ValueError:
            return
        if m.state_seq >= 0 and m.state_seq not in got:
            got[m.state_seq] = data
    lc.subscribe('ARM_COMMAND', on_cmd).set_queue_capacity(0)
    lc.subscribe('CONTROLLER_STATUS', lambda ch, data: ready.append(1))
    argv = firmware_cmd + ['--lcm-url', url] + flags
    say = (lambda m: None) if quiet else (lambda m: print(m, flush=True))
    say(f'replay: {len(states)} states of {log} into {shlex.join(firmware_cmd)}'
        f'{" --target m3" if target == "m3" else ""} (lockstep, bus {url})')
    errlog = open(os.path.join(os.path.dirname(os.path.abspath(log)), 'replay-firmware.log'),
                  'wb')
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=errlog,
                            stderr=subprocess.STDOUT, preexec_fn=_child_setup(os.getpid()))
    result = {'states': len(states), 'compared': 0, 'identical': 0, 'differ': 0,
              'first_diff': None, 'unanswered': None, 'not_logged': 0}
    try:
        # the board's loop_init (field mode: the start relaxation in QEMU) takes seconds
        end = time.monotonic() + (10.0 if target == 'host' else 300.0)
        while not ready and proc.poll() is None and time.monotonic() < end:
            lc.handle_timeout(20)
        if not ready:
            raise RuntimeError(f'the firmware did not start (exit {proc.poll()}; '
                               f'{errlog.name})')
        for i, (seq, utime, payload) in enumerate(states):
            lc.publish('ARM_STATE', payload)
            end = time.monotonic() + ANSWER_TIMEOUT_S
            while seq not in got and time.monotonic() < end and proc.poll() is None:
                lc.handle_timeout(20)
            if seq not in got:
                result['unanswered'] = (i, seq)
                break
            mine, theirs = got.pop(seq), answers.get(seq)
            if theirs is None:
                result['not_logged'] += 1
                continue
            result['compared'] += 1
            if mine == theirs:
                result['identical'] += 1
            else:
                result['differ'] += 1
                if result['first_diff'] is None:
                    result['first_diff'] = (i, seq, utime, _differences(hc, theirs, mine))
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        errlog.close()
        os.close(lock_fd)
    return result


def report(r):
    lines = []
    if r['first_diff'] is not None:
        i, seq, utime, diffs = r['first_diff']
        lines.append(f"replay: first difference at tick {i} (state seq {seq}, t = "
                     f"{utime / 1e6:.3f} s): " + '; '.join(diffs))
    if r['unanswered'] is not None:
        i, seq = r['unanswered']
        lines.append(f'replay: the firmware did not answer state {i} (seq {seq}) within '
                     f'{ANSWER_TIMEOUT_S:g} s; stopped there')
    verdict = ('bit-identical to the log' if r['differ'] == 0 and r['unanswered'] is None
               and r['compared'] == r['states'] else
               f"{r['differ']} of {r['compared']} differ")
    lines.append(f"replay: {r['states']} states, {r['compared']} commands compared: {verdict}"
                 + (f"; {r['not_logged']} states had no logged answer"
                    if r['not_logged'] else ''))
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog='tools/replay',
        description='Feed a lockstep run\'s logged ARM_STATE into the firmware, one state at a '
        'time, and compare each ARM_COMMAND with the logged one: bit-identical for an '
        'unchanged firmware, else the first differing tick.',
        epilog='Exit status: 0 bit-identical, 1 a difference (or no answer), 2 bad input. The '
        'firmware\'s output goes to replay-firmware.log next to the log.')
    ap.add_argument('log', help="a run's run.lcmlog, or its output folder (needs the "
                    "firmware.log tools/run wrote beside it)")
    ap.add_argument('--firmware', metavar='CMD', default=None,
                    help='the firmware to replay into (a command, split like a shell would; '
                    'default build/bin/firmware, or HC_FIRMWARE_BIN)')
    ap.add_argument('--target', choices=['host', 'm3'], default='host',
                    help='where the loop runs: host (default) or m3, the Cortex-M3 board image '
                    'in QEMU with the firmware as its bridge (--target m3 of build/bin/firmware)'
                    '; the log may come from either')
    ap.add_argument('--max-states', type=int, metavar='N', help='only the first N states')
    ap.add_argument('-q', '--quiet', action='store_true', help='only the result lines')
    a = ap.parse_args(argv)
    cmd = shlex.split(a.firmware or os.environ.get('HC_FIRMWARE_BIN') or
                      os.path.join(ROOT, 'build', 'bin', 'firmware'))
    if not cmd or not os.access(cmd[0], os.X_OK):
        print(f"replay: error: firmware '{cmd[0] if cmd else ''}' is not an executable; build "
              f"with `make` or give --firmware CMD", file=sys.stderr)
        return EXIT_BAD_INPUT
    if a.max_states is not None and a.max_states < 1:
        print(f"replay: error: --max-states {a.max_states} is not allowed; expected an integer "
              f">= 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        r = replay(a.log, cmd, quiet=a.quiet, max_states=a.max_states, target=a.target)
    except BadInput as e:
        print(f'replay: error: {e}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as e:
        print(f'replay: {e}', file=sys.stderr)
        return EXIT_DIFFERENT
    for line in report(r):
        print(line)
    same = r['differ'] == 0 and r['unanswered'] is None and r['compared'] == r['states']
    return EXIT_SAME if same else EXIT_DIFFERENT
