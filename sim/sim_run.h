/*
 * sim_run.h - the simulator process: LCM bus, the two clocks, faults, status (docs/interfaces.md).
 *
 * Per control period n (both clocks): publish ARM_STATE seq n (the state at utime n * period,
 * as the plant's sensors report it: sim_plant.h), then integrate physics_hz/control_hz ODE steps
 * with the motor torque command chosen for the period, then check for blow-up (NaN state,
 * kinetic energy above --max-energy; a wall penetration beyond --wall-max-penetration and an
 * obstacle penetration beyond --obstacle-max-penetration are checked after every physics step
 * and stop the run at that step).
 * ARM_STATE.tau_ext: the arm's external joint torques of the period's last physics step
 * (sim_arm.h) plus N(0, --tau-ext-noise^2) per component, drawn from rng_tau_ext (seeded with
 * --seed ^ SIM_RUN_TAU_EXT_STREAM) so the other noise sequences do not depend on it.
 * Sample and hold, N = --command-delay: the torque computed from state n acts from the start of
 * period n + N (sim_cmdq.h), on both clocks.
 *  - lockstep: the sim waits for the ARM_COMMAND with state_seq == n, then runs period n with
 *    the answer to state n - N (zero torque during the first N periods; N = 0: the answer to n).
 *    No answer within --resend-ms (500 ms) of wall time: state n is re-published
 *    (command_timeouts + 1); no answer within --give-up-s (10 s): final status ERROR, exit 4.
 *    An answer that fails validation counts as the answer (so the loop cannot hang on it) but
 *    is rejected and stands for zero torque. Answers for any other seq (late replies to a
 *    re-sent state) are stale: rejected, ignored.
 *  - realtime: periods start on absolute CLOCK_MONOTONIC deadlines; period n holds the newest
 *    valid ARM_COMMAND answering a state <= n - N (zero-order hold; N >= 1, sim_args refuses
 *    0), zero if none or if it is older than 50 ms of wall time counted from its arrival plus
 *    N - 1 periods (amplifier watchdog). An invalid command is rejected and stands for zero
 *    torque when due. A command that answers a state not yet published is rejected. If the sim
 *    falls more than 100 ms behind it drops the backlog instead of racing (counted in overruns).
 * Validation: every torque finite and |tau| <= SIM_ARM_TAU_ABSURD (1e4 N m); valid torques
 * beyond --tau-max are clamped (sim_arm), the result is reported in tau_applied.
 * ARM_COMMAND / SIM_CONTROL payloads that do not decode are dropped and counted (a malformed
 * command in commands_rejected; it answers nothing), the first of each described on stderr.
 * SIM_CONTROL: PAUSE stops physics and ARM_STATE (SIM_STATUS continues, detail "paused");
 * RESUME continues (realtime re-bases its deadlines: no catch-up); STEP while paused runs one
 * control period; RESET returns the arm to --theta0 at rest with zero held torque and no
 * command in flight (seq and utime keep counting, so consumers' staleness checks still hold;
 * the wall's maximum penetration and contact steps too); QUIT ends like --duration (DONE).
 * SIGINT/SIGTERM end the same way (detail "signal").
 * SIM_STATUS: every 100 ms of wall time, and once more with is_final = 1 before exit;
 * published_count includes the message that carries it; max_penetration, contact_force and
 * contact_steps are the wall's ground truth (sim_wall.h; 0 without a wall); min_clearance,
 * obstacle_force, max_obstacle_force, obstacle_contact_steps, obstacle_contacts, link_touched,
 * hidden_touched the obstacles' (sim_obstacles.h; 1e9 / 0 without boxes).
 * Faults: --fault-silence-at S: from sim time S no ARM_STATE; realtime keeps the physics
 * running, lockstep stops stepping (nothing to step against); after 1 s of wall time the run
 * ends normally (DONE, exit 0). --fault-nan-at S: theta[0] published as NaN from S on.
 * --fault-drop-state-at S: from sim time S ARM_STATE is dropped on its way to the firmware
 * while the physics keeps stepping: realtime publishes nothing more; lockstep stops waiting for
 * answers (none can come) and steps as fast as it can with the torque due or held, then, at
 * the end of --duration, waits the same 1 s of wall time for the firmware's watchdog; commands
 * that arrive answer no awaited state and are rejected, so the lockstep run is deterministic.
 * Servo drive (sim_drive.h, both clocks): every period the drive hears whether a fresh valid
 * command arrived (lockstep: the period's answer passed validation; realtime: a valid command
 * arrived since the previous period began) and its brake flag (ARM_COMMAND.brake, acting from
 * that period on, outside the command-delay pipeline like an enable input). After
 * --drive-timeout-periods (5) periods without one, or on a brake request, the joints are
 * braked dynamically, tau_i = -b_i theta_dot_i (--drive-brake, 50,10 N m s/rad; refused above
 * the explicit-step bound of --joint-damping), the commanded torque ignored, until a fresh
 * command without the request. SIM_STATUS carries the latest braking episode.
 * Output: one banner line on stdout at start (with the resolved plant: every value, the
 * command delay, the wall), one summary line at the end; errors on stderr; nothing per tick.
 * Start-up refuses (exit 2) joint damping too stiff for the explicit step, a wall that the
 * end point starts inside of and a start where a link (or the tool) overlaps a box.
 */
#ifndef HC_SIM_RUN_H
#define HC_SIM_RUN_H

#include <signal.h>

#include "sim_args.h"

/* Exit status of sim_run (and of the process). */
#define SIM_EXIT_OK 0
#define SIM_EXIT_STARTUP 1
#define SIM_EXIT_USAGE 2
#define SIM_EXIT_BLOWUP 3
#define SIM_EXIT_GIVE_UP 4

#define SIM_RUN_FAULT_RANGE_RAD 10.0 /* rad: theta[1] of a 'range' state fault (limit 2.8) */
#define SIM_RUN_STALE_MS 50.0      /* realtime: held command older than this -> zero torque */
#define SIM_RUN_STATUS_PERIOD 0.1  /* s of wall time between SIM_STATUS messages */
#define SIM_RUN_SILENCE_TAIL 1.0   /* s of wall time after --fault-silence-at before exit */
#define SIM_RUN_MAX_LAG 0.1        /* s: realtime backlog beyond this is dropped */
/* The tau_ext noise generator is seeded with --seed XOR this ("tau_ext" in ASCII): a stream of
 * its own, so the wrench and torque noise of a run are the same with and without it. */
#define SIM_RUN_TAU_EXT_STREAM 0x7461755f657874ULL
#define SIM_RUN_TAU_MOTOR_STREAM 0x7461755f6d6f74ULL

/* Run one scenario. *stop is polled (set it from a signal handler to end the run cleanly).
 * Returns a SIM_EXIT_* code. */
int sim_run(const sim_args_t *args, volatile sig_atomic_t *stop);

#endif
