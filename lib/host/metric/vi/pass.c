/* SPDX-License-Identifier: MIT */
/*
 * pass.c -- value iteration's passes over the work units, on the caller's
 * thread and the workers of the shared pool (pool.c): pass_*.
 *
 * Work is split into chunks handed out under the pool's lock, so threads
 * balance themselves.  Every result is a pure function of its own LP (and, on the
 * fast path, of that LP's own stored basis), and the sup-norm change is a
 * max, so the output is bit-identical for every thread count.
 */
#include "metric/vi/vi_int.h"

static void pass_lock(compiler *c) { mdpm__pool_lock(c->pool); }
static void pass_unlock(compiler *c) { mdpm__pool_unlock(c->pool); }

/* The reporter's fill (mdpm__report()): the pass's counts and an estimate
 * of the time left.  Called from the main thread only. */
MDPM_CF void pass_fill(void *ud, mdpm_progress *p)
{
    compiler *c = ud;
    (void)p; /* c->prog */
    pass_lock(c);
    c->prog->pairs_done = c->pass.done;
    c->prog->lps_solved = c->prog->lps_skipped = 0;
    for (unsigned t = 0; t < c->threads; t++) {
        c->prog->lps_solved += c->w[t].pub_solved;
        c->prog->lps_skipped += c->w[t].pub_skipped;
    }
    pass_unlock(c);
    /* The estimate, only once it can be honest: iterations cost less and
     * less as bounds and anchors take over (an 80x8 random model: 5 s for
     * each of the first two, 0.05 s from the sixth on), so an average of
     * the first ones, times the iterations the contraction still needs,
     * said ten minutes for an 18 s compile.  Unknown (-1) until three
     * successive iterations cost within a factor 1.25 of each other and
     * the change has shrunk at a steady rate twice; then the last
     * iteration's time per iteration left, and for the final pass (every
     * LP, from its kept basis) the iterations' time per LP solved. */
    c->prog->remaining = -1;
    const double *t = c->iter_wall;
    double tmin = fmin(t[0], fmin(t[1], t[2])), tmax = fmax(t[0], fmax(t[1], t[2]));
    int steady = c->iter_count >= 3 && tmax <= 1.25 * tmin &&
                 c->rate > 0 && c->rate < 1 && c->prev_rate > 0 && c->prev_rate < 1 &&
                 fabs(c->rate - c->prev_rate) <= 0.25 * c->rate;
    if (c->prog->final_pass && c->iter_count > 0)
        steady = 1; /* the final pass: its own progress */
    if (!steady)
        return;
    double left_iters = 0;
    if (!c->prog->final_pass && c->prog->change > c->prog->threshold && c->prog->change > 0) {
        left_iters = ceil(log(c->prog->threshold / c->prog->change) / log(c->rate));
        if (left_iters > (double)c->o->max_iter - c->iter_count)
            left_iters = (double)c->o->max_iter - c->iter_count;
    }
    double frac = c->prog->pairs_total ? (double)c->prog->pairs_done / c->prog->pairs_total : 0;
    uint64_t solved = c->prog->final_pass ? c->solved_iters : c->prog->lps_solved;
    double final = solved ? c->iter_time / (double)solved * (double)c->nlp : c->first_iter;
    double rem = c->prog->final_pass ? final * (1 - frac) : t[0] * (left_iters - frac) + final;
    c->prog->remaining = rem > 0 ? rem : 0;
}

/* Throttled progress callback; MDPM_ERR_INTERRUPTED on cancel. */
MDPM_CF int pass_report(compiler *c, int force)
{
    return mdpm__report(c->rep, force);
}

/* Hand out the next chunk [*lo, *hi) of work units; 0 when done or stopped. */
static int pass_grab(compiler *c, worker *w, uint64_t chunk, uint64_t finished, uint64_t *lo, uint64_t *hi)
{
    pass_lock(c);
    c->pass.done += finished;
    w->pub_solved = w->solved; /* for pass_fill(), which reads them under the lock */
    w->pub_skipped = w->skipped;
    int more = !c->pass.stop && c->pass.next < c->pass.total;
    if (more) {
        *lo = c->pass.next;
        *hi = c->pass.next + chunk < c->pass.total ? c->pass.next + chunk : c->pass.total;
        c->pass.next = *hi;
    }
    pass_unlock(c);
    return more;
}

/* Iteration unit u: state x's row (all y > x), written to the upper
 * triangle of dn only (the caller mirrors it: two threads on neighbouring
 * rows would share the cache lines of the lower one).  Final-pass unit: pair
 * i's row (all j > i).  Rows keep each chunk's memory writes together. */
static void pass_unit(compiler *c, worker *w, uint64_t u)
{
    uint32_t n = c->n, na = c->na;
    if (!c->final_pass && c->term.klast && c->iter <= c->cum_cap) {
        anc_row(c, w, (uint32_t)u, c->pass.pstore_done);
    } else if (!c->final_pass) {
        uint32_t x = (uint32_t)u;
        for (uint32_t y = x + 1; y < n; y++) {
            for (uint32_t a = 0; a < na; a++)
                for (uint32_t b = 0; b < na; b++)
                    if (term_delta(c, w, x * na + a, y * na + b, SIZE_MAX, c->d, &w->dbuf[a * na + b]))
                        return;
            /* Hausdorff distance between {x}xA and {y}xA under delta. */
            double h = 0.0;
            for (uint32_t a = 0; a < na; a++) {
                double mn = INFINITY;
                for (uint32_t b = 0; b < na; b++)
                    mn = dmin(mn, w->dbuf[a * na + b]);
                h = dmax(h, mn);
            }
            for (uint32_t b = 0; b < na; b++) {
                double mn = INFINITY;
                for (uint32_t a = 0; a < na; a++)
                    mn = dmin(mn, w->dbuf[a * na + b]);
                h = dmax(h, mn);
            }
            c->dn[(size_t)x * n + y] = h;
            w->change = dmax(w->change, fabs(h - c->d[(size_t)x * n + y]));
        }
    } else {
        uint32_t i = (uint32_t)u, N = c->N;
        double *row = c->D + (i + 1 < N ? lp_at(c, i, i + 1) : 0);
        for (uint32_t j = i + 1; j < N; j++)
            if (term_delta(c, w, i, j, lp_at(c, i, j), c->d, &row[j - i - 1]))
                return;
    }
}

static uint64_t pass_unit_weight(const compiler *c, uint64_t u)
{
    return c->final_pass ? c->N - 1 - u : c->n - 1 - u;
}

static void pass_work(compiler *c, worker *w, int main_thread)
{
    uint64_t lo, hi, finished = 0;
    while (pass_grab(c, w, 1, finished, &lo, &hi)) {
        finished = 0;
        for (uint64_t u = c->pass.unit0 + lo; u < c->pass.unit0 + hi; u++) {
            pass_unit(c, w, u);
            if (w->rc) {
                pass_lock(c);
                c->pass.stop = 1;
                pass_unlock(c);
                return;
            }
            finished += pass_unit_weight(c, u);
        }
        if (main_thread && pass_report(c, 0)) {
            pass_lock(c);
            c->pass.stop = 1;
            c->pass.done += finished;
            pass_unlock(c);
            w->rc = MDPM_ERR_INTERRUPTED;
            return;
        }
    }
}

/* Run one pass (an iteration or the final pass) on every worker. */
MDPM_CF int pass_run(compiler *c)
{
    c->pass.next = 0;
    c->pass.done = 0;
    c->pass.stop = 0;
    /* a part's units: its state rows, or their pairs' rows */
    c->pass.unit0 = c->final_pass ? (uint64_t)c->x0 * c->na : c->x0;
    c->pass.total = (c->final_pass ? (uint64_t)c->na : 1) * (c->x1 - c->x0);
    for (unsigned t = 0; t < c->threads; t++) {
        c->w[t].change = 0;
        c->w[t].rc = 0;
    }
    /* Workers only for passes of POOL_MIN_PASS or more: each pass rewrites
     * d, and a second core must fetch the lines the first one wrote (on the
     * clusters, with 2 threads, each of 89 passes of 0.1 ms took longer than
     * on one, and so did the 0.6 ms final pass).  The estimate is the last
     * iteration's time (single-thread equivalent), or for the first
     * iteration and the final pass the cold pass over every LP.  A pass
     * that builds the store or anchors its unanchored records does so once:
     * its time is not an estimate of the next one (on a slow moment of this
     * machine the clusters' anchoring pass took over 1 ms, and the next
     * passes went to the workers and the row path, at twice the time). */
    double est = c->final_pass || c->iter_count == 0 ? c->term.pass_work : c->pass.last_pass;
    int pool = c->threads > 1 && (!c->fast || est >= POOL_MIN_PASS);
    pstore_ran st = {0, 0};
    double start = mdpm__now();
    int skip = !pool && c->pstore.done && !c->final_pass && c->term.klast && c->iter <= c->cum_cap;
    c->pass.pstore_done = skip ? c->pstore.done : NULL;
    if (skip)
        st = pstore_run(c, &c->w[0]);
    if (pool)
        mdpm__pool_begin(c->pool);
    if (!st.all)
        pass_work(c, &c->w[0], 1);
    else if (pass_report(c, 0))
        c->w[0].rc = MDPM_ERR_INTERRUPTED;
    if (pool)
        mdpm__pool_wait(c->pool);
    if (!c->final_pass && !st.once) {
        double took = mdpm__now() - start;
        if (pool)
            took *= mdpm__pool_started(c->pool);
        c->pass.last_pass = took;
    }
    for (unsigned t = 0; t < c->threads; t++) {
        worker *w = &c->w[t];
        if (w->rc && w->rc != MDPM_ERR_INTERRUPTED) {
            const mdpm_model *m = c->m;
            uint32_t x = w->err_i / c->na, a = w->err_i % c->na, y = w->err_j / c->na,
                     b = w->err_j % c->na;
            char sx[32], sy[32], sa[32], sb[32];
#define NAME_OF(buf, names, k) (names ? names[k] : (snprintf(buf, sizeof buf, "%u", (unsigned)(k)), buf))
            mdpm__diag(c->ctx, "", 0, 0,
                       "Kantorovich LP for (%s,%s)-(%s,%s) failed: %s (GLPK rc %d, status %d)",
                       NAME_OF(sx, m->state_names, x), NAME_OF(sa, m->action_names, a),
                       NAME_OF(sy, m->state_names, y), NAME_OF(sb, m->action_names, b),
                       mdpm_strerror(w->rc), w->lp.last_glpk_rc, w->lp.last_status);
#undef NAME_OF
            return w->rc;
        }
    }
    for (unsigned t = 0; t < c->threads; t++)
        if (c->w[t].rc)
            return c->w[t].rc;
    return MDPM_OK;
}

/* A worker's share of each pass (mdpm__pool_bind()). */
MDPM_CF void pass_thread(void *ud, unsigned t)
{
    compiler *c = ud;
    pass_work(c, &c->w[t], 0);
}

/* A worker ends: GLPK objects live in its thread's environment, release
 * them here (the scratch arrays are context memory, freed by the caller). */
MDPM_CF void pass_thread_exit(void *ud, unsigned t)
{
    compiler *c = ud;
    mdpm__lp_release_glpk(&c->w[t].lp);
    mdpm__lp_thread_done();
}
