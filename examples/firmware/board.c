/* SPDX-License-Identifier: MIT */
/*
 * board.c -- startup and I/O for a Cortex-M4F on QEMU mps2-an386.
 *
 * Replace this file with your vendor's startup code and a UART driver.  What
 * it does and what any replacement must do too:
 *   - vector table: initial stack pointer and reset handler;
 *   - enable the FPU (CPACR CP10/CP11) before any float instruction runs,
 *     or the first one faults;
 *   - copy .data from flash, clear .bss, call main().
 * Output and exit go through semihosting (bkpt 0xab), which QEMU prints on
 * its stdout; on a board without a debugger attached bkpt would hang.
 */
#include <stdint.h>

#include "board.h"

extern uint32_t __data_load[], __data_start[], __data_end[], __bss_start[], __bss_end[];
extern uint32_t __stack_top[];
int main(void);

void Reset_Handler(void);
void reset_c(void) __attribute__((noreturn, used));

static int semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return (int)r0;
}

void board_print(const char *s) { semihost(0x04u /* SYS_WRITE0 */, s); }

void board_exit(int status)
{
    uint32_t block[2];
    block[0] = 0x20026u; /* ADP_Stopped_ApplicationExit */
    block[1] = (uint32_t)status;
    semihost(0x20u /* SYS_EXIT_EXTENDED */, block);
    for (;;) {
    }
}

static void fault(void)
{
    board_print("fault\n");
    board_exit(125);
}

typedef void (*vector)(void);

__attribute__((section(".vectors"), used)) static const vector vectors[16] = {
    (vector)(uintptr_t)__stack_top, Reset_Handler, fault, fault, fault, fault, fault, 0, 0, 0, 0,
    fault, fault, 0, fault, fault,
};

__attribute__((naked)) void Reset_Handler(void)
{
    __asm__ volatile("ldr r0, =0xE000ED88\n\t" /* CPACR */
                     "ldr r1, [r0]\n\t"
                     "orr r1, r1, #(0xF << 20)\n\t" /* CP10, CP11: full access */
                     "str r1, [r0]\n\t"
                     "dsb\n\t"
                     "isb\n\t"
                     "b reset_c\n\t"
                     ".ltorg");
}

void reset_c(void)
{
    /* volatile: otherwise GCC may turn these loops into memcpy/memset calls,
     * which a libc-free image does not have */
    const volatile uint32_t *src = __data_load;
    volatile uint32_t *dst = __data_start;
    while (dst < __data_end)
        *dst++ = *src++;
    for (dst = __bss_start; dst < __bss_end;)
        *dst++ = 0;
    board_exit(main());
}
