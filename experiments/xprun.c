/* SPDX-License-Identifier: MIT */
/*
 * xprun.c -- the experiments of Melo & Lopes Section 5 on top of xp.h: the
 * trial runner, what every trial draws (ground truth, demonstration), the
 * metric helpers (xprun_int.h lists the files; the dispatch to the
 * families is xpmain.c).  Trials run in parallel; each trial's
 * numbers depend only on (seed, trial index), never on the number of
 * threads.  docs/experiments.md describes every choice.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "xprun_int.h"

uint64_t xp_trial_seed(uint64_t base, uint32_t tag, uint32_t trial)
{
    uint64_t s = base * 0x9E3779B97F4A7C15ull ^ ((uint64_t)tag << 32 | trial);
    mdpm_rng_next(&s);
    return mdpm_rng_next(&s);
}

void xp_run_opts_default(xp_run_opts *o)
{
    memset(o, 0, sizeof *o);
    o->seed = 1;
    o->reward = -1;
    o->progress = 1;
    o->fraction = 0.5;
    o->eta = 0;
    o->gamma = NAN;
    o->ground_weight = NAN;
    o->ground = -1;
    o->sigma = NAN;
}

/* ------------------------------------------------------------- results */

double *xpr_cell(const xpr_table *t, uint32_t tr, uint32_t pt, uint32_t s)
{
    return t->v + (((size_t)tr * t->points + pt) * t->nseries + s) * 2;
}

void xpr_stats(const xpr_table *t, uint32_t pt, uint32_t s, int k, double *mean, double *sd, uint32_t *cnt)
{
    double sum = 0, ss = 0;
    uint32_t c = 0;
    for (uint32_t tr = 0; tr < t->trials; tr++) {
        double v = xpr_cell(t, tr, pt, s)[k];
        if (isnan(v))
            continue;
        sum += v;
        c++;
    }
    double mu = c ? sum / c : NAN;
    for (uint32_t tr = 0; tr < t->trials; tr++) {
        double v = xpr_cell(t, tr, pt, s)[k];
        if (!isnan(v))
            ss += (v - mu) * (v - mu);
    }
    *mean = mu;
    *sd = c > 1 ? sqrt(ss / (c - 1)) : (c ? 0 : NAN);
    *cnt = c;
}

/* --------------------------------------------------------- trial runner */

typedef struct runner {
    pthread_mutex_t mu;
    uint32_t next, done, trials;
    void *cfg;
    xpr_trial_fn fn;
    xpr_table *t;
    int rc;
    double t0;
    const char *name;
    int progress;
} runner;

static void *worker(void *arg)
{
    runner *r = arg;
    for (;;) {
        pthread_mutex_lock(&r->mu);
        if (r->next >= r->trials || r->rc) {
            pthread_mutex_unlock(&r->mu);
            return NULL;
        }
        uint32_t k = r->next++;
        pthread_mutex_unlock(&r->mu);
        int rc = r->fn(r->cfg, k, r->t);
        pthread_mutex_lock(&r->mu);
        if (rc && !r->rc)
            r->rc = rc;
        r->done++;
        if (r->progress) {
            double el = mdpm__now() - r->t0;
            double rem = el / r->done * (r->trials - r->done);
            fprintf(stderr, "mdpm experiment %s: trial %u of %u done, %.1f s elapsed, ~%.0f s remaining\n",
                    r->name, r->done, r->trials, el, rem);
        }
        pthread_mutex_unlock(&r->mu);
    }
}

unsigned xpr_job_count(const xp_run_opts *o)
{
    if (o->jobs)
        return o->jobs;
    return mdpm__cpu_count(); /* the CPUs this process may use: affinity, cgroup quota */
}

int xpr_run_trials(const xp_run_opts *o, const char *name, xpr_trial_fn fn, void *cfg, xpr_table *t)
{
    runner r;
    memset(&r, 0, sizeof r);
    pthread_mutex_init(&r.mu, NULL);
    r.trials = t->trials;
    r.cfg = cfg;
    r.fn = fn;
    r.t = t;
    r.t0 = mdpm__now();
    r.name = name;
    r.progress = o->progress;
    unsigned jobs = xpr_job_count(o);
    if (jobs > t->trials)
        jobs = t->trials ? t->trials : 1;
    pthread_t *th = malloc(jobs * sizeof *th);
    unsigned started = 0;
    if (th)
        for (; started < jobs; started++)
            if (pthread_create(&th[started], NULL, worker, &r))
                break;
    if (!started)
        worker(&r);
    for (unsigned i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    free(th);
    pthread_mutex_destroy(&r.mu);
    if (o->progress)
        fprintf(stderr, "mdpm experiment %s: %u trials in %.1f s\n", name, t->trials, mdpm__now() - r.t0);
    return r.rc;
}

int xpr_table_new(xpr_table *t, uint32_t trials, uint32_t points, const xpr_series *ser, uint32_t nser)
{
    t->trials = trials;
    t->points = points;
    t->ser = ser;
    t->nseries = nser;
    t->x = calloc(points, sizeof *t->x);
    size_t cells = (size_t)trials * points * nser * 2;
    t->v = malloc(cells * sizeof *t->v);
    if (!t->x || !t->v)
        return MDPM_ERR_NOMEM;
    for (size_t i = 0; i < cells; i++)
        t->v[i] = NAN;
    return MDPM_OK;
}

void xpr_table_free(xpr_table *t)
{
    free(t->x);
    free(t->v);
}

/* ------------------------------------------------------------- helpers */

int xpr_truth_make(const xp_mdp *x, int kind, const double *given_rp, double gamma, uint64_t *rng,
                   xpr_truth *tr)
{
    uint32_t n = x->n, m = x->m;
    size_t N = (size_t)n * m;
    tr->r = calloc(n, sizeof *tr->r);
    tr->V = calloc(n, sizeof *tr->V);
    tr->Q = malloc(N * sizeof *tr->Q);
    tr->opt = malloc(N);
    double *rp = malloc(N * sizeof *rp);
    if (!tr->r || !tr->V || !tr->Q || !tr->opt || !rp) {
        free(rp);
        return MDPM_ERR_NOMEM;
    }
    if (given_rp) {
        memcpy(rp, given_rp, N * sizeof *rp);
    } else {
        xp_reward_draw(kind, n, rng, tr->r);
        xp_reward_pairs(n, m, tr->r, rp);
    }
    int rc = xp_solve(x, rp, gamma, XP_SOLVE_TOL, 1000000, tr->V, tr->Q, NULL);
    free(rp);
    if (rc)
        return rc;
    xp_optimal_set(n, m, tr->Q, XP_TIE_TOL, tr->opt);
    return MDPM_OK;
}

void xpr_truth_free(xpr_truth *tr)
{
    free(tr->r);
    free(tr->V);
    free(tr->Q);
    free(tr->opt);
}

/* Accuracy of the optimal policy of an independently drawn reward of the same family. */
int xpr_random_reward_baseline(const xp_mdp *x, int kind, uint64_t *rng, const uint8_t *opt,
                                  const uint8_t *seen, double *all, double *unseen)
{
    xpr_truth b;
    memset(&b, 0, sizeof b);
    int rc = xpr_truth_make(x, kind, NULL, XP_SOLVE_GAMMA, rng, &b);
    uint32_t *pred = malloc(x->n * sizeof *pred);
    if (!rc && pred) {
        for (uint32_t s = 0; s < x->n; s++)
            pred[s] = xp_greedy(x->m, b.Q + (size_t)s * x->m);
        xp_accuracy(x->n, x->m, pred, opt, seen, all, unseen);
    } else if (!rc)
        rc = MDPM_ERR_NOMEM;
    free(pred);
    xpr_truth_free(&b);
    return rc;
}

/* Demonstration of `count` states: samples (one per state) and the seen mask. */
void xpr_demo_make(const xp_mdp *x, const xpr_truth *tr, uint32_t count, double eta, uint64_t *rng,
                      xp_sample *s, uint8_t *seen)
{
    uint32_t *st = malloc(count * sizeof *st), *ac = malloc(count * sizeof *ac);
    memset(seen, 0, x->n);
    if (!st || !ac) {
        free(st);
        free(ac);
        return;
    }
    xp_demo_sample(x->n, x->m, count, tr->Q, tr->opt, eta, rng, st, ac);
    for (uint32_t i = 0; i < count; i++) {
        s[i].pair = st[i] * x->m + ac[i];
        s[i].count = 1;
        seen[st[i]] = 1;
    }
    free(st);
    free(ac);
}

/* Oracle-sigma and leave-one-out-sigma accuracies of one metric into series s0 and s0+1. */
void xpr_eval_metric(const xp_dist *d, const xp_sample *s, uint32_t len, const xpr_truth *tr,
                        const uint8_t *seen, double *out0, double *out1)
{
    double a, u;
    xp_sigma_oracle(d, s, len, XP_ALPHA, tr->opt, seen, &a, &u);
    out0[0] = a;
    out0[1] = u;
    double sig = xp_sigma_loo(d, s, len, XP_ALPHA);
    uint32_t *pred = malloc(d->n * sizeof *pred);
    if (!pred)
        return;
    xp_classify_all(d, s, len, sig, XP_ALPHA, pred, NULL);
    xp_accuracy(d->n, d->m, pred, tr->opt, seen, &out1[0], &out1[1]);
    free(pred);
}

int xpr_random_model(mdpm_ctx *ctx, uint64_t ms, uint32_t slo, uint32_t shi, uint32_t alo,
                     uint32_t ahi, mdpm_model **mdl)
{
    /* sizes exactly as `mdpm gen random --seed ms --states lo:hi --actions lo:hi` */
    uint64_t s = ms ^ 0xA5A5A5A5DEADBEEFull;
    uint32_t n = slo + mdpm_rng_below(&s, shi - slo + 1);
    uint32_t na = alo + mdpm_rng_below(&s, ahi - alo + 1);
    return mdpm_gen_random(ctx, n, na, 0.2, 0.4, ms, mdl);
}

uint32_t xpr_frac_count(double f, uint32_t n)
{
    long k = lround(f * n);
    if (k < 1)
        k = 1;
    if (k > (long)n)
        k = n;
    return (uint32_t)k;
}

void xpr_compile_opts(const xp_run_opts *o, mdpm_compile_opts *co, unsigned threads)
{
    mdpm_compile_opts_default(co);
    if (!isnan(o->gamma))
        co->gamma = o->gamma;
    if (!isnan(o->ground_weight))
        co->ground_weight = o->ground_weight;
    if (o->ground >= 0)
        co->ground = o->ground;
    co->threads = threads;
}

/* compile the MDP metric of `mdl` into a dense distance */
int xpr_mdp_dist(mdpm_ctx *ctx, const mdpm_model *mdl, const mdpm_compile_opts *co, xp_dist *d)
{
    mdpm_metric *mt = NULL;
    int rc = mdpm_compile(ctx, mdl, co, &mt);
    if (rc) {
        fprintf(stderr, "mdpm experiment: compile failed: %s (%s)\n", mdpm_strerror(rc), mdpm_last_diag(ctx)->message);
        return rc;
    }
    rc = xp_dist_alloc(d, mdl->n_states, mdl->n_actions);
    if (!rc)
        xp_dist_mdp(d, mt);
    mdpm_metric_free(ctx, mt);
    return rc;
}

int xpr_print_tsv(const xp_run_opts *o, const xpr_table *t, uint32_t point)
{
    FILE *f = o->tsv ? o->tsv : stdout;
    fprintf(f, "method\tall_mean\tall_std\tunseen_mean\tunseen_std\ttrials\n");
    for (uint32_t s = 0; s < t->nseries; s++) {
        double mu, sd, mu2, sd2;
        uint32_t c, c2;
        xpr_stats(t, point, s, 0, &mu, &sd, &c);
        xpr_stats(t, point, s, 1, &mu2, &sd2, &c2);
        if (!c)
            continue;
        fprintf(f, "%s\t%.2f\t%.2f\t%.2f\t%.2f\t%u\n", t->ser[s].name, 100 * mu, 100 * sd, 100 * mu2,
                100 * sd2, c);
    }
    fflush(f);
    return MDPM_OK;
}
