"""The schema: every scenario key with its default, allowed values, meaning and the process
flag it goes to (one table, docs/scenarios.md's; `tools/hctools/scenario.py --doc` prints it)."""
import math

from .scenario_values import Key

PI = math.pi
# Watchdog of lockstep runs unless state_timeout_ms is given (below resend_ms = 500 ms).
LOCKSTEP_STATE_TIMEOUT_MS = 250

# The schema. Defaults follow docs/interfaces.md (arm parameters, rates, watchdog).
SCHEMA = [
    Key('description', 'text', '', 'what the scenario is for (copied into summary.json)',
        'tools/run only'),
    Key('expect', 'choice', 'NO_SAFE_STOP', 'the outcome the scenario expects; the run is OK only '
        'if the processes ran to the end cleanly AND it happened: NO_SAFE_STOP = no safe stop '
        'at all; AT_GOAL, NO_PATH, CONTACT = the final mode; WRIST_IDENTIFIED = the passive wrist\'s '
        'measured accommodation within wrist_tolerance of the commanded one; '
        'CONTACT_STABLE / CONTACT_OSCILLATING = the contact judgement; SAFE_STOP:<reason> = a '
        'safe stop with that reason; DRIVE_AT_REST = the servo drive braked and the arm came to '
        'rest (summary rest_after_stop_s); RECOVERED = a transport safe stop (STATE_TIMEOUT / '
        'STATE_INVALID) that the firmware recovered from, and no stop at the end (summary '
        'recovered)', 'tools/run only (verdict)',
        choices=['NO_SAFE_STOP', 'AT_GOAL', 'NO_PATH', 'CONTACT', 'CONTACT_STABLE',
                 'CONTACT_OSCILLATING', 'DRIVE_AT_REST', 'RECOVERED',
                 'SAFE_STOP:STATE_TIMEOUT', 'SAFE_STOP:STATE_INVALID',
                 'SAFE_STOP:TRACKING_ERROR', 'SAFE_STOP:OPERATOR', 'WRIST_IDENTIFIED']),
    Key('clock', 'choice', 'realtime',
        'realtime: both processes follow the wall clock; lockstep: the sim waits for the '
        'command answering each state (deterministic, as fast as the machine allows)',
        'sim --clock, firmware --clock', choices=['realtime', 'lockstep']),
    Key('target', 'choice', 'host', 'where the control loop runs: host (build/bin/firmware) '
        'or m3 (the Cortex-M3 board image in QEMU netduino2, build/bin/firmware --target m3 '
        'as the bridge; docs/m3_target.md)', 'firmware --target', choices=['host', 'm3']),
    Key('m3_tick_budget', 'int', 60000, 'target m3: instructions a tick may take on the M3 '
        '(half of a 120 MHz, 1 ms period: room for CPI above 1 and interrupts; '
        'docs/m3_target.md); a tick above it fails the run, naming the tick',
        'tools/run only (verdict)', unit='instructions', lo=1, hi=120000000),
    Key('duration', 'float', 10.0, 'simulated time, then the sim publishes its final '
        'SIM_STATUS and exits', 'sim --duration', unit='s', lo=0.0, hi=3600.0, lo_open=True),
    Key('physics_hz', 'int', 10000, 'ODE step rate; a multiple of control_hz', 'sim --physics-hz',
        unit='Hz', lo=100, hi=100000),
    Key('control_hz', 'int', 1000, 'state publication rate = firmware tick rate; divides '
        '1000000 (whole-microsecond period)',
        'sim --control-hz, firmware --rate-hz', unit='Hz', lo=10, hi=10000),
    Key('theta0', 'pair', [0.0, 1.2], 'initial joint angles of the simulated arm (theta1 '
        'absolute, theta3 relative to link 1); normally equal to the first waypoint',
        'sim --theta0', unit='rad', lo=-PI, hi=PI),
    Key('waypoints', 'waypoints', [[0.0, 1.2, 0.0]],
        'joint-space waypoints joined by minimum-jerk segments, each reached at rest; the '
        'reference holds the last one', 'firmware --waypoints', lo=-PI, hi=PI,
        lo3=-2.8, hi3=2.8),
    # kp, kv: the firmware's defaults (firmware/arm/arm.c arm_gains_default, docs/arm.md).
    Key('kp', 'pair', [400.0, 200.0], 'position gains of eq. (29)', 'firmware --kp',
        unit='N m/rad', lo=0.0, hi=10000.0),
    Key('kv', 'pair', [40.0, 15.0], 'velocity gains of eq. (29)', 'firmware --kv',
        unit='N m s/rad', lo=0.0, hi=1000.0),
    Key('tau_max', 'pair', [150.0, 50.0], 'torque limits of the firmware output',
        'firmware --tau-max', unit='N m', lo=0.0, hi=1000.0, lo_open=True),
    Key('state_timeout_ms', 'int', 20, 'watchdog: no valid state for this long (wall time, '
        'after the first) -> SAFE_STOP with STATE_TIMEOUT. When not set, lockstep runs use '
        f'{LOCKSTEP_STATE_TIMEOUT_MS} ms instead: there a late state means a descheduled '
        'process on a busy machine, not a late plant, and the sim re-sends after resend_ms',
        'firmware --state-timeout-ms',
        unit='ms', lo=1, hi=10000),
    Key('track_err_max', 'float', 0.35, '|theta_d - theta| above this on either joint -> '
        'SAFE_STOP with TRACKING_ERROR', 'firmware --track-err-max', unit='rad', lo=0.0,
        hi=3.14, lo_open=True),
    Key('status_hz', 'int', 50, 'CONTROLLER_STATUS rate', 'firmware --status-hz', unit='Hz',
        lo=1, hi=1000),
    Key('fault_silence_at', 'optfloat', None, 'fault injection: from this sim time on the sim '
        'stops publishing ARM_STATE (watchdog test); it exits 1 s of wall time later',
        'sim --fault-silence-at', unit='s', lo=0.0, hi=3600.0),
    Key('fault_nan_at', 'optfloat', None, 'fault injection: from this sim time on the sim '
        'publishes NaN in theta[0] (input validation test)', 'sim --fault-nan-at', unit='s',
        lo=0.0, hi=3600.0),
    Key('fault_drop_state_at', 'optfloat', None, 'fault injection: from this sim time on '
        'ARM_STATE is dropped on its way to the firmware while the physics keeps stepping '
        '(lockstep: the sim stops waiting for answers; the drive watchdog stops the arm); the '
        'sim exits 1 s of wall time after the duration', 'sim --fault-drop-state-at', unit='s',
        lo=0.0, hi=3600.0),
    Key('fault_kill_firmware_at', 'optfloat', None, 'fault injection: tools/run kills the '
        'firmware (SIGKILL) once the sim reports this sim time (SIM_STATUS, every 100 ms of wall '
        'time); realtime clock only (a lockstep sim waits for answers that cannot come)',
        'tools/run only', unit='s', lo=0.0, hi=3600.0),
    Key('faults', 'faults', [], 'fault injection between sim and firmware (docs/faults.md): '
        "windows 'KIND_DIRECTION@START+DURATION[:PARAM]' separated by ';' (START, DURATION in s "
        'of sim time); DIRECTION state (what the sim publishes on ARM_STATE) or command (what '
        'it receives on ARM_COMMAND); KIND drop, loss (PARAM %, default 5), delay (PARAM '
        'periods, default 5), dup (PARAM extra copies, default 1), reorder, replay (PARAM '
        'periods back, default 100), freeze, nan, inf, range, garbage (PARAM bytes, default 64)',
        'sim --faults'),
    Key('fault_kill_sim_at', 'optfloat', None, 'fault injection: tools/run kills the sim '
        '(SIGKILL) once it reports this sim time (SIM_STATUS, every 100 ms of wall time), then '
        'waits up to state timeout + 2 s of wall time for the firmware to stop before ending the '
        'run', 'tools/run only', unit='s', lo=0.0, hi=3600.0),
    Key('recover_states', 'int', 50, 'a SAFE_STOP caused by the transport (STATE_TIMEOUT, '
        'STATE_INVALID) ends after this many consecutive fresh, valid, in-sequence states, with '
        'the reference re-initialised at the measured pose (joint and field modes; path mode '
        'latches); 0 = such stops latch like the others', 'firmware --recover-states', lo=0,
        hi=100000),
    Key('drive_timeout_periods', 'int', 5, 'servo drive watchdog: this many control periods '
        'without a fresh valid ARM_COMMAND -> dynamic braking until commands resume; 0 = off '
        '(the arm coasts)', 'sim --drive-timeout-periods', lo=0, hi=1000),
    Key('drive_brake', 'pair', [50.0, 10.0], 'dynamic-brake coefficients of the drives '
        '(shorted windings, K^2/R): tau = -b theta_dot while braking (watchdog or '
        'ARM_COMMAND.brake)', 'sim --drive-brake', unit='N m s/rad', lo=0.001, hi=400.0),
    Key('sim_tau_max', 'pair', [150.0, 50.0], 'actuator limits of the simulated motors '
        '(the sim clips what it applies to these)', 'sim --tau-max', unit='N m', lo=0.001,
        hi=1000.0),
    Key('plant', 'choice', 'identified', 'the simulated arm: identified = differs from the '
        "firmware's model the way an identified model does (parameters off by a few %, a tool "
        'the model leaves out, friction, quantised encoders, velocity and current-loop lags, '
        'F/T bias and noise; values in docs/arm.md); exact = the model itself, ideal sensing. '
        "Keys shown as 'preset' take the preset's value", 'sim --plant',
        choices=['identified', 'exact']),
    Key('plant_scale', 'vec6', None, "factors on the model's m1, m2, lc1, lc2, I1, I2 giving the "
        'plant\'s', 'sim --plant-scale', lo=0.5, hi=2.0, preset=True,
        pair_names='m1,m2,lc1,lc2,I1,I2'),
    Key('tool_mass', 'float', None, 'mass beyond the F/T sensor at the end point that the model '
        'leaves out (tool, wrist); the sensor reads its inertial force', 'sim --tool-mass',
        unit='kg', lo=0.0, hi=5.0, preset=True),
    Key('joint_damping', 'pair', None, 'viscous friction of the simulated joints',
        'sim --joint-damping', unit='N m s/rad', lo=0.0, hi=100.0, preset=True),
    Key('coulomb_friction', 'pair', None, 'Coulomb friction of the simulated joints',
        'sim --coulomb-friction', unit='N m', lo=0.0, hi=50.0, preset=True),
    Key('encoder_bits', 'bits', None, 'resolution of the joint angle sensors: theta published '
        'quantised to 2 pi / 2^bits', 'sim --encoder-bits', lo=8, hi=24, preset=True),
    Key('velocity_lag_ms', 'float', None, 'theta_dot as a tracking resolver-to-digital '
        'converter gives it: the true rate through a first-order lag', 'sim --velocity-lag-ms',
        unit='ms', lo=0.0, hi=20.0, preset=True),
    Key('current_lag_ms', 'float', None, 'motor torque follows the command through a '
        'first-order lag (current loop)', 'sim --current-lag-ms', unit='ms', lo=0.0, hi=20.0,
        preset=True),
    Key('wrench_bias', 'pair', None, 'constant offset of the F/T sensor\'s x, y force',
        'sim --wrench-bias', unit='N', lo=-100.0, hi=100.0, preset=True, pair_names='fx, fy'),
    Key('command_delay', 'int', 1, 'sample-and-hold: the torque computed from state n acts from '
        'control period n + command_delay (0 = same period, lockstep only)',
        'sim --command-delay', unit='periods', lo=0, hi=10),
    Key('torque_noise', 'float', 0.0, 'standard deviation of Gaussian noise the sim adds to '
        'the applied torques', 'sim --torque-noise', unit='N m', lo=0.0, hi=100.0),
    Key('wrench_noise', 'float', None, 'standard deviation of Gaussian noise on the sensed '
        'wrench', 'sim --wrench-noise', unit='N, N m', lo=0.0, hi=1000.0, preset=True),
    Key('motor_torque_bias', 'pair', None, 'offset of the motor torque the drives\' current '
        'sensors report (ARM_STATE.tau_motor), joints 1, 3', 'sim --motor-torque-bias',
        unit='N m', lo=-10.0, hi=10.0, preset=True),
    Key('motor_torque_noise', 'pair', None, 'standard deviation of the Gaussian noise on that '
        'motor torque, joints 1, 3', 'sim --motor-torque-noise', unit='N m', lo=0.0, hi=10.0,
        preset=True),
    # --- the wall and the compliance compensator (Kazerooni, Waibel & Kim 1990) ---
    Key('wall_position', 'optfloat', None, "x of the end point when the tool touches the wall "
        "(the wall is the plane x = wall_position, the arm on the x < wall_position side). "
        "Set: the sim builds the wall and the firmware follows the end-point path of "
        "wall_path (waypoints are not used); off: no wall, joint waypoints",
        'sim --wall-x; firmware --path', unit='m', lo=-1.0, hi=1.0),
    Key('wall_stiffness', 'float', 2e5, 'contact stiffness of the wall (tool, sensor and wall '
        'in series), converted to ERP/CFM for the physics step', 'sim --wall-stiffness',
        unit='N/m', lo=0.0, hi=1e8, lo_open=True),
    Key('wall_damping', 'float', 50.0, 'contact damping of the wall (tool, sensor and wall; '
        'damping ratio 0.025 on a 5 kg end point at 2e5 N/m)', 'sim --wall-damping',
        unit='N s/m', lo=0.0, hi=1e5),
    Key('wall_friction', 'float', 0.2, 'Coulomb friction coefficient tool-wall',
        'sim --wall-friction', lo=0.0, hi=2.0),
    Key('wall_max_penetration', 'float', 0.01, 'penetration beyond this stops the sim (BLOWUP)',
        'sim --wall-max-penetration', unit='m', lo=0.0, hi=0.1, lo_open=True),
    Key('wall_path', 'pair', [-0.20, -0.30], 'y where the slide along the wall starts and ends '
        '(the path of Fig. 10: approach from theta0 to approach_gap before the wall, press to '
        'push_depth beyond it, slide, hold)', 'firmware --path', unit='m', lo=-1.0, hi=1.0,
        pair_names='y start, y end'),
    Key('push_depth', 'float', 0.01, 'how far beyond the wall surface the path r is commanded',
        'firmware --path', unit='m', lo=0.0, hi=0.05),
    Key('approach_gap', 'float', 0.02, 'the approach ends this far before the wall',
        'firmware --path', unit='m', lo=0.0, hi=0.5),
    Key('approach_time', 'float', 1.5, 'time from theta0 to the approach point',
        'firmware --path', unit='s', lo=0.05, hi=600.0),
    Key('press_time', 'float', 1.0, 'time from the approach point to push_depth beyond the wall',
        'firmware --path', unit='s', lo=0.05, hi=600.0),
    Key('slide_time', 'float', 4.0, 'time of the slide along the wall', 'firmware --path',
        unit='s', lo=0.05, hi=600.0),
    Key('h0', 'float', 0.0, 'DC gain H0 of the compliance compensator H = H0/(Ts+1) on the '
        'wall-normal force (eq. 40); compare with the eq. (39) bound in summary.json',
        'firmware --h0', unit='m/N', lo=0.0, hi=0.03),
    Key('h_time_constant', 'float', 0.05, 'time constant T of H (the paper: 0.05 s)',
        'firmware --h-time-constant', unit='s', lo=0.0005, hi=10.0),
    Key('contact_force', 'pair', [2.0, 0.5], 'CONTACT mode begins above the first sensed '
        'normal force and ends below the second (hysteresis)', 'firmware --contact-force',
        unit='N', lo=0.0, hi=1000.0, pair_names='on, off'),
    Key('judge_window', 'float', 1.0, 'contact stability is judged over the last this many '
        'seconds of the run (docs/scenarios.md, "Contact stability")', 'tools/run only',
        unit='s', lo=0.05, hi=600.0),
    # --- workspace obstacles and whole-arm force sensing (Connolly & Grupen 1992, §7) ---
    Key('obstacles', 'boxes', [], 'axis-aligned boxes in the workspace that the firmware\'s map '
        'knows too (docs/arm.md, "Obstacles and whole-arm force sensing"); static, tall enough '
        'to meet the links; a start (theta0) where a link overlaps one is refused by the sim',
        'sim --obstacles; firmware --obstacles', unit='m'),
    Key('hidden_obstacles', 'boxes', [], 'boxes physically identical to obstacles but only in '
        'the sim: the controller\'s map lacks them (it can only feel them, ARM_STATE.tau_ext)',
        'sim --hidden-obstacles', unit='m'),
    Key('link_radius', 'pair', [0.03, 0.03], 'radii of the collision capsules along link 1 '
        '(base to elbow) and link 2 (elbow to end point, the tool included)',
        'sim --link-radius', unit='m', lo=0.001, hi=0.2, pair_names='link 1, link 2'),
    Key('obstacle_stiffness', 'float', 5e4, 'contact stiffness of every box (link shell and '
        'box in series), converted to ERP/CFM for the physics step', 'sim --obstacle-stiffness',
        unit='N/m', lo=0.0, hi=1e8, lo_open=True),
    Key('obstacle_damping', 'float', 100.0, 'contact damping of every box',
        'sim --obstacle-damping', unit='N s/m', lo=0.0, hi=1e5),
    Key('obstacle_friction', 'float', 0.2, 'Coulomb friction coefficient link-box',
        'sim --obstacle-friction', lo=0.0, hi=2.0),
    Key('obstacle_max_penetration', 'float', 0.02, 'a link penetrating a box deeper than this '
        'stops the sim (BLOWUP)', 'sim --obstacle-max-penetration', unit='m', lo=0.0, hi=0.1,
        lo_open=True),
    Key('tau_ext_noise', 'float', 0.02, 'standard deviation of Gaussian noise on the sensed '
        'external joint torques ARM_STATE.tau_ext (0 = exact); a noise stream of its own, so '
        'the other noise is the same whatever its value', 'sim --tau-ext-noise', unit='N m',
        lo=0.0, hi=100.0),
    # --- harmonic velocity control (Connolly & Grupen 1992) ---
    Key('goal', 'list', [], "joint-space goals of the harmonic field, each a box of half-width "
        "goal_radius. Set (or goal_ws): the firmware drives the arm along the field from theta0 "
        "(waypoints are not used)", 'firmware --goal', unit='rad', lo=-PI, hi=PI, per=2,
        max_items=4, item_names='q1,q3'),
    Key('goal_ws', 'list', [], 'instead of goal: one workspace goal point; every configuration '
        'whose end point lies within goal_radius of it is a goal (both elbow branches)',
        'firmware --goal-ws', unit='m', lo=-2.0, hi=2.0, per=2, max_items=1, item_names='x,y'),
    Key('goal_radius', 'optfloat', None, "goal region size: rad for goal, m for goal_ws; 'off' = "
        "the firmware's default (0.1 rad, 0.05 m)", 'firmware --goal-radius', lo=0.0, hi=1.0,
        lo_open=True),
    Key('k', 'float', 0.98, 'blend weight of the field: phi = k phi_D + (1 - k) phi_N (the paper '
        'uses 0.98); 1 = repel far from obstacles, 0 = graze them', 'firmware --field-k',
        lo=0.0, hi=1.0),
    Key('field_cells', 'int', 64, 'the c-space grid is field_cells x field_cells over theta1, '
        'theta3 in [-pi, pi) (the Cortex-M3 build holds 64)', 'firmware --field-cells',
        unit='cells', lo=8, hi=256),
    Key('relax_budget', 'int', 4096, 'relaxation work inside each tick (cell visits; 4096 = one '
        'sweep of 64 x 64): the field keeps converging and learned cells propagate while the '
        'arm moves', 'firmware --relax-budget', unit='cell visits', lo=0, hi=10000000),
    Key('relax_cost', 'int', 36000, 'and at most this much of the relaxation\'s cost model per '
        'tick, in Cortex-M3 instructions (firmware/harmonic/harmonic_cost.h; 0 = no limit, else '
        'at least 4610 + 300 x field_cells): sized so that a field tick fits m3_tick_budget on the '
        'board (docs/m3_target.md)', 'firmware --relax-cost', unit='M3 instructions', lo=0,
        hi=10000000),
    Key('admittance', 'list', [[0.05, 0.0, 0.05]], 'the accommodation matrix A of V = V0 + A F '
        '(symmetric positive semidefinite: A11, A12 = A21, A22)', 'firmware --admittance',
        unit='rad/(s N m)', lo=-100.0, hi=100.0, per=3, max_items=1, item_names='a11,a12,a22'),
    Key('speed', 'float', 0.5, 'joint-space speed along the streamline and the equipotential '
        '(slowing within 0.3 rad of the goal)', 'firmware --speed', unit='rad/s', lo=0.0,
        hi=5.0, lo_open=True),
    Key('contact_sensing', 'choice', 'observer', 'field mode: where the firmware\'s external '
        'joint torques come from: observer = its momentum observer on the measured motor torques, '
        'angles and rates (what a real arm has; docs/contact_sensing.md); ideal = ARM_STATE.tau_ext, '
        'the sim\'s exact torques (no real sensor gives them; kept for comparison)',
        'firmware --contact-sensing', choices=['observer', 'ideal']),
    Key('observer_gain', 'int', 500, 'field mode: the momentum observer\'s gain K_O (its residual '
        'is the external torque through a first-order lag of 1/K_O; K_O / control_hz <= 1)',
        'firmware --observer-gain', unit='1/s', lo=1, hi=100000),
    Key('reflex', 'choice', 'on', 'field mode: the collision reflex on the first tick of a '
        'contact: the reference stops at the arm and the motors stop the whole arm, '
        'tau = M theta_ddot_s + reflex_gain tau_ext^ with theta_ddot_s = -theta_dot / reflex_stop_ms '
        '(scaled to the torque limits, its direction kept), until the arm moves away (5-50 ms; '
        'firmware/loop/loop_reflex.c)', 'firmware --reflex',
        choices=['on', 'off']),
    Key('reflex_gain', 'float', 0.0, 'field mode: K_R of the reflex (a push along the sensed '
        'force; 0: stop only)', 'firmware --reflex-gain', lo=0.0, hi=10.0),
    Key('following_force', 'float', 8.0, 'field mode: F_d, the norm of the contact torque the '
        'equipotential following holds, V = V0 + A F (1 - F_d/|F|) (0: none, V = V0 + A F; '
        'docs/contact_sensing.md)', 'firmware --following-force', unit='N m', lo=0.0, hi=100.0),
    Key('reflex_stop_ms', 'float', 3.0, 'field mode: T_R, the time constant of the reflex\'s stop '
        '(at least two control periods)', 'firmware --reflex-stop-ms', unit='ms', lo=2.0, hi=1000.0),
    Key('field_hz', 'int', 2, 'HARMONIC_FIELD publication rate (wall time)', 'firmware --field-hz',
        unit='Hz', lo=1, hi=50),
    Key('sweep', 'text', '', "a family of runs: when set, tools/run hands the scenario to "
        "tools/sweep with these ranges (e.g. 'k=0.99,0.5,0.01'); each point is a lockstep run",
        'tools/run only'),
    Key('sweep_metric', 'text', '', 'the summary field the sweep draws (tools/sweep --metric)',
        'tools/run only'),
    # --- the passive hydraulic wrist (Goswami & Peshkin 1999; docs/wrist.md) ---
    Key('wrist', 'choice', 'rigid', "rigid: no wrist, the tool is rigid on the F/T sensor "
        "(the plant of every other scenario); passive: the hydraulic Stewart wrist on the end "
        "point, its 66 damper values synthesized by the firmware from wrist_task and "
        "wrist_center (WRIST_CONFIG) and acknowledged by the sim (WRIST_STATE)",
        'sim --wrist; firmware --wrist-task, --wrist-center', choices=['rigid', 'passive']),
    Key('wrist_task', 'vec6', [0.05, 0.05, 0.015, 20.0, 20.0, 12.0], 'passive wrist: the '
        'diagonal of the task-space accommodation A_t (translation x, y, z in m/(N s), rotation '
        'about x, y, z in rad/(N m s)), wrist axes (z along the wrist, up)',
        'firmware --wrist-task', unit='SI', lo=0.0, hi=1000.0,
        pair_names='ax,ay,az,arx,ary,arz'),
    Key('wrist_center', 'vec3', [0.0, 0.0, 0.001], 'passive wrist: the task-frame origin (the '
        'centre of accommodation) in the platform frame', 'firmware --wrist-center, sim '
        '--wrist-center', unit='m', lo=-1.0, hi=1.0, pair_names='tx,ty,tz'),
    Key('wrist_identify', 'choice', 'off', 'passive wrist: on = the sim pushes the platform '
        'along each task axis with a known constant wrench (the arm held still) and measures '
        'the steady twists: wrist_At_measured in summary.json', 'sim --wrist-identify',
        choices=['off', 'on']),
    Key('wrist_spring', 'float', 0.0, 'passive wrist: a centring spring along each leg (0 = '
        'the pure damper network of the paper; the identification wants 0)', 'sim --wrist-spring',
        unit='N/m', lo=0.0, hi=1e5),
    Key('wrist_compare', 'choice', 'off', 'passive wrist: rigid = after the run, tools/run '
        'repeats the same scenario with wrist = rigid (into OUT/rigid/) and reports both '
        'contact outcomes in summary.json (wrist_contact_passive, wrist_contact_rigid)',
        'tools/run only', choices=['off', 'rigid']),
    Key('wrist_compare_expect', 'choice', 'CONTACT_OSCILLATING', 'the outcome the rigid repeat '
        'of wrist_compare expects; the run is OK only if both expectations are met',
        'tools/run only', choices=['CONTACT_STABLE', 'CONTACT_OSCILLATING', 'NO_SAFE_STOP']),
    Key('wrist_tolerance', 'float', 0.02, 'WRIST_IDENTIFIED: largest wrist_At_rel_err accepted '
        '(error relative to the largest entry of its block)', 'tools/run only', lo=0.0, hi=1.0,
        lo_open=True),
    Key('resend_ms', 'float', 500.0, 'lockstep: the sim re-publishes a state not answered '
        'within this wall time', 'sim --resend-ms', unit='ms', lo=1.0, hi=60000.0),
    Key('give_up_s', 'float', 10.0, 'lockstep: the sim gives up (status ERROR, exit 4) after '
        'this long without an answer (target m3: at least 600 s, the bridge detects a hung '
        'board)', 'sim --give-up-s', unit='s', lo=0.01, hi=3600.0),
    Key('max_energy', 'float', 1000.0, 'blow-up detection: kinetic energy above this stops '
        'the sim with BLOWUP (exit 3)', 'sim --max-energy', unit='J', lo=0.0, hi=1e9,
        lo_open=True),
    Key('seed', 'int', 1, 'seed of the sim\'s random numbers (sensor / torque noise)',
        'sim --seed', lo=0, hi=2**31 - 1),
    Key('rt_priority', 'int', 20, 'realtime clock only: run sim and firmware with SCHED_FIFO at '
        'this priority (needs root, else ignored; 0 = ordinary scheduling). Keeps a loaded '
        'machine from delaying ARM_STATE past the watchdog (both sleep between ticks)',
        'tools/run (sched_setscheduler of both processes)', lo=0, hi=50),
    Key('lcm_port', 'int', 0, 'UDP port of the LCM URL udpm://239.255.76.67:PORT?ttl=0; 0 picks '
        'a free port in 17000-19999 for each run', 'every process --lcm-url', lo=0, hi=65535),
    Key('wall_timeout', 'float', 0.0, 'stop the run as failed after this much wall time; 0 = '
        'automatic (60 s + 5 x duration; target m3: 60 s + 600 x duration)', 'tools/run only',
        unit='s', lo=0.0, hi=86400.0),
]
KEYS = {k.name: k for k in SCHEMA}


def doc_table():
    """Markdown table of every key (the one in docs/scenarios.md)."""
    rows = ['| key | default | allowed | meaning | goes to |', '|---|---|---|---|---|']
    for k in SCHEMA:
        d = KEYS[k.name].format(k.default) if k.default != '' else ''
        d = d if d != '' else '(empty)'
        rows.append(f"| `{k.name}` | `{d}` | {k.allowed()} | {k.meaning} | {k.maps_to} |")
    return '\n'.join(rows) + '\n'
