/* SPDX-License-Identifier: MIT */
/*
 * ckpt_head.h -- the head of a compile checkpoint (formats/checkpoint.md)
 * and the file around it, shared by the fixed-point compiler's checkpoint.c
 * and the policy-iteration solver's pi_ckpt.c (not installed; ckpt_io.c).
 * The two write different bodies after the head; its solver field tells
 * them apart, and mdpm_checkpoint_probe() reads the head of either.
 */
#ifndef MDPM_CKPT_HEAD_H
#define MDPM_CKPT_HEAD_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "mdpm/mdpm.h"

/* The signature and layout revision.  Versions 1-3 were written with the
 * magic MDPMCKP1, whose 1 was never a version; from version 4 (version 3's
 * layout, unchanged) the magic carries no number.  A version-3 file still
 * resumes: same layout, same state, so the same bytes at the end. */
#define CKPT_MAGIC "MDPMCKPT"
#define CKPT_VERSION 5
#define CKPT_MAGIC_V3 "MDPMCKP1"

typedef struct ckpt_head {
    char magic[8];
    uint32_t version, solver;
    uint64_t model_hash, d0_hash;
    double gamma, cg, cr, tol;
    uint32_t n, na, ground, cell_bytes;
    uint64_t basis_cells;
    uint32_t iter, cum_len;
    double change;
    /* version 5: the part's state rows (a whole compile: 0, n); versions 3
     * and 4 end here, and are whole compiles */
    uint32_t x0, x1;
} ckpt_head;
#define CKPT_HEAD_V4 offsetof(ckpt_head, x0)

/* The head of a checkpoint of any version this code reads, from its first
 * len bytes: its size (0 if none), with the rows of a version 3/4 file
 * filled in as all n of them. */
static inline size_t ckpt_head_read(const uint8_t *buf, size_t len, ckpt_head *h)
{
    if (len < CKPT_HEAD_V4)
        return 0;
    memcpy(h, buf, CKPT_HEAD_V4);
    if (memcmp(h->magic, CKPT_MAGIC, 8) == 0 && h->version == CKPT_VERSION && len >= sizeof *h) {
        memcpy(h, buf, sizeof *h);
        return sizeof *h;
    }
    if ((memcmp(h->magic, CKPT_MAGIC, 8) == 0 && h->version == 4) ||
        (memcmp(h->magic, CKPT_MAGIC_V3, 8) == 0 && h->version == 3)) {
        h->x0 = 0, h->x1 = h->n;
        return CKPT_HEAD_V4;
    }
    return 0;
}

/* One field of a body, in file order.  p == NULL: zeros on write, skipped
 * on read. */
typedef struct ckpt_field {
    void *p;
    size_t bytes;
} ckpt_field;

/* The size of a checkpoint with this head and body: head, fields, CRC-32. */
size_t mdpm__ckpt_size(size_t head, const ckpt_field *f, unsigned nf);

/* Write head and fields with their CRC-32 to path, atomically. */
int mdpm__ckpt_write(mdpm_ctx *ctx, const char *path, const ckpt_head *h, const ckpt_field *f,
                     unsigned nf);

/* Read path whole and check what every checkpoint must be: long enough, a
 * head of a version this code reads (*hlen: its size), the CRC.  On success
 * the caller owns *buf (mdpm_buffer_free) and checks the head against its
 * own compile.  CKPT_MISSING when there is no such file; one that exists
 * but cannot be read (EACCES, EISDIR, ...) is an error like a corrupt one:
 * resuming must not silently start over. */
#define CKPT_MISSING 1
int mdpm__ckpt_read(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len, ckpt_head *h,
                    size_t *hlen);

/* h, as read, against want, the head this compile would write: 0, or
 * MDPM_ERR_INVAL with the diagnostic that says so. */
int mdpm__ckpt_same(mdpm_ctx *ctx, const char *path, const ckpt_head *h, const ckpt_head *want);

/* Copy a body starting at p into the fields. */
void mdpm__ckpt_fill(const uint8_t *p, const ckpt_field *f, unsigned nf);

#endif
