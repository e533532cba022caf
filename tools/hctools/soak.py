"""tools/soak (make soak): one long run on the real-time clock, checked for log integrity.

    tools/soak [--duration S] [--scenario NAME] [--out DIR] [--miss-threshold PCT]
               [--netns auto|on|off] [key=value ...]

Runs `tools/run SCENARIO clock=realtime duration=S` (default 600 s of the field scenario
`unmodelled`: every channel including the fragmented HARMONIC_FIELD, the relaxation work in
every tick), prints tools/run's progress line each second and its own line every 10 s (UDP
counters so far), then reads the log and reports:

- per channel, sequence gaps in the log (a seq that is not the previous one + 1: the count of
  missing numbers, and of repeated or backward ones) over ARM_STATE, ARM_COMMAND,
  CONTROLLER_STATUS, SIM_STATUS, HARMONIC_FIELD, WRIST_STATE (channels with a +1 counter);
- per channel, drops: published (the processes' final status counts) minus logged;
- the firmware's deadline misses and skipped releases (its final CONTROLLER_STATUS), the
  sim's overruns (its final SIM_STATUS), tick durations (ARM_COMMAND.tick_us: p50/p99/max);
- tick jitter: a probe socket of its own on the bus (from 2 s into the run) has the kernel
  stamp every datagram on arrival (SO_TIMESTAMPNS); the spacing of consecutive ARM_COMMAND
  (seq n, n + 1) minus the period, p50/p99/p99.9/max of its magnitude. ARM_COMMAND.utime is
  the tick counter times the period, so the wire carries no tick start time; the publish
  instant is the tick's start plus its compute time, and on loopback the kernel stamps it
  within microseconds of the send;
- the kernel's UDP counters (/proc/net/snmp, Udp: InErrors, RcvbufErrors, ...) before and
  after the run, their deltas. With --netns on (the default when root: auto) the run has a
  network namespace of its own, so the counters are this run's alone; off, they are the
  host's, and other programs' traffic counts too (the summary says which).

Pass rule (exit status): 0 when no channel has a sequence gap, every channel's published
count equals its logged count, and tools/run saw no process fail (a crash or early exit, the
recorder's death, a missing final status, the wall timeout); 1 otherwise; 2 bad input.
Reported without deciding: the scenario's expectation (the soak passes expect=NO_SAFE_STOP
unless told otherwise; a machine that delays a state past the 20 ms watchdog ends the run in
SAFE_STOP, which is the firmware doing its job, and the traffic and its check go on), the
deadline misses against --miss-threshold (default 1 % of ticks: `within` / `ABOVE`; a shared
2-core VM without a real-time kernel misses some), and the UDP counter deltas (a datagram lost
on the firmware's or the sim's socket shows as a safe stop or in the sim's counts, on the
recorder's as a drop, which decides).

Writes DIR/soak.json (every figure above, the pass rule and its verdict) and DIR/soak.png
(tick jitter histogram and over time, deadline misses over time, message rate per second per
channel) next to tools/run's own outputs.
"""
import argparse
import collections
import datetime
import json
import os
import struct
import subprocess
import sys
import threading
import time

from . import ROOT
from . import netns as nsmod

RUN = os.path.join(ROOT, 'tools', 'run')
SEQ_CHANNELS = ('ARM_STATE', 'ARM_COMMAND', 'CONTROLLER_STATUS', 'SIM_STATUS', 'HARMONIC_FIELD',
                'WRIST_STATE')
UDP_KEYS = ('InDatagrams', 'NoPorts', 'InErrors', 'OutDatagrams', 'RcvbufErrors',
            'SndbufErrors', 'InCsumErrors')
PROGRESS_S = 10.0
DROPS_SAMPLE_S = 1.0      # s between looks at the per-socket drop counters
PROBE_DELAY_S = 2.0       # s after tools/run starts: the jitter probe joins the bus
NETNS_PORT = 7667         # the run's own namespace has no other LCM traffic
DEFAULT_SCENARIO = 'unmodelled'
DEFAULT_MISS_PCT = 1.0


SO_TIMESTAMPNS = 35       # Linux <asm-generic/socket.h>; the control message has the same type
SO_RCVBUFFORCE = 33
CLONE_NEWNET = 0x40000000


def _probe(port, netns_name, stop, sink, err):
    """A plain UDP socket on the run's multicast group and port, each datagram stamped by the
    kernel on arrival (SO_TIMESTAMPNS): sink gets (ns, seq) of every ARM_COMMAND. The
    kernel's stamp does not depend on when this thread runs, so the spacing of the stamps is
    the spacing of the firmware's publishes. In a namespace run the thread first joins the
    run's namespace (setns acts on the calling thread only)."""
    import ctypes
    import socket
    try:
        if netns_name:
            fd = os.open(os.path.join('/run/netns', netns_name), os.O_RDONLY)
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.setns(fd, CLONE_NEWNET) != 0:
                raise OSError(ctypes.get_errno(), 'setns')
            os.close(fd)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:    # root may exceed net.core.rmem_max: ~30 s of the bus, for a starved thread
            s.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, 64 << 20)
        except OSError:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        s.bind(('', port))
        s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                     struct.pack('4s4s', socket.inet_aton(nsmod.GROUP), socket.inet_aton('0.0.0.0')))
        s.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        s.settimeout(0.2)
    except OSError as e:
        err.append(f'jitter probe: {e}')
        return
    want = b'ARM_COMMAND\0'
    while not stop.is_set():
        try:
            data, anc, _, _ = s.recvmsg(65536, 256)
        except socket.timeout:
            continue
        except OSError as e:
            err.append(f'jitter probe: {e}')
            break
        # LCM short message: "LC02", 4-byte sequence number, channel, NUL, payload
        if data[:4] != b'LC02' or data[8:8 + len(want)] != want:
            continue
        pl = data[8 + len(want):]
        for lvl, typ, d in anc:
            if lvl == socket.SOL_SOCKET and typ == SO_TIMESTAMPNS and len(pl) >= 24:
                sec, nsec = struct.unpack('qq', d[:16])
                sink.append((sec * 1000000000 + nsec, struct.unpack('>q', pl[16:24])[0]))
    s.close()


def _snmp(ns):
    try:
        text = ns.read('/proc/net/snmp') if ns else open('/proc/net/snmp').read()
    except (OSError, nsmod.NetnsError):
        return {}
    return nsmod.udp_counters(text)


def descendants(pid):
    """Every descendant pid of pid (from /proc/*/stat); also used by test_logger_kill."""
    parent = {}
    for d in os.listdir('/proc'):
        if d.isdigit():
            try:
                with open(f'/proc/{d}/stat') as fh:
                    parent[int(d)] = int(fh.read().rsplit(')', 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def _owner(pid):
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as fh:
            cl = fh.read().decode(errors='replace')
    except OSError:
        return None
    if pid == os.getpid():
        return 'soak probe'
    for key, name in (('lcm-logger', 'recorder'), ('buslog', 'recorder'),
                      ('bin/firmware', 'firmware'), ('bin/sim', 'sim'), ('tools/run', 'tools/run')):
        if key in cl:
            return name
    return 'other'


def udp_socket_drops(ns, root_pid, seen):
    """The per-socket `drops` column of /proc/net/udp (datagrams the kernel discarded because
    that socket's receive buffer was full), attributed to the run's processes through their
    socket inodes; seen[(owner, inode)] keeps the largest count (sockets close at the end)."""
    try:
        text = ns.read('/proc/net/udp') if ns else open('/proc/net/udp').read()
    except (OSError, nsmod.NetnsError):
        return
    drops = {}
    for ln in text.splitlines()[1:]:
        f = ln.split()
        if len(f) >= 13 and f[-1].isdigit():
            drops[f[9]] = int(f[-1])
    for pid in [root_pid] + descendants(root_pid) + [os.getpid()]:
        try:
            fds = os.listdir(f'/proc/{pid}/fd')
        except OSError:
            continue
        owner = None
        for fd in fds:
            try:
                link = os.readlink(f'/proc/{pid}/fd/{fd}')
            except OSError:
                continue
            if link.startswith('socket:[') and link[8:-1] in drops:
                owner = owner or _owner(pid)
                if owner:
                    k = (owner, link[8:-1])
                    seen[k] = max(seen.get(k, 0), drops[link[8:-1]])


def _delta(a, b):
    return {k: b.get(k, 0) - a.get(k, 0) for k in UDP_KEYS if k in a or k in b}


def scan_log(path):
    """One pass over the log: per channel count, seq gaps, per-second rates; ARM_COMMAND
    recorder time stamps and tick_us. Reads (utime, seq) straight from the payload (both
    int64 right after the 8-byte fingerprint in every hc type), so nothing is decoded."""
    import lcm
    import numpy as np
    from . import use_generated_types
    hc = use_generated_types()
    per = {}
    t0 = None
    cmd_t, cmd_tick = [], []
    ctrl = []            # (recorder time s, deadline_misses) from each CONTROLLER_STATUS
    log = lcm.EventLog(path, 'r')
    for ev in log:
        ch = ev.channel
        if t0 is None:
            t0 = ev.timestamp
        c = per.get(ch)
        if c is None:
            c = per[ch] = {'count': 0, 'missing': 0, 'gap_events': 0, 'repeated_or_back': 0,
                           'first_seq': None, 'last_seq': None, 'first_gaps': [],
                           'per_s': collections.Counter()}
        c['count'] += 1
        c['per_s'][int((ev.timestamp - t0) // 1000000)] += 1
        if ch in SEQ_CHANNELS and len(ev.data) >= 24:
            seq = struct.unpack('>q', ev.data[16:24])[0]
            last = c['last_seq']
            if last is not None:
                d = seq - last
                if d > 1:
                    c['missing'] += d - 1
                    c['gap_events'] += 1
                    if len(c['first_gaps']) < 10:
                        c['first_gaps'].append([last, seq])
                elif d < 1:
                    c['repeated_or_back'] += 1
            else:
                c['first_seq'] = seq
            c['last_seq'] = seq
        if ch == 'ARM_COMMAND':
            try:
                m = hc.arm_command_t.decode(ev.data)
            except ValueError:
                continue
            cmd_t.append(ev.timestamp)
            cmd_tick.append(m.tick_us)
        elif ch == 'CONTROLLER_STATUS':
            try:
                m = hc.controller_status_t.decode(ev.data)
            except ValueError:
                continue
            ctrl.append(((ev.timestamp - t0) / 1e6, m.deadline_misses))
    truncated = log.size() - log.tell()
    log.close()
    return per, np.array(cmd_t, dtype=np.int64), np.array(cmd_tick, dtype=np.int64), ctrl, \
        t0, truncated


def _pcts(x):
    import numpy as np
    if len(x) == 0:
        return None
    return {'p50': float(np.percentile(x, 50)), 'p99': float(np.percentile(x, 99)),
            'p999': float(np.percentile(x, 99.9)), 'max': float(np.max(x)),
            'mean': float(np.mean(x))}


def analyse(outdir, run_rc, summary, udp_before, udp_after, isolated, miss_pct, duration,
            probe=()):
    import numpy as np
    log = os.path.join(outdir, 'run.lcmlog')
    per, cmd_t, cmd_tick, ctrl, t0, truncated = scan_log(log)
    period_us = (summary.get('tick_period_us') or 1000)
    out = {'scenario': summary.get('scenario'), 'duration_s': duration,
           'run_dir': outdir, 'tools_run_exit': run_rc, 'run_ok': bool(summary.get('ok')),
           'run_failures': summary.get('failures', []),
           'wall_seconds': summary.get('wall_seconds'), 'sim_seconds': summary.get('sim_seconds'),
           'logger': summary.get('logger'), 'log_bytes': os.path.getsize(log),
           'log_truncated_tail_bytes': int(truncated)}
    pub = summary.get('messages_published', {})
    chans = {}
    for ch in sorted(set(per) | set(pub)):
        c = per.get(ch, {'count': 0, 'missing': 0, 'gap_events': 0, 'repeated_or_back': 0,
                         'first_seq': None, 'last_seq': None, 'first_gaps': [],
                         'per_s': collections.Counter()})
        rates = list(c['per_s'].values())
        chans[ch] = {'published': pub.get(ch), 'logged': c['count'],
                     'dropped': (pub[ch] - c['count']) if ch in pub else None,
                     'seq_checked': ch in SEQ_CHANNELS,
                     'seq_first': c['first_seq'], 'seq_last': c['last_seq'],
                     'seq_missing': c['missing'], 'seq_gap_events': c['gap_events'],
                     'seq_repeated_or_backward': c['repeated_or_back'],
                     'seq_first_gaps': c['first_gaps'],
                     'rate_per_s_min': min(rates) if rates else 0,
                     'rate_per_s_max': max(rates) if rates else 0}
    out['channels'] = chans
    ticks = summary.get('ticks') or 0
    misses = summary.get('deadline_misses')
    out['ticks'] = ticks
    out['deadline_misses'] = misses
    out['deadline_miss_pct'] = (100.0 * misses / ticks) if ticks and misses is not None else None
    out['deadline_miss_threshold_pct'] = miss_pct
    out['deadline_misses_within_threshold'] = (out['deadline_miss_pct'] is not None and
                                               out['deadline_miss_pct'] <= miss_pct)
    out['max_tick_us'] = summary.get('max_tick_us')
    sim = summary.get('sim') or {}
    out['sim_commands_received'] = sim.get('commands_received')
    out['sim_command_timeouts'] = sim.get('command_timeouts')
    fw_log = os.path.join(outdir, 'firmware.log')
    out['releases_skipped'] = _firmware_figure(fw_log, 'releases skipped')
    out['sim_overruns'] = _sim_overruns(os.path.join(outdir, 'sim.log'))
    out['tick_us'] = _pcts(cmd_tick[cmd_tick > 0]) if len(cmd_tick) else None
    jit, jit_t = None, None
    if len(probe) > 2:
        pr = np.array(probe, dtype=np.int64)
        dseq = np.diff(pr[:, 1])
        sp = np.diff(pr[:, 0]) / 1e3                 # us between consecutive stamps
        ok = dseq == 1                               # consecutive ticks only
        jit = np.abs(sp[ok] - period_us)
        jit_t = (pr[1:, 0][ok] - pr[0, 0]) / 1e9
        out['tick_jitter_us'] = _pcts(jit)
        out['tick_jitter_samples'] = int(len(jit))
        out['tick_jitter_note'] = ('|spacing - period| of consecutive ARM_COMMAND (seq n, n+1) '
                                   'by kernel receive time stamps (SO_TIMESTAMPNS) of a probe '
                                   f'socket on the bus from {PROBE_DELAY_S:g} s on: the jitter '
                                   "of the firmware's publish instants (tick start + compute)")
        out['tick_spacing_over_2_periods'] = int(np.sum(sp[ok] > 2 * period_us))
        out['probe_arm_command_seq_missing'] = int(np.sum(np.maximum(dseq - 1, 0)))
    else:
        out['tick_jitter_us'] = None
        out['tick_jitter_samples'] = 0
    out['udp_counters_scope'] = ('this run only (its own network namespace)' if isolated
                                 else 'the whole host (other programs count too)')
    out['udp_before'], out['udp_after'] = udp_before, udp_after
    out['udp_delta'] = _delta(udp_before, udp_after)
    gaps = {ch: c['seq_missing'] for ch, c in chans.items() if c['seq_missing']}
    back = {ch: c['seq_repeated_or_backward'] for ch, c in chans.items()
            if c['seq_repeated_or_backward']}
    drops = {ch: c['dropped'] for ch, c in chans.items() if c['dropped']}
    reasons = []
    # tools/run's verdict, split: the scenario's expectation (a safe stop when a loaded
    # machine delays a state past the watchdog, a field run that did not reach its goal on
    # time) is the control outcome, reported; anything else (a process crashed or exited
    # early, the recorder died, no final status, a wall timeout, an incomplete log) decides
    out['expect'] = summary.get('expect')
    out['expect_met'] = summary.get('expect_met')
    out['safe_stops'] = summary.get('safe_stops')
    out['stop_reason'] = summary.get('stop_reason')
    out['stop_detail'] = summary.get('stop_detail')
    out['first_safe_stop_s'] = summary.get('first_safe_stop_s')
    hard = [f for f in out['run_failures'] if not f.startswith('expected ')]
    if hard or (run_rc != 0 and not out['run_failures']):
        reasons.append('tools/run: ' + '; '.join(hard or [f'exit {run_rc}']))
    if gaps:
        reasons.append(f'sequence gaps (missing numbers per channel): {gaps}')
    if back:
        reasons.append(f'repeated or backward sequence numbers per channel: {back}')
    if drops:
        reasons.append(f'drops (published - logged per channel): {drops}')
    if not pub:
        reasons.append('no published counts (no final status from sim or firmware)')
    out['pass_rule'] = ('pass = on every channel no sequence gap and published == logged, '
                        'and tools/run saw no process fail (crash, early exit, recorder death, '
                        'missing final status, timeout); the scenario expectation (e.g. a safe '
                        'stop on a starved machine), deadline misses (against the threshold) '
                        'and UDP counter deltas are reported and do not decide')
    out['passed'] = not reasons
    out['fail_reasons'] = reasons
    return out, (jit_t, jit, ctrl, per, t0)


def _firmware_figure(path, key):
    import re
    try:
        with open(path, errors='replace') as fh:
            text = fh.read()
    except OSError:
        return None
    m = re.findall(key + r' (\d+)', text)
    return int(m[-1]) if m else None


def _sim_overruns(path):
    import re
    try:
        with open(path, errors='replace') as fh:
            m = re.findall(r'(\d+) overruns', fh.read())
    except OSError:
        return None
    return int(m[-1]) if m else None


def plot(outdir, s, series):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    jit_t, jit, ctrl, per, t0 = series
    fig, ax = plt.subplots(2, 2, figsize=(13, 8))
    a = ax[0][0]
    if jit is not None and len(jit):
        a.hist(np.maximum(jit, 0.5), bins=np.logspace(-0.3, np.log10(max(jit.max(), 10)) + 0.1, 60))
        a.set_xscale('log')
        a.set_yscale('log')
        tj = s['tick_jitter_us']
        a.set_title(f"tick jitter |spacing - period| (kernel stamps)\np50 {tj['p50']:.0f}, "
                    f"p99 {tj['p99']:.0f}, max {tj['max']:.0f} us")
    a.set_xlabel('us')
    a.set_ylabel('ticks')
    a = ax[0][1]
    if jit is not None and len(jit):
        sec = jit_t.astype(int)
        n = sec.max() + 1
        mx = np.zeros(n)
        np.maximum.at(mx, sec, jit)
        p99 = [np.percentile(jit[sec == k], 99) if np.any(sec == k) else 0 for k in range(n)]
        a.plot(np.arange(n), mx, label='max per second')
        a.plot(np.arange(n), p99, label='p99 per second')
        a.set_yscale('log')
        a.legend()
    a.set_title('tick jitter over the run')
    a.set_xlabel(f'wall s from {PROBE_DELAY_S:g} s')
    a.set_ylabel('us')
    a = ax[1][0]
    if ctrl:
        c = np.array(ctrl)
        a.plot(c[:, 0], c[:, 1], drawstyle='steps-post')
    a.set_title(f"deadline misses (firmware, cumulative)\n{s['deadline_misses']} of {s['ticks']} "
                f"ticks = {s['deadline_miss_pct'] or 0:.3f} % (threshold "
                f"{s['deadline_miss_threshold_pct']:g} %)")
    a.set_xlabel('wall s')
    a = ax[1][1]
    for ch in ('ARM_STATE', 'ARM_COMMAND', 'CONTROLLER_STATUS', 'SIM_STATUS', 'HARMONIC_FIELD'):
        if ch in per and per[ch]['per_s']:
            ks = sorted(per[ch]['per_s'])
            g = s['channels'][ch]
            a.plot(ks, [per[ch]['per_s'][k] for k in ks],
                   label=f"{ch} (gaps {g['seq_missing']}, dropped {g['dropped']})")
    a.set_yscale('log')
    a.set_title('messages logged per second')
    a.set_xlabel('wall s')
    a.legend(fontsize=8)
    fig.suptitle(f"soak {s['scenario']} {s['duration_s']:g} s: "
                 f"{'PASS' if s['passed'] else 'FAIL'}")
    fig.tight_layout()
    f = os.path.join(outdir, 'soak.png')
    fig.savefig(f, dpi=90)
    plt.close(fig)
    return f


def print_report(s):
    print('---- soak ' + '-' * 53)
    print(f"run             {s['scenario']} realtime {s['duration_s']:g} s, tools/run "
          f"{'OK' if s['run_ok'] else 'FAILED'} (exit {s['tools_run_exit']}), "
          f"{s['wall_seconds'] or 0:.1f} s wall, log {s['log_bytes'] / 1e6:.1f} MB "
          f"({s['logger']})")
    for ch, c in s['channels'].items():
        seq = (f"seq {c['seq_first']}..{c['seq_last']}, {c['seq_missing']} missing, "
               f"{c['seq_repeated_or_backward']} repeated/backward" if c['seq_checked'] and
               c['seq_first'] is not None else 'no seq check')
        print(f"  {ch:18s} published {c['published'] if c['published'] is not None else '-':>7} "
              f"logged {c['logged']:>7}  dropped {c['dropped'] if c['dropped'] is not None else '-':>3}"
              f"  {seq}")
    print(f"expect          {s['expect']}: {'met' if s['expect_met'] else 'NOT met'}"
          + (f" ({s['safe_stops']} safe stop(s), {s['stop_reason']}: {s['stop_detail']}, first "
             f"SAFE_STOP command at t = {s['first_safe_stop_s']:.3f} s; reported, not a failure)"
             if s.get('safe_stops') and s.get('first_safe_stop_s') is not None else ''))
    pct = s['deadline_miss_pct']
    print(f"deadlines       {s['deadline_misses']} misses in {s['ticks']} ticks = "
          f"{pct if pct is not None else float('nan'):.3f} % "
          f"({'within' if s['deadline_misses_within_threshold'] else 'ABOVE'} the threshold "
          f"{s['deadline_miss_threshold_pct']:g} %), releases skipped {s['releases_skipped']}, "
          f"sim overruns {s['sim_overruns']}, max tick {s['max_tick_us']} us")
    if s.get('tick_us'):
        t = s['tick_us']
        print(f"tick duration   p50 {t['p50']:.0f} us, p99 {t['p99']:.0f} us, max {t['max']:.0f} us")
    if s.get('tick_jitter_us'):
        j = s['tick_jitter_us']
        print(f"tick jitter     p50 {j['p50']:.0f} us, p99 {j['p99']:.0f} us, p99.9 "
              f"{j['p999']:.0f} us, max {j['max']:.0f} us; spacing > 2 periods "
              f"{s['tick_spacing_over_2_periods']} times ({s['tick_jitter_samples']} ARM_COMMAND "
              f"spacings, kernel receive stamps)")
    d = s['udp_delta']
    print('kernel UDP      ' + ', '.join(f'{k} +{v}' for k, v in d.items())
          + f"  ({s['udp_counters_scope']})")
    if s.get('udp_socket_drops') is not None:
        print('                drops per socket (/proc/net/udp): ' +
              ', '.join(f'{k} {v}' for k, v in s['udp_socket_drops'].items()))
    print(f"verdict         {'PASS' if s['passed'] else 'FAIL'}: {s['pass_rule']}")
    for r in s['fail_reasons']:
        print(f'FAILED: {r}')


def main(argv=None):
    ap = argparse.ArgumentParser(prog='tools/soak', description=__doc__.split('\n')[0],
                                 epilog='Exit status: 0 pass, 1 fail (gap, drop, or the run '
                                 'failed), 2 bad input. Details: docs/reliability.md.')
    ap.add_argument('--duration', type=float, default=600.0, metavar='S',
                    help='seconds of real time (default 600; make soak SOAK_S=N)')
    ap.add_argument('--scenario', default=DEFAULT_SCENARIO,
                    help=f'scenario name or file (default {DEFAULT_SCENARIO})')
    ap.add_argument('--out', metavar='DIR', help='output folder (default out/soak-<time>/)')
    ap.add_argument('--miss-threshold', type=float, default=DEFAULT_MISS_PCT, metavar='PCT',
                    help=f'deadline misses reported against this %% of ticks '
                    f'(default {DEFAULT_MISS_PCT:g}); reported, not a failure')
    ap.add_argument('--netns', choices=['auto', 'on', 'off'], default='auto',
                    help='run in a network namespace of its own (own UDP counters): auto = '
                    'when it can be made (root), on = must, off = never')
    ap.add_argument('overrides', nargs='*', metavar='key=value',
                    help='more scenario keys for tools/run')
    a = ap.parse_args(argv)
    if not (a.duration > 0 and a.duration <= 86400):
        print(f'soak: error: --duration {a.duration:g}: allowed 0 < S <= 86400 s', file=sys.stderr)
        return 2
    if not (0 <= a.miss_threshold <= 100):
        print(f'soak: error: --miss-threshold {a.miss_threshold:g}: allowed 0..100 (%)',
              file=sys.stderr)
        return 2
    for o in a.overrides:
        if o.split('=', 1)[0].strip() in ('clock', 'duration'):
            print(f"soak: error: {o!r}: the soak sets clock and duration itself (--duration)",
                  file=sys.stderr)
            return 2
    outdir = a.out or os.path.join(ROOT, 'out', 'soak-' +
                                   datetime.datetime.now().strftime('%Y%m%d-%H%M%S'))
    outdir = os.path.abspath(outdir)
    os.makedirs(outdir, exist_ok=True)
    why = nsmod.unavailable() if a.netns != 'off' else 'off (--netns off)'
    if a.netns == 'on' and why:
        print(f'soak: error: --netns on: {why}', file=sys.stderr)
        return 2
    ns = None
    stop_probe = threading.Event()
    if why is None:
        ns = nsmod.Namespace.create('hc-soak')
    else:
        subprocess.run([os.path.join(ROOT, 'tools', 'lo-route'), '--quiet'], check=False)
    try:
        print(f"soak: {a.scenario} on the real-time clock for {a.duration:g} s into {outdir}; "
              f"network namespace: {ns.name if ns else 'none (' + why + ')'}", flush=True)
        if ns:
            port, port_fd = NETNS_PORT, None
        else:
            from .bus import pick_port
            port, port_fd = pick_port()          # held (locked) until the soak ends
        expect = [] if any(o.split('=', 1)[0].strip() == 'expect' for o in a.overrides) \
            else ['expect=NO_SAFE_STOP']
        argv = [sys.executable, RUN, a.scenario, 'clock=realtime', f'duration={a.duration:g}',
                f'lcm_port={port}', *expect, *a.overrides, '--out', outdir, '--no-plot']
        probe, probe_err, sock_drops = [], [], {}
        pt = threading.Thread(target=_probe, args=(port, ns.name if ns else None, stop_probe,
                                                   probe, probe_err), daemon=True)
        if ns:
            argv = ns.exec_argv(argv)
        before = _snmp(ns)
        t_start = time.monotonic()
        p = subprocess.Popen(argv, cwd=ROOT)
        stop = threading.Event()

        def progress():
            # the probe starts once tools/run has checked its port (it warns about a bound one)
            if not stop.wait(PROBE_DELAY_S):
                pt.start()
            last = time.monotonic()
            while not stop.wait(DROPS_SAMPLE_S):
                udp_socket_drops(ns, p.pid, sock_drops)
                if time.monotonic() - last < PROGRESS_S:
                    continue
                last = time.monotonic()
                d = _delta(before, _snmp(ns))
                print(f"soak: {time.monotonic() - t_start:6.0f} / {a.duration:g} s, UDP "
                      f"InErrors +{d.get('InErrors', 0)}, RcvbufErrors +{d.get('RcvbufErrors', 0)}"
                      f", InDatagrams +{d.get('InDatagrams', 0)}", flush=True)
        th = threading.Thread(target=progress, daemon=True)
        th.start()
        try:
            rc = p.wait()
        except KeyboardInterrupt:
            p.wait()
            raise
        finally:
            stop.set()
            stop_probe.set()
            if pt.is_alive():
                pt.join(2.0)
            if port_fd is not None:
                os.close(port_fd)
        after = _snmp(ns)
    finally:
        if ns:
            ns.delete()
    try:
        with open(os.path.join(outdir, 'summary.json')) as fh:
            summary = json.load(fh)
    except (OSError, ValueError) as e:
        print(f'soak: FAILED: tools/run wrote no summary ({e}); exit {rc}', file=sys.stderr)
        return 1 if rc != 2 else 2
    if not os.path.exists(os.path.join(outdir, 'run.lcmlog')):
        print('soak: FAILED: no run.lcmlog', file=sys.stderr)
        return 1
    print('soak: reading the log ...', flush=True)
    s, series = analyse(outdir, rc, summary, before, after, ns is not None, a.miss_threshold,
                        a.duration, probe)
    by_owner = collections.Counter()
    for (owner, _), n in sock_drops.items():
        by_owner[owner] += n
    s['udp_socket_drops'] = {o: by_owner.get(o, 0) for o in
                             ('recorder', 'firmware', 'sim', 'tools/run', 'soak probe')}
    s['udp_socket_drops_note'] = ('/proc/net/udp drops per socket, sampled every '
                                  f'{DROPS_SAMPLE_S:g} s while the run lasts (the last second '
                                  'before a socket closes can be missed)')
    if probe_err:
        s['jitter_probe_errors'] = probe_err
        print(f'soak: warning: {probe_err[0]}', file=sys.stderr)
    s['network_namespace'] = ns.name if ns else None
    try:
        s['plot'] = plot(outdir, s, series)
    except Exception as e:    # the figures stand without the picture
        print(f'soak: warning: plotting failed: {type(e).__name__}: {e}', file=sys.stderr)
        s['plot'] = None
    with open(os.path.join(outdir, 'soak.json'), 'w') as fh:
        json.dump(s, fh, indent=2)
        fh.write('\n')
    print_report(s)
    print(f"soak            {os.path.join(outdir, 'soak.json')}"
          + (f", {s['plot']}" if s['plot'] else ''))
    return 0 if s['passed'] else 1
