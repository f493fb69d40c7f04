/* SPDX-License-Identifier: MIT */
/* consumer.c -- links only the runtime: open an in-memory file, check it is
 * refused when empty, and print the library's sizes of mdpm_real. */
#include <stdio.h>

#include "mdpm/mdpm_rt.h"

int main(void)
{
    static const unsigned char nothing[4] = {0};
    mdpm_rt_metric m;
    int rc = mdpm_rt_open(&m, nothing, sizeof nothing);
    printf("mdpm_rt_open(4 bytes) = %d (%s); sizeof(mdpm_real) = %u\n", rc, mdpm_strerror(rc),
           (unsigned)sizeof(mdpm_real));
    return rc == MDPM_ERR_TRUNCATED ? 0 : 1;
}
