"""From a resolved scenario to the command lines of the sim and the firmware (and the
end-point path of a wall scenario, the state timeout, the wall-clock limit of a run)."""
from .kin import fk
from .scenario_schema import KEYS, LOCKSTEP_STATE_TIMEOUT_MS
from .scenario_values import _fmt_num

M3_GIVE_UP_S = 600.0       # s: the sim's lockstep give-up with target m3 (_give_up)

# plant keys and their sim flags (passed only when not 'preset')
PLANT_FLAGS = [('plant_scale', '--plant-scale'), ('tool_mass', '--tool-mass'),
               ('joint_damping', '--joint-damping'), ('coulomb_friction', '--coulomb-friction'),
               ('encoder_bits', '--encoder-bits'), ('velocity_lag_ms', '--velocity-lag-ms'),
               ('current_lag_ms', '--current-lag-ms'), ('wrench_bias', '--wrench-bias'),
               ('wrench_noise', '--wrench-noise'), ('motor_torque_bias', '--motor-torque-bias'),
               ('motor_torque_noise', '--motor-torque-noise')]


class ProcessArgs:
    """The argv builders of Scenario (a mixin: self.values, self.origin, field_mode() and
    wall_normal() are Scenario's)."""

    def sim_argv(self, binary, url):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        argv = [binary, '--lcm-url', url, '--clock', v['clock'], '--duration', f('duration'),
                '--physics-hz', f('physics_hz'), '--control-hz', f('control_hz'),
                '--theta0', f('theta0'), '--tau-max', f('sim_tau_max'),
                '--torque-noise', f('torque_noise'), '--resend-ms', f('resend_ms'),
                '--give-up-s', self._give_up(), '--max-energy', f('max_energy'),
                '--seed', f('seed'), '--plant', v['plant'],
                '--command-delay', f('command_delay'),
                '--drive-timeout-periods', f('drive_timeout_periods'),
                '--drive-brake', f('drive_brake')]
        # plant keys left at 'preset' are not passed: the sim's preset gives them
        for key, flag in PLANT_FLAGS:
            if v[key] is not None:
                argv += [flag, f(key)]
        if v['wall_position'] is not None:
            argv += ['--wall-x', f('wall_position'), '--wall-stiffness', f('wall_stiffness'),
                     '--wall-damping', f('wall_damping'), '--wall-friction', f('wall_friction'),
                     '--wall-max-penetration', f('wall_max_penetration')]
        if v['obstacles'] or v['hidden_obstacles']:
            for key in ('obstacles', 'hidden_obstacles'):
                if v[key]:
                    argv += ['--' + key.replace('_', '-'), f(key)]
            argv += ['--link-radius', f('link_radius'),
                     '--obstacle-stiffness', f('obstacle_stiffness'),
                     '--obstacle-damping', f('obstacle_damping'),
                     '--obstacle-friction', f('obstacle_friction'),
                     '--obstacle-max-penetration', f('obstacle_max_penetration')]
        argv += ['--tau-ext-noise', f('tau_ext_noise')]
        if v['wrist'] == 'passive':   # rigid passes nothing: the sim's command line is unchanged
            argv += ['--wrist', 'passive', '--wrist-center', f('wrist_center'),
                     '--wrist-identify', '1' if v['wrist_identify'] == 'on' else '0',
                     '--wrist-spring', f('wrist_spring')]
        if v['fault_silence_at'] is not None:
            argv += ['--fault-silence-at', f('fault_silence_at')]
        if v['fault_nan_at'] is not None:
            argv += ['--fault-nan-at', f('fault_nan_at')]
        if v['fault_drop_state_at'] is not None:
            argv += ['--fault-drop-state-at', f('fault_drop_state_at')]
        if v['faults']:
            argv += ['--faults', f('faults')]
        return argv

    def firmware_argv(self, binary, url):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        argv = [binary, '--lcm-url', url, '--clock', v['clock'], '--rate-hz', f('control_hz')]
        if v['wall_position'] is not None:
            argv += self.path_args()
        elif self.field_mode():
            argv += self.field_args()
        else:
            argv += ['--waypoints', f('waypoints')]
        if v['wrist'] == 'passive':
            argv += ['--wrist-task', f('wrist_task'), '--wrist-center', f('wrist_center')]
        return argv + ['--kp', f('kp'), '--kv', f('kv'),
                       '--tau-max', f('tau_max'), '--state-timeout-ms', self.state_timeout_arg(),
                       '--track-err-max', f('track_err_max'), '--status-hz', f('status_hz'),
                       '--recover-states', f('recover_states')]

    def field_args(self):
        v, f = self.values, lambda key: KEYS[key].format(self.values[key])
        argv = (['--goal', f('goal')] if v['goal'] else ['--goal-ws', f('goal_ws')])
        if v['goal_radius'] is not None:
            argv += ['--goal-radius', f('goal_radius')]
        argv += ['--field-start', f('theta0'), '--link-radius', f('link_radius')]
        if v['obstacles']:
            argv += ['--obstacles', f('obstacles')]
        return argv + ['--field-k', f('k'), '--field-cells', f('field_cells'),
                       '--relax-budget', f('relax_budget'), '--relax-cost', f('relax_cost'),
                       '--admittance', f('admittance'),
                       '--speed', f('speed'), '--field-hz', f('field_hz'),
                       '--contact-sensing', v['contact_sensing'],
                       '--observer-gain', f('observer_gain'), '--reflex', v['reflex'],
                       '--reflex-gain', f('reflex_gain'), '--reflex-stop-ms', f('reflex_stop_ms'),
                       '--following-force', f('following_force')]

    def end_point_path(self):
        """The end-point path r of a wall scenario: [[x, y, T], ...] (m, m, s from the
        previous point): FK(theta0) -> approach_gap before the wall at y start ->
        push_depth beyond it -> slide to y end. FK with the firmware's link lengths."""
        v = self.values
        t1, t3 = v['theta0']
        _, (x0, y0) = fk(t1, t3)
        xw, (ya, yb) = v['wall_position'], v['wall_path']
        xp = xw + v['push_depth']
        return [[round(x0, 6), round(y0, 6), 0.0],
                [round(xw - v['approach_gap'], 6), ya, v['approach_time']],
                [round(xp, 6), ya, v['press_time']],
                [round(xp, 6), yb, v['slide_time']]]

    def end_point_path_total(self):
        return sum(p[2] for p in self.end_point_path()[1:])

    def path_args(self):
        f = lambda key: KEYS[key].format(self.values[key])
        n = self.wall_normal()
        return ['--path', ';'.join(','.join(_fmt_num(x) for x in p) for p in self.end_point_path()),
                '--elbow', '1', '--wall-normal', f'{_fmt_num(n[0])},{_fmt_num(n[1])}',
                '--h0', f('h0'), '--h-time-constant', f('h_time_constant'),
                '--contact-force', f('contact_force')]

    def state_timeout_arg(self):
        if self.values['clock'] == 'lockstep' and self.origin['state_timeout_ms'] == 'default':
            return str(LOCKSTEP_STATE_TIMEOUT_MS)
        return KEYS['state_timeout_ms'].format(self.values['state_timeout_ms'])

    def _give_up(self):
        """--give-up-s: target m3 in lockstep gets at least M3_GIVE_UP_S, since a board tick on
        a loaded host can take seconds of wall time; a hung board is the bridge's to detect
        (by QEMU's CPU time: hal_pil_link.c), which ends the run as FAILED with the reason."""
        g = self.values['give_up_s']
        if self.values['target'] == 'm3' and self.values['clock'] == 'lockstep':
            g = max(g, M3_GIVE_UP_S)
        return KEYS['give_up_s'].format(g)

    def wall_timeout(self):
        w = self.values['wall_timeout']
        # target m3: QEMU's USART carries a few kB/s host -> board, a lockstep tick takes
        # 5-50 ms of wall time, and on a loaded 2-core host 100 ms and more (docs/m3_target.md):
        # the automatic limit allows 0.0017x real time; a hung board ends the run sooner (the
        # bridge watches QEMU's CPU time)
        per_s = 5.0 if self.values['target'] == 'host' else 600.0
        return w if w > 0 else 60.0 + per_s * self.values['duration']
