/*
 * fuzz_util.h - helpers of the libFuzzer harnesses in tests/fuzz/ (make fuzz): a finding
 * is a sanitizer report or an abort() from FUZZ_CHECK; harnesses never print on success.
 */
#ifndef HC_FUZZ_UTIL_H
#define HC_FUZZ_UTIL_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sanitizer/allocator_interface.h>

/* Heap allocations so far (ASan's malloc hook): a fixed-size decoder must leave it unchanged. */
static volatile size_t fuzz_mallocs;
static void fuzz_malloc_hook(const volatile void *p, size_t size)
{
    (void)p;
    (void)size;
    fuzz_mallocs++;
}
static void fuzz_free_hook(const volatile void *p)
{
    (void)p;
}
/* Installs the hooks once (both are required); aborts if the sanitizer refuses them, so a
 * check on fuzz_mallocs is never vacuous. */
static inline void fuzz_count_mallocs(void)
{
    static int done;
    if (!done) {
        if (__sanitizer_install_malloc_and_free_hooks(fuzz_malloc_hook, fuzz_free_hook) == 0) {
            fprintf(stderr, "fuzz: cannot install the malloc hooks\n");
            abort();
        }
        done = 1;
    }
}

#define FUZZ_CHECK(cond)                                                              \
    do {                                                                              \
        if (!(cond)) {                                                                \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);  \
            abort();                                                                  \
        }                                                                             \
    } while (0)

/* An LCM payload that decoded into *msg consuming all n bytes re-encodes to the same bytes
 * (every field round-trips; doubles are copied as bit patterns). */
#define FUZZ_ROUNDTRIP(T, msg, data, n)                                               \
    do {                                                                              \
        uint8_t rt_[4096];                                                            \
        FUZZ_CHECK(hc_##T##_encoded_size(msg) == (int)(n));                           \
        FUZZ_CHECK((n) <= sizeof rt_);                                                \
        FUZZ_CHECK(hc_##T##_encode(rt_, 0, (int)sizeof rt_, msg) == (int)(n));        \
        FUZZ_CHECK(memcmp(rt_, data, n) == 0);                                        \
    } while (0)

/* Splits data at '\n' into argv[1..] (argv[0] = prog), at most max_args - 1 arguments;
 * storage is a NUL-terminated copy in buf (cap bytes, the input truncated to fit).
 * Returns argc. */
static inline int fuzz_argv(const uint8_t *data, size_t n, const char *prog, char *buf, size_t cap,
                            char **argv, int max_args)
{
    if (n > cap - 1)
        n = cap - 1;
    memcpy(buf, data, n);
    buf[n] = '\0';
    int argc = 0;
    argv[argc++] = (char *)prog;
    char *p = buf;
    while (argc < max_args - 1) {
        argv[argc++] = p;
        char *nl = memchr(p, '\n', (size_t)(buf + n - p));
        if (nl == NULL)
            break;
        *nl = '\0';
        p = nl + 1;
    }
    argv[argc] = NULL;
    return argc;
}

#endif
