/* SPDX-License-Identifier: MIT */
/*
 * checkpoint.c -- saving and restoring the compiler's state: ckpt_*.
 *
 * A checkpoint is the whole state after an iteration: d, the cumulative
 * changes and, on the fast path, every LP's basis and last value -- the
 * warm starts and bounds change which (equally optimal) basis an LP ends in
 * and so the last bits of its value, so anything less would not resume to a
 * bit-identical file.  Layout (little-endian host order is assumed; the file
 * is for the same machine): formats/checkpoint.md.
 */
#include "metric/vi/vi_int.h"
#include "metric/ckpt_head.h"

/* The body after the head, in file order: one list serves the size, the
 * save and the load (p == NULL: cum of the reference solver). */
#define CKPT_FIELDS 12

static unsigned ckpt_fields(const compiler *c, double *d, uint32_t it, ckpt_field *f)
{
    size_t ntri = c->nlp, ns = anc_pairs(c);
    unsigned k = 0;
    f[k++] = (ckpt_field){d, (size_t)c->n * c->n * sizeof(double)};
    f[k++] = (ckpt_field){c->cum, ((size_t)it + 1) * sizeof(double)};
    if (c->fast) {
        f[k++] = (ckpt_field){c->term.basis_ok, ntri};
        f[k++] = (ckpt_field){c->term.basis, offs_at(&c->term.basis_off, ntri) * c->term.cell_bytes};
        f[k++] = (ckpt_field){c->term.klast, ntri * sizeof(double)};
        f[k++] = (ckpt_field){c->term.kiter, ntri * sizeof(uint32_t)};
        if (ns) {
            f[k++] = (ckpt_field){c->anc.cum, ns * sizeof(double)};
            f[k++] = (ckpt_field){c->anc.h, ns * sizeof(double)};
            f[k++] = (ckpt_field){c->anc.n, ns};
            f[k++] = (ckpt_field){c->anc.nl, ns};
            f[k++] = (ckpt_field){c->anc.e, ns * c->anc.cap * sizeof(uint16_t)};
            f[k++] = (ckpt_field){c->anc.l, ns * c->anc.lines * sizeof(uint32_t)};
        }
    }
    return k;
}

static size_t ckpt_size(const compiler *c, uint32_t it)
{
    ckpt_field f[CKPT_FIELDS];
    return mdpm__ckpt_size(sizeof(ckpt_head), f, ckpt_fields(c, NULL, it, f));
}

static void ckpt_head_fill(const compiler *c, ckpt_head *h, uint32_t it, double change)
{
    memset(h, 0, sizeof *h);
    memcpy(h->magic, CKPT_MAGIC, 8);
    h->version = CKPT_VERSION;
    h->solver = (uint32_t)c->o->solver;
    h->model_hash = c->m->source_hash;
    h->d0_hash = mdpm_fnv1a64(c->d0, (size_t)c->n * c->n * sizeof(double));
    h->gamma = c->gamma, h->cg = c->cg, h->cr = c->cr, h->tol = c->o->tol;
    h->n = c->n, h->na = c->na, h->ground = (uint32_t)c->o->ground;
    h->cell_bytes = c->fast ? c->term.cell_bytes : 0;
    h->basis_cells = c->fast ? offs_at(&c->term.basis_off, c->nlp) : 0;
    h->iter = it;
    h->cum_len = it + 1;
    h->change = change;
    h->x0 = c->x0, h->x1 = c->x1;
}

MDPM_CF int ckpt_save(compiler *c, const char *path, double *d, uint32_t it, double change)
{
    ckpt_head h;
    ckpt_head_fill(c, &h, it, change);
    ckpt_field f[CKPT_FIELDS];
    return mdpm__ckpt_write(c->ctx, path, &h, f, ckpt_fields(c, d, it, f));
}

/* The solver state of a checkpoint indexes arrays: check it before use
 * (the CRC catches accidents; this keeps a crafted file from reaching
 * out-of-bounds reads and writes). */
static int ckpt_state_ok(const compiler *c, uint32_t it)
{
    size_t ntri = c->nlp, ns = anc_pairs(c);
    for (size_t t = 0; t < ntri; t++)
        if (c->term.kiter[t] > it || (c->term.basis_ok[t] > 1) || !isfinite(c->term.klast[t]))
            return 0;
    for (uint32_t t = 0; t <= it; t++)
        if (!isfinite(c->cum[t]) || (t && c->cum[t] < c->cum[t - 1]))
            return 0;
    for (size_t sp = 0; sp < ns; sp++) {
        uint32_t ne = c->anc.n[sp], nl = c->anc.nl[sp];
        if (ne == ANC_NONE)
            continue;
        if (ne == 0 || ne > c->anc.cap || nl == 0 || nl > c->anc.lines || !isfinite(c->anc.cum[sp]) ||
            !(c->anc.h[sp] >= 0) || !isfinite(c->anc.h[sp]))
            return 0;
        for (uint32_t q = 0; q < ne; q++) {
            uint16_t e = c->anc.e[sp * c->anc.cap + q];
            if ((e >> 8) >= c->na || (e & 0xFF) >= c->na)
                return 0;
        }
        for (uint32_t l = 0; l < nl; l++) {
            uint32_t mask = c->anc.l[sp * c->anc.lines + l];
            if (mask == 0 || (ne < 32 && mask >> ne))
                return 0;
        }
    }
    return 1;
}

/* Restore a checkpoint into d and the solver state; *it and *change get the
 * iteration it was taken after.  CKPT_MISSING when there is no such file. */
MDPM_CF int ckpt_load(compiler *c, const char *path, double *d, uint32_t *it, double *change)
{
    uint8_t *buf;
    size_t len, hlen;
    ckpt_head h, want;
    int rc = mdpm__ckpt_read(c->ctx, path, &buf, &len, &h, &hlen);
    if (rc)
        return rc;
    ckpt_head_fill(c, &want, h.iter, h.change);
    memcpy(want.magic, h.magic, 8); /* either signature: checked above */
    want.version = h.version;
    if ((rc = mdpm__ckpt_same(c->ctx, path, &h, &want)))
        goto out;
    rc = MDPM_ERR_PARSE;
    if (len != ckpt_size(c, h.iter) - sizeof h + hlen || h.iter > c->o->max_iter || (c->cum && h.iter >= c->cum_cap)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint does not fit this compile (size or --max-iter)");
        rc = MDPM_ERR_INVAL;
        goto out;
    }
    ckpt_field f[CKPT_FIELDS];
    mdpm__ckpt_fill(buf + hlen, f, ckpt_fields(c, d, h.iter, f));
    if (c->fast && !ckpt_state_ok(c, h.iter)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint holds solver state out of range");
        rc = MDPM_ERR_PARSE;
        goto out;
    }
    anc_resumed(c);
    pstore_resumed(c);
    *it = h.iter;
    *change = h.change;
    rc = MDPM_OK;
out:
    mdpm_buffer_free(c->ctx, buf, len);
    return rc;
}

int mdpm_checkpoint_probe(mdpm_ctx *ctx, const char *path, uint32_t *iteration, uint32_t rows[2])
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        mdpm__diag(ctx, path, 0, 0, "cannot open: %s", strerror(errno));
        return MDPM_ERR_IO;
    }
    uint8_t buf[sizeof(ckpt_head)];
    size_t got = fread(buf, 1, sizeof buf, f);
    fclose(f);
    ckpt_head h;
    if (!ckpt_head_read(buf, got, &h)) {
        mdpm__diag(ctx, path, 0, 0, "not an mdpm checkpoint of this version");
        return MDPM_ERR_PARSE;
    }
    *iteration = h.iter;
    rows[0] = h.x0, rows[1] = h.x1;
    return MDPM_OK;
}

/* Where a part's resume_iter is: whichever of its two checkpoint files
 * holds that iteration; NULL (with a diagnostic) when neither does. */
MDPM_CF const char *ckpt_find(compiler *c)
{
    const char *paths[2] = {c->o->checkpoint_path, c->part->checkpoint_alt};
    for (int k = 0; k < 2; k++) {
        uint32_t it, rows[2];
        if (paths[k] && mdpm_checkpoint_probe(c->ctx, paths[k], &it, rows) == MDPM_OK && it == c->part->resume_iter)
            return paths[k];
    }
    mdpm__diag(c->ctx, c->o->checkpoint_path, 0, 0, "no checkpoint of iteration %u for rows %u..%u",
               (unsigned)c->part->resume_iter, (unsigned)c->x0, (unsigned)c->x1);
    return NULL;
}
