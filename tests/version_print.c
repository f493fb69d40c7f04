/* SPDX-License-Identifier: MIT */
/* version_print.c -- prints the library's version macros as the installed
 * headers define them, for tests/version_test.sh: "MAJOR.MINOR.PATCH STRING". */
#include <stdio.h>

#include "mdpm/mdpm.h"

int main(void)
{
    printf("%d.%d.%d %s\n", MDPM_VERSION_MAJOR, MDPM_VERSION_MINOR, MDPM_VERSION_PATCH,
           MDPM_VERSION_STRING);
    return 0;
}
