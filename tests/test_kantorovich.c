/* SPDX-License-Identifier: MIT */
/*
 * test_kantorovich.c -- the GLPK transport LP against closed forms that do
 * not use an LP at all:
 *   - on a line with cost |i - j|, K(p, q) = sum_i |F_p(i) - F_q(i)| (CDFs);
 *   - with the zero-one cost, K(p, q) = total variation = sum |p - q| / 2;
 *   - a point mass against any q costs sum_v q(v) d(u, v).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm.h"

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static double urand(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

/* A random distribution on k points with a random support. */
static void rand_dist(double *p, uint32_t k)
{
    double s = 0;
    for (uint32_t i = 0; i < k; i++) {
        p[i] = urand() < 0.4 ? 0.0 : urand();
        s += p[i];
    }
    if (s == 0) {
        p[k / 2] = 1.0;
        return;
    }
    double t = 0;
    for (uint32_t i = 0; i + 1 < k; i++)
        t += (p[i] /= s);
    p[k - 1] = p[k - 1] / s;
    (void)t;
    /* exact renormalization so that sum == 1 within 1e-15 */
    s = 0;
    for (uint32_t i = 0; i < k; i++)
        s += p[i];
    for (uint32_t i = 0; i < k; i++)
        p[i] /= s;
}

static void test_hand_worked(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    double line[9] = {0, 1, 2, 1, 0, 1, 2, 1, 0}; /* |i-j| on 3 points */
    double k;
    double p1[3] = {1, 0, 0}, q1[3] = {0, 0, 1};
    assert_int_equal(mdpm_kantorovich(ctx, 3, p1, q1, line, &k), 0);
    assert_true(fabs(k - 2.0) < 1e-12); /* all mass moves two steps */
    double p2[3] = {0.5, 0.5, 0}, q2[3] = {0, 0.5, 0.5};
    assert_int_equal(mdpm_kantorovich(ctx, 3, p2, q2, line, &k), 0);
    assert_true(fabs(k - 1.0) < 1e-12); /* shift by one: cost 1 */
    double p3[3] = {0.25, 0.5, 0.25}, q3[3] = {0.25, 0.5, 0.25};
    assert_int_equal(mdpm_kantorovich(ctx, 3, p3, q3, line, &k), 0);
    assert_true(fabs(k) < 1e-12);
    /* a non-line cost where the greedy choice is wrong:
     * p = (1/2, 1/2, 0), q = (0, 1/2, 1/2), d(0,1)=1, d(0,2)=0.1, d(1,2)=1:
     * optimum ships 0->2 (1/2 * 0.1) and keeps 1->1: 0.05. */
    double c4[9] = {0, 1, 0.1, 1, 0, 1, 0.1, 1, 0};
    assert_int_equal(mdpm_kantorovich(ctx, 3, p2, q2, c4, &k), 0);
    assert_true(fabs(k - 0.05) < 1e-12);
    mdpm_ctx_free(ctx);
}

static void test_line_cdf(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    for (int t = 0; t < 300; t++) {
        uint32_t k = 2 + (uint32_t)(urand() * 11);
        double p[16], q[16], cost[256];
        rand_dist(p, k);
        rand_dist(q, k);
        double step = 0.1 + urand();
        for (uint32_t i = 0; i < k; i++)
            for (uint32_t j = 0; j < k; j++)
                cost[i * k + j] = step * fabs((double)i - (double)j);
        double want = 0, fp = 0, fq = 0;
        for (uint32_t i = 0; i + 1 < k; i++) {
            fp += p[i];
            fq += q[i];
            want += step * fabs(fp - fq);
        }
        double got;
        assert_int_equal(mdpm_kantorovich(ctx, k, p, q, cost, &got), 0);
        if (fabs(got - want) > 1e-9)
            fail_msg("k=%u: LP %.15g, CDF formula %.15g", k, got, want);
    }
    mdpm_ctx_free(ctx);
}

static void test_zero_one_is_total_variation(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    for (int t = 0; t < 300; t++) {
        uint32_t k = 2 + (uint32_t)(urand() * 14);
        double p[16], q[16], cost[256], tv = 0;
        rand_dist(p, k);
        rand_dist(q, k);
        for (uint32_t i = 0; i < k; i++) {
            tv += fabs(p[i] - q[i]) / 2;
            for (uint32_t j = 0; j < k; j++)
                cost[i * k + j] = i != j;
        }
        double got;
        assert_int_equal(mdpm_kantorovich(ctx, k, p, q, cost, &got), 0);
        if (fabs(got - tv) > 1e-9)
            fail_msg("k=%u: LP %.15g, total variation %.15g", k, got, tv);
    }
    mdpm_ctx_free(ctx);
}

static void test_point_mass(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    for (int t = 0; t < 100; t++) {
        uint32_t k = 2 + (uint32_t)(urand() * 10), u = (uint32_t)(urand() * k);
        double p[12] = {0}, q[12], cost[144];
        p[u] = 1;
        rand_dist(q, k);
        for (uint32_t i = 0; i < k; i++)
            for (uint32_t j = 0; j <= i; j++)
                cost[i * k + j] = cost[j * k + i] = i == j ? 0 : 0.2 + urand();
        double want = 0, got;
        for (uint32_t v = 0; v < k; v++)
            want += q[v] * cost[u * k + v];
        assert_int_equal(mdpm_kantorovich(ctx, k, p, q, cost, &got), 0);
        assert_true(fabs(got - want) < 1e-9);
        /* symmetric in its arguments for a symmetric cost */
        assert_int_equal(mdpm_kantorovich(ctx, k, q, p, cost, &got), 0);
        assert_true(fabs(got - want) < 1e-9);
    }
    mdpm_ctx_free(ctx);
}

static void test_bad_input(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    double cost[4] = {0, 1, 1, 0}, k;
    double half[2] = {0.5, 0.4}, ok[2] = {0.5, 0.5}, neg[2] = {1.5, -0.5}, nan_[2] = {NAN, 1};
    assert_int_equal(mdpm_kantorovich(ctx, 2, half, ok, cost, &k), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_kantorovich(ctx, 2, ok, neg, cost, &k), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_kantorovich(ctx, 2, nan_, ok, cost, &k), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_kantorovich(ctx, 0, ok, ok, cost, &k), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0); /* nothing leaked on the error paths */
    mdpm_ctx_free(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hand_worked),
        cmocka_unit_test(test_line_cdf),
        cmocka_unit_test(test_zero_one_is_total_variation),
        cmocka_unit_test(test_point_mass),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
