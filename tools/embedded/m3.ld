/* m3.ld - minimal Cortex-M3 memory map for the firmware-size proof:
 * 512 KiB flash, 128 KiB RAM, a reserved stack at the top of RAM. */
ENTRY(reset_handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

_stack_size = DEFINED(_stack_size) ? _stack_size : 8K;
_estack = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text : {
        *(.text .text.*)
        *(.rodata .rodata.*)
        *(.glue_7 .glue_7t)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH
    _sidata = LOADADDR(.data);
    .data : {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    .bss (NOLOAD) : {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
    /* the stack reserve is a real section, so an overflow is a RAM overflow */
    .stack (NOLOAD) : {
        . = ALIGN(8);
        _sstack = .;
        . = . + _stack_size;
    } > RAM
    /* the same addresses under names outside C's reserved identifiers (firmware/board/) */
    ld_data_load = _sidata;
    ld_data_start = _sdata;
    ld_data_end = _edata;
    ld_bss_start = _sbss;
    ld_bss_end = _ebss;
    ld_stack_top = _estack;
    ASSERT(_sstack + _stack_size <= _estack,
           "firmware-size: static storage (.data + .bss) plus the stack reserve exceeds the 128 KiB RAM")
}
