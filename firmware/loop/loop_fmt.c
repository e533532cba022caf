/*
 * loop_fmt.c - the tiny formatter into a fixed buffer (always NUL-terminated)
 * that writes the tick's stop details (loop_fmt.h).
 */
#include "loop/loop_fmt.h"

void fmt_begin(fmt_t *f, char *buf, size_t cap)
{
    f->buf = buf;
    f->cap = cap;
    f->len = 0;
    buf[0] = '\0';
}

void fmt_str(fmt_t *f, const char *s)
{
    while (*s != '\0' && f->len + 1 < f->cap) {
        f->buf[f->len++] = *s++;
    }
    f->buf[f->len] = '\0';
}

void fmt_u64(fmt_t *f, uint64_t v)
{
    char out[21];          /* the digits from the end, then written from the first one */
    int n = 20;
    out[n] = '\0';
    do {
        out[--n] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u);
    fmt_str(f, out + n);
}

void fmt_i64(fmt_t *f, int64_t v)
{
    if (v < 0) {
        fmt_str(f, "-");
        fmt_u64(f, (uint64_t)0 - (uint64_t)v);
    } else {
        fmt_u64(f, (uint64_t)v);
    }
}

/* "-" if neg, then ip, then "." and the three digits of fp (0..999); trim: trailing zeros
 * dropped, and the point too when fp is 0. (fmt_q16 and fmt_ms share it.) */
static void fmt_fixed3(fmt_t *f, int neg, int64_t ip, int fp, int trim)
{
    char d[5] = { '.', (char)('0' + fp / 100), (char)('0' + fp / 10 % 10), (char)('0' + fp % 10), '\0' };
    if (neg) {
        fmt_str(f, "-");
    }
    fmt_u64(f, (uint64_t)ip);
    if (trim) {
        int end = 3;
        while (end > 0 && d[end] == '0') {
            d[end--] = '\0';
        }
        if (end == 0) {
            d[0] = '\0';
        }
    }
    fmt_str(f, d);
}

/* q16 as a decimal with 3 digits after the point, rounded to nearest. */
void fmt_q16(fmt_t *f, q16_t x)
{
    int64_t a = x;
    const int neg = a < 0;
    if (neg) {
        a = -a;
    }
    int64_t ip = a >> Q16_FRAC_BITS;
    int fp = (int)(((a & 0xFFFF) * 1000 + 32768) >> Q16_FRAC_BITS);
    if (fp >= 1000) {
        ip += 1;
        fp -= 1000;
    }
    fmt_fixed3(f, neg, ip, fp, 0);
}

/* microseconds as milliseconds, "21 ms" or "20.5 ms" (trailing zeros dropped). */
void fmt_ms(fmt_t *f, int64_t us)
{
    const int neg = us < 0;
    if (neg) {
        us = -us;
    }
    fmt_fixed3(f, neg, us / 1000, (int)(us % 1000), 1);
    fmt_str(f, " ms");
}
