/* SPDX-License-Identifier: MIT */
/*
 * sigma.c -- the kernel bandwidth: the one sigma grid, the leave-one-out
 * likelihood over it (mdpm_sigma_choose()) and --sigma auto
 * (mdpm_sigma_auto()).
 */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/scan.h"

const double mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN] = {1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1,
                                                     0.2,  0.5,  1,    2,    5,    10};

/* ---------------------------------------------------------- bandwidth */

int mdpm_loo_loglik(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double sigma,
                    double alpha, double *ll)
{
    size_t bytes = (size_t)m->n_actions * 2 * sizeof(mdpm_real);
    mdpm_real *nhat = mdpm__alloc(ctx, bytes), *pi = nhat ? nhat + m->n_actions : NULL;
    if (!nhat)
        return MDPM_ERR_NOMEM;
    double sum = 0;
    int rc = MDPM_OK;
    /* Leave out one occurrence at a time; all occurrences of one pair are
     * alike, so each pair contributes count * log pi_{-1}. */
    uint32_t len = d->len;
    mdpm_rt_sample *copy = mdpm__alloc(ctx, (size_t)(len ? len : 1) * sizeof *copy);
    if (!copy) {
        mdpm__free(ctx, nhat, bytes);
        return MDPM_ERR_NOMEM;
    }
    memcpy(copy, d->samples, (size_t)len * sizeof *copy);
    for (uint32_t k = 0; k < len && rc == MDPM_OK; k++) {
        uint32_t x = copy[k].pair / m->n_actions, a = copy[k].pair % m->n_actions;
        mdpm_rt_demo_remove(d, m, x, a);
        int r = mdpm_rt_classify(m, d, (mdpm_real)sigma, (mdpm_real)alpha, x, nhat, pi);
        mdpm_rt_demo_add(d, m, x, a);
        if (r < 0) {
            rc = r;
            break;
        }
        sum += copy[k].count * log(pi[a] > 0 ? (double)pi[a] : 1e-300);
    }
    /* remove/add may reorder samples; restore the caller's order */
    memcpy(d->samples, copy, (size_t)len * sizeof *copy);
    mdpm__free(ctx, copy, (size_t)(len ? len : 1) * sizeof *copy);
    mdpm__free(ctx, nhat, bytes);
    *ll = sum;
    return rc;
}

/* Spacing of the demonstrated states: twice the mean, over the distinct
 * demonstrated states, of the d* distance to the nearest other one (0 with
 * fewer than two).  O(k^2) look-ups for k distinct states. */
static int demo_spacing(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, double *out)
{
    size_t bytes = (size_t)(d->len ? d->len : 1) * sizeof(uint32_t);
    uint32_t *st = mdpm__alloc(ctx, bytes), k = 0;
    if (!st)
        return MDPM_ERR_NOMEM;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t x = d->samples[i].pair / m->n_actions, j = 0;
        while (j < k && st[j] != x)
            j++;
        if (j == k)
            st[k++] = x;
    }
    double sum = 0;
    for (uint32_t i = 0; i < k; i++) {
        double nn = INFINITY;
        for (uint32_t j = 0; j < k; j++) {
            double v = j == i ? INFINITY : (double)mdpm_rt_state_dist(m, st[i], st[j]);
            if (v < nn)
                nn = v;
        }
        sum += nn;
    }
    *out = k >= 2 ? 2 * sum / k : 0;
    mdpm__free(ctx, st, bytes);
    return MDPM_OK;
}

/* Does every demonstrated state with a strict majority label come out of
 * the classifier at `sigma` with that label among its top actions (not
 * outvoted)?  *keeps is 1 or 0.  O(k |A| len) kernels for k distinct states. */
static int keeps_labels(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, double sigma,
                        double alpha, int *keeps)
{
    uint32_t na = m->n_actions;
    size_t bytes = 2 * (size_t)na * sizeof(mdpm_real) + (size_t)na * sizeof(uint32_t);
    mdpm_real *nhat = mdpm__alloc(ctx, bytes), *pi = nhat ? nhat + na : NULL;
    if (!nhat)
        return MDPM_ERR_NOMEM;
    uint32_t *cnt = (uint32_t *)(void *)(pi + na);
    int rc = MDPM_OK;
    uint32_t states = 0, kept = 0;
    for (uint32_t i = 0; i < d->len && rc == MDPM_OK; i++) {
        uint32_t x = d->samples[i].pair / na, best = 0, j = 0;
        while (j < i && d->samples[j].pair / na != x)
            j++;
        if (j < i)
            continue; /* this state was checked at its first sample */
        memset(cnt, 0, na * sizeof *cnt);
        for (j = i; j < d->len; j++)
            if (d->samples[j].pair / na == x)
                cnt[d->samples[j].pair % na] += d->samples[j].count;
        int strict = 1;
        for (uint32_t a = 1; a < na; a++)
            if (cnt[a] > cnt[best])
                best = a, strict = 1;
            else if (cnt[a] == cnt[best])
                strict = 0;
        if (!strict)
            continue;
        int r = mdpm_rt_classify(m, d, (mdpm_real)sigma, (mdpm_real)alpha, x, nhat, pi);
        if (r < 0)
            rc = r;
        else
            /* among the top: a tie with an action the metric cannot tell
             * apart (D = 0 at this state) stays a tie at every sigma */
            kept += pi[best] >= pi[r] + (mdpm_real)(-MDPM_RT_TIE_TOL);
        states++;
    }
    *keeps = kept == states;
    mdpm__free(ctx, nhat, bytes);
    return rc;
}

int mdpm_sigma_choose(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double alpha,
                      mdpm_sigma_choice *c)
{
    double best = -INFINITY, bs = mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN - 1];
    if (!(alpha > 0)) {
        mdpm__diag(ctx, "", 0, 0, "--sigma auto needs alpha > 0 (the likelihood is -inf otherwise)");
        return MDPM_ERR_INVAL;
    }
    for (int i = 0; i < MDPM_SIGMA_GRID_LEN; i++) {
        double ll;
        int rc = mdpm_loo_loglik(ctx, m, d, mdpm_sigma_grid[i], alpha, &ll);
        if (rc)
            return rc;
        /* >= : among equal likelihoods prefer the larger, smoother sigma */
        if (ll >= best) {
            best = ll;
            bs = mdpm_sigma_grid[i];
        }
    }
    c->loo_sigma = bs;
    c->loo_ll = best;
    int rc = demo_spacing(ctx, m, d, &c->floor);
    if (rc)
        return rc;
    /* With few samples the likelihood is maximised by a sigma so small that
     * each label covers only its own pair (every left-out sample is far from
     * the rest, so any sigma explains it equally badly, and the smallest
     * wins by a rounding hair).  The floor keeps every demonstrated label
     * reaching at least its typical neighbour.  When most states are
     * demonstrated the opposite risk dominates: the spacing is small, but
     * neighbours still outvote a state's own label.  Then sigma is halved
     * (from the larger of the two, down to the grid's smallest value) until
     * every demonstrated state with a strict majority label keeps it. */
    uint32_t k = 0;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t j = 0;
        while (j < i && d->samples[j].pair / m->n_actions != d->samples[i].pair / m->n_actions)
            j++;
        k += j == i;
    }
    int dense = 2 * (uint64_t)k >= m->n_states;
    c->halved = 0;
    c->sigma = bs;
    for (double f = c->floor > bs ? c->floor : bs; f > mdpm_sigma_grid[0]; f /= 2, c->halved++) {
        int keeps = 1;
        if (dense && (rc = keeps_labels(ctx, m, d, f, alpha, &keeps)))
            return rc;
        if (keeps) {
            c->sigma = f;
            break;
        }
    }
    c->floored = c->sigma != bs;
    return MDPM_OK;
}

int mdpm_sigma_auto(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double alpha,
                    double *sigma, double *best_ll)
{
    mdpm_sigma_choice c;
    int rc = mdpm_sigma_choose(ctx, m, d, alpha, &c);
    if (rc)
        return rc;
    *sigma = c.sigma;
    if (best_ll)
        *best_ll = c.loo_ll;
    return MDPM_OK;
}
