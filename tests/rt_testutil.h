/* SPDX-License-Identifier: MIT */
/*
 * rt_testutil.h -- shared by test_runtime.c and test_learn.c: hand-built
 * metrics (full symmetric matrices in doubles, encoded with
 * mdpm_metric_encode() and opened with mdpm_rt_open()) and the plain
 * reference loops (libm exp, a count per pair) that every expected value
 * comes from.  Functions are static inline: each test uses a subset.
 */
#ifndef MDPM_RT_TESTUTIL_H
#define MDPM_RT_TESTUTIL_H
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm.h"


/* ------------------------------------------------------------ utilities */

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static inline uint64_t rng_next(void)
{
    rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
    return rng_state >> 11;
}
static inline double urand(void) { return (double)rng_next() / 9007199254740992.0; } /* [0,1) */
static inline uint32_t urand_below(uint32_t k) { return (uint32_t)(rng_next() % k); }

#define CHECK_CLOSE(got, want, rtol, atol)                                                   \
    do {                                                                                     \
        double g_ = (double)(got), w_ = (double)(want);                                      \
        if (!(fabs(g_ - w_) <= (atol) + (rtol)*fabs(w_))) {                                  \
            print_error("%s:%d: %s = %.17g, want %s = %.17g (diff %.3g)\n", __FILE__,        \
                        __LINE__, #got, g_, #want, w_, g_ - w_);                             \
            fail();                                                                          \
        }                                                                                    \
    } while (0)

/* A hand-built metric: full symmetric matrices d (n x n) and D (N x N) in
 * doubles, plus up to three encodings of it. */
typedef struct tmet {
    mdpm_ctx *ctx;
    uint32_t n, m, N;
    double *d, *D;      /* full, row-major */
    double *dtri, *Dtri;
} tmet;

typedef struct tview {
    uint8_t *buf;
    size_t len;
    mdpm_rt_metric v;
} tview;

static inline void tm_init(tmet *t, uint32_t n, uint32_t m)
{
    memset(t, 0, sizeof *t);
    t->ctx = mdpm_ctx_new(NULL, NULL);
    assert_non_null(t->ctx);
    t->n = n;
    t->m = m;
    t->N = n * m;
    t->d = calloc((size_t)n * n, sizeof *t->d);
    t->D = calloc((size_t)t->N * t->N, sizeof *t->D);
    t->dtri = calloc((size_t)n * n / 2 + 1, sizeof *t->dtri);
    t->Dtri = calloc((size_t)t->N * t->N / 2 + 1, sizeof *t->Dtri);
    assert_true(t->d && t->D && t->dtri && t->Dtri);
}

static inline void tm_free(tmet *t)
{
    free(t->d);
    free(t->D);
    free(t->dtri);
    free(t->Dtri);
    mdpm_ctx_free(t->ctx);
}

static inline void set_d(tmet *t, uint32_t x, uint32_t y, double v)
{
    t->d[x * t->n + y] = t->d[y * t->n + x] = x == y ? 0.0 : v;
}

static inline void set_D(tmet *t, uint32_t i, uint32_t j, double v)
{
    t->D[i * t->N + j] = t->D[j * t->N + i] = i == j ? 0.0 : v;
}

/* pair index */
static inline uint32_t P(const tmet *t, uint32_t x, uint32_t a) { return x * t->m + a; }

/* Own triangle layout: element (i,j), i<j at i*(2K-i-1)/2 + (j-i-1). */
static inline size_t tri(uint32_t K, uint32_t i, uint32_t j)
{
    return (size_t)i * (2u * K - i - 1u) / 2u + (j - i - 1u);
}

static inline void tm_encode(tmet *t, int prec, tview *out)
{
    for (uint32_t i = 0; i < t->n; i++)
        for (uint32_t j = i + 1; j < t->n; j++)
            t->dtri[tri(t->n, i, j)] = t->d[i * t->n + j];
    for (uint32_t i = 0; i < t->N; i++)
        for (uint32_t j = i + 1; j < t->N; j++)
            t->Dtri[tri(t->N, i, j)] = t->D[i * t->N + j];
    mdpm_metric mt;
    memset(&mt, 0, sizeof mt);
    mt.n_states = t->n;
    mt.n_actions = t->m;
    mt.d = t->dtri;
    mt.D = t->Dtri;
    mt.gamma = 0.9;
    mt.ground_weight = 0.1;
    mt.reward_weight = 0.0;
    mt.tol = 1e-6;
    mt.ground = MDPM_GROUND_HOPS;
    mt.iterations = 1;
    mt.last_change = 0;
    mt.bound = 0;
    mt.bound_valid = 1;
    mt.converged = 1;
    mt.model_hash = 1;
    memset(out, 0, sizeof *out);
    assert_int_equal(mdpm_metric_encode(t->ctx, &mt, NULL, prec, &out->buf, &out->len), 0);
    assert_int_equal(mdpm_rt_open(&out->v, out->buf, out->len), 0);
    assert_int_equal(out->v.n_states, t->n);
    assert_int_equal(out->v.n_actions, t->m);
    assert_int_equal(out->v.n_pairs, t->N);
}

static inline void tv_free(tmet *t, tview *v) { mdpm_buffer_free(t->ctx, v->buf, v->len); }

/* ------------------------------------------------------------ reference */

/* Eq. (5)-(6) over a count vector cnt[N], from the full matrix Dm. */
static inline void ref_classify_D(const tmet *t, const double *Dm, const uint32_t *cnt, double sigma,
                           double alpha, uint32_t x, double *nhat, double *pi)
{
    double tot = 0;
    for (uint32_t a = 0; a < t->m; a++) {
        double s = 0;
        uint32_t i = x * t->m + a;
        for (uint32_t p = 0; p < t->N; p++)
            if (cnt[p])
                s += exp(-Dm[(size_t)i * t->N + p] / sigma) * cnt[p];
        nhat[a] = s + alpha;
        tot += nhat[a];
    }
    if (pi)
        for (uint32_t a = 0; a < t->m; a++)
            pi[a] = nhat[a] / tot;
}

static inline void ref_classify(const tmet *t, const uint32_t *cnt, double sigma, double alpha,
                         uint32_t x, double *nhat, double *pi)
{
    ref_classify_D(t, t->D, cnt, sigma, alpha, x, nhat, pi);
}

/* Summed Dirichlet variance, component by component:
 *   Var[p_a] = nhat_a (a0 - nhat_a) / (a0^2 (a0 + 1)),  a0 = sum nhat,
 * with a0 - nhat_a summed directly over b != a (no cancellation). */
static inline double ref_var(const double *nhat, uint32_t m)
{
    double a0 = 0, v = 0;
    for (uint32_t a = 0; a < m; a++)
        a0 += nhat[a];
    for (uint32_t a = 0; a < m; a++) {
        double rest = 0;
        for (uint32_t b = 0; b < m; b++)
            if (b != a)
                rest += nhat[b];
        v += nhat[a] * rest / (a0 * a0 * (a0 + 1));
    }
    return v;
}

/* Leave-one-out log-likelihood, by literally removing each occurrence. */
static inline double ref_loo(const tmet *t, uint32_t *cnt, double sigma, double alpha)
{
    double ll = 0, nhat[16], pi[16];
    for (uint32_t p = 0; p < t->N; p++) {
        uint32_t c = cnt[p];
        for (uint32_t k = 0; k < c; k++) {
            cnt[p]--;
            ref_classify(t, cnt, sigma, alpha, p / t->m, nhat, pi);
            ll += log(pi[p % t->m]);
            cnt[p]++;
        }
    }
    return ll;
}

/* Is `got` an acceptable argmax of v[0..k)?  Entries within rtol |max| +
 * atol of the maximum cannot be ordered from here (the library sums in its
 * own order), so any of them is accepted (and counted); otherwise `got`
 * must be exactly the unique maximum.  For a sum of K non-negative terms,
 * each kernel good to 2 eps, rtol = (2K + 8) eps covers rounding. */
static int near_ties;
static inline double tie_rtol(uint32_t terms) { return (2.0 * terms + 8) * DBL_EPSILON; }
static inline int argmax_ok(const double *v, uint32_t k, long got, double rtol, double atol)
{
    double mx = -INFINITY;
    for (uint32_t a = 0; a < k; a++)
        if (v[a] > mx)
            mx = v[a];
    double lim = mx - rtol * fabs(mx) - atol;
    uint32_t close = 0;
    for (uint32_t a = 0; a < k; a++)
        if (v[a] >= lim)
            close++;
    if (got < 0 || (uint32_t)got >= k)
        return 0;
    if (close > 1)
        near_ties++;
    return v[got] >= lim;
}

/* Demo helpers: add to the runtime demo and to a count vector. */
static inline void demo_put(mdpm_rt_demo *d, const tview *tv, uint32_t *cnt, const tmet *t, uint32_t x,
                     uint32_t a)
{
    assert_int_equal(mdpm_rt_demo_add(d, &tv->v, x, a), 0);
    cnt[P(t, x, a)]++;
}

/* The multiset a runtime demo holds, as counts per pair. */
static inline void demo_counts(const mdpm_rt_demo *d, uint32_t N, uint32_t *cnt)
{
    memset(cnt, 0, N * sizeof *cnt);
    for (uint32_t k = 0; k < d->len; k++) {
        assert_true(d->samples[k].pair < N);
        cnt[d->samples[k].pair] += d->samples[k].count;
    }
}

static inline void assert_same_demo(const mdpm_rt_demo *a, const mdpm_rt_demo *b)
{
    assert_ptr_equal(a->samples, b->samples);
    assert_int_equal(a->capacity, b->capacity);
    assert_int_equal(a->len, b->len);
    assert_int_equal(a->total, b->total);
}

static inline void assert_demo_is(const mdpm_rt_demo *d, uint32_t N, const uint32_t *want)
{
    uint32_t got[64], total = 0;
    assert_true(N <= 64);
    demo_counts(d, N, got);
    for (uint32_t p = 0; p < N; p++) {
        if (got[p] != want[p])
            print_error("pair %u: count %u, want %u\n", p, got[p], want[p]);
        assert_int_equal(got[p], want[p]);
        total += want[p];
    }
    assert_int_equal(d->total, total);
}

/* A deterministic "generic" D: multiples of 1/64 in [1/64, 2]. */
static inline void fill_generic(tmet *t, double maxv)
{
    for (uint32_t x = 0; x < t->n; x++)
        for (uint32_t y = x + 1; y < t->n; y++)
            set_d(t, x, y, (1 + urand_below(64)) / 64.0);
    int steps = (int)(maxv * 64);
    for (uint32_t i = 0; i < t->N; i++)
        for (uint32_t j = i + 1; j < t->N; j++)
            set_D(t, i, j, (1 + urand_below((uint32_t)steps)) / 64.0);
}

/* ------------------------------------------------------------- exp_neg */

#endif
