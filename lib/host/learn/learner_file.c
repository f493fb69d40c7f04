/* SPDX-License-Identifier: MIT */
/*
 * learner_file.c -- the learner section of a metric file
 * (formats/mdpm-metric.md, format 1.2): appended to a file's bytes
 * (mdpm_learner_attach(), mdpm_learner_add()) and read back
 * (mdpm_learner_read(), mdpm_learner_row_for()).  The choice itself is
 * learner.c's.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/internal.h"
#include "mdpm/mdpm_format.h"

static void st32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t ld32h(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void stf32(uint8_t *p, double v)
{
    float f = (float)v;
    uint32_t u;
    memcpy(&u, &f, 4);
    st32(p, u);
}

int mdpm_learner_attach(mdpm_ctx *ctx, const uint8_t *buf, size_t len, const mdpm_learner *l,
                        uint8_t **out, size_t *out_len)
{
    if (len < MDPM_HEADER_BYTES_V1 || !l->hops || l->rows == 0 || l->rows > MDPM_LRN_ROWS_MAX) {
        mdpm__diag(ctx, NULL, 0, 0, "learner: nothing to attach");
        return MDPM_ERR_INVAL;
    }
    uint32_t flags = ld32h(buf + MDPM_OFF_FLAGS), hdr = ld32h(buf + MDPM_OFF_HEADER_BYTES);
    uint32_t n = ld32h(buf + MDPM_OFF_N_STATES), size = ld32h(buf + MDPM_OFF_FILE_BYTES);
    uint32_t want = flags & MDPM_FLAG_STATES ? MDPM_HEADER_BYTES_STATES : MDPM_HEADER_BYTES_V1;
    if ((flags & MDPM_FLAG_LEARNER) || hdr != want || size != len || n != l->n_states) {
        mdpm__diag(ctx, NULL, 0, 0, "learner: not a file this build wrote for that model");
        return MDPM_ERR_INVAL;
    }
    uint32_t hb = l->hop_max <= 0xFFu ? 1 : l->hop_max <= 0xFFFFu ? 2 : 4;
    uint64_t T = (uint64_t)n * (n - 1) / 2;
    uint64_t body = len - hdr, lrn = MDPM_LRN_HEAD_BYTES + (uint64_t)MDPM_LRN_ROW_BYTES * l->rows + T * hb;
    uint64_t lo = MDPM_HEADER_BYTES_LEARNER + ((body + 7) & ~(uint64_t)7);
    uint64_t gat = lo + ((lrn + 7) & ~(uint64_t)7); /* the goal table, after every section */
    uint64_t total = gat + (l->goals ? (MDPM_GOAL_HEAD_BYTES + l->goal_bytes + 7) & ~(uint64_t)7 : 0);
    if (total > 0xFFFFFFFFu) {
        mdpm__diag(ctx, NULL, 0, 0, "learner: the file would exceed 4 GiB");
        return MDPM_ERR_LIMIT;
    }
    uint8_t *p = mdpm__alloc(ctx, (size_t)total);
    if (!p) {
        mdpm__diag(ctx, NULL, 0, 0, "learner: out of memory");
        return MDPM_ERR_NOMEM;
    }
    memset(p, 0, (size_t)total);
    memcpy(p, buf, MDPM_OFF_SECTIONS);
    uint32_t delta = MDPM_HEADER_BYTES_LEARNER - hdr;
    /* every present section moves by delta; an 8-byte multiple keeps them aligned */
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT_LEARNER; i++) {
        uint8_t *e = p + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        st32(e + MDPM_SEC_KIND, i + 1);
        if (i * MDPM_SECTION_ENTRY_BYTES + MDPM_OFF_SECTIONS < hdr) {
            const uint8_t *o = buf + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
            uint32_t so = ld32h(o + MDPM_SEC_OFFSET), sl = ld32h(o + MDPM_SEC_LENGTH);
            st32(e + MDPM_SEC_OFFSET, sl ? so + delta : 0);
            st32(e + MDPM_SEC_LENGTH, sl);
        }
    }
    uint8_t *e = p + MDPM_OFF_SECTIONS + 10 * MDPM_SECTION_ENTRY_BYTES;
    st32(e + MDPM_SEC_OFFSET, (uint32_t)lo);
    st32(e + MDPM_SEC_LENGTH, (uint32_t)lrn);
    memcpy(p + MDPM_HEADER_BYTES_LEARNER, buf + hdr, (size_t)body);
    uint8_t *q = p + lo;
    st32(q + MDPM_LRN_ROWS, l->rows);
    st32(q + MDPM_LRN_HOP_MAX, l->hop_max);
    q[MDPM_LRN_HOP_BYTES] = (uint8_t)hb;
    q[MDPM_LRN_PRIOR] = (uint8_t)l->prior;
    q[MDPM_LRN_TASKS] = (uint8_t)(l->tasks > 0xFFFF ? 0xFF : l->tasks);
    q[MDPM_LRN_TASKS + 1] = (uint8_t)((l->tasks > 0xFFFF ? 0xFFFF : l->tasks) >> 8);
    stf32(q + MDPM_LRN_ALPHA, l->alpha);
    stf32(q + MDPM_LRN_SCORE_PAIRS, l->score_pairs);
    stf32(q + MDPM_LRN_SCORE_HOPS, l->score_hops);
    stf32(q + MDPM_LRN_SCORE_SE, l->score_se);
    for (uint32_t r = 0; r < l->rows; r++) {
        uint8_t *w = q + MDPM_LRN_HEAD_BYTES + MDPM_LRN_ROW_BYTES * r;
        st32(w, l->row[r].k_max);
        w[MDPM_LRN_ROW_MEMBER] = (uint8_t)l->row[r].member;
        w[MDPM_LRN_ROW_FLAGS] = l->row[r].undecided ? MDPM_LRN_UNDECIDED : 0;
        stf32(w + MDPM_LRN_ROW_SIGMA_HOPS, l->row[r].sigma_hops);
        stf32(w + MDPM_LRN_ROW_SIGMA_PAIRS, l->row[r].sigma_pairs);
    }
    uint8_t *h = q + MDPM_LRN_HEAD_BYTES + MDPM_LRN_ROW_BYTES * l->rows;
    for (uint64_t k = 0; k < T; k++) {
        uint32_t v = l->hops[k];
        for (uint32_t b = 0; b < hb; b++)
            h[k * hb + b] = (uint8_t)(v >> (8 * b));
    }
    if (l->goals) {
        st32(q + MDPM_LRN_GOALS, 1);
        stf32(p + gat + MDPM_GOAL_EPS, l->goal_eps);
        memcpy(p + gat + MDPM_GOAL_HEAD_BYTES, l->goals, l->goal_bytes);
    }
    p[MDPM_OFF_MINOR] = l->goals ? MDPM_FORMAT_MINOR_GOALS : MDPM_FORMAT_MINOR_LEARNER;
    p[MDPM_OFF_MINOR + 1] = 0;
    st32(p + MDPM_OFF_HEADER_BYTES, MDPM_HEADER_BYTES_LEARNER);
    st32(p + MDPM_OFF_FLAGS, flags | MDPM_FLAG_LEARNER);
    st32(p + MDPM_OFF_FILE_BYTES, (uint32_t)total);
    uint32_t crc = mdpm_crc32(0, p, MDPM_OFF_CRC32);
    crc = mdpm_crc32(crc, p + MDPM_OFF_CRC32 + 4, (size_t)total - (MDPM_OFF_CRC32 + 4));
    st32(p + MDPM_OFF_CRC32, crc);
    *out = p;
    *out_len = (size_t)total;
    return MDPM_OK;
}

int mdpm_learner_add(mdpm_ctx *ctx, const mdpm_model *model, const mdpm_metric *mt, uint8_t **buf,
                     size_t *len, mdpm_learner *info)
{
    mdpm_learner l;
    uint8_t *nb = NULL;
    size_t nl = 0;
    int rc = mdpm_learner_choose(ctx, model, mt, NULL, &l);
    if (!rc)
        rc = mdpm_learner_attach(ctx, *buf, *len, &l, &nb, &nl);
    mdpm_learner_free(ctx, &l);
    if (rc)
        return rc;
    mdpm_buffer_free(ctx, *buf, *len);
    *buf = nb, *len = nl;
    if (info)
        *info = l; /* hops and goals already released: both NULL */
    return MDPM_OK;
}

static float lf32(const uint8_t *p)
{
    uint32_t u = ld32h(p);
    float f;
    memcpy(&f, &u, 4);
    return f;
}

int mdpm_learner_read(const mdpm_rt_metric *m, mdpm_learner *out)
{
    const uint8_t *q = m->learner;
    memset(out, 0, sizeof *out);
    if (!q)
        return MDPM_ERR_NO_LEARNER;
    /* the reader validated the section (formats/mdpm-metric.md, check 11) */
    out->rows = ld32h(q + MDPM_LRN_ROWS);
    out->hop_max = ld32h(q + MDPM_LRN_HOP_MAX);
    out->prior = q[MDPM_LRN_PRIOR];
    out->tasks = (uint32_t)q[MDPM_LRN_TASKS] | (uint32_t)q[MDPM_LRN_TASKS + 1] << 8;
    out->alpha = lf32(q + MDPM_LRN_ALPHA);
    out->score_pairs = lf32(q + MDPM_LRN_SCORE_PAIRS);
    out->score_hops = lf32(q + MDPM_LRN_SCORE_HOPS);
    out->score_se = lf32(q + MDPM_LRN_SCORE_SE);
    out->n_states = m->n_states;
    out->has_goals = ld32h(q + MDPM_LRN_GOALS) != 0;
    for (uint32_t r = 0; r < out->rows; r++) {
        const uint8_t *w = q + MDPM_LRN_HEAD_BYTES + MDPM_LRN_ROW_BYTES * r;
        mdpm_learner_row *o = &out->row[r];
        o->k_max = ld32h(w);
        o->member = w[MDPM_LRN_ROW_MEMBER];
        o->undecided = (w[MDPM_LRN_ROW_FLAGS] & MDPM_LRN_UNDECIDED) != 0;
        o->sigma_hops = lf32(w + MDPM_LRN_ROW_SIGMA_HOPS);
        o->sigma_pairs = lf32(w + MDPM_LRN_ROW_SIGMA_PAIRS);
        /* per-row scores are the compiler's, not stored */
        o->score_hops = o->score_pairs = NAN;
    }
    return MDPM_OK;
}

const mdpm_learner_row *mdpm_learner_row_for(const mdpm_learner *l, uint32_t states)
{
    uint32_t r = 0;
    while (r + 1 < l->rows && l->row[r].k_max < states)
        r++;
    return &l->row[r];
}
