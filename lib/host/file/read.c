/* SPDX-License-Identifier: MIT */
/*
 * read.c -- reading a whole file as bytes (through the text readers'
 * reader, base/scan.c).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "file/file_int.h"

int mdpm_read_file(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len)
{
    char *text;
    size_t n, cap;
    int rc = mdpm__read_text(ctx, path, path, &text, &n, &cap);
    if (rc)
        return rc;
    /* Shrink to the exact size so callers can free with (buf, len). */
    uint8_t *q = mdpm__alloc(ctx, n ? n : 1);
    if (!q) {
        mdpm__free(ctx, text, cap);
        mdpm__diag(ctx, path, 0, 0, "out of memory reading the file");
        return MDPM_ERR_NOMEM;
    }
    memcpy(q, text, n);
    mdpm__free(ctx, text, cap);
    *buf = q;
    *len = n;
    return MDPM_OK;
}
