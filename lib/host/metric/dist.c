/* SPDX-License-Identifier: MIT */
/*
 * dist.c -- sparse distributions: the rows of P as support lists and the
 * masses a transport LP between two of them ships.  Apart from the GLPK
 * wrapper (lp.c), so that the solvers see distributions without GLPK.
 */
#include <math.h>
#include <string.h>

#include "metric/dist.h"

void mdpm__dist_reduce(const mdpm_dist *p, const mdpm_dist *q, int reduce, uint32_t *ia, double *wa,
                       uint32_t *lm, uint32_t *ib, double *wb, uint32_t *ln)
{
    uint32_t k = 0, l = 0, s = 0, t = 0;
    if (!reduce) {
        for (; s < p->len; s++)
            ia[s] = p->idx[s], wa[s] = p->w[s];
        for (; t < q->len; t++)
            ib[t] = q->idx[t], wb[t] = q->w[t];
        *lm = p->len;
        *ln = q->len;
        return;
    }
    while (s < p->len || t < q->len) {
        uint32_t u = s < p->len ? p->idx[s] : UINT32_MAX, v = t < q->len ? q->idx[t] : UINT32_MAX;
        double diff;
        uint32_t at;
        if (u == v)
            diff = p->w[s++] - q->w[t++], at = u;
        else if (u < v)
            diff = p->w[s++], at = u;
        else
            diff = -q->w[t++], at = v;
        if (diff > 0)
            ia[k] = at, wa[k++] = diff;
        else if (diff < 0)
            ib[l] = at, wb[l++] = -diff;
    }
    *lm = k;
    *ln = l;
}

int mdpm__dists_build(mdpm_ctx *ctx, mdpm_arena *a, const double *P, uint32_t N, uint32_t n,
                      mdpm_dist *dist, uint32_t *maxlen, struct mdpm_report *r)
{
    *maxlen = 1;
    for (uint32_t p = 0; p < N; p++) {
        int rc = mdpm__report_work(r, n);
        if (rc)
            return rc;
        const double *row = P + (size_t)p * n;
        uint32_t len = 0;
        for (uint32_t t = 0; t < n; t++)
            len += row[t] > 0;
        if (len == 0) {
            mdpm__diag(ctx, "", 0, 0, "transition row of pair %u is empty", p);
            return MDPM_ERR_INVAL;
        }
        dist[p].idx = mdpm__arena_array(a, len, sizeof(uint32_t));
        dist[p].w = mdpm__arena_array(a, len, sizeof(double));
        if (!dist[p].idx || !dist[p].w)
            return MDPM_ERR_NOMEM;
        dist[p].len = 0;
        for (uint32_t t = 0; t < n; t++)
            if (row[t] > 0) {
                dist[p].idx[dist[p].len] = t;
                dist[p].w[dist[p].len++] = row[t];
            }
        *maxlen = len > *maxlen ? len : *maxlen;
    }
    return MDPM_OK;
}
