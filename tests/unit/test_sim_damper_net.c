/*
 * test_sim_damper_net.c - the wrist's hydraulic network (sim/sim_damper_net.c): random dominant
 * matrices round-trip through the firmware's dampers (eqs. 2-3, firmware/wrist) -> the 66-element
 * network -> its port accommodation (Schur complement over the 12 ports) -> A_j again; an
 * independent impedance solve (currents injected, one node grounded) agrees; the lattice is the
 * complete graph on the 12 ports; the damping is the inverse.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "unit_util.h"

#include "../../sim/sim_damper_net.h"
#include "wrist/wrist.h"

/* The Schur complement in binary64 on entries of order 1 with the 1e-12 relative leak:
 * 1e-10 absolute (measured ~1e-15 .. 1e-12). */
#define TOL_NET 1e-10

static void random_dominant(rng_t *rg, int n, q16_t *a)
{
    for (int i = 0; i < n; i++)
        for (int k = i + 1; k < n; k++) {
            const uint64_t u = rng_next(rg);
            q16_t v = (q16_t)((int64_t)(u % (4u * 65536u + 1u)) - 2 * 65536);
            if (u % 5 == 0)
                v = 0;
            a[i * n + k] = v;
            a[k * n + i] = v;
        }
    for (int i = 0; i < n; i++) {
        int64_t s = 0;
        for (int k = 0; k < n; k++)
            if (k != i)
                s += a[i * n + k] < 0 ? -(int64_t)a[i * n + k] : a[i * n + k];
        const uint64_t u = rng_next(rg);
        a[i * n + i] = (q16_t)(s + (u % 4 == 0 ? 0 : 1 + (int64_t)(u % 65536u)));
    }
}

static void to_net(const wrist_dampers_t *dm, sim_net_t *net)
{
    memset(net, 0, sizeof *net);
    net->n = dm->n;
    for (int i = 0; i < dm->n; i++) {
        net->own[i] = d(dm->own[i]);
        for (int k = i + 1; k < dm->n; k++) {
            net->parallel[i][k] = d(dm->parallel[i][k]);
            net->cross[i][k] = d(dm->cross[i][k]);
        }
    }
}

/* independent: port impedance Z by injecting unit flows (node 2n-1 grounded), A = Z^-1 */
static int impedance_method(const sim_net_t *net, double *a)
{
    const int n = net->n, nn = 2 * n, m = nn - 1;
    double g[144], gr[121], b[121 * 6];
    sim_net_laplacian(net, g);
    for (int u = 0; u < m; u++)
        for (int v = 0; v < m; v++)
            gr[u * m + v] = g[u * nn + v];
    memset(b, 0, sizeof b);
    for (int k = 0; k < n; k++) {
        if (2 * k < m)
            b[(2 * k) * n + k] += 1.0;
        if (2 * k + 1 < m)
            b[(2 * k + 1) * n + k] -= 1.0;
    }
    if (sim_net_solve(gr, b, m, n) != 0)
        return -1;
    double z[36];
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++) {
            const double vp = 2 * i < m ? b[(2 * i) * n + k] : 0.0;
            const double vm = 2 * i + 1 < m ? b[(2 * i + 1) * n + k] : 0.0;
            z[i * n + k] = vp - vm;
        }
    double id[36];
    for (int i = 0; i < n * n; i++)
        id[i] = (i % (n + 1)) == 0 ? 1.0 : 0.0;
    if (sim_net_solve(z, id, n, n) != 0)
        return -1;
    memcpy(a, id, sizeof(double) * (size_t)(n * n));
    return 0;
}

static void random_dominant_round_trip(void **state)
{
    (void)state;
    rng_t rg = { 0xdeadbeefcafef00dull };
    double worst = 0.0;
    for (int trial = 0; trial < 300; trial++) {
        const int n = 1 + trial % 6;
        q16_t a[36];
        wrist_dampers_t dm;
        random_dominant(&rg, n, a);
        assert_int_equal(wrist_dampers(a, n, &dm, NULL, NULL), WRIST_OK);
        sim_net_t net;
        to_net(&dm, &net);
        double back[36];
        assert_int_equal(sim_net_port_accommodation(&net, back), 0);
        for (int i = 0; i < n * n; i++) {
            assert_near(back[i], d(a[i]), TOL_NET);
            worst = fmax(worst, fabs(back[i] - d(a[i])));
        }
    }
    print_message("network round trip: worst |A_net - A_j| = %.3g m/(N s) over 300 matrices\n", worst);
}

static void impedance_method_agrees(void **state)
{
    (void)state;
    rng_t rg = { 77 };
    for (int trial = 0; trial < 100; trial++) {
        sim_net_t net;
        memset(&net, 0, sizeof net);
        net.n = 2 + trial % 5;
        /* every element positive (a fully connected lattice, A regular) */
        for (int i = 0; i < net.n; i++) {
            net.own[i] = 0.1 + (double)(rng_next(&rg) % 1000) / 1000.0;
            for (int k = i + 1; k < net.n; k++) {
                net.parallel[i][k] = 0.01 + (double)(rng_next(&rg) % 1000) / 1000.0;
                net.cross[i][k] = 0.01 + (double)(rng_next(&rg) % 1000) / 1000.0;
            }
        }
        double a1[36], a2[36];
        assert_int_equal(sim_net_port_accommodation(&net, a1), 0);
        assert_int_equal(impedance_method(&net, a2), 0);
        for (int i = 0; i < net.n * net.n; i++)
            assert_near(a1[i], a2[i], 1e-9 * (1.0 + fabs(a2[i])));
        /* eqs. (2)-(3) inverted: A_ii = a_i + sum (a1 + a2)/2, A_ik = (a2 - a1)/2 */
        for (int i = 0; i < net.n; i++) {
            double dia = net.own[i];
            for (int k = 0; k < net.n; k++) {
                if (k == i)
                    continue;
                const int lo = i < k ? i : k, hi = i < k ? k : i;
                dia += 0.5 * (net.parallel[lo][hi] + net.cross[lo][hi]);
                assert_near(a1[i * net.n + k], 0.5 * (net.cross[lo][hi] - net.parallel[lo][hi]), TOL_NET);
            }
            assert_near(a1[i * net.n + i], dia, TOL_NET);
        }
    }
}

static void sixty_six_elements_complete_graph(void **state)
{
    (void)state;
    sim_net_t net;
    memset(&net, 0, sizeof net);
    net.n = 6;
    for (int i = 0; i < 6; i++) {
        net.own[i] = 1.0;
        for (int k = i + 1; k < 6; k++) {
            net.parallel[i][k] = 1.0;
            net.cross[i][k] = 1.0;
        }
    }
    double g[144];
    sim_net_laplacian(&net, g);
    int edges = 0;
    for (int u = 0; u < 12; u++)
        for (int v = u + 1; v < 12; v++)
            edges += g[u * 12 + v] != 0.0;
    assert_int_equal(edges, 66);
    assert_int_equal(WRIST_N_ELEMENTS(6), 66);
    /* every row of a Laplacian sums to zero */
    for (int u = 0; u < 12; u++) {
        double s = 0;
        for (int v = 0; v < 12; v++)
            s += g[u * 12 + v];
        assert_near(s, 0.0, 1e-15);
    }
}

static void damping_is_inverse_and_floor(void **state)
{
    (void)state;
    sim_net_t net;
    memset(&net, 0, sizeof net);
    net.n = 3;
    net.own[0] = 0.2;
    net.own[1] = 0.5;
    net.own[2] = 0.1;
    net.cross[0][1] = 0.3;
    net.parallel[1][2] = 0.4;
    double a[9], dm[9];
    assert_int_equal(sim_net_port_accommodation(&net, a), 0);
    assert_int_equal(sim_net_port_damping(&net, dm), 0);
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++) {
            double s = 0;
            for (int j = 0; j < 3; j++)
                s += (a[i * 3 + j] + (i == j ? SIM_NET_A_MIN : 0.0)) * dm[j * 3 + k];
            assert_near(s, i == k ? 1.0 : 0.0, 1e-9);
        }
    /* a disconnected cylinder with no own element: rigid (damping 1/A_MIN) yet finite */
    net.own[2] = 0.0;
    net.parallel[1][2] = 0.0;
    assert_int_equal(sim_net_port_damping(&net, dm), 0);
    assert_near(dm[8], 1.0 / SIM_NET_A_MIN, 1e-3 / SIM_NET_A_MIN);
    /* invalid */
    net.own[0] = -1.0;
    assert_int_equal(sim_net_valid(&net), 0);
    assert_int_equal(sim_net_port_accommodation(&net, a), -1);
    net.own[0] = NAN;
    assert_int_equal(sim_net_port_damping(&net, dm), -1);
    net.own[0] = 0.1;
    net.n = 7;
    assert_int_equal(sim_net_valid(&net), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(random_dominant_round_trip),
        cmocka_unit_test(impedance_method_agrees),
        cmocka_unit_test(sixty_six_elements_complete_graph),
        cmocka_unit_test(damping_is_inverse_and_floor),
    };
    return cmocka_run_group_tests_name("sim_damper_net", tests, NULL, NULL);
}
