/*
 * m3_entry.c - bare-metal Cortex-M3 entry for the firmware-size proof
 * (tools/firmware-size). It is not a HAL: it only makes the linker keep the
 * real control path. Reset copies .data, clears .bss and runs main(), which
 * initialises the loop once and then calls loop_step() forever with inputs
 * read from a volatile mailbox (so nothing can be constant-folded away).
 *
 * The core's entry points are referenced weakly: a module that does not exist
 * (yet) resolves to 0 and its call is skipped, so the proof links whatever
 * the core currently provides. All storage is static, sized at compile time.
 */
#include <stdint.h>

#include "fixed/fixed.h"
#include "arm/arm.h"
#include "arm/traj.h"
#include "loop/loop.h"

#pragma weak loop_config_default
#pragma weak loop_init
#pragma weak loop_step
#pragma weak traj_init
#pragma weak arm_params_default
#pragma weak arm_gains_default
#pragma weak arm_torque_eq29
#pragma weak arm_sigma_min_jkj

/* Linker-script symbols (tools/embedded/m3.ld). */
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;

/* The "bus": a HAL would fill these from its transport. */
typedef struct {
    volatile int32_t theta[ARM_DOF];
    volatile int32_t theta_dot[ARM_DOF];
    volatile int32_t wrench[6];
    volatile int32_t present;
    volatile int32_t tau[ARM_DOF];
    volatile int32_t mode;
    volatile int32_t tau_ext[ARM_DOF];
    volatile int32_t field_mode;   /* 1: the harmonic field mode (links the field and its solvers) */
} mailbox_t;

static mailbox_t mbox;
static loop_t loop_state;
static loop_config_t loop_cfg;
static traj_t traj;
static harmonic_t field;   /* the 64 x 64 field of the Cortex-M build (harmonic.h) */

int main(void);
void reset_handler(void);
void default_handler(void);

static void read_input(loop_input_t *in, int64_t seq)
{
    int i;
    in->present = (int)mbox.present;
    in->seq = seq;
    in->utime = seq * 1000;
    in->conv_err = FIX_OK;
    in->conv_field = 0;
    in->wait_tick = 0;
    for (i = 0; i < ARM_DOF; i++) {
        in->theta[i] = mbox.theta[i];
        in->theta_dot[i] = mbox.theta_dot[i];
    }
    for (i = 0; i < 6; i++) {
        in->wrench[i] = mbox.wrench[i];
    }
    for (i = 0; i < ARM_DOF; i++) {
        in->tau_ext[i] = mbox.tau_ext[i];
    }
}

static void run_loop(void)
{
    static const traj_waypoint_t wp[2] = {
        { { 0, Q16_HALF_PI }, 0 },
        { { Q16_RATIO(1, 2), Q16_RATIO(3, 4) }, Q16_INT(2) },
    };
    loop_input_t in;
    loop_output_t out;
    int64_t seq = 0;
    loop_config_default(&loop_cfg);
    if (mbox.field_mode) {
        /* the field mode: a 64 x 64 c-space field built from one workspace box at init and
         * relaxed inside every tick (tools/firmware-size reports its RAM) */
        loop_cfg.field_mode = 1;
        loop_cfg.field = &field;
        loop_cfg.nav.cs.n_boxes = 1;
        loop_cfg.nav.cs.boxes[0].x_min = Q16_RATIO(55, 100);
        loop_cfg.nav.cs.boxes[0].y_min = -Q16_RATIO(1, 10);
        loop_cfg.nav.cs.boxes[0].x_max = Q16_RATIO(95, 100);
        loop_cfg.nav.cs.boxes[0].y_max = Q16_RATIO(2, 10);
    }
    if (traj_init(&traj, wp, 2) != FIX_OK || loop_init(&loop_state, &loop_cfg, &traj) != FIX_OK) {
        for (;;) {
        }
    }
    for (;;) {
        int i;
        read_input(&in, seq++);
        loop_step(&loop_state, &in, &out);
        for (i = 0; i < ARM_DOF; i++) {
            mbox.tau[i] = out.tau[i];
        }
        mbox.mode = (int32_t)out.mode;
    }
}

/* Without the loop: keep the arm's control law (if present) and a sample of
 * the fixed-point library on the path, so the size figure is still honest. */
static void run_fallback(void)
{
    arm_params_t p;
    arm_gains_t g;
    fix_sat_t sat = { 0 };
    for (;;) {
        q16_t th[ARM_DOF];
        q16_t s;
        q16_t c;
        th[0] = mbox.theta[0];
        th[1] = mbox.theta[1];
        q16_sincos(th[0], &s, &c);
        mbox.tau[0] = q16_smul(s, c, &sat) + q16_atan2(th[1], th[0]);
        if (arm_params_default && arm_gains_default && arm_sigma_min_jkj) {
            arm_params_default(&p);
            arm_gains_default(&g);
            mbox.tau[1] = arm_sigma_min_jkj(&p, &g, th, &sat);
        }
        mbox.mode = (int32_t)sat.count;
    }
}

int main(void)
{
    if (loop_config_default && loop_init && loop_step && traj_init) {
        run_loop();
    }
    run_fallback();
    return 0;
}

void reset_handler(void)
{
    uint32_t *src = &_sidata;
    uint32_t *dst;
    for (dst = &_sdata; dst < &_edata; dst++) {
        *dst = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; dst++) {
        *dst = 0;
    }
    (void)main();
    for (;;) {
    }
}

void default_handler(void)
{
    for (;;) {
    }
}

/* Cortex-M vector table: initial stack pointer, then the exception handlers. */
typedef void (*vector_t)(void);
__attribute__((section(".isr_vector"), used))
static const vector_t vectors[16] = {
    (vector_t)(uintptr_t)&_estack,
    reset_handler,
    default_handler,   /* NMI */
    default_handler,   /* HardFault */
    default_handler,   /* MemManage */
    default_handler,   /* BusFault */
    default_handler,   /* UsageFault */
    0, 0, 0, 0,
    default_handler,   /* SVCall */
    default_handler,   /* DebugMon */
    0,
    default_handler,   /* PendSV */
    default_handler,   /* SysTick */
};
