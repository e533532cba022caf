"""The summary lines tools/run prints at the end of a run (from its summary.json dict)."""
from .verdict import STARVED_SHARE, field_verdict


def _fmt_pair(v, fmt='{:.4f}'):
    return 'n/a' if v is None else ', '.join(fmt.format(x) if x is not None else 'nan' for x in v)


def print_summary(s):
    print('---- summary ' + '-' * 50)
    where = ', on the M3 in QEMU' if s.get('target') == 'm3' else ''
    nw = len(s.get('warnings') or [])
    print(f"scenario        {s['scenario']} ({s['clock']}{where})   "
          f"{'OK' if s['ok'] else 'FAILED'}"
          + (f" with {nw} warning(s)" if nw else ''))
    if s.get('sim_seconds') is not None and s.get('wall_seconds'):
        print(f"time            {s['sim_seconds']:.3f} s simulated in {s['wall_seconds']:.3f} s "
              f"wall (x{s['realtime_factor']:.2f} real time)")
    if 'ticks' in s:
        if s.get('target') == 'm3':
            from . import m3ticks
            line = m3ticks.summary_line(s)
            if line:
                print(line)
        tick = ('tick time on the M3: the m3 line' if s.get('target') == 'm3'
                else f"max tick {s['max_tick_us']} us")
        print(f"firmware        {s['ticks']} ticks, {s['deadline_misses']} deadline misses, "
              f"{tick}, final mode {s['mode_final']}, "
              f"{s['safe_stops']} safe stop(s), stop reason {s['stop_reason']}"
              + (f" ({s['stop_detail']})" if s.get('stop_detail') else '')
              + (f", first SAFE_STOP command at t = {s['first_safe_stop_s']:.3f} s"
                 if s.get('first_safe_stop_s') is not None else ''))
    if 'sim_status' in s:
        sim = s['sim']
        late = (f"{sim['command_timeouts']} lockstep waits timed out" if s['clock'] == 'lockstep'
                else f"{sim.get('overruns', 0)} overruns (periods finished after their deadline)")
        print(f"sim             {s['sim_status']}" + (f" ({s['sim_detail']})" if s['sim_detail'] else '')
              + f", {sim['commands_received']} commands received, {late}")
    if s.get('realtime_starved') is not None:
        sched = s.get('scheduling') or {}
        pol = ', '.join(f'{n} {sched[n]}' for n in ('firmware', 'sim') if n in sched)
        ov = s.get('sim_overrun_share')
        brakes = (f"drive watchdog brake {s['drive_brake_episodes']} episode(s)"
                  if s.get('drive_brake_cause') == 'WATCHDOG' else 'no drive watchdog brake')
        counts = (f"{s['deadline_misses']} deadline misses ({s['deadline_miss_share'] * 100:.2g} % "
                  f"of ticks), {s['sim'].get('overruns', 0)} sim overruns"
                  + (f" ({ov * 100:.2g} % of periods)" if ov is not None else '') + f", {brakes}")
        verdict = ('STARVED (the processes were not scheduled in time): ' + counts
                   + '; the figures show the host\'s load as well as the controller'
                   if s['realtime_starved'] else
                   f"kept real time (late work within {STARVED_SHARE * 100:g} %): {counts}")
        print(f"realtime        {verdict}; scheduling {pol}")
    sm = s.get('signed_messages') or {}
    if any(v['accepted'] or any(v['rejected'].values()) for v in sm.values()):
        print('signed          ' + '; '.join(
            f"{n} {v['accepted']} accepted, {sum(v['rejected'].values())} rejected"
            + (' (' + ', '.join(f'{w} {c}' for w, c in v['rejected'].items() if c) + ')'
               if any(v['rejected'].values()) else '') for n, v in sm.items()))
    mrad = lambda v: None if v is None else [None if x is None else x * 1e3 for x in v]
    print(f"tracking        rms {_fmt_pair(mrad(s.get('tracking_rms_rad')), '{:.3g}')} mrad, "
          f"max {_fmt_pair(mrad(s.get('max_tracking_err_rad')), '{:.3g}')} mrad (joints 1, 3; "
          f"{s.get('tracking_samples', 0)} samples)")
    pub, logd = s['messages_published'], s.get('messages_logged', {})
    chans = sorted(set(pub) | set(logd))
    print('messages        ' + '; '.join(f"{c} {pub.get(c, '-')}/{logd.get(c, 0)}" for c in chans)
          + '  (published/logged)' + ('' if s['messages_match'] else '  MISMATCH'))
    if s.get('h0_bound') is not None:
        print(f"compliance      H0 {s['h0']:.6g} m/N, eq. (39) bound {s['h0_bound']:.4g} m/N "
              f"(inf sigma_min(J Kp^-1 J^T) along the path; {s['sigma_min_inf_ticks'] or 0:.4g} "
              f"over the ticks): H0 {'satisfies' if s['h0_satisfies_bound'] else 'violates'} "
              f"the bound")
    if s.get('contact_verdict') is not None or s.get('normal_force_max_N') is not None:
        mean, pp = s.get('normal_force_mean_N'), s.get('normal_force_pp_N')
        w = s.get('judge_window_s') or [None, None]
        win = f"{w[0]:.2f}-{w[1]:.2f} s" if w[0] is not None else 'n/a'
        print(f"contact         {s.get('contact_verdict')}: normal force over {win} mean "
              + (f"{mean:.2f} N, peak-to-peak {pp:.3f} N" if mean is not None else 'n/a')
              + f"; lost {s.get('contact_lost_count')} time(s), max penetration "
              + (f"{s['max_penetration_m'] * 1e3:.3f} mm" if s.get('max_penetration_m') is not None
                 else 'n/a'))
    if 'reached_goal' in s:
        ttg = s.get('time_to_goal_s')
        print(f"field           {field_verdict(s)}"
              + (f" at t = {ttg:.2f} s" if ttg is not None and s['reached_goal'] else '')
              + f", path {s.get('path_length_rad') or 0:.3f} rad, final phi {s.get('final_phi', 0):.3g}; "
              f"contact sensed {s.get('contacts_sensed', 0)} time(s), equipotential "
              f"{s.get('equipotential_ticks', 0)} ticks ({s.get('singular_ticks', 0)} singular), "
              f"{s.get('learned_cells', 0)} learned cell(s); relaxation at most "
              f"{s.get('relax_work_max', 0)} of {s.get('relax_budget', 0)} cell visits per tick")
    if s.get('contact_encounters') is not None:
        from .encounters import summary_line
        print(summary_line(s))
    if s.get('drive_brake_engaged_s') is not None:
        rest = (f"at rest {s['rest_after_stop_s']:.3f} s later" if s['rest_after_stop_s'] is not None
                else 'released by fresh commands before it was at rest'
                if s.get('drive_braking_at_end') is False else 'not at rest by the end')
        w, a = s['drive_rate_at_brake_rad_s'], s['drive_stop_angle_rad']
        print(f"drive           braked by {s['drive_brake_cause']} at t = "
              f"{s['drive_brake_engaged_s']:.3f} s from {w[0]:.3f}, {w[1]:.3f} rad/s, {rest}, "
              f"stopping angle {a[0] * 1e3:.1f}, {a[1] * 1e3:.1f} mrad "
              f"({s['drive_brake_episodes']} episode(s))")
    rej = s.get('rejected_messages') or {}
    refused = {p: {k: n for k, n in r.items() if n} for p, r in rej.items()}
    if s.get('faults_injected') or any(refused.values()) or s.get('recovered'):
        inj = ', '.join(f'{k} {n}' for k, n in s.get('faults_injected', {}).items()) or 'none'
        ref = '; '.join(f"{p} " + (', '.join(f'{k} {n}' for k, n in r.items()) or 'none')
                        for p, r in refused.items())
        lat = s.get('safe_stop_latency_ticks')
        jump = s.get('max_reference_jump_rad')
        print(f"faults          injected: {inj}; refused: {ref}"
              + (f"; watchdog stop {lat} tick(s) after the timeout" if lat is not None else '')
              + (f"; recovered {s['recovered']}x, reference jump {jump * 1e3:.4f} mrad"
                 if s.get('recovered') and jump is not None else ''))
    if s.get('min_clearance_m') is not None:
        lt = s['links_touched']
        print(f"obstacles       min clearance {s['min_clearance_m'] * 1e3:.2f} mm, "
              f"{s['contacts']} contact(s), max force {s['max_contact_force_N']:.2f} N, "
              f"touched: link 1 {'yes' if lt[0] else 'no'}, link 2 {'yes' if lt[1] else 'no'}, "
              f"hidden box {'yes' if s['hidden_touched'] else 'no'}")
    if s.get('wrist') == 'passive':
        if s.get('wrist_At_rel_err') is not None:
            dc = [s['wrist_At_commanded']['full'][i][i] for i in range(6)]
            dm = [s['wrist_At_measured']['full'][i][i] for i in range(6)]
            # the accommodation's diagonal: translations x, y, z in m/(N s), rotations in
            # rad/(N m s) (the wrist_task key's units)
            print('wrist           A_t diag [x, y, z m/(N s); rx, ry, rz rad/(N m s)] commanded '
                  + ' '.join(f'{x:.5g}' for x in dc)
                  + '; measured ' + ' '.join(f'{x:.5g}' for x in dm)
                  + f"; rel err {s['wrist_At_rel_err']:.3g} (tolerance {s['wrist_tolerance']:g})")
        else:
            print(f"wrist           passive, {s.get('wrist_identify_detail', 'no identification')}")
    for name in ('passive', 'rigid'):
        c = s.get('wrist_contact_' + name)
        if c:
            mean, pp = c.get('normal_force_mean_N'), c.get('normal_force_pp_N')
            print(f"wrist {name:8s}  contact {c.get('contact_verdict')}"
                  + (f" ({c['clock']})" if c.get('clock') else '')
                  + (f", normal force mean {mean:.2f} N, peak-to-peak {pp:.3f} N" if mean is not None else '')
                  + f"; expect {c['expect']}: {'met' if c['expect_met'] else 'NOT met'}")
    print(f"expect          {s['expect']}: {'met' if s['expect_met'] else 'NOT met'}")
    print(f"log             {s['log_file']}")
    for w in s.get('warnings') or []:
        print(f'WARNING: {w}')
    for f in s['failures']:
        print(f'FAILED: {f}')
