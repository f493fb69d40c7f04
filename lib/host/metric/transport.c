/* SPDX-License-Identifier: MIT */
/*
 * transport.c -- an exact transportation simplex (the "MODI" method) for the
 * small Kantorovich LPs of the fast solver.
 *
 * Why not GLPK: the compiler solves the same LP structure, with the same
 * supplies and demands and slowly changing costs, once per iteration.  A
 * basis that was optimal for last iteration's costs is primal feasible for
 * every cost (feasibility depends only on supplies and demands), so it is
 * kept per LP and the next solve starts from it: usually it is still
 * optimal and the solve is one reduced-cost check.
 *
 * The basis is a spanning tree on m row nodes (0..m-1) and n column nodes
 * (m..m+n-1), held as parent pointers from root row 0: node v's edge to
 * par[v] is the basic cell cell[v] carrying flow[v].  Duals solve
 * u_i + v_j = c_ij along the tree; an entering cell has negative reduced
 * cost; the leaving cell is the blocking one on the cycle it closes, and
 * the detached subtree is re-hung by reversing the parent pointers on the
 * cycle (O(m+n) per pivot).  After a run of degenerate pivots the entering
 * rule switches to Bland's lowest index to rule out cycling, and a pivot cap
 * reports failure so that the caller can fall back to GLPK.
 *
 * A stored basis is written in "parents first" order from row 0, so that a
 * warm start rebuilds the tree in one forward sweep.
 */
#include <math.h>
#include <string.h>

#include "metric/transport.h"

#define NONE UINT32_MAX

int mdpm__tp_init(mdpm_tp *w, mdpm_ctx *ctx, uint32_t max_m, uint32_t max_n)
{
    memset(w, 0, sizeof *w);
    w->ctx = ctx;
    size_t nodes = (size_t)max_m + max_n, cells = (size_t)max_m * max_n;
    w->bytes = cells * sizeof(double) + 3 * nodes * sizeof(double) + 5 * nodes * sizeof(uint32_t) +
               nodes * sizeof(mdpm_tp_cell) + 2 * nodes * sizeof(uint32_t) + (nodes + 1) * sizeof(uint32_t);
    uint8_t *p = mdpm__alloc(ctx, w->bytes);
    if (!p)
        return MDPM_ERR_NOMEM;
    w->mem = p;
#define TAKE(field, count, type)                                                                   \
    do {                                                                                           \
        w->field = (type *)(void *)p;                                                              \
        p += (count) * sizeof(type);                                                               \
    } while (0)
    TAKE(cost, cells, double); /* doubles first keeps them aligned */
    TAKE(dual, nodes, double);
    TAKE(rem, nodes, double);
    TAKE(flow, nodes, double);
    TAKE(par, nodes, uint32_t);
    TAKE(order, nodes, uint32_t);
    TAKE(stamp, nodes, uint32_t);
    TAKE(path_a, nodes, uint32_t);
    TAKE(path_b, nodes, uint32_t);
    TAKE(cell, nodes, mdpm_tp_cell);
    TAKE(adj, 2 * nodes, uint32_t);
    TAKE(adj_off, nodes + 1, uint32_t);
#undef TAKE
    w->max_m = max_m;
    w->max_n = max_n;
    return MDPM_OK;
}

void mdpm__tp_fini(mdpm_tp *w)
{
    if (w->mem)
        mdpm__free(w->ctx, w->mem, w->bytes);
    w->mem = NULL;
}

static double cell_cost(const mdpm_tp *w, uint32_t n, mdpm_tp_cell c)
{
    return w->cost[(size_t)c.i * n + c.j];
}

/* Tree from an unordered cell list (a cold start): adjacency, then BFS from
 * row 0.  Returns 0 if the cells do not span all nodes. */
static int tree_from_cells(mdpm_tp *w, uint32_t m, uint32_t n, const mdpm_tp_cell *bas)
{
    uint32_t nodes = m + n, ne = nodes - 1;
    uint32_t *deg = w->stamp;
    memset(deg, 0, nodes * sizeof *deg);
    for (uint32_t e = 0; e < ne; e++)
        deg[bas[e].i]++, deg[m + bas[e].j]++;
    w->adj_off[0] = 0;
    for (uint32_t v = 0; v < nodes; v++)
        w->adj_off[v + 1] = w->adj_off[v] + deg[v];
    memset(deg, 0, nodes * sizeof *deg);
    for (uint32_t e = 0; e < ne; e++) {
        uint32_t r = bas[e].i, c = m + bas[e].j;
        w->adj[w->adj_off[r] + deg[r]++] = e;
        w->adj[w->adj_off[c] + deg[c]++] = e;
    }
    for (uint32_t v = 0; v < nodes; v++)
        w->par[v] = NONE;
    uint32_t head = 0, tail = 0;
    w->order[tail++] = 0;
    w->par[0] = 0;
    while (head < tail) {
        uint32_t v = w->order[head++];
        for (uint32_t k = w->adj_off[v]; k < w->adj_off[v + 1]; k++) {
            uint32_t e = w->adj[k], u = v < m ? m + bas[e].j : bas[e].i;
            if (w->par[u] == NONE) {
                w->par[u] = v;
                w->cell[u] = bas[e];
                w->order[tail++] = u;
            }
        }
    }
    w->par[0] = NONE;
    return tail == nodes;
}

/* Tree from a basis stored parents-first: edge e joins a reached node to
 * the new node order[e+1].  Returns 0 if the list is not in that order. */
static int tree_from_order(mdpm_tp *w, uint32_t m, uint32_t n, const mdpm_tp_cell *bas)
{
    uint32_t nodes = m + n;
    uint32_t *seen = w->stamp;
    memset(seen, 0, nodes * sizeof *seen);
    seen[0] = 1;
    w->par[0] = NONE;
    w->order[0] = 0;
    for (uint32_t e = 0; e + 1 < nodes; e++) {
        uint32_t r = bas[e].i, c = m + bas[e].j;
        if (r >= m || c >= nodes || seen[r] == seen[c])
            return 0;
        uint32_t child = seen[r] ? c : r;
        w->par[child] = seen[r] ? r : c;
        w->cell[child] = bas[e];
        seen[child] = 1;
        w->order[e + 1] = child;
    }
    return 1;
}

/* Parents-first order after pivots have re-hung subtrees: walk up from each
 * node to an ordered one and append the walk reversed.  O(m + n). */
static void reorder(mdpm_tp *w, uint32_t nodes)
{
    uint32_t *done = w->stamp, *stack = w->path_a, k = 0;
    memset(done, 0, nodes * sizeof *done);
    w->order[k++] = 0;
    done[0] = 1;
    for (uint32_t v = 0; v < nodes; v++) {
        uint32_t top = 0;
        for (uint32_t u = v; !done[u]; u = w->par[u])
            stack[top++] = u;
        while (top) {
            uint32_t u = stack[--top];
            done[u] = 1;
            w->order[k++] = u;
        }
    }
}

static void tree_duals(mdpm_tp *w, uint32_t n, uint32_t nodes)
{
    w->dual[0] = 0;
    for (uint32_t k = 1; k < nodes; k++) {
        uint32_t v = w->order[k];
        w->dual[v] = cell_cost(w, n, w->cell[v]) - w->dual[w->par[v]];
    }
}

/* Flows are fixed by supplies and demands: children before parents. */
static void tree_flows(mdpm_tp *w, uint32_t m, uint32_t n, const double *a, const double *b)
{
    uint32_t nodes = m + n;
    for (uint32_t i = 0; i < m; i++)
        w->rem[i] = a[i];
    for (uint32_t j = 0; j < n; j++)
        w->rem[m + j] = b[j];
    for (uint32_t k = nodes; k-- > 1;) {
        uint32_t v = w->order[k];
        w->flow[v] = w->rem[v];
        w->rem[w->par[v]] -= w->flow[v];
    }
}

/*
 * Least-cost start: repeatedly fill the cheapest open cell with as much as
 * its row and column allow, closing the one that runs out (only one when
 * both do, so the other takes a degenerate zero later).  m+n-1 cells that
 * form a spanning tree, usually within a few pivots of the optimum.
 */
static void least_cost(mdpm_tp *w, uint32_t m, uint32_t n, const double *a, const double *b,
                       mdpm_tp_cell *bas)
{
    double *ra = w->rem, *rb = w->rem + m;
    uint32_t *open = w->stamp; /* 1 while row/column is open */
    for (uint32_t i = 0; i < m; i++)
        ra[i] = a[i], open[i] = 1;
    for (uint32_t j = 0; j < n; j++)
        rb[j] = b[j], open[m + j] = 1;
    uint32_t rows = m, cols = n;
    for (uint32_t e = 0; e + 1 < m + n; e++) {
        uint32_t bi = 0, bj = 0;
        double best = INFINITY;
        for (uint32_t i = 0; i < m; i++) {
            if (!open[i])
                continue;
            const double *crow = w->cost + (size_t)i * n;
            for (uint32_t j = 0; j < n; j++)
                if (open[m + j] && crow[j] < best)
                    best = crow[j], bi = i, bj = j;
        }
        double x = ra[bi] < rb[bj] ? ra[bi] : rb[bj];
        ra[bi] -= x;
        rb[bj] -= x;
        bas[e].i = (uint16_t)bi;
        bas[e].j = (uint16_t)bj;
        /* close the exhausted line; keep the last row or column open */
        if ((ra[bi] <= rb[bj] && rows > 1) || cols == 1)
            open[bi] = 0, rows--;
        else
            open[m + bj] = 0, cols--;
    }
}

/* Pivot cell (ei, ej) into the basis.  Returns the step length theta. */
static double pivot(mdpm_tp *w, uint32_t m, uint32_t ei, uint32_t ej, uint32_t gen)
{
    uint32_t *A = w->path_a, *B = w->path_b, na = 0, nb = 0, col = m + ej;
    /* the cycle: col -> ... -> lca -> ... -> ei, then the entering cell */
    for (uint32_t u = ei; u != NONE; u = w->par[u])
        w->stamp[u] = gen;
    uint32_t lca = col;
    while (w->stamp[lca] != gen) {
        B[nb++] = lca;
        lca = w->par[lca];
    }
    for (uint32_t u = ei; u != lca; u = w->par[u])
        A[na++] = u;
    /* edges by child node; along col->...->ei the signs run -, +, -, ... */
    double theta = INFINITY;
    uint32_t leave = NONE, len = nb + na;
    for (uint32_t p = 0; p < len; p += 2) {
        uint32_t v = p < nb ? B[p] : A[na - 1 - (p - nb)];
        if (w->flow[v] < theta || (w->flow[v] == theta && v < leave)) {
            theta = w->flow[v];
            leave = v;
        }
    }
    if (theta < 0)
        theta = 0;
    for (uint32_t p = 0; p < len; p++) {
        uint32_t v = p < nb ? B[p] : A[na - 1 - (p - nb)];
        w->flow[v] += (p % 2 ? theta : -theta);
    }
    /* Re-hang the subtree below the leaving edge from the entering cell:
     * reverse parent pointers from the entering end inside it up to leave. */
    int in_b = 0;
    for (uint32_t k = 0; k < nb; k++)
        if (B[k] == leave)
            in_b = 1;
    uint32_t s = in_b ? col : ei, t = in_b ? ei : col;
    mdpm_tp_cell carry_cell = {(uint16_t)ei, (uint16_t)ej};
    double carry_flow = theta;
    uint32_t prev = t, cur = s;
    for (;;) {
        uint32_t next = w->par[cur];
        mdpm_tp_cell sc = w->cell[cur];
        double sf = w->flow[cur];
        w->par[cur] = prev;
        w->cell[cur] = carry_cell;
        w->flow[cur] = carry_flow;
        carry_cell = sc;
        carry_flow = sf;
        if (cur == leave)
            break;
        prev = cur;
        cur = next;
    }
    return theta;
}

int mdpm__tp_solve(mdpm_tp *w, uint32_t m, uint32_t n, const double *a, const double *b,
                   mdpm_tp_cell *bas, int warm, double *out, uint32_t *pivots)
{
    if (m == 0 || n == 0 || m > w->max_m || n > w->max_n || m > 65535 || n > 65535)
        return MDPM_ERR_INVAL;
    uint32_t nodes = m + n;
    double cmax = 0;
    for (size_t k = 0; k < (size_t)m * n; k++)
        cmax = fabs(w->cost[k]) > cmax ? fabs(w->cost[k]) : cmax;
    double eps = 1e-13 * (cmax > 1 ? cmax : 1);

    if (!(warm && tree_from_order(w, m, n, bas))) {
        least_cost(w, m, n, a, b, bas);
        if (!tree_from_cells(w, m, n, bas))
            return MDPM_ERR_LP; /* cannot happen for a staircase */
    }
    tree_flows(w, m, n, a, b);
    uint32_t np = 0, degenerate = 0, cap = w->pivot_cap ? w->pivot_cap : 50u * nodes + 1000u, gen = 0;
    for (;;) {
        tree_duals(w, n, nodes);
        int bland = degenerate > nodes, found = 0;
        uint32_t ei = 0, ej = 0;
        double best = -eps;
        for (uint32_t i = 0; i < m && !(bland && found); i++) {
            const double *crow = w->cost + (size_t)i * n;
            double ui = w->dual[i];
            for (uint32_t j = 0; j < n; j++) {
                double r = crow[j] - ui - w->dual[m + j];
                if (r < best) {
                    best = r;
                    ei = i;
                    ej = j;
                    found = 1;
                    if (bland)
                        break;
                }
            }
        }
        if (!found)
            break;
        if (++np > cap)
            return MDPM_ERR_LP;
        /* stamps: a fresh generation per pivot; reorder() clears them */
        if (++gen == 0) {
            memset(w->stamp, 0, nodes * sizeof *w->stamp);
            gen = 1;
        }
        double theta = pivot(w, m, ei, ej, gen + 0x80000000u);
        degenerate = theta == 0 ? degenerate + 1 : 0;
        reorder(w, nodes);
    }
    double z = 0;
    for (uint32_t k = 1; k < nodes; k++) {
        uint32_t v = w->order[k];
        z += w->flow[v] * cell_cost(w, n, w->cell[v]);
        bas[k - 1] = w->cell[v];
    }
    *out = z;
    if (pivots)
        *pivots = np;
    return MDPM_OK;
}
