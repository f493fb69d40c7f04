/* SPDX-License-Identifier: MIT */
/* dist.h -- sparse distributions, the rows of P the transport LPs read
 * (internal; dist.c).  No GLPK here: the LP wrapper is lp.h. */
#ifndef MDPM_DIST_H
#define MDPM_DIST_H

#include "base/internal.h"

/* A sparse distribution: len support points, indices ascending. */
typedef struct mdpm_dist {
    uint32_t *idx;
    double *w;
    uint32_t len;
} mdpm_dist;

/*
 * The masses a transport LP between p and q ships: with `reduce`, (p-q)+
 * from ia/wa and (q-p)+ to ib/wb (Kantorovich-Rubinstein: K depends on p - q
 * only when the cost is a pseudometric; in general it is the LP over the
 * couplings that keep the common mass in place), else p and q themselves.
 * ia/wa and ib/wb hold up to p->len and q->len entries.
 */
void mdpm__dist_reduce(const mdpm_dist *p, const mdpm_dist *q, int reduce, uint32_t *ia, double *wa,
                       uint32_t *lm, uint32_t *ib, double *wb, uint32_t *ln);

/* The N rows of P (n successors each) as sparse distributions, their arrays
 * from arena a; *maxlen the largest support.  MDPM_ERR_NOMEM, or
 * MDPM_ERR_INVAL with a diagnostic for an empty row, or
 * MDPM_ERR_INTERRUPTED when the set-up reporter r cancels (may be NULL). */
int mdpm__dists_build(mdpm_ctx *ctx, mdpm_arena *a, const double *P, uint32_t N, uint32_t n,
                      mdpm_dist *dist, uint32_t *maxlen, struct mdpm_report *r);

#endif
