/*
 * sim_damper_net.h - the hydraulic damper network of the passive wrist (Goswami & Peshkin,
 * IJRR 1999, Fig. 3), solved as a resistive network (double precision).
 *
 * n cylinders (n <= 6), each with two ports i+ (node 2i) and i- (node 2i+1): 2n nodes. The
 * elements (accommodation = conductance, m/(N s); the mechanical analogue of a resistor network
 * with force ~ voltage across a cylinder's ports and leg velocity ~ current through it):
 *   own[i]          between i+ and i-                          (n elements)
 *   parallel[i][k]  between i+ and k+, and another between i- and k-   (2 per pair, i < k)
 *   cross[i][k]     between i+ and k-, and another between i- and k+   (2 per pair, i < k)
 * n + 4 n (n - 1) / 2 = n (2n - 1) elements: 66 for n = 6.
 *
 * Port accommodation A (n x n, leg velocity = A leg force): with G the 2n x 2n node Laplacian
 * and the change of variables V(i+) = c_i + e_i / 2, V(i-) = c_i - e_i / 2 (e the port
 * "voltages" = leg forces, c the cylinders' common-mode potentials), the port currents are
 * q = (Y_ee - Y_ec Y_cc^-1 Y_ce) e with Y = T^T G T: the Schur complement that eliminates the
 * n common modes (Kirchhoff's current law at each cylinder: no net flow into a cylinder's pair of
 * ports). Y_cc is singular by one (the whole network floats): every common mode is tied to a
 * reservoir by SIM_NET_LEAK * (largest node conductance) so the solve is regular; its effect on A is of
 * that relative order. For lattices built by eqs. (2)-(3) from a dominant A, the result is A.
 *
 * The sim needs forces from velocities: D = A^-1 (N s/m), formed from A + SIM_NET_A_MIN I so a
 * singular A (a rigid direction: some element combination with zero accommodation) becomes a
 * very stiff but finite damper (1e6 N s/m; sim_wrist applies it implicitly).
 */
#ifndef HC_SIM_DAMPER_NET_H
#define HC_SIM_DAMPER_NET_H

#define SIM_NET_MAX 6
#define SIM_NET_LEAK 1e-12    /* relative common-mode leak conductance */
#define SIM_NET_A_MIN 1e-6    /* m/(N s): accommodation floor added to A before inverting */

typedef struct {
    int n;                                   /* cylinders, 1..SIM_NET_MAX */
    double own[SIM_NET_MAX];                 /* m/(N s): a_i, >= 0 */
    double parallel[SIM_NET_MAX][SIM_NET_MAX]; /* m/(N s): a_ik1 for i < k (rest ignored), >= 0 */
    double cross[SIM_NET_MAX][SIM_NET_MAX];    /* m/(N s): a_ik2 for i < k (rest ignored), >= 0 */
} sim_net_t;

/* 1 if n is in range and every element used is finite and >= 0, else 0. */
int sim_net_valid(const sim_net_t *net);

/* The 2n x 2n node conductance matrix (Laplacian), row-major into g (length 4 n^2). */
void sim_net_laplacian(const sim_net_t *net, double *g);

/* Port accommodation A (n x n, row-major) by the Schur complement above. Returns 0, or -1 for an
 * invalid network (A unaltered). */
int sim_net_port_accommodation(const sim_net_t *net, double *a);

/* Port damping D = (A + SIM_NET_A_MIN I)^-1 (n x n): leg forces = -D leg velocities for the
 * passive network. Returns 0, or -1 (invalid network; D unaltered). */
int sim_net_port_damping(const sim_net_t *net, double *dmp);

/* Solve a x = b in place (a n x n destroyed, b n x m overwritten by x), partial pivoting.
 * Returns 0, or -1 if a pivot is below 1e-300 (b undefined). Shared with sim_wrist. */
int sim_net_solve(double *a, double *b, int n, int m);

#endif
