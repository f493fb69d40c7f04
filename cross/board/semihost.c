/* SPDX-License-Identifier: MIT */
/*
 * semihost.c -- board_puts/board_exit over Arm and RISC-V semihosting, no libc.
 *
 * Arm: `bkpt 0xab` with r0 = operation, r1 = argument.  RISC-V: the
 * uncompressed sequence slli/ebreak/srai (rv32_start.S, sh_call) with a0/a1.
 * QEMU needs `-semihosting-config enable=on,target=native`; see qemu-run.sh.
 */
#include <stdint.h>

#include "board.h"

#define SYS_WRITE0 0x04u
#define SYS_EXIT_EXTENDED 0x20u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

#if defined(__arm__)
static int sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return (int)r0;
}
#elif defined(__riscv)
int sh_call(uint32_t op, const void *arg); /* rv32_start.S */
#else
#error "semihost.c: Arm or RISC-V only (use board_host.c on a host)"
#endif

void board_puts(const char *s) { sh_call(SYS_WRITE0, s); }

void board_exit(int status)
{
    /* SYS_EXIT_EXTENDED takes a block {reason, subcode} on 32-bit targets
     * too, so the status reaches QEMU's exit code (plain SYS_EXIT cannot). */
    uint32_t block[2];
    block[0] = ADP_STOPPED_APPLICATION_EXIT;
    block[1] = (uint32_t)status;
    sh_call(SYS_EXIT_EXTENDED, block);
    for (;;) {
    }
}
