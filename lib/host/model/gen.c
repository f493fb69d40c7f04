/* SPDX-License-Identifier: MIT */
/*
 * gen.c -- seeded model generators (docs/generators.md): random MDPs as in
 * the paper's Section 5, grid worlds, and the eight-cluster world.
 * Every model is a pure function of its parameters and seed.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/internal.h"

uint64_t mdpm_rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double mdpm_rng_uniform(uint64_t *s) { return (double)(mdpm_rng_next(s) >> 11) / 9007199254740992.0; }

uint32_t mdpm_rng_below(uint64_t *s, uint32_t k)
{
    return k ? (uint32_t)(mdpm_rng_uniform(s) * k) : 0;
}

/* Dense tables from the context allocator, released by finish(). */
typedef struct tables {
    double *P, *R;
    size_t bytes;
    char **sn, **an;
    char *names;
    size_t names_bytes;
} tables;

static int names_new(mdpm_ctx *ctx, tables *t, uint32_t n, uint32_t m, size_t width)
{
    t->names_bytes = (size_t)(n + m) * (sizeof(char *) + width);
    t->names = mdpm__alloc(ctx, t->names_bytes);
    if (!t->names)
        return MDPM_ERR_NOMEM;
    t->sn = (char **)(void *)t->names;
    t->an = t->sn + n;
    char *p = (char *)(t->an + m);
    for (uint32_t i = 0; i < n + m; i++)
        t->sn[i] = p + i * width;
    return MDPM_OK;
}

/* P and R, zeroed, and with width > 0 name buffers of that width; on
 * failure nothing is left allocated. */
static int tables_new(mdpm_ctx *ctx, tables *t, uint32_t n, uint32_t m, size_t width)
{
    memset(t, 0, sizeof *t);
    size_t cells = mdpm__mul(mdpm__mul(n, n), m);
    t->bytes = mdpm__mul(cells, 2 * sizeof(double));
    if (!cells || !t->bytes || cells > ((size_t)1 << 31)) {
        mdpm__diag(ctx, "", 0, 0, "model too large to generate: %u state%s x %u action%s (the limit: "
                   "states^2 x actions <= 2^31 transition entries)", n,
                   n == 1 ? "" : "s", m, m == 1 ? "" : "s");
        return MDPM_ERR_LIMIT;
    }
    t->P = mdpm__alloc(ctx, t->bytes);
    if (!t->P) {
        mdpm__diag(ctx, "", 0, 0, "out of memory generating %u states x %u actions", n, m);
        return MDPM_ERR_NOMEM;
    }
    memset(t->P, 0, t->bytes);
    t->R = t->P + cells;
    if (width && names_new(ctx, t, n, m, width)) {
        mdpm__free(ctx, t->P, t->bytes);
        return MDPM_ERR_NOMEM;
    }
    return MDPM_OK;
}

static int finish(mdpm_ctx *ctx, tables *t, uint32_t n, uint32_t m, mdpm_model **out)
{
    int rc = mdpm_model_new(ctx, n, m, t->P, t->R, t->sn ? (const char *const *)t->sn : NULL,
                            t->an ? (const char *const *)t->an : NULL, out);
    mdpm__free(ctx, t->P, t->bytes);
    if (t->names)
        mdpm__free(ctx, t->names, t->names_bytes);
    return rc;
}

int mdpm_gen_random(mdpm_ctx *ctx, uint32_t n, uint32_t m, double frac_lo, double frac_hi,
                    uint64_t seed, mdpm_model **out)
{
    if (n == 0 || m == 0 || !(frac_lo > 0) || !(frac_hi >= frac_lo) || frac_hi > 1) {
        mdpm__diag(ctx, "", 0, 0, "random model: need states, actions >= 1 and 0 < lo <= hi <= 1");
        return MDPM_ERR_INVAL;
    }
    tables t;
    int rc = tables_new(ctx, &t, n, m, 0);
    if (rc)
        return rc;
    uint32_t *perm = mdpm__alloc(ctx, (size_t)n * sizeof *perm);
    if (!perm) {
        mdpm__free(ctx, t.P, t.bytes);
        return MDPM_ERR_NOMEM;
    }
    uint64_t s = seed;
    for (uint32_t p = 0; p < n * m; p++) {
        double f = frac_lo + (frac_hi - frac_lo) * mdpm_rng_uniform(&s);
        uint32_t k = (uint32_t)lround(f * n);
        if (k < 1)
            k = 1;
        if (k > n)
            k = n;
        /* a uniformly random k-subset: the first k of a partial shuffle */
        for (uint32_t i = 0; i < n; i++)
            perm[i] = i;
        for (uint32_t i = 0; i < k; i++) {
            uint32_t j = i + mdpm_rng_below(&s, n - i);
            uint32_t tmp = perm[i];
            perm[i] = perm[j];
            perm[j] = tmp;
        }
        double sum = 0, *row = t.P + (size_t)p * n;
        for (uint32_t i = 0; i < k; i++)
            sum += (row[perm[i]] = 0.05 + mdpm_rng_uniform(&s));
        for (uint32_t i = 0; i < k; i++)
            row[perm[i]] /= sum;
    }
    mdpm__free(ctx, perm, (size_t)n * sizeof *perm);
    return finish(ctx, &t, n, m, out);
}

static const char *const dir_names[5] = {"up", "down", "left", "right", "noop"};
static const int dir_dr[5] = {-1, 1, 0, 0, 0}, dir_dc[5] = {0, 0, -1, 1, 0};

int mdpm_gen_grid(mdpm_ctx *ctx, uint32_t w, uint32_t h, double slip, mdpm_model **out)
{
    if (w == 0 || h == 0 || !(slip >= 0) || slip > 1 || (uint64_t)w * h > 1000000) {
        mdpm__diag(ctx, "", 0, 0, "grid: need width, height >= 1, slip in [0,1] and width x height "
                   "<= 23170 cells (states^2 x 4 actions <= 2^31 transition entries); got %u x %u, slip %g",
                   w, h, slip);
        return MDPM_ERR_INVAL;
    }
    uint32_t n = w * h, m = 4;
    tables t;
    int rc = tables_new(ctx, &t, n, m, 24);
    if (rc)
        return rc;
    for (uint32_t r = 0; r < h; r++)
        for (uint32_t c = 0; c < w; c++)
            snprintf(t.sn[r * w + c], 24, "r%uc%u", (unsigned)r, (unsigned)c);
    for (uint32_t a = 0; a < m; a++)
        snprintf(t.an[a], 24, "%s", dir_names[a]);
    for (uint32_t r = 0; r < h; r++)
        for (uint32_t c = 0; c < w; c++)
            for (uint32_t a = 0; a < m; a++) {
                double *row = t.P + ((size_t)(r * w + c) * m + a) * n;
                /* intended move with 1 - slip, else each perpendicular move
                 * with slip/2; moves into a wall stay put */
                for (uint32_t k = 0; k < 3; k++) {
                    uint32_t dir = k == 0 ? a : (a < 2 ? 2 + (k - 1) : k - 1);
                    double pr = k == 0 ? 1 - slip : slip / 2;
                    if (pr == 0)
                        continue;
                    long rr = (long)r + dir_dr[dir], cc = (long)c + dir_dc[dir];
                    if (rr < 0 || rr >= (long)h || cc < 0 || cc >= (long)w)
                        rr = r, cc = c;
                    row[rr * w + cc] += pr;
                }
            }
    return finish(ctx, &t, n, m, out);
}

/*
 * Eight 3x3 clusters on a 2 x 4 layout (72 states), actions up, down, left,
 * right, noop.  Inside a cluster a move succeeds with probability 0.9 and
 * stays put otherwise.  Clusters are joined only through "doors": the middle
 * cell of each side facing a neighbouring cluster; a move through a door
 * reaches the neighbour's facing door cell with probability `link`, and
 * stays put otherwise.  Other moves into a cluster's border stay put.
 */
int mdpm_gen_clusters(mdpm_ctx *ctx, double link, mdpm_model **out)
{
    if (!(link >= 0) || link > 1) {
        mdpm__diag(ctx, "", 0, 0, "clusters: link probability must be in [0,1]");
        return MDPM_ERR_INVAL;
    }
    const uint32_t CW = 4, CH = 2, n = 72, m = 5;
    tables t;
    int rc = tables_new(ctx, &t, n, m, 24);
    if (rc)
        return rc;
    for (uint32_t a = 0; a < m; a++)
        snprintf(t.an[a], 24, "%s", dir_names[a]);
    for (uint32_t k = 0; k < 8; k++)
        for (uint32_t cell = 0; cell < 9; cell++)
            snprintf(t.sn[k * 9 + cell], 24, "k%u_%u%u", (unsigned)k, (unsigned)(cell / 3),
                     (unsigned)(cell % 3));
    for (uint32_t k = 0; k < 8; k++) {
        uint32_t kr = k / CW, kc = k % CW;
        for (uint32_t cell = 0; cell < 9; cell++) {
            uint32_t r = cell / 3, c = cell % 3, s = k * 9 + cell;
            for (uint32_t a = 0; a < m; a++) {
                double *row = t.P + ((size_t)s * m + a) * n;
                if (a == 4) {
                    row[s] = 1;
                    continue;
                }
                long rr = (long)r + dir_dr[a], cc = (long)c + dir_dc[a];
                if (rr >= 0 && rr < 3 && cc >= 0 && cc < 3) {
                    row[k * 9 + rr * 3 + cc] += 0.9;
                    row[s] += 0.1;
                    continue;
                }
                /* leaving the cluster: only through a door into an existing neighbour */
                long nkr = (long)kr + dir_dr[a], nkc = (long)kc + dir_dc[a];
                int door = (dir_dr[a] != 0 ? c == 1 : r == 1);
                if (door && nkr >= 0 && nkr < (long)CH && nkc >= 0 && nkc < (long)CW) {
                    uint32_t nk = (uint32_t)(nkr * CW + nkc);
                    uint32_t nr = dir_dr[a] > 0 ? 0 : dir_dr[a] < 0 ? 2 : r;
                    uint32_t nc = dir_dc[a] > 0 ? 0 : dir_dc[a] < 0 ? 2 : c;
                    row[nk * 9 + nr * 3 + nc] += link;
                    row[s] += 1 - link;
                } else {
                    row[s] = 1;
                }
            }
        }
    }
    return finish(ctx, &t, n, m, out);
}
