/* SPDX-License-Identifier: MIT */
/*
 * xpdefaults.c -- defaults: the compiler's gamma, ground weight and ground
 * on table1's random MDPs (how the defaults were chosen).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xprun_int.h"

/* -------------------------------------------------------------- defaults */

/* The compiler's gamma / ground weight / ground on table1's random MDPs. */
typedef struct cfgpt {
    double gamma, cg;
    int ground; /* 0 hops, 1 zero-one, 2 steps */
} cfgpt;

static const cfgpt def_points[] = {
    {0.5, 0.5, 0},  {0.7, 0.3, 0},  {0.8, 0.2, 0},  {0.9, 0.1, 0},   {0.95, 0.05, 0},
    {0.9, 0.05, 0}, {0.9, 0.02, 0}, {0.9, 0.1, 1},  {0.9, 0.1, 2},
};
#define DEF_NPTS (sizeof def_points / sizeof def_points[0])

enum { DF_MDP, DF_MDP_LOO, DF_NSER };
static const xpr_series df_series[DF_NSER] = {
    {"mdp", "MDP metric (oracle {/Symbol s})", 0},
    {"mdp-loo", "MDP metric (LOO {/Symbol s})", 0},
};

typedef struct df_cfg {
    const xp_run_opts *o;
    uint32_t slo, shi, alo, ahi;
    int reward;
    unsigned threads;
} df_cfg;

static int df_trial(void *vcfg, uint32_t k, xpr_table *t)
{
    df_cfg *c = vcfg;
    const xp_run_opts *o = c->o;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        return MDPM_ERR_NOMEM;
    mdpm_model *mdl = NULL;
    uint64_t ms = xp_trial_seed(o->seed, TAG_MODEL, k) & 0xFFFFFFFFu;
    int rc = xpr_random_model(ctx, ms, c->slo, c->shi, c->alo, c->ahi, &mdl);
    if (rc) {
        mdpm_ctx_free(ctx);
        return rc;
    }
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    xp_mdp x;
    xpr_truth tr;
    memset(&tr, 0, sizeof tr);
    xp_sample *smp = malloc(n * sizeof *smp);
    uint8_t *seen = malloc(n);
    double *g = malloc((size_t)n * n * sizeof *g);
    rc = xp_mdp_init(&x, n, m, mdl->P);
    if (rc || !smp || !seen || !g)
        goto out;
    uint64_t rr = xp_trial_seed(o->seed, TAG_REWARD, k), rd = xp_trial_seed(o->seed, TAG_DEMO, k);
    if ((rc = xpr_truth_make(&x, c->reward, NULL, XP_SOLVE_GAMMA, &rr, &tr)))
        goto out;
    uint32_t cnt = xpr_frac_count(0.5, n);
    xpr_demo_make(&x, &tr, cnt, 0, &rd, smp, seen);
    xp_ground_steps(&x, g);
    for (uint32_t p = 0; p < DEF_NPTS; p++) {
        mdpm_compile_opts co;
        mdpm_compile_opts_default(&co);
        co.threads = c->threads;
        co.gamma = def_points[p].gamma;
        co.ground_weight = def_points[p].cg;
        co.ground = def_points[p].ground == 1 ? MDPM_GROUND_ZERO_ONE
                    : def_points[p].ground == 2 ? MDPM_GROUND_FILE : MDPM_GROUND_HOPS;
        co.ground_matrix = def_points[p].ground == 2 ? g : NULL;
        xp_dist dm = {0};
        if ((rc = xpr_mdp_dist(ctx, mdl, &co, &dm)))
            goto out;
        double *v = xpr_cell(t, k, p, 0);
        xpr_eval_metric(&dm, smp, cnt, &tr, seen, v + 2 * DF_MDP, v + 2 * DF_MDP_LOO);
        xp_dist_free(&dm);
    }
out:
    free(smp);
    free(seen);
    free(g);
    xpr_truth_free(&tr);
    xp_mdp_free(&x);
    mdpm_model_free(ctx, mdl);
    mdpm_ctx_free(ctx);
    return rc;
}

int xpr_run_defaults(const xp_run_opts *o)
{
    uint32_t trials = o->trials ? o->trials : o->quick ? 4 : 20;
    int reward = o->reward >= 0 ? o->reward : XP_REWARD_GOAL;
    df_cfg c = {o, 20, 40, 4, 8, reward, xpr_job_count(o) > 1 ? 1 : 0};
    if (o->quick) {
        c.shi = 30;
        c.ahi = 6;
    }
    xpr_table t;
    int rc = xpr_table_new(&t, trials, DEF_NPTS, df_series, DF_NSER);
    if (rc)
        return rc;
    for (uint32_t p = 0; p < DEF_NPTS; p++)
        t.x[p] = p;
    if (!(rc = xpr_run_trials(o, "defaults", df_trial, &c, &t))) {
        FILE *f = o->tsv ? o->tsv : stdout;
        fprintf(f, "config\tgamma\tground_weight\tground\tmdp_all_mean\tmdp_all_std\tmdp_unseen_mean\tmdp_unseen_std\tloo_all_mean\tloo_all_std\tloo_unseen_mean\tloo_unseen_std\ttrials\n");
        for (uint32_t p = 0; p < DEF_NPTS; p++) {
            double mu[4], sd[4];
            uint32_t cnt[4];
            for (int k = 0; k < 4; k++)
                xpr_stats(&t, p, k / 2, k % 2, &mu[k], &sd[k], &cnt[k]);
            fprintf(f, "%u\t%g\t%g\t%s\t%.2f\t%.2f\t%.2f\t%.2f\t%.2f\t%.2f\t%.2f\t%.2f\t%u\n", p,
                    def_points[p].gamma, def_points[p].cg,
                    def_points[p].ground == 0 ? "hops" : def_points[p].ground == 1 ? "zero-one" : "steps",
                    100 * mu[0], 100 * sd[0], 100 * mu[1], 100 * sd[1], 100 * mu[2], 100 * sd[2],
                    100 * mu[3], 100 * sd[3], cnt[0]);
        }
        fflush(f);
        rc = xpr_write_csv(o, "defaults", "config", &t);
    }
    xpr_table_free(&t);
    return rc;
}
