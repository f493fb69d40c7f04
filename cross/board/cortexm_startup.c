/* SPDX-License-Identifier: MIT */
/*
 * cortexm_startup.c -- vector table and reset for the Cortex-M test images
 * (ARMv6-M and ARMv7-M; QEMU mps2-an385, mps2-an386, microbit), no libc.
 *
 * Reset: enable the FPU when the image is built for one (CPACR CP10/CP11 full
 * access; without it the first float instruction faults), copy .data from
 * flash, clear .bss, run main() and exit with its result over semihosting.
 * Any exception other than reset prints a line and exits with status 125, so
 * a fault shows as a failure at once instead of a hang until the timeout.
 */
#include <stdint.h>

#include "board.h"

extern uint32_t __data_load[], __data_start[], __data_end[], __bss_start[], __bss_end[];
extern uint32_t __stack_top[];
int main(void);

void Reset_Handler(void);
void reset_c(void) __attribute__((noreturn, used));

static void fault_handler(void)
{
    board_puts("\n*** exception taken (fault): aborting\n");
    board_exit(125);
}

typedef void (*vector)(void);

__attribute__((section(".vectors"), used)) static const vector vectors[16] = {
    (vector)(uintptr_t)__stack_top, /* initial SP */
    Reset_Handler,
    fault_handler, /* NMI */
    fault_handler, /* HardFault */
    fault_handler, /* MemManage */
    fault_handler, /* BusFault */
    fault_handler, /* UsageFault */
    0, 0, 0, 0,
    fault_handler, /* SVCall */
    fault_handler, /* DebugMonitor */
    0,
    fault_handler, /* PendSV */
    fault_handler, /* SysTick */
};

__attribute__((naked)) void Reset_Handler(void)
{
#if defined(__ARM_FP)
    /* Before any C code: CPACR |= CP10, CP11 full access. */
    __asm__ volatile("ldr r0, =0xE000ED88\n\t"
                     "ldr r1, [r0]\n\t"
                     "orr r1, r1, #(0xF << 20)\n\t"
                     "str r1, [r0]\n\t"
                     "dsb\n\t"
                     "isb\n\t"
                     "b reset_c\n\t"
                     ".ltorg");
#else
    __asm__ volatile("b reset_c");
#endif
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
