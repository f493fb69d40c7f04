/* SPDX-License-Identifier: MIT */
/*
 * test_xp.c -- unit tests of the experiment library: value iteration on a
 * hand-worked MDP, the transition distance on a chain, the GIRL gradient
 * against central finite differences, the dense classifier against the
 * runtime's mdpm_rt_classify, and determinism of demonstrations.
 * Prints "N passed, M failed"; exit status 1 on any failure.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xp.h"

static int passed, failed;

#define CHECK(cond, ...)                                                                           \
    do {                                                                                           \
        if (cond)                                                                                  \
            passed++;                                                                              \
        else {                                                                                     \
            failed++;                                                                              \
            fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);                                   \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fprintf(stderr, "\n");                                                                 \
        }                                                                                          \
    } while (0)

/*
 * Two states, two actions, gamma 0.5, r = (0, 1):
 *   state 0: a0 -> 0 or 1 with 1/2 each; a1 -> 1.   state 1: both stay.
 * V(1) = 1/(1-0.5) = 2; Q(0,1) = 0.5*2 = 1; Q(0,0) = 0.5(0.5 V(0) + 1);
 * V(0) = max(0.25 V(0) + 0.5, 1) = 1, so Q(0,0) = 0.75.  Q(1,.) = 2 (a tie).
 */
static void test_value_iteration(void)
{
    const double P[2 * 2 * 2] = {0.5, 0.5, 0, 1, 0, 1, 0, 1};
    const double rp[4] = {0, 0, 1, 1};
    xp_mdp x;
    CHECK(xp_mdp_init(&x, 2, 2, P) == 0, "init");
    double V[2] = {0, 0}, Q[4];
    uint32_t it;
    CHECK(xp_solve(&x, rp, 0.5, 1e-12, 10000, V, Q, &it) == 0, "solve converges");
    CHECK(fabs(V[0] - 1) < 1e-11 && fabs(V[1] - 2) < 1e-11, "V = (1, 2), got (%.15g, %.15g)", V[0], V[1]);
    CHECK(fabs(Q[0] - 0.75) < 1e-11 && fabs(Q[1] - 1) < 1e-11, "Q(0,.) = (0.75, 1), got (%.15g, %.15g)", Q[0], Q[1]);
    CHECK(fabs(Q[2] - 2) < 1e-11 && fabs(Q[3] - 2) < 1e-11, "Q(1,.) = 2");
    uint8_t opt[4];
    double mean = xp_optimal_set(2, 2, Q, XP_TIE_TOL, opt);
    CHECK(!opt[0] && opt[1] && opt[2] && opt[3], "optimal sets {a1}, {a0,a1}");
    CHECK(fabs(mean - 1.5) < 1e-15, "mean set size 1.5");
    /* tolerance: stopping guarantees |V - V*| <= tol */
    double V2[2] = {0, 0};
    xp_solve(&x, rp, 0.5, 1e-3, 10000, V2, Q, NULL);
    CHECK(fabs(V2[0] - 1) <= 1e-3 && fabs(V2[1] - 2) <= 1e-3, "|V - V*| <= tol");
    /* max_iter reached */
    double V3[2] = {0, 0};
    CHECK(xp_solve(&x, rp, 0.5, 1e-12, 3, V3, Q, NULL) == MDPM_ERR_LIMIT, "max_iter reports LIMIT");
    /* demonstration labels: optimal labels always in the set */
    uint64_t s = 7;
    for (int k = 0; k < 100; k++) {
        uint32_t st[2], ac[2];
        xp_demo_sample(2, 2, 2, Q, opt, 0, &s, st, ac);
        int ok = st[0] != st[1] && opt[st[0] * 2 + ac[0]] && opt[st[1] * 2 + ac[1]];
        if (!ok) {
            CHECK(0, "optimal demo labels");
            break;
        }
    }
    xp_mdp_free(&x);
}

/* chain 0 -> 1 -> 2 -> 2, one action */
static void test_transition(void)
{
    const double P[9] = {0, 1, 0, 0, 0, 1, 0, 0, 1};
    xp_mdp x;
    xp_mdp_init(&x, 3, 1, P);
    xp_dist d;
    xp_dist_alloc(&d, 3, 1);
    xp_dist_transition(&d, &x);
    CHECK(d.D[0 * 3 + 0] == 0, "diagonal 0");
    CHECK(d.D[0 * 3 + 1] == 1, "(0) -> 1: successor is 1: 1 + 0");
    CHECK(d.D[0 * 3 + 2] == 2, "(0) -> 2: 1 + 1");
    CHECK(d.D[2 * 3 + 0] == 4, "(2) -> 0 unreachable: n + 1");
    CHECK(d.D[1 * 3 + 0] == 4, "(1) -> 0 unreachable");
    double g[9];
    xp_ground_steps(&x, g);
    CHECK(g[0 * 3 + 2] == 1 && g[0 * 3 + 1] == 0.5 && g[2 * 3 + 0] == 1, "steps ground");
    xp_dist_free(&d);
    xp_mdp_free(&x);
}

static void test_girl_gradient(void)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    for (uint64_t seed = 1; seed <= 4; seed++) {
        mdpm_model *m = NULL;
        mdpm_gen_random(ctx, 8, 3, 0.3, 0.6, seed, &m);
        xp_mdp x;
        xp_mdp_init(&x, 8, 3, m->P);
        xp_girl_opts o;
        xp_girl_opts_default(&o);
        o.eta = 3;
        o.gamma = 0.9;
        double r[8], g[8], V[8] = {0};
        uint64_t s = seed * 99;
        for (int i = 0; i < 8; i++)
            r[i] = mdpm_rng_uniform(&s);
        xp_sample smp[4] = {{0 * 3 + 1, 2}, {0 * 3 + 2, 1}, {3 * 3 + 0, 1}, {6 * 3 + 2, 1}};
        double E;
        CHECK(xp_girl_objective(&x, &o, smp, 4, r, V, &E, g) == 0, "objective");
        double maxg = 0, maxerr = 0;
        for (int i = 0; i < 8; i++) {
            double h = 1e-5, rp[8], rm[8], Ep, Em, Vp[8] = {0}, Vm[8] = {0};
            memcpy(rp, r, sizeof r);
            memcpy(rm, r, sizeof r);
            rp[i] += h;
            rm[i] -= h;
            xp_girl_objective(&x, &o, smp, 4, rp, Vp, &Ep, NULL);
            xp_girl_objective(&x, &o, smp, 4, rm, Vm, &Em, NULL);
            double fd = (Ep - Em) / (2 * h);
            if (fabs(g[i]) > maxg)
                maxg = fabs(g[i]);
            if (fabs(fd - g[i]) > maxerr)
                maxerr = fabs(fd - g[i]);
        }
        CHECK(maxg > 1e-6, "gradient not trivially zero (seed %llu)", (unsigned long long)seed);
        CHECK(maxerr <= 1e-5 * (maxg > 1 ? maxg : 1),
              "GIRL gradient vs finite differences (seed %llu): max error %.3g, max |g| %.3g",
              (unsigned long long)seed, maxerr, maxg);
        /* fitting lowers the objective */
        double rr[8], E0, E1;
        uint32_t pred[8];
        CHECK(xp_girl_fit(&x, &o, smp, 4, rr, pred, &E0, &E1) == 0, "fit");
        CHECK(E1 < E0, "fit lowers E: %.6g -> %.6g", E0, E1);
        xp_mdp_free(&x);
        mdpm_model_free(ctx, m);
    }
    mdpm_ctx_free(ctx);
}

/* The dense classifier agrees with the runtime on an f32 metric file. */
static void test_classifier_vs_runtime(void)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *m = NULL;
    mdpm_gen_random(ctx, 12, 3, 0.2, 0.4, 5, &m);
    mdpm_compile_opts co;
    mdpm_compile_opts_default(&co);
    co.threads = 1;
    mdpm_metric *mt = NULL;
    CHECK(mdpm_compile(ctx, m, &co, &mt) == 0, "compile");
    uint8_t *buf;
    size_t len;
    mdpm_metric_encode(ctx, mt, NULL, MDPM_PREC_F32, &buf, &len);
    mdpm_rt_metric rt;
    CHECK(mdpm_rt_open(&rt, buf, len) == 0, "open");
    xp_dist d;
    xp_dist_alloc(&d, 12, 3);
    xp_dist_mdp(&d, mt);
    xp_sample smp[4] = {{0 * 3 + 1, 1}, {4 * 3 + 0, 2}, {7 * 3 + 2, 1}, {9 * 3 + 1, 1}};
    mdpm_rt_sample st[36];
    mdpm_rt_demo dm;
    mdpm_rt_demo_init(&dm, st, 36);
    for (int j = 0; j < 4; j++)
        for (uint32_t c = 0; c < smp[j].count; c++)
            mdpm_rt_demo_add(&dm, &rt, smp[j].pair / 3, smp[j].pair % 3);
    const double sig[3] = {0.01, 0.1, 1};
    int agree = 1;
    double maxdiff = 0;
    for (int k = 0; k < 3; k++) {
        uint32_t pred[12];
        double pi[36];
        xp_classify_all(&d, smp, 4, sig[k], XP_ALPHA, pred, pi);
        for (uint32_t x = 0; x < 12; x++) {
            mdpm_real nh[3], p[3];
            int b = mdpm_rt_classify(&rt, &dm, (mdpm_real)sig[k], (mdpm_real)XP_ALPHA, x, nh, p);
            for (int a = 0; a < 3; a++)
                if (fabs(p[a] - pi[x * 3 + a]) > maxdiff)
                    maxdiff = fabs(p[a] - pi[x * 3 + a]);
            /* predictions agree unless the top two are within f32 noise */
            double top = pi[x * 3 + pred[x]], second = 0;
            for (int a = 0; a < 3; a++)
                if ((uint32_t)a != pred[x] && pi[x * 3 + a] > second)
                    second = pi[x * 3 + a];
            if (top - second > 1e-4 && (uint32_t)b != pred[x])
                agree = 0;
        }
    }
    CHECK(agree, "argmax agrees with mdpm_rt_classify");
    CHECK(maxdiff < 1e-4, "pi agrees with mdpm_rt_classify within 1e-4 (max %.3g)", maxdiff);
    /* leave-one-out likelihood agrees with the library's */
    double ll_lib, ll_xp = xp_loo_loglik(&d, smp, 4, 0.1, XP_ALPHA);
    mdpm_loo_loglik(ctx, &rt, &dm, 0.1, XP_ALPHA, &ll_lib);
    CHECK(fabs(ll_lib - ll_xp) < 1e-4 * (1 + fabs(ll_xp)), "LOO log-likelihood %.8g vs library %.8g", ll_xp, ll_lib);
    xp_dist_free(&d);
    mdpm_buffer_free(ctx, buf, len);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, m);
    mdpm_ctx_free(ctx);
}

static void test_zero_one_degenerate(void)
{
    /* with zero-one, every undemonstrated state gets action 0 */
    xp_dist d;
    xp_dist_alloc(&d, 5, 3);
    xp_dist_zero_one(&d);
    xp_sample smp[2] = {{1 * 3 + 2, 1}, {3 * 3 + 1, 1}};
    uint32_t pred[5];
    xp_classify_all(&d, smp, 2, 0.1, XP_ALPHA, pred, NULL);
    CHECK(pred[0] == 0 && pred[2] == 0 && pred[4] == 0 && pred[1] == 2 && pred[3] == 1,
          "zero-one: demonstrated states keep their label, others action 0");
    xp_dist_free(&d);
}

int main(void)
{
    test_value_iteration();
    test_transition();
    test_girl_gradient();
    test_classifier_vs_runtime();
    test_zero_one_degenerate();
    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
