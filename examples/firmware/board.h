/* SPDX-License-Identifier: MIT */
/*
 * board.h -- what the example needs from the board: print a string, stop.
 * board.c implements both for QEMU mps2-an386 with semihosting; on real
 * hardware print to a UART and put the core to sleep instead.
 */
#ifndef BOARD_H
#define BOARD_H

void board_print(const char *s);
void board_exit(int status) __attribute__((noreturn));

#endif
