/*
 * board.c - the netduino2 board's drivers (QEMU 7.2, STM32F205): USART1 polled, SysTick at
 * 1 kHz, the tick markers. Register behaviour as QEMU's stm32f2xx_usart and armv7m_systick
 * model it (docs/m3_target.md).
 */
#include "board/board.h"

#define REG32(a) (*(volatile uint32_t *)(uintptr_t)(a))

/* RCC (QEMU has no model of it: the write is ignored there, a real F205 needs it) */
#define RCC_APB2ENR        REG32(0x40023844u)
#define RCC_APB2ENR_USART1 (1u << 4)

/* USART1: the first serial port of QEMU's netduino2 (serial_hd(0)) */
#define USART1_BASE 0x40011000u
#define USART_SR    REG32(USART1_BASE + 0x00u)
#define USART_DR    REG32(USART1_BASE + 0x04u)
#define USART_BRR   REG32(USART1_BASE + 0x08u)
#define USART_CR1   REG32(USART1_BASE + 0x0Cu)
#define USART_CR2   REG32(USART1_BASE + 0x10u)
#define USART_CR3   REG32(USART1_BASE + 0x14u)
#define SR_RXNE     (1u << 5)
#define SR_TXE      (1u << 7)
#define CR1_UE      (1u << 13)
#define CR1_TE      (1u << 3)
#define CR1_RE      (1u << 2)
/* 115200 Bd from the 60 MHz APB2 clock of a real F205 at 120 MHz (QEMU ignores BRR) */
#define USART_BRR_115200 ((32u << 4) | 9u)

/* SysTick (ARMv7-M system control space) */
#define SYST_CSR REG32(0xE000E010u)
#define SYST_RVR REG32(0xE000E014u)
#define SYST_CVR REG32(0xE000E018u)
#define CSR_ENABLE    (1u << 0)
#define CSR_TICKINT   (1u << 1)
#define CSR_CLKSOURCE (1u << 2)   /* 1: the processor clock (120 MHz), 0: HCLK/8 */

#if (BOARD_RX_RING & (BOARD_RX_RING - 1)) != 0
#error "BOARD_RX_RING must be a power of two"
#endif

static volatile uint32_t g_ms;
static uint32_t g_served;         /* board_ms of the last tick board_tick_due returned */
static uint32_t g_missed;
static uint8_t g_rx[BOARD_RX_RING];
static uint32_t g_rx_head, g_rx_tail;   /* free-running: head written by poll, tail by read */

void board_systick_isr(void);

void board_systick_isr(void)
{
    g_ms = g_ms + 1u;
}

static void rx_poll(void)
{
    while ((USART_SR & SR_RXNE) != 0u && g_rx_head - g_rx_tail < BOARD_RX_RING) {
        g_rx[g_rx_head & (BOARD_RX_RING - 1u)] = (uint8_t)USART_DR;
        g_rx_head++;
    }
}

void board_init(void)
{
    RCC_APB2ENR |= RCC_APB2ENR_USART1;
    USART_BRR = USART_BRR_115200;
    USART_CR2 = 0u;
    USART_CR3 = 0u;
    USART_CR1 = CR1_UE | CR1_TE | CR1_RE;
    g_ms = 0u;
    g_served = 0u;
    g_missed = 0u;
    g_rx_head = 0u;
    g_rx_tail = 0u;
    SYST_RVR = BOARD_CORE_HZ / BOARD_TICK_HZ - 1u;
    SYST_CVR = 0u;
    SYST_CSR = CSR_ENABLE | CSR_TICKINT | CSR_CLKSOURCE;
}

int board_uart_read(uint8_t *buf, int max)
{
    int n = 0;
    rx_poll();
    while (n < max && g_rx_tail != g_rx_head) {
        buf[n++] = g_rx[g_rx_tail & (BOARD_RX_RING - 1u)];
        g_rx_tail++;
    }
    rx_poll();
    return n;
}

void board_uart_write(const uint8_t *buf, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        while ((USART_SR & SR_TXE) == 0u) {
            rx_poll();
        }
        USART_DR = buf[i];
    }
    rx_poll();
}

uint32_t board_ms(void)
{
    return g_ms;
}

int board_tick_due(void)
{
    uint32_t now = g_ms;
    if (now == g_served) {
        return 0;
    }
    g_missed += now - g_served - 1u;
    g_served = now;
    return 1;
}

uint32_t board_missed_ticks(void)
{
    return g_missed;
}

/* noipa: not inlined, cloned, merged with each other (identical code) or analysed away;
 * used + externally_visible: kept through LTO and --gc-sections. */
__attribute__((noipa, used, externally_visible)) void pil_tick_begin(void)
{
    __asm__ volatile("" ::: "memory");
}

__attribute__((noipa, used, externally_visible)) void pil_tick_end(void)
{
    __asm__ volatile("" ::: "memory");
}

/* A spin, not WFI: the USART holds one byte, so a sleeping core would stall the link until the
 * next SysTick (docs/m3_target.md). */
void board_idle(void)
{
    rx_poll();
}
