/* SPDX-License-Identifier: MIT */
/*
 * fuzz_metric.c -- the runtime's metric-file loaders, mdpm_rt_open() and,
 * for states-store files (which mdpm_rt_open refuses with MDPM_ERR_STORE),
 * mdpm_rt_open_states() (formats/mdpm-metric.md), against arbitrary
 * bytes; then every accessor -- every D entry, derived by the solver for a
 * states store -- classification and the active query over the whole
 * opened file.
 *
 * Built twice: with the host's double runtime (plus the host helpers that
 * read a metric: mdpm_query, mdpm_sigma_auto, mdpm_demo_parse), and with
 * MDPM_FUZZ_RT_ONLY and the float runtime that microcontrollers use
 * (mdpm_real = float, no host library), where decoding happens in binary32.
 *
 * Each input is opened three ways: as given (the checksum must match), with
 * the checksum recomputed, and with file_bytes set to the length and the
 * checksum recomputed -- the last two let the fuzzer reach every check after
 * the CRC.  An accepted view is also re-opened from a copy at an odd address
 * (the reader needs no alignment) and must decode identically.
 *
 * Invariants (docs/security.md):
 *   I1  mdpm_rt_open reads only [buf, buf + len): the buffer is an
 *       exact-size heap block, so ASan sees any read past it.
 *   I2  an accepted file is used without checks: every accessor with
 *       in-range indices (all of them are tried) stays inside the buffer;
 *       every decoded distance is finite, >= 0, symmetric, 0 on the
 *       diagonal; every name is non-empty and NUL-terminated inside its
 *       section; out-of-range names are NULL; parameters are finite, >= 0,
 *       gamma <= 1; classification and query return in-range results with
 *       finite probabilities.
 *   I4  a rejection is one of the loader's specific codes, and leaves the
 *       caller's view untouched.
 * The last four bytes of the input, as a u32, also serve as an out-of-range
 * index / offset for the accessors that promise to handle one.
 */
#define _POSIX_C_SOURCE 200809L

#include "mdpm/mdpm_format.h"
#include "mdpm/mdpm_rt.h"
#ifndef MDPM_FUZZ_RT_ONLY
#include "mdpm/mdpm.h"
#endif

static void fuzz_one(const uint8_t *data, size_t size);
#include "fuzz_common.h"

static uint32_t ld32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t ld64(const uint8_t *p) { return (uint64_t)ld32(p) | (uint64_t)ld32(p + 4) << 32; }
static void st32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> 8 * i);
}

static int inside(const uint8_t *buf, size_t len, const void *p, uint64_t bytes)
{
    const uint8_t *q = p;
    return q >= buf && q <= buf + len && bytes <= (uint64_t)(buf + len - q);
}

static double as_double(uint64_t bits)
{
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

/* Names of one list: n consecutive non-empty strings filling the section. */
static void check_names(const mdpm_rt_metric *m, const uint8_t *buf, size_t len, int action)
{
    const char *sec = action ? m->action_names : m->state_names;
    uint32_t seclen = action ? m->action_names_len : m->state_names_len;
    uint32_t count = action ? m->n_actions : m->n_states;
    const char *(*name)(const mdpm_rt_metric *, uint32_t) =
        action ? mdpm_rt_action_name : mdpm_rt_state_name;
    if (!(m->flags & MDPM_FLAG_HAS_NAMES)) {
        CHECK(sec == NULL && seclen == 0, "names without HAS_NAMES");
        CHECK(name(m, 0) == NULL, "a name without HAS_NAMES");
        return;
    }
    CHECK(sec != NULL && inside(buf, len, sec, seclen), "name section outside the file");
    const char *expect = sec;
    for (uint32_t i = 0; i < count; i++) {
        const char *s = name(m, i);
        CHECK(s == expect, "name %u is not where the previous one ends", i);
        size_t room = (size_t)(sec + seclen - s);
        const char *nul = memchr(s, 0, room);
        CHECK(nul != NULL, "name %u is not NUL-terminated inside its section", i);
        CHECK(nul > s, "name %u is empty", i);
        expect = nul + 1;
    }
    CHECK(expect == sec + seclen, "bytes after the last name");
    CHECK(name(m, count) == NULL && name(m, UINT32_MAX) == NULL, "a name past the end");
}

static void check_classify(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_real sigma,
                           mdpm_real alpha, mdpm_real *nhat, mdpm_real *pi, void *work)
{
    uint32_t na = m->n_actions;
    for (uint32_t x = 0; x < m->n_states; x++) {
        int best = mdpm_rt_classify(m, d, sigma, alpha, x, nhat, pi);
        if (alpha == 0 && d->total == 0) {
            CHECK(best == MDPM_ERR_INVAL, "alpha 0, no samples: %d", best);
            return;
        }
        CHECK(best >= 0 && (uint32_t)best < na, "classify(%u) = %d", x, best);
        double sum = 0;
        for (uint32_t a = 0; a < na; a++) {
            CHECK(nhat[a] >= alpha && nhat[a] - nhat[a] == 0, "nhat[%u] = %g", a, (double)nhat[a]);
            CHECK(pi[a] >= 0 && pi[a] <= 1, "pi[%u] = %g", a, (double)pi[a]);
            sum += pi[a];
        }
        CHECK(fabs(sum - 1) <= 1e-4, "pi sums to %g", sum);
        mdpm_real v = mdpm_rt_variance(nhat, na);
        CHECK(v >= 0 && v <= 1, "variance %g", (double)v);
    }
    CHECK(mdpm_rt_classify(m, d, sigma, alpha, m->n_states, nhat, pi) == MDPM_ERR_RANGE,
          "classify accepts state n");
    int q = mdpm_rt_query(m, d, sigma, alpha, work);
    CHECK(q >= 0 && (uint32_t)q < m->n_states, "query = %d", q);
}

/* I2l: the learner section of an accepted file.  Its table always answers
 * (a finite sigma > 0, member and prior in range), hop distances are
 * symmetric, 0 on the diagonal and at most hop_max, and classification and
 * the query with the file's learner keep I2's promises; a file without one
 * answers MDPM_ERR_NO_LEARNER and refuses the hops member. */
/* I2g: a goal table (format 1.3) is read only after mdpm_rt_goals_open
 * accepted it; then fit, classify and prefer keep I2's promises. */
static void check_goals(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_rt_learner *l, mdpm_real *pi)
{
    mdpm_rt_goals g;
    int rc = mdpm_rt_goals_open(m, &g);
    if (rc == MDPM_ERR_NO_LEARNER) {
        CHECK(!m->learner || !ld32(m->learner + MDPM_LRN_GOALS), "goals_open: no table, but the word is set");
        return;
    }
    if (rc) {
        CHECK(rc == MDPM_ERR_SIZE || rc == MDPM_ERR_VALUE, "goals_open = %d", rc);
        return;
    }
    uint32_t n = m->n_states, na = m->n_actions;
    CHECK(g.eps > 0 && g.eps < 1 && g.n_states == n && g.n_actions == na, "goals: eps %g", (double)g.eps);
    CHECK(mdpm_rt_goals_workspace(m) == n * sizeof(mdpm_real), "goals workspace");
    mdpm_real *w = malloc(n * sizeof *w);
    CHECK(w != NULL, "no memory");
    CHECK(mdpm_rt_goals_fit(&g, d, w) == 0, "goals_fit");
    mdpm_real top = 0;
    for (uint32_t s = 0; s < n; s++) {
        CHECK(w[s] >= 0 && w[s] <= 1, "w[%u] = %g", s, (double)w[s]);
        top = w[s] > top ? w[s] : top;
    }
    CHECK(top == 1, "the largest weight is %g, not 1", (double)top);
    uint32_t lim = n < 64 ? n : 64;
    for (uint32_t x = 0; x < lim; x++) {
        int best = mdpm_rt_goals_classify(&g, w, x, pi);
        CHECK(best >= 0 && (uint32_t)best < na, "goals_classify(%u) = %d", x, best);
        double sum = 0;
        for (uint32_t a = 0; a < na; a++) {
            CHECK(pi[a] >= 0 && pi[a] <= 1, "goals pi[%u] = %g", a, (double)pi[a]);
            sum += pi[a];
        }
        CHECK(fabs(sum - 1) <= 1e-4, "goals: pi sums to %g", sum);
    }
    CHECK(mdpm_rt_goals_classify(&g, w, n, pi) == MDPM_ERR_RANGE, "goals_classify past the states");
    for (uint32_t x = 0; x < lim; x++) {
        mdpm_real e = mdpm_rt_goals_error(m, &g, w, x, pi);
        CHECK(e >= 0 && e <= 1, "goals_error(%u) = %g", x, (double)e);
    }
    int q = mdpm_rt_goals_query(m, &g, w, d, pi);
    CHECK(q >= 0 && (uint32_t)q < n, "goals_query = %d", q);
    mdpm_rt_demo dd = *d; /* prefer restores the samples; work on a copy of the array */
    mdpm_rt_sample *sm = malloc((d->capacity ? d->capacity : 1) * sizeof *sm);
    CHECK(sm != NULL, "no memory");
    memcpy(sm, d->samples, d->len * sizeof *sm);
    dd.samples = sm;
    if (!(l->alpha == 0 && d->total == 0)) {
        mdpm_real *work = malloc(2 * na * sizeof *work);
        CHECK(work != NULL, "no memory");
        int p = mdpm_rt_goals_prefer(m, &g, &dd, l, w, work);
        free(work);
        CHECK(p == 0 || p == 1 || p == MDPM_ERR_INVAL, "goals_prefer = %d", p);
        CHECK(dd.len == d->len && dd.total == d->total, "prefer changed the demonstration");
    }
    free(sm);
    free(w);
}

static void check_learner(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_real *nhat,
                          mdpm_real *pi, void *work)
{
    mdpm_rt_learner l = {MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, 1, (mdpm_real)1e-3};
    uint32_t n = m->n_states, na = m->n_actions;
    if (!m->learner) {
        CHECK(mdpm_rt_learner_of(m, d, &l) == MDPM_ERR_NO_LEARNER, "learner_of without a section");
        CHECK(mdpm_rt_classify_with(m, d, &l, 0, nhat, pi) == MDPM_ERR_NO_LEARNER,
              "the hops member without a section");
        return;
    }
    CHECK(mdpm_rt_learner_of(m, d, &l) == 0, "learner_of");
    CHECK(l.member <= MDPM_MEMBER_HOPS && l.prior <= MDPM_PRIOR_LABELS, "member %u prior %u", l.member,
          l.prior);
    CHECK(l.sigma > 0 && l.sigma - l.sigma == 0 && l.alpha >= 0 && l.alpha - l.alpha == 0,
          "sigma %g alpha %g", (double)l.sigma, (double)l.alpha);
    uint32_t hmax = ld32(m->learner + MDPM_LRN_HOP_MAX), lim = n < 64 ? n : 64;
    for (uint32_t x = 0; x < lim; x++)
        for (uint32_t y = 0; y < lim; y++) {
            uint32_t h = mdpm_rt_hops(m, x, y);
            CHECK(h == mdpm_rt_hops(m, y, x) && (x != y || h == 0) && h <= hmax, "hops(%u, %u) = %u", x,
                  y, h);
        }
    for (uint32_t member = 0; member <= MDPM_MEMBER_HOPS; member++) {
        l.member = member;
        for (uint32_t x = 0; x < n; x++) {
            int best = mdpm_rt_classify_with(m, d, &l, x, nhat, pi);
            if (l.alpha == 0 && d->total == 0) {
                CHECK(best == MDPM_ERR_INVAL, "learner: alpha 0, no samples: %d", best);
                return;
            }
            CHECK(best >= 0 && (uint32_t)best < na, "classify_with(%u) = %d", x, best);
            double sum = 0;
            for (uint32_t a = 0; a < na; a++) {
                CHECK(nhat[a] >= 0 && nhat[a] - nhat[a] == 0, "nhat[%u] = %g", a, (double)nhat[a]);
                CHECK(pi[a] >= 0 && pi[a] <= 1, "pi[%u] = %g", a, (double)pi[a]);
                sum += pi[a];
            }
            CHECK(fabs(sum - 1) <= 1e-4, "learner: pi sums to %g", sum);
        }
        int q = mdpm_rt_query_with(m, d, &l, work);
        CHECK(q >= 0 && (uint32_t)q < n, "query_with = %d", q);
    }
    check_goals(m, d, &l, pi);
}

#ifndef MDPM_FUZZ_RT_ONLY
static void check_host(const mdpm_rt_metric *m, mdpm_rt_demo *d, uint64_t seed)
{
    fuzz_heap h;
    memset(&h, 0, sizeof h);
    mdpm_ctx *ctx = mdpm_ctx_new(fuzz_alloc, &h);
    CHECK(ctx != NULL, "no context");
    for (int s = MDPM_QUERY_VARIANCE; s <= MDPM_QUERY_PERMUTATION; s++) {
        uint32_t st = UINT32_MAX;
        int rc = mdpm_query(ctx, m, d, s, 0.5, 1e-3, seed, &st);
        CHECK(rc == 0 && st < m->n_states, "strategy %d: rc %d, state %u", s, rc, st);
    }
    if (d->total) {
        double sigma, ll;
        int rc = mdpm_sigma_auto(ctx, m, d, 1e-3, &sigma, &ll);
        CHECK(rc == 0 && isfinite(ll) && ll <= 0, "sigma auto: rc %d, ll %g", rc, ll);
    }
    /* The demonstration reader against this metric: by index, and by name. */
    mdpm_rt_demo dd;
    CHECK(mdpm_demo_alloc(ctx, m, &dd) == 0, "demo alloc");
    char text[600];
    int w = snprintf(text, sizeof text, "0 0\n%u %u\n", m->n_states - 1, m->n_actions - 1);
    const char *sn = mdpm_rt_state_name(m, m->n_states - 1);
    const char *an = mdpm_rt_action_name(m, 0);
    int named = sn && an && strlen(sn) < 250 && strlen(an) < 250 && !strpbrk(sn, " \t\r\n#") &&
                !strpbrk(an, " \t\r\n#") && !(sn[0] >= '0' && sn[0] <= '9') &&
                !(an[0] >= '0' && an[0] <= '9');
    /* The demonstration reader takes only printable UTF-8 names
     * (formats/demo.md); the runtime refuses only C0 and DEL in a metric
     * file's names, so other bytes make a name usable by index only. */
    named = named && mdpm_text_check(sn, strlen(sn)) == strlen(sn) &&
            mdpm_text_check(an, strlen(an)) == strlen(an);
    if (named)
        w += snprintf(text + w, sizeof text - (size_t)w, "%s %s\n", sn, an);
    int rc = mdpm_demo_parse(ctx, text, (size_t)w, "probe.demo", m, &dd);
    CHECK(rc == 0, "a demonstration of valid pairs is refused: %s", mdpm_last_diag(ctx)->message);
    CHECK(dd.total == (named ? 3u : 2u), "demo total %u", dd.total);
    mdpm_demo_release(ctx, &dd);
    CHECK(mdpm_ctx_mem_used(ctx) == 0, "%zu bytes still held", mdpm_ctx_mem_used(ctx));
    mdpm_ctx_free(ctx);
    CHECK(h.live_blocks == 0, "%zu blocks never returned", h.live_blocks);
}
#endif

/* Everything a caller may do with an accepted view. */
static void check_view(const mdpm_rt_metric *m, const uint8_t *buf, size_t len, uint32_t probe)
{
    CHECK(m->base == buf && m->size == len, "view does not describe the buffer");
    uint32_t n = m->n_states, na = m->n_actions, N = m->n_pairs;
    CHECK(n >= 1 && na >= 1 && (uint64_t)n * na == N, "counts %u x %u = %u", n, na, N);
    uint32_t w = m->precision == MDPM_PREC_F32 ? 4 : m->precision == MDPM_PREC_U16 ? 2
               : m->precision == MDPM_PREC_U8  ? 1 : 0;
    CHECK(w != 0, "precision %u", m->precision);
    CHECK((m->flags & ~MDPM_FLAG_ALL) == 0, "flags %#x", m->flags);
    CHECK(m->ground_kind <= MDPM_GROUND_FILE, "ground kind %u", m->ground_kind);
    CHECK(m->state_scale >= 0 && m->state_scale - m->state_scale == 0, "state scale");
    CHECK(m->pair_scale >= 0 && m->pair_scale - m->pair_scale == 0, "pair scale");
    CHECK(m->precision != MDPM_PREC_F32 || (m->state_scale == 1 && m->pair_scale == 1),
          "f32 scales must be 1");
    CHECK(inside(buf, len, m->state_values, (uint64_t)n * (n - 1) / 2 * w), "d* outside the file");
    CHECK(inside(buf, len, m->pair_values, m->states ? 0 : (uint64_t)N * (N - 1) / 2 * w),
          "D outside the file");
    CHECK(!m->states == !(m->flags & MDPM_FLAG_STATES) && !m->states == !m->pair_fn, "store");
    uint32_t size = 0;
    CHECK(mdpm_rt_peek_size(buf, len, &size) == 0 && size == len, "peek disagrees");

    /* Every distance: finite, >= 0, symmetric, zero diagonal. */
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x; y < n; y++) {
            mdpm_real v = mdpm_rt_state_dist(m, x, y);
            CHECK(v >= 0 && v - v == 0, "d*(%u, %u) = %g", x, y, (double)v);
            CHECK(v == mdpm_rt_state_dist(m, y, x), "d* not symmetric at (%u, %u)", x, y);
            CHECK(x != y || v == 0, "d*(%u, %u) = %g", x, x, (double)v);
        }
    for (uint32_t i = 0; i < N; i++)
        for (uint32_t j = i; j < N; j++) {
            mdpm_real v = mdpm_rt_pair_dist(m, i, j);
            CHECK(v >= 0 && v - v == 0, "D(%u, %u) = %g", i, j, (double)v);
            CHECK(v == mdpm_rt_pair_dist(m, j, i), "D not symmetric at (%u, %u)", i, j);
            CHECK(i != j || v == 0, "D(%u, %u) = %g", i, i, (double)v);
        }
    check_names(m, buf, len, 0);
    check_names(m, buf, len, 1);
    CHECK(mdpm_rt_state_name(m, probe) == NULL || probe < n, "state name %u past the end", probe);
    CHECK(mdpm_rt_action_name(m, probe) == NULL || probe < na, "action name %u past the end",
          probe);

    /* Parameters: any offset; inside the header they are the stored bits. */
    for (uint32_t off = 0; off < 256; off++) {
        uint64_t bits = mdpm_rt_param_bits(m, off);
        CHECK(off + 8 > MDPM_HEADER_BYTES_V1 ? bits == 0 : bits == ld64(buf + off),
              "param_bits(%u)", off);
    }
    if (probe > MDPM_HEADER_BYTES_V1 - 8)
        CHECK(mdpm_rt_param_bits(m, probe) == 0, "param_bits(%u) is not 0", probe);
    for (uint32_t off = MDPM_OFF_GAMMA; off <= MDPM_OFF_BOUND; off += 8) {
        double v = as_double(mdpm_rt_param_bits(m, off));
        CHECK(isfinite(v) && v >= 0, "parameter at %u = %g", off, v);
    }
    CHECK(as_double(mdpm_rt_param_bits(m, MDPM_OFF_GAMMA)) <= 1, "gamma > 1");

    /* Demonstrations: the accumulator's bounds, then classification. */
    mdpm_rt_sample *st = malloc((size_t)N * sizeof *st);
    size_t work_bytes = mdpm_rt_workspace(m);
    mdpm_real *nhat = malloc(work_bytes), *pi = malloc(work_bytes);
    void *work = malloc(work_bytes);
    CHECK(st && nhat && pi && work && work_bytes == na * sizeof(mdpm_real), "workspace");
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, st, N);
    CHECK(mdpm_rt_demo_add(&d, m, n, 0) == MDPM_ERR_RANGE, "demo_add state n");
    CHECK(mdpm_rt_demo_add(&d, m, 0, na) == MDPM_ERR_RANGE, "demo_add action m");
    CHECK(mdpm_rt_demo_add(&d, m, probe, probe) == MDPM_ERR_RANGE || (probe < n && probe < na),
          "demo_add(%u, %u)", probe, probe);
    if (d.total)
        CHECK(mdpm_rt_demo_remove(&d, m, probe, probe) == 0, "remove the probe");
    CHECK(mdpm_rt_demo_remove(&d, m, 0, 0) == MDPM_ERR_RANGE, "remove from an empty demo");
    check_classify(m, &d, 0.5f, 1e-3f, nhat, pi, work); /* empty demonstration */
    check_classify(m, &d, 0.5f, 0, nhat, pi, work);
    /* A few samples derived from the file, then every pair once. */
    for (uint32_t k = 0; k < 8 && k < len; k++) {
        uint32_t p = (ld32(buf + (k * 7919u) % (len - 3)) + k) % N;
        CHECK(mdpm_rt_demo_add(&d, m, p / na, p % na) == 0, "demo_add(pair %u)", p);
    }
    check_classify(m, &d, 0.5f, 1e-3f, nhat, pi, work);
    check_classify(m, &d, 1e-30f, 0, nhat, pi, work); /* kernels underflow */
    check_learner(m, &d, nhat, pi, work);
#ifndef MDPM_FUZZ_RT_ONLY
    check_host(m, &d, ld64(buf + MDPM_OFF_CRC32 - 4));
#endif
    for (uint32_t p = 0; p < N; p++)
        CHECK(mdpm_rt_demo_add(&d, m, p / na, p % na) == 0, "demo_add(pair %u)", p);
    CHECK(d.len == N, "%u distinct pairs, not %u", d.len, N);
    if (d.total < UINT32_MAX)
        CHECK(mdpm_rt_demo_add(&d, m, 0, 0) == 0, "a repeat needs no new slot");
    check_classify(m, &d, 2.0f, 1e-3f, nhat, pi, work);
    free(st);
    free(nhat);
    free(pi);
    free(work);
}

static int known_error(int rc)
{
    return rc == MDPM_ERR_TRUNCATED || rc == MDPM_ERR_MAGIC || rc == MDPM_ERR_VERSION ||
           rc == MDPM_ERR_ENDIAN || rc == MDPM_ERR_FLOAT || rc == MDPM_ERR_CRC ||
           rc == MDPM_ERR_HEADER || rc == MDPM_ERR_OVERFLOW || rc == MDPM_ERR_SIZE ||
           rc == MDPM_ERR_ALIGN || rc == MDPM_ERR_OFFSET || rc == MDPM_ERR_OVERLAP ||
           rc == MDPM_ERR_NAMES || rc == MDPM_ERR_VALUE || rc == MDPM_ERR_NAME_TEXT ||
           rc == MDPM_ERR_STORE || rc == MDPM_ERR_ROWS || rc == MDPM_ERR_SUCCESSOR ||
           rc == MDPM_ERR_MASS || rc == MDPM_ERR_LIMIT;  /* NO_LEARNER is never an open error */
}

/* Open either store: mdpm_rt_open, and for a states store (MDPM_ERR_STORE)
 * mdpm_rt_open_states with a workspace for the largest support the counts
 * allow (the header passed every common check, so n is sane); *work is the
 * workspace to free. */
static int open_any(mdpm_rt_metric *m, const uint8_t *buf, size_t len, void **work)
{
    mdpm_rt_metric untouched;
    memcpy(&untouched, m, sizeof untouched);
    *work = NULL;
    int rc = mdpm_rt_open(m, buf, len);
    if (rc != MDPM_ERR_STORE)
        return rc;
    CHECK(!memcmp(m, &untouched, sizeof untouched), "MDPM_ERR_STORE wrote to the view");
    size_t wl = MDPM_RT_STATES_WORKSPACE(ld32(buf + MDPM_OFF_N_STATES));
    *work = malloc(wl);
    CHECK(*work != NULL, "out of memory");
    rc = mdpm_rt_open_states(m, buf, len, *work, wl);
    /* one byte less than the largest support needs is always refused */
    if (rc == 0) {
        mdpm_rt_metric t;
        CHECK(mdpm_rt_open_states(&t, buf, len, *work, MDPM_RT_STATES_WORKSPACE(mdpm_rt_max_support(m)) - 1) ==
                  MDPM_ERR_NOMEM,
              "a short workspace is accepted");
    }
    return rc;
}

static int open_and_check(const uint8_t *buf, size_t len, uint32_t probe)
{
    mdpm_rt_metric m, untouched;
    memset(&m, 0xA5, sizeof m);
    memcpy(&untouched, &m, sizeof m);
    void *work, *work2;
    int rc = open_any(&m, buf, len, &work);
    if (rc) {
        CHECK(known_error(rc), "mdpm_rt_open gives %d (%s)", rc, mdpm_strerror(rc));
        CHECK(!memcmp(&m, &untouched, sizeof m), "a failed open wrote to the view");
        free(work);
        return rc;
    }
    check_view(&m, buf, len, probe);

    /* The same bytes at an odd address decode identically. */
    uint8_t *odd = malloc(len + 1);
    CHECK(odd != NULL, "out of memory");
    memcpy(odd + 1, buf, len);
    mdpm_rt_metric m2;
    CHECK(open_any(&m2, odd + 1, len, &work2) == 0, "refused at an odd address");
    for (uint32_t i = 0; i < m.n_pairs && i < 64; i++)
        for (uint32_t j = 0; j < m.n_pairs && j < 64; j++)
            CHECK(mdpm_rt_pair_dist(&m, i, j) == mdpm_rt_pair_dist(&m2, i, j),
                  "D(%u, %u) depends on the address", i, j);
    free(odd);
    free(work);
    free(work2);
    return 0;
}

static void fuzz_one(const uint8_t *data, size_t size)
{
    uint32_t probe = size >= 4 ? ld32(data + size - 4) : (uint32_t)size;
    fuzz_expect(open_and_check(data, size, probe));
    if (size < MDPM_HEADER_BYTES_V1)
        return;
    uint8_t *copy = malloc(size);
    CHECK(copy != NULL, "out of memory");
    for (int variant = 0; variant < 2; variant++) {
        memcpy(copy, data, size);
        if (variant == 1) {
            if ((uint64_t)size > 0xFFFFFFFFu || ld32(copy + MDPM_OFF_FILE_BYTES) == size)
                break;
            st32(copy + MDPM_OFF_FILE_BYTES, (uint32_t)size);
        }
        /* CRC over the whole buffer: what a file of exactly `size` bytes has. */
        uint32_t crc = mdpm_crc32(0, copy, MDPM_OFF_CRC32);
        crc = mdpm_crc32(crc, copy + MDPM_OFF_CRC32 + 4, size - (MDPM_OFF_CRC32 + 4));
        if (variant == 0 && crc == ld32(copy + MDPM_OFF_CRC32))
            continue; /* already tried as given */
        st32(copy + MDPM_OFF_CRC32, crc);
        open_and_check(copy, size, probe);
    }
    free(copy);
}
