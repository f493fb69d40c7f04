/* SPDX-License-Identifier: MIT */
/*
 * plan.h -- planning on a known MDP (not installed; plan.c): value
 * iteration, optimal actions, rewards drawn for a task, demonstrations
 * sampled from a policy.  The commands `mdpm solve`, `demo`, `score`,
 * Python's solve() and the experiments (experiments/xp.h, under their old
 * xp_ names) all use these.  Every random choice goes through mdpm_rng_*
 * with an explicit seed; allocation is plain malloc (host code); functions
 * return 0 or a negative MDPM_ERR_* code.
 */
#ifndef MDPM_PLAN_H
#define MDPM_PLAN_H

#include <stdint.h>

#include "mdpm/mdpm.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------ model */

/* A dense transition table plus its sparse rows (CSR over pairs p = x*m+a). */
typedef struct mdpm__plan_mdp {
    uint32_t n, m;
    const double *P;      /* n*m*n, not owned */
    uint32_t *row;        /* n*m+1 offsets into col/pr */
    uint32_t *col;
    double *pr;
} mdpm__plan_mdp;

int mdpm__plan_mdp_init(mdpm__plan_mdp *x, uint32_t n, uint32_t m, const double *P);
void mdpm__plan_mdp_free(mdpm__plan_mdp *x);

/* ------------------------------------------------------------------ solve */

/*
 * Value iteration for Q(x,a) = rp[x*m+a] + gamma sum_y P(x,a,y) V(y),
 * V(x) = max_a Q(x,a), from the V given (warm start; zeros for a cold one).
 * Stops at the first sweep whose sup change is <= tol (1-gamma)/gamma, so
 * that |V - V*| <= tol, or after max_iter sweeps (returns MDPM_ERR_LIMIT then).
 * V: n values (in/out); Q: n*m values (out); *iters: sweeps done (may be NULL).
 */
int mdpm__plan_solve(const mdpm__plan_mdp *x, const double *rp, double gamma, double tol, uint32_t max_iter,
             double *V, double *Q, uint32_t *iters);

/* mdpm__plan_solve() asking stop(ud) after every sweep that did not
 * converge (the Python binding's Ctrl-C check); a nonzero answer returns
 * MDPM_ERR_INTERRUPTED at once (V the last sweep's, Q unspecified).  stop
 * NULL is mdpm__plan_solve(), sweep for sweep. */
int mdpm__plan_solve_cb(const mdpm__plan_mdp *x, const double *rp, double gamma, double tol, uint32_t max_iter,
                        double *V, double *Q, uint32_t *iters, int (*stop)(void *), void *ud);

/* The set of optimal actions: opt[p] = 1 iff Q(x,a) >= max_b Q(x,b) - tie.
 * Returns the mean size of the set. */
double mdpm__plan_optimal_set(uint32_t n, uint32_t m, const double *Q, double tie, uint8_t *opt);

/* Greedy action of Q at x (ties to the lowest index). */
uint32_t mdpm__plan_greedy(uint32_t m, const double *Qx);

/* Defaults of mdpm solve, demo and score and of every experiment
 * (docs/experiments.md). */
#define MDPM__SOLVE_GAMMA 0.95
#define MDPM__SOLVE_TOL 1e-10
#define MDPM__TIE_TOL 1e-7

/* The gamma of value iteration on m when none is given (mdpm solve, demo,
 * score): the model's `discount:` when it has one (*from_model = 1), else
 * MDPM__SOLVE_GAMMA (*from_model = 0).  MDPM_ERR_VALUE when the discount
 * is 1: value iteration needs gamma < 1 (*gamma is then the discount). */
int mdpm__plan_gamma(const mdpm_model *m, double *gamma, int *from_model);

/* ---------------------------------------------------------------- rewards */

enum mdpm__reward_kind {
    MDPM__REWARD_UNIFORM = 0, /* r(x) ~ U[0,1) independently for every state */
    MDPM__REWARD_GOAL = 1,    /* r = 1 at one uniformly chosen state, 0 elsewhere */
    MDPM__REWARD_SPARSE = 2   /* max(1, round(n/10)) distinct states with U[0,1), others 0 */
};
int mdpm__plan_reward_parse(const char *s); /* -1 when unknown */
const char *mdpm__plan_reward_name(int kind);
void mdpm__plan_reward_draw(int kind, uint32_t n, uint64_t *rng, double *r);
/* rp[x*m+a] = r[x] */
void mdpm__plan_reward_pairs(uint32_t n, uint32_t m, const double *r, double *rp);

/* ---------------------------------------------------------- demonstration */

/*
 * Sample `count` distinct states uniformly without replacement (partial
 * Fisher-Yates on 0..n-1) and label each: eta <= 0 (or infinite) picks
 * uniformly among the optimal actions opt; eta > 0 samples the Boltzmann
 * rule of Eq. (2), P(a|x) proportional to exp(eta (Q(x,a) - max_b Q(x,b))).
 * state/action hold `count` values.
 */
void mdpm__plan_demo_sample(uint32_t n, uint32_t m, uint32_t count, const double *Q, const uint8_t *opt,
                    double eta, uint64_t *rng, uint32_t *state, uint32_t *action);

/* Label one given state the same way (used by active learning). */
uint32_t mdpm__plan_demo_label(uint32_t m, const double *Qx, const uint8_t *optx, double eta,
                       uint64_t *rng);

#ifdef __cplusplus
}
#endif

#endif
