/* SPDX-License-Identifier: MIT */
/* transport.h -- exact transportation simplex with warm starts (internal). */
#ifndef MDPM_TRANSPORT_H
#define MDPM_TRANSPORT_H

#include <string.h>

#include "base/internal.h"

/* A basic cell (row i, column j) of an m x n transportation problem. */
typedef struct mdpm_tp_cell {
    uint16_t i, j;
} mdpm_tp_cell;

/* The size a stored basic cell takes for supports of at most `len`
 * states: a byte of two nibbles (up to 16), two bytes (up to 256), or an
 * mdpm_tp_cell.  The compilers keep a basis per LP: on a slippery grid a
 * byte a cell is 5 bytes per LP less. */
static inline unsigned mdpm__cell_bytes(uint32_t len) { return len <= 16 ? 1 : len <= 256 ? 2 : 4; }

static inline mdpm_tp_cell mdpm__cell_get(unsigned cell_bytes, const uint8_t *st, uint32_t e)
{
    mdpm_tp_cell cell;
    if (cell_bytes == 1)
        cell.i = st[e] >> 4, cell.j = st[e] & 15;
    else if (cell_bytes == 2)
        cell.i = st[2 * e], cell.j = st[2 * e + 1];
    else
        memcpy(&cell, st + 4 * e, 4);
    return cell;
}

static inline void mdpm__cell_put(unsigned cell_bytes, uint8_t *st, uint32_t e, mdpm_tp_cell cell)
{
    if (cell_bytes == 1)
        st[e] = (uint8_t)(cell.i << 4 | cell.j);
    else if (cell_bytes == 2)
        st[2 * e] = (uint8_t)cell.i, st[2 * e + 1] = (uint8_t)cell.j;
    else
        memcpy(st + 4 * e, &cell, 4);
}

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
