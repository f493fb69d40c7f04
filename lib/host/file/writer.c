/* SPDX-License-Identifier: MIT */
/*
 * writer.c -- a pairs-store file written in pieces (mdpm_writer_*,
 * mdpm_part.h): the same layout, header and bytes as the encoder, streamed
 * through the atomic write's temporary.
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

/* ------------------------------------------------- a file written in pieces */

struct mdpm_writer {
    mdpm_ctx *ctx;
    const char *path;
    layout L;
    int precision, fd, ok;
    float ps;
    double pairs_max;
    char *tmp;             /* the temporary beside path; NULL: a spool */
    uint64_t left;         /* values of D still to come */
    uint32_t crc;
    uint8_t *names;        /* the name sections, written at commit */
    uint8_t buf[65536];
};

static void wr_bytes(mdpm_writer *w, const uint8_t *p, size_t len)
{
    w->crc = mdpm_crc32(w->crc, p, len);
    if (w->ok && write_all(w->fd, p, len))
        w->ok = 0;
}

static int wr_fail(mdpm_writer *w, const char *what)
{
    mdpm__diag(w->ctx, w->path, 0, 0, "%s failed: %s (nothing was written)", what, strerror(errno));
    return MDPM_ERR_IO;
}

int mdpm_writer_open(mdpm_ctx *ctx, const char *path, const mdpm_metric *mt, const mdpm_model *names,
                     int precision, double pairs_max, mdpm_writer **out)
{
    *out = NULL;
    layout L;
    int rc = layout_counts(ctx, mt, names, precision, MDPM_STORE_PAIRS, &L);
    /* the encoder's checks, in its order */
    if (rc || (rc = check_values(ctx, mt->d, (size_t)L.ns)) || (rc = check_values(ctx, &pairs_max, 1)) ||
        (rc = check_max(ctx, fmax(max_of(mt->d, (size_t)L.ns), pairs_max), precision)) ||
        (rc = layout_place(ctx, &L, NULL)))
        return rc;
    mdpm_writer *w = mdpm__alloc(ctx, sizeof *w);
    size_t hl = (size_t)L.offs[1], nl = (size_t)(L.total - L.offs[2]);
    uint8_t *head = mdpm__alloc(ctx, hl);
    if (w)
        w->names = mdpm__alloc(ctx, nl ? nl : 1);
    if (!w || !head || !w->names) {
        if (w)
            mdpm__free(ctx, w->names, nl ? nl : 1);
        mdpm__free(ctx, w, sizeof *w);
        mdpm__free(ctx, head, hl);
        mdpm__diag(ctx, "", 0, 0, "out of memory for the file's header");
        return MDPM_ERR_NOMEM;
    }
    w->ctx = ctx, w->path = path, w->L = L, w->precision = precision, w->ok = 1;
    w->pairs_max = pairs_max, w->left = L.np, w->crc = 0, w->tmp = NULL, w->fd = -1;
    memset(head, 0, hl);
    memset(w->names, 0, nl ? nl : 1);
    float ss = 1.0f;
    w->ps = 1.0f;
    if (precision != MDPM_PREC_F32) {
        ss = scale_for(max_of(mt->d, (size_t)L.ns), qmax_of(precision));
        w->ps = scale_for(pairs_max, qmax_of(precision));
    }
    put_head(head, mt, &L, precision, ss, w->ps);
    put_values(head + L.offs[0], mt->d, (size_t)L.ns, precision, ss);
    put_name_tables(w->names, &L, names);
    if (in_place(path)) {
        /* the CRC precedes D: spool to an unlinked file, copied at commit */
        const char *dir = getenv("TMPDIR");
        char tpl[4096];
        snprintf(tpl, sizeof tpl, "%s/mdpm-spool-XXXXXX", dir && *dir ? dir : "/tmp");
        w->fd = mkstemp(tpl);
        if (w->fd >= 0)
            unlink(tpl);
        else
            rc = wr_fail(w, "creating a spool file");
    } else {
        rc = tmp_beside(ctx, path, &w->tmp, &w->fd);
    }
    if (rc == MDPM_OK) {
        w->crc = mdpm_crc32(0, head, MDPM_OFF_CRC32);
        if (w->ok && write_all(w->fd, head, MDPM_OFF_CRC32 + 4))
            w->ok = 0;
        wr_bytes(w, head + MDPM_OFF_CRC32 + 4, hl - (MDPM_OFF_CRC32 + 4));
        if (!w->ok)
            rc = wr_fail(w, "write");
    }
    mdpm__free(ctx, head, hl);
    if (rc) {
        mdpm_writer_abort(w);
        return rc;
    }
    *out = w;
    return MDPM_OK;
}

int mdpm_writer_pairs(mdpm_writer *w, const double *v, size_t count)
{
    if (count > w->left) {
        mdpm__diag(w->ctx, w->path, 0, 0, "more pair values than the file holds");
        return MDPM_ERR_INVAL;
    }
    int rc = check_values(w->ctx, v, count);
    if (rc)
        return rc;
    size_t per = sizeof w->buf / w->L.w;
    for (size_t at = 0; at < count; at += per) {
        size_t k = count - at < per ? count - at : per;
        for (size_t i = 0; i < k; i++)
            if (v[at + i] > w->pairs_max) {
                mdpm__diag(w->ctx, w->path, 0, 0, "pair value %g above the stated maximum %g", v[at + i],
                           w->pairs_max);
                return MDPM_ERR_VALUE;
            }
        put_values(w->buf, v + at, k, w->precision, w->ps);
        wr_bytes(w, w->buf, k * w->L.w);
    }
    w->left -= count;
    return w->ok ? MDPM_OK : wr_fail(w, "write");
}

int mdpm_writer_commit(mdpm_writer *w)
{
    mdpm_ctx *ctx = w->ctx;
    int rc = MDPM_OK;
    if (w->left) {
        mdpm__diag(ctx, w->path, 0, 0, "%llu pair values missing", (unsigned long long)w->left);
        rc = MDPM_ERR_INVAL;
    }
    if (rc == MDPM_OK) {
        static const uint8_t zero[8];
        wr_bytes(w, zero, (size_t)(pad8(w->L.lens[1]) - w->L.lens[1]));
        wr_bytes(w, w->names, (size_t)(w->L.total - w->L.offs[2]));
        uint8_t crc[4];
        st32(crc, w->crc);
        if (w->ok && pwrite(w->fd, crc, 4, MDPM_OFF_CRC32) != 4)
            w->ok = 0;
        if (!w->ok)
            rc = wr_fail(w, "write");
    }
    if (rc == MDPM_OK && w->tmp) {
        rc = tmp_commit(ctx, w->path, w->tmp, w->fd, 1, "write");
        w->tmp = NULL, w->fd = -1;
    } else if (rc == MDPM_OK) { /* the spool, copied in place */
        int fd = strcmp(w->path, "-") == 0 ? 1 : open(w->path, O_WRONLY | O_TRUNC);
        off_t at = 0;
        ssize_t k = 0;
        if (fd < 0)
            rc = wr_fail(w, "open");
        while (rc == MDPM_OK && (k = pread(w->fd, w->buf, sizeof w->buf, at)) > 0) {
            if (write_all(fd, w->buf, (size_t)k))
                rc = wr_fail(w, "write");
            at += k;
        }
        if (rc == MDPM_OK && k < 0)
            rc = wr_fail(w, "reading the spool");
        if (fd > 1 && close(fd) != 0 && rc == MDPM_OK)
            rc = wr_fail(w, "close");
    }
    mdpm_writer_abort(w);
    return rc;
}

void mdpm_writer_abort(mdpm_writer *w)
{
    if (!w)
        return;
    mdpm_ctx *ctx = w->ctx;
    if (w->fd >= 0)
        close(w->fd);
    if (w->tmp) {
        unlink(w->tmp);
        mdpm__free(ctx, w->tmp, strlen(w->path) + 16);
    }
    mdpm__free(ctx, w->names, w->L.total - w->L.offs[2] ? (size_t)(w->L.total - w->L.offs[2]) : 1);
    mdpm__free(ctx, w, sizeof *w);
}
