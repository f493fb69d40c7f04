/* SPDX-License-Identifier: MIT */
/*
 * xprun_int.h -- the plumbing shared by the experiments (not installed).
 *
 *   xpmain.c     xp_experiment(): the dispatch to the families below
 *   xprun.c      the trial runner, a trial's ground truth and demonstration,
 *                the metric helpers
 *   xpout.c      result files: CSV, per-trial CSV, gnuplot scripts, plots
 *   xptable1.c   table1 and model (Table 1 of the paper, on random MDPs or
 *                on the user's model)
 *   xpsweep.c    fig2, fig3a, fig3b (one fixed model, a swept parameter)
 *   xpfig4.c     fig4 (active learning)
 *   xpdefaults.c defaults (the compiler's parameters on table1's MDPs)
 *
 * Every file of an experiment family exports one xpr_run_<family>() and
 * keeps everything else static.  Each trial's numbers depend only on
 * (seed, trial index), never on the number of threads.
 */
#ifndef MDPM_XPRUN_INT_H
#define MDPM_XPRUN_INT_H

#include <stdint.h>
#include <stdio.h>

#include "xp.h"

#include "base/internal.h" /* mdpm__now(), mdpm__cpu_count(): the library's own */

/* Streams of one trial (xp_trial_seed's tag). */
enum { TAG_MODEL = 1, TAG_REWARD, TAG_DEMO, TAG_BASE, TAG_GIRL, TAG_QUERY };

/* ------------------------------------------------------------- results */

typedef struct xpr_series {
    const char *name;  /* CSV column stem */
    const char *title; /* plot legend */
    int style;         /* 0 method (error bars), 1 baseline (dashed line), 2 method dashed, -1 not plotted */
} xpr_series;

typedef struct xpr_table {
    uint32_t trials, points, nseries;
    const xpr_series *ser;
    double *x;   /* points */
    double *v;   /* [trial][point][series][2]: all, unseen; NaN = missing */
} xpr_table;

int xpr_table_new(xpr_table *t, uint32_t trials, uint32_t points, const xpr_series *ser, uint32_t nser);
void xpr_table_free(xpr_table *t);
/* The two values (all states, unseen states) of one trial, point, series. */
double *xpr_cell(const xpr_table *t, uint32_t tr, uint32_t pt, uint32_t s);
/* Mean, sample standard deviation and count of the non-NaN values of a
 * point and series over the trials; k = 0 all states, 1 unseen. */
void xpr_stats(const xpr_table *t, uint32_t pt, uint32_t s, int k, double *mean, double *sd,
               uint32_t *cnt);

/* ------------------------------------------------------ result files (xpout.c) */

/* A result file built in memory and written at once with mdpm_write_atomic,
 * so a failed run never leaves half a file. */
typedef struct xpr_out {
    FILE *f;
    char *buf;
    size_t len;
    char *path;
} xpr_out;

/* Open out_dir/NAME EXT for writing (MDPM_ERR_NOMEM / MDPM_ERR_IO). */
int xpr_out_open(xpr_out *w, const xp_run_opts *o, const char *name, const char *ext);
/* Write it out and release it; prints the reason on failure. */
int xpr_out_close(xpr_out *w);

/* CSV: x, then per series mean,std,n for all states and unseen states (percent). */
int xpr_write_csv(const xp_run_opts *o, const char *name, const char *xname, const xpr_table *t);
/* Per-trial values, one row per trial and point (model_seed, ns, ms may be NULL). */
int xpr_write_trials_csv(const xp_run_opts *o, const char *name, const xpr_table *t,
                         const uint64_t *model_seed, const uint32_t *ns, const uint32_t *ms);
/* A gnuplot line plot NAME SUFFIX.gp (the unseen-state columns if `unseen`),
 * run unless --no-plot. */
int xpr_write_plot(const xp_run_opts *o, const char *name, const char *title, const char *xlabel,
                   int logx, const xpr_table *t, int unseen, const char *suffix);
/* Run gnuplot on out_dir/STEM.gp unless --no-plot (a failure is reported,
 * never fatal: the CSVs are the results). */
void xpr_gnuplot(const xp_run_opts *o, const char *stem);

/* ------------------------------------------------------ trial runner (xprun.c) */

typedef int (*xpr_trial_fn)(void *cfg, uint32_t trial, xpr_table *t);

/* Parallel trials (o->jobs), progress on stderr; the first error wins. */
int xpr_run_trials(const xp_run_opts *o, const char *name, xpr_trial_fn fn, void *cfg, xpr_table *t);
unsigned xpr_job_count(const xp_run_opts *o);

/* Ground truth: reward r drawn from `kind` (or given_rp), V*, Q*, optimal sets. */
typedef struct xpr_truth {
    double *r, *V, *Q;
    uint8_t *opt;
} xpr_truth;

int xpr_truth_make(const xp_mdp *x, int kind, const double *given_rp, double gamma, uint64_t *rng,
                   xpr_truth *tr);
void xpr_truth_free(xpr_truth *tr);
/* Accuracy of the optimal policy of an independently drawn reward of the same family. */
int xpr_random_reward_baseline(const xp_mdp *x, int kind, uint64_t *rng, const uint8_t *opt,
                               const uint8_t *seen, double *all, double *unseen);
/* Demonstration of `count` states: samples (one per state) and the seen mask. */
void xpr_demo_make(const xp_mdp *x, const xpr_truth *tr, uint32_t count, double eta, uint64_t *rng,
                   xp_sample *s, uint8_t *seen);
/* Oracle-sigma accuracies into out0[0..1], leave-one-out-sigma ones into out1[0..1]. */
void xpr_eval_metric(const xp_dist *d, const xp_sample *s, uint32_t len, const xpr_truth *tr,
                     const uint8_t *seen, double *out0, double *out1);
/* table1's random MDP of model seed ms: sizes drawn from slo..shi states and
 * alo..ahi actions, branching 0.2..0.4, as `mdpm gen random` does. */
int xpr_random_model(mdpm_ctx *ctx, uint64_t ms, uint32_t slo, uint32_t shi, uint32_t alo,
                     uint32_t ahi, mdpm_model **mdl);
/* round(f n) clamped to 1..n */
uint32_t xpr_frac_count(double f, uint32_t n);
/* The compiler's options with the run's --gamma, --ground-weight, --ground. */
void xpr_compile_opts(const xp_run_opts *o, mdpm_compile_opts *co, unsigned threads);
/* Compile the MDP metric of `mdl` into a dense distance. */
int xpr_mdp_dist(mdpm_ctx *ctx, const mdpm_model *mdl, const mdpm_compile_opts *co, xp_dist *d);
/* The summary TSV of one point (stdout or o->tsv). */
int xpr_print_tsv(const xp_run_opts *o, const xpr_table *t, uint32_t point);

/* ------------------------------------------------------------- families */

int xpr_run_table1(const xp_run_opts *o, const char *name);   /* table1, model */
int xpr_run_sweep(const xp_run_opts *o, const char *name);    /* fig2, fig3a, fig3b */
int xpr_run_fig4(const xp_run_opts *o);
int xpr_run_defaults(const xp_run_opts *o);

#endif
