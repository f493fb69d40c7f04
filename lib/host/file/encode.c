/* SPDX-License-Identifier: MIT */
/*
 * encode.c -- encoding a compiled metric as a file image
 * (formats/mdpm-metric.md): the values, the names, the layout and header
 * of either store (file_int.h lists the other files).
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

/* Smallest binary32 scale with scale * qmax >= mx (the largest value, or
 * 0), so nothing clips. */
float mdpm__scale_for(double mx, uint32_t qmax)
{
    if (mx <= 0.0)
        return 0.0f;
    float s = (float)(mx / qmax);
    while ((double)s * qmax < mx)
        s = nextafterf(s, INFINITY);
    return s;
}

double mdpm__max_of(const double *v, size_t n)
{
    double mx = 0.0;
    for (size_t i = 0; i < n; i++)
        mx = fmax(mx, v[i]);
    return mx;
}

void mdpm__put_values(uint8_t *dst, const double *v, size_t n, int prec, float scale)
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
size_t mdpm__names_len(char **names, uint32_t k)
{
    size_t len = 0;
    char buf[16];
    for (uint32_t i = 0; i < k; i++)
        len += (names ? strlen(names[i]) : (size_t)snprintf(buf, sizeof buf, "%u", (unsigned)i)) + 1;
    return len;
}

void mdpm__put_names(uint8_t *dst, char **names, uint32_t k)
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



/* The counts of a file: everything but where the sections go. */
int mdpm__layout_counts(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names, int precision,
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
int mdpm__layout_place(mdpm_ctx *ctx, layout *L, const states_enc *se)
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
int mdpm__check_values(mdpm_ctx *ctx, const double *v, size_t k)
{
    for (size_t i = 0; i < k; i++)
        if (!(v[i] >= 0) || !isfinite(v[i])) {
            mdpm__diag(ctx, "", 0, 0, "metric value %g is not a finite non-negative number", v[i]);
            return MDPM_ERR_VALUE;
        }
    return MDPM_OK;
}

/* ... and representable (f32), or quantizable with a finite float scale. */
int mdpm__check_max(mdpm_ctx *ctx, double mx, int precision)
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


/* The header and section table into p (L->hdr bytes, zeroed; the CRC is
 * left to the caller). */
void mdpm__put_head(uint8_t *p, const mdpm_metric *mt, const layout *L, int precision, float ss, float ps)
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
void mdpm__put_name_tables(uint8_t *p, const layout *L, const mdpm_model *names)
{
    if (L->with_names) {
        put_names(p, names->state_names, names->n_states);
        put_names(p + (L->offs[3] - L->offs[2]), names->action_names, names->n_actions);
    }
}

/* CRC-32 of [0, 28) ++ [32, len) of a file image's first len bytes. */
uint32_t mdpm__head_crc(const uint8_t *p, size_t len)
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
