/* SPDX-License-Identifier: MIT */
/*
 * xpsweep.c -- fig2, fig3a, fig3b: one model (grid or clusters), its metric
 * compiled once, the reward and demonstration drawn per trial, a swept
 * parameter (demonstrated fraction or the demonstrator's confidence).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xprun_int.h"

/* -------------------------------------------------- fixed-model sweeps */

/* fig2 / fig3a / fig3b: one model (grid or clusters), its metric compiled
 * once, the reward and demonstration drawn per trial, a swept parameter. */
enum { FS_MDP, FS_MDP_LOO, FS_TR, FS_TR_LOO, FS_ZO, FS_ZO_LOO, FS_GIRL, FS_RPOL, FS_RREW, FS_NSER };

static const xpr_series fs_series[FS_NSER] = {
    {"mdp", "MDP metric (oracle {/Symbol s})", 0},
    {"mdp-loo", "MDP metric (LOO {/Symbol s})", 2},
    {"transition", "transition (oracle {/Symbol s})", 0},
    {"transition-loo", "transition (LOO {/Symbol s})", -1},
    {"zero-one", "zero-one (oracle {/Symbol s})", 0},
    {"zero-one-loo", "zero-one (LOO {/Symbol s})", -1},
    {"girl", "GIRL", 0},
    {"random-policy", "random policy", 1},
    {"random-reward", "optimal policy of a random reward", 1},
};

typedef struct fs_cfg {
    const xp_run_opts *o;
    const mdpm_model *mdl;
    const xp_dist *dm, *dt, *dz;
    int reward;
    int sweep_eta;        /* 0: x = fraction; 1: x = eta, fraction o->fraction */
    int girl;
    const double *xs;
    uint32_t npts;
} fs_cfg;

static int fs_trial(void *vcfg, uint32_t k, xpr_table *t)
{
    fs_cfg *c = vcfg;
    const xp_run_opts *o = c->o;
    uint32_t n = c->mdl->n_states, m = c->mdl->n_actions;
    xp_mdp x;
    xpr_truth tr;
    memset(&tr, 0, sizeof tr);
    xp_sample *smp = malloc(n * sizeof *smp);
    uint8_t *seen = malloc(n);
    uint32_t *pred = malloc(n * sizeof *pred);
    double *r = malloc(n * sizeof *r);
    int rc = xp_mdp_init(&x, n, m, c->mdl->P);
    if (rc || !smp || !seen || !pred || !r) {
        rc = MDPM_ERR_NOMEM;
        goto out;
    }
    uint64_t rr = xp_trial_seed(o->seed, TAG_REWARD, k);
    if ((rc = xpr_truth_make(&x, c->reward, NULL, XP_SOLVE_GAMMA, &rr, &tr)))
        goto out;
    for (uint32_t p = 0; p < c->npts; p++) {
        double f = c->sweep_eta ? o->fraction : c->xs[p];
        double eta = c->sweep_eta ? c->xs[p] : o->eta;
        /* one demonstration stream per (trial, point) */
        uint64_t rd = xp_trial_seed(o->seed, TAG_DEMO, k * 1000u + p);
        uint64_t rb = xp_trial_seed(o->seed, TAG_BASE, k);
        uint32_t cnt = xpr_frac_count(f, n);
        xpr_demo_make(&x, &tr, cnt, eta, &rd, smp, seen);
        double *v = xpr_cell(t, k, p, 0);
        xpr_eval_metric(c->dm, smp, cnt, &tr, seen, v + 2 * FS_MDP, v + 2 * FS_MDP_LOO);
        xpr_eval_metric(c->dt, smp, cnt, &tr, seen, v + 2 * FS_TR, v + 2 * FS_TR_LOO);
        xpr_eval_metric(c->dz, smp, cnt, &tr, seen, v + 2 * FS_ZO, v + 2 * FS_ZO_LOO);
        if (c->girl) {
            xp_girl_opts go;
            xp_girl_opts_default(&go);
            go.natural = 1;
            go.iters = o->quick ? 30 : 100;
            if ((rc = xp_girl_fit(&x, &go, smp, cnt, r, pred, NULL, NULL)))
                goto out;
            xp_accuracy(n, m, pred, tr.opt, seen, &v[2 * FS_GIRL], &v[2 * FS_GIRL + 1]);
        }
        xp_baseline_random_policy(n, m, tr.opt, seen, &v[2 * FS_RPOL], &v[2 * FS_RPOL + 1]);
        if ((rc = xpr_random_reward_baseline(&x, c->reward, &rb, tr.opt, seen, &v[2 * FS_RREW], &v[2 * FS_RREW + 1])))
            goto out;
    }
out:
    free(smp);
    free(seen);
    free(pred);
    free(r);
    xpr_truth_free(&tr);
    xp_mdp_free(&x);
    return rc;
}

static int sweep_run(const xp_run_opts *o, const char *name, const char *title, const char *xlabel,
                     int logx, mdpm_model *mdl, fs_cfg *c, uint32_t trials)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    xp_dist dm = {0}, dt = {0}, dz = {0};
    xp_mdp x;
    memset(&x, 0, sizeof x);
    xpr_table t;
    memset(&t, 0, sizeof t);
    int rc = ctx ? MDPM_OK : MDPM_ERR_NOMEM;
    if (rc)
        return rc;
    mdpm_compile_opts co;
    xpr_compile_opts(o, &co, 0);
    double t0 = mdpm__now();
    if ((rc = xpr_mdp_dist(ctx, mdl, &co, &dm)))
        goto out;
    if (o->progress)
        fprintf(stderr, "mdpm experiment %s: metric of %u states x %u actions compiled in %.1f s\n", name,
                mdl->n_states, mdl->n_actions, mdpm__now() - t0);
    if ((rc = xp_dist_alloc(&dt, mdl->n_states, mdl->n_actions)) ||
        (rc = xp_dist_alloc(&dz, mdl->n_states, mdl->n_actions)) ||
        (rc = xp_mdp_init(&x, mdl->n_states, mdl->n_actions, mdl->P)))
        goto out;
    xp_dist_zero_one(&dz);
    if ((rc = xp_dist_transition(&dt, &x)))
        goto out;
    c->mdl = mdl;
    c->dm = &dm;
    c->dt = &dt;
    c->dz = &dz;
    if ((rc = xpr_table_new(&t, trials, c->npts, fs_series, FS_NSER)))
        goto out;
    memcpy(t.x, c->xs, c->npts * sizeof *t.x);
    if ((rc = xpr_run_trials(o, name, fs_trial, c, &t)))
        goto out;
    if ((rc = xpr_write_csv(o, name, c->sweep_eta ? "eta" : "fraction", &t)) ||
        (rc = xpr_write_trials_csv(o, name, &t, NULL, NULL, NULL)) ||
        (rc = xpr_write_plot(o, name, title, xlabel, logx, &t, 0, "")) ||
        (rc = xpr_write_plot(o, name, title, xlabel, logx, &t, 1, "_unseen")))
        goto out;
out:
    xpr_table_free(&t);
    xp_dist_free(&dm);
    xp_dist_free(&dt);
    xp_dist_free(&dz);
    xp_mdp_free(&x);
    mdpm_ctx_free(ctx);
    return rc;
}

int xpr_run_sweep(const xp_run_opts *o, const char *name)
{
    static const double fr10[] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
    static const double etas[] = {0.1, 0.3, 1, 3, 10, 30, 100, 300, 1000, 1e4};
    int quick = o->quick;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *mdl = NULL;
    int rc;
    fs_cfg c;
    memset(&c, 0, sizeof c);
    c.o = o;
    c.reward = o->reward >= 0 ? o->reward : XP_REWARD_GOAL;
    uint32_t trials = o->trials ? o->trials : quick ? 4 : 30;
    if (!strcmp(name, "fig2")) {
        rc = mdpm_gen_grid(ctx, quick ? 4 : 6, quick ? 4 : 6, 0.1, &mdl);
        c.xs = fr10;
        c.npts = 10;
        char title[96];
        snprintf(title, sizeof title, "Grid world (%dx%d, slip 0.1, one goal state), optimal labels",
                 quick ? 4 : 6, quick ? 4 : 6);
        if (!rc)
            rc = sweep_run(o, "fig2", title, "demonstration size (fraction of states)", 0, mdl, &c,
                           trials);
    } else if (!strcmp(name, "fig3a")) {
        rc = mdpm_gen_clusters(ctx, 0.3, &mdl);
        c.xs = fr10;
        c.npts = 10;
        c.girl = 1;
        if (!rc)
            rc = sweep_run(o, "fig3a",
                           "Eight clusters (72 states, 5 actions, one goal state), optimal labels",
                           "demonstration size (fraction of states)", 0, mdl, &c, trials);
    } else {
        rc = mdpm_gen_clusters(ctx, 0.3, &mdl);
        c.xs = etas;
        c.npts = quick ? 6 : 10;
        c.sweep_eta = 1;
        c.girl = 1;
        if (quick)
            c.xs = etas + 2;
        if (!rc)
            rc = sweep_run(o, "fig3b", "Eight clusters, half the states demonstrated, Boltzmann labels",
                           "confidence {/Symbol h} of the demonstrator (Eq. 2)", 1, mdl, &c, trials);
    }
    mdpm_model_free(ctx, mdl);
    mdpm_ctx_free(ctx);
    return rc;
}
