"""The verdict of a run: whether the scenario's `expect` happened, the named warnings of a
real-time run (starved, the drive's watchdog brake) and the one phrase of a field run's goal.
Used by the summary (tools/hctools/summary.py), its printed lines (summary_print.py) and the
field plots (plot_harmonic.py)."""


# Above this share of ticks late (firmware deadline misses) or of control periods late (sim
# overruns) a real-time run counts as starved: tools/soak's --miss-threshold, the level at which
# "something is clearly wrong, not a shared VM's ordinary noise" (docs/reliability.md).
STARVED_SHARE = 0.01


def _gap_note(g):
    if not g or g.get('state') is None or g.get('command') is None:
        return ''
    who = ('the sim was descheduled (it catches up without reading the bus)'
           if g['state'] > 2 * g['command'] else
           'the firmware\'s commands stopped' if g['command'] > 2 * g['state'] else
           'both (or the recorder) were late')
    return (f"; before it the largest gap between states was {g['state']:.1f} ms, between "
            f"commands {g['command']:.1f} ms: {who}")


def _realtime_figures(s, sc):
    """Real-time runs: was the run starved (its processes not scheduled in time), and the named
    warnings of the verdict (summary.json `warnings`; the run stays OK, the summary says
    `OK with N warning(s)`; docs/scenarios.md "Warnings"):
      - the drive braked by its own watchdog (no fresh command for its timeout) in a run that
        neither expects it (DRIVE_AT_REST) nor injects faults: the plant stopped obeying the
        controller for a while, so its figures are not the controller's alone;
      - a starved run: deadline misses or sim overruns above STARVED_SHARE, a drive watchdog
        brake, or a STATE_TIMEOUT safe stop."""
    s['warnings'] = []
    inj = any(s.get('faults_injected', {}).values())
    if s.get('drive_brake_cause') == 'WATCHDOG' and not inj and s['expect'] != 'DRIVE_AT_REST':
        s['warnings'].append(
            f"the drive braked by its own watchdog at t = {s['drive_brake_engaged_s']:.3f} s "
            f"({s['drive_brake_episodes']} episode(s)): a command came "
            f"{sc['drive_timeout_periods']} or more control periods late, the arm was braked "
            f"instead of controlled" + _gap_note(s.get('drive_brake_gaps_ms'))
            + ('; the firmware\'s deadline misses and the sim\'s overruns are on the realtime '
               'line (a loaded host starves both)' if sc['clock'] == 'realtime' else ''))
    s['realtime_starved'] = None
    if sc['clock'] != 'realtime' or 'ticks' not in s or not s.get('ticks'):
        return
    ticks, misses = s['ticks'], s.get('deadline_misses') or 0
    periods = round((s.get('sim_seconds') or 0) * ((s.get('sim') or {}).get('control_hz') or 0))
    over = (s.get('sim') or {}).get('overruns') or 0
    s['deadline_miss_share'] = misses / ticks
    s['sim_overrun_share'] = over / periods if periods else None
    why = []
    if misses > STARVED_SHARE * ticks:
        why.append(f'{misses / ticks * 100:.2g} % of ticks missed their deadline')
    if periods and over > STARVED_SHARE * periods:
        why.append(f'{over / periods * 100:.2g} % of sim periods overran')
    if s.get('drive_brake_cause') == 'WATCHDOG' and not inj:
        why.append('the drive braked by its watchdog')
    if s.get('stop_reason') == 'STATE_TIMEOUT' and not inj:
        why.append('the firmware stopped on a state timeout')
    s['realtime_starved'] = bool(why)
    s['realtime_starved_why'] = why
    rest = [w for w in why if 'drive' not in w]       # the brake has its own warning
    if rest:
        s['warnings'].append('starved real-time run: ' + '; '.join(rest)
                             + ' (a loaded host; clock=lockstep separates load from the controller)')


def _expectation(s, expect):
    """(met, why not) for the scenario's `expect` key."""
    mode, reason = s.get('mode_final'), s.get('stop_reason')
    stopped = f"the run ended in a safe stop ({reason}: {s.get('stop_detail')})"
    if expect == 'NO_SAFE_STOP':
        return not s.get('safe_stops'), stopped
    if expect in ('AT_GOAL', 'NO_PATH', 'CONTACT'):
        return mode == expect, f'final mode {mode}' + (f' ({reason}: {s.get("stop_detail")})'
                                                       if mode == 'SAFE_STOP' else '')
    if expect == 'DRIVE_AT_REST':
        rest = s.get('rest_after_stop_s')
        return rest is not None, ('the drive never braked' if s.get('drive_brake_engaged_s') is None
                                  else 'the drive braked but the arm was not at rest by the end')
    if expect == 'RECOVERED':
        n = s.get('recovered') or 0
        return (n > 0 and mode != 'SAFE_STOP',
                'no transport safe stop was recovered from' if n == 0 else
                f'recovered {n} time(s) but the run ended in SAFE_STOP ({reason}: '
                f'{s.get("stop_detail")})')
    if expect.startswith('SAFE_STOP:'):
        want = expect.split(':', 1)[1]
        return (mode == 'SAFE_STOP' and reason == want,
                f'final mode {mode}, stop reason {reason}')
    if expect == 'WRIST_IDENTIFIED':
        e = s.get('wrist_At_rel_err')
        if e is None:
            return False, s.get('wrist_identify_detail', 'no identification in the log')
        return e <= s['wrist_tolerance'], (f"wrist_At_rel_err {e:.3g} > wrist_tolerance "
                                           f"{s['wrist_tolerance']:g}")
    if expect in ('CONTACT_STABLE', 'CONTACT_OSCILLATING'):
        if s.get('safe_stops'):
            return False, stopped
        v = s.get('contact_verdict')
        return v == expect.split('_', 1)[1], f'the contact was judged {v}'
    return False, f'unknown expectation {expect}'


def field_verdict(s):
    """One phrase for a field run's goal: the final mode, and a goal left before the end."""
    if s.get('reached_goal'):
        return 'reached the goal'
    if s.get('no_path'):
        return 'NO PATH'
    if s.get('time_to_goal_s') is not None:
        return (f"reached the goal at t = {s['time_to_goal_s']:.2f} s, then left it "
                f"(final mode {s.get('mode_final')})")
    return 'goal not reached'
