"""summary.json of a run: built from what tools/run saw live (the Runner) and from the log,
one group of figures per feature (compliance, field, obstacles, drive, wrist, signing, faults),
then the verdict (tools/hctools/verdict.py)."""
import os

from . import ROOT
from . import scenario as scn
from . import signing
from .bus import LOGGER_FLUSH_MS
from .kin import fk
from .verdict import _expectation, _realtime_figures


def build_summary(r, sc):
    from . import logread
    s = {'scenario': sc.name, 'scenario_file': os.path.relpath(sc.path, ROOT)
         if os.path.abspath(sc.path).startswith(ROOT) else sc.path,
         'description': sc['description'], 'clock': sc['clock'], 'lcm_url': r.url,
         'log_file': r.log_file, 'logger': r.logger_kind}
    wall = (r.t_sim_end - r.t_sim_start) if (r.t_sim_start and r.t_sim_end) else None
    fs, fc = r.final_sim, r.final_ctrl
    s['ok'] = False
    s['failures'] = list(r.failures)
    s['exit_codes'] = {n: c.proc.returncode for n, c in r.children.items()}
    s['signals_sent'] = {n: c.signals for n, c in r.children.items()}
    s['scheduling'] = {n: c.sched for n, c in r.children.items()}
    rl = None
    if os.path.exists(r.log_file) and os.path.getsize(r.log_file) > 0:
        try:
            rl = logread.read_log(r.log_file)
        except (OSError, ValueError) as e:
            s['failures'].append(f'cannot read the log: {e}')
    # final status messages: from the log (authoritative), else what tools/run saw live
    if rl is not None:
        fs = rl.final_sim_status() or fs
        fc = rl.final_ctrl_status() or fc
    last_c = fc or r.last_ctrl
    last_s = fs or r.last_sim
    s['sim_seconds'] = (last_s.utime / 1e6) if last_s else None
    s['wall_seconds'] = wall
    s['realtime_factor'] = (s['sim_seconds'] / wall) if (wall and s['sim_seconds']) else None
    s['final_controller_status'] = fc is not None
    s['final_sim_status'] = fs is not None
    if last_c:
        s.update({'ticks': last_c.tick, 'deadline_misses': last_c.deadline_misses,
                  'max_tick_us': last_c.max_tick_us, 'tick_period_us': last_c.tick_period_us,
                  'mode_final': last_c.mode_name or logread.MODE_NAMES.get(last_c.mode),
                  'safe_stops': last_c.safe_stops,
                  'stop_reason': logread.STOP_NAMES.get(last_c.stop_reason, str(last_c.stop_reason)),
                  'stop_detail': last_c.stop_detail,
                  'states_received': last_c.states_received,
                  'states_rejected': last_c.states_rejected,
                  'saturations': last_c.saturations})
    if last_s:
        s['sim_status'] = logread.SIM_STATUS_NAMES.get(last_s.status, str(last_s.status))
        s['sim_detail'] = last_s.detail
        s['sim'] = {'physics_steps': last_s.physics_steps, 'physics_hz': last_s.physics_hz,
                    'control_hz': last_s.control_hz, 'lockstep': last_s.lockstep,
                    'realtime_factor': last_s.realtime_factor,
                    'kinetic_energy': last_s.kinetic_energy,
                    'commands_received': last_s.commands_received,
                    'commands_rejected': last_s.commands_rejected,
                    'command_timeouts': last_s.command_timeouts,
                    'overruns': last_s.overruns}
    pub = {}
    for m in (fc, fs):
        if m is not None:
            for chn, n in zip(m.published_channel, m.published_count):
                pub[chn] = pub.get(chn, 0) + int(n)
    s['messages_published'] = pub
    if rl is not None:
        s.update(logread.figures(rl))
    logged = s.get('messages_logged', {})
    s['messages_match'] = bool(pub) and all(logged.get(k, 0) == v for k, v in pub.items())
    if pub and not s['messages_match']:
        lost = {k: v - logged.get(k, 0) for k, v in pub.items() if logged.get(k, 0) != v}
        s['failures'].append(f'the log is incomplete (published - logged per channel: {lost}; '
                             f'recorder {r.logger_kind})')
    s['logger_flush_interval_ms'] = LOGGER_FLUSH_MS
    s['logger_death'] = _logger_death(r) if r.logger_died_wall_us is not None else None
    if s['logger_death']:
        d = s['logger_death']
        s['failures'].append(
            f"the bus recorder died mid-run ({d['exit']}): the log reads back "
            f"{d['log_events']} events up to {d['log_ends_ms_before_death_noticed']} ms before "
            f"its death was noticed (flush interval {LOGGER_FLUSH_MS} ms)"
            + (f", a partly written last event of {d['log_truncated_tail_bytes']} bytes ignored"
               if d['log_truncated_tail_bytes'] else '')
            if d['log_readable'] else f"the bus recorder died mid-run ({d['exit']}) and the log "
            f"does not read back: {d['log_error']}")
    s['scenario_values'] = {k: scn.KEYS[k].format(v) for k, v in sc.as_dict().items()}
    # what the firmware runs where it differs (Q15.16), with the largest relative difference
    s['scenario_effective_values'] = {k: {'value': e, 'relative_difference': rel}
                                      for k, (e, rel) in scn.effective_values(sc).items()}
    _compliance_figures(s, sc, rl, last_c, last_s)
    _field_figures(s, sc, rl, last_c)
    _obstacle_figures(s, sc, last_s)
    _drive_figures(s, last_s)
    _wrist_figures(s, sc, rl)
    _signed_figures(s, r, last_c, last_s)
    s['target'] = sc['target']
    if sc['target'] == 'm3' and r.m3_counts:
        from . import m3ticks
        fig, fails = m3ticks.figures(r.m3_counts, sc['m3_tick_budget'],
                                     last_c.tick if last_c else None)
        s.update(fig)
        s['failures'] += fails
    # verdict
    ec = s['exit_codes']
    s['firmware_killed_at_s'] = r.fw_killed_at
    s['sim_killed_at_s'] = r.sim_killed_at
    _fault_figures(s, r, rl, last_c, last_s)
    for n in ('sim', 'firmware', 'logger'):
        if n == 'firmware' and r.fw_killed_at is not None:
            continue                      # killed on purpose (fault_kill_firmware_at)
        if n == 'sim' and r.sim_killed_at is not None:
            continue                      # killed on purpose (fault_kill_sim_at)
        if n in ec and ec[n] not in (0, None) and not any(n in f for f in s['failures']):
            s['failures'].append(f'{n} {r.children[n].exit_desc()}')
    if last_s and s.get('sim_status') != 'DONE' and r.sim_killed_at is None:
        s['failures'].append(f"sim status {s['sim_status']}: {s['sim_detail']}")
    if 'sim' in ec and fs is None and r.sim_killed_at is None:
        s['failures'].append('no final SIM_STATUS')
    if 'firmware' in ec and fc is None and r.fw_killed_at is None:
        s['failures'].append('no final CONTROLLER_STATUS')
    s['expect'] = sc['expect']
    s['expect_met'], why = _expectation(s, sc['expect'])
    _brake_diagnosis(s, rl)
    _realtime_figures(s, sc)
    if not s['expect_met']:
        if s.get('realtime_starved'):
            why += ('; the run was starved (the realtime line): the host, not necessarily the '
                    'controller; clock=lockstep runs the same scenario without load effects')
        s['failures'].append(f"expected {sc['expect']}: {why}")
    s['ok'] = not s['failures']
    return s, rl


def _brake_diagnosis(s, rl):
    """The latest drive brake episode against the log: the largest wall-clock gaps (as the
    recorder received them) between consecutive ARM_STATE and between consecutive ARM_COMMAND
    in the 10 ms of sim time before it. A sim that was descheduled publishes no state for a
    while and then catches up back to back, without reading the bus between those periods, so
    its drive's watchdog sees no fresh command (a load effect, the firmware on time); a
    firmware that stopped publishing shows as the command gap."""
    s['drive_brake_gaps_ms'] = None
    t = s.get('drive_brake_engaged_s')
    if t is None or rl is None or not len(rl.state.get('utime', [])) or \
            not len(rl.command.get('utime', [])):
        return
    import numpy as np
    out = {}
    for name, m in (('state', rl.state), ('command', rl.command)):
        u, tl = m['utime'] / 1e6, m['t_log'] / 1e3
        a, b = np.searchsorted(u, t - 0.010), np.searchsorted(u, t, side='right')
        out[name] = round(float(np.max(np.diff(tl[max(0, a - 1):b]))), 2) if b - a >= 1 else None
    s['drive_brake_gaps_ms'] = out


def _signed_figures(s, r, last_c, last_s):
    """Signed messages (docs/signing.md): the key used and, per process, how many signed
    messages it accepted and rejected by reason (its final status)."""
    k = getattr(r, 'bus_key', None)
    s['bus_key'] = {'path': k.path, 'key_id': k.id, 'generated': k.created} if k else None
    sm = {}
    for name, m in (('firmware', last_c), ('sim', last_s)):
        if m is not None and hasattr(m, 'signed_rejected'):
            sm[name] = {'accepted': int(m.signed_accepted),
                        'rejected': {why: int(n) for why, n in zip(signing.REASONS,
                                                                   m.signed_rejected)}}
    s['signed_messages'] = sm


def _logger_death(r):
    """What is left of the log of a recorder that died mid-run: events that read back, the
    wall time of the last one against the moment tools/run saw the recorder dead (within one
    pass of its 10 ms loop), a partly written last event."""
    from . import logread
    d = {'exit': r.children['logger'].exit_desc(), 'noticed_wall_us': r.logger_died_wall_us,
         'flush_interval_ms': LOGGER_FLUSH_MS}
    try:
        n, last_us, tail = logread.tail_info(r.log_file)
    except (OSError, ValueError) as e:
        d.update(log_readable=False, log_error=f'{type(e).__name__}: {e}')
        return d
    d.update(log_readable=True, log_events=n, log_last_event_wall_us=last_us,
             log_truncated_tail_bytes=tail,
             log_ends_ms_before_death_noticed=(round((r.logger_died_wall_us - last_us) / 1e3, 1)
                                               if last_us is not None else None))
    return d


def _compliance_figures(s, sc, rl, last_c, last_s):
    """Wall runs: the compensator, the eq. (39) bound and the contact judgement."""
    if last_c is not None:
        s['h0'] = last_c.h0
        s['h_time_constant'] = last_c.h_time_constant
        s['h0_bound'] = last_c.h0_bound if last_c.path_mode else None
        s['h0_bound_t'] = last_c.h0_bound_t if last_c.path_mode else None
        s['h0_satisfies_bound'] = bool(last_c.h0_satisfies_bound) if last_c.path_mode else None
        s['sigma_min_inf_ticks'] = last_c.sigma_min_inf or None
        s['contact_entries'] = last_c.contact_entries
    if last_s is not None:
        s['max_penetration_m'] = last_s.max_penetration
        s['contact_steps'] = last_s.contact_steps
    if sc['wall_position'] is None or rl is None:
        return
    from . import contact
    s['wall_normal'] = list(sc.wall_normal())
    s.update(contact.judge(rl, sc.wall_normal(), sc['judge_window'], sc['contact_force'][0],
                           sc['contact_force'][1]))


def _field_figures(s, sc, rl, last_c):
    """Field runs (harmonic velocity control): goal, path, contact, learning, the field."""
    if not sc.field_mode():
        return
    import numpy as np
    from . import logread
    s['reached_goal'] = s.get('mode_final') == 'AT_GOAL'
    s['no_path'] = s.get('mode_final') == 'NO_PATH'
    s['time_to_goal_s'] = None
    s['path_length_rad'] = None
    if rl is not None and len(rl.command['mode']):
        at = np.flatnonzero(rl.command['mode'] == 3)
        if len(at):
            s['time_to_goal_s'] = round(float(rl.command['utime'][at[0]]) / 1e6, 4)
        th = rl.state['theta']
        ok = np.isfinite(th).all(axis=1)
        if ok.sum() > 1:
            s['path_length_rad'] = round(float(np.sum(np.linalg.norm(np.diff(th[ok], axis=0),
                                                                     axis=1))), 4)
        te = rl.state['tau_ext']
        if len(te):
            s['max_tau_ext_Nm'] = round(float(np.nanmax(np.linalg.norm(te, axis=1))), 4)
            # where the contacts were: the end point's distance to the nearest box while the
            # sensed external torque is above the contact threshold (2 N m), the median over
            # those samples. A contact at the end point keeps it within about the link radius
            # (0.03 m: link 2's capsule covers the 0.02 m tool sphere); several centimetres
            # mean a link body touched
            boxes = list(sc['obstacles']) + list(sc['hidden_obstacles'])
            inc = (np.linalg.norm(te, axis=1) > 2.0) & ok
            s['end_point_clearance_in_contact_m'] = None
            if boxes and inc.any():
                t = th[inc]
                tip = np.stack(fk(t[:, 0], t[:, 1], np)[1], 1)
                dmin = np.full(len(tip), np.inf)
                for b in boxes:
                    dx = np.maximum(np.maximum(b[0] - tip[:, 0], 0.0), tip[:, 0] - b[2])
                    dy = np.maximum(np.maximum(b[1] - tip[:, 1], 0.0), tip[:, 1] - b[3])
                    dmin = np.minimum(dmin, np.hypot(dx, dy))
                s['end_point_clearance_in_contact_m'] = round(float(np.median(dmin)), 4)
    if last_c is not None and last_c.field_mode:
        s['final_phi'] = last_c.phi
        s['field_status_final'] = {0: 'OK', 1: 'NO_PATH', 2: 'IN_OBSTACLE', 3: 'AT_GOAL',
                                   4: 'OUTSIDE'}.get(last_c.field_status, str(last_c.field_status))
        s['contacts_sensed'] = last_c.contacts
        s['equipotential_ticks'] = last_c.equipotential_ticks
        s['singular_ticks'] = last_c.singular_ticks
        s['side_flips'] = last_c.side_flips
        s['virtual_blocks'] = last_c.virtual_blocks
        s['learned_cells'] = last_c.learned_cells
        s['field_residual'] = last_c.field_residual
        s['relax_budget'] = last_c.relax_budget
        s['relax_work_max'] = last_c.relax_work_max
        s['relax_ticks'] = last_c.relax_ticks
        s['max_tick_relax_us'] = last_c.max_tick_relax_us
        if last_c.relax_work_max > last_c.relax_budget:
            s['failures'].append(f'a tick spent {last_c.relax_work_max} cell visits on the field, '
                                 f'more than relax_budget = {last_c.relax_budget}')
    f = rl.final_field() if rl is not None else None
    if f is not None:
        s['field_cells'] = [f.rows, f.cols]
        s['learned_cells_logged'] = f.n_learned
    # contact encounters: the sim's ground truth against the firmware's CONTACT mode
    from . import encounters
    s.update(encounters.figures(rl, sc['contact_sensing'], sc.values.get('following_force')))


DRIVE_CAUSES = {0: None, 1: 'WATCHDOG', 2: 'REQUEST'}


FW_REJECT_FIELDS = ('duplicate', 'stale', 'time', 'invalid', 'frozen', 'malformed')
SIM_REJECT_FIELDS = ('duplicate', 'stale', 'invalid', 'malformed')


def _fault_figures(s, r, rl, last_c, last_s):
    """Fault injection (docs/faults.md): what was injected (the sim's counts by window kind,
    the kills), what each process refused by reason, the worst watchdog latency, recoveries and
    the reference jump at them (from the log: the first command after a SAFE_STOP run whose
    mode is not SAFE_STOP, |theta_d - theta| of the state it answers)."""
    import numpy as np
    inj = {}
    if last_s is not None:
        inj.update({n: int(c) for n, c in zip(last_s.fault_name, last_s.fault_count)})
    if r.fw_killed_at is not None:
        inj['kill_firmware'] = 1
    if r.sim_killed_at is not None:
        inj['kill_sim'] = 1
    s['faults_injected'] = inj
    rej = {}
    if last_c is not None:
        rej['firmware'] = {k: int(getattr(last_c, 'rejected_' + k)) for k in FW_REJECT_FIELDS}
    if last_s is not None:
        rej['sim'] = {k: int(getattr(last_s, 'commands_rejected_' + k)) for k in SIM_REJECT_FIELDS}
    s['rejected_messages'] = rej
    timeout_stop = last_c is not None and last_c.stop_latency_ticks > 0
    s['safe_stop_latency_ticks'] = int(last_c.stop_latency_ticks) if timeout_stop else None
    s['recovered'] = int(last_c.recoveries) if last_c is not None else 0
    s['recover_states'] = int(last_c.recover_states) if last_c is not None else None
    s['reference_jump_avoided_rad'] = (float(last_c.ref_jump_avoided)
                                       if last_c is not None and last_c.recoveries else None)
    s['max_reference_jump_rad'] = None
    if rl is None or not len(rl.command.get('mode', [])) or not s['recovered']:
        return
    cm, st = rl.command, rl.state
    theta_of = {int(q): i for i, q in enumerate(st['seq'].tolist())}
    mode = cm['mode']
    worst = None
    for k in range(1, len(mode)):
        if mode[k - 1] == 5 and mode[k] != 5:
            i = theta_of.get(int(cm['state_seq'][k]))
            if i is None:
                continue
            j = float(np.max(np.abs(cm['theta_d'][k] - st['theta'][i])))
            worst = j if worst is None else max(worst, j)
    s['max_reference_jump_rad'] = worst


def _drive_figures(s, last_s):
    """The servo drive's latest braking episode (sim_drive.h), ground truth from the last
    SIM_STATUS: when it began (sim time) and why, the joint rates then, when every
    |theta_dot| fell below 1e-3 rad/s (rest) and the angle travelled while braking (to rest,
    or to the release when fresh commands ended the episode first). Null fields
    when the drive never braked (or no SIM_STATUS arrived)."""
    s['drive_brake_episodes'] = last_s.drive_brake_episodes if last_s else None
    ep = last_s is not None and last_s.drive_brake_episodes > 0
    s['drive_brake_engaged_s'] = last_s.drive_brake_t if ep else None
    s['drive_brake_cause'] = DRIVE_CAUSES.get(last_s.drive_brake_cause) if ep else None
    s['drive_braking_at_end'] = bool(last_s.drive_braking) if ep else None
    s['drive_rate_at_brake_rad_s'] = list(last_s.drive_rate_at_brake) if ep else None
    rest = ep and last_s.drive_rest_t >= 0.0
    s['rest_after_stop_s'] = (last_s.drive_rest_t - last_s.drive_brake_t) if rest else None
    s['drive_stop_angle_rad'] = list(last_s.drive_stop_angle) if ep else None


OBSTACLE_FIELDS = ('min_clearance_m', 'contacts', 'max_contact_force_N', 'links_touched',
                   'hidden_touched')


def _obstacle_figures(s, sc, last_s):
    """Obstacle ground truth from the last SIM_STATUS (the final one when there is one):
    always present, null when the scenario has no obstacles (or no SIM_STATUS arrived)."""
    for k in OBSTACLE_FIELDS:
        s[k] = None
    if not sc.has_obstacles() or last_s is None:
        return
    s['min_clearance_m'] = last_s.min_clearance
    s['contacts'] = last_s.obstacle_contacts
    s['max_contact_force_N'] = last_s.max_obstacle_force
    s['links_touched'] = [bool(x) for x in last_s.link_touched]
    s['hidden_touched'] = bool(last_s.hidden_touched)


# planar block of the 6 x 6 task accommodation: x, y, rotation about z
WRIST_PLANAR = (0, 1, 5)


def wrist_rel_err(meas, cmd):
    """Largest |meas - cmd| relative to the largest |cmd| of its block (translation 3 x 3,
    rotation 3 x 3, the coupling blocks relative to the geometric mean of the two)."""
    import numpy as np
    meas, cmd = np.asarray(meas, float), np.asarray(cmd, float)
    mt = np.abs(cmd[:3, :3]).max() or 1.0
    mr = np.abs(cmd[3:, 3:]).max() or 1.0
    scale = np.empty((6, 6))
    scale[:3, :3], scale[3:, 3:] = mt, mr
    scale[:3, 3:] = scale[3:, :3] = np.sqrt(mt * mr)
    return float(np.max(np.abs(meas - cmd) / scale))


def _wrist_figures(s, sc, rl):
    """Passive wrist runs: the damper design in force and the identification."""
    if sc['wrist'] != 'passive':
        return
    import numpy as np
    s['wrist'] = 'passive'
    s['wrist_tolerance'] = sc['wrist_tolerance']
    cfg = rl.wrist_config if rl is not None else None
    st = rl.wrist_state[-1] if rl is not None and rl.wrist_state else None
    s['wrist_config_published'] = cfg is not None
    s['wrist_config_seq_acknowledged'] = st.config_seq if st is not None else None
    if cfg is None:
        s['wrist_identify_detail'] = ('no WRIST_CONFIG in the log: the firmware refused the '
                                      'requested accommodation (firmware.log says why)')
        return
    cmd = np.array(cfg.at)
    s['wrist_center'] = list(cfg.center)
    s['wrist_dampers'] = {'own': list(cfg.own), 'parallel': [list(r) for r in cfg.parallel],
                          'cross': [list(r) for r in cfg.cross]}
    s['wrist_Aj'] = [list(r) for r in cfg.aj]
    p = list(WRIST_PLANAR)
    s['wrist_At_commanded'] = {'planar': cmd[np.ix_(p, p)].tolist(), 'full': cmd.tolist()}
    if st is None:
        s['wrist_identify_detail'] = 'no WRIST_STATE in the log'
        return
    s['wrist_end_stop_steps'] = st.end_stop_steps
    s['wrist_At_realised'] = np.array(st.at_realised).tolist()
    if st.identify != 3:
        s['wrist_identify_detail'] = ('identification off (wrist_identify = off)' if st.identify == 0
                                      else f'identification not finished (state {st.identify})')
        return
    meas = np.array(st.at_measured)
    s['wrist_At_measured'] = {'planar': meas[np.ix_(p, p)].tolist(), 'full': meas.tolist()}
    s['wrist_push'] = list(st.push)
    s['wrist_At_rel_err'] = wrist_rel_err(meas, cmd)
    # the planar block alone: x, y against the translational scale, theta_z the rotational one
    e = np.abs(meas - cmd)
    mt, mr = np.abs(cmd[:3, :3]).max() or 1.0, np.abs(cmd[3:, 3:]).max() or 1.0
    sc3 = np.array([[mt, mt, np.sqrt(mt * mr)], [mt, mt, np.sqrt(mt * mr)],
                    [np.sqrt(mt * mr), np.sqrt(mt * mr), mr]])
    s['wrist_At_rel_err_planar'] = float(np.max(e[np.ix_(p, p)] / sc3))
    s['wrist_At_diag_rel_err'] = (np.abs(np.diag(meas) - np.diag(cmd)) / np.abs(np.diag(cmd))).tolist()
