/*
 * hal_sign.h - signed control messages on the bus (docs/signing.md): the key file, the
 * truncated HMAC-SHA256 (libsodium) and the receiver's rules. Host code: used by the
 * firmware's HAL and by the sim, never by the core.
 *
 * Wire: a signed type (hc.sim_control_t, hc.wrist_config_t, hc.operator_stop_t) ends in an
 * hc.signature_t, so every payload ends in the 25-byte trailer
 *     key_id (1 byte) | counter (int64, big-endian) | mac (16 bytes)
 * mac = HMAC-SHA256(key, channel || 0x00 || payload[0 .. n-16)) truncated to its first 16
 * bytes: it covers the channel name, the type's fingerprint, every field, key_id and counter.
 *
 * Receiver rules, in this order (the first that fails is the reason, HAL_SIGN_*):
 *   1. UNSIGNED: shorter than fingerprint + trailer, a fingerprint other than the channel's
 *      type (an unsigned or foreign message), or key_id 0.
 *   2. KEY_ID:   key_id is not this process's key's id.
 *   3. MAC:      the MAC does not match (crypto_verify_16: constant time).
 *   4. STALE:    counter older than HAL_SIGN_WINDOW before the receiver started, or newer
 *                than HAL_SIGN_WINDOW after its clock now (a log of an earlier run replayed
 *                into a fresh receiver, which has no remembered counter, is stale).
 *   5. REPLAY:   counter <= the last counter accepted on this channel.
 *   Only then is the counter remembered and the payload passed on (to the decoder, whose own
 *   checks, e.g. sim_wire.h, still apply).
 */
#ifndef HC_HAL_SIGN_H
#define HC_HAL_SIGN_H

#include <stddef.h>
#include <stdint.h>

#include <sodium.h>

#define HAL_SIGN_KEY_LEN     32          /* bytes of key material in the key file */
#define HAL_SIGN_MAC_LEN     16          /* bytes of the truncated HMAC-SHA256 */
#define HAL_SIGN_TRAILER_LEN 25          /* key_id 1 + counter 8 + mac 16 */
#define HAL_SIGN_FP_LEN      8           /* the lcm fingerprint that opens every payload */
#define HAL_SIGN_EPOCH_S     1420070400  /* s since the Unix epoch: 2015-01-01 00:00 UTC */
#define HAL_SIGN_WINDOW      6000000     /* counter units (10 us): 60 s */
#define HAL_SIGN_PATH_MAX    512         /* bytes of a key path, NUL included */
#define HAL_SIGN_ENV         "HC_BUS_KEY" /* environment: the key file, overriding the default */

typedef enum {
    HAL_SIGN_OK = -1,
    HAL_SIGN_UNSIGNED = 0,
    HAL_SIGN_KEY_ID = 1,
    HAL_SIGN_MAC = 2,
    HAL_SIGN_REPLAY = 3,
    HAL_SIGN_STALE = 4,
    HAL_SIGN_NREASONS = 5
} hal_sign_reason_t;

typedef struct {
    uint8_t key[HAL_SIGN_KEY_LEN];
    uint8_t id;                          /* 1..255: first byte of SHA-256(key), 1 if that is 0 */
    crypto_auth_hmacsha256_state keyed;  /* HMAC state after the key's pads (copied per MAC) */
    char path[HAL_SIGN_PATH_MAX];        /* where it was read from */
    int created;                         /* 1: hal_sign_key_load generated the file */
} hal_sign_key_t;

/* One receiving channel: its rules' state and counters. */
typedef struct {
    const hal_sign_key_t *key;
    const char *channel;                 /* not owned; the subscribed channel name */
    int64_t fingerprint;                 /* the channel's type (__hc_*_get_hash()) */
    int64_t last;                        /* counter units: last accepted, -1 none */
    int64_t start;                       /* counter units: receiver start (hal_sign_rx_init) */
    int64_t accepted;
    int64_t rejected[HAL_SIGN_NREASONS];
} hal_sign_rx_t;

/* One sending channel. */
typedef struct {
    const hal_sign_key_t *key;
    int64_t last;                        /* counter units: last sent */
} hal_sign_tx_t;

/* libsodium's sodium_init; 0, or -1 (message in err). Called by hal_sign_key_load. */
int hal_sign_init(char *err, size_t errlen);

/* The key file's path: path_arg if not NULL/empty, else $HC_BUS_KEY, else
 * $XDG_CONFIG_HOME/harmonic-compliance/bus.key, else $HOME/.config/harmonic-compliance/bus.key.
 * 0, or -1 (message in err) if none can be formed or it does not fit. */
int hal_sign_key_path(const char *path_arg, char *out, size_t outlen, char *err, size_t errlen);

/* Reads the key from path. A missing file is generated first when create is 1 (32 bytes of
 * randombytes_buf, mode 0600, parent directories 0700, written to a temporary name and
 * linked into place, so two processes starting at once end up with the same key). Refuses,
 * with -1 and one line in err naming the file and what is wrong: not a regular file, group or
 * other permission bits set (allowed: 0600 or 0400), a size other than 32 bytes, unreadable.
 * Returns 0 with *k filled. */
int hal_sign_key_load(const char *path, int create, hal_sign_key_t *k, char *err, size_t errlen);

/* Key from raw bytes (tests); computes the id. */
void hal_sign_key_set(hal_sign_key_t *k, const uint8_t key[HAL_SIGN_KEY_LEN]);

/* Full HMAC-SHA256 of msg under a key of any length (known-answer tests: RFC 4231). */
void hal_sign_hmac_sha256(const uint8_t *key, size_t keylen, const uint8_t *msg, size_t n,
                          uint8_t out[32]);

/* mac = first 16 bytes of HMAC-SHA256(k, channel || 0x00 || covered[0 .. n)). */
void hal_sign_mac(const hal_sign_key_t *k, const char *channel, const uint8_t *covered, size_t n,
                  uint8_t mac[HAL_SIGN_MAC_LEN]);

/* Now as a counter: 10 us units since HAL_SIGN_EPOCH_S, CLOCK_REALTIME. */
int64_t hal_sign_now(void);

void hal_sign_tx_init(hal_sign_tx_t *tx, const hal_sign_key_t *k);
/* Signs an encoded payload of n >= 33 bytes in place: writes key_id, the counter
 * (max(now, last + 1)) and the mac into its last 25 bytes. Returns 0, or -1 if n is too short
 * (nothing written). */
int hal_sign_seal(hal_sign_tx_t *tx, const char *channel, uint8_t *buf, size_t n);

void hal_sign_rx_init(hal_sign_rx_t *rx, const hal_sign_key_t *k, const char *channel,
                      int64_t fingerprint);
/* Applies the rules above with the clock at now (counter units); counts the outcome.
 * HAL_SIGN_OK when accepted (the counter is then remembered). */
hal_sign_reason_t hal_sign_check_at(hal_sign_rx_t *rx, const uint8_t *buf, size_t n, int64_t now);
/* The same at hal_sign_now(). */
hal_sign_reason_t hal_sign_check(hal_sign_rx_t *rx, const uint8_t *buf, size_t n);

/* "unsigned", "key_id", "mac", "replay", "stale" ("ok" for HAL_SIGN_OK). */
const char *hal_sign_reason_name(hal_sign_reason_t r);
/* What a rejection means, for the first-one line on stderr. */
const char *hal_sign_reason_text(hal_sign_reason_t r);
int64_t hal_sign_rejected_total(const hal_sign_rx_t *rx);

#endif
