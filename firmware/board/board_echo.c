/*
 * board_echo.c - the board bring-up image (make m3-image, the default M3_MAIN): it sends the
 * banner "PIL-ECHO\n" once the USART is up, then serves, one after another:
 *   a byte 0x00..0x7f          echoed back
 *   0x80                       -> 0x80, board_ms (4 bytes, little-endian), board_missed_ticks (4)
 *   0x81 K (4 bytes LE, K >= 1) the known interval: with interrupts masked, pil_tick_begin,
 *                              a loop of K iterations of two instructions, pil_tick_end;
 *                              the plugin must count exactly 2 K + 2 (docs/m3_target.md)
 *                              -> 0x81, K (4)
 *   0x82 N (4)                 -> N bytes i & 0x7f (i = 0..N-1), then 0x82 (board -> host rate)
 *   0x83 N (4)                 swallows the next N bytes -> 0x83, their sum mod 2^32 (4)
 *   0x84 K (4)                 K ticks: board_tick_due, then pil_tick_begin/pil_tick_end around
 *                              an empty tick -> 0x84, board_ms (4), the ticks missed during
 *                              them (4)
 *   0x85 K (4)                 K SysTick periods, each one plugin interval from just after a
 *                              tick to just after the next (the instructions one period holds)
 *                              -> 0x85, board_ms (4), board_missed_ticks (4)
 *   any other byte >= 0x86     -> 0xff
 */
#include "board/board.h"

/* pil_known_interval(k): 2 k + 2 instructions from pil_tick_begin's first instruction
 * (its bx lr: 1) through the loop (subs + bne: 2 k) to the bl pil_tick_end (1). */
void pil_known_interval(uint32_t k);
__asm__(".pushsection .text.pil_known_interval,\"ax\",%progbits\n\t"
        ".syntax unified\n\t"
        ".thumb\n\t"
        ".global pil_known_interval\n\t"
        ".type pil_known_interval, %function\n\t"
        ".thumb_func\n"
        "pil_known_interval:\n\t"
        "push {r4, lr}\n\t"
        "mov r4, r0\n\t"
        "cpsid i\n\t"
        "bl pil_tick_begin\n"
        "1:\n\t"
        "subs r4, r4, #1\n\t"
        "bne 1b\n\t"
        "bl pil_tick_end\n\t"
        "cpsie i\n\t"
        "pop {r4, pc}\n\t"
        ".size pil_known_interval, . - pil_known_interval\n\t"
        ".popsection\n");

static uint8_t read_byte(void)
{
    uint8_t b;
    while (board_uart_read(&b, 1) == 0) {
        board_idle();
    }
    return b;
}

static void put_u32(uint8_t *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; i++) {
        p[i] = (uint8_t)(v >> (8 * i));
    }
}

static void reply_code_u32(uint8_t code, uint32_t a)
{
    uint8_t b[5];
    b[0] = code;
    put_u32(b + 1, a);
    board_uart_write(b, 5);
}

static void reply_time(uint8_t code)
{
    uint8_t b[9];
    b[0] = code;
    put_u32(b + 1, board_ms());
    put_u32(b + 5, board_missed_ticks());
    board_uart_write(b, 9);
}

int main(void)
{
    static const uint8_t banner[] = "PIL-ECHO\n";
    uint8_t buf[64];
    board_init();
    board_uart_write(banner, (int)sizeof banner - 1);
    for (;;) {
        int n = board_uart_read(buf, (int)sizeof buf);
        int i = 0;
        if (n == 0) {
            board_idle();
            continue;
        }
        while (i < n) {
            int j = i;
            while (j < n && buf[j] < 0x80u) {
                j++;
            }
            if (j > i) {
                board_uart_write(buf + i, j - i);   /* the echo, a run at a time */
                i = j;
                continue;
            }
            {
                uint8_t c = buf[i++];
                uint32_t v, k;
                /* a command's argument may already sit in buf: put the rest back in order */
                uint8_t arg[4];
                int a = 0;
                if (c >= 0x81u && c <= 0x85u) {
                    while (a < 4 && i < n) {
                        arg[a++] = buf[i++];
                    }
                    while (a < 4) {
                        arg[a++] = read_byte();
                    }
                    v = (uint32_t)arg[0] | (uint32_t)arg[1] << 8 | (uint32_t)arg[2] << 16 |
                        (uint32_t)arg[3] << 24;
                } else {
                    v = 0;
                }
                switch (c) {
                case 0x80u:
                    reply_time(0x80u);
                    break;
                case 0x81u:
                    if (v >= 1u) {
                        pil_known_interval(v);
                    }
                    reply_code_u32(0x81u, v);
                    break;
                case 0x82u: {
                    uint8_t out[64];
                    uint32_t sent = 0;
                    while (sent < v) {
                        int m = v - sent < sizeof out ? (int)(v - sent) : (int)sizeof out;
                        for (j = 0; j < m; j++) {
                            out[j] = (uint8_t)((sent + (uint32_t)j) & 0x7fu);
                        }
                        board_uart_write(out, m);
                        sent += (uint32_t)m;
                    }
                    out[0] = 0x82u;
                    board_uart_write(out, 1);
                    break;
                }
                case 0x83u: {
                    uint32_t sum = 0;
                    /* the bytes still in buf first, then the link */
                    for (k = 0; k < v && i < n; k++) {
                        sum += buf[i++];
                    }
                    for (; k < v; k++) {
                        sum += read_byte();
                    }
                    reply_code_u32(0x83u, sum);
                    break;
                }
                case 0x84u: {
                    uint32_t missed0;
                    (void)board_tick_due();   /* the ticks since the last call are not ours */
                    missed0 = board_missed_ticks();
                    for (k = 0; k < v;) {
                        if (board_tick_due()) {
                            pil_tick_begin();
                            pil_tick_end();
                            k++;
                        } else {
                            board_idle();
                        }
                    }
                    {
                        uint8_t b[9];
                        b[0] = 0x84u;
                        put_u32(b + 1, board_ms());
                        put_u32(b + 5, board_missed_ticks() - missed0);
                        board_uart_write(b, 9);
                    }
                    break;
                }
                case 0x85u:
                    (void)board_tick_due();
                    while (!board_tick_due()) {
                        board_idle();
                    }
                    for (k = 0; k < v; k++) {
                        pil_tick_begin();
                        while (!board_tick_due()) {
                            board_idle();
                        }
                        pil_tick_end();
                    }
                    reply_time(0x85u);
                    break;
                default: {
                    uint8_t e = 0xffu;
                    board_uart_write(&e, 1);
                    break;
                }
                }
            }
        }
    }
}
