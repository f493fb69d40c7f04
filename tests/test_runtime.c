/* SPDX-License-Identifier: MIT */
/*
 * test_runtime.c -- the classification runtime (include/mdpm/mdpm_rt.h)
 * against an independent re-derivation of Melo & Lopes, Eqs. (5)-(6):
 *
 *   nhat_a(x) = sum_{i,b} exp(-D((x,a),(x_i,b))/sigma) n_b(x_i) + alpha
 *   pi(x,a)   = nhat_a(x) / sum_b nhat_b(x)
 *
 * Metrics are built by hand (full symmetric matrices kept here, in doubles),
 * encoded with mdpm_metric_encode() and opened with mdpm_rt_open().  Every
 * expected value comes either from a closed-form expression written out in
 * the test, or from the plain reference loops of rt_testutil.h (libm exp, a count per
 * pair), never from the library's own classification code.
 *
 * Hand-built f32 metrics use multiples of 1/64 so that the stored binary32
 * values equal the doubles exactly.
 *
 * Tests: exp_neg against libm (2^-51 relative, 0 above 708, NaN below 0);
 * the demonstration accumulator (counts, capacity, LIMIT/RANGE leave it
 * unchanged, remove); classification by hand, against the reference on
 * random metrics, on exact ties (lowest index) and argument errors, and at
 * tiny (incl. subnormal) sigma; the summed Dirichlet variance; the active
 * query; the u16/u8 error bound on pi (and that it catches a decoder off by
 * one quantum or with swapped bytes).  The host learning helpers
 * (leave-one-out, the bandwidth, the query strategies) are tested in
 * test_learn.c; the shared fixtures are in rt_testutil.h.
 */
#include "rt_testutil.h"

static void test_exp_neg(void **state)
{
    (void)state;
    const int is_double = sizeof(mdpm_real) == sizeof(double);
    const double bound = is_double ? ldexp(1, -51) : ldexp(1, -22);
    const double xmax = is_double ? 708 : 87;
    const double grid_hi = is_double ? 700 : 85;
    double worst = 0, worst_x = 0;
    /* a dense grid over [0, grid_hi]: 2^22 + 1 points */
    const long K = 1L << 22;
    for (long k = 0; k <= K; k++) {
        double x = grid_hi * (double)k / (double)K;
        if (!is_double)
            x = (float)x;
        double want = exp(-x), got = (double)mdpm_rt_exp_neg((mdpm_real)x);
        double r = fabs(got - want) / want;
        if (!(r <= worst)) {
            worst = r;
            worst_x = x;
        }
    }
    /* random points up to the cut-off, and tiny arguments */
    for (int k = 0; k < 1000000; k++) {
        double x = urand() * xmax;
        if (!is_double)
            x = (float)x;
        double want = exp(-x), got = (double)mdpm_rt_exp_neg((mdpm_real)x);
        double r = fabs(got - want) / want;
        if (!(r <= worst)) {
            worst = r;
            worst_x = x;
        }
    }
    for (int e = 0; e <= (is_double ? 1074 : 149); e++) {
        double x = ldexp(1, -e);
        double want = exp(-x), got = (double)mdpm_rt_exp_neg((mdpm_real)x);
        double r = fabs(got - want) / want;
        if (!(r <= worst)) {
            worst = r;
            worst_x = x;
        }
    }
    print_message("exp_neg: worst relative error %.3g (2^%.2f) at x = %.17g\n", worst,
                  log2(worst > 0 ? worst : 1e-300), worst_x);
    if (!(worst <= bound)) {
        print_error("exp_neg relative error %.3g at x = %.17g exceeds %.3g\n", worst, worst_x,
                    bound);
        fail();
    }
    CHECK_CLOSE(mdpm_rt_exp_neg(0), 1.0, bound, 0);

    /* above the cut-off: exactly 0 */
    const double big[] = {nextafter(xmax, INFINITY), xmax + 1e-6, xmax + 0.5, xmax + 1, 745,
                          746, 1000, 1e10, 1e300, DBL_MAX, INFINITY};
    for (size_t k = 0; k < sizeof big / sizeof big[0]; k++) {
        if (!is_double && big[k] > FLT_MAX)
            continue;
        mdpm_real r = mdpm_rt_exp_neg((mdpm_real)big[k]);
        if (r != 0) {
            print_error("exp_neg(%.17g) = %.17g, want 0\n", big[k], (double)r);
            fail();
        }
    }
    /* negative or NaN: NaN */
    const double neg[] = {-DBL_MIN, -1e-300, -0.5, -1, -700, -1e300, -INFINITY, NAN, -NAN};
    for (size_t k = 0; k < sizeof neg / sizeof neg[0]; k++) {
        mdpm_real r = mdpm_rt_exp_neg((mdpm_real)neg[k]);
        if (!isnan((double)r)) {
            print_error("exp_neg(%.17g) = %.17g, want NaN\n", neg[k], (double)r);
            fail();
        }
    }
}

/* ----------------------------------------------------- demo accumulator */

static void test_demo_accumulator(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 3, 2); /* N = 6 */
    fill_generic(&t, 1);
    tm_encode(&t, MDPM_PREC_F32, &tv);

    mdpm_rt_sample store[4], snap_store[4];
    memset(store, 0xA5, sizeof store);
    mdpm_rt_demo d, snap;
    uint32_t want[6] = {0};
    mdpm_rt_demo_init(&d, store, 3);
    assert_ptr_equal(d.samples, store);
    assert_int_equal(d.capacity, 3);
    assert_int_equal(d.len, 0);
    assert_int_equal(d.total, 0);

    /* distinct pairs take slots; repeats only count */
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    want[0] = 1;
    assert_int_equal(d.len, 1);
    assert_int_equal(d.samples[0].pair, 0);
    assert_int_equal(d.samples[0].count, 1);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    want[0] = 2;
    assert_int_equal(d.len, 1);
    assert_int_equal(d.samples[0].count, 2);
    assert_int_equal(d.total, 2);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 1), 0); /* pair 3 */
    want[3] = 1;
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 0), 0); /* pair 4 */
    want[4] = 1;
    assert_int_equal(d.len, 3);
    assert_demo_is(&d, 6, want);
    /* the pair index is state * n_actions + action */
    {
        int seen3 = 0, seen4 = 0;
        for (uint32_t k = 0; k < d.len; k++) {
            seen3 += d.samples[k].pair == 3;
            seen4 += d.samples[k].pair == 4;
        }
        assert_int_equal(seen3, 1);
        assert_int_equal(seen4, 1);
    }

    /* full: a new pair is refused and nothing changes */
    snap = d;
    memcpy(snap_store, store, sizeof store);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 1), MDPM_ERR_LIMIT);
    assert_same_demo(&snap, &d);
    assert_memory_equal(snap_store, store, sizeof store);
    /* ...but a repeat of a present pair is fine */
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 1), 0);
    want[3] = 2;
    assert_demo_is(&d, 6, want);
    assert_int_equal(d.total, 5);

    /* out of range: refused, unchanged */
    snap = d;
    memcpy(snap_store, store, sizeof store);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 3, 0), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 2), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, UINT32_MAX, 0), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, UINT32_MAX), MDPM_ERR_RANGE);
    /* (1, 2) would alias pair 4 = (2, 0) if the action were not checked */
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 2), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 3, 0), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 0, 2), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 1, 2), MDPM_ERR_RANGE);
    /* absent pair: refused, unchanged */
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 1, 0), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 2, 1), MDPM_ERR_RANGE);
    assert_same_demo(&snap, &d);
    assert_memory_equal(snap_store, store, sizeof store);

    /* remove decrements; the last occurrence removes the pair */
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 0, 0), 0);
    want[0] = 1;
    assert_demo_is(&d, 6, want);
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 2, 0), 0);
    want[4] = 0;
    assert_demo_is(&d, 6, want);
    assert_int_equal(mdpm_rt_demo_remove(&d, &tv.v, 2, 0), MDPM_ERR_RANGE);
    assert_demo_is(&d, 6, want);
    /* the freed slot is reusable: capacity bounds *distinct* pairs */
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 1), 0);
    want[5] = 1;
    assert_demo_is(&d, 6, want);
    assert_true(d.len <= d.capacity);

    /* a count that would overflow is refused */
    {
        mdpm_rt_sample s1[2];
        mdpm_rt_demo o;
        mdpm_rt_demo_init(&o, s1, 2);
        assert_int_equal(mdpm_rt_demo_add(&o, &tv.v, 1, 0), 0);
        o.samples[0].count = UINT32_MAX;
        o.total = UINT32_MAX;
        mdpm_rt_demo os = o;
        mdpm_rt_sample ss = s1[0];
        assert_int_equal(mdpm_rt_demo_add(&o, &tv.v, 1, 0), MDPM_ERR_LIMIT);
        assert_same_demo(&os, &o);
        assert_memory_equal(&ss, &s1[0], sizeof ss);
    }
    /* a new pair whose count would overflow the total is refused too */
    {
        mdpm_rt_sample s1[2];
        mdpm_rt_demo o;
        mdpm_rt_demo_init(&o, s1, 2);
        assert_int_equal(mdpm_rt_demo_add(&o, &tv.v, 1, 0), 0);
        o.samples[0].count = UINT32_MAX;
        o.total = UINT32_MAX;
        mdpm_rt_demo os = o;
        assert_int_equal(mdpm_rt_demo_add(&o, &tv.v, 2, 1), MDPM_ERR_LIMIT);
        assert_same_demo(&os, &o);
    }
    /* capacity 0 takes nothing */
    {
        mdpm_rt_demo z;
        mdpm_rt_demo_init(&z, NULL, 0);
        assert_int_equal(mdpm_rt_demo_add(&z, &tv.v, 0, 0), MDPM_ERR_LIMIT);
        assert_int_equal(z.len, 0);
        assert_int_equal(z.total, 0);
        assert_int_equal(mdpm_rt_demo_remove(&z, &tv.v, 0, 0), MDPM_ERR_RANGE);
    }
    tv_free(&t, &tv);
    tm_free(&t);
}

/* ------------------------------------------------------ classification */

/* 3 states x 2 actions, sigma = 1/2, alpha = 1/8: numbers written out. */
static void test_classify_hand(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 3, 2);
    /* pairs: 0=(0,0) 1=(0,1) 2=(1,0) 3=(1,1) 4=(2,0) 5=(2,1) */
    for (uint32_t i = 0; i < 6; i++)
        for (uint32_t j = i + 1; j < 6; j++)
            set_D(&t, i, j, (double)(((i * 7 + j * 3) % 64) + 1) / 64.0);
    set_D(&t, 4, 0, 0.25);
    set_D(&t, 4, 3, 1.0);
    set_D(&t, 5, 0, 0.75);
    set_D(&t, 5, 3, 0.5);
    set_D(&t, 0, 3, 1.5);
    set_D(&t, 1, 0, 0.125);
    set_D(&t, 1, 3, 0.25);
    set_D(&t, 2, 0, 2.0);
    set_D(&t, 2, 3, 0.375);
    for (uint32_t x = 0; x < 3; x++)
        for (uint32_t y = x + 1; y < 3; y++)
            set_d(&t, x, y, 0.5);
    tm_encode(&t, MDPM_PREC_F32, &tv);
    /* f32 storage of multiples of 1/64 is exact */
    assert_true(mdpm_rt_pair_dist(&tv.v, 4, 0) == 0.25);
    assert_true(mdpm_rt_pair_dist(&tv.v, 0, 4) == 0.25);
    assert_true(mdpm_rt_pair_dist(&tv.v, 3, 3) == 0.0);

    mdpm_rt_sample s[4];
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, s, 4);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    /* demo: (0,0) twice, (1,1) once */
    const double sg = 0.5, al = 0.125;
    mdpm_real nhat[2 + 2], pi[2 + 2];
    struct {
        uint32_t x;
        double n0, n1;
    } want[3] = {
        /* state 0: D((0,0),(0,0)) = 0, D((0,0),(1,1)) = 1.5; D((0,1),(0,0)) = 1/8, D((0,1),(1,1)) = 1/4 */
        {0, 2 * exp(0.0) + exp(-3.0) + 0.125, 2 * exp(-0.25) + exp(-0.5) + 0.125},
        /* state 1: D((1,0),(0,0)) = 2, D((1,0),(1,1)) = 3/8; D((1,1),(0,0)) = 3/2, D((1,1),(1,1)) = 0 */
        {1, 2 * exp(-4.0) + exp(-0.75) + 0.125, 2 * exp(-3.0) + exp(0.0) + 0.125},
        /* state 2: D((2,0),(0,0)) = 1/4, D((2,0),(1,1)) = 1; D((2,1),(0,0)) = 3/4, D((2,1),(1,1)) = 1/2 */
        {2, 2 * exp(-0.5) + exp(-2.0) + 0.125, 2 * exp(-1.5) + exp(-1.0) + 0.125},
    };
    /* state 0: 2.1748 vs 2.2891 -- the other action wins at the demonstrated state */
    const int want_arg[3] = {1, 1, 0};
    for (int k = 0; k < 3; k++) {
        nhat[2] = nhat[3] = pi[2] = pi[3] = -12345; /* canaries */
        int rc = mdpm_rt_classify(&tv.v, &d, sg, al, want[k].x, nhat, pi);
        assert_int_equal(rc, want_arg[k]);
        CHECK_CLOSE(nhat[0], want[k].n0, 1e-14, 0);
        CHECK_CLOSE(nhat[1], want[k].n1, 1e-14, 0);
        CHECK_CLOSE(pi[0], want[k].n0 / (want[k].n0 + want[k].n1), 1e-14, 0);
        CHECK_CLOSE(pi[1], want[k].n1 / (want[k].n0 + want[k].n1), 1e-14, 0);
        assert_true(nhat[2] == -12345 && nhat[3] == -12345);
        assert_true(pi[2] == -12345 && pi[3] == -12345);
        /* pi may be NULL */
        assert_int_equal(mdpm_rt_classify(&tv.v, &d, sg, al, want[k].x, nhat, NULL), want_arg[k]);
        CHECK_CLOSE(nhat[0], want[k].n0, 1e-14, 0);
    }
    tv_free(&t, &tv);
    tm_free(&t);
}

/* Random metrics and demonstrations against the reference loops. */
static void test_classify_reference(void **state)
{
    (void)state;
    const double sigmas[] = {0.015625, 0.0625, 0.25, 1, 4, 100};
    const double alphas[] = {0, 1e-3, 0.5, 3};
    uint32_t checks = 0;
    near_ties = 0;
    for (int trial = 0; trial < 6; trial++) {
        tmet t;
        tview tv;
        uint32_t n = 3 + urand_below(6), m = 1 + urand_below(4);
        tm_init(&t, n, m);
        fill_generic(&t, 2);
        tm_encode(&t, MDPM_PREC_F32, &tv);
        mdpm_rt_sample *st = calloc(t.N, sizeof *st);
        uint32_t *cnt = calloc(t.N, sizeof *cnt);
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, st, t.N);
        uint32_t ns = 1 + urand_below(3 * n);
        for (uint32_t k = 0; k < ns; k++)
            demo_put(&d, &tv, cnt, &t, urand_below(n), urand_below(m));
        /* a heavily repeated pair too */
        for (int k = 0; k < 5; k++)
            demo_put(&d, &tv, cnt, &t, 0, m - 1);
        double nh[8], pr[8];
        mdpm_real nhat[8], pi[8];
        for (size_t si = 0; si < sizeof sigmas / sizeof sigmas[0]; si++)
            for (size_t ai = 0; ai < sizeof alphas / sizeof alphas[0]; ai++)
                for (uint32_t x = 0; x < n; x++) {
                    ref_classify(&t, cnt, sigmas[si], alphas[ai], x, nh, pr);
                    int rc = mdpm_rt_classify(&tv.v, &d, sigmas[si], alphas[ai], x, nhat, pi);
                    double tot = 0;
                    for (uint32_t a = 0; a < m; a++)
                        tot += nh[a];
                    if (tot == 0) {
                        /* alpha = 0 and every kernel underflowed: Eq. (6)
                         * is 0/0.  Unspecified; only ask for sanity. */
                        assert_true(rc < (int)m);
                        continue;
                    }
                    if (!argmax_ok(nh, m, rc, tie_rtol(t.N), 0)) {
                        print_error("trial %d sigma %g alpha %g x %u: argmax %d\n", trial,
                                    sigmas[si], alphas[ai], x, rc);
                        for (uint32_t a = 0; a < m; a++)
                            print_error("  nhat[%u] = %.17g (lib %.17g)\n", a, nh[a],
                                        (double)nhat[a]);
                        fail();
                    }
                    for (uint32_t a = 0; a < m; a++) {
                        CHECK_CLOSE(nhat[a], nh[a], 1e-13, 1e-300);
                        CHECK_CLOSE(pi[a], pr[a], 1e-13, 1e-300);
                    }
                    checks++;
                }
        free(st);
        free(cnt);
        tv_free(&t, &tv);
        tm_free(&t);
    }
    print_message("classify: %u state classifications compared, %d near-ties\n", checks,
                  near_ties);
}

static void test_classify_ties_and_errors(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 4, 3); /* N = 12 */
    fill_generic(&t, 1);
    /* demo will be {(0,0)}; at state 1, actions 1 and 2 are equally close */
    set_D(&t, P(&t, 1, 0), P(&t, 0, 0), 0.75);
    set_D(&t, P(&t, 1, 1), P(&t, 0, 0), 0.25);
    set_D(&t, P(&t, 1, 2), P(&t, 0, 0), 0.25);
    /* at state 2, action 2 is strictly closest */
    set_D(&t, P(&t, 2, 0), P(&t, 0, 0), 0.5);
    set_D(&t, P(&t, 2, 1), P(&t, 0, 0), 0.5);
    set_D(&t, P(&t, 2, 2), P(&t, 0, 0), 0.4375);
    /* at state 3, all three tie */
    set_D(&t, P(&t, 3, 0), P(&t, 0, 0), 0.625);
    set_D(&t, P(&t, 3, 1), P(&t, 0, 0), 0.625);
    set_D(&t, P(&t, 3, 2), P(&t, 0, 0), 0.625);
    tm_encode(&t, MDPM_PREC_F32, &tv);
    mdpm_rt_sample s[12];
    mdpm_rt_demo d;
    mdpm_real nhat[3], pi[3];

    /* empty demonstration, alpha > 0: uniform, argmax 0 everywhere */
    mdpm_rt_demo_init(&d, s, 12);
    for (uint32_t x = 0; x < 4; x++) {
        assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.5, 0.25, x, nhat, pi), 0);
        for (int a = 0; a < 3; a++) {
            assert_true(nhat[a] == 0.25);
            CHECK_CLOSE(pi[a], 1.0 / 3.0, 1e-15, 0);
        }
    }
    assert_int_equal(mdpm_rt_top_count(pi, 3), 3); /* no evidence */
    /* the tolerance: 1e-12 apart is a tie, 1e-9 is a decision */
    {
        mdpm_real p2[3] = {0.5, 0.5 - 1e-13, 0}, p3[3] = {0.5 - 1e-9, 0.5, 1e-9};
        assert_int_equal(mdpm_rt_top_count(p2, 3), 2);
        assert_int_equal(mdpm_rt_top_count(p3, 3), 1);
    }
    /* empty demonstration, alpha = 0: nothing to go on */
    assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.5, 0, 0, nhat, pi), MDPM_ERR_INVAL);

    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    const double alphas[] = {0, 1e-3, 1};
    for (int k = 0; k < 3; k++) {
        /* ties are reported as ties: 2 at state 1, 1 at state 2, 3 at state 3 */
        assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.25, alphas[k], 1, nhat, pi), 1);
        assert_true(nhat[1] == nhat[2]);
        assert_int_equal(mdpm_rt_top_count(pi, 3), 2);
        assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.25, alphas[k], 2, nhat, pi), 2);
        assert_int_equal(mdpm_rt_top_count(pi, 3), 1);
        assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.25, alphas[k], 3, nhat, pi), 0);
        assert_true(nhat[0] == nhat[1] && nhat[1] == nhat[2]);
        assert_int_equal(mdpm_rt_top_count(pi, 3), 3);
        CHECK_CLOSE(nhat[0], exp(-2.5) + alphas[k], 1e-14, 0);
    }
    /* alpha = 0 with a demonstration is fine */
    assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.25, 0, 0, nhat, pi), 0);

    /* errors */
    assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.25, 0.1, 4, nhat, pi), MDPM_ERR_RANGE);
    assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.25, 0.1, UINT32_MAX, nhat, pi), MDPM_ERR_RANGE);
    const double bad_sigma[] = {0, -0.0, -1, -INFINITY, INFINITY, NAN};
    for (size_t k = 0; k < sizeof bad_sigma / sizeof bad_sigma[0]; k++)
        assert_int_equal(mdpm_rt_classify(&tv.v, &d, bad_sigma[k], 0.1, 0, nhat, pi),
                         MDPM_ERR_INVAL);
    const double bad_alpha[] = {-1e-300, -1, -INFINITY, INFINITY, NAN};
    for (size_t k = 0; k < sizeof bad_alpha / sizeof bad_alpha[0]; k++)
        assert_int_equal(mdpm_rt_classify(&tv.v, &d, 0.25, bad_alpha[k], 0, nhat, pi),
                         MDPM_ERR_INVAL);
    tv_free(&t, &tv);
    tm_free(&t);
}

/* A tiny sigma is positive and finite, so valid: only the demonstrated pair
 * itself is at distance 0, every other kernel is exp(-huge) = 0. */
static void test_classify_tiny_sigma(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 4, 3);
    fill_generic(&t, 1);
    tm_encode(&t, MDPM_PREC_F32, &tv);
    mdpm_rt_sample s[2];
    mdpm_rt_demo d;
    mdpm_real nhat[3];
    mdpm_rt_demo_init(&d, s, 2);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    /* subnormal sigmas included: 1/sigma overflows there, D/sigma does not */
    {
        const double tiny[] = {1e-300, 1e-308, 1e-310, 4.9406564584124654e-324};
        for (size_t k = 0; k < sizeof tiny / sizeof tiny[0]; k++) {
            int rc = mdpm_rt_classify(&tv.v, &d, tiny[k], 0.1, 0, nhat, NULL);
            if (rc != 0 || !(nhat[0] == 1.1) || !(nhat[1] == 0.1) || !(nhat[2] == 0.1)) {
                print_error("sigma %g: rc %d, nhat %.17g %.17g %.17g, want 0, 1.1 0.1 0.1\n",
                            tiny[k], rc, (double)nhat[0], (double)nhat[1], (double)nhat[2]);
                fail();
            }
        }
    }
    tv_free(&t, &tv);
    tm_free(&t);
}

/* ---------------------------------------------------- variance, query */

/* The header's closed form (1 - sum pi^2) / (a0 + 1) equals the sum of the
 * per-component variances, but 1 - sum pi^2 cancels when one action
 * dominates: its absolute error is a few ulp of 1, i.e. the result is only
 * good to ~m eps / (a0 + 1) absolutely.  Well-conditioned inputs
 * (1 - sum pi^2 >= 1e-3) must agree to 1e-12 relative; all inputs to that
 * absolute bound, and never negative. */
static void test_variance(void **state)
{
    (void)state;
    const double eps = sizeof(mdpm_real) == sizeof(double) ? DBL_EPSILON : FLT_EPSILON;
    mdpm_real a[6] = {1, 1};
    CHECK_CLOSE(mdpm_rt_variance(a, 2), 1.0 / 6.0, 1e-15, 0);
    mdpm_real b[3] = {1, 2, 3};
    CHECK_CLOSE(mdpm_rt_variance(b, 3), 22.0 / 252.0, 1e-15, 0);
    mdpm_real c[1] = {0.7};
    CHECK_CLOSE(mdpm_rt_variance(c, 1), 0.0, 0, 1e-16);
    double worst_rel = 0;
    int ill = 0;
    for (int k = 0; k < 20000; k++) {
        uint32_t m = 1 + urand_below(6);
        double nh[6], a0 = 0, sq = 0;
        for (uint32_t i = 0; i < m; i++) {
            a[i] = (mdpm_real)exp(urand() * (k < 10000 ? 14 : 40) - (k < 10000 ? 7 : 20));
            nh[i] = (double)a[i];
            a0 += nh[i];
        }
        for (uint32_t i = 0; i < m; i++)
            sq += (nh[i] / a0) * (nh[i] / a0);
        double got = (double)mdpm_rt_variance(a, m), want = ref_var(nh, m);
        assert_true(got >= 0);
        if (1 - sq >= 1e-3) {
            CHECK_CLOSE(got, want, 1e-12, 1e-300);
        } else {
            ill++;
            CHECK_CLOSE(got, want, 1e-12, 4 * (m + 1) * eps / (a0 + 1));
            if (want > 0 && fabs(got - want) / want > worst_rel)
                worst_rel = fabs(got - want) / want;
        }
    }
    print_message("variance: %d ill-conditioned inputs, worst relative error there %.3g\n", ill,
                  worst_rel);
}

static void test_query_variance(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 6, 3); /* N = 18 */
    fill_generic(&t, 1.5);
    /* states 4 and 5 are copies of each other and the farthest from the
     * demonstration at state 0 (all of D to state-0 pairs is 2). */
    for (uint32_t a = 0; a < 3; a++)
        for (uint32_t b = 0; b < 3; b++) {
            set_D(&t, P(&t, 4, a), P(&t, 0, b), 2.0);
            set_D(&t, P(&t, 5, a), P(&t, 0, b), 2.0);
        }
    tm_encode(&t, MDPM_PREC_F32, &tv);
    assert_int_equal(mdpm_rt_workspace(&tv.v), 3 * sizeof(mdpm_real));
    size_t ws = mdpm_rt_workspace(&tv.v);
    /* the workspace, followed by a canary */
    mdpm_real *work = malloc(ws + 64);
    assert_non_null(work);
    memset(work, 0x5A, ws + 64);

    mdpm_rt_sample s[18];
    mdpm_rt_demo d;
    uint32_t cnt[18] = {0};
    mdpm_rt_demo_init(&d, s, 18);
    /* empty: every state has the same variance; ties to 0 */
    assert_int_equal(mdpm_rt_query(&tv.v, &d, 0.5, 0.1, work), 0);
    demo_put(&d, &tv, cnt, &t, 0, 1);
    demo_put(&d, &tv, cnt, &t, 0, 1);
    /* with sigma small every state but 0 is ~ at the prior; states 4 and 5
     * are exactly at it and tie: lowest index wins */
    {
        double nh[3], var[6];
        for (uint32_t x = 0; x < 6; x++) {
            ref_classify(&t, cnt, 1.0 / 64, 0.1, x, nh, NULL);
            var[x] = ref_var(nh, 3);
        }
        int q = mdpm_rt_query(&tv.v, &d, 1.0 / 64, 0.1, work);
        assert_true(argmax_ok(var, 6, q, tie_rtol(18), 8 * 3 * DBL_EPSILON));
        /* sigma = 1/8 separates them: 4 and 5 exactly tied, strictly largest */
        for (uint32_t x = 0; x < 6; x++) {
            ref_classify(&t, cnt, 0.125, 0.1, x, nh, NULL);
            var[x] = ref_var(nh, 3);
        }
        assert_true(var[4] > var[3] && var[4] > var[2] && var[4] > var[1]);
        assert_int_equal(mdpm_rt_query(&tv.v, &d, 0.125, 0.1, work), 4);
    }
    /* random demonstrations against the reference */
    int compared = 0;
    near_ties = 0;
    for (int trial = 0; trial < 200; trial++) {
        mdpm_rt_demo_init(&d, s, 18);
        memset(cnt, 0, sizeof cnt);
        uint32_t k = 1 + urand_below(8);
        for (uint32_t i = 0; i < k; i++)
            demo_put(&d, &tv, cnt, &t, urand_below(6), urand_below(3));
        const double sg = ldexp(1, (int)urand_below(10) - 7), al = urand() < 0.5 ? 1e-3 : 0.3;
        double nh[3], var[6];
        for (uint32_t x = 0; x < 6; x++) {
            ref_classify(&t, cnt, sg, al, x, nh, NULL);
            var[x] = ref_var(nh, 3);
        }
        int q = mdpm_rt_query(&tv.v, &d, sg, al, work);
        if (!argmax_ok(var, 6, q, tie_rtol(18), 8 * 3 * DBL_EPSILON)) {
            print_error("trial %d sigma %g alpha %g: query %d\n", trial, sg, al, q);
            for (uint32_t x = 0; x < 6; x++)
                print_error("  var[%u] = %.17g\n", x, var[x]);
            fail();
        }
        compared++;
    }
    print_message("query: %d compared, %d near-ties\n", compared, near_ties);
    /* errors pass through */
    assert_int_equal(mdpm_rt_query(&tv.v, &d, 0, 0.1, work), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_rt_query(&tv.v, &d, NAN, 0.1, work), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_rt_query(&tv.v, &d, 0.5, -1, work), MDPM_ERR_INVAL);
    mdpm_rt_demo_init(&d, s, 18);
    assert_int_equal(mdpm_rt_query(&tv.v, &d, 0.5, 0, work), MDPM_ERR_INVAL);
    /* the canary past the workspace is intact */
    {
        unsigned char *c = (unsigned char *)work + ws;
        for (int i = 0; i < 64; i++)
            assert_int_equal(c[i], 0x5A);
    }
    free(work);
    tv_free(&t, &tv);
    tm_free(&t);
}

/* ------------------------------------------------------- quantization */

/* lo/hi limits of pi' when every nhat is off by at most a factor f, where
 * f2 = f^2: pi' <= pi f^2 / (pi f^2 + 1 - pi), pi' >= pi / (pi + (1-pi) f^2). */
static int within_bound(double pq, double p, double f2)
{
    double hi = p * f2 / (p * f2 + (1 - p)), lo = p / (p + (1 - p) * f2);
    return pq >= lo * (1 - 1e-13) && pq <= hi * (1 + 1e-13);
}

static void test_precision_bound(void **state)
{
    (void)state;
    tmet t;
    tm_init(&t, 6, 3); /* N = 18 */
    /* arbitrary doubles (not multiples of anything), max exactly 1.5 */
    for (uint32_t x = 0; x < 6; x++)
        for (uint32_t y = x + 1; y < 6; y++)
            set_d(&t, x, y, urand());
    double maxD = 0;
    for (uint32_t i = 0; i < 18; i++)
        for (uint32_t j = i + 1; j < 18; j++) {
            double v = 1.5 * urand();
            set_D(&t, i, j, v);
            if (v > maxD)
                maxD = v;
        }
    set_D(&t, 2, 11, 1.5);
    maxD = 1.5;

    tview tv[3];
    const int precs[3] = {MDPM_PREC_F32, MDPM_PREC_U16, MDPM_PREC_U8};
    const double qmax[3] = {0, 65535, 255};
    double err[3]; /* guaranteed per-value decode error */
    for (int k = 0; k < 3; k++) {
        tm_encode(&t, precs[k], &tv[k]);
        double sc = tv[k].v.pair_scale;
        if (k == 0) {
            assert_true(sc == 1.0);
            err[k] = ldexp(maxD, -24);
        } else {
            /* smallest binary32 scale with scale * QMAX >= max v */
            assert_true(sc * qmax[k] >= maxD);
            assert_true((double)nextafterf((float)sc, 0) * qmax[k] < maxD);
            err[k] = sc * (0.5 + ldexp(1, -22));
        }
        /* the premise: every decoded D within err of the true value */
        double worst = 0;
        for (uint32_t i = 0; i < 18; i++)
            for (uint32_t j = 0; j < 18; j++) {
                double e = fabs((double)mdpm_rt_pair_dist(&tv[k].v, i, j) - t.D[i * 18 + j]);
                if (e > worst)
                    worst = e;
            }
        print_message("precision %d: scale %.9g, worst decode error %.3g (bound %.3g)\n",
                      precs[k], sc, worst, err[k]);
        assert_true(worst <= err[k]);
        if (k > 0)
            assert_true(worst > 0.25 * err[k]); /* quantization did happen */
    }
    /* the u16 bytes, decoded by hand, give exactly what the runtime gives */
    {
        const uint8_t *pv = tv[1].v.pair_values;
        double sc = tv[1].v.pair_scale;
        for (uint32_t i = 0; i < 18; i++)
            for (uint32_t j = i + 1; j < 18; j++) {
                size_t o = 2 * tri(18, i, j);
                double q = (double)(pv[o] | pv[o + 1] << 8);
                assert_true(q * sc == (double)mdpm_rt_pair_dist(&tv[1].v, i, j));
            }
    }

    mdpm_rt_sample st[18];
    uint32_t cnt[18] = {0};
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, st, 18);
    for (int k = 0; k < 9; k++) {
        uint32_t x = urand_below(6), a = urand_below(3);
        assert_int_equal(mdpm_rt_demo_add(&d, &tv[0].v, x, a), 0);
        cnt[x * 3 + a]++;
    }
    double *Dwrong = malloc(18 * 18 * sizeof *Dwrong);
    double *Dswap = malloc(18 * 18 * sizeof *Dswap);
    assert_true(Dwrong && Dswap);
    /* byte-swapped u16 decode (an endianness bug) */
    {
        const uint8_t *pv = tv[1].v.pair_values;
        double sc = tv[1].v.pair_scale;
        for (uint32_t i = 0; i < 18; i++) {
            Dswap[i * 18 + i] = 0;
            for (uint32_t j = i + 1; j < 18; j++) {
                size_t o = 2 * tri(18, i, j);
                Dswap[i * 18 + j] = Dswap[j * 18 + i] = (double)(pv[o] << 8 | pv[o + 1]) * sc;
            }
        }
    }
    const double sigmas[] = {0.05, 0.2, 1};
    const double alpha = 1e-3;
    double util[3] = {0};
    for (size_t si = 0; si < 3; si++) {
        double sg = sigmas[si];
        for (int k = 0; k < 3; k++) {
            double f2 = exp(2 * err[k] / sg);
            int wrong_caught = 0, swap_caught = 0, differs = 0;
            for (uint32_t x = 0; x < 6; x++) {
                double nh[3], pr[3], prw[3];
                mdpm_real nhat[3], pi[3];
                ref_classify(&t, cnt, sg, alpha, x, nh, pr);
                assert_true(mdpm_rt_classify(&tv[k].v, &d, sg, alpha, x, nhat, pi) >= 0);
                for (uint32_t a = 0; a < 3; a++) {
                    if (!within_bound(pi[a], pr[a], f2)) {
                        print_error("precision %d sigma %g x %u a %u: pi %.17g, exact %.17g, "
                                    "factor %.17g\n",
                                    precs[k], sg, x, a, (double)pi[a], pr[a], f2);
                        fail();
                    }
                    if (fabs(pi[a] - pr[a]) > 1e-12 * pr[a])
                        differs++;
                    if (pr[a] > 0 && pi[a] > 0 && f2 > 1) {
                        double u = fabs(log(pi[a] / pr[a])) / log(f2);
                        if (u > util[k])
                            util[k] = u;
                    }
                }
                if (k == 0)
                    continue;
                /* A decoder off by one quantum, in the worst direction for
                 * each action in turn: the bound must catch it. */
                double sc = tv[k].v.pair_scale;
                for (uint32_t target = 0; target < 3; target++) {
                    memcpy(Dwrong, t.D, 18 * 18 * sizeof *Dwrong);
                    for (uint32_t a = 0; a < 3; a++)
                        for (uint32_t j = 0; j < 18; j++) {
                            double dec = (double)mdpm_rt_pair_dist(&tv[k].v, x * 3 + a, j);
                            double w = a == target ? dec - sc : dec + sc;
                            Dwrong[(x * 3 + a) * 18 + j] = w < 0 ? 0 : w;
                        }
                    ref_classify_D(&t, Dwrong, cnt, sg, alpha, x, nh, prw);
                    if (!within_bound(prw[target], pr[target], f2))
                        wrong_caught++;
                }
                if (k == 1) {
                    ref_classify_D(&t, Dswap, cnt, sg, alpha, x, nh, prw);
                    for (uint32_t a = 0; a < 3; a++)
                        if (!within_bound(prw[a], pr[a], f2))
                            swap_caught++;
                }
            }
            if (k > 0) {
                print_message("precision %d sigma %g: off-by-one-quantum decode caught at "
                              "%d/18 (state, action)",
                              precs[k], sg, wrong_caught);
                if (k == 1)
                    print_message(", byte-swapped u16 at %d/18", swap_caught);
                print_message("\n");
                assert_true(wrong_caught >= 1);
                if (k == 1)
                    assert_true(swap_caught >= 1);
                assert_true(differs >= 1);
            }
        }
    }
    for (int k = 0; k < 3; k++)
        print_message("precision %d: largest |log(pi'/pi)| uses %.0f%% of the bound\n", precs[k],
                      100 * util[k]);
    free(Dwrong);
    free(Dswap);
    for (int k = 0; k < 3; k++)
        tv_free(&t, &tv[k]);
    tm_free(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exp_neg),
        cmocka_unit_test(test_demo_accumulator),
        cmocka_unit_test(test_classify_hand),
        cmocka_unit_test(test_classify_reference),
        cmocka_unit_test(test_classify_ties_and_errors),
        cmocka_unit_test(test_classify_tiny_sigma),
        cmocka_unit_test(test_variance),
        cmocka_unit_test(test_query_variance),
        cmocka_unit_test(test_precision_bound),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
