/*
 * map_parse.c - MAP text into a harmonic grid. Contract: map_parse.h.
 */
#include "map_parse.h"

#include <stdarg.h>
#include <stdio.h>

static int fail(char *err, size_t errlen, const char *fmt, ...)
{
    if (errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return -1;
}

int map_parse(const char *name, const char *text, size_t n, int more, uint8_t wrap, harmonic_t *h,
              mapinfo_t *mi, char *err, size_t errlen)
{
    static uint8_t cells[HARMONIC_MAX_CELLS];
    if (errlen > 0) {
        err[0] = '\0';
    }
    if (n > MAP_TEXT_MAX) {
        n = MAP_TEXT_MAX;
        more = 1;
    }
    /* trailing newlines (the final row may or may not end in one) */
    while (n > 0 && (text[n - 1] == '\n' || text[n - 1] == '\r')) {
        n--;
    }
    if (n == 0) {
        return fail(err, errlen, "%s:1:1: empty map", name);
    }
    int rows = 0, cols = -1, sr = -1, sc = -1, ngoals = 0;
    size_t p = 0;
    int line = 1;
    while (p <= n) {
        size_t e = p;
        while (e < n && text[e] != '\n') {
            e++;
        }
        size_t len = e - p;
        if (len > 0 && text[e - 1] == '\r') {
            len--;
        }
        if (len == 0) {
            return fail(err, errlen, "%s:%d:1: empty row (every row needs %d cells)", name, line,
                        cols > 0 ? cols : 1);
        }
        if (rows >= HARMONIC_MAX_DIM) {
            return fail(err, errlen, "%s:%d:1: more than %d rows (HARMONIC_MAX_DIM)", name, line,
                        HARMONIC_MAX_DIM);
        }
        if (len > (size_t)HARMONIC_MAX_DIM) {
            return fail(err, errlen, "%s:%d:%d: row longer than %d columns (HARMONIC_MAX_DIM)", name,
                        line, HARMONIC_MAX_DIM + 1, HARMONIC_MAX_DIM);
        }
        for (size_t q = 0; q < len; q++) {
            char ch = text[p + q];
            uint8_t t;
            switch (ch) {
            case '#': t = HARMONIC_OBSTACLE; break;
            case 'G': t = HARMONIC_GOAL; ngoals++; break;
            case '.': t = HARMONIC_FREE; break;
            case 'S':
                t = HARMONIC_FREE;
                if (sr >= 0) {
                    return fail(err, errlen, "%s:%d:%zu: second start 'S' (the first is at line %d, "
                                "column %d)", name, line, q + 1, sr + 1, sc + 1);
                }
                sr = rows;
                sc = (int)q;
                break;
            default:
                if ((unsigned char)ch >= 0x20 && (unsigned char)ch < 0x7f) {
                    return fail(err, errlen, "%s:%d:%zu: unexpected character '%c' (allowed: '#' "
                                "obstacle, 'G' goal, 'S' start, '.' free)", name, line, q + 1, ch);
                }
                return fail(err, errlen, "%s:%d:%zu: unexpected byte 0x%02x (allowed: '#' obstacle, "
                            "'G' goal, 'S' start, '.' free)", name, line, q + 1, (unsigned char)ch);
            }
            if (cols > 0 && (int)q >= cols) {
                return fail(err, errlen, "%s:%d:%zu: row has %zu columns, expected %d (as in line 1)",
                            name, line, q + 1, len, cols);
            }
            cells[rows * HARMONIC_MAX_DIM + (int)q] = t;
        }
        if (cols < 0) {
            cols = (int)len;
        } else if ((int)len != cols) {
            return fail(err, errlen, "%s:%d:%zu: row has %zu columns, expected %d (as in line 1)", name,
                        line, len + 1, len, cols);
        }
        rows++;
        line++;
        p = e + 1;
    }
    if (more) {
        return fail(err, errlen, "%s:%d:1: map larger than %d x %d", name, line, HARMONIC_MAX_DIM,
                    HARMONIC_MAX_DIM);
    }
    if (harmonic_init(h, rows, cols, wrap) != FIX_OK) {
        return fail(err, errlen, "%s: grid %d x %d not accepted", name, rows, cols);
    }
    for (int r = 0; r < rows; r++) {
        for (int c = 0; c < cols; c++) {
            harmonic_set_cell(h, r, c, (harmonic_cell_t)cells[r * HARMONIC_MAX_DIM + c]);
        }
    }
    if (sr >= 0) {
        harmonic_set_source(h, sr, sc);
    }
    mi->rows = rows;
    mi->cols = cols;
    mi->sr = sr;
    mi->sc = sc;
    mi->ngoals = ngoals;
    return 0;
}
