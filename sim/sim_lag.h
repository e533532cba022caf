/*
 * sim_lag.h - first-order lag y' = (u - y) / tau, discretised exactly for an input u held
 * constant over each step of length h (zero-order hold):
 *     y(t + h) = u + (y(t) - u) e^(-h/tau)
 * and the exact mean of y over that step (what a torque must be to deliver the step's impulse):
 *     mean = u + (y(t) - u) (tau/h) (1 - e^(-h/tau)).
 * A unit step from y = 0 gives y_k = 1 - e^(-k h / tau) at every step k, with no
 * discretisation error. tau = 0 is a pass-through: y = mean = u exactly (no rounding).
 * Once |y - u| would fall below DBL_MIN the output is u exactly (no subnormals; without this a
 * decay to 0 would stick at the smallest subnormal, 5e-324, forever).
 * Used for the current loop of the simulated motors (sim_arm) and for the tracking
 * resolver-to-digital converter's rate output (sim_plant). Pure: no allocation, no I/O.
 */
#ifndef HC_SIM_LAG_H
#define HC_SIM_LAG_H

typedef struct {
    double decay;      /* e^(-h/tau), 0 for tau = 0 */
    double mean_gain;  /* (tau/h)(1 - e^(-h/tau)), 0 for tau = 0 */
    double y;          /* output (the input's unit) */
} sim_lag_t;

/* tau_s (s) >= 0 and h_s (s) > 0, both finite; y0 the initial output. Returns 0, or -1 on
 * invalid input (the lag is then a pass-through starting at 0). */
int sim_lag_init(sim_lag_t *l, double tau_s, double h_s, double y0);
/* Set the output (and so the state) to y, e.g. on a reset. */
void sim_lag_set(sim_lag_t *l, double y);
/* Advance one step h with input u held. Returns y at the end of the step; *mean (if not NULL)
 * receives the mean of y over the step. */
double sim_lag_step(sim_lag_t *l, double u, double *mean);

#endif
