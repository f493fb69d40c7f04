/* SPDX-License-Identifier: MIT */
/*
 * xptable1.c -- table1 (Table 1 of Melo & Lopes: zero-one, transition and
 * MDP-metric classifiers on random MDPs) and model (the same comparison on
 * the user's MDP).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xprun_int.h"

/* ---------------------------------------------------------------- table1 */

enum { T1_ZO, T1_ZO_LOO, T1_TR, T1_TR_LOO, T1_MDP, T1_MDP_LOO, T1_STEPS, T1_STEPS_LOO, T1_RPOL, T1_RREW, T1_NSER };

static const xpr_series t1_series[T1_NSER] = {
    {"zero-one", "zero-one (oracle {/Symbol s})", 0},
    {"zero-one-loo", "zero-one (LOO {/Symbol s})", 2},
    {"transition", "transition (oracle {/Symbol s})", 0},
    {"transition-loo", "transition (LOO {/Symbol s})", 2},
    {"mdp", "MDP metric (oracle {/Symbol s})", 0},
    {"mdp-loo", "MDP metric (LOO {/Symbol s})", 2},
    {"mdp-steps", "MDP metric, steps ground (oracle)", 0},
    {"mdp-steps-loo", "MDP metric, steps ground (LOO)", 2},
    {"random-policy", "random policy", 1},
    {"random-reward", "optimal policy of a random reward", 1},
};

typedef struct t1_cfg {
    const xp_run_opts *o;
    uint32_t slo, shi, alo, ahi;
    int reward;
    int steps_ground;
    unsigned threads;
    uint64_t *model_seed;
    uint32_t *ns, *ms;
    /* experiment "model": a fixed user model and its metric */
    const mdpm_model *user;
    const xp_dist *user_mdp;
    const double *user_rp;
    double label_gamma; /* the labels' discount (XP_SOLVE_GAMMA; model: its own) */
} t1_cfg;

static int table1_trial(void *vcfg, uint32_t k, xpr_table *t)
{
    t1_cfg *c = vcfg;
    const xp_run_opts *o = c->o;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        return MDPM_ERR_NOMEM;
    mdpm_model *mdl = NULL;
    int rc;
    uint64_t ms = xp_trial_seed(o->seed, TAG_MODEL, k) & 0xFFFFFFFFu;
    if (c->user) {
        mdl = (mdpm_model *)c->user;
        rc = MDPM_OK;
    } else {
        rc = xpr_random_model(ctx, ms, c->slo, c->shi, c->alo, c->ahi, &mdl);
    }
    if (rc) {
        mdpm_ctx_free(ctx);
        return rc;
    }
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    c->model_seed[k] = c->user ? 0 : ms;
    c->ns[k] = n;
    c->ms[k] = m;
    xp_mdp x;
    xpr_truth tr;
    memset(&tr, 0, sizeof tr);
    xp_dist dz = {0}, dt = {0}, dm = {0}, dsg = {0};
    xp_sample *smp = malloc(n * sizeof *smp);
    uint8_t *seen = malloc(n);
    double *g = NULL;
    rc = xp_mdp_init(&x, n, m, mdl->P);
    if (rc || !smp || !seen)
        goto out;
    uint64_t rr = xp_trial_seed(o->seed, TAG_REWARD, k), rd = xp_trial_seed(o->seed, TAG_DEMO, k);
    uint64_t rb = xp_trial_seed(o->seed, TAG_BASE, k);
    if ((rc = xpr_truth_make(&x, c->reward, c->user_rp, c->label_gamma, &rr, &tr)))
        goto out;
    uint32_t cnt = xpr_frac_count(o->fraction, n);
    xpr_demo_make(&x, &tr, cnt, o->eta, &rd, smp, seen);
    double *v0 = xpr_cell(t, k, 0, 0);
    if ((rc = xp_dist_alloc(&dz, n, m)) || (rc = xp_dist_alloc(&dt, n, m)))
        goto out;
    xp_dist_zero_one(&dz);
    if ((rc = xp_dist_transition(&dt, &x)))
        goto out;
    xpr_eval_metric(&dz, smp, cnt, &tr, seen, v0 + 2 * T1_ZO, v0 + 2 * T1_ZO_LOO);
    xpr_eval_metric(&dt, smp, cnt, &tr, seen, v0 + 2 * T1_TR, v0 + 2 * T1_TR_LOO);
    mdpm_compile_opts co;
    xpr_compile_opts(o, &co, c->threads);
    if (c->user_mdp) {
        xpr_eval_metric(c->user_mdp, smp, cnt, &tr, seen, v0 + 2 * T1_MDP, v0 + 2 * T1_MDP_LOO);
    } else {
        if ((rc = xpr_mdp_dist(ctx, mdl, &co, &dm)))
            goto out;
        xpr_eval_metric(&dm, smp, cnt, &tr, seen, v0 + 2 * T1_MDP, v0 + 2 * T1_MDP_LOO);
    }
    if (c->steps_ground) {
        g = malloc((size_t)n * n * sizeof *g);
        if (!g) {
            rc = MDPM_ERR_NOMEM;
            goto out;
        }
        xp_ground_steps(&x, g);
        co.ground = MDPM_GROUND_FILE;
        co.ground_matrix = g;
        if ((rc = xpr_mdp_dist(ctx, mdl, &co, &dsg)))
            goto out;
        xpr_eval_metric(&dsg, smp, cnt, &tr, seen, v0 + 2 * T1_STEPS, v0 + 2 * T1_STEPS_LOO);
    }
    xp_baseline_random_policy(n, m, tr.opt, seen, &v0[2 * T1_RPOL], &v0[2 * T1_RPOL + 1]);
    if (!c->user_rp)
        rc = xpr_random_reward_baseline(&x, c->reward, &rb, tr.opt, seen, &v0[2 * T1_RREW], &v0[2 * T1_RREW + 1]);
out:
    xp_dist_free(&dz);
    xp_dist_free(&dt);
    xp_dist_free(&dm);
    xp_dist_free(&dsg);
    free(g);
    free(smp);
    free(seen);
    xpr_truth_free(&tr);
    xp_mdp_free(&x);
    if (!c->user)
        mdpm_model_free(ctx, mdl);
    mdpm_ctx_free(ctx);
    return rc;
}

static int table1_run(const xp_run_opts *o, const char *name, t1_cfg *c, uint32_t trials)
{
    xpr_table t;
    int rc = xpr_table_new(&t, trials, 1, t1_series, T1_NSER);
    c->model_seed = calloc(trials, sizeof *c->model_seed);
    c->ns = calloc(trials, sizeof *c->ns);
    c->ms = calloc(trials, sizeof *c->ms);
    if (rc || !c->model_seed || !c->ns || !c->ms) {
        rc = MDPM_ERR_NOMEM;
        goto out;
    }
    unsigned jobs = xpr_job_count(o);
    c->threads = jobs > 1 ? 1 : 0;
    t.x[0] = o->fraction;
    if ((rc = xpr_run_trials(o, name, table1_trial, c, &t)))
        goto out;
    xpr_print_tsv(o, &t, 0);
    if ((rc = xpr_write_csv(o, name, "fraction", &t)))
        goto out;
    if ((rc = xpr_write_trials_csv(o, name, &t, c->user ? NULL : c->model_seed, c->ns, c->ms)))
        goto out;
    /* bar chart: all states and undemonstrated states, with error bars */
    {
        xpr_out w;
        if ((rc = xpr_out_open(&w, o, name, "_bars.dat")))
            goto out;
        FILE *f = w.f;
        fprintf(f, "# method all_mean all_std unseen_mean unseen_std paper_mean paper_std\n");
        int is_t1 = !strcmp(name, "table1");
        for (uint32_t s = 0; s < t.nseries; s++) {
            double mu, sd, mu2, sd2;
            uint32_t cnt, cnt2;
            xpr_stats(&t, 0, s, 0, &mu, &sd, &cnt);
            xpr_stats(&t, 0, s, 1, &mu2, &sd2, &cnt2);
            if (!cnt)
                continue;
            /* Table 1 of the paper, for the rows it has */
            double pm = NAN, ps = NAN;
            if (is_t1 && s == T1_ZO)
                pm = 57.95, ps = 4.33;
            else if (is_t1 && s == T1_TR)
                pm = 60.67, ps = 5.10;
            else if (is_t1 && s == T1_MDP)
                pm = 73.92, ps = 6.98;
            fprintf(f, "\"%s\" %.4f %.4f %.4f %.4f ", t.ser[s].name, 100 * mu, 100 * sd, 100 * mu2, 100 * sd2);
            if (isnan(pm))
                fprintf(f, "NaN NaN\n");
            else
                fprintf(f, "%.2f %.2f\n", pm, ps);
        }
        if ((rc = xpr_out_close(&w)) || (rc = xpr_out_open(&w, o, name, ".gp")))
            goto out;
        f = w.f;
        fprintf(f, "# generated by mdpm experiment %s; run from this directory: gnuplot %s.gp\n", name, name);
        fprintf(f, "set terminal pngcairo size 1100,600 enhanced font 'Sans,11'\nset output '%s.png'\n", name);
        fprintf(f, "set title '%s: %u trials, %.0f%% of the states demonstrated'\n", name, trials, 100 * o->fraction);
        fprintf(f, "set datafile missing 'NaN'\n");
        fprintf(f, "set style data histograms\nset style histogram errorbars gap 2 lw 1\n");
        fprintf(f, "set style fill solid 0.7 border -1\nset boxwidth 0.9\nset yrange [0:100]\nset grid ytics\n");
        fprintf(f, "set ylabel 'correct classification (%%)'\nset xtics rotate by -30 nomirror\nset key top right\n");
        fprintf(f, "plot '%s_bars.dat' using 2:3:xtic(1) title 'all states' lc rgb '#6a3d9a', '' using 4:5 title 'undemonstrated states' lc rgb '#1b9e77'%s\n",
                name, is_t1 ? ", '' using 6:7 title 'paper, Table 1 (all states)' lc rgb '#bbbbbb'" : "");
        if (!(rc = xpr_out_close(&w)))
            xpr_gnuplot(o, name);
    }
out:
    xpr_table_free(&t);
    free(c->model_seed);
    free(c->ns);
    free(c->ms);
    return rc;
}

/* ------------------------------------------------------- model --demo */

/*
 * `model --demo DEMO`: the user's own demonstration instead of trials.  The
 * metric goes through the f32 metric file and the runtime, so that the
 * numbers are those of `mdpm compile --precision f32` + `mdpm classify` +
 * `mdpm score --demo` with the same --gamma and --sigma: without --sigma,
 * the default learner that compile attaches and classify uses; the labels
 * at the model's discount (tests/cli_test.sh checks it).
 */
static int model_demo(const xp_run_opts *o, mdpm_ctx *ctx, const mdpm_model *mdl, const mdpm_metric *mt,
                      const double *given_rp, double label_gamma)
{
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    uint8_t *buf = NULL;
    size_t len = 0;
    mdpm_rt_metric rt;
    mdpm_rt_demo d = {0};
    xp_mdp x;
    memset(&x, 0, sizeof x);
    xpr_truth tr;
    memset(&tr, 0, sizeof tr);
    uint8_t *seen = calloc(n ? n : 1, 1);
    mdpm_real *nhat = malloc(4 * (size_t)m * sizeof *nhat), *pi = nhat ? nhat + m : NULL; /* + 2m scratch */
    mdpm_learner_why why;
    memset(&why, 0, sizeof why);
    /* as mdpm classify: the file's default learner (the one mdpm compile
     * attaches) unless --sigma asks for the paper's rule */
    int from_file = !o->sigma_given;
    int rc = seen && nhat ? MDPM_OK : MDPM_ERR_NOMEM;
    if (!rc)
        rc = mdpm_metric_encode(ctx, mt, mdl, MDPM_PREC_F32, &buf, &len);
    if (!rc && from_file)
        rc = mdpm_learner_add(ctx, mdl, mt, &buf, &len, NULL);
    if (!rc)
        rc = mdpm_rt_open(&rt, buf, len);
    if (!rc)
        rc = mdpm_demo_alloc(ctx, &rt, &d);
    if (rc) {
        fprintf(stderr, "mdpm experiment model: %s\n", mdpm_strerror(rc));
        goto out;
    }
    if ((rc = mdpm_demo_load(ctx, o->demo_path, &rt, &d))) {
        mdpm_diag_print(ctx, stderr); /* file:line:col: message */
        goto out;
    }
    double sigma = o->sigma;
    const char *learner = "paper";
    if (from_file) {
        if ((rc = mdpm_learner_pick(ctx, &rt, &d, &why))) {
            fprintf(stderr, "mdpm experiment model: %s\n", mdpm_strerror(rc));
            goto out;
        }
        sigma = (double)why.l.sigma;
        learner = why.goals ? "goals" : why.l.member == MDPM_MEMBER_HOPS ? "hops" : "pairs";
    } else if (isnan(sigma)) {
        mdpm_sigma_choice sc;
        if ((rc = mdpm_sigma_choose(ctx, &rt, &d, XP_ALPHA, &sc))) {
            fprintf(stderr, "mdpm experiment model: %s\n", mdpm_last_diag(ctx)->message);
            goto out;
        }
        sigma = sc.sigma;
    }
    uint64_t rr = xp_trial_seed(o->seed, TAG_REWARD, 0);
    if ((rc = xp_mdp_init(&x, n, m, mdl->P)) || (rc = xpr_truth_make(&x, o->reward, given_rp, label_gamma, &rr, &tr))) {
        fprintf(stderr, "mdpm experiment model: value iteration: %s\n", mdpm_strerror(rc));
        goto out;
    }
    uint32_t shown = 0, ok = 0, ok_u = 0, un = 0;
    for (uint32_t k = 0; k < d.len; k++)
        seen[d.samples[k].pair / m] = 1;
    for (uint32_t s = 0; s < n; s++) {
        shown += seen[s];
        int b = from_file ? mdpm_learner_classify(&rt, &d, &why, s, nhat, pi)
                          : mdpm_rt_classify(&rt, &d, (mdpm_real)sigma, (mdpm_real)XP_ALPHA, s, nhat, pi);
        if (b < 0) {
            rc = b;
            fprintf(stderr, "mdpm experiment model: %s\n", mdpm_strerror(rc));
            goto out;
        }
        /* as `mdpm score`: every answer is right where every action is
         * optimal; elsewhere a tie ('?', the decision as `mdpm classify`
         * prints it) is no decision */
        uint32_t k = 0;
        for (uint32_t a = 0; a < m; a++)
            k += tr.opt[(size_t)s * m + a];
        b = from_file ? mdpm_learner_decision(&rt, &d, &why, s, pi, pi + m) : mdpm_decision(&rt, s, pi);
        int c = k == m || (b >= 0 && tr.opt[(size_t)s * m + (uint32_t)b]);
        ok += c;
        if (!seen[s])
            un++, ok_u += c;
    }
    double all = n ? 100.0 * ok / n : NAN, unseen = un ? 100.0 * ok_u / un : NAN;
    /* sigma as the shortest text that reads back as the same double, so
     * that `mdpm classify --sigma` with it gives the same policy */
    char sg[32];
    for (int prec = 6; prec <= 17; prec++) {
        snprintf(sg, sizeof sg, "%.*g", prec, sigma);
        if (strtod(sg, NULL) == sigma)
            break;
    }
    xpr_out w;
    if ((rc = xpr_out_open(&w, o, "model", "_demo.csv")))
        goto out;
    fprintf(w.f, "sigma,demonstrated,states,all,unseen,learner\n%s,%u,%u,%.4f,", sg, shown, n, all);
    if (!isnan(unseen))
        fprintf(w.f, "%.4f", unseen);
    fprintf(w.f, ",%s\n", learner);
    if ((rc = xpr_out_close(&w)))
        goto out;
    FILE *f = o->tsv ? o->tsv : stdout;
    fprintf(f, "all\t%.4f\tundemonstrated\t%.4f\tsigma\t%s\tdemonstrated\t%u\tstates\t%u\tlearner\t%s\n", all,
            unseen, sg, shown, n, learner);
out:
    mdpm_learner_why_free(ctx, &why);
    xpr_truth_free(&tr);
    xp_mdp_free(&x);
    mdpm_demo_release(ctx, &d);
    if (buf)
        mdpm_buffer_free(ctx, buf, len);
    free(seen);
    free(nhat);
    return rc;
}

int xpr_run_table1(const xp_run_opts *o, const char *name)
{
    int quick = o->quick;
    t1_cfg c;
    memset(&c, 0, sizeof c);
    c.o = o;
    c.slo = 20, c.shi = 60, c.alo = 4, c.ahi = 10;
    if (quick)
        c.shi = 30, c.ahi = 6;
    c.reward = o->reward >= 0 ? o->reward : XP_REWARD_GOAL;
    c.label_gamma = XP_SOLVE_GAMMA;
    c.steps_ground = 0; /* == hops on these dense random MDPs; see `defaults` */
    uint32_t trials = o->trials ? o->trials : quick ? 8 : 50;
    if (!strcmp(name, "table1"))
        return table1_run(o, "table1", &c, trials);
    /* model: the same comparison on the user's MDP */
    if (!o->model_path) {
        fprintf(stderr, "mdpm experiment model: needs --model FILE\n");
        return MDPM_ERR_INVAL;
    }
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *mdl = NULL;
    mdpm_parse_opts po;
    mdpm_parse_opts_default(&po);
    po.ignore_observations = o->ignore_observations;
    int rc = mdpm_model_load(ctx, o->model_path, &po, &mdl);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        mdpm_ctx_free(ctx);
        return rc;
    }
    int has_reward = 0;
    for (size_t p = 0; p < (size_t)mdl->n_states * mdl->n_actions; p++)
        has_reward |= mdl->r[p] != 0;
    if (o->demo_path && !has_reward && o->reward < 0) {
        /* trials may draw a goal; one user's demonstration against a goal
         * nobody chose would score nothing meaningful */
        fprintf(stderr, "mdpm experiment model: %s has no rewards (every R is 0): --demo scores against "
                        "its optimal policy; add R: lines or give --reward KIND\n", o->model_path);
        mdpm_model_free(ctx, mdl);
        mdpm_ctx_free(ctx);
        return MDPM_ERR_PARSE;
    }
    xp_dist dm = {0};
    mdpm_compile_opts co;
    xpr_compile_opts(o, &co, 0);
    /* One rule for gamma, as mdpm compile and mdpm score: the metric's is
     * --gamma, else the model's discount; the labels' is the model's
     * discount, else XP_SOLVE_GAMMA (value iteration needs < 1). */
    if (mdl->has_discount) {
        if (isnan(o->gamma))
            co.gamma = mdl->discount;
        if (!(mdl->discount < 1)) {
            fprintf(stderr, "mdpm experiment model: %s has discount %g; its optimal labels need value "
                            "iteration, which needs < 1\n", o->model_path, mdl->discount);
            mdpm_model_free(ctx, mdl);
            mdpm_ctx_free(ctx);
            return MDPM_ERR_PARSE;
        }
        c.label_gamma = mdl->discount;
    }
    double t0 = mdpm__now();
    const double *given_rp = has_reward && o->reward < 0 ? mdl->r : NULL;
    if (o->demo_path) {
        mdpm_metric *mt = NULL;
        if ((rc = mdpm_compile(ctx, mdl, &co, &mt)))
            fprintf(stderr, "mdpm experiment: compile failed: %s (%s)\n", mdpm_strerror(rc),
                    mdpm_last_diag(ctx)->message);
        else
            rc = model_demo(o, ctx, mdl, mt, given_rp, c.label_gamma);
        mdpm_metric_free(ctx, mt);
    } else if (!(rc = xpr_mdp_dist(ctx, mdl, &co, &dm))) {
        if (o->progress)
            fprintf(stderr, "mdpm experiment model: metric compiled in %.1f s; reward: %s\n", mdpm__now() - t0,
                    given_rp ? "the model's own" : xp_reward_name(c.reward));
        c.user = mdl;
        c.user_mdp = &dm;
        c.user_rp = given_rp;
        c.steps_ground = 0;
        rc = table1_run(o, "model", &c, o->trials ? o->trials : 20);
    }
    xp_dist_free(&dm);
    mdpm_model_free(ctx, mdl);
    mdpm_ctx_free(ctx);
    return rc;
}
