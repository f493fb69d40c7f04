/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
/*
 * test_bench_models.c -- the fast solver on every benchmark model
 * (bench/bench_compile.c, docs/performance.md) against GLPK, written from
 * the contract in docs/metric.md.
 *
 * The reference solver needs hours on the big models, so instead of one
 * full reference run per model this test checks the fast solver's map F at
 * every iteration: the on_iterate observer receives d_{k-1} and d_k, and for
 * a seeded sample of state pairs d_k(x,y) is recomputed from d_{k-1} alone
 * -- every delta((x,a),(y,b)) with mdpm_kantorovich (a fresh GLPK simplex)
 * and cost d_{k-1}, then the Hausdorff distance -- within 1e-9.  Since the
 * sample is drawn afresh every iteration, an error the fast path makes in
 * any iterate is caught with a probability that grows with the number of
 * iterations it affects.  Also checked at every iteration, over all pairs
 * and without an LP: d_{k-1} is exactly the previous d_k, d_0 is the hops
 * ground distance (computed here), d_k is symmetric with a zero diagonal and
 * at least c_g*d0, and the change contracts by gamma.  After the compile:
 * the stopping rule, last_change, d* = the last iterate, a sample of D
 * against GLPK (including pairs with the same state) and, over all pairs,
 * D >= c_g*d0 and Hausdorff(D) within gamma*last_change of d*.  Where it is
 * affordable, fast and reference are compared on every value at max-iter 2.
 *
 * Max-iter 2 never reaches the late iterations, where the fast path narrows
 * its per-pair anchors, so where a whole reference run is affordable the two
 * solvers are also compared over the whole run: the reference runs to
 * convergence (the same default options) with an observer that records every
 * iterate d_0 ... d_N (all n*n values), then the fast solver runs with an
 * observer that compares its d_{k-1} and d_k with the recorded ones over
 * every entry, within 1e-9, and must stop at the same N.  After both, every
 * value of d* and D (mdpm_metric_state / mdpm_metric_pair over all pairs,
 * same-state pairs and the diagonal included) within 1e-9; the reference's
 * d* is its last iterate, and the second fast compile is bit-identical to
 * the observed one.
 *
 * Per model one line on stderr: iterations, LPs checked, worst difference,
 * seconds; and one for the whole run: iterations, worst difference over
 * every iterate (and where), in d* and in D, seconds.  MDPM_TEST_EXHAUSTIVE=all
 * (or a comma-separated list of model names) does the max-iter 2 comparison
 * on more models: random-50x10 adds about 80 s on a 2-core machine, 100x10
 * and 200x10 far more (the reference is GLPK for every LP of three passes).
 * MDPM_TEST_WHOLE=all (or a comma-separated list; empty for none) selects
 * the models of the whole-run comparison; unset, random-30x5 (about 25 s of
 * reference) and clusters-72x5 (about 13 s).  The others take far longer
 * (random-50x10's reference: about 750 s), and it holds every iterate in
 * memory: 8*n*n bytes per iteration.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mdpm/mdpm.h"

#include "bench_models.h" /* the models; cheap_ref: fast vs reference on every value at max-iter 2 */

#define EPS 1e-9          /* the required bound, fast vs exact, before quantization */
#define LP_BUDGET 400     /* GLPK LPs per iteration for the sampled pairs */
#define D_SAMPLES 400     /* pairs of state-action pairs checked in D */
#define MAX_REPORTS 10    /* mismatches printed per model */

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The test's own sampling generator (splitmix64), independent of mdpm's. */
static uint64_t next64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
static uint32_t below(uint64_t *s, uint32_t k) { return (uint32_t)(next64(s) % k); }

typedef struct checker {
    const char *name;
    const mdpm_model *m;
    uint32_t n, na;
    double gamma, cg, cr;
    mdpm_ctx *lpctx;  /* GLPK's allocations: not the compiling context */
    const double *hops; /* n*n, the ground distance computed here */
    double *d0;       /* n*n: d_prev at k = 1 */
    double *last;     /* n*n: the last d_k seen */
    double *d2;       /* n*n: d_2 (when there was an iteration 2) */
    double *change;   /* change[k-1] = max |d_k - d_{k-1}| */
    double *dl;       /* na*na scratch: delta over the action pairs */
    uint32_t calls, max_iter;
    uint64_t rng, lps;
    double worst_iter, worst_D, worst_exh;
    unsigned nfail;
} checker;

static void failf(checker *c, const char *fmt, ...)
{
    if (c->nfail++ < MAX_REPORTS) {
        va_list ap;
        va_start(ap, fmt);
        fprintf(stderr, "%s: MISMATCH: ", c->name);
        vfprintf(stderr, fmt, ap);
        fputc('\n', stderr);
        va_end(ap);
    }
}

/* d0 = hops (docs/metric.md): shortest path in the undirected support graph
 * over the largest finite one (1 if that is 0), unreachable pairs 1. */
static double *hops_ground(const mdpm_model *m)
{
    uint32_t n = m->n_states, na = m->n_actions;
    unsigned char *adj = calloc((size_t)n * n, 1);
    uint32_t *dist = malloc(sizeof *dist * (size_t)n * n), *queue = malloc(sizeof *queue * n);
    double *g = malloc(sizeof *g * (size_t)n * n);
    assert_non_null(adj);
    assert_non_null(dist);
    assert_non_null(queue);
    assert_non_null(g);
    for (uint32_t p = 0; p < n * na; p++)
        for (uint32_t t = 0; t < n; t++)
            if (m->P[(size_t)p * n + t] > 0)
                adj[(size_t)(p / na) * n + t] = adj[(size_t)t * n + p / na] = 1;
    uint32_t longest = 0;
    for (uint32_t s = 0; s < n; s++) {
        uint32_t *ds = dist + (size_t)s * n, head = 0, tail = 0;
        for (uint32_t t = 0; t < n; t++)
            ds[t] = UINT32_MAX;
        ds[s] = 0;
        queue[tail++] = s;
        while (head < tail) {
            uint32_t u = queue[head++];
            for (uint32_t v = 0; v < n; v++)
                if (adj[(size_t)u * n + v] && ds[v] == UINT32_MAX) {
                    ds[v] = ds[u] + 1;
                    queue[tail++] = v;
                }
        }
        for (uint32_t t = 0; t < n; t++)
            if (ds[t] != UINT32_MAX && ds[t] > longest)
                longest = ds[t];
    }
    double div = longest ? (double)longest : 1.0;
    for (size_t i = 0; i < (size_t)n * n; i++)
        g[i] = dist[i] == UINT32_MAX ? 1.0 : (double)dist[i] / div;
    free(adj);
    free(dist);
    free(queue);
    return g;
}

/* delta_cost(i, j) for state-action pairs i != j, recomputed with GLPK. */
static double delta(checker *c, const double *cost, uint32_t i, uint32_t j)
{
    uint32_t n = c->n, x = i / c->na, y = j / c->na;
    double k = NAN;
    int rc = mdpm_kantorovich(c->lpctx, n, c->m->P + (size_t)i * n, c->m->P + (size_t)j * n, cost, &k);
    if (rc) {
        failf(c, "mdpm_kantorovich(%u, %u): %s", i, j, mdpm_strerror(rc));
        return NAN;
    }
    c->lps++;
    return c->cr * fabs(c->m->r[i] - c->m->r[j]) + c->cg * c->d0[(size_t)x * n + y] + c->gamma * k;
}

/* F(cost)(x, y) for x != y: the Hausdorff distance of delta_cost between
 * {x} x A and {y} x A. */
static double hausdorff_lp(checker *c, const double *cost, uint32_t x, uint32_t y)
{
    uint32_t na = c->na;
    for (uint32_t a = 0; a < na; a++)
        for (uint32_t b = 0; b < na; b++)
            c->dl[a * na + b] = delta(c, cost, x * na + a, y * na + b);
    double h = 0;
    for (uint32_t a = 0; a < na; a++) {
        double lo = INFINITY, lo2 = INFINITY;
        for (uint32_t b = 0; b < na; b++) {
            lo = fmin(lo, c->dl[a * na + b]);
            lo2 = fmin(lo2, c->dl[b * na + a]);
        }
        h = fmax(h, fmax(lo, lo2));
    }
    return h;
}

static int observe(void *ud, uint32_t k, const double *dp, const double *dk)
{
    checker *c = ud;
    uint32_t n = c->n;
    size_t nn = (size_t)n * n;
    if (k != c->calls + 1)
        failf(c, "observer called for iteration %u after iteration %u", k, c->calls);
    if (k == 0 || k > c->max_iter) {
        failf(c, "observer called for iteration %u (max_iter %u)", k, c->max_iter);
        return 1;
    }
    c->calls = k;
    if (k == 1) {
        memcpy(c->d0, dp, nn * sizeof *dp);
        double worst = 0;
        for (size_t i = 0; i < nn; i++)
            worst = fmax(worst, fabs(dp[i] - c->hops[i]));
        if (!(worst <= 1e-12))
            failf(c, "d_0 is not the hops ground distance: max diff %.3g", worst);
    } else if (memcmp(dp, c->last, nn * sizeof *dp)) {
        failf(c, "iteration %u: d_prev is not the d_k of iteration %u", k, k - 1);
    }

    /* Over all pairs, no LP: change, symmetry, zero diagonal, d_k >= c_g d0. */
    double ch = 0;
    uint32_t ax = 0, ay = 1;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++) {
            double v = dk[(size_t)x * n + y], diff = fabs(v - dp[(size_t)x * n + y]);
            if (isnan(diff) || v != dk[(size_t)y * n + x] || (x == y && v != 0) ||
                !(v >= c->cg * c->d0[(size_t)x * n + y] - 1e-12)) {
                failf(c, "iteration %u: d_k(%u,%u) = %.17g, d_k(%u,%u) = %.17g, c_g d0 = %.17g", k,
                      x, y, v, y, x, dk[(size_t)y * n + x], c->cg * c->d0[(size_t)x * n + y]);
                continue;
            }
            if (diff > ch) {
                ch = diff;
                ax = x < y ? x : y;
                ay = x < y ? y : x;
            }
        }
    c->change[k - 1] = ch;
    /* F is a gamma-contraction: ||d_k - d_{k-1}|| <= gamma ||d_{k-1} - d_{k-2}||
     * (each iterate within EPS of F of its predecessor: 2 EPS of slack). */
    if (k >= 2 && !(ch <= c->gamma * c->change[k - 2] + 2 * EPS))
        failf(c, "iteration %u: change %.17g > gamma * previous change %.17g", k, ch,
              c->change[k - 2]);

    /* The sample: d_k(x,y) = F(d_{k-1})(x,y) recomputed with GLPK.  The pair
     * that changed most, then seeded random pairs. */
    uint32_t pairs = LP_BUDGET / (c->na * c->na);
    if (pairs < 2)
        pairs = 2;
    for (uint32_t t = 0; t < pairs; t++) {
        uint32_t x = ax, y = ay;
        if (t > 0 || ch == 0) {
            x = below(&c->rng, n);
            y = below(&c->rng, n - 1);
            if (y >= x)
                y++;
            if (x > y) {
                uint32_t s = x;
                x = y;
                y = s;
            }
        }
        double want = hausdorff_lp(c, dp, x, y), got = dk[(size_t)x * n + y];
        double diff = fabs(want - got);
        if (!(diff <= EPS))
            failf(c, "iteration %u: d_k(%u,%u) = %.17g, GLPK says %.17g (diff %.3g)", k, x, y, got,
                  want, diff);
        else if (diff > c->worst_iter)
            c->worst_iter = diff;
    }
    memcpy(c->last, dk, nn * sizeof *dk);
    if (k == 2)
        memcpy(c->d2, dk, nn * sizeof *dk);
    return c->nfail ? 1 : 0; /* stop early once wrong */
}

/* Is name in the environment variable var: "all", or names separated by
 * commas?  unset: dflt. */
static int env_lists(const char *var, const char *name, int dflt)
{
    const char *list = getenv(var);
    if (!list)
        return dflt;
    if (!strcmp(list, "all"))
        return 1;
    size_t len = strlen(name);
    for (const char *p = list; *p;) {
        size_t tok = strcspn(p, ",");
        if (tok == len && !strncmp(p, name, len))
            return 1;
        p += tok + (p[tok] == ',');
    }
    return 0;
}

typedef int (*observer_fn)(void *ud, uint32_t k, const double *d_prev, const double *d_k);

/* The default options with this solver and max_iter; fn(ud, ...) observes
 * every iteration (NULL: none), and its mismatches are counted in obs. */
static mdpm_metric *compile_with(mdpm_ctx *ctx, const mdpm_model *m, int solver,
                                 uint32_t max_iter, observer_fn fn, void *ud, checker *obs)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.threads = 0;
    o.max_iter = max_iter;
    if (fn) {
        o.on_iterate = fn;
        o.on_iterate_ud = ud;
    }
    mdpm_metric *mt = NULL;
    int rc = mdpm_compile(ctx, m, &o, &mt);
    if (rc && obs && obs->nfail)
        fail_msg("%s: the observer found %u mismatches (first ones above on stderr)", obs->name,
                 obs->nfail);
    if (rc)
        fail_msg("compile failed: %s: %s", mdpm_strerror(rc), mdpm_last_diag(ctx)->message);
    return mt;
}

static mdpm_metric *compile(mdpm_ctx *ctx, const mdpm_model *m, int solver, uint32_t max_iter,
                            checker *obs)
{
    return compile_with(ctx, m, solver, max_iter, obs ? observe : NULL, obs, obs);
}

/* 4. The whole-run comparison: every iterate of the reference, recorded,
 * then compared with the fast solver's as it runs. */
typedef struct whole {
    checker *c;       /* the model's checker: name and mismatch reports */
    size_t nn;        /* n*n */
    double *ref;      /* (n_ref + 1) * nn: the reference's d_0, d_1, ..., d_{n_ref} */
    uint32_t cap;     /* iterates ref has room for, d_0 included */
    uint32_t n_ref;   /* iterations the reference's observer saw */
    uint32_t n_fast;  /* iterations the fast solver's observer saw */
    unsigned nfail0;  /* c->nfail before the fast run */
    double worst;     /* max over k and every pair of |fast d_k - reference d_k| */
    uint32_t worst_k;
} whole;

static int record_reference(void *ud, uint32_t k, const double *dp, const double *dk)
{
    whole *w = ud;
    if (k != w->n_ref + 1) {
        failf(w->c, "reference: observer called for iteration %u after iteration %u", k,
              w->n_ref);
        return 1;
    }
    if (k + 1 > w->cap) {
        uint32_t cap = w->cap ? 2 * w->cap : 64;
        double *ref = realloc(w->ref, (size_t)cap * w->nn * sizeof *ref);
        assert_non_null(ref);
        w->ref = ref;
        w->cap = cap;
    }
    if (k == 1)
        memcpy(w->ref, dp, w->nn * sizeof *dp);
    memcpy(w->ref + (size_t)k * w->nn, dk, w->nn * sizeof *dk);
    w->n_ref = k;
    return 0;
}

/* The fast solver's d_{k-1} and d_k against the reference's, over all n*n
 * entries (the diagonal included), within EPS. */
static int compare_fast(void *ud, uint32_t k, const double *dp, const double *dk)
{
    whole *w = ud;
    checker *c = w->c;
    if (k != w->n_fast + 1 || k > w->n_ref) {
        failf(c, "whole run: fast iteration %u after %u; the reference stopped at %u", k,
              w->n_fast, w->n_ref);
        return 1;
    }
    w->n_fast = k;
    const double *rp = w->ref + (size_t)(k - 1) * w->nn, *rk = w->ref + (size_t)k * w->nn;
    for (size_t i = 0; i < w->nn; i++) {
        double diff = fabs(dk[i] - rk[i]), diffp = fabs(dp[i] - rp[i]);
        uint32_t x = (uint32_t)(i / c->n), y = (uint32_t)(i % c->n);
        if (!(diff <= EPS))
            failf(c, "whole run, iteration %u: d_k(%u,%u) fast %.17g, reference %.17g (diff %.3g)",
                  k, x, y, dk[i], rk[i], diff);
        if (!(diffp <= EPS))
            failf(c, "whole run, iteration %u: d_prev(%u,%u) fast %.17g, reference %.17g", k, x, y,
                  dp[i], rp[i]);
        if (diff > w->worst) {
            w->worst = diff;
            w->worst_k = k;
        }
    }
    return c->nfail > w->nfail0; /* stop early once wrong */
}

/* The largest |fast - reference| of get() over all k x k index pairs; each
 * one over EPS is reported as a mismatch named what. */
static double worst_all(checker *c, const char *what, uint32_t k,
                        double (*get)(const mdpm_metric *, uint32_t, uint32_t), const mdpm_metric *fast,
                        const mdpm_metric *ref)
{
    double worst = 0;
    for (uint32_t i = 0; i < k; i++)
        for (uint32_t j = 0; j < k; j++) {
            double a = get(fast, i, j), b = get(ref, i, j), diff = fabs(a - b);
            if (!(diff <= EPS))
                failf(c, "whole run: %s(%u,%u) fast %.17g, reference %.17g", what, i, j, a, b);
            worst = fmax(worst, diff);
        }
    return worst;
}

/* The reference to convergence, every iterate recorded; the fast solver
 * compared with it at every iteration; then d* and D on every value, and
 * the fast run bit-identical to the first one (mt). */
static void whole_run(mdpm_ctx *ctx, const mdpm_model *m, checker *c, const mdpm_metric *mt)
{
    uint32_t n = c->n, N = n * c->na;
    whole w;
    memset(&w, 0, sizeof w);
    w.c = c;
    w.nn = (size_t)n * n;
    double t0 = now();
    mdpm_metric *ref = compile_with(ctx, m, MDPM_SOLVER_REFERENCE, c->max_iter, record_reference,
                                    &w, c);
    double tref = now() - t0;
    if (w.n_ref != ref->iterations)
        failf(c, "whole run: the reference reports %u iterations, its observer saw %u",
              ref->iterations, w.n_ref);
    for (uint32_t x = 0; x < n && w.n_ref; x++) /* d* = the last iterate */
        for (uint32_t y = 0; y < n; y++)
            if (mdpm_metric_state(ref, x, y) != w.ref[(size_t)w.n_ref * w.nn + (size_t)x * n + y])
                failf(c, "whole run: reference d*(%u,%u) = %.17g, its last iterate %.17g", x, y,
                      mdpm_metric_state(ref, x, y),
                      w.ref[(size_t)w.n_ref * w.nn + (size_t)x * n + y]);

    w.nfail0 = c->nfail;
    double t1 = now();
    mdpm_metric *fast = compile_with(ctx, m, MDPM_SOLVER_FAST, c->max_iter, compare_fast, &w, c);
    double tfast = now() - t1;
    if (fast->iterations != ref->iterations || w.n_fast != fast->iterations)
        failf(c, "whole run: fast %u iterations (observer saw %u), reference %u", fast->iterations,
              w.n_fast, ref->iterations);

    double worst_d = worst_all(c, "d*", n, mdpm_metric_state, fast, ref);
    double worst_D = worst_all(c, "D", N, mdpm_metric_pair, fast, ref);
    /* same options, same model: the same bits as the observed run of step 1 */
    if (fast->iterations != mt->iterations ||
        memcmp(fast->d, mt->d, (size_t)n * (n - 1) / 2 * sizeof *fast->d) ||
        memcmp(fast->D, mt->D, (size_t)N * (N - 1) / 2 * sizeof *fast->D))
        failf(c, "whole run: the second fast compile differs from the first");

    fprintf(stderr,
            "%s: whole run: %u iterations (fast %u), worst |fast - reference| over every iterate "
            "%.3g (%s %u), d* %.3g, D %.3g; %.1f s (reference %.1f s, fast %.1f s)\n",
            c->name, ref->iterations, fast->iterations, w.worst,
            w.worst_k ? "at iteration" : "all equal, iterations", w.worst_k ? w.worst_k : w.n_fast,
            worst_d, worst_D, now() - t0, tref, tfast);
    mdpm_metric_free(ctx, ref);
    mdpm_metric_free(ctx, fast);
    free(w.ref);
}

/* The models whose whole-run comparison runs by default: the reference to
 * convergence takes about 25 s on random-30x5 and 13 s on the clusters
 * (2-core machine).  (bench_models.h's cheap_ref is about max-iter 2.) */
static int whole_by_default(const char *name)
{
    return !strcmp(name, "random-30x5") || !strcmp(name, "clusters-72x5");
}

static void run_model(const bench_model *s, uint64_t seed)
{
    double t0 = now();
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL), *lpctx = mdpm_ctx_new(NULL, NULL);
    assert_non_null(ctx);
    assert_non_null(lpctx);
    mdpm_model *m = NULL;
    int rc = bench_model_make(ctx, s, &m);
    assert_int_equal(rc, 0);
    uint32_t n = m->n_states, na = m->n_actions, N = n * na;
    size_t nn = (size_t)n * n;

    /* The defaults the benchmark compiles with (docs/metric.md). */
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    assert_true(o.gamma == 0.9);
    assert_true(isnan(o.ground_weight) || o.ground_weight == 1 - o.gamma);
    assert_true(o.reward_weight == 0);
    assert_true(o.tol == 1e-6);
    assert_int_equal(o.max_iter, 1000);
    assert_int_equal(o.ground, MDPM_GROUND_HOPS);
    /* --solver auto, whose pick on every benchmark model is the fast solver
     * (several actions), which is what the benchmark runs */
    assert_int_equal(o.solver, MDPM_SOLVER_AUTO);
    assert_int_equal(mdpm_compile_solver(m, &o), MDPM_SOLVER_FAST);

    checker c;
    memset(&c, 0, sizeof c);
    c.name = s->name;
    c.m = m;
    c.n = n;
    c.na = na;
    c.gamma = o.gamma;
    c.cg = isnan(o.ground_weight) ? 1 - o.gamma : o.ground_weight;
    c.cr = o.reward_weight;
    c.lpctx = lpctx;
    c.max_iter = o.max_iter;
    c.rng = seed;
    double *hops = hops_ground(m);
    c.hops = hops;
    c.d0 = malloc(nn * sizeof(double));
    c.last = malloc(nn * sizeof(double));
    c.d2 = malloc(nn * sizeof(double));
    c.change = malloc(o.max_iter * sizeof(double));
    c.dl = malloc((size_t)na * na * sizeof(double));
    assert_true(c.d0 && c.last && c.d2 && c.change && c.dl);

    /* 1. The full compile, every iteration observed. */
    double tc = now();
    mdpm_metric *mt = compile(ctx, m, MDPM_SOLVER_FAST, o.max_iter, &c);
    tc = now() - tc;
    uint64_t lps_iter = c.lps;

    /* 2. Stopping rule, last change, d* and D. */
    uint32_t it = mt->iterations;
    double thr = o.tol * (1 - o.gamma) / o.gamma;
    if (c.calls != it || it == 0)
        failf(&c, "%u iterations reported, the observer saw %u", it, c.calls);
    if (c.calls > 0) {
        double lastch = c.change[c.calls - 1];
        for (uint32_t k = 1; k < c.calls; k++)
            if (!(c.change[k - 1] > thr))
                failf(&c, "iteration %u: change %.3g <= threshold %.3g, but it went on to %u", k,
                      c.change[k - 1], thr, c.calls);
        if (c.calls < o.max_iter && !(lastch <= thr))
            failf(&c, "stopped at %u with change %.3g > threshold %.3g", c.calls, lastch, thr);
        if (mt->last_change != lastch)
            failf(&c, "last_change %.17g, the observer measured %.17g", mt->last_change, lastch);
        int conv = lastch <= thr;
        if (mt->converged != conv || !mt->bound_valid ||
            !(fabs(mt->bound - o.gamma / (1 - o.gamma) * lastch) <= 1e-15 + 1e-12 * mt->bound))
            failf(&c, "converged %d bound_valid %d bound %.17g (change %.17g)", mt->converged,
                  mt->bound_valid, mt->bound, lastch);
    }
    if (mt->n_states != n || mt->n_actions != na || mt->gamma != c.gamma ||
        mt->ground_weight != c.cg || mt->reward_weight != c.cr || mt->ground != MDPM_GROUND_HOPS)
        failf(&c, "metric header: %u x %u, gamma %g, c_g %.17g, c_r %g, ground %d", mt->n_states,
              mt->n_actions, mt->gamma, mt->ground_weight, mt->reward_weight, mt->ground);
    for (uint32_t x = 0; x < n && c.calls; x++)
        for (uint32_t y = x + 1; y < n; y++)
            if (mdpm_metric_state(mt, x, y) != c.last[(size_t)x * n + y] ||
                mdpm_metric_state(mt, y, x) != c.last[(size_t)x * n + y])
                failf(&c, "d*(%u,%u) = %.17g, the last iterate was %.17g", x, y,
                      mdpm_metric_state(mt, x, y), c.last[(size_t)x * n + y]);

    /* D sample against GLPK with cost d_N; every fourth pair has one state. */
    uint64_t lps0 = c.lps;
    for (uint32_t t = 0; t < D_SAMPLES && c.calls; t++) {
        uint32_t i, j;
        if (t % 4 == 0) {
            uint32_t x = below(&c.rng, n), a = below(&c.rng, na), b = below(&c.rng, na - 1);
            if (b >= a)
                b++;
            i = x * na + a;
            j = x * na + b;
        } else {
            i = below(&c.rng, N);
            j = below(&c.rng, N - 1);
            if (j >= i)
                j++;
        }
        if (i > j) {
            uint32_t u = i;
            i = j;
            j = u;
        }
        double want = delta(&c, c.last, i, j), got = mdpm_metric_pair(mt, i, j);
        double diff = fabs(want - got);
        if (!(diff <= EPS) || mdpm_metric_pair(mt, j, i) != got)
            failf(&c, "D(%u,%u) = %.17g (D(%u,%u) = %.17g), GLPK says %.17g (diff %.3g)", i, j,
                  got, j, i, mdpm_metric_pair(mt, j, i), want, diff);
        else if (diff > c.worst_D)
            c.worst_D = diff;
    }
    uint64_t lps_D = c.lps - lps0;

    /* D over all pairs, no LP: D >= c_g d0, and its Hausdorff distance is
     * d_{N+1}, within gamma * last_change (+ 2 EPS) of d_N. */
    double hslack = o.gamma * mt->last_change + 2 * EPS, worst_h = 0;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x; y < n; y++) {
            double h = 0;
            for (uint32_t a = 0; a < na; a++) {
                double lo = INFINITY, lo2 = INFINITY;
                for (uint32_t b = 0; b < na; b++) {
                    uint32_t i = x * na + a, j = y * na + b, i2 = x * na + b, j2 = y * na + a;
                    double v = i == j ? 0 : mdpm_metric_pair(mt, i, j);
                    double v2 = i2 == j2 ? 0 : mdpm_metric_pair(mt, i2, j2);
                    if (!(v >= c.cg * hops[(size_t)x * n + y] - 1e-12))
                        failf(&c, "D(%u,%u) = %.17g < c_g d0 = %.17g", i, j, v,
                              c.cg * hops[(size_t)x * n + y]);
                    lo = fmin(lo, v);
                    lo2 = fmin(lo2, v2);
                }
                h = fmax(h, fmax(lo, lo2));
            }
            if (x == y)
                continue;
            double diff = fabs(h - mdpm_metric_state(mt, x, y));
            worst_h = fmax(worst_h, diff);
            if (!(diff <= hslack))
                failf(&c, "Hausdorff(D)(%u,%u) = %.17g, d* = %.17g: more than %.3g apart", x, y, h,
                      mdpm_metric_state(mt, x, y), hslack);
        }

    /* 3. Where affordable: fast and reference at max-iter 2, every value. */
    double tr = 0;
    int exh = s->cheap_ref || env_lists("MDPM_TEST_EXHAUSTIVE", s->name, 0);
    if (exh) {
        tr = now();
        mdpm_metric *f2 = compile(ctx, m, MDPM_SOLVER_FAST, 2, NULL);
        mdpm_metric *r2 = compile(ctx, m, MDPM_SOLVER_REFERENCE, 2, NULL);
        tr = now() - tr;
        if (f2->iterations != r2->iterations)
            failf(&c, "max-iter 2: fast %u iterations, reference %u", f2->iterations,
                  r2->iterations);
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t y = x + 1; y < n; y++) {
                double a = mdpm_metric_state(f2, x, y), b = mdpm_metric_state(r2, x, y);
                double diff = fabs(a - b);
                /* the full run's d_2 is the same mathematical object */
                double diff2 = c.calls >= 2 && f2->iterations == 2
                                   ? fabs(a - c.d2[(size_t)x * n + y])
                                   : 0;
                if (!(diff <= EPS) || !(diff2 <= EPS))
                    failf(&c, "max-iter 2: d(%u,%u) fast %.17g, reference %.17g, full run's d_2 %.17g",
                          x, y, a, b, c.d2[(size_t)x * n + y]);
                c.worst_exh = fmax(c.worst_exh, fmax(diff, diff2));
            }
        for (uint32_t i = 0; i < N; i++)
            for (uint32_t j = i + 1; j < N; j++) {
                double a = mdpm_metric_pair(f2, i, j), b = mdpm_metric_pair(r2, i, j);
                double diff = fabs(a - b);
                if (!(diff <= EPS))
                    failf(&c, "max-iter 2: D(%u,%u) fast %.17g, reference %.17g", i, j, a, b);
                c.worst_exh = fmax(c.worst_exh, diff);
            }
        mdpm_metric_free(ctx, f2);
        mdpm_metric_free(ctx, r2);
    }

    fprintf(stderr,
            "%s: %u iterations, LPs checked %llu (%llu in %u-pair samples per iteration, %llu in D)"
            ", worst |diff| iterates %.3g, D %.3g, Hausdorff(D) vs d* %.3g, fast vs reference "
            "at max-iter 2 %s%.3g; %.1f s (compile+observer %.1f s, max-iter 2 pair %.1f s)\n",
            s->name, it, (unsigned long long)c.lps, (unsigned long long)lps_iter,
            LP_BUDGET / (na * na) < 2 ? 2 : LP_BUDGET / (na * na), (unsigned long long)lps_D,
            c.worst_iter, c.worst_D, worst_h, exh ? "" : "(not run) ", c.worst_exh, now() - t0, tc,
            tr);

    /* 4. Where affordable: fast and reference to convergence, every iterate. */
    if (env_lists("MDPM_TEST_WHOLE", s->name, whole_by_default(s->name)))
        whole_run(ctx, m, &c, mt);
    else
        fprintf(stderr, "%s: whole run: not run (MDPM_TEST_WHOLE)\n", s->name);

    unsigned nfail = c.nfail;
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, m);
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0);
    assert_int_equal(mdpm_ctx_mem_used(lpctx), 0);
    mdpm_ctx_free(ctx);
    mdpm_ctx_free(lpctx);
    free(hops);
    free(c.d0);
    free(c.last);
    free(c.d2);
    free(c.change);
    free(c.dl);
    if (nfail)
        fail_msg("%s: %u mismatches (first ones above on stderr)", s->name, nfail);
}

/* One test per benchmark model, named after it; the seed of its samples
 * follows its place in the list. */
static void test_model(void **state)
{
    const bench_model *s = *state;
    run_model(s, 0x5eed0001 + (uint64_t)(s - bench_models));
}

/* MDPM_TEST_MODELS: only these models (names separated by commas); for
 * scripts/sanitize.sh, where the big ones would take most of CI's time. */
int main(void)
{
    struct CMUnitTest tests[BENCH_MODELS];
    size_t nt = 0;
    for (size_t k = 0; k < BENCH_MODELS; k++)
        if (env_lists("MDPM_TEST_MODELS", bench_models[k].name, 1))
            tests[nt++] = (struct CMUnitTest){bench_models[k].name, test_model, NULL, NULL,
                                              (void *)&bench_models[k]};
    if (nt < BENCH_MODELS)
        fprintf(stderr, "bench-models: %zu of %zu models (MDPM_TEST_MODELS=%s)\n", nt,
                (size_t)BENCH_MODELS, getenv("MDPM_TEST_MODELS"));
    if (nt == 0) {
        fprintf(stderr, "bench-models: MDPM_TEST_MODELS selects no model\n");
        return 1;
    }
    return _cmocka_run_group_tests("bench-models", tests, nt, NULL, NULL);
}
