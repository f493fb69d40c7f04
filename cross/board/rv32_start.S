/* SPDX-License-Identifier: MIT */
/*
 * rv32_start.S -- entry, trap handler and semihosting call for the RV32 test
 * image on QEMU `-M virt -bios none` (machine mode; QEMU jumps to 0x80000000).
 */
    .section .text.start, "ax"
    .globl _start
_start:
    .option push
    .option norelax
    la      gp, __global_pointer$
    .option pop
    la      sp, __stack_top
    la      t0, trap_entry
    .option push
    .option arch, +zicsr        /* binutils >= 2.38 keeps CSRs in Zicsr */
    csrw    mtvec, t0
    .option pop
    la      t0, __bss_start
    la      t1, __bss_end
1:  bgeu    t0, t1, 2f
    sw      zero, 0(t0)
    addi    t0, t0, 4
    j       1b
2:  call    main
    call    board_exit          /* a0 = main's result */

    /* Any trap (illegal instruction, misaligned access, ...): report, exit 125. */
    .balign 4
trap_entry:
    la      sp, __stack_top
    la      a0, trap_msg
    call    board_puts
    li      a0, 125
    call    board_exit

    /* int sh_call(uint32_t op, const void *arg): the semihosting trap.  QEMU
     * recognises ebreak only between these two uncompressed instructions, so
     * keep the three in one aligned, norvc block. */
    .section .text.sh_call, "ax"
    .globl sh_call
    .balign 16
sh_call:
    .option push
    .option norvc
    slli    x0, x0, 0x1f
    ebreak
    srai    x0, x0, 7
    .option pop
    ret

    .section .rodata.trap_msg, "a"
trap_msg:
    .asciz "\n*** trap taken: aborting\n"
