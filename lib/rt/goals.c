/* SPDX-License-Identifier: MIT */
/*
 * goals.c -- the goal member of the default learner (format 1.3): a
 * posterior over "reward 1 in state g" tasks from the file's goal table,
 * and the leave-one-out that decides between it and the file's kernel.
 * A separate object: firmware that never calls it does not link it.
 */
#include "mdpm/mdpm_format.h"
#include "mdpm/mdpm_rt.h"

static uint32_t ld32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

int mdpm_rt_goals_open(const mdpm_rt_metric *m, mdpm_rt_goals *g)
{
    const uint8_t *q = m->learner;
    if (!q || !ld32(q + MDPM_LRN_GOALS))
        return MDPM_ERR_NO_LEARNER;
    uint32_t n = m->n_states, na = m->n_actions;
    /* the table runs from the first multiple of 8 after the learner
     * section to the end of the file, after every section */
    uint64_t at = 0;
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT_LEARNER; i++) {
        const uint8_t *e = m->base + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        uint64_t end = (uint64_t)ld32(e + MDPM_SEC_OFFSET) + ld32(e + MDPM_SEC_LENGTH);
        at = end > at ? end : at;
    }
    at = (at + 7u) & ~(uint64_t)7u;
    uint64_t bits = (uint64_t)n * n * na, tab = MDPM_GOAL_HEAD_BYTES + (bits + 7u) / 8u;
    if ((uint64_t)m->size != at + ((tab + 7u) & ~(uint64_t)7u))
        return MDPM_ERR_SIZE;
    for (uint64_t i = at + tab; i < m->size; i++) /* the padding */
        if (m->base[i])
            return MDPM_ERR_VALUE;
    q = m->base + at;
    uint32_t e = ld32(q + MDPM_GOAL_EPS);
    /* eps in [2^-24, 1): positive floats below 1.0f order like their
     * bits; eps/m >= 2^-56 keeps every product of fit() above 0 in float */
    if (e - 0x33800000u > 0x3F7FFFFFu - 0x33800000u || ld32(q + MDPM_GOAL_RESERVED))
        return MDPM_ERR_VALUE;
    const uint8_t *b = q + MDPM_GOAL_HEAD_BYTES;
    /* every (g, x) has an optimal action, and the bits past the table are zero */
    for (uint64_t r = 0; r < (uint64_t)n * n; r++) {
        uint32_t any = 0;
        for (uint32_t a = 0; a < na; a++) {
            uint64_t i = r * na + a;
            any |= b[i >> 3] >> (i & 7u) & 1u;
        }
        if (!any)
            return MDPM_ERR_VALUE;
    }
    if (bits & 7u && b[bits >> 3] >> (bits & 7u))
        return MDPM_ERR_VALUE;
    union {
        uint32_t u;
        float f;
    } c;
    c.u = e;
    g->bits = b;
    g->eps = (mdpm_real)c.f;
    g->n_states = n;
    g->n_actions = na;
    return MDPM_OK;
}

size_t mdpm_rt_goals_workspace(const mdpm_rt_metric *m) { return (size_t)m->n_states * sizeof(mdpm_real); }

static uint32_t opt_bit(const mdpm_rt_goals *g, uint32_t goal, uint32_t x, uint32_t a)
{
    uint64_t i = ((uint64_t)goal * g->n_states + x) * g->n_actions + a;
    return g->bits[i >> 3] >> (i & 7u) & 1u;
}

/* p(a | x, goal) = (1 - eps) [a optimal] / #optimal + eps / m */
static mdpm_real act_prob(const mdpm_rt_goals *g, uint32_t goal, uint32_t x, uint32_t a)
{
    uint32_t k = 0, na = g->n_actions;
    for (uint32_t b = 0; b < na; b++)
        k += opt_bit(g, goal, x, b);
    mdpm_real p = g->eps / (mdpm_real)na;
    return opt_bit(g, goal, x, a) ? p + (1 - g->eps) / (mdpm_real)k : p;
}

int mdpm_rt_goals_fit(const mdpm_rt_goals *g, const mdpm_rt_demo *d, mdpm_real *w)
{
    uint32_t n = g->n_states, na = g->n_actions;
    for (uint32_t s = 0; s < n; s++)
        w[s] = 1;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t x = d->samples[i].pair / na, a = d->samples[i].pair % na;
        if (x >= n)
            return MDPM_ERR_RANGE;
        for (uint32_t c = 0; c < d->samples[i].count; c++) {
            /* a product of probabilities >= eps/m, rescaled so that the
             * largest weight is 1: no logarithm, no underflow of the best */
            mdpm_real top = 0;
            for (uint32_t s = 0; s < n; s++) {
                w[s] *= act_prob(g, s, x, a);
                top = w[s] > top ? w[s] : top;
            }
            for (uint32_t s = 0; s < n; s++)
                w[s] /= top;
        }
    }
    return MDPM_OK;
}

int mdpm_rt_goals_classify(const mdpm_rt_goals *g, const mdpm_real *w, uint32_t state, mdpm_real *pi)
{
    uint32_t n = g->n_states, na = g->n_actions;
    if (state >= n)
        return MDPM_ERR_RANGE;
    mdpm_real z = 0;
    for (uint32_t a = 0; a < na; a++)
        pi[a] = 0;
    for (uint32_t s = 0; s < n; s++) {
        if (!(w[s] > 0))
            continue;
        z += w[s];
        for (uint32_t a = 0; a < na; a++)
            pi[a] += w[s] * act_prob(g, s, state, a);
    }
    uint32_t best = 0;
    for (uint32_t a = 0; a < na; a++) {
        pi[a] /= z;
        best = pi[a] > pi[best] ? a : best;
    }
    return (int)best;
}

/* r * 2^e kept with r in [2^-32, 2^32]: a product of many probabilities
 * without a logarithm */
static void scale(mdpm_real *r, int32_t *e)
{
    /* r > 0 here (the caller stops at an underflow to 0); e stays far from
     * overflow: each factor moves it by at most 5 */
    while (*r > (mdpm_real)4294967296.0 && *e < 0x3FFFFFFF) {
        *r *= (mdpm_real)(1.0 / 4294967296.0);
        *e += 1;
    }
    while (*r < (mdpm_real)(1.0 / 4294967296.0) && *e > -0x3FFFFFFF) {
        *r *= (mdpm_real)4294967296.0;
        *e -= 1;
    }
}

int mdpm_rt_goals_prefer(const mdpm_rt_metric *m, const mdpm_rt_goals *g, mdpm_rt_demo *d,
                         const mdpm_rt_learner *l, const mdpm_real *w, mdpm_real *work)
{
    uint32_t n = g->n_states, na = g->n_actions;
    mdpm_real rg = 1, rk = 1;
    int32_t eg = 0, ek = 0;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t p = d->samples[i].pair, c = d->samples[i].count, x = p / na, a = p % na;
        /* the goal member without one occurrence of (x, a): weights w/l_i,
         * so p(a | x) = sum w / sum (w / l_i) */
        mdpm_real num = 0, den = 0;
        for (uint32_t s = 0; s < n; s++) {
            num += w[s];
            den += w[s] / act_prob(g, s, x, a);
        }
        /* the kernel without it: classify with the occurrence removed */
        int rc = mdpm_rt_demo_remove(d, m, x, a);
        if (!rc) {
            rc = mdpm_rt_classify_with(m, d, l, x, work, work + na);
            int back = mdpm_rt_demo_add(d, m, x, a);
            if (!rc && back)
                rc = back;
        }
        if (rc < 0)
            return rc;
        /* remove/add keeps the samples' set, not their order */
        for (uint32_t j = 0; j < d->len; j++)
            if (d->samples[j].pair == p && j != i) {
                mdpm_rt_sample t = d->samples[i];
                d->samples[i] = d->samples[j];
                d->samples[j] = t;
                break;
            }
        mdpm_real pk = work[na + a];
        if (!(pk > 0))
            return 1; /* the kernel gives the left-out label no chance */
        /* an occurrence counts c times, at most 1024 (a demonstration that
         * repeats one pair more often is compared as if 1024) */
        for (uint32_t k = 0; k < c && k < 1024u; k++) {
            rg *= num / den;
            rk *= pk;
            if (!(rk > 0)) /* the kernel's product underflowed: it lost */
                return rg > 0;
            if (!(rg > 0))
                return 0;
            scale(&rg, &eg);
            scale(&rk, &ek);
        }
    }
    /* the members' leave-one-out likelihoods compared: the goals when
     * strictly larger */
    return eg != ek ? eg > ek : rg > rk;
}

mdpm_real mdpm_rt_goals_error(const mdpm_rt_metric *m, const mdpm_rt_goals *g, const mdpm_real *w, uint32_t state,
                              mdpm_real *pi)
{
    uint32_t na = g->n_actions;
    if (mdpm_rt_goals_classify(g, w, state, pi) < 0)
        return -1;
    /* actions that are one in effect (D = 0: an absorbing state, a wall)
     * are one answer */
    mdpm_real best = 0;
    for (uint32_t a = 0; a < na; a++) {
        mdpm_real c = 0;
        for (uint32_t b = 0; b < na; b++)
            if (b == a || mdpm_rt_pair_dist(m, state * na + a, state * na + b) == 0)
                c += pi[b];
        best = c > best ? c : best;
    }
    return best < 1 ? 1 - best : 0;
}

int mdpm_rt_goals_query(const mdpm_rt_metric *m, const mdpm_rt_goals *g, const mdpm_real *w, const mdpm_rt_demo *d,
                        mdpm_real *pi)
{
    uint32_t na = g->n_actions, best = 0, best_shown = 1;
    mdpm_real top = -1;
    for (uint32_t x = 0; x < g->n_states; x++) {
        uint32_t shown = 0;
        for (uint32_t i = 0; i < d->len && !shown; i++)
            shown = d->samples[i].pair / na == x;
        mdpm_real e = mdpm_rt_goals_error(m, g, w, x, pi);
        /* undemonstrated states first, then the larger error, then the lower index */
        if (shown < best_shown || (shown == best_shown && e > top))
            best = x, best_shown = shown, top = e;
    }
    return (int)best;
}
