"""Validation across keys (a value allowed alone, refused with another) and the geometry
checks that spare a bad scenario a process start: the start pose clear of the boxes, the
field's goal, the wall scenario's end-point path as the firmware will demand it."""
import math

from .kin import ARM_L1, ARM_L2, fk
from .scenario_schema import KEYS
from .scenario_values import _fmt_num


def _cross_check(sc):
    v, o, errors = sc.values, sc.origin, []
    if v['physics_hz'] % v['control_hz'] != 0 or v['physics_hz'] < v['control_hz']:
        errors.append(f"{o['physics_hz']}: key 'physics_hz': value '{v['physics_hz']}' is not "
                      f"allowed with control_hz = {v['control_hz']} ({o['control_hz']}); "
                      f"expected a multiple of control_hz")
    if 1000000 % v['control_hz'] != 0:
        errors.append(f"{o['control_hz']}: key 'control_hz': value '{v['control_hz']}' is not "
                      f"allowed; expected a divisor of 1000000 (whole-microsecond period)")
    if v['status_hz'] > v['control_hz']:
        errors.append(f"{o['status_hz']}: key 'status_hz': value '{v['status_hz']}' is not "
                      f"allowed; expected at most control_hz = {v['control_hz']}")
    if v['fault_kill_firmware_at'] is not None and v['clock'] != 'realtime':
        errors.append(f"{o['fault_kill_firmware_at']}: key 'fault_kill_firmware_at' is not "
                      f"allowed with clock = {v['clock']} ({o['clock']}); expected clock = "
                      f"realtime (a lockstep sim waits for the answers of a killed firmware)")
    for fw in v['faults']:
        if fw[1] >= v['duration']:
            errors.append(f"{o['faults']}: key 'faults': window '{fw[0]}@{_fmt_num(fw[1])}' is not "
                          f"allowed; expected a START before duration = "
                          f"{KEYS['duration'].format(v['duration'])} s")
    if v['expect'] == 'RECOVERED' and v['recover_states'] == 0:
        errors.append(f"{o['expect']}: key 'expect': value 'RECOVERED' is not allowed with "
                      f"recover_states = 0 ({o['recover_states']}); expected recover_states >= 1")
    for k in ('fault_silence_at', 'fault_nan_at', 'fault_drop_state_at', 'fault_kill_firmware_at',
              'fault_kill_sim_at'):
        if v[k] is not None and v[k] >= v['duration']:
            errors.append(f"{o[k]}: key '{k}': value '{KEYS[k].format(v[k])}' is not allowed; "
                          f"expected 'off' or a time before duration = "
                          f"{KEYS['duration'].format(v['duration'])} s")
    if v['command_delay'] == 0 and v['clock'] == 'realtime':
        errors.append(f"{o['command_delay']}: key 'command_delay': value '0' is not allowed with "
                      f"clock = realtime ({o['clock']}); expected at least 1 (in real time a "
                      f"command cannot act before it is computed) or clock = lockstep")
    if v['contact_force'][1] >= v['contact_force'][0]:
        errors.append(f"{o['contact_force']}: key 'contact_force': value "
                      f"'{KEYS['contact_force'].format(v['contact_force'])}' is not allowed; "
                      f"expected on > off")
    errors += _check_field(sc)
    errors += _check_start_clear(sc)
    if v['wrist'] == 'rigid':
        for k in ('wrist_identify', 'wrist_compare'):
            if v[k] != 'off':
                errors.append(f"{o[k]}: key '{k}': value '{v[k]}' is not allowed with wrist = rigid "
                              f"({o['wrist']}); expected 'off' or wrist = passive")
    if v['expect'] == 'WRIST_IDENTIFIED' and v['wrist_identify'] != 'on':
        errors.append(f"{o['expect']}: key 'expect': value 'WRIST_IDENTIFIED' is not allowed with "
                      f"wrist_identify = {v['wrist_identify']} ({o['wrist_identify']}); expected "
                      f"wrist = passive and wrist_identify = on")
    if v['wall_position'] is not None:
        errors += _check_wall_path(sc)
        period = 1.0 / v['control_hz']
        if v['h_time_constant'] < period / 16:
            errors.append(f"{o['h_time_constant']}: key 'h_time_constant': value "
                          f"'{KEYS['h_time_constant'].format(v['h_time_constant'])}' is not allowed "
                          f"with control_hz = {v['control_hz']}; expected at least 1/16 of the "
                          f"control period ({_fmt_num(period / 16)} s)")
        if o['waypoints'] != 'default':
            sc.warnings.append(f"waypoints ({o['waypoints']}) are not used: wall_position is set, "
                               f"the firmware follows the end-point path")
        tail = v['duration'] - sc.end_point_path_total()
        if tail < v['judge_window']:
            sc.warnings.append(f"the wall path takes {_fmt_num(round(sc.end_point_path_total(), 6))} s and "
                               f"duration = {KEYS['duration'].format(v['duration'])} s: the last "
                               f"judge_window = {KEYS['judge_window'].format(v['judge_window'])} s "
                               f"of the run is not all after the slide")
        return errors
    if sc.field_mode():
        return errors
    if v['expect'] == 'NO_PATH':
        errors.append(f"{o['expect']}: key 'expect': value 'NO_PATH' is not allowed without the "
                      f"harmonic field; expected another outcome (or set goal / goal_ws)")
    if v['expect'] in ('CONTACT_STABLE', 'CONTACT_OSCILLATING', 'CONTACT'):
        errors.append(f"{o['expect']}: key 'expect': value '{v['expect']}' is not allowed without "
                      f"a wall; expected NO_SAFE_STOP, AT_GOAL or SAFE_STOP:<reason> (or set wall_position)")
    w0 = v['waypoints'][0]
    if max(abs(w0[0] - v['theta0'][0]), abs(w0[1] - v['theta0'][1])) > 1e-3:
        sc.warnings.append(f"theta0 = {KEYS['theta0'].format(v['theta0'])} differs from the first "
                           f"waypoint {_fmt_num(w0[0])},{_fmt_num(w0[1])}: the reference starts "
                           f"with a step")
    total = sum(w[2] for w in v['waypoints'][1:])
    if total > v['duration']:
        sc.warnings.append(f"the waypoints take {_fmt_num(total)} s, longer than duration = "
                           f"{KEYS['duration'].format(v['duration'])} s")
    return errors


def box_segment_distance(box, a, c):
    """Signed distance (m) in the x-y plane from the segment a-c to the box (x0, y0, x1, y1):
    apart > 0, else minus the depth of the segment's deepest point; sim_box_segment_distance."""
    x0, y0, x1, y1 = box

    def depths(p):
        return [p[0] - x0, x1 - p[0], p[1] - y0, y1 - p[1]]
    f0, f1 = depths(a), depths(c)
    best = max(min(f0), min(f1))
    for i in range(4):
        for j in range(i + 1, 4):
            den = (f1[j] - f0[j]) - (f1[i] - f0[i])
            if den != 0.0:
                t = (f0[i] - f0[j]) / den
                if 0.0 < t < 1.0:
                    best = max(best, min(f0[k] + t * (f1[k] - f0[k]) for k in range(4)))
    if best >= 0.0:
        return -best

    def pt_box(p):
        return math.hypot(max(x0 - p[0], 0.0, p[0] - x1), max(y0 - p[1], 0.0, p[1] - y1))

    def pt_seg(p):
        ux, uy = c[0] - a[0], c[1] - a[1]
        n2 = ux * ux + uy * uy
        t = 0.0 if n2 == 0.0 else min(1.0, max(0.0, ((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / n2))
        return math.hypot(p[0] - a[0] - t * ux, p[1] - a[1] - t * uy)
    return min([pt_box(a), pt_box(c)] + [pt_seg(q) for q in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))])


TOOL_RADIUS = 0.02   # m, sim/sim_wall.h SIM_TOOL_RADIUS


def _check_start_clear(sc):
    """The sim refuses a start where a link overlaps a box: say so first, with the keys."""
    v, o = sc.values, sc.origin
    t1, t3 = v['theta0']
    e, p = fk(t1, t3)
    geoms = [('link 1', (0.0, 0.0), e, v['link_radius'][0]), ('link 2', e, p, v['link_radius'][1]),
             ('the tool', p, p, TOOL_RADIUS)]
    errors = []
    for key in ('obstacles', 'hidden_obstacles'):
        for i, b in enumerate(v[key], 1):
            for name, a, c, r in geoms:
                cl = box_segment_distance(b, a, c) - r
                if cl < 0.0:
                    errors.append(f"{o['theta0']}: key 'theta0': value "
                                  f"'{KEYS['theta0'].format(v['theta0'])}' puts {name} inside box "
                                  f"{i} of {key} ({o[key]}: {KEYS[key].format([b])}; penetration "
                                  f"{-cl:.4f} m with link_radius = "
                                  f"{KEYS['link_radius'].format(v['link_radius'])}); expected a "
                                  f"start where no link overlaps a box")
                    break
    return errors


def _check_field(sc):
    """The field keys among themselves and against the other modes."""
    v, o, errors = sc.values, sc.origin, []
    if v['goal'] and v['goal_ws']:
        errors.append(f"{o['goal_ws']}: key 'goal_ws' is not allowed with goal ({o['goal']}); "
                      f"expected one of them")
    for g in v['goal']:
        if abs(g[1]) > 2.8:
            errors.append(f"{o['goal']}: key 'goal': value '{KEYS['goal'].format(v['goal'])}' is "
                          f"not allowed; expected q3 in [-2.8, 2.8] rad (the joint limit)")
    a = v['admittance'][0] if v['admittance'] else None
    if a is None or a[0] < 0 or a[2] < 0 or a[0] * a[2] < a[1] * a[1]:
        errors.append(f"{o['admittance']}: key 'admittance': value "
                      f"'{KEYS['admittance'].format(v['admittance'])}' is not allowed; expected "
                      f"a symmetric positive semidefinite A: a11 >= 0, a22 >= 0, "
                      f"a11 a22 >= a12^2")
    if sc.field_mode() and v['wall_position'] is not None:
        errors.append(f"{o['wall_position']}: key 'wall_position' is not allowed with the "
                      f"harmonic field ({o['goal'] if v['goal'] else o['goal_ws']}); expected one "
                      f"of the two experiments")
    if sc.field_mode() and v['expect'] in ('CONTACT_STABLE', 'CONTACT_OSCILLATING'):
        errors.append(f"{o['expect']}: key 'expect': value '{v['expect']}' is not allowed with "
                      f"the harmonic field; expected AT_GOAL, NO_PATH, NO_SAFE_STOP or "
                      f"SAFE_STOP:<reason>")
    return errors


# What the firmware's loop_init demands of every sample of the end-point path
# (firmware/loop/loop.c path_ok, firmware/admittance/cart_ref.h): checked here first so that
# a bad wall scenario is refused with its keys named and nothing started.
_DET_MIN = 0.01                      # m^2, CART_REF_DET_MIN
_THETA3_MAX = 2.8 + 0.1              # rad, loop_config_default's accepted range


def _check_wall_path(sc):
    v, o = sc.values, sc.origin
    errors = []
    t1, t3 = v['theta0']
    x0 = fk(t1, t3)[1][0]
    if x0 >= v['wall_position']:
        errors.append(f"{o['theta0']}: key 'theta0': value '{KEYS['theta0'].format(v['theta0'])}' "
                      f"puts the end point at x = {x0:.4f} m, at or beyond the wall "
                      f"(wall_position = {KEYS['wall_position'].format(v['wall_position'])}, "
                      f"{o['wall_position']}); expected a start on the x < wall_position side")
        return errors
    pts = sc.end_point_path()
    names = ['theta0 (start)', 'approach (approach_gap, wall_path y start)',
             'press (push_depth, wall_path y start)', 'slide end (push_depth, wall_path y end)']
    prev = None
    for k in range(1, len(pts)):
        (xa, ya, _), (xb, yb, _) = pts[k - 1], pts[k]
        for i in range(0, 51):
            u = i / 50.0
            x, y = xa + u * (xb - xa), ya + u * (yb - ya)
            where = (f"the end-point path between {names[k - 1]} and {names[k]}, at "
                     f"({x:.4f}, {y:.4f}) m")
            r2 = x * x + y * y
            c3 = (r2 - ARM_L1 ** 2 - ARM_L2 ** 2) / (2 * ARM_L1 * ARM_L2)
            if not -1.0 <= c3 <= 1.0:
                errors.append(f"{o['wall_position']}: {where} is out of reach (distance "
                              f"{math.sqrt(r2):.4f} m from the shoulder; reach "
                              f"[{abs(ARM_L1 - ARM_L2):g}, {ARM_L1 + ARM_L2:g}] m): change "
                              f"wall_position, wall_path, push_depth or theta0")
                return errors
            th3 = math.acos(c3)
            if ARM_L1 * ARM_L2 * math.sin(th3) < _DET_MIN or th3 > _THETA3_MAX:
                errors.append(f"{o['wall_position']}: {where} needs theta3 = {th3:.3f} rad, too "
                              f"close to a singular J (|det J| < {_DET_MIN} m^2) or beyond the "
                              f"joint range {_THETA3_MAX:g} rad: change wall_position, wall_path, "
                              f"push_depth or theta0")
                return errors
            th1 = math.atan2(y, x) - math.atan2(ARM_L2 * math.sin(th3), ARM_L1 + ARM_L2 * c3)
            th1 = math.remainder(th1, 2 * math.pi)
            if prev is not None and abs(th1 - prev) > math.pi:
                errors.append(f"{o['wall_position']}: {where} crosses theta1 = +-pi (the "
                              f"inverse kinematics wraps there): change the wall or theta0")
                return errors
            prev = th1
    return errors
