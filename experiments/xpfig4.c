/* SPDX-License-Identifier: MIT */
/*
 * xpfig4.c -- fig4: active learning on the clusters world, four query
 * strategies, optimal and noisy demonstrators.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xprun_int.h"

/* ------------------------------------------------------------------ fig4 */

enum { F4_VAR, F4_RAND, F4_BIAS, F4_PERM, F4_EER, F4_NSER };
static const xpr_series f4_series[F4_NSER] = {
    {"variance", "posterior variance (active)", 0},
    {"random", "random", 0},
    {"biased", "biased (fewer neighbours first)", 0},
    {"permutation", "permutation", 0},
    {"eer", "expected error reduction (mdpm query's default)", 0},
};
static const int f4_strategy[F4_NSER] = {MDPM_QUERY_VARIANCE, MDPM_QUERY_RANDOM, MDPM_QUERY_BIASED,
                                         MDPM_QUERY_PERMUTATION, MDPM_QUERY_EER};

typedef struct f4_cfg {
    const xp_run_opts *o;
    const mdpm_model *mdl;
    const mdpm_rt_metric *rt;
    int reward;
    double eta;
    const double *xs;
    uint32_t npts;
} f4_cfg;

static int f4_trial(void *vcfg, uint32_t k, xpr_table *t)
{
    f4_cfg *c = vcfg;
    const xp_run_opts *o = c->o;
    uint32_t n = c->mdl->n_states, m = c->mdl->n_actions;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    xp_mdp x;
    memset(&x, 0, sizeof x);
    xpr_truth tr;
    memset(&tr, 0, sizeof tr);
    uint8_t *seen = malloc(n);
    uint32_t *pred = malloc(n * sizeof *pred);
    mdpm_real *nhat = malloc(m * sizeof *nhat);
    mdpm_rt_demo d;
    memset(&d, 0, sizeof d);
    int rc = ctx && seen && pred && nhat ? xp_mdp_init(&x, n, m, c->mdl->P) : MDPM_ERR_NOMEM;
    if (rc)
        goto out;
    uint64_t rr = xp_trial_seed(o->seed, TAG_REWARD, k);
    if ((rc = xpr_truth_make(&x, c->reward, NULL, XP_SOLVE_GAMMA, &rr, &tr)) || (rc = mdpm_demo_alloc(ctx, c->rt, &d)))
        goto out;
    for (uint32_t s = 0; s < F4_NSER; s++) {
        uint64_t rd = xp_trial_seed(o->seed, TAG_DEMO, k * 16u + s);
        uint64_t rq = xp_trial_seed(o->seed, TAG_QUERY, k);
        mdpm_rt_demo_init(&d, d.samples, d.capacity);
        memset(seen, 0, n);
        /* every strategy starts from the same uniformly drawn state */
        uint64_t r0 = xp_trial_seed(o->seed, TAG_QUERY, k);
        uint32_t x0 = mdpm_rng_below(&r0, n);
        uint32_t pt = 0;
        for (uint32_t step = 1; step <= n && pt < c->npts; step++) {
            uint32_t q = x0;
            double sigma = 0.1;
            if (step > 1) {
                if ((rc = mdpm_sigma_auto(ctx, c->rt, &d, XP_ALPHA, &sigma, NULL)))
                    goto out;
                /* random strategies: a fresh seed per step; permutation: one seed */
                uint64_t qs = f4_strategy[s] == MDPM_QUERY_PERMUTATION ? rq : rq + step;
                if (f4_strategy[s] == MDPM_QUERY_VARIANCE) {
                    /* the largest posterior variance among the states not yet
                     * demonstrated (mdpm_query's variance strategy also
                     * considers demonstrated states and then re-asks them) */
                    mdpm_real best = -1;
                    for (uint32_t st = 0; st < n; st++) {
                        if (seen[st])
                            continue;
                        int b = mdpm_rt_classify(c->rt, &d, (mdpm_real)sigma, (mdpm_real)XP_ALPHA, st, nhat, NULL);
                        if (b < 0) {
                            rc = b;
                            goto out;
                        }
                        mdpm_real var = mdpm_rt_variance(nhat, m);
                        if (var > best) {
                            best = var;
                            q = st;
                        }
                    }
                } else if ((rc = mdpm_query(ctx, c->rt, &d, f4_strategy[s], sigma, XP_ALPHA, qs, &q)))
                    goto out;
            }
            uint32_t a = xp_demo_label(m, tr.Q + (size_t)q * m, tr.opt + (size_t)q * m, c->eta, &rd);
            if ((rc = mdpm_rt_demo_add(&d, c->rt, q, a)))
                goto out;
            seen[q] = 1;
            while (pt < c->npts && xpr_frac_count(c->xs[pt], n) == step) {
                if ((rc = mdpm_sigma_auto(ctx, c->rt, &d, XP_ALPHA, &sigma, NULL)))
                    goto out;
                for (uint32_t st = 0; st < n; st++) {
                    int b = mdpm_rt_classify(c->rt, &d, (mdpm_real)sigma, (mdpm_real)XP_ALPHA, st, nhat, NULL);
                    if (b < 0) {
                        rc = b;
                        goto out;
                    }
                    pred[st] = (uint32_t)b;
                }
                double *v = xpr_cell(t, k, pt, s);
                xp_accuracy(n, m, pred, tr.opt, seen, &v[0], &v[1]);
                pt++;
            }
        }
    }
out:
    if (ctx && d.samples)
        mdpm_demo_release(ctx, &d);
    free(seen);
    free(pred);
    free(nhat);
    xpr_truth_free(&tr);
    xp_mdp_free(&x);
    mdpm_ctx_free(ctx);
    return rc;
}

int xpr_run_fig4(const xp_run_opts *o)
{
    uint32_t trials = o->trials ? o->trials : o->quick ? 3 : 20;
    int reward = o->reward >= 0 ? o->reward : XP_REWARD_GOAL;
    static const double xs[] = {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        return MDPM_ERR_NOMEM;
    mdpm_model *mdl = NULL;
    mdpm_metric *mt = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    mdpm_rt_metric rt;
    int rc = mdpm_gen_clusters(ctx, 0.3, &mdl);
    mdpm_compile_opts co;
    xpr_compile_opts(o, &co, 0);
    if (!rc)
        rc = mdpm_compile(ctx, mdl, &co, &mt);
    if (!rc)
        rc = mdpm_metric_encode(ctx, mt, mdl, MDPM_PREC_F32, &buf, &len);
    if (!rc)
        rc = mdpm_rt_open(&rt, buf, len);
    for (int noisy = 0; noisy < 2 && !rc; noisy++) {
        const char *name = noisy ? "fig4_noisy" : "fig4_optimal";
        f4_cfg c = {o, mdl, &rt, reward, noisy ? 3.0 : 0.0, xs, sizeof xs / sizeof xs[0]};
        xpr_table t;
        if ((rc = xpr_table_new(&t, trials, c.npts, f4_series, F4_NSER)))
            break;
        memcpy(t.x, xs, sizeof xs);
        char title[160];
        snprintf(title, sizeof title, "Active learning on the clusters world, %s demonstrations%s",
                 noisy ? "noisy" : "optimal", noisy ? " ({/Symbol h} = 3)" : "");
        if (!(rc = xpr_run_trials(o, name, f4_trial, &c, &t)))
            if (!(rc = xpr_write_csv(o, name, "fraction", &t)) &&
                !(rc = xpr_write_trials_csv(o, name, &t, NULL, NULL, NULL)) &&
                !(rc = xpr_write_plot(o, name, title, "demonstration size (fraction of states)", 0, &t, 0, "")))
                rc = xpr_write_plot(o, name, title, "demonstration size (fraction of states)", 0, &t, 1, "_unseen");
        xpr_table_free(&t);
    }
    if (buf)
        mdpm_buffer_free(ctx, buf, len);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mdl);
    mdpm_ctx_free(ctx);
    return rc;
}
