/*
 * pil_link.h - the framed byte link between the Cortex-M3 board and the host bridge
 * (processor-in-the-loop, docs/m3_target.md). The same code runs on both ends.
 *
 * A frame on the wire (all multi-byte fields little-endian):
 *
 *   0x48 'H' | 0x43 'C' | type (1) | seq (1) | len (2) | payload (len) | crc (4)
 *
 * seq counts the sender's frames modulo 256 (a gap is counted as lost frames); len is at
 * most PIL_MAX_PAYLOAD (a larger one is counted as oversized and dropped); crc is CRC-32
 * (IEEE 802.3, reflected, as zlib's crc32) over type, seq, len and payload. The receiver
 * hunts for the two sync bytes after a bad frame: a corrupt frame is counted and dropped;
 * a truncated one (its sender stopped mid-frame) takes the start of the next frame as its
 * rest, fails its CRC and costs that frame too (counted by seq as lost); after that the
 * next good frame is found again. A frame cut off by a silent link (the rest never comes)
 * is dropped by pil_rx_idle().
 *
 * No floating point, no heap: the decoder's buffer is in its state struct.
 */
#ifndef HC_PIL_LINK_H
#define HC_PIL_LINK_H

#include <stddef.h>
#include <stdint.h>

#define PIL_SYNC0 0x48u
#define PIL_SYNC1 0x43u
#define PIL_MAX_PAYLOAD 1024
#define PIL_HEADER 6          /* sync 2, type, seq, len 2 */
#define PIL_OVERHEAD 10       /* header + crc */
#define PIL_MAX_FRAME (PIL_MAX_PAYLOAD + PIL_OVERHEAD)

/* Frame types. Host -> board: 0x01..0x3f; board -> host: 0x41..0x7f. */
typedef enum {
    PIL_CONFIG = 0x01,        /* a chunk of the serialised configuration (pil_wire.h) */
    PIL_CONFIG_END = 0x02,    /* the configuration is complete: total length, CRC-32 */
    PIL_STATE = 0x03,         /* one loop_input_t (a state, or a lockstep wait tick) */
    PIL_STOP = 0x04,          /* operator stop (verified by the host: signed OPERATOR_STOP) */
    PIL_REQ_STATUS = 0x05,    /* send a PIL_STATUS snapshot */
    PIL_REQ_FIELD = 0x06,     /* send the field (PIL_FIELD_HEAD, PIL_FIELD_CELLS ...) */
    PIL_HELLO = 0x41,         /* the board is up: protocol version, build figures */
    PIL_INIT = 0x42,          /* loop_init's result: 0 or the refusal and its detail */
    PIL_OUTPUT = 0x43,        /* one tick's output (pil_wire.h) */
    PIL_STATUS = 0x44,        /* the loop state the host's CONTROLLER_STATUS is made of */
    PIL_FIELD_HEAD = 0x45,    /* the field's header (grid, residual, learned cells ...) */
    PIL_FIELD_CELLS = 0x46,   /* a run of cells: first index, then type (1) + phi (4) each */
    PIL_FIELD_LEARNED = 0x47, /* a run of learned cell indices */
    PIL_FIELD_END = 0x48,     /* the field is complete */
    PIL_LOG = 0x49,           /* a line of text from the board (refusals, faults) */
    PIL_CONFIG_OK = 0x4A      /* the configuration arrived whole (length and CRC-32 right):
                               * loop_init starts; the host resends a configuration that got
                               * neither this nor PIL_INIT in time, or a PIL_INIT of
                               * PIL_INIT_RESEND (hal_pil.c) */
} pil_type_t;

#define PIL_PROTOCOL_VERSION 2
/* PIL_INIT's code when the configuration did not arrive intact (chunks missing, CRC-32
 * mismatch): the link lost it, not loop_init refused it; the host sends it again */
#define PIL_INIT_RESEND (-1)

typedef struct {
    /* decoder state */
    int      phase;           /* 0..3: hunting sync0, sync1, header, body */
    uint32_t have;            /* bytes of the current frame in buf */
    uint32_t need;            /* bytes the current frame has in all */
    uint8_t  buf[PIL_MAX_FRAME];
    int      have_seq;        /* a good frame was seen (expect_seq is valid) */
    uint8_t  expect_seq;
    /* the frame just completed (valid after pil_rx_byte returned 1, until the next byte) */
    uint8_t  type;
    uint8_t  seq;
    uint16_t len;
    const uint8_t *payload;
    /* counters (saturate at UINT32_MAX) */
    uint32_t frames;          /* good frames */
    uint32_t crc_errors;      /* frames whose CRC did not match (corrupt or truncated) */
    uint32_t oversized;       /* headers with len > PIL_MAX_PAYLOAD */
    uint32_t truncated;       /* partial frames dropped by pil_rx_idle */
    uint32_t lost;            /* frames missing by the sequence numbers */
    uint32_t junk_bytes;      /* bytes skipped while hunting for a frame */
} pil_rx_t;

typedef struct {
    uint8_t seq;              /* of the next frame */
    uint32_t frames;
} pil_tx_t;

uint32_t pil_crc32(uint32_t crc, const uint8_t *p, size_t n);

void pil_rx_init(pil_rx_t *rx);
/* Feeds one byte; 1 when it completed a good frame (rx->type, seq, len, payload). */
int pil_rx_byte(pil_rx_t *rx, uint8_t b);
/* The link has been silent: a partial frame is dropped (counted as truncated). */
void pil_rx_idle(pil_rx_t *rx);

void pil_tx_init(pil_tx_t *tx);
/* Writes one frame into out (room for len + PIL_OVERHEAD bytes); returns its length,
 * 0 if len > PIL_MAX_PAYLOAD. */
size_t pil_tx_frame(pil_tx_t *tx, uint8_t type, const uint8_t *payload, size_t len, uint8_t *out);

/* Little-endian put/get on a cursor with a bound: a write or read past the end sets
 * ok = 0 and does nothing (so a short payload decodes as an error, never out of bounds). */
typedef struct {
    uint8_t *p;
    size_t   n, at;
    int      ok;
} pil_wr_t;
typedef struct {
    const uint8_t *p;
    size_t   n, at;
    int      ok;
} pil_rd_t;

void pil_wr_init(pil_wr_t *w, uint8_t *p, size_t n);
void pil_rd_init(pil_rd_t *r, const uint8_t *p, size_t n);
void pil_put_u8(pil_wr_t *w, uint8_t v);
void pil_put_i32(pil_wr_t *w, int32_t v);
void pil_put_i64(pil_wr_t *w, int64_t v);
void pil_put_bytes(pil_wr_t *w, const void *src, size_t n);
uint8_t pil_get_u8(pil_rd_t *r);
int32_t pil_get_i32(pil_rd_t *r);
int64_t pil_get_i64(pil_rd_t *r);
void pil_get_bytes(pil_rd_t *r, void *dst, size_t n);
/* A signed integer as a zigzag LEB128 varint: 1 byte for |v| < 64, 3 for |v| < 2^20 (the
 * host -> board direction of QEMU's USART carries only a few kB/s: docs/m3_target.md). */
void pil_put_var(pil_wr_t *w, int64_t v);
int64_t pil_get_var(pil_rd_t *r);

#endif
