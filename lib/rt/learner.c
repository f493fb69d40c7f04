/*
 * learner.c -- the default learner of a metric file (format 1.2): the
 * learner section's table, hop distances, and classification with either
 * member.  A separate object: firmware that classifies with the paper's
 * rule alone (mdpm_rt_classify) links none of it.
 */
#include "mdpm/mdpm_format.h"
#include "mdpm/mdpm_rt.h"

static uint32_t ld32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static float f32_at(const uint8_t *p)
{
    union {
        uint32_t u;
        float f;
    } c;
    c.u = ld32(p);
    return c.f;
}

int mdpm_rt_learner_of(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_rt_learner *l)
{
    const uint8_t *q = m->learner;
    if (!q)
        return MDPM_ERR_NO_LEARNER;
    /* distinct demonstrated states: the table is indexed by them, not by
     * pairs, since one state shown with two labels teaches one place */
    uint32_t k = 0, na = m->n_actions;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t x = d->samples[i].pair / na, seen = 0;
        for (uint32_t j = 0; j < i && !seen; j++)
            seen = d->samples[j].pair / na == x;
        k += !seen;
    }
    const uint8_t *w = q + MDPM_LRN_HEAD_BYTES;
    while (ld32(w) < k) /* the reader checked that the last k_max is 2^32 - 1 */
        w += MDPM_LRN_ROW_BYTES;
    l->member = ld32(w + 4);
    l->sigma = (mdpm_real)f32_at(w + 8);
    l->prior = q[MDPM_LRN_PRIOR];
    l->alpha = (mdpm_real)f32_at(q + MDPM_LRN_ALPHA);
    return MDPM_OK;
}

uint32_t mdpm_rt_hops(const mdpm_rt_metric *m, uint32_t x, uint32_t y)
{
    const uint8_t *q = m->learner;
    if (!q || x == y)
        return 0;
    if (x > y) {
        uint32_t t = x;
        x = y;
        y = t;
    }
    uint32_t hb = q[MDPM_LRN_HOP_BYTES], k = mdpm_tri_index(m->n_states, x, y);
    const uint8_t *h = q + MDPM_LRN_HEAD_BYTES + MDPM_LRN_ROW_BYTES * ld32(q + MDPM_LRN_ROWS) + hb * k;
    return hb == 1 ? h[0] : hb == 2 ? (uint32_t)h[0] | (uint32_t)h[1] << 8 : ld32(h);
}

/* exp(-t) for t = dist/sigma, with the NaN of 0 * inf (a subnormal sigma)
 * read as distance 0, as mdpm_rt_classify() does */
static mdpm_real kern(mdpm_real t)
{
    if (t != t)
        t = 0;
    return mdpm_rt_exp_neg(t);
}

mdpm_real mdpm_rt_kernel(const mdpm_rt_metric *m, const mdpm_rt_learner *l, uint32_t i, uint32_t j)
{
    mdpm_real inv = 1 / l->sigma;
    if (l->member == MDPM_MEMBER_PAIRS)
        return kern(mdpm_rt_pair_dist(m, i, j) * inv);
    uint32_t na = m->n_actions;
    if (i % na != j % na)
        return 0;
    return kern((mdpm_real)mdpm_rt_hops(m, i / na, j / na) * inv);
}

int mdpm_rt_classify_with(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_rt_learner *l,
                          uint32_t state, mdpm_real *nhat, mdpm_real *pi)
{
    if (l->member == MDPM_MEMBER_PAIRS && l->prior == MDPM_PRIOR_UNIFORM)
        return mdpm_rt_classify(m, d, l->sigma, l->alpha, state, nhat, pi);
    if (state >= m->n_states)
        return MDPM_ERR_RANGE;
    /* the ranges of mdpm_rt_classify(); inf fails sigma * 0 == 0 */
    mdpm_real s = l->sigma, al = l->alpha;
    if (!(s > 0 && s * 0 == 0) || !(al >= 0 && al * 0 == 0) || l->member > MDPM_MEMBER_HOPS ||
        l->prior > MDPM_PRIOR_LABELS || (al == 0 && d->total == 0))
        return MDPM_ERR_INVAL;
    if (l->member == MDPM_MEMBER_HOPS && !m->learner)
        return MDPM_ERR_NO_LEARNER;
    uint32_t na = m->n_actions, best = 0;
    mdpm_real total = 0;
    for (uint32_t a = 0; a < na; a++) {
        uint32_t i = state * na + a, c = 0;
        mdpm_real acc = 0;
        for (uint32_t t = 0; t < d->len; t++) {
            uint32_t j = d->samples[t].pair;
            if (j % na == a)
                c += d->samples[t].count;
            mdpm_real k = mdpm_rt_kernel(m, l, i, j);
            if (k > 0)
                acc += k * (mdpm_real)d->samples[t].count;
        }
        mdpm_real prior = al;
        if (l->prior == MDPM_PRIOR_LABELS)
            prior = al * (mdpm_real)na * ((mdpm_real)c + 1 / (mdpm_real)na) / ((mdpm_real)d->total + 1);
        nhat[a] = acc + prior;
        total += nhat[a];
        if (nhat[a] > nhat[best])
            best = a;
    }
    if (pi)
        for (uint32_t a = 0; a < na; a++)
            pi[a] = total > 0 ? nhat[a] / total : 1 / (mdpm_real)na;
    return (int)best;
}

int mdpm_rt_query_with(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_rt_learner *l,
                       void *work)
{
    mdpm_real *nhat = work, best_v = -1;
    int best = 0;
    for (uint32_t x = 0; x < m->n_states; x++) {
        int rc = mdpm_rt_classify_with(m, d, l, x, nhat, 0);
        if (rc < 0)
            return rc;
        mdpm_real v = mdpm_rt_variance(nhat, m->n_actions);
        if (v > best_v) {
            best_v = v;
            best = (int)x;
        }
    }
    return best;
}
