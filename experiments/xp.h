/* SPDX-License-Identifier: MIT */
/*
 * xp.h -- the experiment library of mdpm (docs/experiments.md), over the
 * library's planning (plan/plan.h: solving an MDP, sampling
 * demonstrations): the metrics the paper compares (zero-one,
 * transition distance, MDP metric) behind one kernel classifier (Eqs. 5-6),
 * bandwidth selection, baselines, gradient IRL (GIRL, Neu & Szepesvari 2007)
 * and the experiments of Melo & Lopes Section 5.
 *
 * Every random choice goes through mdpm_rng_* with an explicit seed; no
 * function keeps global state.  Allocation is plain malloc: this is host
 * code.  Functions return 0 or a negative MDPM_ERR_* code.
 */
#ifndef MDPM_XP_H
#define MDPM_XP_H

#include <stdint.h>
#include <stdio.h>

#include "mdpm/mdpm.h"
#include "plan/plan.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Planning (value iteration, optimal sets, rewards, demonstrations) is the
 * library's (lib/host/plan/plan.h); the experiments use it under these
 * names. */
#define xp_mdp_init mdpm__plan_mdp_init
#define xp_mdp_free mdpm__plan_mdp_free
#define xp_solve mdpm__plan_solve
#define xp_solve_cb mdpm__plan_solve_cb
#define xp_optimal_set mdpm__plan_optimal_set
#define xp_greedy mdpm__plan_greedy
#define xp_reward_parse mdpm__plan_reward_parse
#define xp_reward_name mdpm__plan_reward_name
#define xp_reward_draw mdpm__plan_reward_draw
#define xp_reward_pairs mdpm__plan_reward_pairs
#define xp_demo_label mdpm__plan_demo_label
#define xp_demo_sample mdpm__plan_demo_sample
#define XP_REWARD_UNIFORM MDPM__REWARD_UNIFORM
#define XP_REWARD_GOAL MDPM__REWARD_GOAL
#define XP_REWARD_SPARSE MDPM__REWARD_SPARSE
#define XP_SOLVE_GAMMA MDPM__SOLVE_GAMMA
#define XP_SOLVE_TOL MDPM__SOLVE_TOL
#define XP_TIE_TOL MDPM__TIE_TOL
typedef mdpm__plan_mdp xp_mdp;

/* ---------------------------------------------------------------- metrics */

/* A dense, possibly asymmetric distance between pairs: D[i*N + j] is the
 * distance from the query pair i to the demonstrated pair j, N = n*m. */
typedef struct xp_dist {
    uint32_t n, m, N;
    double *D;
} xp_dist;

int xp_dist_alloc(xp_dist *d, uint32_t n, uint32_t m);
void xp_dist_free(xp_dist *d);

/* zero-one: 0 iff i == j, else 1. */
void xp_dist_zero_one(xp_dist *d);

/* Directed shortest-path step counts in the support graph of P:
 * steps[x*n+y] (0 on the diagonal, UINT32_MAX when unreachable). */
void xp_steps(const xp_mdp *x, uint32_t *steps);

/* transition distance: D((x,a),(y,b)) = 1 + min over successors s of (x,a)
 * of steps(s, y); 0 when (x,a) = (y,b); unreachable y gives n + 1. */
int xp_dist_transition(xp_dist *d, const xp_mdp *x);

/* The compiled MDP metric's D (symmetric). */
void xp_dist_mdp(xp_dist *d, const mdpm_metric *mt);

/* Symmetric state ground distance from the directed steps:
 * g(x,y) = min(steps(x,y), steps(y,x)) / max finite value, unreachable 1.
 * The "transition distance" ground of the paper, made a metric input. */
int xp_ground_steps(const xp_mdp *x, double *g);

/* ------------------------------------------------------------- classifier */

/* A demonstration as distinct pairs with counts. */
typedef struct xp_sample {
    uint32_t pair;
    uint32_t count;
} xp_sample;

/*
 * Eqs. (5)-(6) at every state: pred[x] = argmax_a nhat_a(x) (ties to the
 * lowest index), nhat_a(x) = sum_j exp(-D((x,a), pair_j)/sigma) count_j +
 * alpha.  pi (n*m values) may be NULL.  `skip` >= 0 removes one occurrence
 * of sample `skip` (leave-one-out); -1 for none.
 */
void xp_classify_all(const xp_dist *d, const xp_sample *s, uint32_t len, double sigma,
                     double alpha, uint32_t *pred, double *pi);

/* Classify one state (nhat: m values, may be NULL), optionally skipping
 * one occurrence of sample `skip`. */
uint32_t xp_classify(const xp_dist *d, const xp_sample *s, uint32_t len, double sigma,
                     double alpha, uint32_t x, long skip, double *nhat);

/* Leave-one-out log-likelihood (the rule of mdpm_loo_loglik). */
double xp_loo_loglik(const xp_dist *d, const xp_sample *s, uint32_t len, double sigma,
                     double alpha);

/* The bandwidth grid of the experiments: mdpm_sigma_grid extended by
 * 20, 50, 100 (the transition distance lives in 1..n+1). */
#define XP_SIGMA_GRID_LEN (MDPM_SIGMA_GRID_LEN + 3)
/* Its i-th value: the library's own grid first, so there is one grid. */
double xp_sigma_at(int i);

/* Largest leave-one-out likelihood over the grid; ties to the larger sigma. */
double xp_sigma_loo(const xp_dist *d, const xp_sample *s, uint32_t len, double alpha);

/* Fraction of correct predictions (pred[x] in opt) over all states and over
 * the states not in the demonstration (seen[x] == 0; NaN when none). */
void xp_accuracy(uint32_t n, uint32_t m, const uint32_t *pred, const uint8_t *opt,
                 const uint8_t *seen, double *all, double *unseen);

/* Oracle bandwidth: the grid sigma with the best accuracy over all states
 * (ties: the larger sigma).  Fills *all and *unseen for that sigma. */
double xp_sigma_oracle(const xp_dist *d, const xp_sample *s, uint32_t len, double alpha,
                       const uint8_t *opt, const uint8_t *seen, double *all, double *unseen);

#define XP_ALPHA 1e-3

/* -------------------------------------------------------------- baselines */

/* Expected accuracy of the uniformly random policy: mean_x |A*(x)| / m,
 * over all states and over the unseen ones (seen may be NULL). */
void xp_baseline_random_policy(uint32_t n, uint32_t m, const uint8_t *opt, const uint8_t *seen,
                               double *all, double *unseen);

/* ------------------------------------------------------------------ GIRL */

typedef struct xp_girl_opts {
    double gamma;      /* discount of the model, default XP_SOLVE_GAMMA */
    double eta;        /* confidence of the model policy, default 1 */
    uint32_t iters;    /* gradient steps, default 100 */
    double step;       /* initial step, default 1 */
    int natural;       /* 1: precondition by the inverse diagonal Fisher-like scale */
} xp_girl_opts;

void xp_girl_opts_default(xp_girl_opts *o);

/*
 * The GIRL objective at reward r (n values):
 *   E(r) = 1/|X_D| sum_{x in X_D} sum_a (pi~(x,a) - pi_r(x,a))^2,
 * pi_r the Boltzmann policy exp(eta Q*_r) normalized, pi~ the empirical
 * policy of the demonstration.  grad (n values, may be NULL) is dE/dr from
 * dQ(x,a) = e_x + gamma sum_y P(x,a,y) dQ(y, pi*(y)), i.e. one linear solve
 * with (I - gamma P_pi*)^T.  V is a warm start (n values, in/out).
 */
int xp_girl_objective(const xp_mdp *x, const xp_girl_opts *o, const xp_sample *s, uint32_t len,
                      const double *r, double *V, double *E, double *grad);

/* Minimise E by gradient descent with backtracking from r = 0; writes the
 * learnt r and the greedy policy of Q*_r (ties lowest).  *E0, *E1: the
 * objective at the start and at the end (may be NULL). */
int xp_girl_fit(const xp_mdp *x, const xp_girl_opts *o, const xp_sample *s, uint32_t len,
                double *r, uint32_t *pred, double *E0, double *E1);

/* ------------------------------------------------------------ experiments */

typedef struct xp_run_opts {
    uint32_t trials;        /* 0 = the experiment's default */
    uint64_t seed;
    int quick;
    unsigned jobs;          /* parallel trials; 0 = online CPUs.  Results do not depend on it. */
    const char *out_dir;    /* CSV / PNG / .gp go here (created); NULL = "." */
    int reward;             /* -1 = the experiment's default */
    int no_plot;            /* write the gnuplot scripts, do not run gnuplot (also
                               when it is not on PATH: one line says so) */
    int progress;           /* progress on stderr */
    const char *model_path; /* experiment "model": the user's MDP */
    int ignore_observations; /* experiment "model": read a POMDP's underlying MDP */
    double fraction;        /* experiment "model": demonstrated fraction (default 0.5) */
    double eta;             /* experiment "model": label noise (<= 0: optimal) */
    double gamma;           /* metric gamma (NaN: experiment model takes the
                               model's discount, as mdpm compile; else the
                               compiler's default) */
    double ground_weight;   /* metric c_g (NaN = compiler default) */
    int ground;             /* metric ground (-1 = default hops) */
    FILE *tsv;              /* summary table (table1, model); NULL = stdout */
    const char *demo_path;  /* experiment "model": score this demonstration
                               (formats/demo.md) instead of running trials */
    double sigma;           /* with demo_path and sigma_given: kernel bandwidth
                               (NaN = auto, mdpm_sigma_choose) */
    int sigma_given;        /* with demo_path: --sigma given, the paper's rule
                               (as mdpm classify --sigma); else the file's
                               default learner (as mdpm classify) */
} xp_run_opts;

void xp_run_opts_default(xp_run_opts *o);

/* Run experiment `name` (table1, fig2, fig3a, fig3b, fig4, defaults, model).
 * MDPM_ERR_INVAL for an unknown name. */
int xp_experiment(const char *name, const xp_run_opts *o);

/* A trial's seed: a splitmix64 mix of the base seed, a tag and the index. */
uint64_t xp_trial_seed(uint64_t base, uint32_t tag, uint32_t trial);

#ifdef __cplusplus
}
#endif
#endif
