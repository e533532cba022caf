/*
 * board_startup.c - reset and the vector table of the netduino2 board image (Cortex-M3).
 * Reset copies .data from flash, clears .bss (tools/embedded/m3.ld's ld_* symbols) and runs main().
 * QEMU's netduino2 maps flash at 0x08000000 and aliases it at 0, where the core reads the
 * initial stack pointer and the reset vector (VTOR = 0).
 */
#include <stdint.h>

#include "board/board.h"

/* tools/embedded/m3.ld: .data's load address in flash, .data and .bss in RAM, the stack top */
extern uint32_t ld_data_load[], ld_data_start[], ld_data_end[], ld_bss_start[], ld_bss_end[],
    ld_stack_top[];

int main(void);
void reset_handler(void);
void default_handler(void);
void board_systick_isr(void);   /* board.c */

void reset_handler(void)
{
    uintptr_t n_data = ((uintptr_t)ld_data_end - (uintptr_t)ld_data_start) / 4u;
    uintptr_t n_bss = ((uintptr_t)ld_bss_end - (uintptr_t)ld_bss_start) / 4u;
    uintptr_t i;
    for (i = 0; i < n_data; i++) {
        ld_data_start[i] = ld_data_load[i];
    }
    for (i = 0; i < n_bss; i++) {
        ld_bss_start[i] = 0;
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
    (vector_t)(uintptr_t)ld_stack_top,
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
