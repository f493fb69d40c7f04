/* SPDX-License-Identifier: MIT */
/*
 * file.c -- encoding a compiled metric as a file image
 * (formats/mdpm-metric.md), the atomic write that puts it on disk, a
 * pairs-store file written in pieces (mdpm_writer_*, mdpm_part.h: the same
 * layout, header and bytes as the encoder), and reading a whole file as
 * bytes (through the text readers' reader, scan.c).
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

#include "scan.h"
#include "mdpm/mdpm_part.h"

static void st16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void st32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void st64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void stf32(uint8_t *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    st32(p, u);
}

static void stf64(uint8_t *p, double f)
{
    uint64_t u;
    memcpy(&u, &f, 8);
    st64(p, u);
}

static size_t pad8(size_t v) { return (v + 7u) & ~(size_t)7u; }

/* Smallest binary32 scale with scale * qmax >= mx (the largest value, or
 * 0), so nothing clips. */
static float scale_for(double mx, uint32_t qmax)
{
    if (mx <= 0.0)
        return 0.0f;
    float s = (float)(mx / qmax);
    while ((double)s * qmax < mx)
        s = nextafterf(s, INFINITY);
    return s;
}

static double max_of(const double *v, size_t n)
{
    double mx = 0.0;
    for (size_t i = 0; i < n; i++)
        mx = fmax(mx, v[i]);
    return mx;
}

static void put_values(uint8_t *dst, const double *v, size_t n, int prec, float scale)
{
    for (size_t i = 0; i < n; i++) {
        if (prec == MDPM_PREC_F32) {
            stf32(dst + 4 * i, (float)v[i]);
            continue;
        }
        uint32_t qmax = prec == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX;
        double q = scale > 0 ? nearbyint(v[i] / scale) : 0.0;
        uint32_t qi = q <= 0 ? 0u : q >= qmax ? qmax : (uint32_t)q;
        if (prec == MDPM_PREC_U16)
            st16(dst + 2 * i, qi);
        else
            dst[i] = (uint8_t)qi;
    }
}

/* Name table: the model's names, or decimal indices where it gave a count. */
static size_t names_len(char **names, uint32_t k)
{
    size_t len = 0;
    char buf[16];
    for (uint32_t i = 0; i < k; i++)
        len += (names ? strlen(names[i]) : (size_t)snprintf(buf, sizeof buf, "%u", (unsigned)i)) + 1;
    return len;
}

static void put_names(uint8_t *dst, char **names, uint32_t k)
{
    for (uint32_t i = 0; i < k; i++) {
        if (names) {
            size_t l = strlen(names[i]);
            memcpy(dst, names[i], l + 1);
            dst += l + 1;
        } else {
            dst += snprintf((char *)dst, 16, "%u", (unsigned)i) + 1;
        }
    }
}

/* ------------------------------------------------------------ states store */

/* What the states store holds besides d*, computed from the model. */
typedef struct states_enc {
    uint8_t par[MDPM_PARAMS_BYTES];
    uint8_t *sec[5];  /* ground, rewards, rows, successors, masses */
    size_t len[5];
} states_enc;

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

static void states_free(mdpm_ctx *ctx, states_enc *se)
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
static int states_build(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_encode_opts *o, uint32_t w,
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

    /* Masses: largest remainder to exactly S per row; zero codes dropped. */
    uint32_t wm = w;
    double S = wm == 4 ? 4294967295.0 : (double)((1u << (8 * wm)) - 1u), tv = 0;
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
        rc = MDPM_ERR_LIMIT;
        mdpm__diag(ctx, "", 0, 0, "the model has too many transitions for the states store");
        goto out;
    }
    uint32_t wo = width_for(T), wi = width_for(n - 1);

    /* Ground: integer hop counts (or any d0 on a grid 1/H) exactly, else
     * quantized at the precision's width. */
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

    /* Rewards: c_r (r - r_min) on a grid of the precision's width. */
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
            rc = MDPM_ERR_VALUE;
            mdpm__diag(ctx, "", 0, 0, "rewards span %g: not representable in the states store", rmax - rmin);
            goto out;
        }
        e_r = mt->reward_weight * unit + fabs((double)r_coef - mt->reward_weight * unit) * Q;
    }

    /* The Kantorovich term. */
    double dmax = 0;
    for (size_t k = 0; k < ntri; k++)
        dmax = fmax(dmax, mt->d[k]);
    double e_d = stored_error(mt->d, ntri, prec, ss), unit_d, lim = (double)(0x7FFFFFFFu / (4u * K + 2u));
    float code_mul = 0, k_coef;
    if (prec == MDPM_PREC_F32) {
        code_mul = dmax > 0 ? (float)(0.5 * lim / dmax) : 1.0f;
        unit_d = 1.0 / code_mul;
        e_d += 0.5 * unit_d; /* the solver's integer costs */
    } else {
        unit_d = ss;
    }
    double k_exact = mt->gamma * unit_d / S;
    k_coef = (float)k_exact;
    /* the K term is at most gamma (dmax + e_d); its coefficient's rounding */
    double e_k = mt->gamma * (e_d + 2 * dmax * tv) +
                 (k_exact > 0 ? fabs((double)k_coef - k_exact) / k_exact * mt->gamma * (dmax + e_d) : 0);
    double d_error = e_k + e_g + e_r;

    /* Sections. */
    se->len[0] = ((uint64_t)ntri * gb + 7) / 8;
    se->len[1] = (size_t)N * wr;
    se->len[2] = ((size_t)N + 1) * wo;
    se->len[3] = (size_t)T * wi;
    se->len[4] = (size_t)T * wm;
    for (int i = 0; i < 5; i++) {
        se->sec[i] = mdpm__alloc(ctx, se->len[i] ? se->len[i] : 1);
        if (!se->sec[i]) {
            rc = MDPM_ERR_NOMEM;
            mdpm__diag(ctx, "", 0, 0, "out of memory encoding the states store");
            goto out;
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
        double c = nearbyint((md->r[p] - rmin) / unit);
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

    uint8_t *q = se->par;
    st32(q + MDPM_PAR_MAX_SUPPORT, K);
    st32(q + MDPM_PAR_SUCCESSORS, (uint32_t)T);
    st32(q + MDPM_PAR_GROUND_MAX, gmax);
    q[MDPM_PAR_W_ROWS] = (uint8_t)wo;
    q[MDPM_PAR_W_INDEX] = (uint8_t)wi;
    q[MDPM_PAR_W_MASS] = (uint8_t)wm;
    q[MDPM_PAR_W_REWARD] = (uint8_t)wr;
    q[MDPM_PAR_GROUND_BITS] = (uint8_t)gb;
    stf32(q + MDPM_PAR_K_COEF, k_coef);
    stf32(q + MDPM_PAR_CODE_MUL, code_mul);
    stf32(q + MDPM_PAR_G_COEF, g_coef);
    stf32(q + MDPM_PAR_R_COEF, r_coef);
    stf64(q + MDPM_PAR_PROB_TV, tv);
    stf64(q + MDPM_PAR_D_ERROR, d_error);
out:
    mdpm__free(ctx, d0, (size_t)n * n * sizeof *d0);
    mdpm__free(ctx, fr, (size_t)n * sizeof *fr);
    mdpm__free(ctx, codes, (size_t)N * n * sizeof *codes);
    if (rc)
        states_free(ctx, se);
    return rc;
}

void mdpm_encode_opts_default(mdpm_encode_opts *o)
{
    memset(o, 0, sizeof *o);
    o->precision = MDPM_PREC_U16;
    o->store = MDPM_STORE_PAIRS;
}

int mdpm_metric_encode(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names,
                       int precision, uint8_t **buf, size_t *len)
{
    mdpm_encode_opts o;
    mdpm_encode_opts_default(&o);
    o.precision = precision;
    o.names = names;
    return mdpm_metric_encode_opts(ctx, mt, &o, buf, len);
}

/* Where everything goes in a file of either store. */
typedef struct layout {
    uint32_t w;                 /* bytes per value */
    int states, with_names;
    size_t snl, anl;            /* name table lengths */
    uint64_t ns, np;            /* values of d and of D (0 in a states store) */
    uint32_t hdr, nsec;
    uint64_t offs[MDPM_SECTION_COUNT_STATES], lens[MDPM_SECTION_COUNT_STATES], total;
} layout;

/* The counts of a file: everything but where the sections go. */
static int layout_counts(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names, int precision,
                         int store, layout *L)
{
    memset(L, 0, sizeof *L);
    L->w = precision == MDPM_PREC_F32 ? 4 : precision == MDPM_PREC_U16 ? 2 : precision == MDPM_PREC_U8 ? 1 : 0;
    if (!L->w) {
        mdpm__diag(ctx, "", 0, 0, "unknown precision %d", precision);
        return MDPM_ERR_INVAL;
    }
    L->states = store == MDPM_STORE_STATES;
    if (store != MDPM_STORE_PAIRS && !L->states) {
        mdpm__diag(ctx, "", 0, 0, "unknown store %d", store);
        return MDPM_ERR_INVAL;
    }
    uint32_t n = mt->n_states, na = mt->n_actions;
    uint64_t N = (uint64_t)n * na;
    L->ns = (uint64_t)n * (n - 1) / 2, L->np = L->states ? 0 : N * (N - 1) / 2;
    L->with_names = names && (names->state_names || names->action_names);
    if (names && (names->n_states != n || names->n_actions != na))
        return MDPM_ERR_INVAL;
    L->snl = L->with_names ? names_len(names->state_names, n) : 0;
    L->anl = L->with_names ? names_len(names->action_names, na) : 0;
    L->hdr = L->states ? MDPM_HEADER_BYTES_STATES : MDPM_HEADER_BYTES_V1;
    L->nsec = L->states ? MDPM_SECTION_COUNT_STATES : MDPM_SECTION_COUNT;
    if (L->states && N > 0xFFFFFFFEu) {
        mdpm__diag(ctx, "", 0, 0, "%llu state-action pairs: too many for the format", (unsigned long long)N);
        return MDPM_ERR_LIMIT;
    }
    return MDPM_OK;
}

/* The sections' offsets and the file's size (se: the states store's
 * sections, NULL for a pairs store). */
static int layout_place(mdpm_ctx *ctx, layout *L, const states_enc *se)
{
    L->lens[0] = L->ns * L->w;
    L->lens[1] = L->np * L->w;
    L->lens[2] = L->snl;
    L->lens[3] = L->anl;
    if (L->states) {
        L->lens[4] = MDPM_PARAMS_BYTES;
        for (int i = 0; i < 5; i++)
            L->lens[5 + i] = se->len[i];
    }
    L->total = L->hdr;
    for (uint32_t i = 0; i < L->nsec; i++) {
        L->offs[i] = L->total;
        L->total += pad8(L->lens[i]);
    }
    if (L->total > 0xFFFFFFFFu) {
        mdpm__diag(ctx, "", 0, 0,
                   "metric file would be %llu bytes, over the format's 4 GiB limit; "
                   "try a lower --precision%s",
                   (unsigned long long)L->total, L->states ? "" : " or --store states");
        return MDPM_ERR_LIMIT;
    }
    return MDPM_OK;
}

/* Never write a file the reader would refuse: every value finite, >= 0 ... */
static int check_values(mdpm_ctx *ctx, const double *v, size_t k)
{
    for (size_t i = 0; i < k; i++)
        if (!(v[i] >= 0) || !isfinite(v[i])) {
            mdpm__diag(ctx, "", 0, 0, "metric value %g is not a finite non-negative number", v[i]);
            return MDPM_ERR_VALUE;
        }
    return MDPM_OK;
}

/* ... and representable (f32), or quantizable with a finite float scale. */
static int check_max(mdpm_ctx *ctx, double mx, int precision)
{
    double limit = precision == MDPM_PREC_F32 ? 3.4028234663852886e38
                   : precision == MDPM_PREC_U16 ? 5.1923755e33 * 65535.0 * (1 - 1e-7)
                                                : 1.3344406e36 * 255.0 * (1 - 1e-7);
    if (mx > limit) {
        mdpm__diag(ctx, "", 0, 0, "distances up to %g do not fit the %s format (rewards too large?)",
                   mx, precision == MDPM_PREC_F32 ? "f32" : precision == MDPM_PREC_U16 ? "u16" : "u8");
        return MDPM_ERR_VALUE;
    }
    return MDPM_OK;
}

static uint32_t qmax_of(int precision) { return precision == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX; }

/* The header and section table into p (L->hdr bytes, zeroed; the CRC is
 * left to the caller). */
static void put_head(uint8_t *p, const mdpm_metric *mt, const layout *L, int precision, float ss, float ps)
{
    uint32_t flags = (L->with_names ? MDPM_FLAG_HAS_NAMES : 0) |
                     (mt->bound_valid ? MDPM_FLAG_BOUND_VALID : 0) |
                     (mt->converged ? MDPM_FLAG_CONVERGED : 0) | (L->states ? MDPM_FLAG_STATES : 0) |
                     (mt->policy_iteration ? MDPM_FLAG_POLICY_ITERATION : 0);

    memcpy(p + MDPM_OFF_MAGIC, MDPM_MAGIC_BYTES, MDPM_MAGIC_LEN);
    st16(p + MDPM_OFF_MAJOR, MDPM_FORMAT_MAJOR);
    st16(p + MDPM_OFF_MINOR, L->states || mt->policy_iteration ? MDPM_FORMAT_MINOR_STATES
                                                                 : MDPM_FORMAT_MINOR_PAIRS);
    st32(p + MDPM_OFF_HEADER_BYTES, L->hdr);
    st32(p + MDPM_OFF_ENDIAN_TAG, MDPM_ENDIAN_TAG);
    st32(p + MDPM_OFF_FLOAT_TAG, MDPM_FLOAT_TAG_BITS);
    st32(p + MDPM_OFF_FILE_BYTES, (uint32_t)L->total);
    st32(p + MDPM_OFF_N_STATES, mt->n_states);
    st32(p + MDPM_OFF_N_ACTIONS, mt->n_actions);
    st32(p + MDPM_OFF_PRECISION, (uint32_t)precision);
    st32(p + MDPM_OFF_FLAGS, flags);
    st32(p + MDPM_OFF_GROUND_KIND, (uint32_t)mt->ground);
    st32(p + MDPM_OFF_ITERATIONS, mt->iterations);
    st64(p + MDPM_OFF_MODEL_HASH, mt->model_hash);
    stf64(p + MDPM_OFF_GAMMA, mt->gamma);
    stf64(p + MDPM_OFF_GROUND_WEIGHT, mt->ground_weight);
    stf64(p + MDPM_OFF_REWARD_WEIGHT, mt->reward_weight);
    stf64(p + MDPM_OFF_TOL, mt->tol);
    stf64(p + MDPM_OFF_LAST_CHANGE, mt->last_change);
    stf64(p + MDPM_OFF_BOUND, mt->bound);
    stf32(p + MDPM_OFF_STATE_SCALE, ss);
    stf32(p + MDPM_OFF_PAIR_SCALE, ps);
    for (uint32_t i = 0; i < L->nsec; i++) {
        uint8_t *e = p + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        st32(e + MDPM_SEC_KIND, i + 1);
        st32(e + MDPM_SEC_OFFSET, L->lens[i] ? (uint32_t)L->offs[i] : 0u);
        st32(e + MDPM_SEC_LENGTH, (uint32_t)L->lens[i]);
    }
}

/* The name tables into p, the start of the state-name section (zeroed). */
static void put_name_tables(uint8_t *p, const layout *L, const mdpm_model *names)
{
    if (L->with_names) {
        put_names(p, names->state_names, names->n_states);
        put_names(p + (L->offs[3] - L->offs[2]), names->action_names, names->n_actions);
    }
}

/* CRC-32 of [0, 28) ++ [32, len) of a file image's first len bytes. */
static uint32_t head_crc(const uint8_t *p, size_t len)
{
    uint32_t crc = mdpm_crc32(0, p, MDPM_OFF_CRC32);
    return mdpm_crc32(crc, p + MDPM_OFF_CRC32 + 4, len - (MDPM_OFF_CRC32 + 4));
}

int mdpm_metric_encode_opts(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_encode_opts *o,
                            uint8_t **buf, size_t *len)
{
    int precision = o->precision;
    layout L;
    int rc = layout_counts(ctx, mt, o->names, precision, o->store, &L);
    if (rc || (rc = check_values(ctx, mt->d, (size_t)L.ns)) || (rc = check_values(ctx, mt->D, (size_t)L.np)) ||
        (rc = check_max(ctx, fmax(max_of(mt->d, (size_t)L.ns), max_of(mt->D, (size_t)L.np)), precision)))
        return rc;
    float ss = 1.0f, ps = 1.0f;
    if (precision != MDPM_PREC_F32) {
        ss = scale_for(max_of(mt->d, (size_t)L.ns), qmax_of(precision));
        ps = L.states ? 0.0f : scale_for(max_of(mt->D, (size_t)L.np), qmax_of(precision));
    }
    states_enc se;
    memset(&se, 0, sizeof se);
    if (L.states && (rc = states_build(ctx, mt, o, L.w, ss, &se)))
        return rc;
    if ((rc = layout_place(ctx, &L, &se))) {
        states_free(ctx, &se);
        return rc;
    }
    uint8_t *p = mdpm__alloc(ctx, (size_t)L.total);
    if (!p) {
        mdpm__diag(ctx, "", 0, 0, "out of memory encoding %llu bytes", (unsigned long long)L.total);
        states_free(ctx, &se);
        return MDPM_ERR_NOMEM;
    }
    memset(p, 0, (size_t)L.total);
    put_head(p, mt, &L, precision, ss, ps);
    put_values(p + L.offs[0], mt->d, (size_t)L.ns, precision, ss);
    put_values(p + L.offs[1], mt->D, (size_t)L.np, precision, ps);
    put_name_tables(p + L.offs[2], &L, o->names);
    if (L.states) {
        memcpy(p + L.offs[4], se.par, MDPM_PARAMS_BYTES);
        for (int i = 0; i < 5; i++)
            if (se.len[i])
                memcpy(p + L.offs[5 + i], se.sec[i], se.len[i]);
        states_free(ctx, &se);
    }
    st32(p + MDPM_OFF_CRC32, head_crc(p, (size_t)L.total));
    *buf = p;
    *len = (size_t)L.total;
    return MDPM_OK;
}

void mdpm_buffer_free(mdpm_ctx *ctx, void *buf, size_t len) { mdpm__free(ctx, buf, len); }

static int write_all(int fd, const uint8_t *p, size_t len)
{
    while (len) {
        ssize_t k = write(fd, p, len);
        if (k < 0) {
            if (errno == EINTR)
                continue;
            return -1;
        }
        p += k;
        len -= (size_t)k;
    }
    return 0;
}

/* A temporary file beside path, for an atomic replace: its name in *tmp
 * (free with mdpm__free(ctx, *tmp, strlen(path) + 16)) and its descriptor. */
static int tmp_beside(mdpm_ctx *ctx, const char *path, char **tmp, int *fd)
{
    size_t pl = strlen(path);
    *tmp = mdpm__alloc(ctx, pl + 16);
    if (!*tmp)
        return MDPM_ERR_NOMEM;
    memcpy(*tmp, path, pl);
    memcpy(*tmp + pl, ".tmp-XXXXXX", 12);
    *fd = mkstemp(*tmp);
    if (*fd < 0) {
        mdpm__diag(ctx, path, 0, 0, "cannot create a temporary file beside it: %s", strerror(errno));
        mdpm__free(ctx, *tmp, pl + 16);
        *tmp = NULL;
        return MDPM_ERR_IO;
    }
    return MDPM_OK;
}

/* Make the complete temporary file tmp (descriptor fd; ok: nothing failed
 * on it yet, else errno) the file at path, or remove it; closes fd and
 * frees tmp. */
static int tmp_commit(mdpm_ctx *ctx, const char *path, char *tmp, int fd, int ok, const char *what)
{
    if (ok) {
        what = "fchmod";
        ok = fchmod(fd, 0644) == 0;
    }
    if (ok) {
        what = "fsync";
        ok = fsync(fd) == 0 || errno == EINVAL; /* EINVAL: special files (e.g. pipes) */
    }
    int err = errno;
    if (close(fd) != 0 && ok) {
        ok = 0;
        err = errno;
        what = "close";
    }
    if (ok) {
        what = "rename";
        ok = rename(tmp, path) == 0;
        err = errno;
    }
    if (!ok) {
        unlink(tmp);
        mdpm__diag(ctx, path, 0, 0, "%s failed: %s (nothing was written)", what, strerror(err));
    }
    mdpm__free(ctx, tmp, strlen(path) + 16);
    return ok ? MDPM_OK : MDPM_ERR_IO;
}

/* Standard output ("-"), or a device or FIFO (say /dev/null, /dev/full),
 * which is written in place: renaming a temporary over it would replace
 * the device node with a regular file. */
static int in_place(const char *path)
{
    struct stat st;
    return strcmp(path, "-") == 0 || (stat(path, &st) == 0 && !S_ISREG(st.st_mode));
}

static int write_in_place(mdpm_ctx *ctx, const char *path, const void *buf, size_t len)
{
    if (strcmp(path, "-") == 0) {
        if (write_all(1, buf, len)) {
            mdpm__diag(ctx, "<stdout>", 0, 0, "write failed: %s", strerror(errno));
            return MDPM_ERR_IO;
        }
        return MDPM_OK;
    }
    int fd = open(path, O_WRONLY | O_TRUNC);
    int ok = fd >= 0 && write_all(fd, buf, len) == 0;
    int err = errno;
    if (fd >= 0 && close(fd) != 0 && ok) {
        ok = 0;
        err = errno;
    }
    if (!ok) {
        mdpm__diag(ctx, path, 0, 0, "write failed: %s", strerror(err));
        return MDPM_ERR_IO;
    }
    return MDPM_OK;
}

int mdpm_write_atomic(mdpm_ctx *ctx, const char *path, const void *buf, size_t len)
{
    if (in_place(path))
        return write_in_place(ctx, path, buf, len);
    char *tmp;
    int fd, rc = tmp_beside(ctx, path, &tmp, &fd);
    if (rc)
        return rc;
    return tmp_commit(ctx, path, tmp, fd, write_all(fd, buf, len) == 0, "write");
}

/* ------------------------------------------------- a file written in pieces */

struct mdpm_writer {
    mdpm_ctx *ctx;
    const char *path;
    layout L;
    int precision, fd, ok;
    float ps;
    double pairs_max;
    char *tmp;             /* the temporary beside path; NULL: a spool */
    uint64_t left;         /* values of D still to come */
    uint32_t crc;
    uint8_t *names;        /* the name sections, written at commit */
    uint8_t buf[65536];
};

static void wr_bytes(mdpm_writer *w, const uint8_t *p, size_t len)
{
    w->crc = mdpm_crc32(w->crc, p, len);
    if (w->ok && write_all(w->fd, p, len))
        w->ok = 0;
}

static int wr_fail(mdpm_writer *w, const char *what)
{
    mdpm__diag(w->ctx, w->path, 0, 0, "%s failed: %s (nothing was written)", what, strerror(errno));
    return MDPM_ERR_IO;
}

int mdpm_writer_open(mdpm_ctx *ctx, const char *path, const mdpm_metric *mt, const mdpm_model *names,
                     int precision, double pairs_max, mdpm_writer **out)
{
    *out = NULL;
    layout L;
    int rc = layout_counts(ctx, mt, names, precision, MDPM_STORE_PAIRS, &L);
    /* the encoder's checks, in its order */
    if (rc || (rc = check_values(ctx, mt->d, (size_t)L.ns)) || (rc = check_values(ctx, &pairs_max, 1)) ||
        (rc = check_max(ctx, fmax(max_of(mt->d, (size_t)L.ns), pairs_max), precision)) ||
        (rc = layout_place(ctx, &L, NULL)))
        return rc;
    mdpm_writer *w = mdpm__alloc(ctx, sizeof *w);
    size_t hl = (size_t)L.offs[1], nl = (size_t)(L.total - L.offs[2]);
    uint8_t *head = mdpm__alloc(ctx, hl);
    if (w)
        w->names = mdpm__alloc(ctx, nl ? nl : 1);
    if (!w || !head || !w->names) {
        if (w)
            mdpm__free(ctx, w->names, nl ? nl : 1);
        mdpm__free(ctx, w, sizeof *w);
        mdpm__free(ctx, head, hl);
        mdpm__diag(ctx, "", 0, 0, "out of memory for the file's header");
        return MDPM_ERR_NOMEM;
    }
    w->ctx = ctx, w->path = path, w->L = L, w->precision = precision, w->ok = 1;
    w->pairs_max = pairs_max, w->left = L.np, w->crc = 0, w->tmp = NULL, w->fd = -1;
    memset(head, 0, hl);
    memset(w->names, 0, nl ? nl : 1);
    float ss = 1.0f;
    w->ps = 1.0f;
    if (precision != MDPM_PREC_F32) {
        ss = scale_for(max_of(mt->d, (size_t)L.ns), qmax_of(precision));
        w->ps = scale_for(pairs_max, qmax_of(precision));
    }
    put_head(head, mt, &L, precision, ss, w->ps);
    put_values(head + L.offs[0], mt->d, (size_t)L.ns, precision, ss);
    put_name_tables(w->names, &L, names);
    if (in_place(path)) {
        /* the CRC precedes D: spool to an unlinked file, copied at commit */
        const char *dir = getenv("TMPDIR");
        char tpl[4096];
        snprintf(tpl, sizeof tpl, "%s/mdpm-spool-XXXXXX", dir && *dir ? dir : "/tmp");
        w->fd = mkstemp(tpl);
        if (w->fd >= 0)
            unlink(tpl);
        else
            rc = wr_fail(w, "creating a spool file");
    } else {
        rc = tmp_beside(ctx, path, &w->tmp, &w->fd);
    }
    if (rc == MDPM_OK) {
        w->crc = mdpm_crc32(0, head, MDPM_OFF_CRC32);
        if (w->ok && write_all(w->fd, head, MDPM_OFF_CRC32 + 4))
            w->ok = 0;
        wr_bytes(w, head + MDPM_OFF_CRC32 + 4, hl - (MDPM_OFF_CRC32 + 4));
        if (!w->ok)
            rc = wr_fail(w, "write");
    }
    mdpm__free(ctx, head, hl);
    if (rc) {
        mdpm_writer_abort(w);
        return rc;
    }
    *out = w;
    return MDPM_OK;
}

int mdpm_writer_pairs(mdpm_writer *w, const double *v, size_t count)
{
    if (count > w->left) {
        mdpm__diag(w->ctx, w->path, 0, 0, "more pair values than the file holds");
        return MDPM_ERR_INVAL;
    }
    int rc = check_values(w->ctx, v, count);
    if (rc)
        return rc;
    size_t per = sizeof w->buf / w->L.w;
    for (size_t at = 0; at < count; at += per) {
        size_t k = count - at < per ? count - at : per;
        for (size_t i = 0; i < k; i++)
            if (v[at + i] > w->pairs_max) {
                mdpm__diag(w->ctx, w->path, 0, 0, "pair value %g above the stated maximum %g", v[at + i],
                           w->pairs_max);
                return MDPM_ERR_VALUE;
            }
        put_values(w->buf, v + at, k, w->precision, w->ps);
        wr_bytes(w, w->buf, k * w->L.w);
    }
    w->left -= count;
    return w->ok ? MDPM_OK : wr_fail(w, "write");
}

int mdpm_writer_commit(mdpm_writer *w)
{
    mdpm_ctx *ctx = w->ctx;
    int rc = MDPM_OK;
    if (w->left) {
        mdpm__diag(ctx, w->path, 0, 0, "%llu pair values missing", (unsigned long long)w->left);
        rc = MDPM_ERR_INVAL;
    }
    if (rc == MDPM_OK) {
        static const uint8_t zero[8];
        wr_bytes(w, zero, (size_t)(pad8(w->L.lens[1]) - w->L.lens[1]));
        wr_bytes(w, w->names, (size_t)(w->L.total - w->L.offs[2]));
        uint8_t crc[4];
        st32(crc, w->crc);
        if (w->ok && pwrite(w->fd, crc, 4, MDPM_OFF_CRC32) != 4)
            w->ok = 0;
        if (!w->ok)
            rc = wr_fail(w, "write");
    }
    if (rc == MDPM_OK && w->tmp) {
        rc = tmp_commit(ctx, w->path, w->tmp, w->fd, 1, "write");
        w->tmp = NULL, w->fd = -1;
    } else if (rc == MDPM_OK) { /* the spool, copied in place */
        int fd = strcmp(w->path, "-") == 0 ? 1 : open(w->path, O_WRONLY | O_TRUNC);
        off_t at = 0;
        ssize_t k = 0;
        if (fd < 0)
            rc = wr_fail(w, "open");
        while (rc == MDPM_OK && (k = pread(w->fd, w->buf, sizeof w->buf, at)) > 0) {
            if (write_all(fd, w->buf, (size_t)k))
                rc = wr_fail(w, "write");
            at += k;
        }
        if (rc == MDPM_OK && k < 0)
            rc = wr_fail(w, "reading the spool");
        if (fd > 1 && close(fd) != 0 && rc == MDPM_OK)
            rc = wr_fail(w, "close");
    }
    mdpm_writer_abort(w);
    return rc;
}

void mdpm_writer_abort(mdpm_writer *w)
{
    if (!w)
        return;
    mdpm_ctx *ctx = w->ctx;
    if (w->fd >= 0)
        close(w->fd);
    if (w->tmp) {
        unlink(w->tmp);
        mdpm__free(ctx, w->tmp, strlen(w->path) + 16);
    }
    mdpm__free(ctx, w->names, w->L.total - w->L.offs[2] ? (size_t)(w->L.total - w->L.offs[2]) : 1);
    mdpm__free(ctx, w, sizeof *w);
}

int mdpm_read_file(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len)
{
    char *text;
    size_t n, cap;
    int rc = mdpm__read_text(ctx, path, path, &text, &n, &cap);
    if (rc)
        return rc;
    /* Shrink to the exact size so callers can free with (buf, len). */
    uint8_t *q = mdpm__alloc(ctx, n ? n : 1);
    if (!q) {
        mdpm__free(ctx, text, cap);
        mdpm__diag(ctx, path, 0, 0, "out of memory reading the file");
        return MDPM_ERR_NOMEM;
    }
    memcpy(q, text, n);
    mdpm__free(ctx, text, cap);
    *buf = q;
    *len = n;
    return MDPM_OK;
}
