/* SPDX-License-Identifier: MIT */
/*
 * states_store.c -- the states store's sections (the ground, rewards,
 * rows, successors and masses the runtime recomputes D from), computed
 * from the model, and the error bound their rounding adds.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "file/file_int.h"

/* ------------------------------------------------------------ states store */



typedef struct frac_idx {
    double frac;
    uint32_t idx;
} frac_idx;

static int frac_desc(const void *a, const void *b)
{
    const frac_idx *x = a, *y = b;
    if (x->frac != y->frac)
        return x->frac > y->frac ? -1 : 1;
    return x->idx < y->idx ? -1 : x->idx > y->idx;
}

static uint32_t width_for(uint64_t maxval) { return maxval <= 0xFFu ? 1u : maxval <= 0xFFFFu ? 2u : 4u; }

static void stw(uint8_t *p, uint32_t w, uint32_t v)
{
    for (uint32_t i = 0; i < w; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

void mdpm__states_free(mdpm_ctx *ctx, states_enc *se)
{
    for (int i = 0; i < 5; i++)
        if (se->sec[i])
            mdpm__free(ctx, se->sec[i], se->len[i] ? se->len[i] : 1);
}

/* Largest error of the stored d* against the compiled one, as decoded. */
static double stored_error(const double *v, size_t n, int prec, float scale)
{
    double e = 0;
    for (size_t i = 0; i < n; i++) {
        double dec;
        if (prec == MDPM_PREC_F32) {
            dec = (double)(float)v[i];
        } else {
            uint32_t qmax = prec == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX;
            double q = scale > 0 ? nearbyint(v[i] / scale) : 0.0;
            dec = (q <= 0 ? 0.0 : q >= qmax ? qmax : q) * (double)scale;
        }
        e = fmax(e, fabs(dec - v[i]));
    }
    return e;
}

/*
 * The sections of the states store (formats/mdpm-metric.md, "States
 * store") and its parameters, with the error bound of docs/runtime.md.
 * w is the byte width of the precision (4, 2, 1); ss the d* scale.
 */
/* The numbers a states store is encoded with, found step by step below. */
typedef struct sgrid {
    uint32_t wm, wo, wi, wr;  /* widths: masses, row starts, indices, rewards */
    uint32_t K, gb, gmax;     /* largest support; ground bits and its grid */
    uint64_t T;               /* successors in all */
    double S, tv;             /* the masses' sum per row; their worst TV error */
    double g_div, e_g;        /* the ground's divisor and error */
    double rmin, unit, e_r;   /* the rewards' grid and error */
    float g_coef, r_coef;
} sgrid;

/* Masses: largest remainder to exactly S per row; zero codes dropped. */
static int masses(mdpm_ctx *ctx, const mdpm_model *md, uint32_t N, uint32_t n, uint32_t *codes, frac_idx *fr,
                  sgrid *g)
{
    double S = g->wm == 4 ? 4294967295.0 : (double)((1u << (8 * g->wm)) - 1u), tv = 0;
    uint64_t T = 0;
    uint32_t K = 0;
    for (uint32_t p = 0; p < N; p++) {
        const double *row = md->P + (size_t)p * n;
        double used = 0;
        uint32_t k = 0;
        for (uint32_t t = 0; t < n; t++) {
            double x = row[t] * S, f = floor(x);
            codes[(size_t)p * n + t] = (uint32_t)f;
            used += f;
            if (row[t] > 0)
                fr[k++] = (frac_idx){x - f, t};
        }
        qsort(fr, k, sizeof *fr, frac_desc);
        for (uint32_t i = 0; used < S && i < k; i++, used += 1)
            codes[(size_t)p * n + fr[i].idx]++;
        double rtv = 0;
        uint32_t cnt = 0;
        for (uint32_t t = 0; t < n; t++) {
            uint32_t c = codes[(size_t)p * n + t];
            rtv += fabs(c / S - row[t]);
            cnt += c > 0;
        }
        tv = fmax(tv, rtv / 2);
        T += cnt;
        if (cnt > K)
            K = cnt;
    }
    if (T > 0xFFFFFFFFu) {
        mdpm__diag(ctx, "", 0, 0, "the model has too many transitions for the states store");
        return MDPM_ERR_LIMIT;
    }
    g->S = S;
    g->tv = tv;
    g->T = T;
    g->K = K;
    g->wo = width_for(T);
    g->wi = width_for(n - 1);
    return MDPM_OK;
}

/* Ground: integer hop counts (or any d0 on a grid 1/H) exactly, else
 * quantized at the precision's width. */
static void ground_grid(const mdpm_metric *mt, const double *d0, uint32_t n, uint32_t w, sgrid *g)
{
    uint32_t gb = 0, gmax = 1;
    double g_div = 1, e_g = 0, mn = INFINITY;
    if (mt->ground != MDPM_GROUND_ZERO_ONE) {
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t y = x + 1; y < n; y++)
                if (d0[(size_t)x * n + y] > 0)
                    mn = fmin(mn, d0[(size_t)x * n + y]);
        double H = isfinite(mn) ? nearbyint(1 / mn) : 1;
        int exact = H >= 1 && H <= 65535;
        for (uint32_t x = 0; exact && x < n; x++)
            for (uint32_t y = x + 1; y < n; y++) {
                double c = d0[(size_t)x * n + y] * H;
                if (fabs(c - nearbyint(c)) > 1e-9 * H)
                    exact = 0;
            }
        if (exact) {
            gmax = (uint32_t)H;
            for (gb = 1; ((uint64_t)1 << gb) - 1 < gmax; gb *= 2) {
            }
        } else {
            gb = 8 * w;
            gmax = gb == 32 ? 0xFFFFFFFFu : (1u << gb) - 1u;
            e_g = mt->ground_weight * 0.5 / gmax;
        }
        g_div = gmax;
    }
    float g_coef = (float)(mt->ground_weight / g_div);
    e_g += fabs((double)g_coef * g_div - mt->ground_weight); /* the coefficient's rounding */
    g->gb = gb;
    g->gmax = gmax;
    g->g_div = g_div;
    g->e_g = e_g;
    g->g_coef = g_coef;
}

/* Rewards: c_r (r - r_min) on a grid of the precision's width. */
static int reward_grid(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *md, uint32_t N, uint32_t w,
                       sgrid *g)
{
    uint32_t wr = 0;
    float r_coef = 0;
    double rmin = INFINITY, rmax = -INFINITY, e_r = 0, unit = 0;
    for (uint32_t p = 0; p < N; p++) {
        rmin = fmin(rmin, md->r[p]);
        rmax = fmax(rmax, md->r[p]);
    }
    if (mt->reward_weight > 0 && rmax > rmin) {
        wr = w;
        double Q = wr == 4 ? 4294967295.0 : (double)((1u << (8 * wr)) - 1u);
        unit = (rmax - rmin) / Q;
        r_coef = (float)(mt->reward_weight * unit);
        if (!(r_coef > 0) || !isfinite(r_coef)) {
            mdpm__diag(ctx, "", 0, 0, "rewards span %g: not representable in the states store", rmax - rmin);
            return MDPM_ERR_VALUE;
        }
        e_r = mt->reward_weight * unit + fabs((double)r_coef - mt->reward_weight * unit) * Q;
    }
    g->wr = wr;
    g->r_coef = r_coef;
    g->rmin = rmin;
    g->e_r = e_r;
    g->unit = unit;
    return MDPM_OK;
}

/* The five sections from the grids: ground, rewards, rows, successors,
 * masses. */
static int put_sections(mdpm_ctx *ctx, const mdpm_model *md, const double *d0, const uint32_t *codes,
                        uint32_t N, uint32_t n, const sgrid *g, states_enc *se)
{
    size_t ntri = (size_t)n * (n - 1) / 2;
    uint32_t gb = g->gb, gmax = g->gmax, wr = g->wr, wo = g->wo, wi = g->wi, wm = g->wm;
    se->len[0] = ((uint64_t)ntri * gb + 7) / 8;
    se->len[1] = (size_t)N * wr;
    se->len[2] = ((size_t)N + 1) * wo;
    se->len[3] = (size_t)g->T * wi;
    se->len[4] = (size_t)g->T * wm;
    for (int i = 0; i < 5; i++) {
        se->sec[i] = mdpm__alloc(ctx, se->len[i] ? se->len[i] : 1);
        if (!se->sec[i]) {
            mdpm__diag(ctx, "", 0, 0, "out of memory encoding the states store");
            return MDPM_ERR_NOMEM;
        }
        memset(se->sec[i], 0, se->len[i] ? se->len[i] : 1);
    }
    size_t k = 0;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++, k++) {
            double v = d0[(size_t)x * n + y] * gmax;
            uint32_t c = v <= 0 ? 0 : v >= gmax ? gmax : (uint32_t)nearbyint(v);
            if (gb >= 8)
                stw(se->sec[0] + k * (gb / 8), gb / 8, c);
            else if (gb)
                se->sec[0][k * gb / 8] |= (uint8_t)(c << (k * gb % 8));
        }
    for (uint32_t p = 0; wr && p < N; p++) {
        double Q = wr == 4 ? 4294967295.0 : (double)((1u << (8 * wr)) - 1u);
        double c = nearbyint((md->r[p] - g->rmin) / g->unit);
        stw(se->sec[1] + (size_t)p * wr, wr, (uint32_t)(c < 0 ? 0 : c > Q ? Q : c));
    }
    uint64_t t_at = 0;
    for (uint32_t p = 0; p < N; p++) {
        stw(se->sec[2] + (size_t)p * wo, wo, (uint32_t)t_at);
        for (uint32_t t = 0; t < n; t++) {
            uint32_t c = codes[(size_t)p * n + t];
            if (!c)
                continue;
            stw(se->sec[3] + t_at * wi, wi, t);
            stw(se->sec[4] + t_at * wm, wm, c);
            t_at++;
        }
    }
    stw(se->sec[2] + (size_t)N * wo, wo, (uint32_t)t_at);
    return MDPM_OK;
}

int mdpm__states_build(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_encode_opts *o, uint32_t w,
                        float ss, states_enc *se)
{
    const mdpm_model *md = o->model;
    uint32_t n = mt->n_states, na = mt->n_actions, N = n * na;
    int prec = o->precision, rc = MDPM_OK;
    memset(se, 0, sizeof *se);
    if (!md || md->n_states != n || md->n_actions != na) {
        mdpm__diag(ctx, "", 0, 0, "the states store needs the compiled model (%s)",
                   md ? "its counts differ from the metric's" : "none given");
        return MDPM_ERR_INVAL;
    }
    if (mt->ground == MDPM_GROUND_FILE && !o->ground_matrix) {
        mdpm__diag(ctx, "", 0, 0, "the states store of a metric with a user ground distance needs that ground matrix");
        return MDPM_ERR_INVAL;
    }
    size_t ntri = (size_t)n * (n - 1) / 2;
    double *d0 = mdpm__alloc(ctx, (size_t)n * n * sizeof *d0);
    frac_idx *fr = mdpm__alloc(ctx, (size_t)n * sizeof *fr);
    uint32_t *codes = mdpm__alloc(ctx, (size_t)N * n * sizeof *codes); /* mass codes, dense */
    if (!d0 || !fr || !codes) {
        rc = MDPM_ERR_NOMEM;
        mdpm__diag(ctx, "", 0, 0, "out of memory encoding the states store");
        goto out;
    }
    if (mt->ground == MDPM_GROUND_FILE)
        memcpy(d0, o->ground_matrix, (size_t)n * n * sizeof *d0);
    else if ((rc = mdpm_ground_compute(ctx, md, mt->ground, d0)))
        goto out;

    sgrid g = {0};
    g.wm = w;
    if ((rc = masses(ctx, md, N, n, codes, fr, &g)))
        goto out;
    ground_grid(mt, d0, n, w, &g);
    if ((rc = reward_grid(ctx, mt, md, N, w, &g)))
        goto out;

    /* The Kantorovich term. */
    double dmax = 0;
    for (size_t k = 0; k < ntri; k++)
        dmax = fmax(dmax, mt->d[k]);
    double e_d = stored_error(mt->d, ntri, prec, ss), unit_d, lim = (double)(0x7FFFFFFFu / (4u * g.K + 2u));
    float code_mul = 0, k_coef;
    if (prec == MDPM_PREC_F32) {
        code_mul = dmax > 0 ? (float)(0.5 * lim / dmax) : 1.0f;
        unit_d = 1.0 / code_mul;
        e_d += 0.5 * unit_d; /* the solver's integer costs */
    } else {
        unit_d = ss;
    }
    double k_exact = mt->gamma * unit_d / g.S;
    k_coef = (float)k_exact;
    /* the K term is at most gamma (dmax + e_d); its coefficient's rounding */
    double e_k = mt->gamma * (e_d + 2 * dmax * g.tv) +
                 (k_exact > 0 ? fabs((double)k_coef - k_exact) / k_exact * mt->gamma * (dmax + e_d) : 0);
    double d_error = e_k + g.e_g + g.e_r;

    if ((rc = put_sections(ctx, md, d0, codes, N, n, &g, se)))
        goto out;

    uint8_t *q = se->par;
    st32(q + MDPM_PAR_MAX_SUPPORT, g.K);
    st32(q + MDPM_PAR_SUCCESSORS, (uint32_t)g.T);
    st32(q + MDPM_PAR_GROUND_MAX, g.gmax);
    q[MDPM_PAR_W_ROWS] = (uint8_t)g.wo;
    q[MDPM_PAR_W_INDEX] = (uint8_t)g.wi;
    q[MDPM_PAR_W_MASS] = (uint8_t)g.wm;
    q[MDPM_PAR_W_REWARD] = (uint8_t)g.wr;
    q[MDPM_PAR_GROUND_BITS] = (uint8_t)g.gb;
    stf32(q + MDPM_PAR_K_COEF, k_coef);
    stf32(q + MDPM_PAR_CODE_MUL, code_mul);
    stf32(q + MDPM_PAR_G_COEF, g.g_coef);
    stf32(q + MDPM_PAR_R_COEF, g.r_coef);
    stf64(q + MDPM_PAR_PROB_TV, g.tv);
    stf64(q + MDPM_PAR_D_ERROR, d_error);
out:
    mdpm__free(ctx, d0, (size_t)n * n * sizeof *d0);
    mdpm__free(ctx, fr, (size_t)n * sizeof *fr);
    mdpm__free(ctx, codes, (size_t)N * n * sizeof *codes);
    if (rc)
        states_free(ctx, se);
    return rc;
}
