/*
 * map_parse.h - the text of a harmonic MAP file into a harmonic_t (tools/cli/harmonic.c
 * reads the file; this parses its bytes, so tests/fuzz/fuzz_map.c fuzzes exactly what
 * `harmonic solve` runs). Host-side, not part of the firmware core.
 *
 * MAP: one text row per grid row, '#' obstacle, 'G' goal, 'S' start (free, at most one),
 * '.' free; rows of equal length, 1..HARMONIC_MAX_DIM rows and columns; LF or CRLF line
 * ends, trailing line ends ignored. Anything else is an error naming the line and column.
 */
#ifndef HC_MAP_PARSE_H
#define HC_MAP_PARSE_H

#include <stddef.h>
#include <stdint.h>

#include "harmonic/harmonic.h"

/* Largest map text accepted: HARMONIC_MAX_DIM rows of HARMONIC_MAX_DIM cells with CRLF, and
 * slack for trailing line ends. */
#define MAP_TEXT_MAX ((size_t)HARMONIC_MAX_CELLS + 4u * HARMONIC_MAX_DIM + 63u)

typedef struct {
    int rows, cols;           /* grid size */
    int sr, sc;               /* start cell (row, column), -1 if none */
    int ngoals;               /* goal cells */
} mapinfo_t;

/* Parses text[0..n) (need not be NUL-terminated; any bytes) into *h through harmonic_init
 * (wrap as there), harmonic_set_cell and harmonic_set_source. more = 1 says the input went on
 * beyond text[n) (a file longer than MAP_TEXT_MAX); n > MAP_TEXT_MAX is treated the same.
 * Returns 0 and fills *mi, or -1 with one line "NAME:LINE:COL: ..." in err (always
 * NUL-terminated when errlen > 0); on failure *h may be partly written. Not reentrant (a
 * static scratch grid). */
int map_parse(const char *name, const char *text, size_t n, int more, uint8_t wrap, harmonic_t *h,
              mapinfo_t *mi, char *err, size_t errlen);

#endif
