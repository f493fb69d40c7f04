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
#include "compile_int.h"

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
static size_t ckpt_head_read(const uint8_t *buf, size_t len, ckpt_head *h)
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

/* The body after the head, in file order: one list serves the size, the
 * save and the load.  p == NULL: zeros on save, skipped on load (cum of the
 * reference solver). */
typedef struct ckpt_field {
    void *p;
    size_t bytes;
} ckpt_field;
#define CKPT_FIELDS 12

static unsigned ckpt_fields(const compiler *c, double *d, uint32_t it, ckpt_field *f)
{
    size_t ntri = c->nlp, ns = anc_pairs(c);
    unsigned k = 0;
    f[k++] = (ckpt_field){d, (size_t)c->n * c->n * sizeof(double)};
    f[k++] = (ckpt_field){c->cum, ((size_t)it + 1) * sizeof(double)};
    if (c->fast) {
        f[k++] = (ckpt_field){c->term.basis_ok, ntri};
        f[k++] = (ckpt_field){c->term.basis, c->term.basis_off[ntri] * c->term.cell_bytes};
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
    size_t z = sizeof(ckpt_head) + 4; /* and the CRC-32 */
    for (unsigned k = 0, nf = ckpt_fields(c, NULL, it, f); k < nf; k++)
        z += f[k].bytes;
    return z;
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
    h->basis_cells = c->fast ? c->term.basis_off[c->nlp] : 0;
    h->iter = it;
    h->cum_len = it + 1;
    h->change = change;
    h->x0 = c->x0, h->x1 = c->x1;
}

MDPM_CF int ckpt_save(compiler *c, const char *path, double *d, uint32_t it, double change)
{
    size_t z = ckpt_size(c, it);
    uint8_t *buf = mdpm__alloc(c->ctx, z), *p = buf;
    if (!buf) {
        mdpm__diag(c->ctx, path, 0, 0, "out of memory writing a checkpoint");
        return MDPM_ERR_NOMEM;
    }
    ckpt_head h;
    ckpt_head_fill(c, &h, it, change);
    memcpy(p, &h, sizeof h);
    p += sizeof h;
    ckpt_field f[CKPT_FIELDS];
    for (unsigned k = 0, nf = ckpt_fields(c, d, it, f); k < nf; p += f[k].bytes, k++)
        if (f[k].p)
            memcpy(p, f[k].p, f[k].bytes);
        else
            memset(p, 0, f[k].bytes);
    uint32_t crc = mdpm_crc32(0, buf, (size_t)(p - buf));
    memcpy(p, &crc, 4);
    int rc = mdpm_write_atomic(c->ctx, path, buf, z);
    mdpm__free(c->ctx, buf, z);
    return rc;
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
 * iteration it was taken after.  CKPT_MISSING when there is no such file;
 * a file that exists but cannot be read (EACCES, EISDIR, ...) is an error
 * like a corrupt one: resuming must not silently start over. */
MDPM_CF int ckpt_load(compiler *c, const char *path, double *d, uint32_t *it, double *change)
{
    uint8_t *buf;
    size_t len;
    struct stat st;
    if (stat(path, &st) != 0 && errno == ENOENT)
        return CKPT_MISSING;
    int rc = mdpm_read_file(c->ctx, path, &buf, &len);
    if (rc)
        return rc;
    ckpt_head h, want;
    rc = MDPM_ERR_PARSE;
    if (len < sizeof h + 4) {
        mdpm__diag(c->ctx, path, 0, 0, "not an mdpm checkpoint (too short)");
        goto out;
    }
    size_t hlen = ckpt_head_read(buf, len, &h);
    uint32_t crc;
    memcpy(&crc, buf + len - 4, 4);
    if (!hlen) {
        mdpm__diag(c->ctx, path, 0, 0, "not an mdpm checkpoint of this version");
        goto out;
    }
    if (crc != mdpm_crc32(0, buf, len - 4)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint is corrupted (checksum mismatch)");
        goto out;
    }
    ckpt_head_fill(c, &want, h.iter, h.change);
    memcpy(want.magic, h.magic, 8); /* either signature: checked above */
    want.version = h.version;
    if (memcmp(&h, &want, sizeof h) != 0) {
        mdpm__diag(c->ctx, path, 0, 0,
                   "checkpoint was made for another model or other parameters; "
                   "resume needs the same model, flags and solver");
        rc = MDPM_ERR_INVAL;
        goto out;
    }
    if (len != ckpt_size(c, h.iter) - sizeof h + hlen || h.iter > c->o->max_iter || (c->cum && h.iter >= c->cum_cap)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint does not fit this compile (size or --max-iter)");
        rc = MDPM_ERR_INVAL;
        goto out;
    }
    const uint8_t *p = buf + hlen;
    ckpt_field f[CKPT_FIELDS];
    for (unsigned k = 0, nf = ckpt_fields(c, d, h.iter, f); k < nf; p += f[k].bytes, k++)
        if (f[k].p)
            memcpy(f[k].p, p, f[k].bytes);
    if (c->fast && !ckpt_state_ok(c, h.iter)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint holds solver state out of range");
        rc = MDPM_ERR_PARSE;
        goto out;
    }
    anc_resumed(c);
    store_resumed(c);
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
