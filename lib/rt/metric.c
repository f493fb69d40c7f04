/* SPDX-License-Identifier: MIT */
/*
 * metric.c -- the one reader of the metric file format (formats/mdpm-metric.md).
 *
 * Everything is validated once in mdpm_rt_open(); the accessors trust the
 * view.  Loads are byte-wise little-endian so the code is correct on any
 * host and needs no alignment; compilers turn them into single loads on
 * little-endian targets that allow it.
 */
#include "mdpm/mdpm_format.h"
#include "mdpm/mdpm_rt.h"
#include "rt_internal.h"

/* Where unaligned word loads exist (Cortex-M3/M4/M7, x86, AArch64) each
 * loader below becomes one load instruction, but GCC's -Os inliner sizes it
 * before that happens and keeps ~20 calls to it; force it inline there.  On
 * Cortex-M0 and RV32 a byte-wise call stays smaller than inline copies. */
#if defined(__GNUC__) && \
    (defined(__ARM_FEATURE_UNALIGNED) || defined(__x86_64__) || defined(__i386__) || defined(__aarch64__))
#define LD_INLINE __attribute__((always_inline)) inline
#else
#define LD_INLINE
#endif

static LD_INLINE uint32_t ld16(const uint8_t *p) { return (uint32_t)p[0] | (uint32_t)p[1] << 8; }

static LD_INLINE uint32_t ld32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static LD_INLINE uint64_t ld64(const uint8_t *p) { return (uint64_t)ld32(p) | (uint64_t)ld32(p + 4) << 32; }

static float bits_to_float(uint32_t u)
{
    union {
        uint32_t u;
        float f;
    } c;
    c.u = u;
    return c.f;
}

/* IEEE-754 classification on bit patterns: no floating-point code needed,
 * which matters on FPU-less targets. */
static int f32_ok(uint32_t u) { return (u >> 31) == 0 && ((u >> 23) & 0xFFu) != 0xFFu; }
static int f64_ok(uint64_t u) { return (u >> 63) == 0 && ((u >> 52) & 0x7FFu) != 0x7FFu; }

int mdpm_rt_peek_size(const void *buf, size_t len, uint32_t *size)
{
    const uint8_t *p = buf;
    if (!p || len < MDPM_HEADER_BYTES_V1)
        return MDPM_ERR_TRUNCATED;
    for (unsigned i = 0; i < MDPM_MAGIC_LEN; i++)
        if (p[i] != (uint8_t)MDPM_MAGIC_BYTES[i])
            return MDPM_ERR_MAGIC;
    if (ld16(p + MDPM_OFF_MAJOR) != MDPM_FORMAT_MAJOR)
        return MDPM_ERR_VERSION;
    *size = ld32(p + MDPM_OFF_FILE_BYTES);
    return MDPM_OK;
}

/* Expected payload length of a triangle of k items at w bytes each.  Not
 * inlined: two inline copies of the 64-bit arithmetic cost flash. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int tri_bytes(uint32_t k, uint32_t w, uint32_t *out)
{
    uint64_t v = (uint64_t)k * (k - 1u) / 2u * w;
    if (v > 0xFFFFFFF0u)
        return MDPM_ERR_OVERFLOW;
    *out = (uint32_t)v;
    return MDPM_OK;
}

/* `want` NUL-terminated non-empty strings without C0 control bytes or DEL
 * (tools print names; mdpm.h: mdpm_text_check); the payload must end at a
 * NUL. */
static int names_check(const uint8_t *p, uint32_t len, uint32_t want)
{
    uint32_t count = 0, start = 0;
    if (len == 0 || p[len - 1] != 0)
        return MDPM_ERR_NAMES;
    for (uint32_t i = 0; i < len; i++) {
        if (p[i] < 0x20u || p[i] == 0x7fu) {
            if (p[i] != 0)
                return MDPM_ERR_NAME_TEXT;
            if (i == start)
                return MDPM_ERR_NAMES;
            count++;
            start = i + 1;
        }
    }
    return count == want ? MDPM_OK : MDPM_ERR_NAMES;
}

/* Check 11 of formats/mdpm-metric.md: the learner section (entry 10) and,
 * in a pairs store, the empty entries 4-9 before it.  *out is the payload.
 * Entries are re-read rather than copied: the frame stays small, and open's
 * call chain inside the stack budget. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int learner_check(const uint8_t *p, uint32_t hdr, uint32_t size, uint32_t n, uint32_t st,
                         const uint8_t **out)
{
    if (hdr < MDPM_HEADER_BYTES_LEARNER)
        return MDPM_ERR_HEADER;
    const uint8_t *e10 = p + MDPM_OFF_SECTIONS + 10u * MDPM_SECTION_ENTRY_BYTES;
    uint32_t lo = ld32(e10 + MDPM_SEC_OFFSET), len = ld32(e10 + MDPM_SEC_LENGTH);
    if (ld32(e10 + MDPM_SEC_KIND) != MDPM_SECTION_LEARNER || ld32(e10 + MDPM_SEC_RESERVED) != 0)
        return MDPM_ERR_HEADER;
    if (lo % MDPM_ALIGN)
        return MDPM_ERR_ALIGN;
    if (lo < hdr || lo > size || len > size - lo)
        return MDPM_ERR_OFFSET;
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT_STATES; i++) {
        const uint8_t *e = p + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        uint32_t o = ld32(e + MDPM_SEC_OFFSET), l = ld32(e + MDPM_SEC_LENGTH);
        if (i >= MDPM_SECTION_COUNT && !st) {
            /* a pairs store's entries 4-9: kind i+1 and empty */
            if (ld32(e + MDPM_SEC_KIND) != i + 1u || ld32(e + MDPM_SEC_RESERVED) != 0)
                return MDPM_ERR_HEADER;
            if (o || l)
                return MDPM_ERR_OFFSET;
        }
        if (l && lo < o + l && o < lo + len)
            return MDPM_ERR_OVERLAP;
    }
    if (len < MDPM_LRN_HEAD_BYTES)
        return MDPM_ERR_SIZE;
    const uint8_t *q = p + lo;
    uint32_t rows = ld32(q + MDPM_LRN_ROWS), hmax = ld32(q + MDPM_LRN_HOP_MAX);
    uint32_t hb = q[MDPM_LRN_HOP_BYTES], tri;
    /* goals 1: a goal table follows the section (format 1.3), checked by
     * mdpm_rt_goals_open, the only reader of its bytes */
    if (rows == 0 || rows > MDPM_LRN_ROWS_MAX || hmax == 0 || (hb != 1 && hb != 2 && hb != 4) ||
        q[MDPM_LRN_PRIOR] > 1 || ld32(q + MDPM_LRN_GOALS) > 1)
        return MDPM_ERR_HEADER;
    if (tri_bytes(n, hb, &tri) || len != MDPM_LRN_HEAD_BYTES + MDPM_LRN_ROW_BYTES * rows + tri)
        return MDPM_ERR_SIZE;
    /* scores in [0,1]: non-negative floats order like their bits */
    for (uint32_t o = MDPM_LRN_SCORE_PAIRS; o <= MDPM_LRN_SCORE_SE; o += 4)
        if (ld32(q + o) > 0x3F800000u)
            return MDPM_ERR_VALUE;
    if (ld32(q + MDPM_LRN_ALPHA) > 0x5F800000u) /* alpha in [0, 2^64]: bits order like values */
        return MDPM_ERR_VALUE;
    uint32_t prev = 0;
    for (uint32_t r = 0; r < rows; r++) {
        const uint8_t *w = q + MDPM_LRN_HEAD_BYTES + MDPM_LRN_ROW_BYTES * r;
        uint32_t k = ld32(w);
        /* member 0/1 and flags 0/1 in one word; each sigma finite and > 0:
         * bit patterns 0x00000001..0x7F7FFFFF */
        if ((r && k <= prev) || (ld32(w + MDPM_LRN_ROW_MEMBER) & 0xFFFEFFFEu) ||
            ld32(w + MDPM_LRN_ROW_SIGMA_HOPS) - 1u > 0x7F7FFFFEu ||
            ld32(w + MDPM_LRN_ROW_SIGMA_PAIRS) - 1u > 0x7F7FFFFEu)
            return MDPM_ERR_VALUE;
        prev = k;
    }
    if (prev != 0xFFFFFFFFu)
        return MDPM_ERR_VALUE;
    const uint8_t *h = q + MDPM_LRN_HEAD_BYTES + MDPM_LRN_ROW_BYTES * rows;
    for (uint32_t i = 0; i < tri; i += hb) {
        uint32_t v = hb == 1 ? h[i] : hb == 2 ? ld16(h + i) : ld32(h + i);
        if (v > hmax)
            return MDPM_ERR_VALUE;
    }
    *out = q;
    return MDPM_OK;
}

/* The common part of both stores.  With states == 0 a states-store file
 * is refused (MDPM_ERR_STORE) after every check this reader makes has
 * passed; with states == 1 it is accepted and its own sections are left
 * to states.c. */
int mdpm__rt_open(mdpm_rt_metric *m, const void *buf, size_t len, int states)
{
    const uint8_t *p = buf;
    uint32_t size;
    int rc = mdpm_rt_peek_size(buf, len, &size);
    if (rc)
        return rc;
    if (ld32(p + MDPM_OFF_ENDIAN_TAG) != MDPM_ENDIAN_TAG)
        return MDPM_ERR_ENDIAN;
    if (ld32(p + MDPM_OFF_FLOAT_TAG) != MDPM_FLOAT_TAG_BITS)
        return MDPM_ERR_FLOAT;
    if ((size_t)size > len)
        return MDPM_ERR_TRUNCATED;
    if ((size_t)size < len)
        return MDPM_ERR_SIZE;
    uint32_t hdr = ld32(p + MDPM_OFF_HEADER_BYTES);
    if (hdr < MDPM_HEADER_BYTES_V1 || hdr % MDPM_ALIGN || hdr > size)
        return MDPM_ERR_HEADER;
    uint32_t crc = mdpm_crc32(0, p, MDPM_OFF_CRC32);
    crc = mdpm_crc32(crc, p + MDPM_OFF_CRC32 + 4, size - (MDPM_OFF_CRC32 + 4));
    if (crc != ld32(p + MDPM_OFF_CRC32))
        return MDPM_ERR_CRC;

    uint32_t n = ld32(p + MDPM_OFF_N_STATES), na = ld32(p + MDPM_OFF_N_ACTIONS);
    if (n == 0 || na == 0)
        return MDPM_ERR_HEADER;
    uint64_t npairs = (uint64_t)n * na;
    if (npairs > 0xFFFFFFFFu)
        return MDPM_ERR_OVERFLOW;
    uint32_t prec = ld32(p + MDPM_OFF_PRECISION);
    uint32_t w = prec == MDPM_PREC_F32 ? 4u : prec == MDPM_PREC_U16 ? 2u : prec == MDPM_PREC_U8 ? 1u : 0u;
    if (w == 0)
        return MDPM_ERR_HEADER;
    uint32_t flags = ld32(p + MDPM_OFF_FLAGS);
    uint32_t st = flags & MDPM_FLAG_STATES, want_state, want_pair = 0;
    /* A states store has no pair metric: N(N-1)/2 need not fit. */
    if ((rc = tri_bytes(n, w, &want_state)) || (!st && (rc = tri_bytes((uint32_t)npairs, w, &want_pair))))
        return rc;
    if (flags & ~MDPM_FLAG_ALL)
        return MDPM_ERR_HEADER;
    if (ld32(p + MDPM_OFF_GROUND_KIND) > MDPM_GROUND_FILE)
        return MDPM_ERR_HEADER;
    if (ld64(p + MDPM_OFF_RESERVED) != 0)
        return MDPM_ERR_HEADER;
    for (uint32_t off = MDPM_OFF_GAMMA; off <= MDPM_OFF_BOUND; off += 8)
        if (!f64_ok(ld64(p + off)))
            return MDPM_ERR_HEADER;
    /* gamma <= 1: for non-negative doubles the bit patterns order like the values. */
    if (ld64(p + MDPM_OFF_GAMMA) > 0x3FF0000000000000ull)
        return MDPM_ERR_HEADER;
    uint32_t ss = ld32(p + MDPM_OFF_STATE_SCALE), ps = ld32(p + MDPM_OFF_PAIR_SCALE);
    if (!f32_ok(ss) || !f32_ok(ps))
        return MDPM_ERR_HEADER;
    if (prec == MDPM_PREC_F32 && (ss != 0x3F800000u || ps != 0x3F800000u))
        return MDPM_ERR_HEADER;
    /* QMAX * scale must stay finite in binary32, or a float runtime decodes
     * +inf: the largest such scales are 0x7780007f (u16) and 0x7b808080 (u8);
     * positive floats order like their bit patterns. */
    {
        uint32_t smax = prec == MDPM_PREC_U16 ? 0x7780007Fu : 0x7B808080u;
        if (prec != MDPM_PREC_F32 && (ss > smax || ps > smax))
            return MDPM_ERR_HEADER;
    }

    /* Section directory. */
    uint32_t off[MDPM_SECTION_COUNT], slen[MDPM_SECTION_COUNT];
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT; i++) {
        const uint8_t *e = p + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        if (ld32(e + MDPM_SEC_KIND) != i + 1u || ld32(e + MDPM_SEC_RESERVED) != 0)
            return MDPM_ERR_HEADER;
        off[i] = ld32(e + MDPM_SEC_OFFSET);
        slen[i] = ld32(e + MDPM_SEC_LENGTH);
        if (slen[i] == 0) {
            if (off[i] != 0)
                return MDPM_ERR_OFFSET;
            continue;
        }
        if (off[i] % MDPM_ALIGN)
            return MDPM_ERR_ALIGN;
        if (off[i] < hdr || off[i] > size || slen[i] > size - off[i])
            return MDPM_ERR_OFFSET;
    }
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT; i++)
        for (uint32_t j = i + 1; j < MDPM_SECTION_COUNT; j++)
            if (slen[i] && slen[j] && off[i] < off[j] + slen[j] && off[j] < off[i] + slen[i])
                return MDPM_ERR_OVERLAP;
    if (slen[0] != want_state || slen[1] != want_pair)
        return MDPM_ERR_SIZE;
    /* Empty metric sections (n = 1 or N = 1) carry offset 0; point them at the
     * header so the view never holds NULL. */
    if (flags & MDPM_FLAG_HAS_NAMES) {
        int rc = names_check(p + off[2], slen[2], n);
        if (rc == MDPM_OK)
            rc = names_check(p + off[3], slen[3], na);
        if (rc != MDPM_OK)
            return rc;
    } else if (slen[2] || slen[3]) {
        return MDPM_ERR_NAMES;
    }

    if (prec == MDPM_PREC_F32) {
        for (uint32_t s = 0; s < 2; s++)
            for (uint32_t i = 0; i < slen[s]; i += 4)
                if (!f32_ok(ld32(p + off[s] + i)))
                    return MDPM_ERR_VALUE;
    }
    const uint8_t *lrn = 0;
    if (flags & MDPM_FLAG_LEARNER) {
        if ((rc = learner_check(p, hdr, size, n, st, &lrn)))
            return rc;
    }
    if (st && !states)
        return MDPM_ERR_STORE;

    m->base = p;
    m->size = size;
    m->n_states = n;
    m->n_actions = na;
    m->n_pairs = (uint32_t)npairs;
    m->precision = prec;
    m->flags = flags;
    m->iterations = ld32(p + MDPM_OFF_ITERATIONS);
    m->ground_kind = ld32(p + MDPM_OFF_GROUND_KIND);
    m->state_scale = bits_to_float(ss);
    m->pair_scale = bits_to_float(ps);
    m->state_values = p + (slen[0] ? off[0] : hdr);
    m->pair_values = p + (slen[1] ? off[1] : hdr);
    m->state_names = (flags & MDPM_FLAG_HAS_NAMES) ? (const char *)(p + off[2]) : 0;
    m->action_names = (flags & MDPM_FLAG_HAS_NAMES) ? (const char *)(p + off[3]) : 0;
    m->state_names_len = slen[2];
    m->action_names_len = slen[3];
    m->pair_fn = 0;
    m->states = 0;
    m->learner = lrn;
    return MDPM_OK;
}

int mdpm_rt_open(mdpm_rt_metric *m, const void *buf, size_t len)
{
    return mdpm__rt_open(m, buf, len, 0);
}

static mdpm_real value_at(const uint8_t *base, uint32_t prec, float scale, uint32_t k)
{
    switch (prec) {
    case MDPM_PREC_F32: return (mdpm_real)bits_to_float(ld32(base + 4u * k));
    case MDPM_PREC_U16: return (mdpm_real)ld16(base + 2u * k) * (mdpm_real)scale;
    default: return (mdpm_real)base[k] * (mdpm_real)scale;
    }
}

/* Entry (i, j) of a symmetric matrix of size k with a zero diagonal, stored
 * as its strict upper triangle; one body for both accessors saves flash. */
static mdpm_real tri_value(const uint8_t *base, uint32_t prec, float scale, uint32_t k, uint32_t i,
                           uint32_t j)
{
    if (i == j)
        return 0;
    if (i > j) {
        uint32_t t = i;
        i = j;
        j = t;
    }
    return value_at(base, prec, scale, mdpm_tri_index(k, i, j));
}

mdpm_real mdpm_rt_state_dist(const mdpm_rt_metric *m, uint32_t x, uint32_t y)
{
    return tri_value(m->state_values, m->precision, m->state_scale, m->n_states, x, y);
}

mdpm_real mdpm_rt_pair_dist(const mdpm_rt_metric *m, uint32_t i, uint32_t j)
{
    /* A states store: the solver (states.c), reached only through the
     * pointer, so pairs-only firmware does not link it. */
    if (m->pair_fn)
        return m->pair_fn(m, i, j);
    return tri_value(m->pair_values, m->precision, m->pair_scale, m->n_pairs, i, j);
}

#if defined(__GNUC__)
__attribute__((noinline)) /* one copy for both name accessors */
#endif
static const char *nth_name(const char *s, uint32_t len, uint32_t k)
{
    uint32_t i = 0;
    if (!s)
        return 0;
    while (k && i < len) {
        if (s[i++] == 0)
            k--;
    }
    return i < len ? s + i : 0;
}

const char *mdpm_rt_state_name(const mdpm_rt_metric *m, uint32_t x)
{
    return x < m->n_states ? nth_name(m->state_names, m->state_names_len, x) : 0;
}

const char *mdpm_rt_action_name(const mdpm_rt_metric *m, uint32_t a)
{
    return a < m->n_actions ? nth_name(m->action_names, m->action_names_len, a) : 0;
}

uint64_t mdpm_rt_param_bits(const mdpm_rt_metric *m, uint32_t offset)
{
    return offset <= MDPM_HEADER_BYTES_V1 - 8u ? ld64(m->base + offset) : 0; /* no wrap-around */
}
