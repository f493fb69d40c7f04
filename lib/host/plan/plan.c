/* SPDX-License-Identifier: MIT */
/*
 * plan.c -- planning on a known MDP for the product features that need
 * it (mdpm solve, demo, score, Python's solve()) and the experiments:
 * value iteration, the optimal action sets, drawn rewards, sampled
 * demonstrations (plan/plan.h).  Moved here from experiments/libxp.c so
 * that the commands and Python call the library, not the experiments.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "plan/plan.h"


int mdpm__plan_mdp_init(mdpm__plan_mdp *x, uint32_t n, uint32_t m, const double *P)
{
    size_t N = (size_t)n * m, nnz = 0;
    memset(x, 0, sizeof *x);
    x->n = n;
    x->m = m;
    x->P = P;
    for (size_t i = 0; i < N * n; i++)
        nnz += P[i] > 0;
    x->row = malloc((N + 1) * sizeof *x->row);
    x->col = malloc((nnz ? nnz : 1) * sizeof *x->col);
    x->pr = malloc((nnz ? nnz : 1) * sizeof *x->pr);
    if (!x->row || !x->col || !x->pr) {
        mdpm__plan_mdp_free(x);
        return MDPM_ERR_NOMEM;
    }
    size_t k = 0;
    for (size_t p = 0; p < N; p++) {
        x->row[p] = (uint32_t)k;
        for (uint32_t y = 0; y < n; y++)
            if (P[p * n + y] > 0) {
                x->col[k] = y;
                x->pr[k++] = P[p * n + y];
            }
    }
    x->row[N] = (uint32_t)k;
    return MDPM_OK;
}

void mdpm__plan_mdp_free(mdpm__plan_mdp *x)
{
    free(x->row);
    free(x->col);
    free(x->pr);
    x->row = x->col = NULL;
    x->pr = NULL;
}

/* ------------------------------------------------------------------ solve */

static double row_dot(const mdpm__plan_mdp *x, size_t p, const double *V)
{
    double s = 0;
    for (uint32_t k = x->row[p]; k < x->row[p + 1]; k++)
        s += x->pr[k] * V[x->col[k]];
    return s;
}

int mdpm__plan_solve(const mdpm__plan_mdp *x, const double *rp, double gamma, double tol, uint32_t max_iter,
             double *V, double *Q, uint32_t *iters)
{
    return mdpm__plan_solve_cb(x, rp, gamma, tol, max_iter, V, Q, iters, NULL, NULL);
}

int mdpm__plan_solve_cb(const mdpm__plan_mdp *x, const double *rp, double gamma, double tol, uint32_t max_iter,
                        double *V, double *Q, uint32_t *iters, int (*stop)(void *), void *ud)
{
    uint32_t n = x->n, m = x->m;
    double thr = gamma > 0 && gamma < 1 ? tol * (1 - gamma) / gamma : tol;
    double *Vn = malloc((size_t)n * sizeof *Vn);
    if (!Vn)
        return MDPM_ERR_NOMEM;
    int rc = MDPM_ERR_LIMIT;
    uint32_t it = 0;
    while (it < max_iter) {
        it++;
        double change = 0;
        for (uint32_t s = 0; s < n; s++) {
            double best = -INFINITY;
            for (uint32_t a = 0; a < m; a++) {
                size_t p = (size_t)s * m + a;
                double q = rp[p] + gamma * row_dot(x, p, V);
                Q[p] = q;
                if (q > best)
                    best = q;
            }
            Vn[s] = best;
            double c = fabs(best - V[s]);
            if (c > change)
                change = c;
        }
        memcpy(V, Vn, (size_t)n * sizeof *V);
        if (change <= thr) {
            rc = MDPM_OK;
            break;
        }
        if (stop && stop(ud)) {
            free(Vn);
            if (iters)
                *iters = it;
            return MDPM_ERR_INTERRUPTED;
        }
    }
    /* Q consistent with the final V */
    for (size_t p = 0; p < (size_t)n * m; p++)
        Q[p] = rp[p] + gamma * row_dot(x, p, V);
    for (uint32_t s = 0; s < n; s++) {
        double best = -INFINITY;
        for (uint32_t a = 0; a < m; a++)
            if (Q[(size_t)s * m + a] > best)
                best = Q[(size_t)s * m + a];
        V[s] = best;
    }
    free(Vn);
    if (iters)
        *iters = it;
    return rc;
}

double mdpm__plan_optimal_set(uint32_t n, uint32_t m, const double *Q, double tie, uint8_t *opt)
{
    size_t total = 0;
    for (uint32_t s = 0; s < n; s++) {
        const double *q = Q + (size_t)s * m;
        double best = q[mdpm__plan_greedy(m, q)];
        for (uint32_t a = 0; a < m; a++) {
            opt[(size_t)s * m + a] = q[a] >= best - tie;
            total += opt[(size_t)s * m + a];
        }
    }
    return n ? (double)total / n : 0;
}

int mdpm__plan_gamma(const mdpm_model *m, double *gamma, int *from_model)
{
    *from_model = m->has_discount;
    *gamma = m->has_discount ? m->discount : MDPM__SOLVE_GAMMA;
    return *gamma < 1 ? MDPM_OK : MDPM_ERR_VALUE;
}

uint32_t mdpm__plan_greedy(uint32_t m, const double *Qx)
{
    uint32_t b = 0;
    for (uint32_t a = 1; a < m; a++)
        if (Qx[a] > Qx[b])
            b = a;
    return b;
}

/* ---------------------------------------------------------------- rewards */

int mdpm__plan_reward_parse(const char *s)
{
    if (!strcmp(s, "uniform"))
        return MDPM__REWARD_UNIFORM;
    if (!strcmp(s, "goal"))
        return MDPM__REWARD_GOAL;
    if (!strcmp(s, "sparse"))
        return MDPM__REWARD_SPARSE;
    return -1;
}

const char *mdpm__plan_reward_name(int k)
{
    return k == MDPM__REWARD_UNIFORM ? "uniform" : k == MDPM__REWARD_GOAL ? "goal" : k == MDPM__REWARD_SPARSE ? "sparse" : "?";
}

void mdpm__plan_reward_draw(int kind, uint32_t n, uint64_t *rng, double *r)
{
    if (kind == MDPM__REWARD_UNIFORM) {
        for (uint32_t x = 0; x < n; x++)
            r[x] = mdpm_rng_uniform(rng);
        return;
    }
    memset(r, 0, (size_t)n * sizeof *r);
    if (kind == MDPM__REWARD_GOAL) {
        r[mdpm_rng_below(rng, n)] = 1;
        return;
    }
    uint32_t k = (uint32_t)lround(n / 10.0);
    if (k < 1)
        k = 1;
    uint32_t *perm = malloc((size_t)n * sizeof *perm);
    if (!perm)
        return;
    for (uint32_t i = 0; i < n; i++)
        perm[i] = i;
    for (uint32_t i = 0; i < k; i++) {
        uint32_t j = i + mdpm_rng_below(rng, n - i), t = perm[i];
        perm[i] = perm[j];
        perm[j] = t;
        r[perm[i]] = mdpm_rng_uniform(rng);
    }
    free(perm);
}

void mdpm__plan_reward_pairs(uint32_t n, uint32_t m, const double *r, double *rp)
{
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t a = 0; a < m; a++)
            rp[(size_t)x * m + a] = r[x];
}

/* ---------------------------------------------------------- demonstration */

uint32_t mdpm__plan_demo_label(uint32_t m, const double *Qx, const uint8_t *optx, double eta,
                       uint64_t *rng)
{
    if (!(eta > 0) || isinf(eta)) {
        uint32_t k = 0;
        for (uint32_t a = 0; a < m; a++)
            k += optx[a];
        uint32_t pick = mdpm_rng_below(rng, k ? k : 1);
        for (uint32_t a = 0; a < m; a++)
            if (optx[a] && pick-- == 0)
                return a;
        return mdpm__plan_greedy(m, Qx);
    }
    double best = Qx[mdpm__plan_greedy(m, Qx)], z = 0;
    for (uint32_t a = 0; a < m; a++)
        z += exp(eta * (Qx[a] - best));
    double u = mdpm_rng_uniform(rng) * z, acc = 0;
    for (uint32_t a = 0; a < m; a++) {
        acc += exp(eta * (Qx[a] - best));
        if (u < acc)
            return a;
    }
    return m - 1;
}

void mdpm__plan_demo_sample(uint32_t n, uint32_t m, uint32_t count, const double *Q, const uint8_t *opt,
                    double eta, uint64_t *rng, uint32_t *state, uint32_t *action)
{
    uint32_t *perm = malloc((size_t)n * sizeof *perm);
    if (!perm)
        return;
    for (uint32_t i = 0; i < n; i++)
        perm[i] = i;
    if (count > n)
        count = n;
    for (uint32_t i = 0; i < count; i++) {
        uint32_t j = i + mdpm_rng_below(rng, n - i), t = perm[i];
        perm[i] = perm[j];
        perm[j] = t;
    }
    for (uint32_t i = 0; i < count; i++) {
        uint32_t x = perm[i];
        state[i] = x;
        action[i] = mdpm__plan_demo_label(m, Q + (size_t)x * m, opt + (size_t)x * m, eta, rng);
    }
    free(perm);
}
