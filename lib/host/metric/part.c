/* SPDX-License-Identifier: MIT */
/*
 * part.c -- splitting one compile's state rows into parts of about equal
 * work (mdpm_part.h, docs/distributed.md).
 *
 * Row x holds the state pairs (x, y > x).  What a pair costs is decided by
 * its LPs: a pair of actions whose supports make a transport LP costs about
 * 5 us a solve, one with a closed form (a point mass on either side, or two
 * points on each) about 10 ns (the estimates run_pass() uses), and every
 * state pair costs its Hausdorff max-min on top.  The estimate uses the
 * supports as the model gives them: the compile transports p - q, which
 * can only be smaller, so it errs towards transport LPs alike in every row.
 * A histogram of support lengths per state, summed from the last row up,
 * gives every row's estimate in O(n na L) for L length classes.
 */
#include <string.h>

#include "base/internal.h"
#include "mdpm/mdpm_part.h"

#define LEN_CLASSES 4 /* support length 1, 2, 3, more */
#define COST_CLOSED 1e-8
#define COST_TRANSPORT 5e-6
#define COST_PAIR 2e-7 /* a state pair's max-min, anchors and bounds, per pass */

static unsigned len_class(const double *row, uint32_t n)
{
    unsigned len = 0;
    for (uint32_t t = 0; t < n && len < LEN_CLASSES; t++)
        len += row[t] > 0;
    return len ? len - 1 : 0;
}

static double lp_cost(unsigned a, unsigned b)
{
    /* class c is length c + 1: a point mass, or 2x2 */
    return a == 0 || b == 0 || (a == 1 && b == 1) ? COST_CLOSED : COST_TRANSPORT;
}

int mdpm_part_plan(mdpm_ctx *ctx, const mdpm_model *m, uint32_t nparts, uint32_t *bounds)
{
    uint32_t n = m->n_states, na = m->n_actions;
    if (nparts == 0) {
        mdpm__diag(ctx, "", 0, 0, "a plan needs at least one part");
        return MDPM_ERR_INVAL;
    }
    size_t z = mdpm__mul((size_t)n + 1, sizeof(double)), zc = mdpm__mul((size_t)n * na + 1, 1);
    double *work = mdpm__alloc(ctx, z);
    uint8_t *cls = mdpm__alloc(ctx, zc);
    if (!work || !cls) {
        mdpm__free(ctx, work, z);
        mdpm__free(ctx, cls, zc);
        mdpm__diag(ctx, "", 0, 0, "out of memory planning %u parts", nparts);
        return MDPM_ERR_NOMEM;
    }
    for (size_t i = 0; i < (size_t)n * na; i++)
        cls[i] = (uint8_t)len_class(m->P + i * n, n);
    /* below[c]: actions of class c over the states after x */
    double below[LEN_CLASSES] = {0}, total = 0;
    for (uint32_t x = n; x-- > 0;) {
        double w = COST_PAIR * (n - 1 - x);
        for (uint32_t a = 0; a < na; a++)
            for (unsigned k = 0; k < LEN_CLASSES; k++)
                w += below[k] * lp_cost(cls[(size_t)x * na + a], k);
        for (uint32_t a = 0; a < na; a++)
            below[cls[(size_t)x * na + a]] += 1;
        work[x] = w;
        total += w;
    }
    /* part r ends at the first row where the work so far reaches (r+1)/P
     * of the total */
    double acc = 0;
    uint32_t x = 0;
    bounds[0] = 0;
    for (uint32_t r = 1; r < nparts; r++) {
        double goal = total * r / nparts;
        while (x < n && acc + work[x] / 2 < goal)
            acc += work[x++];
        bounds[r] = x;
    }
    bounds[nparts] = n;
    mdpm__free(ctx, work, z);
    mdpm__free(ctx, cls, zc);
    return MDPM_OK;
}
