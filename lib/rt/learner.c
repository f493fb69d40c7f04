/* SPDX-License-Identifier: MIT */
/*
 * learner.c -- the default learner of a metric file (format 1.2): the
 * learner section's table, hop distances and the two members' kernel
 * (classification itself is classify.c's, one body for every learner).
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
    l->member = w[MDPM_LRN_ROW_MEMBER];
    l->sigma = (mdpm_real)f32_at(w + (l->member ? MDPM_LRN_ROW_SIGMA_HOPS : MDPM_LRN_ROW_SIGMA_PAIRS));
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

mdpm_real mdpm_rt_kernel(const mdpm_rt_metric *m, const mdpm_rt_learner *l, uint32_t i, uint32_t j)
{
    uint32_t na = m->n_actions;
    mdpm_real t;
    if (l->member == MDPM_MEMBER_PAIRS)
        t = mdpm_rt_pair_dist(m, i, j);
    else if (i % na != j % na)
        return 0;
    else
        t = (mdpm_real)mdpm_rt_hops(m, i / na, j / na);
    t *= 1 / l->sigma;
    /* a subnormal sigma makes 1/sigma infinite: 0 * inf is NaN, and the
     * kernel of distance 0 is 1 */
    if (t != t)
        t = 0;
    return mdpm_rt_exp_neg(t);
}
