/* SPDX-License-Identifier: MIT */
/* m4f.ld - example memory map for a generic Cortex-M4F part: 256 KiB flash at
 * 0x08000000, 64 KiB SRAM at 0x20000000 (the STM32F4 family's layout, for example).
 * Board-specific: change ORIGIN/LENGTH to the part on your rig. */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 256K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 64K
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
