/*
 * fuzz_map.c - the harmonic MAP parser of build/bin/harmonic (tools/cli/lib/map_parse.c) on
 * arbitrary bytes; an accepted map gives a grid of its size with the start free and in range.
 */
#include "fuzz_util.h"
#include "lib/map_parse.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t n)
{
    static harmonic_t h;
    mapinfo_t mi;
    char err[512];
    memset(err, 0x55, sizeof err);
    if (map_parse("fuzz.map", (const char *)data, n, 0, 0, &h, &mi, err, sizeof err) != 0) {
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL && err[0] != '\0');
        return 0;
    }
    FUZZ_CHECK(mi.rows >= 1 && mi.rows <= HARMONIC_MAX_DIM && mi.cols >= 1 && mi.cols <= HARMONIC_MAX_DIM);
    FUZZ_CHECK(h.rows == mi.rows && h.cols == mi.cols);
    FUZZ_CHECK((mi.sr < 0) == (mi.sc < 0));
    FUZZ_CHECK(mi.sr < mi.rows && mi.sc < mi.cols);
    FUZZ_CHECK(mi.ngoals >= 0 && mi.ngoals <= mi.rows * mi.cols);
    return 0;
}
