/*
 * hal_sign.c - signed control messages. Contract: hal_sign.h; the why: docs/signing.md.
 */
#include "hal/hal_sign.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define KEY_SUBPATH "harmonic-compliance/bus.key"

int hal_sign_init(char *err, size_t errlen)
{
    if (sodium_init() < 0) {
        snprintf(err, errlen, "libsodium cannot be initialised (sodium_init failed)");
        return -1;
    }
    return 0;
}

int hal_sign_key_path(const char *path_arg, char *out, size_t outlen, char *err, size_t errlen)
{
    const char *env = getenv(HAL_SIGN_ENV);
    const char *xdg = getenv("XDG_CONFIG_HOME");
    const char *home = getenv("HOME");
    int n;
    if (path_arg != NULL && path_arg[0] != '\0') {
        n = snprintf(out, outlen, "%s", path_arg);
    } else if (env != NULL && env[0] != '\0') {
        n = snprintf(out, outlen, "%s", env);
    } else if (xdg != NULL && xdg[0] == '/') {
        n = snprintf(out, outlen, "%s/" KEY_SUBPATH, xdg);
    } else if (home != NULL && home[0] == '/') {
        n = snprintf(out, outlen, "%s/.config/" KEY_SUBPATH, home);
    } else {
        snprintf(err, errlen, "no bus key path: give --bus-key PATH or set " HAL_SIGN_ENV
                 ", XDG_CONFIG_HOME or HOME");
        return -1;
    }
    if (n < 0 || (size_t)n >= outlen) {
        snprintf(err, errlen, "the bus key path is longer than %d characters",
                 (int)outlen - 1);
        return -1;
    }
    return 0;
}

void hal_sign_hmac_sha256(const uint8_t *key, size_t keylen, const uint8_t *msg, size_t n,
                          uint8_t out[32])
{
    crypto_auth_hmacsha256_state st;
    crypto_auth_hmacsha256_init(&st, key, keylen);
    crypto_auth_hmacsha256_update(&st, msg, n);
    crypto_auth_hmacsha256_final(&st, out);
    sodium_memzero(&st, sizeof st);
}

void hal_sign_key_set(hal_sign_key_t *k, const uint8_t key[HAL_SIGN_KEY_LEN])
{
    memcpy(k->key, key, HAL_SIGN_KEY_LEN);
    uint8_t h[crypto_hash_sha256_BYTES];
    crypto_hash_sha256(h, key, HAL_SIGN_KEY_LEN);
    k->id = h[0] != 0 ? h[0] : 1;
    crypto_auth_hmacsha256_init(&k->keyed, key, HAL_SIGN_KEY_LEN);
}

/* mkdir -p of path's parent directories, mode 0700. */
static int make_parents(const char *path, char *err, size_t errlen)
{
    char dir[HAL_SIGN_PATH_MAX];
    snprintf(dir, sizeof dir, "%s", path);
    for (char *p = dir + 1; *p != '\0'; p++) {
        if (*p != '/') {
            continue;
        }
        *p = '\0';
        if (mkdir(dir, 0700) != 0 && errno != EEXIST) {
            snprintf(err, errlen, "bus key %s: cannot create directory %s: %s", path, dir,
                     strerror(errno));
            return -1;
        }
        *p = '/';
    }
    return 0;
}

/* Generates the key file: a temporary file (O_EXCL, 0600) linked to path. 0 on success or
 * if another process created it first. */
static int create_key(const char *path, char *err, size_t errlen)
{
    if (make_parents(path, err, errlen) != 0) {
        return -1;
    }
    char tmp[HAL_SIGN_PATH_MAX + 32];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd < 0) {
        snprintf(err, errlen, "bus key %s: cannot create %s: %s", path, tmp, strerror(errno));
        return -1;
    }
    uint8_t key[HAL_SIGN_KEY_LEN];
    randombytes_buf(key, sizeof key);
    const ssize_t w = write(fd, key, sizeof key);
    sodium_memzero(key, sizeof key);
    const int ok = w == (ssize_t)sizeof key && fsync(fd) == 0;
    close(fd);
    if (!ok) {
        snprintf(err, errlen, "bus key %s: cannot write %s", path, tmp);
        unlink(tmp);
        return -1;
    }
    const int rc = link(tmp, path);
    const int e = errno;
    unlink(tmp);
    if (rc != 0 && e != EEXIST) {
        snprintf(err, errlen, "bus key %s: cannot create it: %s", path, strerror(e));
        return -1;
    }
    return 0;
}

int hal_sign_key_load(const char *path, int create, hal_sign_key_t *k, char *err, size_t errlen)
{
    memset(k, 0, sizeof *k);
    if (hal_sign_init(err, errlen) != 0) {
        return -1;
    }
    if (strlen(path) >= sizeof k->path) {
        snprintf(err, errlen, "the bus key path is longer than %d characters",
                 (int)sizeof k->path - 1);
        return -1;
    }
    struct stat sb;
    if (lstat(path, &sb) != 0) {
        if (errno != ENOENT || !create) {
            snprintf(err, errlen, "bus key %s: %s%s", path, strerror(errno),
                     errno == ENOENT ? " (tools/run generates one on first use)" : "");
            return -1;
        }
        if (create_key(path, err, errlen) != 0) {
            return -1;
        }
        k->created = 1;
    }
    int fd = open(path, O_RDONLY | O_NOFOLLOW);
    if (fd < 0) {
        snprintf(err, errlen, "bus key %s: cannot open it: %s", path, strerror(errno));
        return -1;
    }
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        snprintf(err, errlen, "bus key %s: not a regular file; expected a file of %d bytes, "
                 "mode 0600", path, HAL_SIGN_KEY_LEN);
        close(fd);
        return -1;
    }
    if ((sb.st_mode & 077) != 0) {
        snprintf(err, errlen, "bus key %s: mode %04o lets others read or change it; allowed "
                 "0600 or 0400 (chmod 600 %s)", path, (unsigned)(sb.st_mode & 07777), path);
        close(fd);
        return -1;
    }
    if (sb.st_size != HAL_SIGN_KEY_LEN) {
        snprintf(err, errlen, "bus key %s: %lld bytes; expected exactly %d (32 random bytes; "
                 "remove it and tools/run generates a new one)", path, (long long)sb.st_size,
                 HAL_SIGN_KEY_LEN);
        close(fd);
        return -1;
    }
    uint8_t key[HAL_SIGN_KEY_LEN];
    const ssize_t r = read(fd, key, sizeof key);
    const int e = errno;
    close(fd);
    if (r != (ssize_t)sizeof key) {
        snprintf(err, errlen, "bus key %s: cannot read %d bytes: %s", path, HAL_SIGN_KEY_LEN,
                 r < 0 ? strerror(e) : "short read");
        sodium_memzero(key, sizeof key);
        return -1;
    }
    hal_sign_key_set(k, key);
    sodium_memzero(key, sizeof key);
    snprintf(k->path, sizeof k->path, "%s", path);
    return 0;
}

void hal_sign_mac(const hal_sign_key_t *k, const char *channel, const uint8_t *covered, size_t n,
                  uint8_t mac[HAL_SIGN_MAC_LEN])
{
    static const uint8_t zero = 0;
    crypto_auth_hmacsha256_state st = k->keyed;   /* = init(key): the pads are hashed once */
    uint8_t full[crypto_auth_hmacsha256_BYTES];
    crypto_auth_hmacsha256_update(&st, (const uint8_t *)channel, strlen(channel));
    crypto_auth_hmacsha256_update(&st, &zero, 1);
    crypto_auth_hmacsha256_update(&st, covered, n);
    crypto_auth_hmacsha256_final(&st, full);
    memcpy(mac, full, HAL_SIGN_MAC_LEN);
    sodium_memzero(&st, sizeof st);
}

int64_t hal_sign_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return ((int64_t)ts.tv_sec - HAL_SIGN_EPOCH_S) * 100000 + (int64_t)ts.tv_nsec / 10000;
}

static void put_be64(uint8_t *p, int64_t v)
{
    const uint64_t u = (uint64_t)v;
    for (int i = 0; i < 8; i++) {
        p[i] = (uint8_t)(u >> (56 - 8 * i));
    }
}

static int64_t get_be64(const uint8_t *p)
{
    uint64_t u = 0;
    for (int i = 0; i < 8; i++) {
        u = (u << 8) | p[i];
    }
    return (int64_t)u;
}

void hal_sign_tx_init(hal_sign_tx_t *tx, const hal_sign_key_t *k)
{
    tx->key = k;
    tx->last = 0;
}

int hal_sign_seal(hal_sign_tx_t *tx, const char *channel, uint8_t *buf, size_t n)
{
    if (n < HAL_SIGN_FP_LEN + HAL_SIGN_TRAILER_LEN) {
        return -1;
    }
    int64_t c = hal_sign_now();
    if (c <= tx->last) {
        c = tx->last + 1;
    }
    tx->last = c;
    uint8_t *t = buf + n - HAL_SIGN_TRAILER_LEN;
    t[0] = tx->key->id;
    put_be64(t + 1, c);
    hal_sign_mac(tx->key, channel, buf, n - HAL_SIGN_MAC_LEN, buf + n - HAL_SIGN_MAC_LEN);
    return 0;
}

void hal_sign_rx_init(hal_sign_rx_t *rx, const hal_sign_key_t *k, const char *channel,
                      int64_t fingerprint)
{
    memset(rx, 0, sizeof *rx);
    rx->key = k;
    rx->channel = channel;
    rx->fingerprint = fingerprint;
    rx->last = -1;
    rx->start = hal_sign_now();
}

static hal_sign_reason_t verdict(hal_sign_rx_t *rx, const uint8_t *buf, size_t n, int64_t now)
{
    if (n < HAL_SIGN_FP_LEN + HAL_SIGN_TRAILER_LEN || get_be64(buf) != rx->fingerprint) {
        return HAL_SIGN_UNSIGNED;
    }
    const uint8_t *t = buf + n - HAL_SIGN_TRAILER_LEN;
    if (t[0] == 0) {
        return HAL_SIGN_UNSIGNED;
    }
    if (t[0] != rx->key->id) {
        return HAL_SIGN_KEY_ID;
    }
    uint8_t mac[HAL_SIGN_MAC_LEN];
    hal_sign_mac(rx->key, rx->channel, buf, n - HAL_SIGN_MAC_LEN, mac);
    if (crypto_verify_16(mac, buf + n - HAL_SIGN_MAC_LEN) != 0) {
        return HAL_SIGN_MAC;
    }
    const int64_t c = get_be64(t + 1);
    if (c < rx->start - HAL_SIGN_WINDOW || c > now + HAL_SIGN_WINDOW) {
        return HAL_SIGN_STALE;
    }
    if (c <= rx->last) {
        return HAL_SIGN_REPLAY;
    }
    rx->last = c;
    return HAL_SIGN_OK;
}

hal_sign_reason_t hal_sign_check_at(hal_sign_rx_t *rx, const uint8_t *buf, size_t n, int64_t now)
{
    const hal_sign_reason_t r = verdict(rx, buf, n, now);
    if (r == HAL_SIGN_OK) {
        rx->accepted++;
    } else {
        rx->rejected[r]++;
    }
    return r;
}

hal_sign_reason_t hal_sign_check(hal_sign_rx_t *rx, const uint8_t *buf, size_t n)
{
    return hal_sign_check_at(rx, buf, n, hal_sign_now());
}

const char *hal_sign_reason_name(hal_sign_reason_t r)
{
    static const char *const names[HAL_SIGN_NREASONS] = { "unsigned", "key_id", "mac", "replay",
                                                          "stale" };
    return (r >= 0 && r < HAL_SIGN_NREASONS) ? names[r] : "ok";
}

const char *hal_sign_reason_text(hal_sign_reason_t r)
{
    static const char *const text[HAL_SIGN_NREASONS] = {
        "unsigned: not this channel's signed type, or key id 0",
        "signed with another key (key id not this process's)",
        "bad MAC: forged, altered, or signed for another channel",
        "replayed: counter not above the last accepted on this channel",
        "stale: counter more than 60 s before this process started or after its clock"
    };
    return (r >= 0 && r < HAL_SIGN_NREASONS) ? text[r] : "accepted";
}

int64_t hal_sign_rejected_total(const hal_sign_rx_t *rx)
{
    int64_t s = 0;
    for (int i = 0; i < HAL_SIGN_NREASONS; i++) {
        s += rx->rejected[i];
    }
    return s;
}
