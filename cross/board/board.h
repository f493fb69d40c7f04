/* SPDX-License-Identifier: MIT */
/*
 * board.h -- the two services a bare-metal test image needs from its board:
 * text output and an exit status.  The emulated boards (QEMU mps2-an385,
 * mps2-an386, microbit, riscv32 virt) implement both with semihosting
 * (semihost.c); board_host.c implements them with stdio for a native run.
 */
#ifndef MDPM_BOARD_H
#define MDPM_BOARD_H

/* Write a NUL-terminated string; no newline is added. */
void board_puts(const char *s);

/* End the program with `status` as the emulator's exit status. */
void board_exit(int status) __attribute__((noreturn));

/* Current stack pointer, for the stack high-water probe of the test image. */
static inline void *board_sp(void)
{
    void *sp;
#if defined(__arm__)
    __asm__ volatile("mov %0, sp" : "=r"(sp));
#elif defined(__riscv)
    __asm__ volatile("mv %0, sp" : "=r"(sp));
#else
    sp = __builtin_frame_address(0);
#endif
    return sp;
}

#endif
