/* SPDX-License-Identifier: MIT */
/*
 * learn.c -- the query strategies the paper compares and the learners'
 * picks on the host, around the runtime; demonstrations are read by
 * demo.c, the bandwidth chosen by sigma.c.
 */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/scan.h"

/* ---------------------------------------------------------- strategies */

/* Random choices draw from the one seeded generator (mdpm_rng_next(), gen.c). */

/* indexed by enum mdpm_query_strategy */
static const char *const strategy_names[] = {"variance", "random", "biased", "permutation", "eer", "runtime"};

int mdpm_query_strategy_parse(const char *s)
{
    for (int i = 0; i < (int)(sizeof strategy_names / sizeof strategy_names[0]); i++)
        if (!strcmp(s, strategy_names[i]))
            return i;
    return -1;
}

const char *mdpm_query_strategy_name(int strategy)
{
    int n = (int)(sizeof strategy_names / sizeof strategy_names[0]);
    return strategy >= 0 && strategy < n ? strategy_names[strategy] : NULL;
}

/* Which states a strategy may ask about: not demonstrated, and not a state
 * whose actions are all equivalent under the metric (D((x,a),(x,b)) = 0
 * for every a, b: an absorbing goal teaches nothing).  When no such state
 * is left, every informative state; when none is informative, all. */
static void eligible(const mdpm_rt_metric *m, const mdpm_rt_demo *d, uint8_t *ok)
{
    uint32_t n = m->n_states, na = m->n_actions, left = 0, informative = 0;
    for (uint32_t x = 0; x < n; x++) {
        ok[x] = 0;
        for (uint32_t a = 1; a < na && !ok[x]; a++)
            for (uint32_t b = 0; b < a && !ok[x]; b++)
                ok[x] = mdpm_rt_pair_dist(m, x * na + a, x * na + b) > 0;
        informative += ok[x];
    }
    for (uint32_t k = 0; k < d->len; k++) {
        uint32_t x = d->samples[k].pair / na;
        if (ok[x] == 1)
            ok[x] = 2; /* informative but demonstrated */
    }
    for (uint32_t x = 0; x < n; x++)
        left += ok[x] == 1;
    for (uint32_t x = 0; x < n; x++)
        ok[x] = left ? ok[x] == 1 : informative ? ok[x] != 0 : 1;
}

/* The learner's kernel in double, as the eer update adds it: for the
 * paper's member exactly the expression the query always used. */
static double kernel(const mdpm_rt_metric *m, const mdpm_rt_learner *l, uint32_t i, uint32_t j)
{
    if (l->member == MDPM_MEMBER_PAIRS)
        return mdpm__kernel((double)mdpm_rt_pair_dist(m, i, j), (double)l->sigma);
    uint32_t na = m->n_actions;
    return i % na == j % na ? mdpm__kernel((double)mdpm_rt_hops(m, i / na, j / na), (double)l->sigma) : 0;
}

/* One-step expected error reduction: the model's expected number of
 * misclassified states, sum_y (1 - max_b pi(y,b)), now minus its
 * expectation after the answer at x, the answer drawn from the model's own
 * posterior pi(x,.).  An answer (x,a) adds exp(-D((y,b),(x,a))/sigma) to
 * every nhat(y,b), so the update is exact without reclassifying.  Cost
 * O((n m)^2) kernels per call; n m values of scratch. */
/* The pseudo-count of the eer error model for the default learner's
 * kernels (docs/runtime.md), chosen on bench_learn's grid and clusters
 * among 0, 0.1, 0.3, 1, 3, 10, 30. */
#define EER_BETA 3.0

static int eer_scores(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d,
                      const mdpm_rt_learner *l, const uint8_t *ok, double *score)
{
    uint32_t n = m->n_states, na = m->n_actions;
    size_t N = (size_t)n * na, bytes = (N + 2 * (size_t)n + na) * sizeof(double) +
                                       2 * (size_t)na * sizeof(mdpm_real);
    double *nh = mdpm__alloc(ctx, bytes);
    if (!nh)
        return MDPM_ERR_NOMEM;
    double *tot = nh + N, *err = tot + n, *k = err + n;
    mdpm_real *rn = (mdpm_real *)(void *)(k + na), *rp = rn + na;
    double base = 0;
    /* The default learner's kernels are certain wherever one label
     * reaches, however faintly (a hops kernel of e^-5 against a prior of
     * 1e-3): their own posterior calls every state reached by one label
     * correct, and the query would not explore.  The error model adds
     * EER_BETA pseudo-counts per action (a unit of evidence is one
     * demonstrated sample), so states reached by little kernel mass stay
     * uncertain.  The paper's rule (uniform prior) keeps its own model. */
    double beta = l->member == MDPM_MEMBER_HOPS || l->prior == MDPM_PRIOR_LABELS ? EER_BETA : 0;
    for (uint32_t y = 0; y < n; y++) {
        int rc = mdpm_rt_classify_with(m, d, l, y, rn, rp);
        if (rc < 0) {
            mdpm__free(ctx, nh, bytes);
            return rc;
        }
        double t = 0, top = 0;
        for (uint32_t b = 0; b < na; b++) {
            nh[(size_t)y * na + b] = rn[b] + beta;
            t += rn[b] + beta;
            top = rn[b] + beta > top ? rn[b] + beta : top;
        }
        tot[y] = t;
        err[y] = t > 0 ? 1 - top / t : 1 - 1.0 / na;
        base += err[y];
    }
    for (uint32_t x = 0; x < n; x++) {
        score[x] = -INFINITY;
        if (!ok[x])
            continue;
        double expect = 0;
        for (uint32_t a = 0; a < na; a++) {
            size_t j = (size_t)x * na + a;
            double p = tot[x] > 0 ? nh[j] / tot[x] : 1.0 / na;
            if (!(p > 0))
                continue;
            double e = 0;
            for (uint32_t y = 0; y < n; y++) {
                double t = tot[y], top = 0;
                for (uint32_t b = 0; b < na; b++) {
                    k[b] = nh[(size_t)y * na + b] + kernel(m, l, y * na + b, (uint32_t)j);
                    t += k[b] - nh[(size_t)y * na + b];
                    top = k[b] > top ? k[b] : top;
                }
                e += t > 0 ? 1 - top / t : 1 - 1.0 / na;
            }
            expect += p * e;
        }
        score[x] = base - expect;
    }
    mdpm__free(ctx, nh, bytes);
    return MDPM_OK;
}

int mdpm_query_top(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
                   double sigma, double alpha, uint64_t seed, uint32_t k, uint32_t *states,
                   double *scores)
{
    mdpm_rt_learner l = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, (mdpm_real)sigma, (mdpm_real)alpha};
    if (!(sigma > 0 && sigma < INFINITY) && strategy != MDPM_QUERY_RANDOM &&
        strategy != MDPM_QUERY_PERMUTATION)
        return MDPM_ERR_INVAL;
    return mdpm_query_top_with(ctx, m, d, strategy, &l, seed, k, states, scores);
}

int mdpm_query_top_with(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
                        const mdpm_rt_learner *l, uint64_t seed, uint32_t k, uint32_t *states,
                        double *scores)
{
    uint32_t n = m->n_states;
    double sigma = (double)l->sigma;
    if (strategy < MDPM_QUERY_VARIANCE || strategy > MDPM_QUERY_RUNTIME)
        return MDPM_ERR_INVAL;
    if (strategy == MDPM_QUERY_RUNTIME) {
        /* exactly what firmware asks: mdpm_rt_query over every state */
        void *work = mdpm__alloc(ctx, mdpm_rt_workspace(m));
        if (!work)
            return MDPM_ERR_NOMEM;
        int rc = mdpm_rt_query_with(m, d, l, work);
        if (rc >= 0 && k > 0) {
            states[0] = (uint32_t)rc;
            if (scores) {
                int r = mdpm_rt_classify_with(m, d, l, (uint32_t)rc, work, NULL);
                scores[0] = r < 0 ? NAN : (double)mdpm_rt_variance(work, m->n_actions);
            }
        }
        mdpm__free(ctx, work, mdpm_rt_workspace(m));
        return rc < 0 ? rc : k > 0;
    }
    if ((strategy == MDPM_QUERY_EER || strategy == MDPM_QUERY_VARIANCE || strategy == MDPM_QUERY_RUNTIME ||
         strategy == MDPM_QUERY_BIASED) && !(sigma > 0 && sigma < INFINITY))
        return MDPM_ERR_INVAL;
    size_t bytes = (size_t)n * (2 * sizeof(double) + 1) + mdpm_rt_workspace(m) + sizeof(double);
    double *w = mdpm__alloc(ctx, bytes);
    if (!w)
        return MDPM_ERR_NOMEM;
    double *draw = w + n;
    void *work = draw + n;
    uint8_t *ok = (uint8_t *)work + mdpm_rt_workspace(m) + sizeof(double);
    eligible(m, d, ok);
    int rc = MDPM_OK, sampled = strategy == MDPM_QUERY_RANDOM || strategy == MDPM_QUERY_BIASED;
    uint64_t rs = seed;
    if (strategy == MDPM_QUERY_EER) {
        rc = eer_scores(ctx, m, d, l, ok, w);
    } else if (strategy == MDPM_QUERY_PERMUTATION) {
        /* Fisher-Yates on the state list; the score is n minus the position,
         * so the first eligible state of the permutation wins.  The
         * permutation depends on the seed only: successive queries with one
         * seed walk one fixed order. */
        uint32_t *perm = (uint32_t *)(void *)draw;
        for (uint32_t i = 0; i < n; i++)
            perm[i] = i;
        for (uint32_t i = n; i > 1; i--) {
            uint32_t j = (uint32_t)(mdpm_rng_uniform(&rs) * i), t = perm[i - 1];
            perm[i - 1] = perm[j];
            perm[j] = t;
        }
        for (uint32_t i = 0; i < n; i++)
            w[perm[i]] = ok[perm[i]] ? (double)(n - i) : -INFINITY;
    } else {
        for (uint32_t x = 0; x < n && rc == MDPM_OK; x++) {
            w[x] = -INFINITY;
            if (!ok[x])
                continue;
            if (strategy == MDPM_QUERY_RANDOM) {
                w[x] = 1;
            } else if (strategy == MDPM_QUERY_BIASED) {
                /* weight 1 / sum_y exp(-d*(x,y)/sigma): few near neighbours first */
                double dens = 0;
                for (uint32_t y = 0; y < n; y++)
                    dens += mdpm__kernel((double)mdpm_rt_state_dist(m, x, y), sigma);
                w[x] = 1 / dens;
            } else {
                mdpm_real *nhat = work;
                int r = mdpm_rt_classify_with(m, d, l, x, nhat, NULL);
                if (r < 0)
                    rc = r;
                else
                    w[x] = (double)mdpm_rt_variance(nhat, m->n_actions);
            }
        }
    }
    uint32_t got = 0;
    while (rc == MDPM_OK && got < k) {
        long pick = -1;
        if (sampled) {
            /* random, biased: draw in proportion to the weight, without
             * replacement for --top */
            double total = 0, acc = 0;
            for (uint32_t x = 0; x < n; x++)
                total += w[x] > 0 ? w[x] : 0;
            if (!(total > 0))
                break;
            double u = mdpm_rng_uniform(&rs) * total;
            for (uint32_t x = 0; x < n; x++) {
                if (!(w[x] > 0))
                    continue;
                acc += w[x];
                pick = x;
                if (u < acc)
                    break;
            }
        } else {
            for (uint32_t x = 0; x < n; x++)
                if (w[x] > -INFINITY && (pick < 0 || w[x] > w[pick]))
                    pick = x;
        }
        if (pick < 0)
            break;
        states[got] = (uint32_t)pick;
        if (scores)
            scores[got] = w[pick];
        got++;
        w[pick] = -INFINITY;
    }
    mdpm__free(ctx, w, bytes);
    return rc < 0 ? rc : (int)got;
}

int mdpm_query(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
               double sigma, double alpha, uint64_t seed, uint32_t *state)
{
    int rc = mdpm_query_top(ctx, m, d, strategy, sigma, alpha, seed, 1, state, NULL);
    return rc < 0 ? rc : rc == 1 ? MDPM_OK : MDPM_ERR_INVAL;
}

int mdpm_decision(const mdpm_rt_metric *m, uint32_t x, const mdpm_real *pi)
{
    uint32_t na = m->n_actions, first = na;
    mdpm_real top = 0;
    for (uint32_t a = 0; a < na; a++)
        top = pi[a] > top ? pi[a] : top;
    top += (mdpm_real)(-MDPM_RT_TIE_TOL); /* as mdpm_rt_top_count() */
    for (uint32_t a = 0; a < na; a++) {
        if (!(pi[a] >= top))
            continue;
        if (first == na)
            first = a;
        else if (mdpm_rt_pair_dist(m, x * na + first, x * na + a) > 0)
            return -1; /* two top actions that differ: a real tie */
    }
    return (int)first;
}

/* Leave-one-out of the demonstration under one learner: every occurrence
 * left out in turn and its own label's probability summed. */
static int loo_label_mass(const mdpm_rt_metric *m, mdpm_rt_demo *d, const mdpm_rt_learner *l,
                          mdpm_real *nhat, double *out)
{
    uint32_t na = m->n_actions;
    double sum = 0;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t p = d->samples[i].pair, c = d->samples[i].count, x = p / na, a = p % na;
        int rc = mdpm_rt_demo_remove(d, m, x, a);
        if (!rc) {
            rc = mdpm_rt_classify_with(m, d, l, x, nhat, nhat + na);
            int back = mdpm_rt_demo_add(d, m, x, a);
            if (!rc && back)
                rc = back;
        }
        if (rc < 0)
            return rc;
        sum += (double)c * (double)nhat[na + a];
        /* remove/add keeps the samples' set, not their order: find the pair again */
        for (uint32_t j = 0; j < d->len; j++)
            if (d->samples[j].pair == p && j != i) {
                mdpm_rt_sample t = d->samples[i];
                d->samples[i] = d->samples[j];
                d->samples[j] = t;
                break;
            }
    }
    *out = sum;
    return MDPM_OK;
}

static size_t mdpm_rt_goals_workspace_n(uint32_t n) { return (size_t)n * sizeof(mdpm_real); }

/* The goal member against the kernel just chosen, on the demonstration's
 * leave-one-out (mdpm_rt_goals_prefer); at least two states needed. */
static int goals_pick(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, mdpm_learner_why *why)
{
    int rc = mdpm_rt_goals_open(m, &why->g);
    if (rc == MDPM_ERR_NO_LEARNER)
        return MDPM_OK;
    if (rc)
        return rc;
    why->has_goals = 1;
    if (why->states < 2)
        return MDPM_OK;
    uint32_t na = m->n_actions;
    size_t wb = mdpm_rt_goals_workspace(m);
    mdpm_real *w = mdpm__alloc(ctx, wb), *work = mdpm__alloc(ctx, 2 * (size_t)na * sizeof *work);
    rc = !w || !work ? MDPM_ERR_NOMEM : mdpm_rt_goals_fit(&why->g, d, w);
    if (!rc)
        rc = mdpm_rt_goals_prefer(m, &why->g, d, &why->l, w, work);
    mdpm__free(ctx, work, 2 * (size_t)na * sizeof *work);
    if (rc == 1) {
        why->goals = 1;
        why->goal_w = w;
        return MDPM_OK;
    }
    mdpm__free(ctx, w, wb);
    return rc;
}

int mdpm_learner_pick(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, mdpm_learner_why *why)
{
    memset(why, 0, sizeof *why);
    mdpm_learner f;
    int rc = mdpm_learner_read(m, &f);
    if (rc)
        return rc;
    uint32_t na = m->n_actions;
    for (uint32_t i = 0; i < d->len; i++) { /* as mdpm_rt_learner_of counts them */
        uint32_t x = d->samples[i].pair / na, seen = 0;
        for (uint32_t j = 0; j < i && !seen; j++)
            seen = d->samples[j].pair / na == x;
        why->states += !seen;
    }
    const mdpm_learner_row *w = mdpm_learner_row_for(&f, why->states);
    why->file_member = w->member;
    why->undecided = w->undecided;
    why->sigma_hops = w->sigma_hops;
    why->sigma_pairs = w->sigma_pairs;
    why->score_hops = f.score_hops;
    why->score_pairs = f.score_pairs;
    why->score_se = f.score_se;
    why->l.member = w->member;
    why->l.prior = f.prior;
    why->l.sigma = (mdpm_real)(w->member == MDPM_MEMBER_HOPS ? w->sigma_hops : w->sigma_pairs);
    why->l.alpha = (mdpm_real)f.alpha;
    if (!why->undecided || why->states < 2)
        return goals_pick(ctx, m, d, why);
    /* the simulation could not tell the members apart: the demonstration's
     * own leave-one-out decides, the file's member on a tie */
    mdpm_real *nhat = mdpm__alloc(ctx, 2 * (size_t)na * sizeof *nhat);
    if (!nhat)
        return MDPM_ERR_NOMEM;
    mdpm_rt_learner lh = why->l, lp = why->l;
    lh.member = MDPM_MEMBER_HOPS;
    lh.sigma = (mdpm_real)w->sigma_hops;
    lp.member = MDPM_MEMBER_PAIRS;
    lp.sigma = (mdpm_real)w->sigma_pairs;
    rc = loo_label_mass(m, d, &lh, nhat, &why->loo_hops);
    if (!rc)
        rc = loo_label_mass(m, d, &lp, nhat, &why->loo_pairs);
    mdpm__free(ctx, nhat, 2 * (size_t)na * sizeof *nhat);
    if (rc)
        return rc;
    why->challenged = 1;
    if (why->loo_hops > why->loo_pairs)
        why->l = lh;
    else if (why->loo_pairs > why->loo_hops)
        why->l = lp;
    return goals_pick(ctx, m, d, why);
}

void mdpm_learner_why_free(mdpm_ctx *ctx, mdpm_learner_why *why)
{
    if (why->goal_w)
        mdpm__free(ctx, why->goal_w, mdpm_rt_goals_workspace_n(why->g.n_states));
    why->goal_w = NULL;
    why->goals = 0;
}

int mdpm_learner_classify(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why,
                          uint32_t x, mdpm_real *nhat, mdpm_real *pi)
{
    if (!why->goals)
        return mdpm_rt_classify_with(m, d, &why->l, x, nhat, pi);
    int rc = mdpm_rt_goals_classify(&why->g, why->goal_w, x, pi);
    for (uint32_t a = 0; rc >= 0 && a < m->n_actions; a++)
        nhat[a] = pi[a];
    return rc;
}

int mdpm_learner_decision(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why,
                          uint32_t x, const mdpm_real *pi, mdpm_real *scratch)
{
    uint32_t na = m->n_actions;
    if (why->goals) {
        /* tied actions are optimal for every likely goal: the kernel, then
         * the lowest index, picks one */
        if (mdpm_rt_classify_with(m, d, &why->l, x, scratch, scratch + na) < 0)
            return -1;
        mdpm_real top = 0;
        for (uint32_t a = 0; a < na; a++)
            top = pi[a] > top ? pi[a] : top;
        top += (mdpm_real)(-MDPM_RT_TIE_TOL);
        int pick = -1;
        for (uint32_t a = 0; a < na; a++)
            if (pi[a] >= top && (pick < 0 || scratch[na + a] > scratch[na + (uint32_t)pick]))
                pick = (int)a;
        return pick;
    }
    int dec = mdpm_decision(m, x, pi);
    if (dec >= 0 || why->l.member != MDPM_MEMBER_HOPS || !(why->sigma_pairs > 0))
        return dec;
    /* a tie of the hops kernel (equidistant samples with different labels):
     * the pairs kernel, which knows where each action leads, breaks it among
     * the tied actions */
    mdpm_rt_learner lp = why->l;
    lp.member = MDPM_MEMBER_PAIRS;
    lp.sigma = (mdpm_real)why->sigma_pairs;
    if (mdpm_rt_classify_with(m, d, &lp, x, scratch, scratch + na) < 0)
        return -1;
    mdpm_real top = 0, best = -1;
    for (uint32_t a = 0; a < na; a++)
        top = pi[a] > top ? pi[a] : top;
    top += (mdpm_real)(-MDPM_RT_TIE_TOL);
    int pick = -1, tie = 0;
    for (uint32_t a = 0; a < na; a++) {
        if (!(pi[a] >= top))
            continue;
        mdpm_real v = scratch[na + a];
        if (pick < 0 || v > best + (mdpm_real)MDPM_RT_TIE_TOL) {
            pick = (int)a, best = v, tie = 0;
        } else if (!(v < best + (mdpm_real)(-MDPM_RT_TIE_TOL))) {
            /* tied again: still a decision when one action in effect */
            tie |= mdpm_rt_pair_dist(m, x * na + (uint32_t)pick, x * na + a) > 0;
        }
    }
    return tie ? -1 : pick;
}

int mdpm_query_top_goals(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why, uint32_t k,
                         uint32_t *states, double *scores)
{
    if (!why->goals || k == 0 || !scores)
        return MDPM_ERR_INVAL;
    uint32_t n = m->n_states, na = m->n_actions, got = 0;
    mdpm_real pi[MDPM_GOALS_QUERY_ACTIONS];
    if (na > MDPM_GOALS_QUERY_ACTIONS)
        return MDPM_ERR_LIMIT;
    /* every state's expected error 1 - max_a pi, the largest first (the
     * lower index on ties); demonstrated states only after all others, as
     * every strategy */
    for (uint32_t pass = 0; pass < 2; pass++) {
        uint32_t base = got;
        for (uint32_t x = 0; x < n; x++) {
            uint32_t shown = 0;
            for (uint32_t i = 0; i < d->len && !shown; i++)
                shown = d->samples[i].pair / na == x;
            if (shown != pass)
                continue;
            double e = (double)mdpm_rt_goals_error(m, &why->g, why->goal_w, x, pi);
            if (e < 0)
                return MDPM_ERR_RANGE;
            if (got == k && (k - 1 < base || !(e > scores[k - 1])))
                continue;
            uint32_t at = got < k ? got : k - 1;
            for (; at > base && scores[at - 1] < e; at--) {
                states[at] = states[at - 1];
                scores[at] = scores[at - 1];
            }
            states[at] = x;
            scores[at] = e;
            got += got < k;
        }
    }
    return (int)got;
}
