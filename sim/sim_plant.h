/*
 * sim_plant.h - the simulated plant as distinct from the firmware's model: parameter presets,
 * the sensing models (encoders, rate, force sensor) and the actuator settings handed to sim_arm
 * (docs/arm.md, "The plant (sim) versus the model (firmware)").
 *
 * Kazerooni, Waibel & Kim (1990) ran eq. (29) with M-hat and C-hat "computed in closed form and
 * the coefficients experimentally identified": the controller's model is an identification
 * result and the real arm differs from it by a few percent, has friction, a tool, sensors with
 * a resolution and a bandwidth, and a current loop. Two presets give the default of every plant
 * setting; each setting given explicitly overrides the preset's value:
 *
 *   setting                 exact     identified   why (identified)
 *   scale m1,m2,lc1,lc2,i1,i2  1 x6   1.04, 0.96, 0.98, 1.05, 1.06, 0.95
 *        identification fixes the well-excited combinations (first moments m lc, M22) to about
 *        1 %, the split into m and lc and the rotor/hub inertias only to several %: m2 lc2 is
 *        off by +0.8 % (0.96 x 1.05), m1 lc1 by +1.9 %, I1 by +6 % (rotor of the large motor),
 *        I2 by -5 %
 *   tool_mass (kg)          0         0.25         a tool / wrist beyond the force sensor fitted
 *        after the identification (the sensor reads its inertial force in free space)
 *   joint_damping (N m s/rad) 0,0     0.3, 0.1     bearing, seal and eddy-current losses of the
 *        direct-drive motors (no gearbox: small)
 *   coulomb (N m)           0,0       0.5, 0.2     bearing/seal friction and cogging, about
 *        0.35 % of each motor's peak torque (150, 50 N m)
 *   encoder_bits            0         16           resolver-to-digital converter, 16 bit:
 *        2 pi / 65536 = 9.6e-5 rad per count (0 = exact angles)
 *   velocity_lag_ms         0         0.5          the tracking R/D converter's rate output,
 *        a first-order lag of ~320 Hz bandwidth
 *   current_lag_ms          0         0.3          PWM current loop of ~530 Hz bandwidth
 *   wrench_bias (N)         0,0       0.1, -0.05   F/T sensor offset left after taring
 *        (thermal drift of the strain gauges, ~0.1 % of a 100 N range)
 *   wrench_noise (N, N m)   0         0.05         strain-gauge noise at 1 kHz
 *   motor_torque_bias (N m) 0,0       0.15, -0.05  offset of the phase-current sensors (Hall)
 *        left after the drive's zero calibration, ~0.1 % of full scale (150, 50 N m peak)
 *   motor_torque_noise (N m) 0,0      0.15, 0.05   their noise at 1 kHz: ADC quantisation and
 *        PWM ripple left by the current loop's filtering, ~0.1 % of full scale rms
 *        (ARM_STATE.tau_motor = tau_applied + bias + noise; K_t is taken as exact: its error
 *        would scale the torque like an inertia error, docs/contact_sensing.md)
 * exact = the firmware's model exactly: sim_arm_params_default, no tool, friction, lags,
 * quantisation, bias or noise. The command delay and torque noise are not part of a preset.
 *
 * Sensing (sim_sensor_*): theta is published quantised to round(theta / q) q, q = 2 pi / 2^B
 * (B = encoder_bits; 0 = exact); theta_dot is the true hinge rate through a first-order lag of
 * velocity_lag_ms (sim_lag.h, exact coefficient e^(-h/tau), updated after every physics step
 * with the rate at the end of the step); wrench x, y get the constant bias; every wrench
 * component gets N(0, wrench_noise^2) noise (6 draws per reading, only if wrench_noise > 0).
 * Pure: no allocation, no I/O.
 */
#ifndef HC_SIM_PLANT_H
#define HC_SIM_PLANT_H

#include <stddef.h>
#include <stdint.h>

#include "sim_arm.h"
#include "sim_lag.h"
#include "sim_rng.h"

typedef enum { SIM_PLANT_IDENTIFIED = 0, SIM_PLANT_EXACT = 1 } sim_plant_preset_t;

#define SIM_PLANT_SCALE_N 6
#define SIM_PLANT_SCALE_MIN 0.5
#define SIM_PLANT_SCALE_MAX 2.0
#define SIM_PLANT_BITS_MIN 8      /* encoder_bits: 0 or [8, 24] */
#define SIM_PLANT_BITS_MAX 24
#define SIM_PLANT_LAG_MS_MAX 20.0 /* velocity and current lag, ms */
#define SIM_PLANT_BIAS_MAX 100.0  /* N */

/* Order of sim_plant_t.scale: factors on these sim_arm_params_t fields. */
enum { SIM_PLANT_M1, SIM_PLANT_M2, SIM_PLANT_LC1, SIM_PLANT_LC2, SIM_PLANT_I1, SIM_PLANT_I2 };

typedef struct {
    double scale[SIM_PLANT_SCALE_N]; /* 1: factors on m1, m2, lc1, lc2, i1, i2 of the model */
    double tool_mass;                /* kg: extra tool mass beyond the sensor */
    double joint_damping[2];         /* N m s/rad: viscous joint friction */
    double coulomb[2];               /* N m: Coulomb joint friction */
    int32_t encoder_bits;            /* bits per turn, 0 = exact */
    double velocity_lag_ms;          /* ms: rate sensing time constant */
    double current_lag_ms;           /* ms: current loop time constant */
    double wrench_bias[2];           /* N: sensed force offset, x, y (world) */
    double wrench_noise;             /* N and N m: std dev on each wrench component */
    double motor_torque_bias[2];     /* N m: offset of the current sensors' torque (K_t i) */
    double motor_torque_noise[2];    /* N m: std dev of their noise, per joint */
} sim_plant_t;

/* The preset's values (table above). */
void sim_plant_preset(sim_plant_preset_t which, sim_plant_t *out);
/* "identified" / "exact" (static storage), "?" for anything else. */
const char *sim_plant_preset_name(sim_plant_preset_t which);

/* The plant's link parameters: sim_arm_params_default with the scale factors applied
 * (l1, l2 unchanged). Returns 0, or -1 if a factor is outside [0.5, 2] or non-finite or a
 * centre of mass falls outside its link (lc > l); then err (if errlen > 0) says which. */
int sim_plant_params(const sim_plant_t *p, sim_arm_params_t *out, char *err, size_t errlen);

/* Fill the physics part of cfg (params, damping, Coulomb, tool mass, current lag) from the
 * plant; the rest of cfg is left as it is. Returns sim_plant_params' result. */
int sim_plant_arm_config(const sim_plant_t *p, sim_arm_config_t *cfg, char *err, size_t errlen);

/* theta rounded to the nearest multiple of 2 pi / 2^bits (ties away from zero); bits 0: theta. */
double sim_plant_quantise(double theta, int bits);

/* The sensing chain of one arm. */
typedef struct {
    sim_lag_t rate[2];   /* rad/s: lagged joint rates */
    int bits;
    double bias[2];      /* N */
    double noise;        /* N, N m */
} sim_sensor_t;

/* h: physics step (s). Returns 0, or -1 on an invalid lag or h. */
int sim_sensor_init(sim_sensor_t *s, const sim_plant_t *p, double h);
/* Start the rate filters at these rates (rad/s), e.g. the arm's after a reset. */
void sim_sensor_reset(sim_sensor_t *s, const double rate[2]);
/* After every physics step: the true joint rates at its end (rad/s). */
void sim_sensor_step(sim_sensor_t *s, const double rate[2]);
/* What the sensors report for the true reading: quantised theta, lagged theta_dot, wrench
 * with bias (+ noise from rng, which may be NULL only if the noise is 0); tau_applied and
 * endpoint copied. out may be truth. */
void sim_sensor_read(const sim_sensor_t *s, const sim_arm_reading_t *truth, sim_rng_t *rng,
                     sim_arm_reading_t *out);

#endif
