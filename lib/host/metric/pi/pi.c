/* SPDX-License-Identifier: MIT */
/*
 * pi.c -- the fixed point of F (docs/metric.md) by policy iteration: the
 * driver (its rooms: pi_int.h).
 *
 * F(d)(x,y) is a max (the Hausdorff lines) of mins (the entries of a line,
 * and inside each entry the Kantorovich LP: a min over couplings) of
 * functions linear in d.  A policy fixes every choice: for each state pair
 * the entry (a,b) that decides the max-min, and for each entry an optimal
 * coupling (the transport basis the simplex ends in).  Under a policy, d is
 * the solution of the linear system
 *
 *     d(x,y) = c(x,y) + gamma * sum_{u,v} coupling(u,v) d(u,v),
 *
 * with c = c_r |r(x,a) - r(y,b)| + c_g d0(x,y) of the chosen entry.  One
 * iteration here is a Bellman pass e = F(d) from the kept bases (it also
 * picks the next policy: the entries and couplings optimal for d) followed
 * by an evaluation of that policy, which becomes the next d.  Since F is a
 * gamma-contraction, the pass also gives the bound that the driver's value
 * iteration reports: ||e - d*|| <= gamma/(1-gamma) ||e - d||; the iteration
 * stops, as value iteration does, when ||e - d|| <= tol (1-gamma)/gamma,
 * and e is stored as d*.  So the answer carries the same guarantee whatever
 * the evaluation did; the evaluation only decides how few passes it takes.
 *
 * The evaluation: BiCGSTAB on (I - gamma M) d = c, matrix-free (each
 * product recomputes a row's coupling from its stored basis: no matrix is
 * held), started from e and solved only as far as the pass's residual
 * warrants (an inexact Newton step: policy iteration is Newton's method on
 * F).  Why a Krylov method, and why not Gauss-Seidel or elimination:
 * docs/performance.md.  For one action (min only) this is policy iteration
 * proper and converges in a handful of passes; with several actions the
 * Hausdorff max makes it a game, where switching both players' choices at
 * once can in principle cycle: a pass whose residual is not below the one
 * before it is followed by a plain value-iteration step (d = e), and after
 * PI_FAILS such passes the rest of the run is value iteration, which
 * contracts.
 *
 * The Kantorovich LPs transport (p - q)+ to (q - p)+ when d0 is a metric,
 * as the fast path does: that is the LP over the couplings that leave the
 * common mass in place, a subset of all couplings, so the operator is still
 * a gamma-contraction and its fixed point is still d* (a pseudometric,
 * where both LPs agree); evaluated policies need not be pseudometrics, and
 * need not be.
 *
 * Determinism: every value is a function of its own LP's stored basis and
 * of the shared iterate, threads split rows of state pairs, and the vector
 * operations and dot products of the evaluation run on the calling thread
 * in a fixed order: the output is bit-identical for every thread count.
 */
#include "metric/pi/pi_int.h"

/* The reporter's fill (mdpm__report()): LPs solved and closed so far. */
static void pi_fill(void *ud, mdpm_progress *p)
{
    const pi_c *c = ud;
    p->lps_solved = p->lps_skipped = 0;
    for (unsigned t = 0; t < c->threads; t++) {
        p->lps_solved += c->w[t].solved;
        p->lps_skipped += c->w[t].closed;
    }
}

/* A worker's share of each job (mdpm__pool_bind()). */
static void pi_thread(void *ud, unsigned t)
{
    pi_c *c = ud;
    jobs_work(c, &c->w[t], 0);
}

int mdpm__pi_run(mdpm_problem *pb, mdpm_metric *mt)
{
    mdpm_ctx *ctx = pb->ctx;
    const mdpm_model *m = pb->m;
    const mdpm_compile_opts *o = pb->o;
    pi_c c;
    memset(&c, 0, sizeof c);
    c.ctx = ctx;
    c.m = m;
    c.o = o;
    c.n = pb->n;
    c.na = pb->na;
    c.N = pb->N;
    c.gamma = pb->gamma;
    c.cg = pb->cg;
    c.cr = pb->cr;
    c.threads = pb->threads;
    c.pool = &pb->pool;
    c.rep = &pb->rep;
    c.prog = &pb->rep.prog;
    c.dist = pb->dist;
    c.maxlen = pb->maxlen;
    uint32_t maxlen = pb->maxlen;
    size_t ntri_s = (size_t)c.n * (c.n - 1) / 2, ntri_p = (size_t)c.N * (c.N - 1) / 2;
    int rc = MDPM_OK;
    size_t cp_len = 0;
    mdpm_arena *wk = &pb->wk; /* the working state (the front door releases it) */
    c.w = mdpm__arena_array(wk, c.threads, sizeof(pw));
    c.d0 = mdpm__setup_array(c.rep, wk, ntri_s ? ntri_s : 1, sizeof(double), &rc);
    if (rc == MDPM_ERR_INTERRUPTED)
        goto fail;
    if (!c.w || !c.d0)
        goto nomem;
    {
        /* d0 as a triangle: the n*n matrix only while it is computed */
        size_t nn = (size_t)c.n * c.n;
        double *full = mdpm__alloc(ctx, mdpm__mul(nn ? nn : 1, sizeof(double)));
        if (!full)
            goto nomem;
        if ((rc = mdpm__problem_ground(pb, full))) {
            mdpm__free(ctx, full, nn * sizeof(double));
            goto fail;
        }
        for (uint32_t x = 0; x < c.n; x++)
            for (uint32_t y = x + 1; y < c.n; y++)
                c.d0[sp_index(c.n, x, y)] = full[(size_t)x * c.n + y];
        mdpm__free(ctx, full, nn * sizeof(double));
        c.reduce = pb->reduce;
        if (o->checkpoint_path) /* once: every save and the load check it */
            c.d0_hash = mdpm_fnv1a64(c.d0, ntri_s * sizeof(double));
    }
    if (c.gamma >= 1.0 && (rc = prepass_undiscounted_ok(&c)))
        goto fail;
    c.slot = 2 * maxlen - 1;
    c.cell_bytes = mdpm__cell_bytes(maxlen);
    /* the large arrays zeroed between reports (mdpm__setup_array()) */
    size_t nbas = mdpm__mul(ntri_p ? ntri_p : 1, (size_t)c.slot * c.cell_bytes);
    c.bas = nbas ? mdpm__setup_array(c.rep, wk, nbas, 1, &rc) : NULL;
    c.bok = mdpm__setup_array(c.rep, wk, ntri_p ? ntri_p : 1, 1, &rc);
    c.F = mdpm__setup_array(c.rep, wk, mdpm__mul(c.n, c.n) ? (size_t)c.n * c.n : 1, sizeof(double), &rc);
    if (c.na > 1) {
        size_t k = ntri_s ? ntri_s : 1;
        c.pick = mdpm__setup_array(c.rep, wk, k, sizeof(uint16_t), &rc);
        c.sig = mdpm__setup_array(c.rep, wk, k, sizeof(uint16_t), &rc);
        c.pickf = mdpm__setup_array(c.rep, wk, k, sizeof(uint16_t), &rc);
        c.linef = mdpm__setup_array(c.rep, wk, k, sizeof(uint16_t), &rc);
        c.es = mdpm__setup_array(c.rep, wk, k, sizeof(double), &rc);
    }
    if (rc == MDPM_ERR_INTERRUPTED)
        goto fail;
    if (!c.bas || !c.bok || !c.F || (c.na > 1 && (!c.pick || !c.sig || !c.pickf || !c.linef || !c.es)))
        goto nomem;
    for (unsigned t = 0; t < c.threads; t++) {
        pw *w = &c.w[t];
        w->c = &c;
        w->wa = mdpm__arena_array(wk, 2 * (size_t)maxlen, sizeof(double));
        w->ia = mdpm__arena_array(wk, 2 * (size_t)maxlen, sizeof(uint32_t));
        w->rem = mdpm__arena_array(wk, 2 * (size_t)maxlen, sizeof(double));
        w->seen = mdpm__arena_array(wk, 2 * (size_t)maxlen, 1);
        w->cells = mdpm__arena_array(wk, 2 * (size_t)maxlen, sizeof(mdpm_tp_cell));
        w->dbuf = mdpm__arena_array(wk, (size_t)c.na * c.na, sizeof(double));
        if (!w->wa || !w->ia || !w->rem || !w->seen || !w->cells || !w->dbuf)
            goto nomem;
        w->wb = w->wa + maxlen;
        w->ib = w->ia + maxlen;
        if (mdpm__tp_init(&w->tp, ctx, maxlen, maxlen))
            goto nomem;
    }
    /* the iterate and the evaluation's vectors, all state-pair triangles */
    size_t len = ntri_s;
    double *x = mdpm__setup_array(c.rep, wk, len ? len : 1, sizeof(double), &rc);
    double *e = mt->d; /* the pass's output: what is stored as d* */
    double *vr = mdpm__setup_array(c.rep, wk, len ? len : 1, sizeof(double), &rc);
    double *vh = mdpm__setup_array(c.rep, wk, len ? len : 1, sizeof(double), &rc);
    double *vp = mdpm__setup_array(c.rep, wk, len ? len : 1, sizeof(double), &rc);
    double *vv = mdpm__setup_array(c.rep, wk, len ? len : 1, sizeof(double), &rc);
    double *vt = mdpm__setup_array(c.rep, wk, len ? len : 1, sizeof(double), &rc);
    double *obs = NULL, *obs2 = NULL;
    if (o->on_iterate) {
        size_t nn = c.n ? (size_t)c.n * c.n : 1;
        obs = mdpm__setup_array(c.rep, wk, nn, sizeof(double), &rc);
        obs2 = mdpm__setup_array(c.rep, wk, nn, sizeof(double), &rc);
    }
    if (rc == MDPM_ERR_INTERRUPTED)
        goto fail;
    if (!x || !vr || !vh || !vp || !vv || !vt || (o->on_iterate && (!obs || !obs2)))
        goto nomem;
    if (c.gamma > 0 && (double)len * c.slot * (sizeof(uint32_t) + sizeof(double)) <= (double)PI_STORE_MAX) {
        /* left out when it cannot be had: slower, not different */
        c.cp_idx = mdpm__alloc(ctx, len * c.slot * sizeof(uint32_t));
        c.cp_w = c.cp_idx ? mdpm__alloc(ctx, len * c.slot * sizeof(double)) : NULL;
        if (!c.cp_w) {
            mdpm__free(ctx, c.cp_idx, len * c.slot * sizeof(uint32_t));
            c.cp_idx = NULL;
        }
        cp_len = len;
    }
    mdpm__pool_bind(c.pool, pi_thread, NULL, &c);
    c.rep->fill = pi_fill;
    c.rep->ud = &c;
    memcpy(x, c.d0, len * sizeof(double));
    memcpy(e, c.d0, len * sizeof(double));
    double thr = pb->threshold;
    pi_drive dv = {INFINITY, INFINITY, 0, 0, 0, 0};
    uint32_t first = 1;
    if (o->checkpoint_path && o->resume) {
        /* x, the driver and the bases as they were after pass first - 1 */
        uint32_t done_it = 0;
        rc = pick_load(&c, x, &dv, &done_it);
        if (rc == CKPT_MISSING)
            rc = MDPM_OK;
        else if (rc)
            goto fail;
        else
            first = done_it + 1, mt->resumed_after = done_it;
    }
    if (c.gamma >= 1.0 && o->max_iter > 0 && first == 1) {
        /* the first policy: the product coupling, proper by prepass_undiscounted_ok();
         * the greedy policies after it stay proper (an improper one would cost
         * infinitely much), so every evaluation has a solution */
        c.product = 1;
        for (size_t k = 0; k < len; k++)
            x[k] = c.cg * c.d0[k];
        if ((rc = eval_solve(&c, x, vr, vh, vp, vv, vt, len, 0.1 * thr)))
            goto fail;
        c.product = 0;
        for (size_t k = 0; k < len; k++)
            if (!isfinite(x[k]) || x[k] < 0) {
                mdpm__diag(ctx, "", 0, 0, "gamma = 1: the first evaluation failed to converge");
                rc = MDPM_ERR_LP;
                goto fail;
            }
    }
    c.prog->change = c.prog->bound = -1;
    mdpm__report_setup_end(c.rep);
    double change = 0;
    int converged = 0;
    uint32_t it;
    for (it = first; it <= o->max_iter; it++) {
        c.prog->iteration = c.pass = it;
        c.prog->pairs_total = c.n;
        if ((rc = jobs_run(&c, JOB_SCATTER, x, NULL)) || (rc = jobs_run(&c, JOB_PASS, x, e)))
            goto fail;
        change = jobs_change(&c);
        c.prog->change = change;
            c.prog->bound = c.gamma < 1.0 ? c.gamma / (1.0 - c.gamma) * change : -1;
        if ((rc = jobs_report(&c, 1)))
            goto fail;
        if (o->on_iterate) {
            memcpy(obs, c.F, (size_t)c.n * c.n * sizeof(double));
            for (uint32_t a = 0; a < c.n; a++) {
                obs2[(size_t)a * c.n + a] = 0;
                for (uint32_t b = a + 1; b < c.n; b++)
                    obs2[(size_t)a * c.n + b] = obs2[(size_t)b * c.n + a] = e[sp_index(c.n, a, b)];
            }
            if (o->on_iterate(o->on_iterate_ud, it, obs, obs2)) {
                rc = MDPM_ERR_INTERRUPTED;
                goto fail;
            }
        }
        if (change <= thr) {
            converged = 1;
            break;
        }
        /* no progress for PI_STALL passes: the rounding floor of the LPs and
         * the evaluation is above the threshold; stop with the bound reached */
        dv.stall = change < dv.best ? 0 : dv.stall + 1;
        dv.best = dmin(dv.best, change);
        if (dv.stall >= (c.sig ? 10u * PI_STALL : PI_STALL))
            break;
        /* One action: the last evaluation made things worse (rounding, or a
         * broken solve): a value-iteration step, and after PI_FAILS of them
         * only those.  Several actions: the whole residual is not monotone
         * under Hoffman-Karp (below); after PI_GAME passes value iteration
         * takes over, which contracts whatever happened. */
        int vi = dv.vi_only || dv.vi_next;
        if (!vi && !c.sig && change > dv.prev) {
            vi = 1;
            dv.vi_only = ++dv.fails >= PI_FAILS;
        }
        if (c.sig && it >= PI_GAME)
            vi = dv.vi_only = 1;
        dv.vi_next = 0;
        dv.prev = change;
        if (c.sig && !vi) {
            /* Hoffman-Karp: the max player's lines change only once the
             * min player's best reply to them is nearly evaluated (its own
             * residual a tenth of the whole one), and only where another
             * line is strictly better; until then the min player improves
             * against the lines kept.  Switching both at once cycled on the
             * clusters.  x: the policy's operator applied to d, the
             * evaluation's start. */
            double rs = 0;
            for (unsigned t = 0; t < c.threads; t++)
                rs = dmax(rs, c.w[t].change_s);
            int improve = it == 1 || rs <= 0.3 * change || rs <= thr;
            /* lines better by less than this are kept: exact ties and
             * rounding would switch them back and forth */
            double margin = 0;
            for (size_t k = 0; k < len; k++) {
                if (improve && e[k] > c.es[k] + margin) {
                    c.sig[k] = c.linef[k];
                    c.pick[k] = c.pickf[k];
                    x[k] = e[k];
                } else {
                    x[k] = c.es[k];
                }
            }
        } else {
            memcpy(x, e, len * sizeof(double));
        }
        if (!vi && c.cp_idx && (rc = jobs_run(&c, JOB_STORE, x, NULL)))
            goto fail;
        if (!vi) {
            double lt = dmax(0.2 * thr, 1e-3 * change);
            if ((rc = eval_solve(&c, x, vr, vh, vp, vv, vt, len, lt)))
                goto fail;
            for (size_t k = 0; k < len; k++)
                if (!isfinite(x[k])) { /* a broken solve: take the pass's value */
                    memcpy(x, e, len * sizeof(double));
                    dv.vi_next = 1;
                    break;
                }
        }
        /* after the evaluation: what the next pass starts from (none after
         * the last pass --max-iter allows: the final pass reads e) */
        if (o->checkpoint_path && o->checkpoint_every && it % o->checkpoint_every == 0 &&
            it < o->max_iter && (rc = pick_save(&c, x, &dv, it, change)))
            goto fail;
    }
    if (it > o->max_iter)
        it = o->max_iter;
    if (it == 0)
        memcpy(e, c.d0, len * sizeof(double));
    /* Final pass: D = delta_e over every pair of state-action pairs. */
    c.prog->final_pass = 1;
    c.prog->iteration = c.pass = it + 1;
    c.prog->pairs_total = c.N;
    if ((rc = mdpm__problem_alloc_D(pb, mt)) || (rc = jobs_run(&c, JOB_SCATTER, e, NULL)) ||
        (rc = jobs_run(&c, JOB_FINAL, e, mt->D)) ||
        (rc = jobs_report(&c, 1)))
        goto fail;
    mt->iterations = it;
    mt->last_change = it ? change : 0;
    mt->converged = converged;
    mt->policy_iteration = 1;
    mt->matvecs = c.matvecs;
    for (unsigned t = 0; t < c.threads; t++) {
        mt->lps_solved += c.w[t].solved;
        mt->lps_skipped += c.w[t].closed;
        mt->lps_warm += c.w[t].warm;
    }
    goto done;
nomem:
    mdpm__diag(ctx, "", 0, 0, "out of memory for the metric of %u states x %u actions", c.n, c.na);
    rc = MDPM_ERR_NOMEM;
fail:
done:
    mdpm__pool_stop(c.pool);
    if (c.w)
        for (unsigned t = 0; t < c.threads; t++)
            if (c.w[t].c)
                mdpm__tp_fini(&c.w[t].tp);
    if (c.cp_idx) {
        mdpm__free(ctx, c.cp_idx, cp_len * c.slot * sizeof(uint32_t));
        mdpm__free(ctx, c.cp_w, cp_len * c.slot * sizeof(double));
    }
    c.rep->fill = NULL; /* c goes out of scope */
    return rc;
}
