/* SPDX-License-Identifier: MIT */
/*
 * test_learn.c -- the host learning helpers (include/mdpm/mdpm.h):
 * leave-one-out likelihood, the bandwidth of --sigma auto (the grid choice
 * and its floor at the demonstration's spacing), and the query strategies
 * (which states may be asked, random/permutation/biased distributions,
 * one-step expected error reduction against a from-scratch re-derivation).
 * Metrics are hand-built (rt_testutil.h); every expected value comes from a
 * closed form in the test or from the reference loops, which classify from
 * scratch with libm exp and never call the code under test.
 */
#include "rt_testutil.h"

/* The floor of --sigma auto from its definition: twice the mean over the
 * distinct demonstrated states of the d* to the nearest other one. */
static double ref_floor(const tmet *t, const uint32_t *cnt)
{
    uint8_t shown[64] = {0};
    uint32_t k = 0;
    for (uint32_t p = 0; p < t->N; p++)
        if (cnt[p] && !shown[p / t->m]) {
            shown[p / t->m] = 1;
            k++;
        }
    if (k < 2)
        return 0;
    double sum = 0;
    for (uint32_t x = 0; x < t->n; x++) {
        if (!shown[x])
            continue;
        double nn = INFINITY;
        for (uint32_t y = 0; y < t->n; y++)
            if (y != x && shown[y] && t->d[x * t->n + y] < nn)
                nn = t->d[x * t->n + y];
        sum += nn;
    }
    return 2 * sum / k;
}

/* Does every demonstrated state with a strict majority label keep it at
 * sigma (no action's pi more than 1e-12 above the label's)? */
static int ref_keeps(const tmet *t, const uint32_t *cnt, double sigma, double alpha)
{
    double nhat[16], pi[16];
    for (uint32_t x = 0; x < t->n; x++) {
        uint32_t best = 0, strict = 0, any = 0;
        for (uint32_t a = 0; a < t->m; a++) {
            uint32_t c = cnt[x * t->m + a];
            any |= c > 0;
            if (c > cnt[x * t->m + best] || a == 0)
                best = a, strict = 1;
            else if (c == cnt[x * t->m + best])
                strict = 0;
        }
        if (!any || !strict)
            continue;
        ref_classify(t, cnt, sigma, alpha, x, nhat, pi);
        for (uint32_t a = 0; a < t->m; a++)
            if (pi[a] > pi[best] + 1e-12)
                return 0;
    }
    return 1;
}

/* The whole rule of docs/runtime.md from its text: max(loo, floor); with at
 * least half of the states demonstrated, halved until every label is kept
 * (down to the grid's smallest value; loo when nothing keeps them). */
static double ref_rule(const tmet *t, const uint32_t *cnt, double loo, double floor, double alpha)
{
    uint32_t k = 0;
    for (uint32_t x = 0; x < t->n; x++)
        for (uint32_t a = 0; a < t->m; a++)
            if (cnt[x * t->m + a]) {
                k++;
                break;
            }
    double f = floor > loo ? floor : loo;
    if (2 * k < t->n)
        return f;
    for (; f > 1e-3; f /= 2)
        if (ref_keeps(t, cnt, f, alpha))
            return f;
    return loo;
}

/* ---------------------------------------------------- leave-one-out */

static void test_loo_hand(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 3, 2);
    fill_generic(&t, 1);
    /* pairs 0=(0,0) 1=(0,1) 2=(1,0) 3=(1,1) */
    set_D(&t, 0, 3, 0.75);
    set_D(&t, 1, 3, 0.25);
    set_D(&t, 2, 0, 1.0);
    tm_encode(&t, MDPM_PREC_F32, &tv);
    mdpm_rt_sample s[6];
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, s, 6);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 1), 0);
    /* sigma 1/2, alpha 1/8:
     *  without (0,0): demo {(1,1)}, at state 0, D(p0,p3) = 3/4, D(p1,p3) = 1/4:
     *    pi(0,0) = (e^{-1.5} + a) / (e^{-1.5} + e^{-0.5} + 2a)
     *  without (1,1): demo {(0,0)}, at state 1, D(p2,p0) = 1, D(p3,p0) = 3/4:
     *    pi(1,1) = (e^{-1.5} + a) / (e^{-2} + e^{-1.5} + 2a) */
    const double a = 0.125;
    double want = log((exp(-1.5) + a) / (exp(-1.5) + exp(-0.5) + 2 * a)) +
                  log((exp(-1.5) + a) / (exp(-2.0) + exp(-1.5) + 2 * a));
    double ll = 0;
    assert_int_equal(mdpm_loo_loglik(t.ctx, &tv.v, &d, 0.5, a, &ll), 0);
    CHECK_CLOSE(ll, want, 1e-13, 0);
    /* the demonstration is restored */
    uint32_t w2[6] = {1, 0, 0, 1, 0, 0};
    assert_demo_is(&d, 6, w2);

    /* one sample: leaving it out leaves nothing; pi is the uniform prior */
    mdpm_rt_demo_init(&d, s, 6);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 1), 0);
    assert_int_equal(mdpm_loo_loglik(t.ctx, &tv.v, &d, 0.5, a, &ll), 0);
    CHECK_CLOSE(ll, log(0.5), 1e-15, 0);
    tv_free(&t, &tv);
    tm_free(&t);
}

static void test_loo_reference(void **state)
{
    (void)state;
    for (int trial = 0; trial < 8; trial++) {
        tmet t;
        tview tv;
        uint32_t n = 3 + urand_below(5), m = 2 + urand_below(3);
        tm_init(&t, n, m);
        fill_generic(&t, 1.5);
        tm_encode(&t, MDPM_PREC_F32, &tv);
        mdpm_rt_sample *s = calloc(t.N, sizeof *s);
        uint32_t *cnt = calloc(t.N, sizeof *cnt), *before = calloc(t.N, sizeof *before);
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, s, t.N);
        uint32_t k = 2 + urand_below(2 * n);
        for (uint32_t i = 0; i < k; i++)
            demo_put(&d, &tv, cnt, &t, urand_below(n), urand_below(m));
        demo_put(&d, &tv, cnt, &t, 1, 0);
        demo_put(&d, &tv, cnt, &t, 1, 0);
        memcpy(before, cnt, t.N * sizeof *cnt);
        for (int g = 0; g < MDPM_SIGMA_GRID_LEN; g++) {
            const double al[] = {1e-3, 0.25};
            for (int ai = 0; ai < 2; ai++) {
                double ll = 0, want = ref_loo(&t, cnt, mdpm_sigma_grid[g], al[ai]);
                assert_int_equal(mdpm_loo_loglik(t.ctx, &tv.v, &d, mdpm_sigma_grid[g], al[ai], &ll),
                                 0);
                CHECK_CLOSE(ll, want, 1e-11, 1e-11);
                assert_demo_is(&d, t.N, before);
            }
        }
        free(s);
        free(cnt);
        free(before);
        tv_free(&t, &tv);
        tm_free(&t);
    }
}

static void test_sigma_grid(void **state)
{
    (void)state;
    const double want[13] = {1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.5, 1, 2, 5, 10};
    assert_int_equal(MDPM_SIGMA_GRID_LEN, 13);
    for (int k = 0; k < 13; k++)
        assert_true(mdpm_sigma_grid[k] == want[k]);
}

/* own choice over the grid; returns -1 when the top two are too close to
 * call from here */
static int ref_sigma_auto(const tmet *t, uint32_t *cnt, double alpha, double *best_ll)
{
    int best = -1;
    double bl = -INFINITY, lls[MDPM_SIGMA_GRID_LEN];
    for (int g = 0; g < MDPM_SIGMA_GRID_LEN; g++) {
        lls[g] = ref_loo(t, cnt, mdpm_sigma_grid[g], alpha);
        if (lls[g] >= bl) { /* >=: ties to the larger sigma */
            bl = lls[g];
            best = g;
        }
    }
    *best_ll = bl;
    for (int g = 0; g < MDPM_SIGMA_GRID_LEN; g++)
        if (g != best && fabs(lls[g] - bl) <= 1e-10 * (1 + fabs(bl)))
            return -1;
    return best;
}

static void test_sigma_auto(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 4, 2); /* N = 8 */
    fill_generic(&t, 1);
    set_D(&t, 0, 1, 0.5);
    tm_encode(&t, MDPM_PREC_F32, &tv);
    mdpm_rt_sample s[8];
    mdpm_rt_demo d;
    double sg = 0, ll = 0;

    /* a single sample: every sigma gives log(1/m); the largest wins */
    mdpm_rt_demo_init(&d, s, 8);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 1), 0);
    assert_int_equal(mdpm_sigma_auto(t.ctx, &tv.v, &d, 1e-3, &sg, &ll), 0);
    assert_true(sg == 10.0);
    CHECK_CLOSE(ll, log(0.5), 1e-14, 0);

    /* (0,0) twice: ll = 2 log((1+a)/(1+2a+exp(-0.5/sigma))), decreasing in
     * sigma, but exp(-0.5/sigma) <= e^-50 vanishes next to a = 1e-3 for
     * sigma <= 0.01: the four smallest sigmas tie exactly, so 0.01 wins. */
    mdpm_rt_demo_init(&d, s, 8);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    assert_int_equal(mdpm_sigma_auto(t.ctx, &tv.v, &d, 1e-3, &sg, &ll), 0);
    assert_true(sg == 1e-2);
    CHECK_CLOSE(ll, 2 * log(1.001 / 1.002), 1e-10, 1e-15);
    {
        uint32_t w[8] = {2, 0, 0, 0, 0, 0, 0, 0};
        assert_demo_is(&d, 8, w);
    }
    /* alpha must be > 0 */
    assert_true(mdpm_sigma_auto(t.ctx, &tv.v, &d, 0, &sg, &ll) < 0);
    tv_free(&t, &tv);
    tm_free(&t);

    /* random cases against the own grid search */
    int decided = 0, interior = 0, floored = 0;
    for (int trial = 0; trial < 12; trial++) {
        uint32_t n = 4 + urand_below(5), m = 2 + urand_below(3);
        tm_init(&t, n, m);
        fill_generic(&t, 1);
        tm_encode(&t, MDPM_PREC_F32, &tv);
        mdpm_rt_sample *st = calloc(t.N, sizeof *st);
        uint32_t *cnt = calloc(t.N, sizeof *cnt);
        mdpm_rt_demo_init(&d, st, t.N);
        /* a noisy "policy": action x % m at state x, mostly */
        for (uint32_t i = 0; i < 3 * n; i++) {
            uint32_t x = urand_below(n), a = urand() < 0.8 ? x % m : urand_below(m);
            demo_put(&d, &tv, cnt, &t, x, a);
        }
        double al = trial % 2 ? 1e-3 : 0.1, want_ll, fl = ref_floor(&t, cnt);
        int g = ref_sigma_auto(&t, cnt, al, &want_ll);
        mdpm_sigma_choice c;
        assert_int_equal(mdpm_sigma_choose(t.ctx, &tv.v, &d, al, &c), 0);
        assert_int_equal(mdpm_sigma_auto(t.ctx, &tv.v, &d, al, &sg, &ll), 0);
        assert_true(sg == c.sigma && ll == c.loo_ll);
        CHECK_CLOSE(ll, want_ll, 1e-11, 1e-11);
        CHECK_CLOSE(c.floor, fl, 1e-6, 0); /* d* stored as f32 */
        if (g >= 0) {
            decided++;
            interior += g > 0 && g < MDPM_SIGMA_GRID_LEN - 1;
            if (c.loo_sigma != mdpm_sigma_grid[g]) {
                print_error("trial %d: loo sigma %g, want %g\n", trial, c.loo_sigma, mdpm_sigma_grid[g]);
                fail();
            }
        } else {
            /* too close to call: the choice must at least reach the best ll */
            double l2 = ref_loo(&t, cnt, c.loo_sigma, al);
            CHECK_CLOSE(l2, want_ll, 1e-10, 1e-10);
        }
        /* the floor and, at least half demonstrated, the halving */
        double want_s = ref_rule(&t, cnt, c.loo_sigma, fl, al);
        CHECK_CLOSE(c.sigma, want_s, 1e-9, 0);
        assert_int_equal(c.floored, c.sigma != c.loo_sigma);
        floored += c.floored;
        free(st);
        free(cnt);
        tv_free(&t, &tv);
        tm_free(&t);
    }
    print_message("sigma auto: %d/12 decided by the reference, %d interior optima, %d floored\n",
                  decided, interior, floored);
    assert_true(decided >= 6);
}

/* ------------------------------------------------- query strategies */

/* 8 states x 2 actions; state 0 is at d* = 1 from everything, states 1..7
 * are at d* = 1/64 from each other. */
static void make_cluster(tmet *t, tview *tv)
{
    tm_init(t, 8, 2);
    for (uint32_t x = 0; x < 8; x++)
        for (uint32_t y = x + 1; y < 8; y++)
            set_d(t, x, y, x == 0 ? 1.0 : 1.0 / 64);
    for (uint32_t i = 0; i < 16; i++)
        for (uint32_t j = i + 1; j < 16; j++)
            set_D(t, i, j, t->d[(i / 2) * 8 + j / 2] + (i % 2 != j % 2 ? 0.125 : 0));
    tm_encode(t, MDPM_PREC_F32, tv);
}

static void test_query_strategies(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    make_cluster(&t, &tv);
    mdpm_rt_sample s[16], s2[16], s3[16], s4[16];
    mdpm_rt_demo d, d2;
    const int strat[3] = {MDPM_QUERY_RANDOM, MDPM_QUERY_PERMUTATION, MDPM_QUERY_BIASED};
    const double sg = 0.1, al = 1e-3;

    assert_int_equal(mdpm_query_strategy_parse("variance"), MDPM_QUERY_VARIANCE);
    assert_int_equal(mdpm_query_strategy_parse("random"), MDPM_QUERY_RANDOM);
    assert_int_equal(mdpm_query_strategy_parse("biased"), MDPM_QUERY_BIASED);
    assert_int_equal(mdpm_query_strategy_parse("permutation"), MDPM_QUERY_PERMUTATION);
    assert_int_equal(mdpm_query_strategy_parse("nope"), -1);

    /* demonstrated {1, 3, 4}; a second demo with the same states but other
     * actions, counts and insertion order */
    mdpm_rt_demo_init(&d, s, 16);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 3, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 4, 0), 0);
    mdpm_rt_demo_init(&d2, s2, 16);
    assert_int_equal(mdpm_rt_demo_add(&d2, &tv.v, 4, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d2, &tv.v, 4, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d2, &tv.v, 1, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d2, &tv.v, 3, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d2, &tv.v, 1, 0), 0);
    int freq[3][8] = {{0}};
    const int seeds = 3000;
    for (int k = 0; k < 3; k++)
        for (uint64_t seed = 1; seed <= (uint64_t)seeds; seed++) {
            uint32_t x = 99, y = 99, z = 99;
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &d, strat[k], sg, al, seed, &x), 0);
            assert_true(x < 8);
            if (x == 1 || x == 3 || x == 4) {
                print_error("strategy %d seed %llu returned demonstrated state %u\n", strat[k],
                            (unsigned long long)seed, x);
                fail();
            }
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &d, strat[k], sg, al, seed, &y), 0);
            assert_int_equal(x, y); /* deterministic */
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &d2, strat[k], sg, al, seed, &z), 0);
            assert_int_equal(x, z); /* depends only on the set of states */
            freq[k][x]++;
        }
    /* random: uniform over the 5 undemonstrated states */
    for (uint32_t x = 0; x < 8; x++)
        if (x != 1 && x != 3 && x != 4)
            CHECK_CLOSE((double)freq[0][x] / seeds, 0.2, 0, 0.04);
    /* permutation: every undemonstrated state comes first for some seed */
    for (uint32_t x = 0; x < 8; x++)
        if (x != 1 && x != 3 && x != 4)
            assert_true(freq[1][x] > 0);

    /* biased, empty demonstration: P(x) proportional to
     * w(x) = 1 / sum_y exp(-d*(x,y)/sigma) */
    {
        mdpm_rt_demo e;
        mdpm_rt_demo_init(&e, s4, 16);
        int bf[8] = {0}, rf[8] = {0};
        for (uint64_t seed = 1; seed <= (uint64_t)seeds; seed++) {
            uint32_t x = 99;
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &e, MDPM_QUERY_BIASED, sg, al, seed, &x), 0);
            assert_true(x < 8);
            bf[x]++;
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &e, MDPM_QUERY_RANDOM, sg, al, seed, &x), 0);
            assert_true(x < 8);
            rf[x]++;
        }
        double w[8], W = 0;
        for (uint32_t x = 0; x < 8; x++) {
            double z = 0;
            for (uint32_t y = 0; y < 8; y++)
                z += exp(-t.d[x * 8 + y] / sg);
            w[x] = 1 / z;
            W += w[x];
        }
        int maxc = 0;
        for (uint32_t x = 1; x < 8; x++)
            if (bf[x] > maxc)
                maxc = bf[x];
        print_message("biased: isolated state %d/%d (expected %.3f), most frequent clustered %d\n",
                      bf[0], seeds, w[0] / W, maxc);
        assert_true(bf[0] > 2 * maxc);
        for (uint32_t x = 0; x < 8; x++) {
            CHECK_CLOSE((double)bf[x] / seeds, w[x] / W, 0, 0.04);
            CHECK_CLOSE((double)rf[x] / seeds, 1.0 / 8, 0, 0.04);
        }
    }

    /* permutation: one seed walks one order; the answer for any demonstrated
     * set is the first state of that order not in it */
    int distinct_orders = 0;
    uint32_t first_order[8];
    for (uint64_t seed = 1; seed <= 20; seed++) {
        uint32_t order[8], seen = 0;
        mdpm_rt_demo w;
        mdpm_rt_demo_init(&w, s3, 16);
        for (int k = 0; k < 8; k++) {
            uint32_t x = 99;
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &w, MDPM_QUERY_PERMUTATION, sg, al, seed, &x),
                             0);
            assert_true(x < 8);
            assert_false(seen & (1u << x));
            seen |= 1u << x;
            order[k] = x;
            assert_int_equal(mdpm_rt_demo_add(&w, &tv.v, x, (uint32_t)k % 2), 0);
        }
        assert_int_equal(seen, 0xFF);
        /* all demonstrated: any state */
        for (int k = 0; k < 3; k++) {
            uint32_t x = 99;
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &w, strat[k], sg, al, seed, &x), 0);
            assert_true(x < 8);
        }
        if (seed == 1)
            memcpy(first_order, order, sizeof order);
        else if (memcmp(first_order, order, sizeof order))
            distinct_orders++;
        /* random subsets */
        for (int trial = 0; trial < 30; trial++) {
            uint32_t mask = urand_below(255); /* never all 8 */
            mdpm_rt_demo_init(&w, s3, 16);
            for (uint32_t x = 0; x < 8; x++)
                if (mask & (1u << x))
                    assert_int_equal(mdpm_rt_demo_add(&w, &tv.v, x, x % 2), 0);
            uint32_t want = 99, got = 99;
            for (int k = 0; k < 8; k++)
                if (!(mask & (1u << order[k]))) {
                    want = order[k];
                    break;
                }
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &w, MDPM_QUERY_PERMUTATION, sg, al, seed, &got),
                             0);
            assert_int_equal(got, want);
        }
    }
    assert_true(distinct_orders >= 15); /* seeds matter */

    /* variance through mdpm_query is the runtime's query */
    {
        mdpm_real work[2];
        uint32_t x = 99;
        assert_int_equal(mdpm_query(t.ctx, &tv.v, &d, MDPM_QUERY_VARIANCE, sg, al, 7, &x), 0);
        assert_int_equal((int)x, mdpm_rt_query(&tv.v, &d, sg, al, work));
    }
    /* an unknown strategy is refused */
    {
        uint32_t x = 99;
        assert_true(mdpm_query(t.ctx, &tv.v, &d, 42, sg, al, 1, &x) < 0);
    }
    tv_free(&t, &tv);
    tm_free(&t);
}


/* The floor by hand: three demonstrated states with d*(0,1) = 1/4,
 * d*(0,2) = d*(1,2) = 1/2: nearest neighbours 1/4, 1/4, 1/2, floor
 * 2 (1/3) = 2/3.  Labels that disagree with their neighbours make
 * leave-one-out prefer the smallest sigma, so the floor decides. */
static void make_floor_world(tmet *t, tview *tv, uint32_t n)
{
    tm_init(t, n, 2);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++)
            set_d(t, x, y, x == 0 && y == 1 ? 0.25 : 0.5);
    for (uint32_t i = 0; i < 2 * n; i++)
        for (uint32_t j = i + 1; j < 2 * n; j++)
            set_D(t, i, j, t->d[(i / 2) * n + j / 2] + (i % 2 != j % 2 ? 0.25 : 0));
    tm_encode(t, MDPM_PREC_F32, tv);
}

static void test_sigma_floor(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    make_floor_world(&t, &tv, 8); /* 3 of 8 states shown: below half, no halving */
    mdpm_rt_sample s[16];
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, s, 16);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 0), 0);
    mdpm_sigma_choice c;
    assert_int_equal(mdpm_sigma_choose(t.ctx, &tv.v, &d, 1e-3, &c), 0);
    CHECK_CLOSE(c.floor, 2.0 / 3.0, 1e-12, 0);
    assert_true(c.loo_sigma < 2.0 / 3.0);
    assert_true(c.floored);
    CHECK_CLOSE(c.sigma, 2.0 / 3.0, 1e-12, 0);
    /* repeated samples of one state do not change the spacing */
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 1), 0);
    assert_int_equal(mdpm_sigma_choose(t.ctx, &tv.v, &d, 1e-3, &c), 0);
    CHECK_CLOSE(c.floor, 2.0 / 3.0, 1e-12, 0);
    assert_int_equal(c.halved, 0);
    tv_free(&t, &tv);
    tm_free(&t);

    /* the same three samples among 4 states (at least half): at sigma 2/3
     * state 1 is outvoted (alpha aside, action 1: 1 + e^{-3/4} + e^{-9/8} =
     * 1.797 against action 0: 2 e^{-3/8} + e^{-3/4} = 1.846); at 1/3 every
     * state keeps its label (state 1: 1.328 against 1.168). */
    make_floor_world(&t, &tv, 4);
    mdpm_rt_demo_init(&d, s, 16);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 0, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 1, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 2, 0), 0);
    assert_int_equal(mdpm_sigma_choose(t.ctx, &tv.v, &d, 1e-3, &c), 0);
    CHECK_CLOSE(c.floor, 2.0 / 3.0, 1e-12, 0);
    assert_true(c.loo_sigma < 1.0 / 3.0);
    assert_int_equal(c.halved, 1);
    assert_true(c.floored);
    CHECK_CLOSE(c.sigma, 1.0 / 3.0, 1e-12, 0);

    /* empty and one-state demonstrations: no spacing, the largest grid sigma */
    mdpm_rt_demo_init(&d, s, 8);
    assert_int_equal(mdpm_sigma_choose(t.ctx, &tv.v, &d, 1e-3, &c), 0);
    assert_true(c.floor == 0 && !c.floored && c.sigma == mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN - 1]);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 3, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, 3, 1), 0);
    assert_int_equal(mdpm_sigma_choose(t.ctx, &tv.v, &d, 1e-3, &c), 0);
    assert_true(c.floor == 0 && c.sigma == mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN - 1]);
    tv_free(&t, &tv);
    tm_free(&t);
}

/* Expected number of misclassified states, sum_y (1 - max_b pi(y,b)). */
static double ref_err(const tmet *t, const uint32_t *cnt, double sigma, double alpha)
{
    double e = 0, nhat[16], pi[16];
    for (uint32_t y = 0; y < t->n; y++) {
        ref_classify(t, cnt, sigma, alpha, y, nhat, pi);
        double top = 0;
        for (uint32_t b = 0; b < t->m; b++)
            top = pi[b] > top ? pi[b] : top;
        e += 1 - top;
    }
    return e;
}

/* Expected error reduction at x, by adding each answer to the counts and
 * classifying every state again from scratch. */
static double ref_eer(const tmet *t, uint32_t *cnt, double sigma, double alpha, uint32_t x)
{
    double nhat[16], pi[16], expect = 0;
    ref_classify(t, cnt, sigma, alpha, x, nhat, pi);
    for (uint32_t a = 0; a < t->m; a++) {
        cnt[x * t->m + a]++;
        expect += pi[a] * ref_err(t, cnt, sigma, alpha);
        cnt[x * t->m + a]--;
    }
    return ref_err(t, cnt, sigma, alpha) - expect;
}

static void test_query_eer(void **state)
{
    (void)state;
    int strict = 0;
    for (int trial = 0; trial < 10; trial++) {
        tmet t;
        tview tv;
        uint32_t n = 4 + urand_below(6), m = 2 + urand_below(3);
        tm_init(&t, n, m);
        fill_generic(&t, 1);
        tm_encode(&t, MDPM_PREC_F32, &tv);
        mdpm_rt_sample *s = calloc(t.N, sizeof *s);
        uint32_t *cnt = calloc(t.N, sizeof *cnt), xs[16];
        double sc[16];
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, s, t.N);
        uint32_t k = (uint32_t)trial % 3; /* 0, 1 or 2 samples first */
        for (uint32_t i = 0; i < k; i++)
            demo_put(&d, &tv, cnt, &t, urand_below(n), urand_below(m));
        double sg = trial % 2 ? 0.3 : 0.1, al = 1e-3;
        int got = mdpm_query_top(t.ctx, &tv.v, &d, MDPM_QUERY_EER, sg, al, 1, n, xs, sc);
        uint32_t shown = 0;
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t a = 0; a < m; a++)
                if (cnt[x * m + a]) {
                    shown++;
                    break;
                }
        assert_int_equal(got, (int)(n - shown)); /* fill_generic: no absorbing state */
        double best = -INFINITY;
        for (int i = 0; i < got; i++) {
            double want = ref_eer(&t, cnt, sg, al, xs[i]);
            CHECK_CLOSE(sc[i], want, 1e-6, 1e-9); /* D stored as f32 */
            if (i)
                assert_true(sc[i] <= sc[i - 1]);
            best = want > best ? want : best;
            for (uint32_t a = 0; a < m; a++)
                assert_int_equal(cnt[xs[i] * m + a], 0);
        }
        /* the first is the reference's best (up to f32 rounding) */
        CHECK_CLOSE(ref_eer(&t, cnt, sg, al, xs[0]), best, 1e-6, 1e-9);
        if (got > 1 && sc[0] > sc[1] + 1e-6)
            strict++;
        uint32_t one = 99;
        assert_int_equal(mdpm_query(t.ctx, &tv.v, &d, MDPM_QUERY_DEFAULT, sg, al, 1, &one), 0);
        assert_int_equal(one, xs[0]);
        free(s);
        free(cnt);
        tv_free(&t, &tv);
        tm_free(&t);
    }
    assert_true(strict >= 5); /* the scores did discriminate */
}

/* No strategy asks about a demonstrated state while others remain, nor
 * about a state whose actions are all equivalent. */
static void test_query_eligible(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    /* 6 states x 2 actions; state 5 absorbing: D((5,0),(5,1)) = 0 */
    tm_init(&t, 6, 2);
    fill_generic(&t, 1);
    set_D(&t, 10, 11, 0);
    for (uint32_t j = 0; j < 10; j++)
        set_D(&t, 11, j, t.D[10 * 12 + j]); /* the same row, so D stays a metric */
    tm_encode(&t, MDPM_PREC_F32, &tv);
    mdpm_rt_sample s[12];
    mdpm_rt_demo d;
    const int strat[5] = {MDPM_QUERY_EER, MDPM_QUERY_VARIANCE, MDPM_QUERY_RANDOM,
                          MDPM_QUERY_BIASED, MDPM_QUERY_PERMUTATION};
    for (int k = 0; k < 5; k++) {
        uint32_t order[6], count = 0;
        mdpm_rt_demo_init(&d, s, 12);
        /* walk until every informative state is shown: 5 queries, all distinct, never 5 */
        for (int q = 0; q < 5; q++) {
            uint32_t x = 99;
            double sg;
            if (d.total)
                assert_int_equal(mdpm_sigma_auto(t.ctx, &tv.v, &d, 1e-3, &sg, NULL), 0);
            else
                sg = 10; /* what sigma auto gives an empty demonstration */
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &d, strat[k], sg, 1e-3, 3, &x), 0);
            assert_true(x < 5);
            for (uint32_t i = 0; i < count; i++)
                assert_true(order[i] != x);
            order[count++] = x;
            assert_int_equal(mdpm_rt_demo_add(&d, &tv.v, x, (uint32_t)q % 2), 0);
        }
        /* all informative states shown: a shown one again, still not state 5 */
        for (uint64_t seed = 1; seed < 20; seed++) {
            uint32_t x = 99;
            assert_int_equal(mdpm_query(t.ctx, &tv.v, &d, strat[k], 0.2, 1e-3, seed, &x), 0);
            assert_true(x < 5);
        }
        /* --top: never more than the eligible states */
        uint32_t xs[6];
        assert_int_equal(mdpm_query_top(t.ctx, &tv.v, &d, strat[k], 0.2, 1e-3, 1, 6, xs, NULL), 5);
    }
    /* every state absorbing (one action): every state may be asked */
    {
        tmet u;
        tview uv;
        tm_init(&u, 3, 1);
        fill_generic(&u, 1);
        tm_encode(&u, MDPM_PREC_F32, &uv);
        mdpm_rt_sample us[3];
        mdpm_rt_demo ud;
        mdpm_rt_demo_init(&ud, us, 3);
        uint32_t xs[3];
        assert_int_equal(mdpm_query_top(u.ctx, &uv.v, &ud, MDPM_QUERY_EER, 0.2, 1e-3, 1, 3, xs, NULL), 3);
        tv_free(&u, &uv);
        tm_free(&u);
    }
    /* bad arguments */
    {
        uint32_t x;
        assert_true(mdpm_query(t.ctx, &tv.v, &d, MDPM_QUERY_EER, 0, 1e-3, 1, &x) < 0);
        assert_true(mdpm_query(t.ctx, &tv.v, &d, MDPM_QUERY_EER, NAN, 1e-3, 1, &x) < 0);
        assert_true(mdpm_query(t.ctx, &tv.v, &d, -1, 0.1, 1e-3, 1, &x) < 0);
        assert_int_equal(mdpm_query_strategy_parse("eer"), MDPM_QUERY_EER);
    }
    tv_free(&t, &tv);
    tm_free(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_loo_hand),
        cmocka_unit_test(test_loo_reference),
        cmocka_unit_test(test_sigma_grid),
        cmocka_unit_test(test_sigma_auto),
        cmocka_unit_test(test_sigma_floor),
        cmocka_unit_test(test_query_strategies),
        cmocka_unit_test(test_query_eer),
        cmocka_unit_test(test_query_eligible),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
