/* SPDX-License-Identifier: MIT */
/*
 * pi_ckpt.c -- the policy-iteration solver's checkpoints: pick_*.
 *
 * Taken after a pass and its evaluation, a checkpoint holds what the next
 * pass starts from (formats/checkpoint.md, "Policy iteration"): the
 * evaluated iterate, the driver's state and every LP's basis -- a warm
 * start decides which of several optimal bases an LP ends in, and so the
 * last bits of its value.  Not in it: BiCGSTAB's vectors and the policy's
 * matrix (each evaluation starts afresh from the pass before it) and the
 * pass's own outputs (the next pass rewrites them all).
 */
#include "metric/pi/pi_int.h"

#include "metric/ckpt_head.h"

#define PICK_FIELDS 6

/* The body after the head, in file order: one list serves size, save and load. */
static unsigned pick_fields(const pi_c *c, double *x, pi_drive *dv, ckpt_field *f)
{
    size_t ns = (size_t)c->n * (c->n - 1) / 2, np = (size_t)c->N * (c->N - 1) / 2;
    unsigned k = 0;
    f[k++] = (ckpt_field){dv, sizeof(pi_drive)};
    f[k++] = (ckpt_field){x, ns * sizeof(double)};
    f[k++] = (ckpt_field){c->bok, np};
    f[k++] = (ckpt_field){c->bas, np * c->slot * c->cell_bytes};
    if (c->sig) {
        f[k++] = (ckpt_field){c->sig, ns * sizeof(uint16_t)};
        f[k++] = (ckpt_field){c->pick, ns * sizeof(uint16_t)};
    }
    return k;
}

static size_t pick_size(const pi_c *c)
{
    ckpt_field f[PICK_FIELDS];
    return mdpm__ckpt_size(sizeof(ckpt_head), f, pick_fields(c, NULL, NULL, f));
}

static void pick_head(const pi_c *c, ckpt_head *h, uint32_t it, double change)
{
    size_t np = (size_t)c->N * (c->N - 1) / 2;
    memset(h, 0, sizeof *h);
    memcpy(h->magic, CKPT_MAGIC, 8);
    h->version = CKPT_VERSION;
    h->solver = MDPM_SOLVER_PI;
    h->model_hash = c->m->source_hash;
    h->d0_hash = c->d0_hash;
    h->gamma = c->gamma, h->cg = c->cg, h->cr = c->cr, h->tol = c->o->tol;
    h->n = c->n, h->na = c->na, h->ground = (uint32_t)c->o->ground;
    h->cell_bytes = c->cell_bytes;
    h->basis_cells = np * c->slot;
    h->iter = it;
    h->change = change;
    h->x0 = 0, h->x1 = c->n;
}

static int pick_save(pi_c *c, double *x, pi_drive *dv, uint32_t it, double change)
{
    ckpt_head h;
    pick_head(c, &h, it, change);
    ckpt_field f[PICK_FIELDS];
    return mdpm__ckpt_write(c->ctx, c->o->checkpoint_path, &h, f, pick_fields(c, x, dv, f));
}

/* The state indexes arrays and steers the driver: check it before use (the
 * CRC catches accidents; this keeps a crafted file out of bounds).  A
 * basis's cells need no check: the next pass solves every LP it is used by,
 * and the simplex rebuilds a warm basis only from cells that form a tree. */
static int pick_state_ok(const pi_c *c, const double *x, const pi_drive *dv)
{
    size_t ns = (size_t)c->n * (c->n - 1) / 2, np = (size_t)c->N * (c->N - 1) / 2;
    if (isnan(dv->prev) || isnan(dv->best) || dv->stall > 10 * PI_STALL || dv->fails > PI_FAILS ||
        dv->vi_only > 1 || dv->vi_next > 1)
        return 0;
    for (size_t k = 0; k < ns; k++)
        if (!(x[k] >= 0) || !isfinite(x[k]))
            return 0;
    for (size_t k = 0; k < np; k++)
        if (c->bok[k] > 1)
            return 0;
    for (size_t k = 0; c->sig && k < ns; k++)
        if (c->sig[k] >= 2 * c->na || c->pick[k] >= c->na * c->na)
            return 0;
    return 1;
}

/* Restore x, the driver and the bases; *it gets the pass the checkpoint was
 * taken after.  CKPT_MISSING when there is no such file. */
static int pick_load(pi_c *c, double *x, pi_drive *dv, uint32_t *it)
{
    const char *path = c->o->checkpoint_path;
    uint8_t *buf;
    size_t len, hlen;
    ckpt_head h, want;
    int rc = mdpm__ckpt_read(c->ctx, path, &buf, &len, &h, &hlen);
    if (rc)
        return rc;
    pick_head(c, &want, h.iter, h.change);
    if ((rc = mdpm__ckpt_same(c->ctx, path, &h, &want)))
        goto out;
    rc = MDPM_ERR_PARSE;
    if (len != pick_size(c) || h.iter == 0 || h.iter >= c->o->max_iter) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint does not fit this compile (size or --max-iter)");
        rc = MDPM_ERR_INVAL;
        goto out;
    }
    ckpt_field f[PICK_FIELDS];
    mdpm__ckpt_fill(buf + hlen, f, pick_fields(c, x, dv, f));
    if (!pick_state_ok(c, x, dv)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint holds solver state out of range");
        goto out;
    }
    *it = h.iter;
    rc = MDPM_OK;
out:
    mdpm_buffer_free(c->ctx, buf, len);
    return rc;
}
