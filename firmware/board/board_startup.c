/*
 * board_startup.c - reset and the vector table of the netduino2 board image (Cortex-M3).
 * Reset copies .data from flash, clears .bss (tools/embedded/m3.ld's symbols) and runs main().
 * QEMU's netduino2 maps flash at 0x08000000 and aliases it at 0, where the core reads the
 * initial stack pointer and the reset vector (VTOR = 0).
 */
#include <stdint.h>

#include "board/board.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;

int main(void);
void reset_handler(void);
void default_handler(void);
void board_systick_isr(void);   /* board.c */

void reset_handler(void)
{
    uint32_t *src = &_sidata;
    uint32_t *dst;
    for (dst = &_sdata; dst < &_edata; dst++) {
        *dst = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; dst++) {
        *dst = 0;
    }
    (void)main();
    for (;;) {
    }
}

/* An unexpected exception (a fault, an interrupt nobody enabled) stops here. */
void default_handler(void)
{
    for (;;) {
    }
}

typedef void (*vector_t)(void);
__attribute__((section(".isr_vector"), used))
static const vector_t vectors[16] = {
    (vector_t)(uintptr_t)&_estack,
    reset_handler,
    default_handler,   /* NMI */
    default_handler,   /* HardFault */
    default_handler,   /* MemManage */
    default_handler,   /* BusFault */
    default_handler,   /* UsageFault */
    0, 0, 0, 0,
    default_handler,   /* SVCall */
    default_handler,   /* DebugMon */
    0,
    default_handler,   /* PendSV */
    board_systick_isr, /* SysTick */
};
