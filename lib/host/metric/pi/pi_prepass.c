/* SPDX-License-Identifier: MIT */
/*
 * pi_prepass.c -- the solver's checks before its first pass: prepass_*
 * (whether d0 is a metric is the front door's test, compile.c).
 */
#include "metric/pi/pi_int.h"


/*
 * gamma = 1 (the undiscounted distance of Tang and van Breugel's setting):
 * d(x,y) = c(x,y) + K_d(P(x), P(y)) accumulates the immediate term along
 * the coupled walk until it reaches the diagonal, where d = 0: a stochastic
 * shortest path in which the coupling is the control.  Accepted when:
 * - one action (a Markov chain; several would make the Hausdorff max a game
 *   of unbounded length);
 * - c(x,y) > 0 for x != y: c_g > 0 and d0 > 0 off the diagonal.  Then a
 *   coupling that does not reach the diagonal almost surely costs infinitely
 *   much, the fixed point is unique, and with zero-cost pairs it need not
 *   be (two states that loop forever at distance 0 apart: any d is a fixed
 *   point);
 * - every pair reaches the diagonal in the product graph (u, v) for u in
 *   supp P(x), v in supp P(y): every coupling's support lies in it, so a
 *   pair that cannot reach the diagonal there is at distance infinity (the
 *   graph pre-pass; Tang and van Breugel find their distance-1 pairs so),
 *   and when every pair can, the product coupling reaches it almost surely
 *   and d is finite.
 * The pre-pass is a backward search from the diagonal over predecessor
 * lists.
 */
static int prepass_undiscounted_ok(pi_c *c)
{
    mdpm_ctx *ctx = c->ctx;
    uint32_t n = c->n;
    if (c->na != 1) {
        mdpm__diag(ctx, "", 0, 0,
                   "gamma = 1 needs a model with one action (a Markov chain): with several the "
                   "distance need not be finite; use gamma < 1");
        return MDPM_ERR_INVAL;
    }
    int pos = c->cg > 0;
    for (size_t k = 0; pos && k < (size_t)n * (n - 1) / 2; k++)
        pos = c->d0[k] > 0;
    if (!pos) {
        mdpm__diag(ctx, "", 0, 0,
                   "gamma = 1 needs --ground-weight > 0 and a ground distance > 0 between distinct "
                   "states (the default weight 1 - gamma is 0): without a cost on every step the "
                   "fixed point is not unique");
        return MDPM_ERR_INVAL;
    }
    size_t npairs = (size_t)n * (n - 1) / 2;
    mdpm_arena a;
    mdpm__arena_init(&a, ctx);
    uint32_t *off = mdpm__arena_array(&a, (size_t)n + 1, sizeof(uint32_t)), *pred = NULL;
    uint8_t *good = mdpm__arena_array(&a, npairs ? npairs : 1, 1);
    uint32_t *queue = mdpm__arena_array(&a, npairs ? 2 * npairs : 2, sizeof(uint32_t));
    size_t edges = 0;
    for (uint32_t x = 0; x < n; x++)
        edges += c->dist[x].len;
    if (off)
        pred = mdpm__arena_array(&a, edges ? edges : 1, sizeof(uint32_t));
    if (!off || !good || !queue || !pred) {
        mdpm__arena_release(&a);
        mdpm__diag(ctx, "", 0, 0, "out of memory for the gamma = 1 pre-pass");
        return MDPM_ERR_NOMEM;
    }
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t s = 0; s < c->dist[x].len; s++)
            off[c->dist[x].idx[s] + 1]++;
    for (uint32_t v = 0; v < n; v++)
        off[v + 1] += off[v];
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t s = 0; s < c->dist[x].len; s++)
            pred[off[c->dist[x].idx[s]]++] = x;
    for (uint32_t v = n; v > 0; v--)
        off[v] = off[v - 1];
    off[0] = 0;
    /* seeds: pairs with a common successor (they step onto the diagonal) */
    size_t head = 0, tail = 0;
    int rc = MDPM_OK;
    for (uint32_t u = 0; u < n && !rc; u++) {
        uint64_t deg = off[u + 1] - off[u];
        rc = mdpm__report_work(c->rep, deg * deg + 1); /* set-up: cancellable */
        for (uint32_t s = off[u]; s < off[u + 1]; s++)
            for (uint32_t t = s + 1; t < off[u + 1]; t++) {
                uint32_t x = pred[s], y = pred[t];
                if (x == y)
                    continue;
                size_t k = x < y ? sp_index(n, x, y) : sp_index(n, y, x);
                if (!good[k])
                    good[k] = 1, queue[2 * tail] = x, queue[2 * tail + 1] = y, tail++;
            }
    }
    while (head < tail && !rc) {
        uint32_t u = queue[2 * head], v = queue[2 * head + 1];
        head++;
        rc = mdpm__report_work(c->rep, (uint64_t)(off[u + 1] - off[u]) * (off[v + 1] - off[v]) + 1);
        for (uint32_t s = off[u]; s < off[u + 1]; s++)
            for (uint32_t t = off[v]; t < off[v + 1]; t++) {
                uint32_t x = pred[s], y = pred[t];
                if (x == y)
                    continue;
                size_t k = x < y ? sp_index(n, x, y) : sp_index(n, y, x);
                if (!good[k])
                    good[k] = 1, queue[2 * tail] = x, queue[2 * tail + 1] = y, tail++;
            }
    }
    if (!rc && tail < npairs) {
        uint32_t bx = 0, by = 1;
        for (uint32_t x = 0; x < n && rc == MDPM_OK; x++)
            for (uint32_t y = x + 1; y < n; y++)
                if (!good[sp_index(n, x, y)]) {
                    bx = x, by = y, rc = MDPM_ERR_INVAL;
                    break;
                }
        char sx[64], sy[64];
        const char *nx = c->m->state_names ? c->m->state_names[bx] : (snprintf(sx, sizeof sx, "%u", bx), sx);
        const char *ny = c->m->state_names ? c->m->state_names[by] : (snprintf(sy, sizeof sy, "%u", by), sy);
        mdpm__diag(ctx, "", 0, 0,
                   "gamma = 1: %zu state pairs, among them %s and %s, are at infinite distance "
                   "(no coupling of their walks ever meets); use gamma < 1",
                   npairs - tail, nx, ny);
    }
    mdpm__arena_release(&a);
    return rc;
}
