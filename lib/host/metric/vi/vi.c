/* SPDX-License-Identifier: MIT */
/*
 * vi.c -- the value-iteration wing (solvers reference and fast): its
 * set-up, the iteration driver, a part's sync: mdpm__vi_run(), vi_*.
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
 * The front door (compile.c) has resolved the options and made the result;
 * the rest of the wing is in the files vi_int.h lists.
 */
#include "metric/vi/vi_int.h"

/* bytes per LP the fast path always allocates: class, basis flag, last K
 * (double), its iteration (u32), basis offset (u16; lpterm.c) */
#define VI_LP_BYTES (1 + 1 + 8 + 4 + 2)

/* A part's rows of dn (upper triangle) into the state triangle t, the
 * driver's sync, and every row back into dn (both triangles); change and
 * the sample counts become the maxima and sums over all parts. */
static int vi_part_sync(compiler *c, double *t, double *dn, uint32_t it, double *change, uint64_t *kept,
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

/* The problem the front door resolved, copied into the wing's compiler. */
static void vi_copy_problem(compiler *c, mdpm_problem *pb)
{
    const mdpm_compile_opts *o = pb->o;
    memset(c, 0, sizeof *c);
    c->ctx = pb->ctx;
    c->m = pb->m;
    c->o = o;
    c->n = pb->n;
    c->na = pb->na;
    c->N = pb->N;
    c->gamma = pb->gamma;
    c->cg = pb->cg;
    c->cr = pb->cr;
    c->fast = o->solver == MDPM_SOLVER_FAST;
    c->threads = pb->threads;
    c->pool = &pb->pool;
    c->rep = &pb->rep;
    c->prog = &pb->rep.prog;
    c->part = pb->part;
    c->x0 = pb->x0, c->x1 = pb->x1;
    c->k0 = pb->k0, c->nlp = pb->nlp, c->sp0 = pb->sp0, c->nsp = pb->nsp;
    c->dist = pb->dist;
    c->maxlen = pb->maxlen;
}

/* A compile that cannot fit under the context's limit says so now, not
 * after minutes of set-up: d, d_next, d0, and per LP of the fast path its
 * class, basis flag, last K and its iteration and basis offset (a lower
 * bound of what follows: the bases, closed forms and anchors come on top). */
static int vi_fits(const compiler *c, size_t nn)
{
    mdpm_ctx *ctx = c->ctx;
    if (ctx->limit) {
        double least = 3.0 * (double)nn * sizeof(double) + (c->fast ? (double)c->nlp * VI_LP_BYTES : 0.0);
        if ((double)ctx->used + least > (double)ctx->limit) {
            mdpm__diag(ctx, "", 0, 0,
                       "not enough memory: the compile needs at least %.3g GiB more than the %.3g GiB it holds, "
                       "and its limit is %.3g GiB",
                       least / 1073741824.0, ctx->used / 1073741824.0, ctx->limit / 1073741824.0);
            return MDPM_ERR_NOMEM;
        }
    }
    return MDPM_OK;
}

/* Each thread's scratch, from the set-up's arena (MDPM_ERR_NOMEM). */
static int vi_workers(compiler *c, mdpm_arena *arena, uint32_t maxlen)
{
    for (unsigned t = 0; t < c->threads; t++) {
        worker *w = &c->w[t];
        w->c = c;
        mdpm__lp_init(&w->lp, c->ctx);
        w->dbuf = mdpm__arena_array(arena, (size_t)c->na * c->na, sizeof(double));
        w->wa = mdpm__arena_array(arena, 2 * (size_t)maxlen, sizeof(double));
        w->ia = mdpm__arena_array(arena, 2 * (size_t)maxlen, sizeof(uint32_t));
        w->cells = mdpm__arena_array(arena, 2 * (size_t)maxlen, sizeof(mdpm_tp_cell));
        w->lo = mdpm__arena_array(arena, 2 * (size_t)c->na * c->na, sizeof(double));
        w->exact = mdpm__arena_array(arena, (size_t)c->na * c->na, 1);
        w->mark = mdpm__arena_array(arena, (size_t)c->na * c->na, 1);
        w->line = mdpm__arena_array(arena, c->na, sizeof(uint32_t));
        w->code = mdpm__arena_array(arena, (size_t)c->na * c->na, sizeof(uint32_t));
        if (!w->dbuf || !w->wa || !w->ia || !w->cells || !w->lo || !w->exact || !w->mark || !w->line ||
            !w->code)
            return MDPM_ERR_NOMEM;
        w->hi = w->lo + (size_t)c->na * c->na;
        w->wb = w->wa + maxlen;
        w->ib = w->ia + maxlen;
        if (c->fast && mdpm__tp_init(&w->tp, c->ctx, maxlen, maxlen))
            return MDPM_ERR_NOMEM;
        if (mdpm__lp_reserve(&w->lp, maxlen))
            return MDPM_ERR_NOMEM;
    }
    return MDPM_OK;
}

/* Before the final pass: what only the iterations used goes (the bounds,
 * the anchors, the program store), so that D can take its place; bases of
 * iteration 1 are not warm starts (term_transport()). */
static void vi_iterations_done(compiler *c, mdpm_arena *iter_ar)
{
    if (c->term.kiter) /* term_transport() starts warm only from bases of iteration 2 on */
        for (size_t k = 0; k < c->nlp; k++)
            if (c->term.kiter[k] <= 1)
                c->term.basis_ok[k] = 0;
    c->term.klast = NULL;
    c->term.kiter = NULL;
    c->cum = NULL;
    memset(&c->anc, 0, sizeof c->anc);
    mdpm__free(c->ctx, c->pstore.buf, c->pstore.cap);
    memset(&c->pstore, 0, sizeof c->pstore);
    mdpm__arena_release(iter_ar);
}

/* The wing's part of the result: the iteration count, the last change,
 * convergence and every thread's counters. */
static void vi_result(const compiler *c, mdpm_metric *mt, uint32_t it, double change, int converged)
{
    mt->iterations = it;
    mt->last_change = change;
    mt->converged = converged;
    for (unsigned t = 0; t < c->threads; t++) {
        mt->lps_solved += c->w[t].solved;
        mt->lps_skipped += c->w[t].skipped;
        mt->lps_warm += c->w[t].warm_hits;
        mt->lps_bounded += c->w[t].bounded;
        mt->pairs_anchored += c->w[t].anchored;
    }
}

/* --resume: the iterate and the iteration after the checkpoint's (a part
 * finds its own file); no checkpoint yet is a fresh start, one that exists
 * but is unusable an error rather than a start over. */
static int vi_resume(compiler *c, double *d, mdpm_metric *mt, uint32_t *first, double *change, double *prev_change)
{
    uint32_t done_it;
    const char *from = c->part ? ckpt_find(c) : c->o->checkpoint_path;
    int rc = from ? ckpt_load(c, from, d, &done_it, change) : MDPM_ERR_INVAL;
    if (rc == MDPM_OK) {
        *first = done_it + 1; /* checkpoints are only taken before convergence */
        mt->resumed_after = done_it;
        *prev_change = *change;
        c->prog->change = *change;
    } else if (rc != CKPT_MISSING) {
        return rc;
    }
    return MDPM_OK;
}

/* An iteration's times and rates (for the reporter's estimate) and the
 * progress it shows: the change and, below gamma 1, the bound. */
static void vi_iter_stats(compiler *c, double ts, double change, double prev_change)
{
    double took = mdpm__now() - ts;
    c->iter_time += took;
    c->iter_wall[2] = c->iter_wall[1], c->iter_wall[1] = c->iter_wall[0], c->iter_wall[0] = took;
    if (c->iter_count++ == 0)
        c->first_iter = took;
    if (prev_change > 0 && change > 0)
        c->prev_rate = c->rate, c->rate = change / prev_change;
    c->prog->change = change;
    c->prog->bound = c->gamma < 1.0 ? c->gamma / (1.0 - c->gamma) * change : -1;
}

/* d (n*n) into the result's upper triangle mt->d. */
static void vi_copy_d(const compiler *c, mdpm_metric *mt, const double *d)
{
    size_t k = 0;
    for (uint32_t x = 0; x < c->n; x++)
        for (uint32_t y = x + 1; y < c->n; y++)
            mt->d[k++] = d[(size_t)x * c->n + y];
}

/* The compile of state rows [pb->x0, pb->x1) (all of them but for a part). */
int mdpm__vi_run(mdpm_problem *pb, mdpm_metric *mt)
{
    mdpm_ctx *ctx = pb->ctx;
    const mdpm_compile_opts *o = pb->o;
    mdpm_part *part = pb->part;
    compiler c;
    vi_copy_problem(&c, pb);
    int rc = MDPM_OK;
    mdpm_arena *arena = &pb->wk, iter_ar; /* iter_ar: what only the iterations use */
    mdpm__arena_init(&iter_ar, ctx);
    size_t nn = (size_t)c.n * c.n;
    if ((rc = vi_fits(&c, nn)))
        return rc;
    double *d = mdpm__setup_array(c.rep, arena, nn, sizeof(double), &rc);
    double *dn = mdpm__setup_array(c.rep, arena, nn, sizeof(double), &rc);
    c.d0 = mdpm__setup_array(c.rep, arena, nn, sizeof(double), &rc);
    if (rc == MDPM_ERR_INTERRUPTED)
        goto fail;
    c.w = mdpm__arena_array(arena, c.threads, sizeof(worker));
    if (!d || !dn || !c.d0 || !c.w)
        goto nomem;
    if (vi_workers(&c, arena, pb->maxlen))
        goto nomem;
    if ((rc = mdpm__problem_ground(pb, c.d0)))
        goto fail;
    c.reduce = pb->reduce; /* the fast solver's row only, and d0 a metric */
    if (c.fast) {
        /* the cumulative changes, for the bounds (anchor.c) */
        c.cum_cap = o->max_iter < (1u << 20) ? o->max_iter + 1 : (1u << 20);
        c.cum = mdpm__arena_array(&iter_ar, (size_t)c.cum_cap + 1, sizeof(double));
        if (!c.cum)
            goto nomem;
        if ((rc = term_plan(&c, arena, &iter_ar)) || (rc = anc_plan(&c, &iter_ar)) || (rc = pstore_plan(&c, &iter_ar))) {
            if (rc == MDPM_ERR_NOMEM)
                goto nomem;
            goto fail; /* cancelled */
        }
    }
    memcpy(d, c.d0, nn * sizeof(double));
    mdpm__pool_bind(c.pool, pass_thread, pass_thread_exit, &c);
    c.rep->fill = pass_fill;
    c.rep->ud = &c;
    c.prog->change = -1;
    c.prog->bound = -1;

    double change = 0.0, prev_change = -1;
    double slack_factor = c.gamma < 1 ? dmin(ANC_SLACK, ANC_MARGIN * c.gamma / (1 - c.gamma)) : ANC_SLACK;
    int converged = 0;
    uint32_t it, first = 1;
    if (o->checkpoint_path && o->resume && !(part && part->resume_iter == 0) &&
        (rc = vi_resume(&c, d, mt, &first, &change, &prev_change)))
        goto fail;
    mdpm__report_setup_end(c.rep);
    for (it = first; it <= o->max_iter && !converged; it++) {
        double ts = mdpm__now();
        c.prog->iteration = it;
        c.iter = it;
        c.anc_slack = it > 1 && prev_change > 0 ? slack_factor * c.gamma * prev_change : 0;
        c.prog->pairs_total = c.nsp;
        c.d = d;
        c.dn = dn;
        for (uint32_t x = 0; x < c.n; x++)
            dn[(size_t)x * c.n + x] = 0.0;
        if ((rc = pass_run(&c)))
            goto fail;
        uint64_t kept, seen;
        pstore_collect(&c, &kept, &seen);
        change = 0;
        for (unsigned t = 0; t < c.threads; t++)
            change = dmax(change, c.w[t].change);
        if (part) { /* mt->d: the exchange's buffer until the end */
            if ((rc = vi_part_sync(&c, mt->d, dn, it, &change, &kept, &seen)))
                goto fail;
        } else {
            for (uint32_t x = 0; x < c.n; x++)
                for (uint32_t y = x + 1; y < c.n; y++)
                    dn[(size_t)y * c.n + x] = dn[(size_t)x * c.n + y];
        }
        pstore_fold(&c, kept, seen);
        if (c.cum && it <= c.cum_cap)
            c.cum[it] = c.cum[it - 1] + change;
        double *t = d;
        d = dn;
        dn = t;
        vi_iter_stats(&c, ts, change, prev_change);
        prev_change = change;
        if ((rc = pass_report(&c, 1)))
            goto fail;
        if (o->on_iterate && o->on_iterate(o->on_iterate_ud, it, dn, d)) {
            rc = MDPM_ERR_INTERRUPTED;
            goto fail;
        }
        if (change <= c.prog->threshold) {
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

    /* Final pass: D = delta_{d_N} over every pair of state-action pairs.
     * It reads the stored bases and closed forms, never the bounds, the
     * anchors or the program store: those go first, and D takes their
     * place (8 of about 21 bytes per LP; a 64x64 slippery grid peaks 1 GB
     * lower). */
    vi_iterations_done(&c, &iter_ar);
    if ((rc = mdpm__problem_alloc_D(pb, mt)))
        goto fail;
    for (unsigned t = 0; t < c.threads; t++)
        c.solved_iters += c.w[t].solved;
    c.final_pass = c.prog->final_pass = 1;
    c.iter = it + 1;
    c.prog->iteration = it + 1;
    c.prog->pairs_total = c.nlp;
    c.d = d;
    c.D = mt->D;
    if ((rc = pass_run(&c)))
        goto fail;
    vi_copy_d(&c, mt, d);
    if ((rc = pass_report(&c, 1)))
        goto fail;

    vi_result(&c, mt, it, change, converged);
    rc = MDPM_OK;
    goto done;

nomem:
    rc = mdpm__compile_nomem(ctx, "the metric", c.n, c.na);
fail:
done:
    mdpm__pool_stop(c.pool); /* the workers' GLPK parts go with them */
    if (c.w)
        for (unsigned t = 0; t < c.threads; t++) {
            if (c.w[t].c) {
                mdpm__lp_fini(&c.w[t].lp); /* GLPK parts of t > 0 went with their threads */
                mdpm__tp_fini(&c.w[t].tp);
            }
        }
    mdpm__free(ctx, c.pstore.buf, c.pstore.cap);
    mdpm__arena_release(&iter_ar);
    c.rep->fill = NULL; /* c goes out of scope */
    return rc;
}
