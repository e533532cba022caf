/*
 * hal_opstop.c - the operator stop. Contract: hal_opstop.h.
 */
#include "hal/hal_opstop.h"

#include <stdio.h>
#include <string.h>

#include "hc_operator_stop_t.h"

static void on_stop(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    hal_opstop_t *o = user;
    const hal_sign_reason_t r = hal_sign_check(&o->rx, rbuf->data, rbuf->data_size);
    if (r != HAL_SIGN_OK) {
        if (o->rx.rejected[r] == 1) {
            fprintf(stderr, "firmware: %s: rejected a %u-byte message: %s (reason '%s'; "
                    "further ones are only counted)\n", channel, (unsigned)rbuf->data_size,
                    hal_sign_reason_text(r), hal_sign_reason_name(r));
        }
        return;
    }
    hc_operator_stop_t m;
    const int n = hc_operator_stop_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m);
    if (n < 0 || (uint32_t)n != rbuf->data_size) {
        if (o->malformed++ == 0) {
            fprintf(stderr, "firmware: %s: a signed %u-byte message is not one hc.operator_stop_t; "
                    "ignored\n", channel, (unsigned)rbuf->data_size);
        }
        return;
    }
    hc_operator_stop_t_decode_cleanup(&m);
    o->stops++;
    o->pending = 1;
    fprintf(stderr, "firmware: %s: signed operator stop accepted (seq %lld, key id %d)\n",
            channel, (long long)m.seq, (int)(uint8_t)m.sig.key_id);
}

int hal_opstop_open(hal_opstop_t *o, lcm_t *lcm, const hal_sign_key_t *k)
{
    memset(o, 0, sizeof *o);
    o->lcm = lcm;
    hal_sign_rx_init(&o->rx, k, HAL_CH_OPERATOR_STOP, __hc_operator_stop_t_get_hash());
    o->sub = lcm_subscribe(lcm, HAL_CH_OPERATOR_STOP, on_stop, o);
    if (o->sub == NULL) {
        fprintf(stderr, "firmware: cannot subscribe %s\n", HAL_CH_OPERATOR_STOP);
        return -1;
    }
    lcm_subscription_set_queue_capacity(o->sub, HAL_SIGN_QUEUE_CAPACITY);
    return 0;
}

void hal_opstop_close(hal_opstop_t *o)
{
    if (o->sub != NULL && o->lcm != NULL) {
        lcm_unsubscribe(o->lcm, o->sub);
    }
    o->sub = NULL;
}

int hal_opstop_take(hal_opstop_t *o)
{
    const int p = o->pending;
    o->pending = 0;
    return p;
}
