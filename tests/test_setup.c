/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
/*
 * test_setup.c -- the compiler's set-up, everything before iteration 1
 * (docs/performance.md, "Set-up"): the triangle test of a given ground
 * matrix against a naive reference, its effect on a compile (whether the
 * LPs transport p - q only), the set-up's progress reports, and cancelling
 * a compile while it sets up.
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

#include "mdpm/mdpm.h"
#include "metric/solver.h" /* mdpm__ground_is_metric(), the pool, the reporter */

static mdpm_ctx *ctx;

static int setup(void **state)
{
    (void)state;
    ctx = mdpm_ctx_new(NULL, NULL);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0);
    mdpm_ctx_free(ctx);
    return 0;
}

static uint64_t rng = 1;
static uint32_t below(uint32_t k)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)((rng >> 33) % k);
}

/* The test as the compiler had it before it was threaded: x, y, z. */
static int naive_metric(const double *d0, uint32_t n)
{
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++)
            for (uint32_t z = 0; z < n; z++)
                if (d0[(size_t)x * n + y] > d0[(size_t)x * n + z] + d0[(size_t)z * n + y] + 1e-12)
                    return 0;
    return 1;
}

/* Progress callbacks: count the calls; cancel_first also cancels the first. */
typedef struct seen {
    unsigned calls, setup_calls, iter_calls;
    int first_setup;          /* the first call's setup flag */
    uint32_t first_iteration; /* and iteration */
    double setup_seconds, last_elapsed;
    int bad;                  /* a report broke the rules of mdpm.h */
} seen;

static int count_calls(void *ud, const mdpm_progress *p)
{
    seen *s = ud;
    if (s->calls++ == 0)
        s->first_setup = p->setup, s->first_iteration = p->iteration;
    if (p->setup) {
        s->setup_calls++;
        /* set-up: iteration 0, no change yet, setup_seconds = elapsed */
        if (p->iteration != 0 || p->final_pass || p->change != -1 || p->setup_seconds != p->elapsed)
            s->bad = 1;
    } else {
        /* after it: setup_seconds fixed, and never more than elapsed */
        if (s->iter_calls++ == 0)
            s->setup_seconds = p->setup_seconds;
        if (p->setup_seconds != s->setup_seconds || p->setup_seconds > p->elapsed || p->iteration == 0)
            s->bad = 1;
    }
    if (p->elapsed < s->last_elapsed)
        s->bad = 1;
    s->last_elapsed = p->elapsed;
    return 0;
}

static int cancel_first(void *ud, const mdpm_progress *p)
{
    count_calls(ud, p);
    return 1;
}

/* mdpm__ground_is_metric() on a pool of `threads`, reporting to o's callback. */
static int is_metric_on(const double *d0, uint32_t n, unsigned threads, const mdpm_compile_opts *o, int *ok)
{
    mdpm_pool pool;
    mdpm_pool_slot slot[4];
    mdpm__pool_init(&pool, threads, slot);
    mdpm_report rep;
    memset(&rep, 0, sizeof rep);
    rep.o = o;
    rep.t0 = rep.last = mdpm__now();
    rep.prog.setup = 1;
    rep.prog.change = rep.prog.bound = -1;
    *ok = -1;
    int rc = mdpm__ground_is_metric(d0, n, &pool, &rep, ok);
    mdpm__pool_fini(&pool);
    return rc;
}

static int metric_answer(const double *d0, uint32_t n, unsigned threads)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    int ok;
    assert_int_equal(is_metric_on(d0, n, threads, &o, &ok), MDPM_OK);
    return ok;
}

/* 0 on the diagonal, 1 elsewhere: a metric whose triples (x, y, z) with z
 * in {x, y} hold with equality. */
static void zero_one(double *d0, uint32_t n)
{
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++)
            d0[(size_t)x * n + y] = x != y;
}

/* zero_one with one violated triple (x, y, z distinct): d(x,z) = d(z,y) =
 * 1/2 and d(x,y) = 1 + margin.  Every other triple still holds (the 1/2s
 * are only ever summed with a 1, or with each other for (x, y, z)), so
 * with margin 2e-12 (past the test's 1e-12) it is the only violation, and
 * with 0.5e-12 there is none.  sym: the transposed triple too. */
static void one_violation(double *d0, uint32_t n, uint32_t x, uint32_t y, uint32_t z, double margin, int sym)
{
    zero_one(d0, n);
    d0[(size_t)x * n + z] = d0[(size_t)z * n + y] = 0.5;
    d0[(size_t)x * n + y] = 1 + margin;
    if (sym) {
        d0[(size_t)z * n + x] = d0[(size_t)y * n + z] = 0.5;
        d0[(size_t)y * n + x] = 1 + margin;
    }
}

/* One triple's case: the answer on `threads` is the naive one, and that
 * one is what the construction says; twins: also the margin within the
 * tolerance (no violation: the whole test runs). */
static void check_triple(double *d0, uint32_t n, uint32_t x, uint32_t y, uint32_t z, unsigned threads, int twins)
{
    for (int sym = 0; sym < 2; sym++)
        for (int violate = !twins; violate < 2; violate++) {
            one_violation(d0, n, x, y, z, violate ? 2e-12 : 0.5e-12, sym);
            int want = naive_metric(d0, n);
            if (want != !violate)
                fail_msg("construction: (%u,%u,%u) sym %d violate %d: naive says %d", x, y, z, sym, violate, want);
            int got = metric_answer(d0, n, threads);
            if (got != want)
                fail_msg("n %u, triple (%u,%u,%u), sym %d, margin %s, %u threads: %d, naive %d", n, x, y, z,
                         sym, violate ? "2e-12" : "0.5e-12", threads, got, want);
        }
}

/* A small matrix (one thread: below the pool's threshold) at every
 * distinct triple, and the diagonal. */
static void test_triangle_small(void **state)
{
    (void)state;
    enum { n = 5 };
    double d0[n * n];
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++)
            for (uint32_t z = 0; z < n; z++)
                if (x != y && y != z && x != z)
                    check_triple(d0, n, x, y, z, 1 + (x + y + z) % 3, 1);
    /* a negative diagonal entry: (x, x, x) and (x, y, x) fail past -1e-12 */
    for (uint32_t x = 0; x < n; x++)
        for (int violate = 0; violate < 2; violate++) {
            zero_one(d0, n);
            d0[x * n + x] = violate ? -2e-12 : -0.25e-12;
            assert_int_equal(naive_metric(d0, n), !violate);
            assert_int_equal(metric_answer(d0, n, 2), !violate);
        }
}

/*
 * A matrix large enough for the pool (n^3 at least SETUP_TICK) and for
 * reports within a row: the violation at the first and the last triples of
 * either loop order (every distinct triple of the first three and last
 * three states, so (0,1,2) and (n-1,n-2,n-3) and their permutations), at
 * the last state's diagonal (the very last triple (n-1, n-1, n-1) of both
 * orders) and at random places, on 1, 2 and 3 threads in turn.
 */
static void test_triangle_positions(void **state)
{
    (void)state;
    const uint32_t n = 170;
    assert_true((uint64_t)n * n * n >= SETUP_TICK);
    double *d0 = malloc((size_t)n * n * sizeof *d0);
    assert_non_null(d0);
    const uint32_t ends[6] = {0, 1, 2, n - 3, n - 2, n - 1};
    for (int a = 0; a < 6; a++)
        for (int b = 0; b < 6; b++)
            for (int c = 0; c < 6; c++)
                if (a != b && b != c && a != c)
                    check_triple(d0, n, ends[a], ends[b], ends[c], 1 + (a + b + c) % 3, (a + 2 * b + c) % 7 == 0);
    for (unsigned t = 0; t < 12; t++) {
        uint32_t x = below(n), y = below(n), z = below(n);
        if (x != y && y != z && x != z)
            check_triple(d0, n, x, y, z, 1 + t % 3, t < 2);
    }
    for (uint32_t x = n - 2; x < n; x++)
        for (unsigned threads = 1; threads <= 3; threads++) {
            zero_one(d0, n);
            d0[(size_t)x * n + x] = -2e-12;
            assert_int_equal(naive_metric(d0, n), 0);
            assert_int_equal(metric_answer(d0, n, threads), 0);
        }
    /* NaN: a comparison with it is never a violation, in either order of
     * the loops (the matrix passes); an infinite entry then fails */
    zero_one(d0, n);
    d0[(size_t)(n - 1) * n + 3] = NAN;
    assert_int_equal(naive_metric(d0, n), 1);
    for (unsigned threads = 1; threads <= 3; threads++)
        assert_int_equal(metric_answer(d0, n, threads), 1);
    d0[(size_t)5 * n + 7] = INFINITY;
    assert_int_equal(naive_metric(d0, n), 0);
    for (unsigned threads = 1; threads <= 3; threads++)
        assert_int_equal(metric_answer(d0, n, threads), 0);
    free(d0);
}

/* The triangle test reports to the callback from the calling thread and
 * stops when it cancels; a callback that does not cancel changes nothing. */
static void test_triangle_cancel(void **state)
{
    (void)state;
    const uint32_t n = 300; /* 27 M comparisons: several ticks */
    double *d0 = malloc((size_t)n * n * sizeof *d0);
    assert_non_null(d0);
    zero_one(d0, n);
    for (unsigned threads = 1; threads <= 2; threads++) {
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.progress_interval = 0;
        seen s = {0};
        o.progress = cancel_first;
        o.progress_ud = &s;
        int ok;
        assert_int_equal(is_metric_on(d0, n, threads, &o, &ok), MDPM_ERR_INTERRUPTED);
        assert_int_equal(s.calls, 1);
        memset(&s, 0, sizeof s);
        o.progress = count_calls;
        assert_int_equal(is_metric_on(d0, n, threads, &o, &ok), MDPM_OK);
        assert_int_equal(ok, 1);
        assert_true(s.calls >= 2);
        assert_false(s.bad);
    }
    free(d0);
}

/* The hops ground of m as a matrix (a metric). */
static double *hops_matrix(const mdpm_model *m)
{
    size_t nn = (size_t)m->n_states * m->n_states;
    double *d0 = malloc(nn * sizeof *d0);
    assert_non_null(d0);
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, d0), 0);
    return d0;
}

static mdpm_metric *compile_with(const mdpm_model *m, const double *gm, int solver)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.tol = 1e-9;
    o.ground = gm ? MDPM_GROUND_FILE : MDPM_GROUND_HOPS;
    o.ground_matrix = gm;
    mdpm_metric *mt;
    int rc = mdpm_compile(ctx, m, &o, &mt);
    if (rc)
        fail_msg("compile: %s: %s", mdpm_strerror(rc), mdpm_last_diag(ctx)->message);
    return mt;
}

/*
 * What the answer decides, seen from outside: a compile with the hops
 * ground given as a matrix is the compile with the computed hops ground to
 * the bit (the test passed: p - q transported, as for the computed ground,
 * which is not tested), and one tiny violation (2e-12 past the test's
 * tolerance, at the last triple of the matrix) turns the reduction off, which the LP
 * counts show: fewer LPs have a closed form when p and q keep their common
 * mass.  Fast and pi.
 */
static void test_triangle_decides_reduce(void **state)
{
    (void)state;
    mdpm_model *m;
    assert_int_equal(mdpm_gen_grid(ctx, 5, 4, 0.2, &m), 0);
    uint32_t n = m->n_states;
    double *gm = hops_matrix(m);
    const int solvers[2] = {MDPM_SOLVER_FAST, MDPM_SOLVER_PI};
    for (int k = 0; k < 2; k++) {
        mdpm_metric *ref = compile_with(m, NULL, solvers[k]);
        mdpm_metric *same = compile_with(m, gm, solvers[k]);
        size_t ntri = (size_t)n * (n - 1) / 2, N = (size_t)n * m->n_actions;
        assert_memory_equal(ref->d, same->d, ntri * sizeof(double));
        assert_memory_equal(ref->D, same->D, N * (N - 1) / 2 * sizeof(double));
        assert_true(ref->lps_solved == same->lps_solved && ref->lps_skipped == same->lps_skipped);
        /* one violation at (n-1, n-2, n-3): d(n-1, n-2) just above the
         * path through n-3 */
        double *bad = malloc((size_t)n * n * sizeof *bad);
        memcpy(bad, gm, (size_t)n * n * sizeof *bad);
        uint32_t x = n - 1, y = n - 2, z = n - 3;
        bad[(size_t)x * n + y] = gm[(size_t)x * n + z] + gm[(size_t)z * n + y] + 2e-12;
        assert_int_equal(naive_metric(bad, n), 0);
        mdpm_metric *off = compile_with(m, bad, solvers[k]);
        if (off->lps_skipped >= ref->lps_skipped)
            fail_msg("solver %d: %llu LPs without an LP with the violation, %llu without", solvers[k],
                     (unsigned long long)off->lps_skipped, (unsigned long long)ref->lps_skipped);
        mdpm_metric_free(ctx, off);
        mdpm_metric_free(ctx, same);
        mdpm_metric_free(ctx, ref);
        free(bad);
    }
    free(gm);
    mdpm_model_free(ctx, m);
}

/*
 * Cancelling the set-up: a callback that cancels on its first call gets
 * that call during the set-up (iteration 0, setup 1) of a model whose
 * set-up takes a noticeable time, and the compile returns
 * MDPM_ERR_INTERRUPTED with no metric.  Before the set-up reported, the
 * first call came with iteration 1, seconds later.  Every wing: the fast
 * and reference solvers on a slippery grid, pi on a chain, and a given
 * ground matrix (the triangle test).
 */
static void cancel_case(const mdpm_model *m, int solver, const double *gm)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.progress_interval = 0;
    o.ground = gm ? MDPM_GROUND_FILE : MDPM_GROUND_HOPS;
    o.ground_matrix = gm;
    seen s = {0};
    o.progress = cancel_first;
    o.progress_ud = &s;
    mdpm_metric *mt = (mdpm_metric *)&s;
    double t0 = mdpm__now();
    assert_int_equal(mdpm_compile(ctx, m, &o, &mt), MDPM_ERR_INTERRUPTED);
    double took = mdpm__now() - t0;
    assert_null(mt);
    assert_int_equal(s.calls, 1);
    if (!s.first_setup || s.first_iteration != 0)
        fail_msg("solver %d: the first report came with setup %d, iteration %u", solver, s.first_setup,
                 s.first_iteration);
    assert_false(s.bad);
    /* the set-up takes seconds here; cancelled at its first report, the
     * compile returns within a fraction of it */
    if (took > 1.0)
        fail_msg("solver %d: cancelled at the first report, it returned after %.2f s", solver, took);
}

static void test_cancel_setup(void **state)
{
    (void)state;
    mdpm_model *grid, *chain;
    assert_int_equal(mdpm_gen_grid(ctx, 30, 30, 0.2, &grid), 0);
    cancel_case(grid, MDPM_SOLVER_FAST, NULL);
    cancel_case(grid, MDPM_SOLVER_REFERENCE, NULL);
    double *gm = hops_matrix(grid);
    cancel_case(grid, MDPM_SOLVER_FAST, gm);
    free(gm);
    mdpm_model_free(ctx, grid);
    assert_int_equal(mdpm_gen_random(ctx, 1500, 1, 4.0 / 1500, 6.0 / 1500, 1, &chain), 0);
    cancel_case(chain, MDPM_SOLVER_PI, NULL);
    mdpm_model_free(ctx, chain);
}

/* Cancel at the k-th call (cancel_at.k). */
typedef struct cancel_at {
    seen s;
    unsigned k;
} cancel_at;

static int cancel_kth(void *ud, const mdpm_progress *p)
{
    cancel_at *c = ud;
    count_calls(&c->s, p);
    return c->s.calls >= c->k || !p->setup; /* k = UINT32_MAX: count the set-up's */
}

/*
 * Every set-up report cancels: on a model whose set-up reports S times
 * (each phase, its arrays and its sweeps), a cancel at the k-th report, for
 * every k up to S, returns MDPM_ERR_INTERRUPTED at once (no report after
 * it), with no metric and nothing left allocated (the group's teardown
 * checks).  A phase that went on after its reporter said stop fails here.
 * One thread: the triangle test reports from the calling thread's rows,
 * which on more threads are not the same from run to run.
 */
static void cancel_every(const mdpm_model *m, int solver, const double *gm, double gamma)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.gamma = gamma;
    o.ground_weight = 0.1;
    o.threads = 1;
    o.progress_interval = 0;
    o.ground = gm ? MDPM_GROUND_FILE : MDPM_GROUND_HOPS;
    o.ground_matrix = gm;
    cancel_at c;
    memset(&c, 0, sizeof c);
    c.k = UINT32_MAX;
    o.progress = cancel_kth;
    o.progress_ud = &c;
    mdpm_metric *mt;
    assert_int_equal(mdpm_compile(ctx, m, &o, &mt), MDPM_ERR_INTERRUPTED);
    unsigned S = c.s.setup_calls;
    assert_int_equal(c.s.calls, S + 1); /* and iteration 1's first */
    assert_true(S >= 3);
    for (unsigned k = 1; k <= S; k = k < 6 ? k + 1 : k == S ? S + 1 : k + S / 6 < S ? k + S / 6 : S) {
        memset(&c, 0, sizeof c);
        c.k = k;
        mt = (mdpm_metric *)&c;
        int rc = mdpm_compile(ctx, m, &o, &mt);
        if (rc != MDPM_ERR_INTERRUPTED || c.s.calls != k || c.s.setup_calls != k || mt)
            fail_msg("solver %d, cancel at set-up report %u of %u: rc %d after %u reports", solver, k, S, rc,
                     c.s.calls);
    }
}

static void test_cancel_every_setup_report(void **state)
{
    (void)state;
    mdpm_model *grid, *chain;
    assert_int_equal(mdpm_gen_grid(ctx, 20, 20, 0.2, &grid), 0);
    cancel_every(grid, MDPM_SOLVER_FAST, NULL, 0.9);
    double *gm = hops_matrix(grid);
    cancel_every(grid, MDPM_SOLVER_FAST, gm, 0.9);
    free(gm);
    mdpm_model_free(ctx, grid);
    assert_int_equal(mdpm_gen_random(ctx, 800, 1, 4.0 / 800, 6.0 / 800, 1, &chain), 0);
    cancel_every(chain, MDPM_SOLVER_PI, NULL, 0.9);
    /* gamma = 1: the graph pre-pass and the first policy's evaluation too */
    cancel_every(chain, MDPM_SOLVER_PI, NULL, 1.0);
    mdpm_model_free(ctx, chain);
}

/* A compile that is not cancelled reports its set-up (setup 1, iteration
 * 0) and then setup_seconds, fixed, from iteration 1 on; the metric is the
 * one a compile without a callback makes. */
static void test_setup_reports(void **state)
{
    (void)state;
    mdpm_model *m;
    assert_int_equal(mdpm_gen_grid(ctx, 16, 16, 0.2, &m), 0);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.max_iter = 3;
    mdpm_metric *plain, *mt;
    assert_int_equal(mdpm_compile(ctx, m, &o, &plain), 0);
    seen s = {0};
    o.progress = count_calls;
    o.progress_ud = &s;
    o.progress_interval = 0;
    assert_int_equal(mdpm_compile(ctx, m, &o, &mt), 0);
    assert_false(s.bad);
    assert_true(s.setup_calls >= 1 && s.first_setup == 1);
    assert_true(s.iter_calls >= 4); /* 3 iterations and the final pass */
    assert_true(s.setup_seconds > 0);
    size_t N = (size_t)m->n_states * m->n_actions;
    assert_memory_equal(plain->D, mt->D, N * (N - 1) / 2 * sizeof(double));
    mdpm_metric_free(ctx, mt);
    mdpm_metric_free(ctx, plain);
    mdpm_model_free(ctx, m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_triangle_small),
        cmocka_unit_test(test_triangle_positions),
        cmocka_unit_test(test_triangle_cancel),
        cmocka_unit_test(test_triangle_decides_reduce),
        cmocka_unit_test(test_cancel_setup),
        cmocka_unit_test(test_cancel_every_setup_report),
        cmocka_unit_test(test_setup_reports),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
