/*
 * pil_link.c - frame encoder/decoder of the board <-> bridge link (pil_link.h).
 */
#include "pil/pil_link.h"

#include <string.h>

/* CRC-32 (IEEE, reflected polynomial 0xEDB88320), four bits at a time: a 64-byte table
 * instead of 1 KiB (flash) for ~2x the work per byte. */
static const uint32_t CRC_NIBBLE[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
    0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
};

uint32_t pil_crc32(uint32_t crc, const uint8_t *p, size_t n)
{
    crc = ~crc;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        crc = (crc >> 4) ^ CRC_NIBBLE[crc & 15u];
        crc = (crc >> 4) ^ CRC_NIBBLE[crc & 15u];
    }
    return ~crc;
}

static void inc(uint32_t *c)
{
    if (*c != UINT32_MAX) {
        (*c)++;
    }
}

void pil_rx_init(pil_rx_t *rx)
{
    memset(rx, 0, sizeof *rx);
}

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

int pil_rx_byte(pil_rx_t *rx, uint8_t b)
{
    switch (rx->phase) {
    case 0:
        if (b == PIL_SYNC0) {
            rx->buf[0] = b;
            rx->phase = 1;
        } else {
            inc(&rx->junk_bytes);
        }
        return 0;
    case 1:
        if (b == PIL_SYNC1) {
            rx->buf[1] = b;
            rx->have = 2;
            rx->phase = 2;
        } else {
            inc(&rx->junk_bytes);                  /* the SYNC0 before */
            if (b == PIL_SYNC0) {
                rx->phase = 1;
            } else {
                inc(&rx->junk_bytes);
                rx->phase = 0;
            }
        }
        return 0;
    case 2:
        rx->buf[rx->have++] = b;
        if (rx->have == PIL_HEADER) {
            const uint32_t len = (uint32_t)rx->buf[4] | (uint32_t)rx->buf[5] << 8;
            if (len > PIL_MAX_PAYLOAD) {
                inc(&rx->oversized);
                rx->phase = 0;
                return 0;
            }
            rx->need = len + PIL_OVERHEAD;
            rx->phase = 3;
        }
        return 0;
    default:
        rx->buf[rx->have++] = b;
        if (rx->have < rx->need) {
            return 0;
        }
        rx->phase = 0;
        {
            const uint32_t len = rx->need - PIL_OVERHEAD;
            const uint32_t crc = pil_crc32(0, rx->buf + 2, PIL_HEADER - 2 + len);
            if (crc != rd32(rx->buf + PIL_HEADER + len)) {
                inc(&rx->crc_errors);
                return 0;
            }
            rx->type = rx->buf[2];
            rx->seq = rx->buf[3];
            rx->len = (uint16_t)len;
            rx->payload = rx->buf + PIL_HEADER;
            if (rx->have_seq && rx->seq != rx->expect_seq) {
                const uint32_t gap = (uint8_t)(rx->seq - rx->expect_seq);
                rx->lost = rx->lost > UINT32_MAX - gap ? UINT32_MAX : rx->lost + gap;
            }
            rx->have_seq = 1;
            rx->expect_seq = (uint8_t)(rx->seq + 1u);
            inc(&rx->frames);
            return 1;
        }
    }
}

void pil_rx_idle(pil_rx_t *rx)
{
    if (rx->phase >= 2) {
        inc(&rx->truncated);
    }
    rx->phase = 0;
}

void pil_tx_init(pil_tx_t *tx)
{
    memset(tx, 0, sizeof *tx);
}

size_t pil_tx_frame(pil_tx_t *tx, uint8_t type, const uint8_t *payload, size_t len, uint8_t *out)
{
    if (len > PIL_MAX_PAYLOAD) {
        return 0;
    }
    out[0] = PIL_SYNC0;
    out[1] = PIL_SYNC1;
    out[2] = type;
    out[3] = tx->seq++;
    out[4] = (uint8_t)(len & 0xffu);
    out[5] = (uint8_t)(len >> 8);
    if (len > 0) {
        memcpy(out + PIL_HEADER, payload, len);
    }
    const uint32_t crc = pil_crc32(0, out + 2, PIL_HEADER - 2 + len);
    for (int i = 0; i < 4; i++) {
        out[PIL_HEADER + len + (size_t)i] = (uint8_t)(crc >> (8 * i));
    }
    inc(&tx->frames);
    return len + PIL_OVERHEAD;
}

void pil_wr_init(pil_wr_t *w, uint8_t *p, size_t n)
{
    w->p = p;
    w->n = n;
    w->at = 0;
    w->ok = 1;
}

void pil_rd_init(pil_rd_t *r, const uint8_t *p, size_t n)
{
    r->p = p;
    r->n = n;
    r->at = 0;
    r->ok = 1;
}

void pil_put_bytes(pil_wr_t *w, const void *src, size_t n)
{
    if (!w->ok || n > w->n - w->at) {
        w->ok = 0;
        return;
    }
    memcpy(w->p + w->at, src, n);
    w->at += n;
}

void pil_put_u8(pil_wr_t *w, uint8_t v)
{
    pil_put_bytes(w, &v, 1);
}

void pil_put_i32(pil_wr_t *w, int32_t v)
{
    uint8_t b[4];
    const uint32_t u = (uint32_t)v;
    for (int i = 0; i < 4; i++) {
        b[i] = (uint8_t)(u >> (8 * i));
    }
    pil_put_bytes(w, b, 4);
}

void pil_put_i64(pil_wr_t *w, int64_t v)
{
    uint8_t b[8];
    const uint64_t u = (uint64_t)v;
    for (int i = 0; i < 8; i++) {
        b[i] = (uint8_t)(u >> (8 * i));
    }
    pil_put_bytes(w, b, 8);
}

void pil_get_bytes(pil_rd_t *r, void *dst, size_t n)
{
    if (!r->ok || n > r->n - r->at) {
        r->ok = 0;
        memset(dst, 0, n);
        return;
    }
    memcpy(dst, r->p + r->at, n);
    r->at += n;
}

uint8_t pil_get_u8(pil_rd_t *r)
{
    uint8_t v;
    pil_get_bytes(r, &v, 1);
    return v;
}

int32_t pil_get_i32(pil_rd_t *r)
{
    uint8_t b[4];
    pil_get_bytes(r, b, 4);
    return (int32_t)rd32(b);
}

int64_t pil_get_i64(pil_rd_t *r)
{
    uint8_t b[8];
    pil_get_bytes(r, b, 8);
    return (int64_t)((uint64_t)rd32(b) | (uint64_t)rd32(b + 4) << 32);
}

void pil_put_var(pil_wr_t *w, int64_t v)
{
    /* zigzag: 0, -1, 1, -2 ... -> 0, 1, 2, 3 ...: small |v|, few bytes */
    uint64_t u = v < 0 ? (~(uint64_t)v << 1) | 1u : (uint64_t)v << 1;
    uint8_t b[10];
    size_t n = 0;
    while (u >= 0x80u) {
        b[n++] = (uint8_t)(u | 0x80u);
        u >>= 7;
    }
    b[n++] = (uint8_t)u;
    pil_put_bytes(w, b, n);
}

int64_t pil_get_var(pil_rd_t *r)
{
    uint64_t u = 0;
    for (unsigned shift = 0; shift < 70; shift += 7) {
        const uint8_t b = pil_get_u8(r);
        if (!r->ok) {
            return 0;
        }
        u |= (uint64_t)(b & 0x7fu) << shift;
        if ((b & 0x80u) == 0) {
            return (int64_t)(u >> 1) ^ -(int64_t)(u & 1u);
        }
    }
    r->ok = 0;                       /* more than 10 bytes: not a varint */
    return 0;
}
