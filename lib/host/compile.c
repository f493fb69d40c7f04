/* SPDX-License-Identifier: MIT */
/*
 * compile.c -- the metric compiler: the fixed point of F (docs/metric.md).
 *
 * Two solvers for the Kantorovich terms, selected by opts.solver:
 * - reference: a fresh GLPK simplex solve for every LP in every iteration,
 *   except the cases whose answer is known without an LP (identical
 *   distributions: 0; two point masses: d(u,v)) and gamma = 0, where the
 *   term is multiplied by zero.  The ground truth.
 * - fast (default): transport only p - q (exact when d0 is a metric), closed
 *   forms prepared once (two point masses, one side a single point, two
 *   points each side), and otherwise the exact transportation simplex of
 *   transport.c warm-started from the LP's basis of the previous iteration;
 *   GLPK as the fallback.  In iterations, bounds and per-state-pair anchors
 *   skip what cannot decide a Hausdorff max-min.  Threads split the work.
 * docs/performance.md measures both.
 *
 * This file holds the options, the set-up, the iteration driver and the
 * result; the rest of the compiler is in the files compile_int.h lists.
 */
#include "compile_int.h"
#include "pi.h" /* --solver pi: a strategy of its own (pi.c) */

void mdpm_compile_opts_default(mdpm_compile_opts *o)
{
    memset(o, 0, sizeof *o);
    o->gamma = 0.9;
    o->ground_weight = NAN;
    o->reward_weight = 0.0;
    o->tol = 1e-6;
    o->max_iter = 1000;
    o->ground = MDPM_GROUND_HOPS;
    o->solver = MDPM_SOLVER_FAST;
    o->progress_interval = 0.1;
    o->checkpoint_every = 10;
}

static double ground_weight_of(const mdpm_compile_opts *o)
{
    return isnan(o->ground_weight) ? 1.0 - o->gamma : o->ground_weight;
}

int mdpm_compile_opts_check(mdpm_ctx *ctx, const mdpm_compile_opts *o)
{
    double cg = ground_weight_of(o);
    if (!(o->gamma >= 0.0 && o->gamma <= 1.0)) {
        mdpm__diag(ctx, "", 0, 0, "gamma must be in [0, 1], got %g", o->gamma);
        return MDPM_ERR_INVAL;
    }
    if (!(cg >= 0.0) || !isfinite(cg)) {
        mdpm__diag(ctx, "", 0, 0, "ground weight must be a finite number >= 0, got %g", cg);
        return MDPM_ERR_INVAL;
    }
    if (!(o->reward_weight >= 0.0) || !isfinite(o->reward_weight)) {
        mdpm__diag(ctx, "", 0, 0, "reward weight must be a finite number >= 0, got %g",
                   o->reward_weight);
        return MDPM_ERR_INVAL;
    }
    if (cg + o->reward_weight > 1.0 + 1e-12) {
        mdpm__diag(ctx, "", 0, 0, "ground weight + reward weight must not exceed 1, got %g + %g",
                   cg, o->reward_weight);
        return MDPM_ERR_INVAL;
    }
    if (!(o->tol >= 0.0) || !isfinite(o->tol)) {
        mdpm__diag(ctx, "", 0, 0, "tolerance must be a finite number >= 0, got %g", o->tol);
        return MDPM_ERR_INVAL;
    }
    if (o->ground != MDPM_GROUND_HOPS && o->ground != MDPM_GROUND_ZERO_ONE &&
        o->ground != MDPM_GROUND_FILE) {
        mdpm__diag(ctx, "", 0, 0, "unknown ground distance kind %d", o->ground);
        return MDPM_ERR_INVAL;
    }
    if (o->ground == MDPM_GROUND_FILE && !o->ground_matrix) {
        mdpm__diag(ctx, "", 0, 0, "ground kind 'file' needs a ground matrix");
        return MDPM_ERR_INVAL;
    }
    if (o->solver != MDPM_SOLVER_REFERENCE && o->solver != MDPM_SOLVER_FAST &&
        o->solver != MDPM_SOLVER_PI) {
        mdpm__diag(ctx, "", 0, 0, "unknown solver %d", o->solver);
        return MDPM_ERR_INVAL;
    }
    return MDPM_OK;
}

static void metric_release(mdpm_ctx *ctx, mdpm_metric *mt)
{
    mdpm_arena *a = mt->priv_;
    mdpm_arena copy = *a;
    mdpm__arena_release(&copy); /* the metric and its arena live in the arena */
    (void)ctx;
}

void mdpm_metric_free(mdpm_ctx *ctx, mdpm_metric *mt)
{
    if (mt)
        metric_release(ctx, mt);
}

/* A part's rows of dn (upper triangle) into the state triangle t, the
 * driver's sync, and every row back into dn (both triangles); change and
 * the sample counts become the maxima and sums over all parts. */
static int part_sync(compiler *c, double *t, double *dn, uint32_t it, double *change, uint64_t *kept,
                     uint64_t *seen)
{
    uint32_t n = c->n;
    mdpm_part_sync s = {it, t, c->sp0, c->nsp, *change, {*kept, *seen}};
    size_t k = c->sp0;
    for (uint32_t x = c->x0; x < c->x1; x++)
        for (uint32_t y = x + 1; y < n; y++)
            t[k++] = dn[(size_t)x * n + y];
    if (c->part->sync(c->part->ud, &s))
        return MDPM_ERR_INTERRUPTED;
    k = 0;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++, k++)
            dn[(size_t)x * n + y] = dn[(size_t)y * n + x] = t[k];
    *change = s.change;
    *kept = s.sums[0], *seen = s.sums[1];
    return MDPM_OK;
}

/* The compile of state rows [part->x0, part->x1), or of all of them
 * (part NULL: mdpm_compile()). */
static int compile_rows(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o, mdpm_part *part,
                        mdpm_metric **out)
{
    mdpm_compile_opts defaults;
    if (!o) {
        mdpm_compile_opts_default(&defaults);
        o = &defaults;
    }
    *out = NULL;
    int rc = mdpm_compile_opts_check(ctx, o);
    if (rc)
        return rc;
    if (o->solver == MDPM_SOLVER_PI && part) {
        /* policy iteration solves whole-model systems: no rows of its own */
        mdpm__diag(ctx, "", 0, 0, "the policy-iteration solver compiles whole models only, not parts");
        return MDPM_ERR_INVAL;
    }
    if (o->solver == MDPM_SOLVER_PI)
        return mdpm__compile_pi(ctx, m, o, out); /* pi.c */

    compiler c;
    memset(&c, 0, sizeof c);
    c.ctx = ctx;
    c.m = m;
    c.o = o;
    c.n = m->n_states;
    c.na = m->n_actions;
    c.gamma = o->gamma;
    c.cg = ground_weight_of(o);
    c.cr = o->reward_weight;
    c.fast = o->solver == MDPM_SOLVER_FAST;
    c.threads = o->threads ? o->threads : mdpm__default_threads();
#if !MDPM_HAVE_THREADS
    c.threads = 1;
#endif
    uint64_t N = (uint64_t)c.n * c.na;
    /* With the default count, tiny models start no workers (a compile of a
     * few milliseconds); results never depend on the count. */
    if (!o->threads && N * (N - 1) / 2 < POOL_TINY)
        c.threads = 1;
    if (N > 0xFFFFFFFFu || N * (N - 1) / 2 > 0xFFFFFFFFu / 4u) {
        mdpm__diag(ctx, "", 0, 0, "model too large: %u states x %u actions", c.n, c.na);
        return MDPM_ERR_LIMIT;
    }
    c.N = (uint32_t)N;
    c.part = part;
    c.x0 = part ? part->x0 : 0;
    c.x1 = part ? part->x1 : c.n;
    if (c.x0 > c.x1 || c.x1 > c.n) {
        mdpm__diag(ctx, "", 0, 0, "part rows %u..%u out of range (%u states)", c.x0, c.x1, c.n);
        return MDPM_ERR_INVAL;
    }
    c.k0 = mdpm_tri_row(c.N, (uint64_t)c.x0 * c.na);
    c.nlp = mdpm_tri_row(c.N, (uint64_t)c.x1 * c.na) - c.k0;
    c.sp0 = mdpm_tri_row(c.n, c.x0);
    c.nsp = mdpm_tri_row(c.n, c.x1) - c.sp0;
    if (part)
        part->pairs_first = c.k0, part->pairs_count = c.nlp;

    /* Everything, the result included, lives in one arena; the result's
     * arena header is copied into itself at the end. */
    mdpm_arena arena;
    mdpm__arena_init(&arena, ctx);
    size_t nn = (size_t)c.n * c.n;
    size_t ntri_s = (size_t)c.n * (c.n - 1) / 2;
    mdpm_metric *mt = mdpm__arena_alloc(&arena, sizeof *mt);
    mdpm_arena *self = mdpm__arena_alloc(&arena, sizeof *self);
    double *d = mdpm__arena_array(&arena, nn, sizeof(double));
    double *dn = mdpm__arena_array(&arena, nn, sizeof(double));
    c.d0 = mdpm__arena_array(&arena, nn, sizeof(double));
    c.dist = mdpm__arena_array(&arena, c.N, sizeof(mdpm_dist));
    c.w = mdpm__arena_array(&arena, c.threads, sizeof(worker));
    if (mt) {
        mt->d = mdpm__arena_array(&arena, ntri_s ? ntri_s : 1, sizeof(double));
        mt->D = mdpm__arena_array(&arena, c.nlp ? c.nlp : 1, sizeof(double)); /* the part's */
    }
    if (!mt || !self || !d || !dn || !c.d0 || !c.dist || !c.w || !mt->d || !mt->D)
        goto nomem;
    uint32_t maxlen;
    if ((rc = mdpm__dists_build(ctx, &arena, m->P, c.N, c.n, c.dist, &maxlen))) {
        if (rc == MDPM_ERR_NOMEM)
            goto nomem;
        mdpm__arena_release(&arena);
        return rc;
    }
    c.maxlen = maxlen;
    for (unsigned t = 0; t < c.threads; t++) {
        worker *w = &c.w[t];
        w->c = &c;
        mdpm__lp_init(&w->lp, ctx);
        w->dbuf = mdpm__arena_array(&arena, (size_t)c.na * c.na, sizeof(double));
        w->wa = mdpm__arena_array(&arena, 2 * (size_t)maxlen, sizeof(double));
        w->ia = mdpm__arena_array(&arena, 2 * (size_t)maxlen, sizeof(uint32_t));
        w->cells = mdpm__arena_array(&arena, 2 * (size_t)maxlen, sizeof(mdpm_tp_cell));
        w->lo = mdpm__arena_array(&arena, 2 * (size_t)c.na * c.na, sizeof(double));
        w->exact = mdpm__arena_array(&arena, (size_t)c.na * c.na, 1);
        w->mark = mdpm__arena_array(&arena, (size_t)c.na * c.na, 1);
        w->line = mdpm__arena_array(&arena, c.na, sizeof(uint32_t));
        w->code = mdpm__arena_array(&arena, (size_t)c.na * c.na, sizeof(uint32_t));
        if (!w->dbuf || !w->wa || !w->ia || !w->cells || !w->lo || !w->exact || !w->mark || !w->line ||
            !w->code)
            goto nomem;
        w->hi = w->lo + (size_t)c.na * c.na;
        w->wb = w->wa + maxlen;
        w->ib = w->ia + maxlen;
        if (c.fast && mdpm__tp_init(&w->tp, ctx, maxlen, maxlen))
            goto nomem;
        if (mdpm__lp_reserve(&w->lp, maxlen))
            goto nomem;
    }
    if (o->ground == MDPM_GROUND_FILE) {
        memcpy(c.d0, o->ground_matrix, nn * sizeof(double));
    } else if ((rc = mdpm_ground_compute(ctx, m, o->ground, c.d0))) {
        goto fail;
    }
    c.reduce = c.fast && term_is_metric(c.d0, c.n);
    if (c.fast) {
        /* the cumulative changes, for the bounds (anchor.c) */
        c.cum_cap = o->max_iter < (1u << 20) ? o->max_iter + 1 : (1u << 20);
        c.cum = mdpm__arena_array(&arena, (size_t)c.cum_cap + 1, sizeof(double));
        if (!c.cum || (rc = term_plan(&c, &arena)) || (rc = anc_plan(&c, &arena)) ||
            (rc = store_plan(&c, &arena)))
            goto nomem;
    }
    memcpy(d, c.d0, nn * sizeof(double));
    pool_start(&c);

    c.prog.threshold = c.gamma < 1.0 ? (c.gamma > 0 ? o->tol * (1.0 - c.gamma) / c.gamma : INFINITY)
                                     : o->tol;
    c.prog.change = -1;
    c.prog.bound = -1;
    c.t0 = c.pool.last_report = mdpm__now();

    double change = 0.0, prev_change = -1;
    double slack_factor = c.gamma < 1 ? dmin(ANC_SLACK, ANC_MARGIN * c.gamma / (1 - c.gamma)) : ANC_SLACK;
    int converged = 0;
    uint32_t it, first = 1;
    if (o->checkpoint_path && o->resume && !(part && part->resume_iter == 0)) {
        uint32_t done_it;
        const char *from = part ? ckpt_find(&c) : o->checkpoint_path;
        rc = from ? ckpt_load(&c, from, d, &done_it, &change) : MDPM_ERR_INVAL;
        if (rc == MDPM_OK) {
            first = done_it + 1; /* checkpoints are only taken before convergence */
            prev_change = change;
            c.prog.change = change;
        } else if (rc != CKPT_MISSING) {
            goto fail; /* exists but unusable: say so rather than start over */
        }
        rc = MDPM_OK;
    }
    for (it = first; it <= o->max_iter && !converged; it++) {
        double ts = mdpm__now();
        c.prog.iteration = it;
        c.iter = it;
        c.anc_slack = it > 1 && prev_change > 0 ? slack_factor * c.gamma * prev_change : 0;
        c.prog.pairs_total = c.nsp;
        c.d = d;
        c.dn = dn;
        for (uint32_t x = 0; x < c.n; x++)
            dn[(size_t)x * c.n + x] = 0.0;
        if ((rc = pool_pass(&c)))
            goto fail;
        uint64_t kept, seen;
        store_collect(&c, &kept, &seen);
        change = 0;
        for (unsigned t = 0; t < c.threads; t++)
            change = dmax(change, c.w[t].change);
        if (part) { /* mt->d: the exchange's buffer until the end */
            if ((rc = part_sync(&c, mt->d, dn, it, &change, &kept, &seen)))
                goto fail;
        } else {
            for (uint32_t x = 0; x < c.n; x++)
                for (uint32_t y = x + 1; y < c.n; y++)
                    dn[(size_t)y * c.n + x] = dn[(size_t)x * c.n + y];
        }
        store_fold(&c, kept, seen);
        if (c.cum && it <= c.cum_cap)
            c.cum[it] = c.cum[it - 1] + change;
        double *t = d;
        d = dn;
        dn = t;
        c.iter_time += mdpm__now() - ts;
        c.iter_count++;
        if (prev_change > 0 && change > 0)
            c.rate = change / prev_change;
        prev_change = change;
        c.prog.change = change;
        c.prog.bound = c.gamma < 1.0 ? c.gamma / (1.0 - c.gamma) * change : -1;
        if ((rc = pool_report(&c, 1)))
            goto fail;
        if (o->on_iterate && o->on_iterate(o->on_iterate_ud, it, dn, d)) {
            rc = MDPM_ERR_INTERRUPTED;
            goto fail;
        }
        if (change <= c.prog.threshold) {
            converged = 1;
            break;
        }
        if (o->checkpoint_path && o->checkpoint_every && it % o->checkpoint_every == 0) {
            /* a part alternates between its two files (mdpm_part.h) */
            int alt = part && part->checkpoint_alt && (it / o->checkpoint_every) % 2;
            if ((rc = ckpt_save(&c, alt ? part->checkpoint_alt : o->checkpoint_path, d, it, change)))
                goto fail;
        }
    }
    if (it > o->max_iter)
        it = o->max_iter; /* 0 when asked for no iteration: D = delta_{d0} */

    /* Final pass: D = delta_{d_N} over every pair of state-action pairs. */
    c.final_pass = c.prog.final_pass = 1;
    c.iter = it + 1;
    c.prog.iteration = it + 1;
    c.prog.pairs_total = c.nlp;
    c.d = d;
    c.D = mt->D;
    if ((rc = pool_pass(&c)))
        goto fail;
    {
        size_t k = 0;
        for (uint32_t x = 0; x < c.n; x++)
            for (uint32_t y = x + 1; y < c.n; y++)
                mt->d[k++] = d[(size_t)x * c.n + y];
    }
    if ((rc = pool_report(&c, 1)))
        goto fail;

    mt->n_states = c.n;
    mt->n_actions = c.na;
    mt->gamma = c.gamma;
    mt->ground_weight = c.cg;
    mt->reward_weight = c.cr;
    mt->tol = o->tol;
    mt->ground = o->ground;
    mt->iterations = it;
    mt->last_change = change;
    mt->bound_valid = c.gamma < 1.0 && it > 0;
    mt->bound = mt->bound_valid ? c.gamma / (1.0 - c.gamma) * change : 0.0;
    mt->converged = converged;
    mt->model_hash = m->source_hash;
    mt->threads = c.threads;
    for (unsigned t = 0; t < c.threads; t++) {
        mt->lps_solved += c.w[t].solved;
        mt->lps_skipped += c.w[t].skipped;
        mt->lps_warm += c.w[t].warm_hits;
        mt->lps_bounded += c.w[t].bounded;
        mt->pairs_anchored += c.w[t].anchored;
    }
    rc = MDPM_OK;
    goto done;

nomem:
    mdpm__diag(ctx, "", 0, 0, "out of memory for the metric of %u states x %u actions", c.n, c.na);
    rc = MDPM_ERR_NOMEM;
fail:
done:
    pool_end(&c);
    if (c.w)
        for (unsigned t = 0; t < c.threads; t++) {
            if (c.w[t].c) {
                mdpm__lp_fini(&c.w[t].lp); /* GLPK parts of t > 0 went with their threads */
                mdpm__tp_fini(&c.w[t].tp);
            }
        }
    mdpm__free(ctx, c.store.buf, c.store.cap);
    if (rc) {
        mdpm__arena_release(&arena);
        return rc;
    }
    *self = arena;
    mt->priv_ = self;
    *out = mt;
    return MDPM_OK;
}

int mdpm_compile(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o, mdpm_metric **out)
{
    return compile_rows(ctx, m, o, NULL, out);
}

int mdpm_compile_part(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o, mdpm_part *part,
                      mdpm_metric **out)
{
    if (!part->sync) {
        *out = NULL;
        mdpm__diag(ctx, "", 0, 0, "a part needs a sync callback");
        return MDPM_ERR_INVAL;
    }
    return compile_rows(ctx, m, o, part, out);
}

double mdpm_metric_state(const mdpm_metric *mt, uint32_t x, uint32_t y)
{
    if (x == y)
        return 0.0;
    if (x > y) {
        uint32_t t = x;
        x = y;
        y = t;
    }
    return mt->d[mdpm_tri_index(mt->n_states, x, y)];
}

double mdpm_metric_pair(const mdpm_metric *mt, uint32_t i, uint32_t j)
{
    if (i == j)
        return 0.0;
    if (i > j) {
        uint32_t t = i;
        i = j;
        j = t;
    }
    return mt->D[mdpm_tri_index(mt->n_states * mt->n_actions, i, j)];
}
