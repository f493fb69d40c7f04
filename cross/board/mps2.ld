/* SPDX-License-Identifier: MIT */
/* mps2.ld -- QEMU mps2-an385 (Cortex-M3) and mps2-an386 (Cortex-M4F):
 * code in the 4 MB SSRAM at 0 (used as flash), data in the SRAM at 0x20000000. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 256K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 64K
}
INCLUDE cortexm.ld
