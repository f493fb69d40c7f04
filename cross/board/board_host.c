/* SPDX-License-Identifier: MIT */
/* board_host.c -- board_puts/board_exit on a hosted system, so the test image
 * can also run natively (scripts/cross-test.sh's host-float target). */
#include <stdio.h>
#include <stdlib.h>

#include "board.h"

void board_puts(const char *s) { fputs(s, stdout); }

void board_exit(int status)
{
    fflush(stdout);
    exit(status);
}
