/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
/*
 * test_metric.c -- the metric compiler against answers derived by hand and
 * against properties any correct implementation must have: triangle
 * inequality, invariance under relabelling, the fixed-point equation, the
 * contraction bound, lax-bisimilar states at distance 0.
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
#include <sys/stat.h>
#include <unistd.h>

#include "mdpm/mdpm.h"

static uint64_t rng;
static double urand(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng >> 11) / 9007199254740992.0;
}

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
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0); /* every test freed everything */
    mdpm_ctx_free(ctx);
    return 0;
}

/* Deterministic model from a successor table next[s*m + a]. */
static mdpm_model *det_model(uint32_t n, uint32_t m, const uint32_t *next)
{
    double *P = calloc((size_t)n * m * n, sizeof *P);
    for (uint32_t p = 0; p < n * m; p++)
        P[(size_t)p * n + next[p]] = 1.0;
    mdpm_model *mod;
    assert_int_equal(mdpm_model_new(ctx, n, m, P, NULL, NULL, NULL, &mod), 0);
    free(P);
    return mod;
}

static int solver = MDPM_SOLVER_FAST;
static unsigned threads = 0;

static mdpm_metric *compile(const mdpm_model *mod, double gamma, double cg, double cr, int ground,
                            double tol, uint32_t max_iter)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.threads = threads;
    o.gamma = gamma;
    o.ground_weight = cg;
    o.reward_weight = cr;
    o.ground = ground;
    o.tol = tol;
    o.max_iter = max_iter;
    mdpm_metric *mt;
    int rc = mdpm_compile(ctx, mod, &o, &mt);
    if (rc)
        fail_msg("compile failed: %s: %s", mdpm_strerror(rc), mdpm_last_diag(ctx)->message);
    return mt;
}

#define NEAR(a, b, eps)                                                                            \
    do {                                                                                           \
        double a_ = (a), b_ = (b);                                                                 \
        if (!(fabs(a_ - b_) <= (eps)))                                                             \
            fail_msg("%s = %.12g, expected %.12g", #a, a_, b_);                                    \
    } while (0)

/*
 * Fig. 1-like MDP: states 0, 1, 2; actions a, b, c, deterministic:
 *   0: a->0 b->1 c->2    1: a->1 b->0 c->2    2: everything -> 2
 * Every two states are adjacent, so d0 = 1 off the diagonal (hops).
 * With K = d(successors) for point masses:
 *   d(0,2) = c_g + g max(d(0,2), d(1,2)), and likewise d(1,2): both = c_g/(1-g) = 1;
 *   d(0,1) = c_g + g * 0 (each action of 0 has a twin in 1 with the same successor).
 */
static void test_fig1(void **state)
{
    (void)state;
    static const uint32_t next[9] = {0, 1, 2, 1, 0, 2, 2, 2, 2};
    mdpm_model *mod = det_model(3, 3, next);
    for (int k = 0; k < 2; k++) {
        double g = k ? 0.5 : 0.9, cg = 1 - g;
        mdpm_metric *mt = compile(mod, g, NAN, 0, MDPM_GROUND_HOPS, 1e-10, 1000);
        NEAR(mdpm_metric_state(mt, 0, 1), cg, 1e-9);
        NEAR(mdpm_metric_state(mt, 0, 2), 1.0, 1e-9);
        NEAR(mdpm_metric_state(mt, 1, 2), 1.0, 1e-9);
        /* D((x,a),(y,b)) = c_g d0(x,y) + g d*(next(x,a), next(y,b)) */
        for (uint32_t i = 0; i < 9; i++)
            for (uint32_t j = 0; j < 9; j++) {
                uint32_t x = i / 3, y = j / 3;
                double want = i == j ? 0 : cg * (x != y) + g * mdpm_metric_state(mt, next[i], next[j]);
                NEAR(mdpm_metric_pair(mt, i, j), want, 1e-9);
            }
        NEAR(mdpm_metric_pair(mt, 0 * 3 + 0, 1 * 3 + 1), cg, 1e-9);          /* (0,a)-(1,b) */
        NEAR(mdpm_metric_pair(mt, 0 * 3 + 0, 1 * 3 + 0), cg + g * cg, 1e-9); /* (0,a)-(1,a) */
        NEAR(mdpm_metric_pair(mt, 0 * 3 + 0, 0 * 3 + 1), g * cg, 1e-9);      /* (0,a)-(0,b) */
        NEAR(mdpm_metric_pair(mt, 0 * 3 + 0, 2 * 3 + 0), 1.0, 1e-9);         /* (0,a)-(2,a) */
        assert_true(mt->converged);
        assert_true(mt->bound <= 1e-10);
        mdpm_metric_free(ctx, mt);
    }
    mdpm_model_free(ctx, mod);
}

/*
 * A chain 0 -> 1 -> 2 -> 2 with one action: hops d0 = (0,1): 1/2, (1,2): 1/2,
 * (0,2): 1.  d(1,2) = c_g/2; d(0,1) = c_g/2 + g d(1,2); d(0,2) = c_g + g d(1,2).
 */
static void test_chain_hops(void **state)
{
    (void)state;
    static const uint32_t next[3] = {1, 2, 2};
    mdpm_model *mod = det_model(3, 1, next);
    mdpm_metric *mt = compile(mod, 0.9, NAN, 0, MDPM_GROUND_HOPS, 1e-10, 1000);
    NEAR(mdpm_metric_state(mt, 1, 2), 0.05, 1e-9);
    NEAR(mdpm_metric_state(mt, 0, 1), 0.05 + 0.9 * 0.05, 1e-9);
    NEAR(mdpm_metric_state(mt, 0, 2), 0.1 + 0.9 * 0.05, 1e-9);
    mdpm_metric_free(ctx, mt);
    /* zero-one ground: d(1,2) = c_g, d(0,1) = c_g + g c_g, d(0,2) = c_g + g c_g */
    mt = compile(mod, 0.9, NAN, 0, MDPM_GROUND_ZERO_ONE, 1e-10, 1000);
    NEAR(mdpm_metric_state(mt, 1, 2), 0.1, 1e-9);
    NEAR(mdpm_metric_state(mt, 0, 1), 0.19, 1e-9);
    NEAR(mdpm_metric_state(mt, 0, 2), 0.19, 1e-9);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mod);
}

/*
 * Stochastic, one action, zero-one ground, g = 0.9, c_g = 0.1:
 *   0 -> {2: 1/2, 3: 1/2}   1 -> 2   2 -> 2   3 -> 3   4 -> {2: 1/4, 3: 3/4}
 * d(2,3) = 1 (absorbing, distinct); d(1,2) = 0.1; d(1,3) = 0.1 + 0.9 = 1;
 * d(0,1) = d(0,2) = d(0,3) = 0.1 + 0.9/2 = 0.55 (move half the mass across
 * d(2,3) = 1); d(0,4) = 0.1 + 0.9 * 1/4 = 0.325 (move a quarter).
 */
static void test_stochastic_by_hand(void **state)
{
    (void)state;
    double P[25] = {0};
    P[0 * 5 + 2] = 0.5, P[0 * 5 + 3] = 0.5;
    P[1 * 5 + 2] = 1;
    P[2 * 5 + 2] = 1;
    P[3 * 5 + 3] = 1;
    P[4 * 5 + 2] = 0.25, P[4 * 5 + 3] = 0.75;
    mdpm_model *mod;
    assert_int_equal(mdpm_model_new(ctx, 5, 1, P, NULL, NULL, NULL, &mod), 0);
    solver = MDPM_SOLVER_REFERENCE; /* the 0-4 term must be a genuine GLPK LP */
    mdpm_metric *mt = compile(mod, 0.9, NAN, 0, MDPM_GROUND_ZERO_ONE, 1e-10, 1000);
    solver = MDPM_SOLVER_FAST;
    NEAR(mdpm_metric_state(mt, 2, 3), 1.0, 1e-8);
    NEAR(mdpm_metric_state(mt, 1, 2), 0.1, 1e-9);
    NEAR(mdpm_metric_state(mt, 1, 3), 1.0, 1e-8);
    NEAR(mdpm_metric_state(mt, 0, 1), 0.55, 1e-8);
    NEAR(mdpm_metric_state(mt, 0, 2), 0.55, 1e-8);
    NEAR(mdpm_metric_state(mt, 0, 3), 0.55, 1e-8);
    NEAR(mdpm_metric_state(mt, 0, 4), 0.325, 1e-8);
    assert_true(mt->lps_solved > 0); /* the 0-4 term is a genuine LP */
    mdpm_metric_free(ctx, mt);
    mt = compile(mod, 0.9, NAN, 0, MDPM_GROUND_ZERO_ONE, 1e-10, 1000); /* fast path */
    NEAR(mdpm_metric_state(mt, 0, 4), 0.325, 1e-8);
    NEAR(mdpm_metric_state(mt, 0, 1), 0.55, 1e-8);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mod);
}

/* A random MDP: each row reaches a random 20-60 % of states. */
static mdpm_model *random_model(uint32_t n, uint32_t m, int with_rewards)
{
    double *P = calloc((size_t)n * m * n, sizeof *P), *R = calloc((size_t)n * m * n, sizeof *R);
    for (uint32_t p = 0; p < n * m; p++) {
        double s = 0;
        for (uint32_t t = 0; t < n; t++) {
            double u = urand();
            P[(size_t)p * n + t] = u < 0.4 ? urand() : 0.0;
            s += P[(size_t)p * n + t];
            R[(size_t)p * n + t] = with_rewards ? 2 * urand() - 1 : 0;
        }
        if (s == 0)
            P[(size_t)p * n + (p % n)] = s = 1;
        for (uint32_t t = 0; t < n; t++)
            P[(size_t)p * n + t] /= s;
    }
    mdpm_model *mod;
    assert_int_equal(mdpm_model_new(ctx, n, m, P, R, NULL, NULL, &mod), 0);
    free(P);
    free(R);
    return mod;
}

static double hausdorff_of_D(const mdpm_metric *mt, uint32_t x, uint32_t y)
{
    uint32_t m = mt->n_actions;
    double h = 0;
    for (int dir = 0; dir < 2; dir++)
        for (uint32_t a = 0; a < m; a++) {
            double mn = INFINITY;
            for (uint32_t b = 0; b < m; b++) {
                uint32_t i = dir ? y * m + a : x * m + a, j = dir ? x * m + b : y * m + b;
                mn = fmin(mn, mdpm_metric_pair(mt, i, j));
            }
            h = fmax(h, mn);
        }
    return h;
}

static void test_random_properties(void **state)
{
    (void)state;
    rng = 7;
    for (int trial = 0; trial < 4; trial++) {
        uint32_t n = 6 + trial, m = 2 + trial % 2;
        mdpm_model *mod = random_model(n, m, trial % 2);
        double g = trial < 2 ? 0.9 : 0.6, cr = trial % 2 ? 0.05 : 0;
        double cg = 1 - g - cr;
        mdpm_metric *mt = compile(mod, g, cg, cr, trial == 3 ? MDPM_GROUND_ZERO_ONE : MDPM_GROUND_HOPS,
                                  1e-9, 1000);
        double *d0 = calloc((size_t)n * n, sizeof *d0);
        assert_int_equal(mdpm_ground_compute(ctx, mod, trial == 3 ? MDPM_GROUND_ZERO_ONE : MDPM_GROUND_HOPS, d0), 0);
        uint32_t N = n * m;
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t y = 0; y < n; y++) {
                double dxy = mdpm_metric_state(mt, x, y);
                assert_true(dxy == mdpm_metric_state(mt, y, x));
                assert_true(dxy >= 0 && dxy <= 1 + 1e-12); /* c_r|dr| <= c_r*2 here, still <= 1 */
                assert_true(dxy >= cg * d0[x * n + y] - 1e-12);
                for (uint32_t z = 0; z < n; z++)
                    assert_true(dxy <= mdpm_metric_state(mt, x, z) + mdpm_metric_state(mt, z, y) + 1e-9);
                /* fixed point: H over D is d_{N+1}, within g * last change of d_N */
                if (x != y)
                    NEAR(hausdorff_of_D(mt, x, y), dxy, g * mt->last_change + 1e-12);
            }
        for (uint32_t i = 0; i < N; i++)
            for (uint32_t j = 0; j < N; j++) {
                double dij = mdpm_metric_pair(mt, i, j);
                assert_true(dij >= 0);
                assert_true(dij >= cg * d0[(i / m) * n + j / m] - 1e-12);
                for (uint32_t k = 0; k < N; k += 3)
                    assert_true(dij <= mdpm_metric_pair(mt, i, k) + mdpm_metric_pair(mt, k, j) + 1e-9);
            }
        free(d0);
        mdpm_metric_free(ctx, mt);
        mdpm_model_free(ctx, mod);
    }
}

/* Relabelling states and actions permutes the metric and changes nothing else. */
static void test_permutation_invariance(void **state)
{
    (void)state;
    rng = 99;
    uint32_t n = 7, m = 3;
    mdpm_model *mod = random_model(n, m, 1);
    uint32_t ps[7] = {3, 6, 0, 5, 1, 2, 4}, pa[3] = {2, 0, 1};
    double *P = calloc((size_t)n * m * n, sizeof *P), *R = calloc((size_t)n * m * n, sizeof *R);
    for (uint32_t s = 0; s < n; s++)
        for (uint32_t a = 0; a < m; a++)
            for (uint32_t t = 0; t < n; t++) {
                size_t src = ((size_t)s * m + a) * n + t, dst = ((size_t)ps[s] * m + pa[a]) * n + ps[t];
                P[dst] = mod->P[src];
                R[dst] = mod->R[src];
            }
    mdpm_model *perm;
    assert_int_equal(mdpm_model_new(ctx, n, m, P, R, NULL, NULL, &perm), 0);
    free(P);
    free(R);
    mdpm_metric *a = compile(mod, 0.8, 0.1, 0.1, MDPM_GROUND_HOPS, 1e-10, 1000);
    mdpm_metric *b = compile(perm, 0.8, 0.1, 0.1, MDPM_GROUND_HOPS, 1e-10, 1000);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++)
            NEAR(mdpm_metric_state(b, ps[x], ps[y]), mdpm_metric_state(a, x, y), 1e-9);
    for (uint32_t i = 0; i < n * m; i++)
        for (uint32_t j = 0; j < n * m; j++)
            NEAR(mdpm_metric_pair(b, ps[i / m] * m + pa[i % m], ps[j / m] * m + pa[j % m]),
                 mdpm_metric_pair(a, i, j), 1e-9);
    mdpm_metric_free(ctx, a);
    mdpm_metric_free(ctx, b);
    mdpm_model_free(ctx, mod);
    mdpm_model_free(ctx, perm);
}

/*
 * Lax bisimulation: state k+i copies state i with its actions relabelled by a
 * per-state permutation (same successor distributions, same rewards).  With
 * no ground term (c_g = 0) the copies are at distance 0 -- while distinct
 * originals are not.
 */
static void test_lax_bisimilar_at_zero(void **state)
{
    (void)state;
    rng = 2024;
    uint32_t k = 4, n = 2 * k, m = 3;
    double *P = calloc((size_t)n * m * n, sizeof *P), *R = calloc((size_t)n * m * n, sizeof *R);
    for (uint32_t s = 0; s < k; s++)
        for (uint32_t a = 0; a < m; a++) {
            double sum = 0;
            for (uint32_t t = 0; t < n; t++)
                sum += (P[((size_t)s * m + a) * n + t] = urand() < 0.5 ? urand() : 0);
            if (sum == 0)
                P[((size_t)s * m + a) * n + s] = sum = 1;
            for (uint32_t t = 0; t < n; t++) {
                P[((size_t)s * m + a) * n + t] /= sum;
                R[((size_t)s * m + a) * n + t] = urand();
            }
            uint32_t b = (a + s + 1) % m; /* the copy's label for a */
            memcpy(P + ((size_t)(k + s) * m + b) * n, P + ((size_t)s * m + a) * n, n * sizeof *P);
            memcpy(R + ((size_t)(k + s) * m + b) * n, R + ((size_t)s * m + a) * n, n * sizeof *R);
        }
    mdpm_model *mod;
    assert_int_equal(mdpm_model_new(ctx, n, m, P, R, NULL, NULL, &mod), 0);
    free(P);
    free(R);
    mdpm_metric *mt = compile(mod, 0.9, 0.0, 0.1, MDPM_GROUND_HOPS, 1e-9, 2000);
    for (uint32_t s = 0; s < k; s++) {
        assert_true(mdpm_metric_state(mt, s, k + s) <= 1e-8);
        /* the relabelled pair is at 0 too: D((s,a),(k+s,b(a))) */
        for (uint32_t a = 0; a < m; a++)
            assert_true(mdpm_metric_pair(mt, s * m + a, (k + s) * m + (a + s + 1) % m) <= 1e-8);
    }
    for (uint32_t s = 0; s < k; s++)
        for (uint32_t t = s + 1; t < k; t++)
            assert_true(mdpm_metric_state(mt, s, t) > 1e-4);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mod);
}

/* Identical rows and rewards: d*(x,y) is exactly the ground term c_g d0(x,y). */
static void test_identical_rows(void **state)
{
    (void)state;
    static const uint32_t next[8] = {2, 3, 2, 3, 0, 1, 2, 3}; /* states 0 and 1 identical */
    mdpm_model *mod = det_model(4, 2, next);
    double d0[16];
    assert_int_equal(mdpm_ground_compute(ctx, mod, MDPM_GROUND_HOPS, d0), 0);
    mdpm_metric *mt = compile(mod, 0.9, NAN, 0, MDPM_GROUND_HOPS, 1e-10, 1000);
    NEAR(mdpm_metric_state(mt, 0, 1), 0.1 * d0[0 * 4 + 1], 1e-12);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mod);
}

/* gamma = 0: one application of F is exact: d = Hausdorff of c_r|dr| + c_g d0. */
static void test_gamma_zero_closed_form(void **state)
{
    (void)state;
    rng = 5;
    uint32_t n = 6, m = 3;
    mdpm_model *mod = random_model(n, m, 1);
    double d0[36];
    assert_int_equal(mdpm_ground_compute(ctx, mod, MDPM_GROUND_HOPS, d0), 0);
    mdpm_metric *mt = compile(mod, 0.0, 0.6, 0.4, MDPM_GROUND_HOPS, 1e-6, 1000);
    assert_int_equal(mt->lps_solved, 0);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++) {
            double h = 0;
            for (int dir = 0; dir < 2; dir++)
                for (uint32_t a = 0; a < m; a++) {
                    double mn = INFINITY;
                    for (uint32_t b = 0; b < m; b++) {
                        double rx = mod->r[(dir ? y : x) * m + a], ry = mod->r[(dir ? x : y) * m + b];
                        mn = fmin(mn, 0.4 * fabs(rx - ry) + 0.6 * d0[x * n + y]);
                    }
                    h = fmax(h, mn);
                }
            NEAR(mdpm_metric_state(mt, x, y), x == y ? 0 : h, 1e-12);
        }
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mod);
}

/* The bound recorded after k iterations really bounds |d_k - d*|. */
static void test_contraction_bound(void **state)
{
    (void)state;
    rng = 31;
    uint32_t n = 6, m = 2;
    mdpm_model *mod = random_model(n, m, 0);
    mdpm_metric *truth = compile(mod, 0.8, NAN, 0, MDPM_GROUND_HOPS, 1e-12, 5000);
    assert_true(truth->converged);
    for (uint32_t k = 1; k <= 10; k++) {
        mdpm_metric *mt = compile(mod, 0.8, NAN, 0, MDPM_GROUND_HOPS, 1e-12, k);
        assert_int_equal(mt->iterations, k);
        assert_false(mt->converged);
        assert_true(mt->bound_valid);
        NEAR(mt->bound, 0.8 / 0.2 * mt->last_change, 1e-15);
        double err = 0;
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t y = 0; y < n; y++)
                err = fmax(err, fabs(mdpm_metric_state(mt, x, y) - mdpm_metric_state(truth, x, y)));
        if (err > mt->bound + 1e-11)
            fail_msg("k=%u: |d_k - d*| = %.3g exceeds the recorded bound %.3g", k, err, mt->bound);
        mdpm_metric_free(ctx, mt);
    }
    /* The stopping rule is exactly |d_N - d_{N-1}| <= tol (1-g)/g: it holds at
     * N and fails at N-1. */
    double tol = 1e-4, thr = tol * 0.2 / 0.8;
    mdpm_metric *stop = compile(mod, 0.8, NAN, 0, MDPM_GROUND_HOPS, tol, 5000);
    assert_true(stop->converged);
    assert_true(stop->last_change <= thr);
    assert_true(stop->iterations >= 2);
    mdpm_metric *before = compile(mod, 0.8, NAN, 0, MDPM_GROUND_HOPS, tol, stop->iterations - 1);
    assert_true(before->last_change > thr);
    assert_false(before->converged);
    mdpm_metric_free(ctx, before);
    mdpm_metric_free(ctx, stop);
    mdpm_metric_free(ctx, truth);
    mdpm_model_free(ctx, mod);
}

/* The fast solver against the reference (fresh GLPK per LP): the same
 * metric within 1e-9, on models with and without rewards and with a ground
 * file that is not a metric (where the fast path must not reduce to p - q). */
static void test_fast_equals_reference(void **state)
{
    (void)state;
    rng = 77;
    for (int trial = 0; trial < 5; trial++) {
        uint32_t n = 7 + trial, m = 2 + trial % 3;
        mdpm_model *mod = random_model(n, m, trial % 2);
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.gamma = trial == 4 ? 0.95 : 0.85;
        o.reward_weight = trial % 2 ? 0.05 : 0;
        o.tol = 1e-9;
        double *gm = NULL;
        if (trial == 3) { /* a ground "distance" that breaks the triangle inequality */
            gm = calloc((size_t)n * n, sizeof *gm);
            for (uint32_t x = 0; x < n; x++)
                for (uint32_t y = 0; y < n; y++)
                    gm[x * n + y] = x == y ? 0 : ((x + y) % 3 == 0 ? 1.0 : 0.05);
            o.ground = MDPM_GROUND_FILE;
            o.ground_matrix = gm;
        }
        mdpm_metric *ref, *fast;
        o.solver = MDPM_SOLVER_REFERENCE;
        assert_int_equal(mdpm_compile(ctx, mod, &o, &ref), 0);
        o.solver = MDPM_SOLVER_FAST;
        assert_int_equal(mdpm_compile(ctx, mod, &o, &fast), 0);
        assert_int_equal(ref->iterations, fast->iterations);
        for (uint32_t i = 0; i < n * m; i++)
            for (uint32_t j = 0; j < n * m; j++)
                NEAR(mdpm_metric_pair(fast, i, j), mdpm_metric_pair(ref, i, j), 1e-9);
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t y = 0; y < n; y++)
                NEAR(mdpm_metric_state(fast, x, y), mdpm_metric_state(ref, x, y), 1e-9);
        assert_true(fast->lps_warm > 0 || fast->lps_solved == 0);
        mdpm_metric_free(ctx, ref);
        mdpm_metric_free(ctx, fast);
        free(gm);
        mdpm_model_free(ctx, mod);
    }
}

/* ------------------------------------------------------- duplicate actions */

/* Every value of two metrics of the same model: d* (the diagonal included)
 * and D (same-state pairs and the diagonal included) within eps, and the
 * same iteration count.  Returns the largest difference. */
static double same_metric(const mdpm_metric *a, const mdpm_metric *b, double eps, const char *what)
{
    assert_int_equal(a->n_states, b->n_states);
    assert_int_equal(a->n_actions, b->n_actions);
    if (a->iterations != b->iterations)
        fail_msg("%s: %u iterations against %u", what, a->iterations, b->iterations);
    uint32_t n = a->n_states, N = n * a->n_actions;
    double worst = 0;
    for (int pairs = 0; pairs < 2; pairs++) /* d*, then D */
        for (uint32_t i = 0, k = pairs ? N : n; i < k; i++)
            for (uint32_t j = 0; j < k; j++) {
                double u = pairs ? mdpm_metric_pair(a, i, j) : mdpm_metric_state(a, i, j);
                double v = pairs ? mdpm_metric_pair(b, i, j) : mdpm_metric_state(b, i, j);
                if (!(fabs(u - v) <= eps))
                    fail_msg("%s: %s(%u,%u) = %.17g against %.17g", what, pairs ? "D" : "d*", i, j, u, v);
                worst = fmax(worst, fabs(u - v));
            }
    return worst;
}

/* d* of two models with the same states (their actions may differ), within
 * eps; returns the largest difference.  eps < 0: no bound, just measure. */
static double same_states(const mdpm_metric *a, const mdpm_metric *b, double eps, const char *what)
{
    assert_int_equal(a->n_states, b->n_states);
    uint32_t n = a->n_states;
    double worst = 0;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++) {
            double u = mdpm_metric_state(a, x, y), v = mdpm_metric_state(b, x, y);
            if (eps >= 0 && !(fabs(u - v) <= eps))
                fail_msg("%s: d*(%u,%u) = %.17g against %.17g", what, x, y, u, v);
            worst = fmax(worst, fabs(u - v));
        }
    return worst;
}

/* Gamma 0.9, c_g = 1 - gamma, hops, run to convergence, with one solver. */
static mdpm_metric *converged(const mdpm_model *mod, int which, double cr)
{
    solver = which;
    mdpm_metric *mt = compile(mod, 0.9, NAN, cr, MDPM_GROUND_HOPS, 1e-9, 5000);
    solver = MDPM_SOLVER_FAST;
    assert_true(mt->converged);
    return mt;
}

static void free_metrics(mdpm_metric *a, mdpm_metric *b, mdpm_metric *c, mdpm_metric *d)
{
    mdpm_metric_free(ctx, a);
    mdpm_metric_free(ctx, b);
    mdpm_metric_free(ctx, c);
    mdpm_metric_free(ctx, d);
}

/* The model with dup[s*m + a] = the action of `base` whose row state s's
 * action a copies (P and R both), over base's n states. */
static mdpm_model *copy_actions(const mdpm_model *base, uint32_t m, const uint32_t *dup,
                                const double *shift)
{
    uint32_t n = base->n_states, m0 = base->n_actions;
    double *P = calloc((size_t)n * m * n, sizeof *P), *R = calloc((size_t)n * m * n, sizeof *R);
    for (uint32_t s = 0; s < n; s++)
        for (uint32_t a = 0; a < m; a++) {
            size_t dst = ((size_t)s * m + a) * n, src = ((size_t)s * m0 + dup[s * m + a]) * n;
            memcpy(P + dst, base->P + src, n * sizeof *P);
            for (uint32_t t = 0; t < n; t++)
                R[dst + t] = base->R[src + t] + (shift ? shift[s * m + a] : 0);
        }
    mdpm_model *mod;
    assert_int_equal(mdpm_model_new(ctx, n, m, P, R, NULL, NULL, &mod), 0);
    free(P);
    free(R);
    return mod;
}

/*
 * Duplicated actions: the Hausdorff distance sees the set of a state's
 * action distances, not how often each one occurs, so a copy of an action
 * (same row, same expected reward) changes no d*; a copy of the row with
 * another reward is another action as soon as c_r > 0.  On every model
 * here the fast solver must give the reference's metric, within 1e-9 on
 * every value, run to convergence (tol 1e-9), with c_r = 0 and 0.3:
 *   (i)   every state of a random 8 x 3 model gets two exact copies of its
 *         own actions (one state its action copied twice), the five
 *         actions in a per-state order -- and d* is the 8 x 3 model's,
 *         within 1e-12, on both solvers;
 *   (ii)  every state of a random 8 x 2 model gets a third action with the
 *         row of one of its actions and that reward shifted: with c_r = 0
 *         d* is the 8 x 2 model's again, with c_r = 0.3 it is not, and
 *         D((x,a),(x,copy)) = c_r |shift| (identical rows: K = 0);
 *   (iii) mdpm_gen_random 12 x 4 models (three seeds) with random rewards,
 *         some actions' rows copied onto other actions of the same state:
 *         with their rewards, with other rewards, with rewards that differ
 *         only where the row is 0, and a state whose four actions are one.
 */
static void test_duplicate_actions(void **state)
{
    (void)state;
    static const double crs[2] = {0, 0.3};
    char what[96];

    /* (i) exact copies */
    rng = 606;
    uint32_t n = 8;
    mdpm_model *base = random_model(n, 3, 1);
    uint32_t dup[8 * 5];
    for (uint32_t s = 0; s < n; s++) {
        uint32_t c1 = s % 3 == 0 ? 0 : s % 3 == 1 ? 1 : 2, c2 = s % 3 == 0 ? 0 : s % 3 == 1 ? 2 : 0;
        uint32_t list[5] = {0, 1, 2, c1, c2};
        for (uint32_t a = 0; a < 5; a++)
            dup[s * 5 + a] = list[(a + s) % 5];
    }
    mdpm_model *mod = copy_actions(base, 5, dup, NULL);
    for (int k = 0; k < 2; k++) {
        mdpm_metric *fast = converged(mod, MDPM_SOLVER_FAST, crs[k]);
        mdpm_metric *ref = converged(mod, MDPM_SOLVER_REFERENCE, crs[k]);
        mdpm_metric *fast0 = converged(base, MDPM_SOLVER_FAST, crs[k]);
        mdpm_metric *ref0 = converged(base, MDPM_SOLVER_REFERENCE, crs[k]);
        snprintf(what, sizeof what, "(i) c_r %g: fast vs reference", crs[k]);
        same_metric(fast, ref, 1e-9, what);
        snprintf(what, sizeof what, "(i) c_r %g: fast, copies vs none", crs[k]);
        same_states(fast, fast0, 1e-12, what);
        assert_int_equal(fast->iterations, fast0->iterations);
        snprintf(what, sizeof what, "(i) c_r %g: reference, copies vs none", crs[k]);
        same_states(ref, ref0, 1e-12, what);
        assert_int_equal(ref->iterations, ref0->iterations);
        /* a copy is at D = 0 from its original, and as far as it from the rest */
        for (uint32_t s = 0; s < n; s++)
            for (uint32_t a = 0; a < 5; a++)
                for (uint32_t b = 0; b < 5; b++) {
                    if (a == b || dup[s * 5 + a] != dup[s * 5 + b])
                        continue;
                    for (int f = 0; f < 2; f++) {
                        const mdpm_metric *mt = f ? ref : fast;
                        if (mdpm_metric_pair(mt, s * 5 + a, s * 5 + b) != 0)
                            fail_msg("(i) c_r %g: D((%u,%u),(%u,%u)) = %.17g for a copy", crs[k],
                                     s, a, s, b, mdpm_metric_pair(mt, s * 5 + a, s * 5 + b));
                        for (uint32_t j = 0; j < n * 5; j++)
                            NEAR(mdpm_metric_pair(mt, s * 5 + a, j), mdpm_metric_pair(mt, s * 5 + b, j),
                                 1e-12);
                    }
                }
        free_metrics(fast, ref, fast0, ref0);
    }
    mdpm_model_free(ctx, mod);
    mdpm_model_free(ctx, base);

    /* (ii) the same rows with other rewards */
    rng = 707;
    base = random_model(n, 2, 1);
    double shift[8 * 3];
    for (uint32_t s = 0; s < n; s++) {
        uint32_t at = s % 3, orig = 0; /* the copy's place among the three */
        for (uint32_t a = 0; a < 3; a++) {
            dup[s * 3 + a] = a == at ? s % 2 : orig++;
            shift[s * 3 + a] = a == at ? 0.5 + 0.25 * (s % 4) : 0;
        }
    }
    mod = copy_actions(base, 3, dup, shift);
    for (int k = 0; k < 2; k++) {
        double cr = crs[k];
        mdpm_metric *fast = converged(mod, MDPM_SOLVER_FAST, cr);
        mdpm_metric *ref = converged(mod, MDPM_SOLVER_REFERENCE, cr);
        mdpm_metric *fast0 = converged(base, MDPM_SOLVER_FAST, cr);
        mdpm_metric *ref0 = converged(base, MDPM_SOLVER_REFERENCE, cr);
        snprintf(what, sizeof what, "(ii) c_r %g: fast vs reference", cr);
        same_metric(fast, ref, 1e-9, what);
        snprintf(what, sizeof what, "(ii) c_r %g: copies vs none", cr);
        if (cr == 0) { /* rewards unseen: the copies are exact */
            same_states(fast, fast0, 1e-12, what);
            same_states(ref, ref0, 1e-12, what);
        } else { /* another action: d* moves (by far more than any rounding) */
            double df = same_states(fast, fast0, -1, what), dr = same_states(ref, ref0, -1, what);
            if (!(df > 1e-3 && dr > 1e-3))
                fail_msg("%s: d* moved only %.3g (fast), %.3g (reference)", what, df, dr);
        }
        for (uint32_t s = 0; s < n; s++) /* the copy at s % 3, its original at a */
            for (uint32_t at = s % 3, a = 0; a < 3; a++)
                if (a != at && dup[s * 3 + a] == dup[s * 3 + at])
                    for (int f = 0; f < 2; f++)
                        NEAR(mdpm_metric_pair(f ? ref : fast, s * 3 + a, s * 3 + at),
                             cr * shift[s * 3 + at], 1e-12);
        free_metrics(fast, ref, fast0, ref0);
    }
    mdpm_model_free(ctx, mod);
    mdpm_model_free(ctx, base);

    /* (iii) generated models, rows copied within states */
    n = 12;
    const uint32_t m = 4;
    for (uint64_t seed = 1; seed <= 3; seed++) {
        mdpm_model *g;
        assert_int_equal(mdpm_gen_random(ctx, n, m, 0.2, 0.4, seed, &g), 0);
        rng = 808 + seed;
        size_t len = (size_t)n * m * n;
        double *P = malloc(len * sizeof *P), *R = malloc(len * sizeof *R);
        memcpy(P, g->P, len * sizeof *P);
        for (size_t i = 0; i < len; i++)
            R[i] = 2 * urand() - 1;
        for (uint32_t s = 0; s < n; s++) {
            double *Ps = P + (size_t)s * m * n, *Rs = R + (size_t)s * m * n;
            uint32_t from = (uint32_t)(urand() * m), to = (from + 1 + (uint32_t)(urand() * (m - 1))) % m;
            switch (s % 4) {
            case 0: /* one action, four times */
                for (uint32_t a = 0; a < m; a++)
                    if (a != from) {
                        memcpy(Ps + a * n, Ps + from * n, n * sizeof *P);
                        memcpy(Rs + a * n, Rs + from * n, n * sizeof *R);
                    }
                break;
            case 1: /* an exact copy, and one whose rewards differ where P is 0 */
                memcpy(Ps + to * n, Ps + from * n, n * sizeof *P);
                memcpy(Rs + to * n, Rs + from * n, n * sizeof *R);
                for (uint32_t a = 0; a < m; a++)
                    if (a != from && a != to) {
                        memcpy(Ps + a * n, Ps + from * n, n * sizeof *P);
                        memcpy(Rs + a * n, Rs + from * n, n * sizeof *R);
                        for (uint32_t t = 0; t < n; t++)
                            if (Ps[from * n + t] == 0)
                                Rs[a * n + t] = 2 * urand() - 1;
                        break;
                    }
                break;
            case 2: { /* the row copied with its own rewards; the other two an exact pair */
                uint32_t u = m, v = m;
                for (uint32_t a = 0; a < m; a++)
                    if (a != from && a != to)
                        *(u == m ? &u : &v) = a;
                memcpy(Ps + to * n, Ps + from * n, n * sizeof *P);
                memcpy(Ps + v * n, Ps + u * n, n * sizeof *P);
                memcpy(Rs + v * n, Rs + u * n, n * sizeof *R);
                break;
            }
            default: /* no copies */
                break;
            }
        }
        mdpm_model *mod3;
        assert_int_equal(mdpm_model_new(ctx, n, m, P, R, NULL, NULL, &mod3), 0);
        free(P);
        free(R);
        for (int k = 0; k < 2; k++) {
            mdpm_metric *fast = converged(mod3, MDPM_SOLVER_FAST, crs[k]);
            mdpm_metric *ref = converged(mod3, MDPM_SOLVER_REFERENCE, crs[k]);
            snprintf(what, sizeof what, "(iii) seed %llu, c_r %g: fast vs reference",
                     (unsigned long long)seed, crs[k]);
            same_metric(fast, ref, 1e-9, what);
            mdpm_metric_free(ctx, fast);
            mdpm_metric_free(ctx, ref);
        }
        mdpm_model_free(ctx, mod3);
        mdpm_model_free(ctx, g);
    }
}

/* Bit-identical output for every thread count, on both solvers. */
static void test_threads_bit_identical(void **state)
{
    (void)state;
    rng = 123;
    mdpm_model *mod = random_model(11, 3, 1);
    for (int s = 0; s < 2; s++) {
        mdpm_metric *one = NULL;
        solver = s ? MDPM_SOLVER_REFERENCE : MDPM_SOLVER_FAST;
        for (unsigned t = 1; t <= 4; t++) {
            threads = t;
            mdpm_metric *mt = compile(mod, 0.9, NAN, 0.05, MDPM_GROUND_HOPS, 1e-7, 1000);
            if (!one) {
                one = mt;
                continue;
            }
            size_t np = (size_t)33 * 32 / 2;
            assert_memory_equal(mt->D, one->D, np * sizeof(double));
            assert_memory_equal(mt->d, one->d, (size_t)11 * 10 / 2 * sizeof(double));
            assert_int_equal(mt->iterations, one->iterations);
            mdpm_metric_free(ctx, mt);
        }
        mdpm_metric_free(ctx, one);
    }
    threads = 0;
    solver = MDPM_SOLVER_FAST;
    mdpm_model_free(ctx, mod);
}

static int cancel_at_fourth(void *ud, const mdpm_progress *p)
{
    (void)ud;
    return !p->final_pass && p->iteration >= 4 && p->pairs_done == p->pairs_total;
}

/* progress: the iteration the final pass reports. */
static int record_final(void *ud, const mdpm_progress *p)
{
    if (p->final_pass)
        *(uint32_t *)ud = p->iteration;
    return 0;
}

/* mdpm.h: the final pass reports the number of iterations run + 1, which
 * is max_iter + 1 only when every one of them ran. */
static void test_progress_final_iteration(void **state)
{
    (void)state;
    rng = 12;
    mdpm_model *mod = random_model(6, 2, 0);
    for (uint32_t max_iter = 3; max_iter <= 1000; max_iter += 997) {
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.max_iter = max_iter;
        o.progress = record_final;
        o.progress_interval = 0;
        uint32_t seen = 0;
        o.progress_ud = &seen;
        mdpm_metric *mt;
        assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), 0);
        assert_int_equal(seen, mt->iterations + 1);
        if (max_iter == 3)
            assert_int_equal(mt->iterations, 3); /* did not converge in 3 */
        else
            assert_true(mt->converged && mt->iterations < max_iter);
        mdpm_metric_free(ctx, mt);
    }
    mdpm_model_free(ctx, mod);
}

/* Interrupt after a checkpoint, resume: bit-identical to one run (both solvers). */
static void test_checkpoint_resume(void **state)
{
    (void)state;
    rng = 9;
    mdpm_model *mod = random_model(9, 3, 1);
    char path[] = "/tmp/mdpm-test-ckpt-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    for (int s = 0; s < 2; s++) {
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.solver = s ? MDPM_SOLVER_REFERENCE : MDPM_SOLVER_FAST;
        o.reward_weight = 0.05;
        o.tol = 1e-8;
        mdpm_metric *whole, *resumed, *again;
        assert_int_equal(mdpm_compile(ctx, mod, &o, &whole), 0);
        assert_true(whole->iterations > 6);
        remove(path);
        o.checkpoint_path = path;
        o.checkpoint_every = 2;
        o.progress = cancel_at_fourth;
        o.progress_interval = 0;
        assert_int_equal(mdpm_compile(ctx, mod, &o, &resumed), MDPM_ERR_INTERRUPTED);
        o.progress = NULL;
        o.resume = 1;
        assert_int_equal(mdpm_compile(ctx, mod, &o, &resumed), 0);
        assert_int_equal(resumed->iterations, whole->iterations);
        assert_true(resumed->last_change == whole->last_change);
        size_t np = (size_t)27 * 26 / 2;
        assert_memory_equal(resumed->D, whole->D, np * sizeof(double));
        assert_memory_equal(resumed->d, whole->d, (size_t)9 * 8 / 2 * sizeof(double));
        /* a checkpoint from other parameters is refused, not silently used */
        o.gamma = 0.8;
        assert_int_equal(mdpm_compile(ctx, mod, &o, &again), MDPM_ERR_INVAL);
        assert_non_null(strstr(mdpm_last_diag(ctx)->message, "other parameters"));
        mdpm_metric_free(ctx, whole);
        mdpm_metric_free(ctx, resumed);
    }
    /* a corrupted checkpoint is an error, never a crash or a silent restart */
    FILE *f = fopen(path, "r+b");
    assert_non_null(f);
    fseek(f, 100, SEEK_SET);
    fputc(0x5A, f);
    fclose(f);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = MDPM_SOLVER_REFERENCE;
    o.reward_weight = 0.05;
    o.tol = 1e-8;
    o.checkpoint_path = path;
    o.resume = 1;
    mdpm_metric *mt;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), MDPM_ERR_PARSE);
    remove(path);
    mdpm_model_free(ctx, mod);
}

/* A checkpoint's solver state (bases, last values, anchors) indexes arrays.
 * Every single-byte change with the CRC fixed up -- what a crafted file
 * could do -- must be refused or resume to some metric: never a crash or
 * an out-of-bounds access (scripts/sanitize.sh runs this under ASan). */
/* A fresh name from mkstemp's template path, with no file behind it. */
static void temp_path(char *path)
{
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    remove(path);
}

/* on_iterate: interrupt the compile once iteration *ud has run. */
static int stop_after(void *ud, uint32_t k, const double *d_prev, const double *d_k)
{
    (void)d_prev, (void)d_k;
    return k >= *(const uint32_t *)ud;
}

/* A checkpoint of `mod` after iteration 6 (every 3, stopped at 7) into
 * path, read into buf (cap bytes); o is left set to resume from it. */
static size_t ckpt_after_6(mdpm_model *mod, mdpm_compile_opts *o, const char *path, uint8_t *buf, size_t cap)
{
    mdpm_metric *mt;
    uint32_t stop = 7;
    o->checkpoint_path = path;
    o->checkpoint_every = 3;
    o->on_iterate = stop_after;
    o->on_iterate_ud = &stop;
    assert_int_equal(mdpm_compile(ctx, mod, o, &mt), MDPM_ERR_INTERRUPTED);
    o->on_iterate = NULL;
    o->resume = 1;
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    size_t len = fread(buf, 1, cap, f);
    fclose(f);
    assert_true(len > 112 && len < cap);
    return len;
}

static void write_all(const char *path, const uint8_t *buf, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(buf, 1, len, f), len);
    fclose(f);
}

/* The format's versions (formats/checkpoint.md): a checkpoint written as
 * version 3 (magic MDPMCKP1, the same layout) resumes to the same bytes as
 * one run; version 2 under either magic is refused.  And a checkpoint that
 * exists but cannot be read -- here a directory, which fails for root too
 * -- fails the compile instead of silently starting over. */
static void test_checkpoint_versions(void **state)
{
    (void)state;
    rng = 11;
    mdpm_model *mod = random_model(8, 3, 1);
    char path[] = "/tmp/mdpm-test-ckpt-XXXXXX";
    temp_path(path);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.tol = 1e-9;
    mdpm_metric *whole, *resumed;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &whole), 0);
    /* the file as version 3 wrote it: old magic, version 3, CRC fixed up */
    static uint8_t buf[1 << 20];
    size_t len = ckpt_after_6(mod, &o, path, buf, sizeof buf);
    assert_memory_equal(buf, "MDPMCKPT", 8);
    uint32_t v;
    memcpy(&v, buf + 8, 4);
    assert_int_equal(v, 5);
    /* versions 3 and 4 end the head before version 5's part rows (two
     * u32 at offset 104, here 0 and n) */
    uint32_t rows[2];
    memcpy(rows, buf + 104, 8);
    assert_int_equal(rows[0], 0);
    assert_int_equal(rows[1], 8);
    memmove(buf + 104, buf + 112, len - 112);
    len -= 8;
    for (int variant = 0; variant < 3; variant++) {
        /* 0: version 3 with its magic (resumes); 1: version 2 with the
         * magic of 1-3, 2: version 3 with the new magic (both refused) */
        memcpy(buf, variant == 2 ? "MDPMCKPT" : "MDPMCKP1", 8);
        v = variant == 1 ? 2 : 3;
        memcpy(buf + 8, &v, 4);
        uint32_t crc = mdpm_crc32(0, buf, len - 4);
        memcpy(buf + len - 4, &crc, 4);
        write_all(path, buf, len);
        int rc = mdpm_compile(ctx, mod, &o, &resumed);
        if (variant) {
            assert_int_equal(rc, MDPM_ERR_PARSE);
            assert_non_null(strstr(mdpm_last_diag(ctx)->message, "of this version"));
            continue;
        }
        assert_int_equal(rc, 0);
        assert_int_equal(resumed->iterations, whole->iterations);
        assert_memory_equal(resumed->D, whole->D, (size_t)24 * 23 / 2 * sizeof(double));
        assert_memory_equal(resumed->d, whole->d, (size_t)8 * 7 / 2 * sizeof(double));
        mdpm_metric_free(ctx, resumed);
    }
    remove(path);
    /* unreadable: a directory where the checkpoint should be */
    assert_int_equal(mkdir(path, 0700), 0);
    o.checkpoint_every = 1000; /* no save would fail first */
    assert_int_equal(mdpm_compile(ctx, mod, &o, &resumed), MDPM_ERR_IO);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "read error"));
    assert_int_equal(rmdir(path), 0);
    /* missing: starts from the beginning, the same metric */
    assert_int_equal(mdpm_compile(ctx, mod, &o, &resumed), 0);
    assert_memory_equal(resumed->D, whole->D, (size_t)24 * 23 / 2 * sizeof(double));
    mdpm_metric_free(ctx, resumed);
    mdpm_metric_free(ctx, whole);
    mdpm_model_free(ctx, mod);
}

/* The fast path stores bases in 1-byte cells (two nibbles) when no
 * support exceeds 16 states (formats/checkpoint.md); a checkpoint whose
 * bases are 2-byte cells (an earlier mdpm's) is refused with a message
 * that says so, not as one of "another model". */
static void test_checkpoint_cells(void **state)
{
    (void)state;
    rng = 11;
    mdpm_model *mod = random_model(8, 3, 1);
    char path[] = "/tmp/mdpm-test-ckpt-XXXXXX";
    temp_path(path);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.tol = 1e-9;
    mdpm_metric *mt;
    static uint8_t buf[1 << 19], wide[1 << 20];
    size_t len = ckpt_after_6(mod, &o, path, buf, sizeof buf);
    uint32_t cb, cum_len;
    uint64_t cells;
    memcpy(&cb, buf + 76, 4);
    memcpy(&cells, buf + 80, 8);
    memcpy(&cum_len, buf + 92, 4);
    assert_int_equal(cb, 1); /* supports of at most 8 states */
    assert_true(cells > 0);
    /* the same checkpoint with each nibble pair as two bytes */
    size_t ntri = (size_t)24 * 23 / 2, at = 112 + (size_t)8 * 8 * 8 + (size_t)cum_len * 8 + ntri;
    assert_true(at + cells + 4 <= len);
    memcpy(wide, buf, at);
    for (uint64_t e = 0; e < cells; e++)
        wide[at + 2 * e] = buf[at + e] >> 4, wide[at + 2 * e + 1] = buf[at + e] & 15;
    memcpy(wide + at + 2 * cells, buf + at + cells, len - at - cells);
    size_t wlen = len + cells;
    cb = 2;
    memcpy(wide + 76, &cb, 4);
    uint32_t crc = mdpm_crc32(0, wide, wlen - 4);
    memcpy(wide + wlen - 4, &crc, 4);
    write_all(path, wide, wlen);
    assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), MDPM_ERR_INVAL);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "2-byte cells and this mdpm in 1-byte ones"));
    /* and the checkpoint as written resumes */
    write_all(path, buf, len);
    assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), 0);
    mdpm_metric_free(ctx, mt);
    remove(path);
    mdpm_model_free(ctx, mod);
}

/* Resuming late in a run on a model with duplicate actions (the clusters:
 * noop and walks into walls) gives the bytes of an uninterrupted run.  By
 * iteration 40 the fast solver's anchors have been taken over distinct
 * actions and narrowed; the checkpoint at 40 holds them, the resumed run
 * goes on from them. */
static void test_checkpoint_resume_late(void **state)
{
    (void)state;
    mdpm_model *mod;
    assert_int_equal(mdpm_gen_clusters(ctx, 0.3, &mod), 0);
    char path[] = "/tmp/mdpm-test-ckpt-XXXXXX";
    temp_path(path);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    mdpm_metric *whole, *resumed;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &whole), 0);
    assert_true(whole->iterations > 45);
    uint32_t stop = 45;
    o.checkpoint_path = path;
    o.checkpoint_every = 20;
    o.on_iterate = stop_after;
    o.on_iterate_ud = &stop;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &resumed), MDPM_ERR_INTERRUPTED);
    o.on_iterate = NULL;
    o.resume = 1;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &resumed), 0);
    assert_int_equal(resumed->iterations, whole->iterations);
    size_t N = (size_t)72 * 5;
    assert_memory_equal(resumed->D, whole->D, N * (N - 1) / 2 * sizeof(double));
    assert_memory_equal(resumed->d, whole->d, (size_t)72 * 71 / 2 * sizeof(double));
    mdpm_metric_free(ctx, whole);
    mdpm_metric_free(ctx, resumed);
    remove(path);
    mdpm_model_free(ctx, mod);
}

static void test_checkpoint_crafted(void **state)
{
    (void)state;
    rng = 4242;
    mdpm_model *mod = random_model(6, 3, 1);
    char path[] = "/tmp/mdpm-test-ckpt2-XXXXXX";
    temp_path(path);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.tol = 1e-8;
    o.threads = 1;
    o.checkpoint_path = path;
    o.checkpoint_every = 2;
    o.progress = cancel_at_fourth;
    o.progress_interval = 0;
    mdpm_metric *mt = NULL;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), MDPM_ERR_INTERRUPTED);
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    uint8_t buf[1 << 16];
    size_t len = fread(buf, 1, sizeof buf, f);
    fclose(f);
    assert_true(len > 64 && len < sizeof buf);
    o.progress = NULL;
    o.resume = 1;
    o.checkpoint_every = 0; /* resume from it, write no more */
    unsigned refused = 0, range = 0, resumed = 0;
    for (size_t at = 0; at + 4 < len; at++) {
        uint8_t copy[1 << 16];
        memcpy(copy, buf, len);
        copy[at] ^= 0xA5;
        uint32_t crc = mdpm_crc32(0, copy, len - 4);
        memcpy(copy + len - 4, &crc, 4);
        f = fopen(path, "wb");
        assert_non_null(f);
        assert_int_equal(fwrite(copy, 1, len, f), len);
        fclose(f);
        int rc = mdpm_compile(ctx, mod, &o, &mt);
        if (rc == MDPM_OK) {
            resumed++;
            mdpm_metric_free(ctx, mt);
        } else {
            assert_true(rc == MDPM_ERR_PARSE || rc == MDPM_ERR_INVAL);
            refused++;
            range += strstr(mdpm_last_diag(ctx)->message, "out of range") != NULL;
        }
    }
    remove(path);
    /* the header is compared field by field, and the state is range-checked */
    assert_true(refused > 0 && range > 0 && resumed > 0);
    mdpm_model_free(ctx, mod);
}

static void test_option_checks(void **state)
{
    (void)state;
    mdpm_compile_opts o;
    struct {
        double g, cg, cr, tol;
        uint32_t it;
        int ok;
    } c[] = {
        {0.9, NAN, 0, 1e-6, 10, 1},   {1.0, 0, 0, 1e-6, 10, 1},  {0.0, 1, 0, 1e-6, 10, 1},
        {1.5, NAN, 0, 1e-6, 10, 0},   {-0.1, NAN, 0, 1e-6, 10, 0}, {NAN, 0.1, 0, 1e-6, 10, 0},
        {0.9, -0.1, 0, 1e-6, 10, 0},  {0.9, 0.1, -0.1, 1e-6, 10, 0}, {0.9, 0.6, 0.5, 1e-6, 10, 0},
        {0.9, 0.5, 0.5, 1e-6, 10, 1}, {0.9, NAN, 0, -1, 10, 0},    {0.9, NAN, 0, 1e-6, 0, 1},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        mdpm_compile_opts_default(&o);
        o.gamma = c[i].g;
        o.ground_weight = c[i].cg;
        o.reward_weight = c[i].cr;
        o.tol = c[i].tol;
        o.max_iter = c[i].it;
        int rc = mdpm_compile_opts_check(ctx, &o);
        if ((rc == 0) != c[i].ok)
            fail_msg("case %zu: rc %d", i, rc);
        if (rc)
            assert_true(mdpm_last_diag(ctx)->message[0] != 0);
    }
}

static int cancel_at_second(void *ud, const mdpm_progress *p)
{
    (void)ud;
    return p->iteration >= 2;
}

static void test_cancel(void **state)
{
    (void)state;
    rng = 3;
    mdpm_model *mod = random_model(6, 2, 0);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.progress = cancel_at_second;
    o.progress_interval = 0;
    mdpm_metric *mt = (mdpm_metric *)1;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), MDPM_ERR_INTERRUPTED);
    assert_null(mt);
    mdpm_model_free(ctx, mod);
}

/* A memory limit turns into MDPM_ERR_NOMEM, never a crash or a leak. */
static void test_memory_limit(void **state)
{
    (void)state;
    rng = 4;
    mdpm_model *mod = random_model(8, 3, 0);
    size_t base = mdpm_ctx_mem_used(ctx);
    int saw_nomem = 0;
    for (size_t lim = base + 64; lim < base + 200000; lim = lim * 5 / 4) {
        mdpm_ctx_set_mem_limit(ctx, lim);
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.max_iter = 3;
        mdpm_metric *mt;
        int rc = mdpm_compile(ctx, mod, &o, &mt);
        mdpm_ctx_set_mem_limit(ctx, 0);
        if (rc == MDPM_ERR_NOMEM) {
            saw_nomem = 1;
            assert_int_equal(mdpm_ctx_mem_used(ctx), base);
        } else {
            assert_int_equal(rc, 0);
            mdpm_metric_free(ctx, mt);
            break;
        }
    }
    assert_true(saw_nomem);
    mdpm_model_free(ctx, mod);
}

/* Under a memory limit the cluster world's compile, which keeps a program
 * store of a few MB for its closed-form pairs, either fails with
 * MDPM_ERR_NOMEM and gives every byte back, or succeeds with d* and D
 * identical to the bit to an unlimited compile: a store that cannot be
 * allocated is slower, not wrong.  The ladder reaches limits some MB below
 * the unlimited peak, so some successful compiles ran without it.  At
 * gamma 0.9 the store's anchored records last to convergence; at 0.97 the
 * anchors' slack is capped below how far d still moves, so records run out
 * by the thousand and hand their pairs back to the row path (bounded_row()),
 * and the two must still agree to the bit. */
static void memory_limit_store(double gamma)
{
    mdpm_ctx *cx = mdpm_ctx_new(NULL, NULL); /* a peak of its own */
    mdpm_model *mod;
    assert_non_null(cx);
    assert_int_equal(mdpm_gen_clusters(cx, 0.3, &mod), 0);
    size_t N = (size_t)mod->n_states * mod->n_actions, n = mod->n_states;
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.threads = 1;
    o.gamma = gamma;
    size_t base = mdpm_ctx_mem_used(cx);
    mdpm_metric *full;
    assert_int_equal(mdpm_compile(cx, mod, &o, &full), 0);
    size_t peak = mdpm_ctx_mem_peak(cx) - base, low_ok = SIZE_MAX;
    int ok = 0, nomem = 0;
    for (size_t lim = peak; lim > peak / 2; lim -= peak / 24) {
        mdpm_metric *mt;
        size_t before = mdpm_ctx_mem_used(cx);
        mdpm_ctx_set_mem_limit(cx, before + lim);
        int rc = mdpm_compile(cx, mod, &o, &mt);
        mdpm_ctx_set_mem_limit(cx, 0);
        if (rc == MDPM_ERR_NOMEM) {
            nomem++;
            assert_int_equal(mdpm_ctx_mem_used(cx), before);
            continue;
        }
        assert_int_equal(rc, 0);
        assert_memory_equal(mt->D, full->D, N * (N - 1) / 2 * sizeof(double));
        assert_memory_equal(mt->d, full->d, n * (n - 1) / 2 * sizeof(double));
        ok++;
        low_ok = lim;
        mdpm_metric_free(cx, mt);
    }
    fprintf(stderr,
            "memory limit, clusters, gamma %g: peak %zu bytes; %d compiles identical (lowest limit %zu), %d out of memory\n",
            gamma, peak, ok, low_ok, nomem);
    assert_true(ok > 0 && nomem > 0);
    assert_true(low_ok + (1u << 20) < peak); /* ran without its store */
    mdpm_metric_free(cx, full);
    mdpm_model_free(cx, mod);
    mdpm_ctx_free(cx);
}

static void test_memory_limit_store(void **state)
{
    (void)state;
    memory_limit_store(0.9);
    memory_limit_store(0.97);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fig1),
        cmocka_unit_test(test_chain_hops),
        cmocka_unit_test(test_stochastic_by_hand),
        cmocka_unit_test(test_random_properties),
        cmocka_unit_test(test_permutation_invariance),
        cmocka_unit_test(test_lax_bisimilar_at_zero),
        cmocka_unit_test(test_identical_rows),
        cmocka_unit_test(test_gamma_zero_closed_form),
        cmocka_unit_test(test_contraction_bound),
        cmocka_unit_test(test_fast_equals_reference),
        cmocka_unit_test(test_duplicate_actions),
        cmocka_unit_test(test_threads_bit_identical),
        cmocka_unit_test(test_progress_final_iteration),
        cmocka_unit_test(test_checkpoint_resume),
        cmocka_unit_test(test_checkpoint_resume_late),
        cmocka_unit_test(test_checkpoint_versions),
        cmocka_unit_test(test_checkpoint_cells),
        cmocka_unit_test(test_checkpoint_crafted),
        cmocka_unit_test(test_option_checks),
        cmocka_unit_test(test_cancel),
        cmocka_unit_test(test_memory_limit),
        cmocka_unit_test(test_memory_limit_store),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
