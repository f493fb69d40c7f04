/* SPDX-License-Identifier: MIT */
/*
 * compile.c -- the compiler's front door: mdpm_compile(), mdpm_compile_part()
 * (docs/metric.md: the fixed point of F).
 *
 * The options are resolved here once (the ground weight, the threshold, the
 * thread count, the limits, a part's rows), the problem is set up once (the
 * distributions, whether d0 is a metric, the pool and the reporter), the
 * result is made and its common fields filled here; the fixed point itself
 * is computed by the solver's wing, found in the table below (solver.h):
 * value iteration (metric/vi/) for reference and fast, policy iteration
 * (metric/pi/) for pi; what door and wings share is in problem.c.
 * --solver auto, the default, is not a row: the front door turns it into fast or pi (mdpm_compile_solver(),
 * below the table) before anything else reads the options.
 */
#include <math.h>
#include <string.h>

#include "metric/solver.h"

/* The solvers (solver.h: a wing's run and what the front door must know of
 * it).  A new solver is a wing and a row here. */
static const mdpm_solver_row solvers[] = {
    /* id, name, title, run, parts, reduce, max_actions, max_support, par_lps, par_min */
    {MDPM_SOLVER_REFERENCE, "reference", "reference", mdpm__vi_run, 1, 0, 0, 0, 1, POOL_TINY},
    {MDPM_SOLVER_FAST, "fast", "fast", mdpm__vi_run, 1, 1, 0, 0, 1, POOL_TINY},
    /* policy iteration solves whole-model systems: no rows of its own; a
     * pick (an entry a*na + b) is 16 bits, a coupling's cells fit arrays of
     * 2 * 256 on the stack (pi_rows.c) */
    {MDPM_SOLVER_PI, "pi", "policy-iteration", mdpm__pi_run, 0, 1, 255, 256, 0, PI_PAR_MIN},
};

static const mdpm_solver_row *solver_of(int id)
{
    for (size_t k = 0; k < sizeof solvers / sizeof solvers[0]; k++)
        if (solvers[k].id == id)
            return &solvers[k];
    return NULL;
}

/*
 * --solver auto (docs/performance.md, "The default solver", has the
 * measurements and the commands): policy iteration only where it was
 * measured to win clearly (2.3x to 33x in CPU time on chains of 100 to
 * 1000 states; at 20 states both take milliseconds), and only for requests
 * its row and its wing accept, so that auto never fails where fast would
 * have run.  All of:
 *
 * - one action (a Markov chain).  With several, the Hausdorff max-min gives
 *   the fast solver's bounds and anchors something to prune and makes
 *   policy iteration a game (Hoffman-Karp, more passes): measured from
 *   0.27x to 2.1x at gamma 0.9 and from 0.47x to 8.8x at 0.99-0.995,
 *   model by model, with no simple property to tell them apart;
 * - at least half of the state pairs have an LP that is no closed form:
 *   both rows reach 2 or more states and one of them 3 or more.  The fast
 *   solver evaluates the others (a point mass on one side, or 2 states on
 *   each) in a few multiply-adds from its program store, while pi solves
 *   each as a transport problem: chains of rows of 1 or 2 states measured
 *   0.57x-0.93x at gamma 0.9 and 0.56x-4.7x at 0.99; with an LP for half
 *   or more of the pairs, 2.8x and up at 0.9 (for fewer: 0.8x-2.2x);
 * - no row reaches more than AUTO_MAX_ROW states: pi's memory grows with
 *   the rows (its policy store holds 2 * row - 1 terms a pair) and its
 *   lead shrinks (300-state chains, gamma 0.9, time and peak memory against
 *   the fast solver's: rows of 16 states 2.8x and 2.2x the memory, 32
 *   states 2.0x and 3.8x; 200 states, rows of 40 to 80: 1.3x and 4x);
 * - value iteration would run at least AUTO_MIN_ITER iterations: the
 *   contraction's count to the stopping rule, log(tol (1 - gamma) / gamma)
 *   / log(gamma) (152 at the defaults gamma 0.9, tol 1e-6; 20 at gamma 0.5,
 *   where pi measured 1.2x), or max_iter if fewer.  So also gamma < 1 (at
 *   gamma = 1 pi refuses models with pairs at infinite distance or no
 *   ground weight, the default 1 - gamma, which only its pre-pass can
 *   tell) and max_iter > 0 (no iteration: both make the one pass D =
 *   delta_{d0}).
 *
 * pi's row limits (max_actions, max_support) are then met.  The model and
 * the options only: never the thread count or the machine, so that the
 * file is the same for every thread count and a resume makes the
 * interrupted compile's pick.  Parts never get here (compile_rows()).
 */
#define AUTO_MAX_ROW 16
#define AUTO_MIN_ITER 100.0

int mdpm_compile_solver(const mdpm_model *m, const mdpm_compile_opts *o)
{
    mdpm_compile_opts defaults;
    if (!o) {
        mdpm_compile_opts_default(&defaults);
        o = &defaults;
    }
    if (o->solver != MDPM_SOLVER_AUTO)
        return o->solver;
    const mdpm_solver_row *pi = solver_of(MDPM_SOLVER_PI);
    if (m->n_actions != 1 || m->n_states < 2 || !(o->gamma > 0.0 && o->gamma < 1.0) ||
        (pi->max_actions && m->n_actions > pi->max_actions))
        return MDPM_SOLVER_FAST;
    double thr = o->tol * (1.0 - o->gamma) / o->gamma; /* compile_rows()'s threshold */
    double iters = thr > 0 ? log(thr) / log(o->gamma) : INFINITY;
    if (!(fmin(iters, (double)o->max_iter) >= AUTO_MIN_ITER))
        return MDPM_SOLVER_FAST;
    /* the rows' supports, as mdpm__dists_build() counts them: rows of 2
     * states and of 3 or more */
    uint32_t n = m->n_states, widest = 0;
    uint64_t two = 0, more = 0;
    for (uint32_t x = 0; x < n; x++) {
        const double *row = m->P + (size_t)x * n;
        uint32_t len = 0;
        for (uint32_t t = 0; t < n; t++)
            len += row[t] > 0;
        widest = len > widest ? len : widest;
        two += len == 2;
        more += len >= 3;
    }
    if (widest > AUTO_MAX_ROW || (pi->max_support && widest > pi->max_support))
        return MDPM_SOLVER_FAST;
    /* state pairs with a transport LP: both rows of 3+, or one of 2 and one of 3+ */
    uint64_t lp_pairs = (more ? more * (more - 1) / 2 : 0) + two * more;
    uint64_t pairs = (uint64_t)n * (n - 1) / 2;
    return lp_pairs >= pairs - lp_pairs ? MDPM_SOLVER_PI : MDPM_SOLVER_FAST;
}

void mdpm_compile_opts_default(mdpm_compile_opts *o)
{
    memset(o, 0, sizeof *o);
    o->gamma = 0.9;
    o->ground_weight = NAN;
    o->reward_weight = 0.0;
    o->tol = 1e-6;
    o->max_iter = 1000;
    o->ground = MDPM_GROUND_HOPS;
    o->solver = MDPM_SOLVER_AUTO;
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
    if (o->solver != MDPM_SOLVER_AUTO && !solver_of(o->solver)) {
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

/* The compile of state rows [part->x0, part->x1), or of all of them
 * (part NULL: mdpm_compile()). */
static int compile_rows(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o, mdpm_part *part,
                        mdpm_metric **out)
{
    mdpm_compile_opts defaults, picked;
    if (!o) {
        mdpm_compile_opts_default(&defaults);
        o = &defaults;
    }
    *out = NULL;
    int rc = mdpm_compile_opts_check(ctx, o);
    if (rc)
        return rc;
    if (o->solver == MDPM_SOLVER_AUTO) {
        /* the wings (and the checkpoints they write) see the solver that
         * runs: a fast compile under auto is a fast compile, to the byte */
        picked = *o;
        picked.solver = part ? MDPM_SOLVER_FAST : mdpm_compile_solver(m, o);
        o = &picked;
    }
    const mdpm_solver_row *sv = solver_of(o->solver);
    if (part && !sv->parts) {
        mdpm__diag(ctx, "", 0, 0, "the %s solver compiles whole models only, not parts", sv->title);
        return MDPM_ERR_INVAL;
    }

    /* the options, resolved */
    mdpm_problem pb;
    memset(&pb, 0, sizeof pb);
    pb.ctx = ctx;
    pb.m = m;
    pb.o = o;
    pb.n = m->n_states;
    pb.na = m->n_actions;
    pb.gamma = o->gamma;
    pb.cg = ground_weight_of(o);
    pb.cr = o->reward_weight;
    pb.threshold = pb.gamma < 1.0 ? (pb.gamma > 0 ? o->tol * (1.0 - pb.gamma) / pb.gamma : INFINITY)
                                  : o->tol;
    uint64_t N = (uint64_t)pb.n * pb.na;
    if (N > 0xFFFFFFFFu || N * (N - 1) / 2 > 0xFFFFFFFFu / 4u ||
        (sv->max_actions && pb.na > sv->max_actions)) {
        mdpm__diag(ctx, "", 0, 0, "model too large: %u states x %u actions", pb.n, pb.na);
        return MDPM_ERR_LIMIT;
    }
    pb.N = (uint32_t)N;
    /* With the default count, small models start no workers (a compile of a
     * few milliseconds); results never depend on the count. */
    pb.threads = o->threads ? o->threads : mdpm__default_threads();
    uint64_t units = sv->par_lps ? N * (N - 1) / 2 : (uint64_t)pb.n * (pb.n - 1) / 2;
    if (!o->threads && units < sv->par_min)
        pb.threads = 1;
#if !MDPM_HAVE_THREADS
    pb.threads = 1;
#endif
    pb.part = part;
    pb.x0 = part ? part->x0 : 0;
    pb.x1 = part ? part->x1 : pb.n;
    if (pb.x0 > pb.x1 || pb.x1 > pb.n) {
        mdpm__diag(ctx, "", 0, 0, "part rows %u..%u out of range (%u states)", pb.x0, pb.x1, pb.n);
        return MDPM_ERR_INVAL;
    }
    pb.k0 = mdpm_tri_row(pb.N, (uint64_t)pb.x0 * pb.na);
    pb.nlp = mdpm_tri_row(pb.N, (uint64_t)pb.x1 * pb.na) - pb.k0;
    pb.sp0 = mdpm_tri_row(pb.n, pb.x0);
    pb.nsp = mdpm_tri_row(pb.n, pb.x1) - pb.sp0;
    if (part)
        part->pairs_first = pb.k0, part->pairs_count = pb.nlp;

    /* The reporter from here on: set-up reports too (solver.h). */
    pb.rep.o = o;
    pb.rep.t0 = pb.rep.last = mdpm__now();
    pb.rep.prog.setup = 1;
    pb.rep.prog.change = pb.rep.prog.bound = -1;
    pb.rep.prog.threshold = pb.threshold;

    /* The result in an arena of its own, whose header is copied into
     * itself at the end; the working state in pb.wk, released after. */
    mdpm_arena res;
    mdpm__arena_init(&res, ctx);
    mdpm__arena_init(&pb.wk, ctx);
    size_t ntri_s = (size_t)pb.n * (pb.n - 1) / 2;
    mdpm_metric *mt = mdpm__arena_alloc(&res, sizeof *mt);
    mdpm_arena *self = mdpm__arena_alloc(&res, sizeof *self);
    if (mt)
        mt->d = mdpm__setup_array(&pb.rep, &res, ntri_s ? ntri_s : 1, sizeof(double), &rc);
    pb.res = &res;
    if (rc == MDPM_ERR_INTERRUPTED)
        goto fail;
    pb.dist = mdpm__arena_array(&pb.wk, pb.N ? pb.N : 1, sizeof(mdpm_dist));
    mdpm_pool_slot *slot = mdpm__arena_array(&pb.wk, pb.threads, sizeof *slot);
    if (!mt || !self || !mt->d || !pb.dist || !slot)
        goto nomem;
    mdpm__pool_init(&pb.pool, pb.threads, slot);
    if ((rc = mdpm__dists_build(ctx, &pb.wk, m->P, pb.N, pb.n, pb.dist, &pb.maxlen, &pb.rep))) {
        if (rc == MDPM_ERR_NOMEM)
            goto nomem;
        goto fail;
    }
    if (sv->max_support && pb.maxlen > sv->max_support) {
        mdpm__diag(ctx, "", 0, 0, "the %s solver supports supports of at most %u states", sv->name,
                   sv->max_support);
        rc = MDPM_ERR_LIMIT;
        goto fail;
    }
    pb.reduce = sv->reduce;
    if (pb.reduce && o->ground == MDPM_GROUND_FILE &&
        (rc = mdpm__ground_is_metric(o->ground_matrix, pb.n, &pb.pool, &pb.rep, &pb.reduce)))
        goto fail;

    if ((rc = sv->run(&pb, mt)))
        goto fail;

    mt->n_states = pb.n;
    mt->n_actions = pb.na;
    mt->gamma = pb.gamma;
    mt->ground_weight = pb.cg;
    mt->reward_weight = pb.cr;
    mt->tol = o->tol;
    mt->ground = o->ground;
    mt->bound_valid = pb.gamma < 1.0 && mt->iterations > 0; /* gamma = 1: no contraction, no bound */
    mt->bound = mt->bound_valid ? pb.gamma / (1.0 - pb.gamma) * mt->last_change : 0.0;
    mt->model_hash = m->source_hash;
    mt->threads = pb.threads;
    goto done;

nomem:
    rc = mdpm__compile_nomem(ctx, "the metric", pb.n, pb.na);
fail:
done:
    mdpm__pool_fini(&pb.pool);
    mdpm__arena_release(&pb.wk);
    if (rc) {
        mdpm__arena_release(&res);
        return rc;
    }
    *self = res;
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
