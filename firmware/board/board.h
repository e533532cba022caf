/*
 * board.h - the Cortex-M3 board: QEMU 7.2's netduino2 (STM32F205, 120 MHz, 128 KiB SRAM),
 * docs/m3_target.md. Not part of the host core (the Makefile's CORE_SRC and
 * tools/firmware-size leave firmware/board/ out); `make m3-image` builds it.
 *
 * The link is USART1 (0x40011000), which QEMU connects to the first -serial (serial_hd(0)),
 * polled, no interrupts: RX bytes are moved from the USART's one-byte data register into a
 * software ring (BOARD_RX_RING bytes) by every board_uart_read, board_uart_write and
 * board_idle call, so keep calling one of them while waiting. QEMU holds back the next byte
 * until the guest has read DR (nothing is lost, the host's writes just wait).
 * Time is SysTick at 1 kHz on the core clock (120 MHz, reload 119999): board_ms counts it.
 * No floating point, no heap, no formatted I/O.
 */
#ifndef HC_BOARD_H
#define HC_BOARD_H

#include <stdint.h>

#define BOARD_CORE_HZ 120000000u   /* netduino2 SYSCLK: the SysTick's processor clock */
#define BOARD_TICK_HZ 1000u        /* SysTick rate */
#define BOARD_RX_RING 1024         /* bytes of the software RX ring (power of two) */

/* Clocks (the RCC enable bit of USART1, ignored by QEMU), USART1 8N1 RX + TX, SysTick 1 kHz.
 * Bytes the host sent before this are dropped by QEMU (the USART drops while disabled). */
void board_init(void);

/* Non-blocking: copies up to max bytes received so far into buf; returns how many (0: none). */
int board_uart_read(uint8_t *buf, int max);

/* Blocking: sends n bytes (QEMU's USART transmits synchronously; TXE is always set). */
void board_uart_write(const uint8_t *buf, int n);

/* Milliseconds since board_init (SysTick interrupts; wraps after 49.7 days). */
uint32_t board_ms(void);

/* 1 once per elapsed SysTick period since the last call that returned 1, else 0. When more
 * than one period has elapsed since then, it returns 1 once and adds the periods skipped to
 * board_missed_ticks() (ticks are not caught up). */
int board_tick_due(void);
uint32_t board_missed_ticks(void);

/* Markers around a measured tick (the plugin tools/embedded/qemu-plugin/tickcount.c counts
 * the instructions from the first of pil_tick_begin up to the first of pil_tick_end).
 * Each is one `bx lr`, never inlined, cloned, merged or removed. */
void pil_tick_begin(void);
void pil_tick_end(void);

/* Waiting: polls the USART into the RX ring (a spin, no WFI: docs/m3_target.md). */
void board_idle(void);

#endif
