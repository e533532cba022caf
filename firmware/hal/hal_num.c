/*
 * hal_num.c - whole-string number parsing (hal_num.h), shared by hal_args.c and the CLIs.
 */
#include "hal/hal_num.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Whole-string decimal double, finite (strtod's hexadecimal and inf/nan forms are refused). */
int hal_parse_double(const char *s, double *out)
{
    if (*s == '\0' || strpbrk(s, "xX") != NULL) {
        return 0;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    while (end != s && (*end == ' ' || *end == '\t')) {
        end++;
    }
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v)) {
        return 0;
    }
    *out = v;
    return 1;
}

/* Whole-string decimal integer. */
int hal_parse_int(const char *s, long lo, long hi, int32_t *out)
{
    if (*s == '\0') {
        return 0;
    }
    char *end = NULL;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || v < lo || v > hi) {
        return 0;
    }
    *out = (int32_t)v;
    return 1;
}

/* n comma-separated numbers, each in [lo, hi] */
int hal_parse_n(const char *s, int n, double lo, double hi, double *out)
{
    char buf[512];
    if (strlen(s) >= sizeof buf) {
        return 0;
    }
    strcpy(buf, s);
    int k = 0;
    char *save = NULL;
    for (char *t = strtok_r(buf, ",", &save); t != NULL; t = strtok_r(NULL, ",", &save)) {
        double v;
        if (k == n || !hal_parse_double(t, &v) || v < lo || v > hi) {
            return 0;
        }
        out[k++] = v;
    }
    int commas = 0;
    for (const char *c = s; *c; c++) {
        commas += *c == ',';
    }
    return k == n && commas == n - 1;
}
