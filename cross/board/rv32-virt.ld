/* SPDX-License-Identifier: MIT */
/* rv32-virt.ld -- QEMU riscv32 `-M virt -bios none`: the image is loaded into
 * DRAM at 0x80000000 and entered there; everything lives in the first 1 MB. */
MEMORY
{
    RAM (rwx) : ORIGIN = 0x80000000, LENGTH = 1M
}
ENTRY(_start)

SECTIONS
{
    .text :
    {
        KEEP(*(.text.start))
        *(.text .text.*)
    } > RAM

    .rodata : { *(.rodata .rodata.* .srodata .srodata.*) . = ALIGN(8); } > RAM

    .data :
    {
        *(.data .data.*)
        __global_pointer$ = . + 0x800;
        *(.sdata .sdata.*)
        . = ALIGN(8);
    } > RAM

    .bss (NOLOAD) :
    {
        __bss_start = .;
        *(.sbss .sbss.* .bss .bss.* COMMON)
        . = ALIGN(8);
        __bss_end = .;
    } > RAM

    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
    ASSERT(__bss_end + 4096 <= __stack_top, "less than 4 KB left for the stack")
}
