/* SPDX-License-Identifier: MIT */
/*
 * fuzz_demo.c -- the demonstration reader, mdpm_demo_parse()
 * (formats/demo.md), against arbitrary bytes, with three fixed metrics: one
 * with names (5 states x 3 actions, f32), one without (4 x 2, u8), and one
 * whose names repeat and prefix each other (5 x 3, u16: a crafted file may
 * hold any non-empty names).  The first is also read into a demonstration of
 * only 3 slots.  An accepted demonstration is then pushed through everything
 * that consumes one: classification, the active query, leave-one-out
 * bandwidth selection and the host query strategies.
 *
 * A reference reader written from formats/demo.md alone (one line at a time,
 * linear first-match name lookup) predicts every result: the error code and
 * line, or the exact multiset of samples (up to names that appear twice).
 *
 * Invariants (docs/security.md):
 *   I3  no crash, UB or leak; injected allocation failures (in the reader and
 *       in the helpers) give MDPM_ERR_NOMEM and return every byte.
 *   I4  a rejection is PARSE, or LIMIT when the demonstration's slots run
 *       out, at the line the reference names, with file:line:col inside the
 *       input; an acceptance leaves no diagnostic.
 *   D1  an accepted demonstration is a valid accumulator: at most one slot
 *       per distinct pair, every pair < n_pairs, counts >= 1 summing to
 *       total, and the samples the reference reads; the consumers return
 *       in-range states/actions, finite probabilities summing to 1, and
 *       mdpm_sigma_auto() leaves the samples as they were.
 */
#define _POSIX_C_SOURCE 200809L

#include "mdpm/mdpm.h"

static void fuzz_one(const uint8_t *data, size_t size);
#include "fuzz_common.h"

#define FILE_NAME "fuzz.demo"

static char *state_names[5] = {"start", "s", "left", "right", "goal"};
static char *action_names[3] = {"go", "goal", "back"};
/* Repeated names, prefixes, a byte >= 0x80; sorted order differs from file order. */
static char *dup_state_names[5] = {"b", "a", "ab", "a", "\xc3\xa9"};
static char *dup_action_names[3] = {"x", "x", "xy"};

typedef struct fixed {
    uint8_t *buf;
    size_t len;
    mdpm_rt_metric view;
} fixed;

#define N_METRICS 3
static fixed metrics[N_METRICS];

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static double urand(void) { return mdpm_rng_uniform(&rng); }

static void make_metric(fixed *f, uint32_t n, uint32_t na, int prec, char **sn, char **an)
{
    static mdpm_ctx *ctx; /* lives for the whole run, like the files */
    if (!ctx)
        ctx = mdpm_ctx_new(NULL, NULL);
    uint32_t N = n * na;
    mdpm_metric mt;
    memset(&mt, 0, sizeof mt);
    mt.n_states = n;
    mt.n_actions = na;
    mt.d = calloc((size_t)n * (n - 1) / 2 + 1, sizeof(double));
    mt.D = calloc((size_t)N * (N - 1) / 2 + 1, sizeof(double));
    for (size_t i = 0; i < (size_t)n * (n - 1) / 2; i++)
        mt.d[i] = urand();
    for (size_t i = 0; i < (size_t)N * (N - 1) / 2; i++)
        mt.D[i] = i % 7 == 0 ? 0.0 : 1.5 * urand();
    mt.gamma = 0.9;
    mt.ground_weight = 0.1;
    mt.tol = 1e-6;
    mt.iterations = 3;
    mdpm_model names;
    memset(&names, 0, sizeof names);
    names.n_states = n;
    names.n_actions = na;
    names.state_names = sn;
    names.action_names = an;
    uint8_t *buf;
    size_t len;
    int rc = mdpm_metric_encode(ctx, &mt, sn ? &names : NULL, prec, &buf, &len);
    CHECK(rc == 0, "cannot encode the fixed metric");
    f->buf = malloc(len);
    memcpy(f->buf, buf, len);
    f->len = len;
    mdpm_buffer_free(ctx, buf, len);
    free(mt.d);
    free(mt.D);
    rc = mdpm_rt_open(&f->view, f->buf, f->len);
    CHECK(rc == 0, "cannot open the fixed metric");
}

static void setup(void)
{
    static int done;
    if (done)
        return;
    done = 1;
    make_metric(&metrics[0], 5, 3, MDPM_PREC_F32, state_names, action_names);
    make_metric(&metrics[1], 4, 2, MDPM_PREC_U8, NULL, NULL);
    make_metric(&metrics[2], 5, 3, MDPM_PREC_U16, dup_state_names, dup_action_names);
}

/* ---------------------------------------------------------- reference */

/* A state or action as formats/demo.md defines it: a token starting with a
 * digit is a 0-based index (all digits, in range), anything else the first
 * name that equals it.  -1 when there is none. */
static long ref_lookup(const mdpm_rt_metric *m, int action, const uint8_t *tok, size_t len)
{
    uint32_t count = action ? m->n_actions : m->n_states;
    if (tok[0] >= '0' && tok[0] <= '9') {
        uint64_t v = 0;
        for (size_t i = 0; i < len; i++) {
            if (tok[i] < '0' || tok[i] > '9')
                return -1;
            v = v * 10 + (tok[i] - '0');
            if (v >= count)
                return -1;
        }
        return (long)v;
    }
    for (uint32_t i = 0; i < count; i++) {
        const char *s = action ? mdpm_rt_action_name(m, i) : mdpm_rt_state_name(m, i);
        if (!s)
            return -1;
        if (strlen(s) == len && memcmp(s, tok, len) == 0)
            return (long)i;
    }
    return -1;
}

/* Expected outcome of reading `data` into `capacity` slots: the code, the
 * line of an error, and on success the samples (pairs) in file order. */
static int ref_parse(const mdpm_rt_metric *m, const uint8_t *data, size_t size, uint32_t capacity,
                     unsigned *err_line, uint32_t *pairs, size_t *npairs)
{
    unsigned line = 1;
    uint32_t distinct = 0;
    uint8_t seen[64] = {0}; /* n_pairs of the fixed metrics is at most 15 */
    *npairs = 0;
    *err_line = 0;
    if (size >= 8 && memcmp(data, "\x89MDPM\r\n\x1a", 8) == 0)
        return MDPM_ERR_PARSE; /* a metric file, named as such, no position */
    for (size_t pos = 0; pos < size; line++) {
        const uint8_t *nl = memchr(data + pos, '\n', size - pos);
        size_t eol = nl ? (size_t)(nl - data) : size;
        const uint8_t *tok[3];
        size_t tlen[3];
        int nt = 0;
        *err_line = line;
        for (size_t i = pos; i < eol;) {
            uint8_t c = data[i];
            if (c == '#')
                break;
            if (c == ' ' || c == '\t' || c == '\r') {
                i++;
                continue;
            }
            size_t j = i;
            while (j < eol && data[j] != ' ' && data[j] != '\t' && data[j] != '\r' && data[j] != '#')
                j++;
            if (mdpm_text_check(data + i, j - i) != j - i)
                return MDPM_ERR_PARSE; /* control byte (NUL included) or invalid UTF-8 */
            if (nt == 3)
                return MDPM_ERR_PARSE;
            tok[nt] = data + i;
            tlen[nt++] = j - i;
            i = j;
        }
        if (nt == 1 || nt == 3)
            return MDPM_ERR_PARSE;
        if (nt == 2) {
            long x = ref_lookup(m, 0, tok[0], tlen[0]), a = ref_lookup(m, 1, tok[1], tlen[1]);
            if (x < 0 || a < 0)
                return MDPM_ERR_PARSE;
            uint32_t p = (uint32_t)x * m->n_actions + (uint32_t)a;
            if (!seen[p] && distinct == capacity)
                return MDPM_ERR_LIMIT;
            distinct += !seen[p];
            seen[p] = 1;
            pairs[(*npairs)++] = p;
        }
        pos = eol + 1;
    }
    return MDPM_OK;
}

/* The index of the first name equal to pair p's names (names may repeat). */
static uint32_t canonical(const mdpm_rt_metric *m, uint32_t p)
{
    uint32_t x = p / m->n_actions, a = p % m->n_actions;
    const char *sx = mdpm_rt_state_name(m, x), *sa = mdpm_rt_action_name(m, a);
    if (sx)
        x = (uint32_t)ref_lookup(m, 0, (const uint8_t *)sx, strlen(sx));
    if (sa)
        a = (uint32_t)ref_lookup(m, 1, (const uint8_t *)sa, strlen(sa));
    return x * m->n_actions + a;
}

/* The reader's samples are the reference's, as a multiset of (canonical) pairs. */
static void check_same_samples(const mdpm_rt_metric *m, const mdpm_rt_demo *d,
                               const uint32_t *pairs, size_t npairs)
{
    uint64_t want[64] = {0}, got[64] = {0};
    for (size_t i = 0; i < npairs; i++)
        want[canonical(m, pairs[i])]++;
    for (uint32_t i = 0; i < d->len; i++)
        got[canonical(m, d->samples[i].pair)] += d->samples[i].count;
    for (uint32_t p = 0; p < m->n_pairs; p++)
        CHECK(want[p] == got[p], "pair %u read %llu times, the reference reads it %llu times", p,
              (unsigned long long)got[p], (unsigned long long)want[p]);
}

static void check_demo(const mdpm_rt_metric *m, const mdpm_rt_demo *d, size_t size)
{
    CHECK(d->len <= d->capacity && d->capacity <= m->n_pairs, "len %u, capacity %u", d->len,
          d->capacity);
    uint64_t total = 0;
    for (uint32_t i = 0; i < d->len; i++) {
        CHECK(d->samples[i].pair < m->n_pairs, "sample pair %u >= %u", d->samples[i].pair,
              m->n_pairs);
        CHECK(d->samples[i].count >= 1, "empty slot %u", i);
        for (uint32_t j = 0; j < i; j++)
            CHECK(d->samples[i].pair != d->samples[j].pair, "pair %u has two slots",
                  d->samples[i].pair);
        total += d->samples[i].count;
    }
    CHECK(total == d->total, "counts sum to %llu, total is %u", (unsigned long long)total,
          d->total);
    /* Each sample takes at least "x a" (three bytes) and its own line. */
    CHECK((uint64_t)d->total * 2 <= (uint64_t)size + 1, "%u samples from %zu bytes", d->total, size);
}

static void check_pi(const mdpm_rt_metric *m, int best, const mdpm_real *nhat,
                     const mdpm_real *pi, mdpm_real alpha)
{
    uint32_t na = m->n_actions;
    CHECK(best >= 0 && (uint32_t)best < na, "classify returned %d", best);
    double sum = 0;
    for (uint32_t a = 0; a < na; a++) {
        CHECK(isfinite(nhat[a]) && nhat[a] >= alpha, "nhat[%u] = %g", a, (double)nhat[a]);
        CHECK(pi[a] >= 0 && pi[a] <= 1, "pi[%u] = %g", a, (double)pi[a]);
        CHECK(nhat[a] <= nhat[best], "argmax %d is not the largest", best);
        sum += pi[a];
    }
    CHECK(fabs(sum - 1) <= 1e-9, "pi sums to %.17g", sum);
}

/* Everything that consumes a demonstration. */
static void consume(mdpm_ctx *ctx, fuzz_heap *h, const mdpm_rt_metric *m, mdpm_rt_demo *d,
                    uint64_t seed)
{
    uint32_t na = m->n_actions;
    /* exact-size heap arrays, so that ASan sees a write past n_actions */
    mdpm_real *nhat = malloc(na * sizeof *nhat), *pi = malloc(na * sizeof *pi);
    CHECK(nhat && pi, "out of memory");
    static const double sigmas[] = {0.5, 1e-300, 1e300};
    for (size_t k = 0; k < sizeof sigmas / sizeof sigmas[0]; k++)
        for (uint32_t x = 0; x < m->n_states; x++) {
            int best = mdpm_rt_classify(m, d, (mdpm_real)sigmas[k], 1e-3, x, nhat, pi);
            check_pi(m, best, nhat, pi, 1e-3);
            if (d->total) {
                best = mdpm_rt_classify(m, d, (mdpm_real)sigmas[k], 0, x, nhat, pi);
                check_pi(m, best, nhat, pi, 0);
            } else {
                CHECK(mdpm_rt_classify(m, d, 0.5, 0, x, nhat, pi) == MDPM_ERR_INVAL,
                      "alpha 0 with an empty demonstration is accepted");
            }
            mdpm_real v = mdpm_rt_variance(nhat, na);
            CHECK(v >= 0 && v <= 1, "variance %g", (double)v);
        }
    free(nhat);
    free(pi);
    void *work = malloc(mdpm_rt_workspace(m));
    CHECK(work != NULL, "out of memory");
    int q = mdpm_rt_query(m, d, 0.5, 1e-3, work);
    CHECK(q >= 0 && (uint32_t)q < m->n_states, "query returned %d", q);
    free(work);
    for (int s = MDPM_QUERY_VARIANCE; s <= MDPM_QUERY_RUNTIME; s++) {
        uint32_t st = UINT32_MAX;
        int rc = mdpm_query(ctx, m, d, s, 0.5, 1e-3, seed, &st);
        CHECK(rc == 0 && st < m->n_states, "strategy %d: rc %d, state %u", s, rc, st);
    }
    if (d->total) {
        mdpm_rt_sample before[15];
        uint32_t len = d->len, total = d->total;
        memcpy(before, d->samples, len * sizeof *before);
        double sigma = 0, ll = 1;
        int rc = mdpm_sigma_auto(ctx, m, d, 1e-3, &sigma, &ll);
        CHECK(rc == 0, "sigma auto failed: %d", rc);
        CHECK(ll <= 0 && isfinite(ll), "log-likelihood %g", ll);
        mdpm_sigma_choice c;
        CHECK(mdpm_sigma_choose(ctx, m, d, 1e-3, &c) == 0 && c.sigma == sigma, "sigma choose");
        int on_grid = 0;
        for (int i = 0; i < MDPM_SIGMA_GRID_LEN; i++)
            on_grid |= c.loo_sigma == mdpm_sigma_grid[i];
        CHECK(on_grid, "sigma %g is not on the grid", c.loo_sigma);
        {
            double top = c.floor > c.loo_sigma ? c.floor : c.loo_sigma;
            for (uint32_t h = 0; h < c.halved; h++)
                top /= 2;
            CHECK(sigma == top || (sigma == c.loo_sigma && !c.floored),
                  "sigma %g is not max(loo, floor) / 2^%u", sigma, c.halved);
        }
        CHECK(d->len == len && d->total == total && !memcmp(before, d->samples, len * sizeof *before),
              "sigma auto changed the demonstration");
        /* The same with an allocation failure somewhere inside. */
        unsigned long start = h->count;
        rc = mdpm_sigma_auto(ctx, m, d, 1e-3, &sigma, &ll);
        unsigned long allocs = h->count - start;
        if (allocs) {
            h->fail_at = h->count + 1 + seed % allocs;
            rc = mdpm_sigma_auto(ctx, m, d, 1e-3, &sigma, &ll);
            CHECK(rc == MDPM_ERR_NOMEM, "allocation failure in sigma auto gives %d", rc);
            h->fail_at = 0;
            CHECK(d->len == len && d->total == total &&
                      !memcmp(before, d->samples, len * sizeof *before),
                  "a failed sigma auto changed the demonstration");
        }
    }
}

static void fuzz_one(const uint8_t *data, size_t size)
{
    setup();
    uint64_t seed = mdpm_fnv1a64(data, size);
    uint32_t *pairs = malloc((size / 2 + 2) * sizeof *pairs); /* a sample takes >= 2 bytes */
    CHECK(pairs != NULL, "out of memory");
    /* runs 0..2: each metric, full capacity; run 3: metric 0 with 3 slots */
    for (int k = 0; k < N_METRICS + 1; k++) {
        const mdpm_rt_metric *m = &metrics[k < N_METRICS ? k : 0].view;
        fuzz_heap h;
        memset(&h, 0, sizeof h);
        mdpm_ctx *ctx = mdpm_ctx_new(fuzz_alloc, &h);
        CHECK(ctx != NULL, "no context");
        mdpm_ctx_set_mem_limit(ctx, 1u << 20);
        mdpm_rt_demo d;
        mdpm_rt_sample few[3];
        if (k < N_METRICS)
            CHECK(mdpm_demo_alloc(ctx, m, &d) == 0, "demo alloc failed");
        else
            mdpm_rt_demo_init(&d, few, 3);

        unsigned ref_line = 0;
        size_t npairs = 0;
        int want = ref_parse(m, data, size, d.capacity, &ref_line, pairs, &npairs);
        unsigned long before = h.count;
        int rc = mdpm_demo_parse(ctx, (const char *)data, size, FILE_NAME, m, &d);
        unsigned long allocs = h.count - before;
        if (k == 0)
            fuzz_expect(rc);
        CHECK(rc == want, "run %d (%u slots): the reader gives %d (%s), the reference %d at line %u",
              k, d.capacity, rc, mdpm_last_diag(ctx)->message, want, ref_line);
        if (rc == 0) {
            CHECK(mdpm_last_diag(ctx)->message[0] == 0, "success with a diagnostic: %s",
                  mdpm_last_diag(ctx)->message);
            check_demo(m, &d, size);
            check_same_samples(m, &d, pairs, npairs);
            if (k < N_METRICS)
                consume(ctx, &h, m, &d, seed);
        } else {
            fuzz_check_text_diag(ctx, rc, data, size, FILE_NAME);
            CHECK(mdpm_last_diag(ctx)->line == ref_line, "error at line %u, the reference says %u",
                  mdpm_last_diag(ctx)->line, ref_line);
            CHECK(d.len <= d.capacity, "len %u over capacity %u", d.len, d.capacity);
        }
        if (allocs) { /* the reader's own allocations (its name index) */
            mdpm_rt_demo_init(&d, d.samples, d.capacity);
            h.fail_at = h.count + 1 + seed % allocs;
            rc = mdpm_demo_parse(ctx, (const char *)data, size, FILE_NAME, m, &d);
            CHECK(rc == MDPM_ERR_NOMEM, "allocation failure in the reader gives %d", rc);
            fuzz_check_text_diag(ctx, rc, data, size, FILE_NAME);
            h.fail_at = 0;
        }
        if (k < N_METRICS)
            mdpm_demo_release(ctx, &d);
        CHECK(mdpm_ctx_mem_used(ctx) == 0, "%zu bytes still held", mdpm_ctx_mem_used(ctx));
        mdpm_ctx_free(ctx);
        CHECK(h.live_blocks == 0 && h.live_bytes == 0, "%zu blocks never returned", h.live_blocks);
    }
    free(pairs);
}
