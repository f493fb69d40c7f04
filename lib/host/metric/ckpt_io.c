/* SPDX-License-Identifier: MIT */
/*
 * ckpt_io.c -- a checkpoint file around its body (ckpt_head.h): the head,
 * the fields in order, the CRC-32, written atomically; the checks every
 * reader makes before it looks at its own body.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <errno.h>
#include <sys/stat.h>

#include "metric/ckpt_head.h"
#include "base/internal.h"

size_t mdpm__ckpt_size(size_t head, const ckpt_field *f, unsigned nf)
{
    size_t z = head + 4;
    for (unsigned k = 0; k < nf; k++)
        z += f[k].bytes;
    return z;
}

int mdpm__ckpt_write(mdpm_ctx *ctx, const char *path, const ckpt_head *h, const ckpt_field *f,
                     unsigned nf)
{
    size_t z = mdpm__ckpt_size(sizeof *h, f, nf);
    uint8_t *buf = mdpm__alloc(ctx, z), *p = buf;
    if (!buf) {
        mdpm__diag(ctx, path, 0, 0, "out of memory writing a checkpoint (%.3g MiB)", z / 1048576.0);
        return MDPM_ERR_NOMEM;
    }
    memcpy(p, h, sizeof *h);
    p += sizeof *h;
    for (unsigned k = 0; k < nf; p += f[k].bytes, k++)
        if (f[k].p)
            memcpy(p, f[k].p, f[k].bytes);
        else
            memset(p, 0, f[k].bytes);
    uint32_t crc = mdpm_crc32(0, buf, (size_t)(p - buf));
    memcpy(p, &crc, 4);
    int rc = mdpm_write_atomic(ctx, path, buf, z);
    mdpm__free(ctx, buf, z);
    return rc;
}

int mdpm__ckpt_read(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len, ckpt_head *h,
                    size_t *hlen)
{
    struct stat st;
    if (stat(path, &st) != 0 && errno == ENOENT)
        return CKPT_MISSING;
    int rc = mdpm_read_file(ctx, path, buf, len);
    if (rc)
        return rc;
    uint32_t crc;
    if (*len < sizeof *h + 4) {
        mdpm__diag(ctx, path, 0, 0, "not an mdpm checkpoint (too short)");
    } else if (!(*hlen = ckpt_head_read(*buf, *len, h))) {
        mdpm__diag(ctx, path, 0, 0, "not an mdpm checkpoint of this version");
    } else if (memcpy(&crc, *buf + *len - 4, 4), crc != mdpm_crc32(0, *buf, *len - 4)) {
        mdpm__diag(ctx, path, 0, 0, "checkpoint is corrupted (checksum mismatch)");
    } else {
        return MDPM_OK;
    }
    mdpm_buffer_free(ctx, *buf, *len);
    *buf = NULL;
    return MDPM_ERR_PARSE;
}

int mdpm__ckpt_same(mdpm_ctx *ctx, const char *path, const ckpt_head *h, const ckpt_head *want)
{
    if (memcmp(h, want, sizeof *h) == 0)
        return MDPM_OK;
    ckpt_head cells = *h;
    cells.cell_bytes = want->cell_bytes;
    if (memcmp(&cells, want, sizeof *h) == 0) { /* stored bases of another encoding */
        mdpm__diag(ctx, path, 0, 0,
                   "checkpoint stores bases in %u-byte cells and this mdpm in %u-byte ones (it was made by an "
                   "earlier mdpm): it cannot be resumed; remove it to start over",
                   h->cell_bytes, want->cell_bytes);
        return MDPM_ERR_INVAL;
    }
    mdpm__diag(ctx, path, 0, 0,
               "checkpoint was made for another model or other parameters; "
               "resume needs the same model, flags and solver");
    return MDPM_ERR_INVAL;
}

void mdpm__ckpt_fill(const uint8_t *p, const ckpt_field *f, unsigned nf)
{
    for (unsigned k = 0; k < nf; p += f[k].bytes, k++)
        if (f[k].p)
            memcpy(f[k].p, p, f[k].bytes);
}
