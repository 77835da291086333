/* SPDX-License-Identifier: MIT */
/* stm32f405.ld - memory map of the STM32F405: 1 MiB flash at
 * 0x08000000, 128 KiB SRAM (SRAM1 + SRAM2) at 0x20000000; the 64 KiB CCM at 0x10000000 is not used. */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

_estack = ORIGIN(RAM) + LENGTH(RAM);   /* full-descending main stack from the top of RAM */
_min_stack = 4K;                       /* the link fails if .data + .bss leave less than this */

SECTIONS
{
    .isr_vector : ALIGN(4)
    {
        KEEP(*(.isr_vector))
    } > FLASH

    .text : ALIGN(4)
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        KEEP(*(.init)) KEEP(*(.fini))
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    _sidata = LOADADDR(.data);
    .data : ALIGN(4)
    {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH

    /* not cleared at reset: the fault record a fault handler leaves for the next boot */
    .noinit (NOLOAD) : ALIGN(4)
    {
        *(.noinit .noinit.*)
        . = ALIGN(4);
    } > RAM

    .bss (NOLOAD) : ALIGN(4)
    {
        _sbss = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM

    end = _ebss;   /* for newlib's _sbrk; the rig itself never allocates */
    ASSERT(_ebss + _min_stack <= _estack, "RAM overflow: .data + .bss leave too little stack")
}
