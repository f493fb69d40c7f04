/* SPDX-License-Identifier: MIT */
/*
 * test_transport.c -- the transportation simplex of lib/host/transport.c on
 * its own, against answers that do not use it:
 *   - hand-worked problems (values worked out on paper below);
 *   - brute force over the vertices: every set of m+n-1 cells that spans
 *     the rows and columns is a basis; its flows follow from the supplies
 *     and demands alone; the optimum is the least cost over the feasible
 *     ones (the LP's optimum is attained at a vertex);
 *   - GLPK (mdpm__lp_solve), the compiler's fallback, on larger problems.
 * Degenerate problems (masses in multiples of 1/4 and tied costs, where
 * most bases carry zero flows and most pivots are degenerate: the regime
 * of the anti-cycling switch), the pivot cap (a small cap must fail with
 * MDPM_ERR_LP, which sends the compiler to GLPK), and warm starts (from an
 * optimal basis: no pivot and the same value; from a basis optimal for
 * other costs: the cold start's optimum; from garbage: still the optimum).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "metric/lp.h"
#include "metric/transport.h"

#define MAXD 8 /* largest m, n here */

static uint64_t rng = 0x2545F4914F6CDD1Dull;
static uint32_t rnd(uint32_t k)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (uint32_t)((rng >> 11) % k);
}

/* Masses on k points summing to 1: multiples of 1/q when q > 0 (exact in
 * binary for q = 4: degenerate sums), else random positive ones. */
static void masses(double *a, uint32_t k, uint32_t q)
{
    if (q) {
        uint32_t left = q;
        for (uint32_t i = 0; i < k; i++)
            a[i] = 1;
        left -= k; /* q >= k: every point gets at least one unit */
        while (left--)
            a[rnd(k)] += 1;
        for (uint32_t i = 0; i < k; i++)
            a[i] /= q;
        return;
    }
    double s = 0;
    for (uint32_t i = 0; i < k; i++)
        s += a[i] = 1 + rnd(1000);
    for (uint32_t i = 0; i < k; i++)
        a[i] /= s;
    /* make the totals match to the bit: the last mass takes the rest */
    double t = 0;
    for (uint32_t i = 0; i + 1 < k; i++)
        t += a[i];
    a[k - 1] = 1 - t;
}

/* Brute force: the least cost over the feasible vertices of the m x n
 * problem (m + n <= 9 keeps the subsets few). */
static double brute(uint32_t m, uint32_t n, const double *a, const double *b, const double *c)
{
    uint32_t cells = m * n, need = m + n - 1;
    double best = INFINITY;
    for (uint32_t set = 0; set < (1u << cells); set++) {
        if ((uint32_t)__builtin_popcount(set) != need)
            continue;
        /* flows by peeling leaves: a node with one unresolved cell ships
         * its remaining mass on it */
        double rem[2 * MAXD], x[MAXD * MAXD] = {0};
        uint32_t live = set, deg[2 * MAXD] = {0};
        for (uint32_t i = 0; i < m; i++)
            rem[i] = a[i];
        for (uint32_t j = 0; j < n; j++)
            rem[m + j] = b[j];
        for (uint32_t e = 0; e < cells; e++)
            if (set >> e & 1)
                deg[e / n]++, deg[m + e % n]++;
        int ok = 1;
        for (uint32_t step = 0; ok && step < need; step++) {
            uint32_t leaf = UINT32_MAX;
            for (uint32_t v = 0; v < m + n && leaf == UINT32_MAX; v++)
                if (deg[v] == 1)
                    leaf = v;
            if (leaf == UINT32_MAX) {
                ok = 0; /* a cycle: not a tree */
                break;
            }
            uint32_t e = UINT32_MAX;
            for (uint32_t f = 0; f < cells; f++)
                if ((live >> f & 1) && (f / n == leaf || m + f % n == leaf))
                    e = f;
            uint32_t r = e / n, s = m + e % n;
            x[e] = rem[leaf];
            rem[r] -= x[e];
            rem[s] -= x[e];
            deg[r]--, deg[s]--;
            live &= ~(1u << e);
        }
        if (!ok)
            continue;
        double z = 0;
        for (uint32_t e = 0; e < cells; e++) {
            if (x[e] < -1e-12)
                ok = 0;
            z += x[e] * c[e];
        }
        if (ok && z < best)
            best = z;
    }
    return best;
}

typedef struct tp_fixture {
    mdpm_ctx *ctx;
    mdpm_tp tp;
} tp_fixture;

static int setup(void **state)
{
    tp_fixture *f = calloc(1, sizeof *f);
    f->ctx = mdpm_ctx_new(NULL, NULL);
    if (!f->ctx || mdpm__tp_init(&f->tp, f->ctx, 64, 64))
        return -1;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    tp_fixture *f = *state;
    mdpm__tp_fini(&f->tp);
    mdpm_ctx_free(f->ctx);
    free(f);
    return 0;
}

static int solve(tp_fixture *f, uint32_t m, uint32_t n, const double *a, const double *b, const double *c,
                 mdpm_tp_cell *bas, int warm, double *out, uint32_t *piv)
{
    memcpy(f->tp.cost, c, (size_t)m * n * sizeof *c);
    return mdpm__tp_solve(&f->tp, m, n, a, b, bas, warm, out, piv);
}

/* Worked on paper. */
static void test_hand_worked(void **state)
{
    tp_fixture *f = *state;
    mdpm_tp_cell bas[16];
    double z;
    /* 2x2, cost |i - j|: keep the mass in place, ship the excess one step:
     * a = (0.75, 0.25), b = (0.25, 0.75): 0.5 moves from 0 to 1. */
    double a1[] = {0.75, 0.25}, b1[] = {0.25, 0.75}, c1[] = {0, 1, 1, 0};
    assert_int_equal(solve(f, 2, 2, a1, b1, c1, bas, 0, &z, NULL), MDPM_OK);
    assert_true(fabs(z - 0.5) < 1e-15);
    /* 2x3: a = (0.5, 0.5), b = (0.25, 0.25, 0.5), costs
     *   row 0: 4 1 3
     *   row 1: 2 5 1
     * Plan: row 1 -> col 0 0.25 (0.5), row 1 -> col 2 0.25 (0.25), row 0
     * -> col 1 0.25 (0.25), row 0 -> col 2 0.25 (0.75): 1.75.  Duals on
     * its cells, u0 = 0: v1 = 1, v2 = 3, u1 = -2, v0 = 4; reduced costs of
     * the other cells: (0,0) 4 - 0 - 4 = 0, (1,1) 5 + 2 - 1 = 6, both >= 0,
     * so 1.75 is optimal (and (0,0) at 0 says it ties another plan). */
    double a2[] = {0.5, 0.5}, b2[] = {0.25, 0.25, 0.5}, c2[] = {4, 1, 3, 2, 5, 1};
    assert_int_equal(solve(f, 2, 3, a2, b2, c2, bas, 0, &z, NULL), MDPM_OK);
    assert_true(fabs(z - 1.75) < 1e-15);
    /* a single row: everything ships from it, z = sum b_j c_j = 0.3*2 +
     * 0.7*5 = 4.1 */
    double a3[] = {1}, b3[] = {0.3, 0.7}, c3[] = {2, 5};
    assert_int_equal(solve(f, 1, 2, a3, b3, c3, bas, 0, &z, NULL), MDPM_OK);
    assert_true(fabs(z - 4.1) < 1e-15);
    /* zero cost everywhere: 0, however degenerate */
    double a4[] = {0.25, 0.25, 0.5}, b4[] = {0.5, 0.25, 0.25}, c4[9] = {0};
    assert_int_equal(solve(f, 3, 3, a4, b4, c4, bas, 0, &z, NULL), MDPM_OK);
    assert_true(z == 0);
    /* a problem too large for the workspace is refused, not overrun */
    double big[65] = {0};
    assert_int_equal(mdpm__tp_solve(&f->tp, 65, 1, big, big, bas, 0, &z, NULL), MDPM_ERR_INVAL);
    assert_int_equal(mdpm__tp_solve(&f->tp, 0, 1, big, big, bas, 0, &z, NULL), MDPM_ERR_INVAL);
}

/* Random problems up to 4 x 5 against brute force: generic masses and
 * costs, then degenerate ones (masses in quarters, costs in {0, 1, 2}). */
static void test_brute_force(void **state)
{
    tp_fixture *f = *state;
    for (int round = 0; round < 600; round++) {
        int degen = round % 2;
        uint32_t m = 1 + rnd(4), n = 1 + rnd(degen ? 4 : 5);
        if (m + n < 3)
            n = 2;
        double a[MAXD], b[MAXD], c[MAXD * MAXD], z;
        masses(a, m, degen ? 4 + 4 * (m > 4) : 0);
        masses(b, n, degen ? 4 + 4 * (n > 4) : 0);
        for (uint32_t e = 0; e < m * n; e++)
            c[e] = degen ? (double)rnd(3) : rnd(1000) / 1000.0;
        mdpm_tp_cell bas[2 * MAXD];
        uint32_t piv;
        assert_int_equal(solve(f, m, n, a, b, c, bas, 0, &z, &piv), MDPM_OK);
        double want = brute(m, n, a, b, c);
        if (fabs(z - want) > 1e-12) {
            print_error("round %d (%ux%u, %s): simplex %.17g, brute force %.17g\n", round, m, n,
                        degen ? "degenerate" : "generic", z, want);
            fail();
        }
    }
}

/* Larger problems against GLPK: the compiler's fallback and the reference
 * solver's LP, on the full supports (costs as a state-to-state matrix). */
static void test_against_glpk(void **state)
{
    tp_fixture *f = *state;
    mdpm_lp lp;
    mdpm__lp_init(&lp, f->ctx);
    assert_int_equal(mdpm__lp_reserve(&lp, 40), MDPM_OK);
    for (int round = 0; round < 200; round++) {
        int degen = round % 2;
        uint32_t m = 2 + rnd(20), n = 2 + rnd(20), S = m + n; /* states: m sources, n sinks */
        double a[64], b[64], d[64 * 64], z, g;
        uint32_t ia[64], ib[64];
        masses(a, m, degen ? 4 * m : 0);
        masses(b, n, degen ? 4 * n : 0);
        for (uint32_t u = 0; u < S; u++)
            for (uint32_t v = 0; v < S; v++)
                d[u * S + v] = u == v ? 0 : degen ? (double)(1 + rnd(3)) : (1 + rnd(1000)) / 1000.0;
        for (uint32_t i = 0; i < m; i++)
            ia[i] = i;
        for (uint32_t j = 0; j < n; j++)
            ib[j] = m + j;
        for (uint32_t i = 0; i < m; i++)
            for (uint32_t j = 0; j < n; j++)
                f->tp.cost[i * n + j] = d[ia[i] * S + ib[j]];
        mdpm_tp_cell bas[128];
        assert_int_equal(mdpm__tp_solve(&f->tp, m, n, a, b, bas, 0, &z, NULL), MDPM_OK);
        /* as distributions over S states: p on the sources, q on the sinks */
        mdpm_dist p = {ia, a, m}, q = {ib, b, n};
        assert_int_equal(mdpm__lp_solve(&lp, &p, &q, d, S, &g), MDPM_OK);
        if (fabs(z - g) > 1e-9 * (1 + fabs(g))) {
            print_error("round %d (%ux%u): simplex %.17g, GLPK %.17g\n", round, m, n, z, g);
            fail();
        }
    }
    mdpm__lp_fini(&lp);
}

/* Warm starts: from the optimal basis, no pivot and the same value; from a
 * basis optimal for other costs (what the compiler keeps per LP), the cold
 * start's optimum; from cells that are no parents-first tree, a cold start. */
static void test_warm_equals_cold(void **state)
{
    tp_fixture *f = *state;
    for (int round = 0; round < 300; round++) {
        uint32_t m = 2 + rnd(10), n = 2 + rnd(10);
        double a[16], b[16], c[256], c2[256], z, zw, zc;
        masses(a, m, round % 3 ? 0 : 4 * m);
        masses(b, n, round % 3 ? 0 : 4 * n);
        for (uint32_t e = 0; e < m * n; e++) {
            c[e] = rnd(1000) / 1000.0;
            c2[e] = c[e] + (rnd(100) / 1000.0) * (rnd(2) ? 1 : -1); /* the next iteration's costs */
        }
        mdpm_tp_cell bas[32], keep[32], cold[32];
        uint32_t piv;
        assert_int_equal(solve(f, m, n, a, b, c, bas, 0, &z, NULL), MDPM_OK);
        memcpy(keep, bas, sizeof bas);
        assert_int_equal(solve(f, m, n, a, b, c, bas, 1, &zw, &piv), MDPM_OK);
        assert_int_equal(piv, 0);
        /* not always the same bits: the warm start's flows come from the
         * masses (tree_flows()), the cold solve's from its pivots */
        assert_true(fabs(zw - z) <= 1e-12);
        memcpy(bas, keep, sizeof keep);
        assert_int_equal(solve(f, m, n, a, b, c2, bas, 1, &zw, NULL), MDPM_OK);
        assert_int_equal(solve(f, m, n, a, b, c2, cold, 0, &zc, NULL), MDPM_OK);
        if (fabs(zw - zc) > 1e-12) {
            print_error("round %d (%ux%u): warm %.17g, cold %.17g\n", round, m, n, zw, zc);
            fail();
        }
        /* garbage: every cell in row 0, which is no tree once m > 1 */
        for (uint32_t e = 0; e + 1 < m + n; e++)
            bas[e].i = 0, bas[e].j = (uint16_t)(e % n);
        assert_int_equal(solve(f, m, n, a, b, c2, bas, 1, &zw, NULL), MDPM_OK);
        assert_true(fabs(zw - zc) <= 1e-12);
    }
}

/* The pivot cap: a solve that needs pivots fails with MDPM_ERR_LP when the
 * cap is below what it needs (the compiler then solves with GLPK), and a cap
 * of 0 is the default. */
static void test_pivot_cap(void **state)
{
    tp_fixture *f = *state;
    int capped = 0;
    for (int round = 0; round < 100; round++) {
        uint32_t m = 4 + rnd(6), n = 4 + rnd(6);
        double a[16], b[16], c[256], z, z2;
        masses(a, m, 0);
        masses(b, n, 0);
        for (uint32_t e = 0; e < m * n; e++)
            c[e] = rnd(1000) / 1000.0;
        mdpm_tp_cell bas[32];
        uint32_t piv;
        f->tp.pivot_cap = 0;
        assert_int_equal(solve(f, m, n, a, b, c, bas, 0, &z, &piv), MDPM_OK);
        if (piv < 2)
            continue; /* a cap of 0 is the default */
        f->tp.pivot_cap = piv - 1;
        assert_int_equal(solve(f, m, n, a, b, c, bas, 0, &z2, NULL), MDPM_ERR_LP);
        f->tp.pivot_cap = piv;
        assert_int_equal(solve(f, m, n, a, b, c, bas, 0, &z2, NULL), MDPM_OK);
        assert_memory_equal(&z2, &z, sizeof z);
        capped++;
    }
    f->tp.pivot_cap = 0;
    assert_true(capped > 10); /* the least-cost start is not always optimal */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_hand_worked, setup, teardown),
        cmocka_unit_test_setup_teardown(test_brute_force, setup, teardown),
        cmocka_unit_test_setup_teardown(test_against_glpk, setup, teardown),
        cmocka_unit_test_setup_teardown(test_warm_equals_cold, setup, teardown),
        cmocka_unit_test_setup_teardown(test_pivot_cap, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
