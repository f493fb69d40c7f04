/* SPDX-License-Identifier: MIT */
/* transport.h -- exact transportation simplex with warm starts (internal). */
#ifndef MDPM_TRANSPORT_H
#define MDPM_TRANSPORT_H

#include "internal.h"

/* A basic cell (row i, column j) of an m x n transportation problem. */
typedef struct mdpm_tp_cell {
    uint16_t i, j;
} mdpm_tp_cell;

/* Workspace for problems up to max_m x max_n; one per thread. The caller
 * writes the m x n cost matrix into w->cost (row-major) before solving. */
typedef struct mdpm_tp {
    mdpm_ctx *ctx;
    void *mem;
    size_t bytes;
    uint32_t max_m, max_n;
    double *cost, *dual, *rem, *flow;
    uint32_t *par, *order, *stamp, *path_a, *path_b, *adj, *adj_off;
    mdpm_tp_cell *cell;
    uint32_t pivot_cap;    /* pivots allowed per solve; 0 (mdpm__tp_init()'s):
                            * 50 (m + n) + 1000, far above what the compiler's
                            * LPs take.  Tests set a small one. */
} mdpm_tp;

int mdpm__tp_init(mdpm_tp *w, mdpm_ctx *ctx, uint32_t max_m, uint32_t max_n);
void mdpm__tp_fini(mdpm_tp *w);

/*
 * min sum c_ij x_ij s.t. row sums a, column sums b (equal totals), x >= 0.
 * bas holds m+n-1 cells: the starting basis when warm, else it is filled
 * with a north-west-corner start; on return it is an optimal basis.
 * MDPM_ERR_LP when the pivot cap (pivot_cap) is hit: the caller falls back
 * to GLPK.
 */
int mdpm__tp_solve(mdpm_tp *w, uint32_t m, uint32_t n, const double *a, const double *b,
                   mdpm_tp_cell *bas, int warm, double *out, uint32_t *pivots);

#endif
