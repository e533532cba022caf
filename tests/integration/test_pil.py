"""Processor in the loop (docs/m3_target.md): the loop on the Cortex-M3 board image in QEMU
(netduino2), build/bin/firmware --target m3 as the bridge, the real sim over LCM, lockstep.

- joint, wall and field scenarios run on the board; every tick's instructions come from the
  QEMU plugin, one count per tick the board ran, none over the budget;
- the command streams are bit-identical to the host firmware's (tools/replay of the M3 run's
  log into the host firmware, and of a host run's log into the board);
- a budget below the measured ticks fails the run and names the worst tick;
- faults: QEMU missing, QEMU dying mid-run: FAILED with the reason, the log complete up to
  the fault, no QEMU left behind.
The runs are short (the host -> board direction of QEMU's USART carries a few kB/s, so a
lockstep tick takes ~5-30 ms of wall time); the verdicts do not depend on that time."""
import os
import re
import shutil
import signal
import subprocess
import time
import unittest
import unittest.mock

import itutil

REPLAY = os.path.join(itutil.ROOT, 'tools', 'replay')


def qemu_pids(tag):
    p = subprocess.run(['pgrep', '-f', f'qemu-system-arm.*{tag}'], capture_output=True, text=True)
    return [int(x) for x in p.stdout.split()]


def replay(outdir, target):
    return subprocess.run([itutil.PY, REPLAY, outdir, '--target', target, '-q'], cwd=itutil.ROOT,
                          capture_output=True, text=True, timeout=600)


class PilLockstep(unittest.TestCase):
    def check_run(self, r, ticks_min):
        self.assertEqual(r.rc, 0, r.describe())
        s = r.summary
        self.assertEqual(s['target'], 'm3')
        f = s['m3_tick_instructions']['all']
        # one count per tick the board ran (the final status' tick count)
        self.assertGreaterEqual(f['ticks'], ticks_min)
        self.assertLessEqual(abs(f['ticks'] - s['ticks']), 1, s)
        self.assertLessEqual(f['max'], s['m3_tick_budget'])
        self.assertEqual(s['m3_ticks_over_budget'], 0)
        self.assertGreater(f['median'], 1000)   # a real tick, not an empty interval
        itutil.assert_published_equals_logged(self, r)
        return f

    def check_bit_identical(self, outdir, target, n):
        p = replay(outdir, target)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn(f'{n} states, {n} commands compared: bit-identical to the log', p.stdout)

    def test_joint_mode_on_the_board_equals_the_host(self):
        shutil.rmtree(os.path.join(itutil.IT_DIR, 'pil_joint'), ignore_errors=True)
        r = itutil.run('pil_joint', 'free_space', 'target=m3', 'duration=0.5',
                       'expect=NO_SAFE_STOP', plot=True, timeout=600)
        f = self.check_run(r, 500)
        # the board's instructions per tick are plotted in place of the wall-clock tick times
        self.assertGreater(os.path.getsize(os.path.join(r.outdir, 'm3_ticks.png')), 0)
        self.assertFalse(os.path.exists(os.path.join(r.outdir, 'timing.png')))
        print(f'\njoint mode on the M3: instructions per tick {f}')
        self.check_bit_identical(r.outdir, 'host', 500)

    def test_wall_path_mode_on_the_board_equals_the_host(self):
        r = itutil.run('pil_wall', 'wall', 'target=m3', 'duration=0.4', 'expect=NO_SAFE_STOP',
                       timeout=600)
        f = self.check_run(r, 400)
        print(f'\npath mode (wall) on the M3: instructions per tick {f}')
        self.check_bit_identical(r.outdir, 'host', 400)

    def test_field_mode_with_a_learned_cell_fits_the_budget_on_the_board(self):
        """The field tick on the board: relaxation inside the tick under the cost model
        (relax_cost), contact and a learned cell (the hidden box in the arm's way from the
        start), every tick within m3_tick_budget; tools/m3cost's check that the rest of every
        tick beside its modelled relaxation fits budget - relax_cost (the model is an upper
        bound where it matters: a fit/model ratio above 1 for an item would show here as a
        rest that grows with the relaxation), and the commands bit-identical to the host's."""
        r = itutil.run('pil_learn', 'unmodelled', 'target=m3', 'duration=1.0',
                       'hidden_obstacles=0.60,-0.28,0.75,-0.12', 'expect=NO_SAFE_STOP',
                       timeout=900)
        f = self.check_run(r, 1000)
        s = r.summary
        self.assertGreaterEqual(s['learned_cells'], 1, s)
        # (the start is converged to the ticks' tolerance: the ticks relax after the learned cell)
        self.assertGreater(s['m3_tick_instructions']['relaxing']['ticks'], 100)
        p = subprocess.run([itutil.PY, os.path.join(itutil.ROOT, 'tools', 'm3cost'), r.outdir],
                           cwd=itutil.ROOT, capture_output=True, text=True, timeout=900)
        print(f'\nfield mode on the M3: instructions per tick {f}\n{p.stdout}')
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn('learned obstacles', p.stdout)     # the learned cell's tick was fitted
        self.check_bit_identical(r.outdir, 'host', 1000)

    def test_field_mode_host_log_replayed_on_the_board(self):
        host = itutil.run('pil_field_host', 'unmodelled', 'duration=0.3', 'expect=NO_SAFE_STOP')
        self.assertEqual(host.rc, 0, host.describe())
        self.check_bit_identical(host.outdir, 'm3', 300)

    def test_a_tick_over_the_budget_fails_the_run_and_is_named(self):
        r = itutil.run('pil_budget', 'free_space', 'target=m3', 'duration=0.1',
                       'expect=NO_SAFE_STOP', 'm3_tick_budget=5000', timeout=600)
        self.assertEqual(r.rc, 1, r.describe())
        self.assertIn('over the M3 budget of 5000 instructions; the worst: tick ', r.stdout)
        self.assertFalse(r.summary['ok'])


def start_m3_run(name, *overrides):
    """tools/run in the background on the board; returns (Popen, outdir) once the board has
    run 100 ticks (the plugin's counts, flushed every 100 lines)."""
    outdir = os.path.join(itutil.IT_DIR, name)
    shutil.rmtree(outdir, ignore_errors=True)   # no counts of an earlier run
    itutil.lo_route()
    proc = subprocess.Popen([itutil.PY, itutil.RUN, 'free_space', 'clock=lockstep', 'target=m3',
                             *overrides, '--out', outdir, '-q', '--no-plot'], cwd=itutil.ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    counts = os.path.join(outdir, 'm3_ticks.txt')
    end = time.monotonic() + 300
    while time.monotonic() < end and proc.poll() is None:
        if os.path.exists(counts):
            with open(counts) as fh:
                if sum(1 for _ in fh) >= 100:
                    break
        time.sleep(0.2)
    return proc, outdir


def finish(proc, outdir):
    out, err = proc.communicate(timeout=600)
    return itutil.Run(proc.returncode, out, err, outdir, 0)


class PilOperatorStop(unittest.TestCase):
    def test_signed_operator_stop_reaches_the_board(self):
        """tools/simctl stop: the bridge verifies OPERATOR_STOP, the board stops before its
        next tick (SAFE_STOP, OPERATOR) and the drive brakes on the board's brake flag."""
        proc, outdir = start_m3_run('pil_opstop', 'duration=1.5', 'expect=SAFE_STOP:OPERATOR')
        with open(os.path.join(outdir, 'firmware.log')) as fh:
            port = re.search(r'udpm://[0-9.]+:([0-9]+)', fh.readline()).group(1)
        p = subprocess.run([itutil.PY, os.path.join(itutil.ROOT, 'tools', 'simctl'), 'stop',
                            '--port', port], cwd=itutil.ROOT, capture_output=True, text=True,
                           timeout=120)
        r = finish(proc, outdir)
        self.assertEqual(r.rc, 0, r.describe() + p.stdout + p.stderr)
        s = r.summary
        self.assertEqual((s['mode_final'], s['stop_reason']), ('SAFE_STOP', 'OPERATOR'), s)
        self.assertEqual(s['signed_messages']['firmware']['accepted'], 1, s['signed_messages'])
        self.assertEqual(s['drive_brake_cause'], 'REQUEST', s)


class PilFaults(unittest.TestCase):
    def test_qemu_missing_fails_with_the_reason(self):
        env = dict(os.environ, HC_QEMU='/nonexistent/qemu-system-arm')
        p = subprocess.run([itutil.PY, itutil.RUN, 'free_space', 'clock=lockstep', 'target=m3',
                            'duration=0.2', '--out', os.path.join(itutil.IT_DIR, 'pil_noqemu'),
                            '-q', '--no-plot'], cwd=itutil.ROOT, capture_output=True, text=True,
                           timeout=120, env=env)
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        self.assertIn("cannot start QEMU '/nonexistent/qemu-system-arm'", p.stdout)
        self.assertIn('FAILED', p.stdout)

    def test_a_configuration_the_board_refuses_reaches_tools_run(self):
        """The start in the singular band: accepted by the command line, refused by loop_init on
        the board; the reason is the run's failure line, as from the host firmware."""
        r = itutil.run('pil_refused', 'unmodelled', 'target=m3', 'theta0=-1.2,0.0',
                       'duration=0.2', timeout=300)
        self.assertEqual(r.rc, 1, r.describe())
        self.assertIn('firmware exited early (exit code 2): firmware: the field-mode configuration '
                      'was refused: harmonic field: the start configuration lies in an obstacle '
                      'cell of the map', r.stdout)
        self.assertEqual(qemu_pids('pil_refused'), [])

    def test_a_configuration_the_link_lost_is_sent_again(self):
        """The link loses the first chunk of the configuration twice (HC_PIL_DROP_CONFIG=2, the
        bridge's test instrument; on a loaded host a frame cut by a silence of the link is
        dropped by the board's decoder): the board says so, the bridge sends it again, the
        run is the run without the loss."""
        with unittest.mock.patch.dict(os.environ, {'HC_PIL_DROP_CONFIG': '2'}):
            r = itutil.run('pil_config_lost', 'free_space', 'target=m3', 'duration=0.2',
                           'expect=NO_SAFE_STOP', timeout=300)
        self.assertEqual(r.rc, 0, r.describe())
        with open(os.path.join(r.outdir, 'firmware.log')) as fh:
            log = fh.read()
        # at least the two losses the instrument made (a loaded host can lose a chunk for real:
        # one CI run resent 3 times), each said with the board's reason and counted
        again = log.count('firmware: m3: configuration sent again: configuration incomplete: '
                          'chunks missing or out of order')
        self.assertGreaterEqual(again, 2, log)
        self.assertIn(f'configuration resent {again} times', log)

    def test_a_configuration_the_link_always_loses_fails_the_run(self):
        """Lost every time: after 4 sends the run is FAILED with the reason, no QEMU left."""
        with unittest.mock.patch.dict(os.environ, {'HC_PIL_DROP_CONFIG': '99'}):
            r = itutil.run('pil_config_never', 'free_space', 'target=m3', 'duration=0.2',
                           timeout=300)
        self.assertEqual(r.rc, 1, r.describe())
        self.assertIn('the configuration did not reach the board intact in 4 sends', r.stdout)
        self.assertEqual(qemu_pids('pil_config_never'), [])

    def test_bad_image_fails_with_the_reason(self):
        """A file that is not an ELF image (QEMU would run it as raw code): refused with the
        reason before QEMU starts, exit status 1."""
        bad = os.path.join(itutil.IT_DIR, 'pil_bad_image.elf')
        os.makedirs(itutil.IT_DIR, exist_ok=True)
        with open(bad, 'wb') as fh:
            fh.write(b'not an ELF image\n')
        fw = os.path.join(itutil.ROOT, 'build', 'bin', 'firmware')
        p = subprocess.run([fw, '--clock', 'lockstep', '--waypoints', '0,1.2,0;0.5,1.5,1',
                            '--lcm-url', 'udpm://239.255.76.67:7999?ttl=0', '--target', 'm3',
                            '--m3-image', bad], cwd=itutil.ROOT, capture_output=True, text=True,
                           timeout=120)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn(f"--m3-image '{bad}': not an ELF image", p.stderr)
        self.assertEqual(qemu_pids('pil_bad_image'), [])

    def test_bridge_killed_mid_run_takes_qemu_with_it(self):
        """SIGKILL to the bridge (build/bin/firmware --target m3): QEMU dies with it
        (PR_SET_PDEATHSIG), the run is FAILED naming the firmware, the log complete."""
        proc, outdir = start_m3_run('pil_kill_bridge', 'duration=3')
        self.assertEqual(len(qemu_pids(outdir)), 1)
        p = subprocess.run(['pgrep', '-f', f'build/bin/firmware .*--m3-counts {outdir}'],
                           capture_output=True, text=True)
        pids = [int(x) for x in p.stdout.split()]
        self.assertEqual(len(pids), 1, p.stdout)
        os.kill(pids[0], signal.SIGKILL)
        r = finish(proc, outdir)
        self.assertEqual(r.rc, 1, r.describe())
        self.assertIn('firmware', ' '.join(r.summary['failures']))
        self.assertTrue(r.summary['messages_match'], r.summary['failures'])
        end = time.monotonic() + 10
        while qemu_pids(outdir) and time.monotonic() < end:
            time.sleep(0.1)
        self.assertEqual(qemu_pids(outdir), [])

    def test_qemu_killed_mid_run_fails_with_the_reason(self):
        proc, outdir = start_m3_run('pil_kill', 'duration=3')
        pids = qemu_pids(outdir)
        self.assertEqual(len(pids), 1, pids)
        os.kill(pids[0], signal.SIGKILL)
        r = finish(proc, outdir)
        out = r.stdout
        self.assertEqual(r.rc, 1, r.describe())
        self.assertIn('QEMU was killed by signal 9', out)
        s = r.summary
        self.assertFalse(s['ok'])
        # the commands stopped with the board; the log is complete up to there
        self.assertTrue(s['messages_match'], s.get('failures'))
        self.assertIn('firmware exited early (exit code 1)', out)
        self.assertLess(s['messages_logged']['ARM_COMMAND'], 3000)
        self.assertEqual(qemu_pids(outdir), [])


if __name__ == '__main__':
    unittest.main()
