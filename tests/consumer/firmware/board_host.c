/* SPDX-License-Identifier: MIT */
/* board_host.c -- board.h for a native run of app.c: stdio and exit(). */
#include <stdio.h>
#include <stdlib.h>

#include "board.h"

void board_print(const char *s) { fputs(s, stdout); }

void board_exit(int status)
{
    fflush(stdout);
    exit(status);
}
