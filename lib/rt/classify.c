/* SPDX-License-Identifier: MIT */
/*
 * classify.c -- demonstrations, kernel classification (Eqs. 5-6), the
 * Dirichlet posterior variance and the active query, in mdpm_real
 * arithmetic without libm.
 */
#include "mdpm/mdpm_rt.h"

void mdpm_rt_demo_init(mdpm_rt_demo *d, mdpm_rt_sample *storage, uint32_t capacity)
{
    d->samples = storage;
    d->capacity = storage ? capacity : 0;
    d->len = 0;
    d->total = 0;
}

int mdpm_rt_demo_add(mdpm_rt_demo *d, const mdpm_rt_metric *m, uint32_t state, uint32_t action)
{
    if (state >= m->n_states || action >= m->n_actions)
        return MDPM_ERR_RANGE;
    if (d->total == 0xFFFFFFFFu)
        return MDPM_ERR_LIMIT;
    uint32_t p = state * m->n_actions + action;
    for (uint32_t i = 0; i < d->len; i++)
        if (d->samples[i].pair == p) {
            d->samples[i].count++;
            d->total++;
            return MDPM_OK;
        }
    if (d->len >= d->capacity)
        return MDPM_ERR_LIMIT;
    d->samples[d->len].pair = p;
    d->samples[d->len].count = 1;
    d->len++;
    d->total++;
    return MDPM_OK;
}

int mdpm_rt_demo_remove(mdpm_rt_demo *d, const mdpm_rt_metric *m, uint32_t state,
                        uint32_t action)
{
    if (state >= m->n_states || action >= m->n_actions)
        return MDPM_ERR_RANGE;
    uint32_t p = state * m->n_actions + action;
    for (uint32_t i = 0; i < d->len; i++)
        if (d->samples[i].pair == p) {
            d->total--;
            if (--d->samples[i].count == 0)
                d->samples[i] = d->samples[--d->len];
            return MDPM_OK;
        }
    return MDPM_ERR_RANGE;
}

/* Bit-level constructors: no libm, no <math.h> macros in freestanding builds. */
#if defined(MDPM_RT_DOUBLE) && MDPM_RT_DOUBLE
typedef uint64_t real_bits;
#define EXP_LIMIT 708.0 /* exp(-708) is still a normal double */
#define EXP_BIAS 1023
#define EXP_SHIFT 52
#define NAN_BITS 0x7FF8000000000000ull
#define LN2_HI 6.93147180369123816490e-01 /* fdlibm's split of ln 2 */
#define LN2_LO 1.90821492927058770002e-10
#define LOG2E 1.44269504088896338700e+00
#define POLY_DEGREE 13
#define REAL_MAX 1.7976931348623157e308
#else
typedef uint32_t real_bits;
#define EXP_LIMIT 87.0f
#define EXP_BIAS 127
#define EXP_SHIFT 23
#define NAN_BITS 0x7FC00000u
#define LN2_HI 6.9314575195e-01f
#define LN2_LO 1.4286067653e-06f
#define LOG2E 1.4426950216e+00f
#define POLY_DEGREE 7
#define REAL_MAX 3.40282347e38f
#endif

static mdpm_real from_bits(real_bits b)
{
    union {
        real_bits b;
        mdpm_real r;
    } u;
    u.b = b;
    return u.r;
}

/* -x by its sign bit.  a + neg(b) is exactly a - b in IEEE arithmetic, but
 * without a subtraction: on FPU-less cores that keeps libgcc's separate
 * subtraction routine (~0.8 KB on Cortex-M0 and RV32) out of the image. */
static mdpm_real neg(mdpm_real x)
{
    union {
        real_bits b;
        mdpm_real r;
    } u;
    u.r = x;
    u.b ^= (real_bits)1 << (sizeof(real_bits) * 8 - 1);
    return u.r;
}

mdpm_real mdpm_rt_exp_neg(mdpm_real x)
{
    if (!(x >= 0))
        return from_bits(NAN_BITS);
    if (x > EXP_LIMIT)
        return 0;
    /* exp(-x) = 2^-k * exp(k ln2 - x), k = round(x / ln2), so that the
     * reduced argument lies in [-ln2/2, ln2/2]; Cody-Waite's two-part ln 2
     * keeps the reduction exact to a few ulps for every k. */
    int32_t k = (int32_t)(x * LOG2E + (mdpm_real)0.5);
    mdpm_real r = ((mdpm_real)k * LN2_HI + neg(x)) + (mdpm_real)k * LN2_LO;
    /* Taylor series of e^r, Horner form; the truncation error is below
     * half an ulp on |r| <= 0.347 for the chosen degree. */
    mdpm_real p = 1;
    for (int i = POLY_DEGREE; i >= 1; i--)
        p = 1 + p * r / (mdpm_real)i;
    return p * from_bits((real_bits)(EXP_BIAS - k) << EXP_SHIFT);
}

int mdpm_rt_classify(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_real sigma,
                     mdpm_real alpha, uint32_t state, mdpm_real *nhat, mdpm_real *pi)
{
    mdpm_rt_learner l = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, sigma, alpha};
    return mdpm_rt_classify_with(m, d, &l, state, nhat, pi);
}

/* One body for both members and priors (docs/runtime.md, "The default
 * learner"); with the pairs member and the uniform prior it is Eq. (5)
 * term for term, so mdpm_rt_classify() gives what it always gave. */
int mdpm_rt_classify_with(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_rt_learner *l,
                          uint32_t state, mdpm_real *nhat, mdpm_real *pi)
{
    if (state >= m->n_states)
        return MDPM_ERR_RANGE;
    mdpm_real sigma = l->sigma, alpha = l->alpha;
    /* NaN fails every comparison, infinity the second one (no subtraction:
     * see neg()); a larger alpha would overflow n-hat with the label prior
     * and m up to 2^32. */
    if (!(sigma > 0 && sigma <= REAL_MAX) || !(alpha >= 0 && alpha <= MDPM_RT_ALPHA_MAX) ||
        l->member > MDPM_MEMBER_HOPS || l->prior > MDPM_PRIOR_LABELS)
        return MDPM_ERR_INVAL;
    if (alpha == 0 && d->total == 0)
        return MDPM_ERR_INVAL;
    if (l->member == MDPM_MEMBER_HOPS && !m->learner)
        return MDPM_ERR_NO_LEARNER;
    uint32_t na = m->n_actions, best = 0;
    mdpm_real total = 0;
    for (uint32_t a = 0; a < na; a++) {
        uint32_t i = state * na + a, c = 0;
        mdpm_real acc = 0;
        for (uint32_t s = 0; s < d->len; s++) {
            uint32_t j = d->samples[s].pair;
            c += j % na == a ? d->samples[s].count : 0;
            acc += mdpm_rt_kernel(m, l, i, j) * (mdpm_real)d->samples[s].count;
        }
        /* the label prior spreads the same mass alpha * m like the labels */
        if (l->prior == MDPM_PRIOR_LABELS)
            alpha = l->alpha * (mdpm_real)na * ((mdpm_real)c + 1 / (mdpm_real)na) / ((mdpm_real)d->total + 1);
        nhat[a] = acc + alpha;
        total += nhat[a];
        if (nhat[a] > nhat[best])
            best = a;
    }
    if (pi) {
        for (uint32_t a = 0; a < na; a++)
            /* Every kernel underflowed and alpha = 0: nothing is known;
             * report the uniform distribution rather than 0/0. */
            pi[a] = total > 0 ? nhat[a] / total : 1 / (mdpm_real)na;
    }
    return (int)best;
}

mdpm_real mdpm_rt_variance(const mdpm_real *nhat, uint32_t n_actions)
{
    /* 1 - sum pi^2 = 2 sum_{a<b} pi_a pi_b: all terms positive, so no
     * cancellation when one action dominates.  Normalise before multiplying:
     * with float, nhat_a * nhat_b and s * s underflow to 0 (and 0/0 is NaN)
     * when every kernel is tiny, e.g. alpha = 0 and a small sigma. */
    mdpm_real s = 0, cross = 0, acc = 0;
    for (uint32_t a = 0; a < n_actions; a++)
        s += nhat[a];
    if (!(s > 0)) /* nothing known (alpha = 0, every kernel underflowed): the
                   * limit of the uniform Dirichlet as its mass goes to 0, the
                   * largest possible value, so that queries go there first */
        return 1 + neg(1 / (mdpm_real)n_actions);
    for (uint32_t a = 0; a < n_actions; a++) {
        mdpm_real p = nhat[a] / s;
        cross += p * acc;
        acc += p;
    }
    return 2 * cross / (s + 1);
}

size_t mdpm_rt_workspace(const mdpm_rt_metric *m) { return (size_t)m->n_actions * sizeof(mdpm_real); }

int mdpm_rt_query(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_real sigma,
                  mdpm_real alpha, void *work)
{
    mdpm_rt_learner l = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, sigma, alpha};
    return mdpm_rt_query_with(m, d, &l, work);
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
