/*
 * hal_lcm.c - LCM connection, ARM_STATE reception, publishing with counters,
 * wire conversion.
 */
#include "hal/hal_lcm.h"
#include "hal/hal_args.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>

static const char *const k_pub_channels[HAL_PUB_N] = { HAL_CH_COMMAND, HAL_CH_STATUS, HAL_CH_FIELD };

fix_err_t hal_q16_from_double(double x, q16_t *out)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    return q16_from_f64_bits(bits, out);
}

double hal_q16_to_double(q16_t x)
{
    uint64_t bits = q16_to_f64_bits(x);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

void hal_state_to_input(const hc_arm_state_t *s, loop_input_t *in)
{
    memset(in, 0, sizeof *in);
    in->present = 1;
    in->seq = s->seq;
    in->utime = s->utime;
    in->conv_err = FIX_OK;
    const double *src[14] = { &s->theta[0], &s->theta[1], &s->theta_dot[0], &s->theta_dot[1],
                              &s->wrench[0], &s->wrench[1], &s->wrench[2], &s->wrench[3],
                              &s->wrench[4], &s->wrench[5], &s->tau_ext[0], &s->tau_ext[1],
                              &s->tau_motor[0], &s->tau_motor[1] };
    q16_t *dst[14] = { &in->theta[0], &in->theta[1], &in->theta_dot[0], &in->theta_dot[1],
                       &in->wrench[0], &in->wrench[1], &in->wrench[2], &in->wrench[3],
                       &in->wrench[4], &in->wrench[5], &in->tau_ext[0], &in->tau_ext[1],
                       &in->tau_motor[0], &in->tau_motor[1] };
    for (int k = 0; k < 14; k++) {
        fix_err_t e = hal_q16_from_double(*src[k], dst[k]);
        if (e != FIX_OK && in->conv_err == FIX_OK) {
            in->conv_err = e;
            in->conv_field = k + 1;
        }
    }
}

/* ARM_STATE handler on the raw payload. The lcm-gen subscription stub would
 * print every decode failure and drop it uncounted; here a payload that is not
 * an hc.arm_state_t (another type's fingerprint, truncated, trailing garbage) is
 * counted in states_malformed (reported as rejected in CONTROLLER_STATUS), the
 * first one is described on stderr, and it never reaches the loop: to the loop
 * it is a lost message, so the watchdog still stops the arm if only garbage
 * arrives. */
static void on_state_raw(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    hal_lcm_t *h = user;
    hc_arm_state_t msg;
    memset(&msg, 0, sizeof msg);
    const int n = hc_arm_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg);
    if (n < 0 || (uint32_t)n != rbuf->data_size) {
        if (h->states_malformed++ == 0) {
            fprintf(stderr, "firmware: %s: dropped a %u-byte message that is not a valid "
                    "hc.arm_state_t (%s; expected %d bytes); further ones are only counted\n",
                    channel, (unsigned)rbuf->data_size,
                    n < 0 ? "fingerprint mismatch or truncated" : "trailing bytes",
                    hc_arm_state_t_encoded_size(&msg));
        }
        return;
    }
    if (h->state_new > 0) {
        h->states_superseded++;
    }
    h->state = msg;              /* fixed-size arrays only: a plain copy is complete */
    h->state_new++;
    h->states_in++;
}

int hal_lcm_open(hal_lcm_t *h, const char *url)
{
    memset(h, 0, sizeof *h);
    h->lcm = lcm_create(url);
    if (h->lcm == NULL) {
        fprintf(stderr, "firmware: --lcm-url: bad value '%s': LCM cannot open it; expected "
                "provider://address, e.g. " HAL_DEFAULT_URL "\n", url);
        return -1;
    }
    h->sub = lcm_subscribe(h->lcm, HAL_CH_STATE, on_state_raw, h);
    if (h->sub == NULL) {
        fprintf(stderr, "firmware: cannot subscribe %s\n", HAL_CH_STATE);
        lcm_destroy(h->lcm);
        h->lcm = NULL;
        return -1;
    }
    return 0;
}

void hal_lcm_close(hal_lcm_t *h)
{
    if (h->lcm != NULL) {
        if (h->sub != NULL) {
            lcm_unsubscribe(h->lcm, h->sub);
        }
        lcm_destroy(h->lcm);
    }
    h->lcm = NULL;
    h->sub = NULL;
}

int hal_lcm_wait(hal_lcm_t *h, int64_t timeout_ns)
{
    if (timeout_ns < 0) {
        timeout_ns = 0;
    }
    int fd = lcm_get_fileno(h->lcm);
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(fd, &rd);
    struct timeval tv;
    int64_t us = (timeout_ns + 999) / 1000;
    tv.tv_sec = (time_t)(us / 1000000);
    tv.tv_usec = (suseconds_t)(us % 1000000);
    int rc = select(fd + 1, &rd, NULL, NULL, &tv);
    if (rc < 0) {
        return -1;
    }
    if (rc == 0) {
        return 0;
    }
    return lcm_handle(h->lcm) == 0 ? 1 : -1;
}

void hal_lcm_drain(hal_lcm_t *h)
{
    while (hal_lcm_wait(h, 0) == 1) {
    }
}

int hal_lcm_take_state(hal_lcm_t *h, hc_arm_state_t *s)
{
    if (h->state_new == 0) {
        return 0;
    }
    *s = h->state;
    h->state_new = 0;
    return 1;
}

int hal_lcm_publish_command(hal_lcm_t *h, const hc_arm_command_t *c)
{
    h->published[HAL_PUB_COMMAND]++;
    int rc = hc_arm_command_t_publish(h->lcm, HAL_CH_COMMAND, c);
    if (rc != 0) {
        h->publish_errors++;
    }
    return rc;
}

int hal_lcm_publish_field(hal_lcm_t *h, const hc_harmonic_field_t *m)
{
    h->published[HAL_PUB_FIELD]++;
    int rc = hc_harmonic_field_t_publish(h->lcm, HAL_CH_FIELD, m);
    if (rc != 0) {
        h->publish_errors++;
    }
    return rc;
}

int hal_lcm_publish_status(hal_lcm_t *h, hc_controller_status_t *st)
{
    h->published[HAL_PUB_STATUS]++;
    st->num_published = HAL_PUB_N;
    st->published_channel = (char **)k_pub_channels;
    st->published_count = h->published;
    int rc = hc_controller_status_t_publish(h->lcm, HAL_CH_STATUS, st);
    if (rc != 0) {
        h->publish_errors++;
    }
    return rc;
}
