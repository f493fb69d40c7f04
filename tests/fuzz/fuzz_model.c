/* SPDX-License-Identifier: MIT */
/*
 * fuzz_model.c -- the Cassandra MDP reader, mdpm_model_parse()
 * (formats/cassandra-mdp.md), against arbitrary bytes.
 *
 * Invariants checked on every input (docs/security.md):
 *   I3  no crash, no UB, no leak; the context is capped at 16 MiB, so an
 *       input that legally asks for more (`states: 16000 actions: 1`) must
 *       fail with MDPM_ERR_NOMEM, not allocate it; every allocation failure
 *       (injected at a point chosen from the input) gives MDPM_ERR_NOMEM and
 *       returns every byte.
 *   I4  a rejection is PARSE / LIMIT / NOMEM with file:line:col inside the
 *       input, and no model.
 *   M1  an accepted model is well formed: counts >= 1, P in [0, 1 + tol] with
 *       rows summing to 1 (renormalized), R and r finite, start a
 *       distribution, names valid, unique and found by the index lookups,
 *       discount in [0, 1], source_hash the FNV-1a of the input.
 *   M2  (small models) mdpm_model_write() output reads back bit for bit and
 *       writing it again gives the same text.
 *   P1  with mdpm_parse_opts.ignore_observations an MDP reads the same, and
 *       a POMDP that reads gives a well-formed MDP (rows within prob_tol).
 *   M3  (tiny models) mdpm_compile() gives finite, non-negative distances (or
 *       fails with MDPM_ERR_LIMIT and a reason), and every encoding of them
 *       is accepted by mdpm_rt_open() (I6) unless the writer refuses values
 *       too large for binary32 with MDPM_ERR_VALUE.
 */
#define _POSIX_C_SOURCE 200809L
#include <float.h>

#include "mdpm/mdpm.h"

static void fuzz_one(const uint8_t *data, size_t size);
#include "fuzz_common.h"

/* The context's cap.  Any cap does (`states: 16000 actions: 1` legally asks
 * for 4 GB); a small one keeps the fuzzer fast, since every input that
 * declares big tables pays for touching fresh pages. */
#define MEM_LIMIT (16u << 20)
#define ROUNDTRIP_CELLS 20000u /* n*n*m up to which M2 is checked */
#define FILE_NAME "fuzz.mdp"

static int name_ok(const char *s)
{
    size_t len = strlen(s);
    if (len == 0 || (s[0] >= '0' && s[0] <= '9') || s[0] == '+' || s[0] == '-' || s[0] == '.')
        return 0;
    if (!strcmp(s, "*") || !strcmp(s, "uniform") || !strcmp(s, "identity"))
        return 0;
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c == ' ' || (c >= '\t' && c <= '\r') || c == ':' || c == '#')
            return 0;
    }
    return mdpm_text_check(s, len) == len; /* no control byte, well-formed UTF-8 */
}

static void check_names(const mdpm_model *m, int action)
{
    char **names = action ? m->action_names : m->state_names;
    uint32_t count = action ? m->n_actions : m->n_states;
    long (*index)(const mdpm_model *, const char *) =
        action ? mdpm_model_action_index : mdpm_model_state_index;
    char idx[16];
    for (uint32_t i = 0; i < count; i++) {
        if (names) {
            CHECK(names[i] != NULL, "name %u is NULL", i);
            CHECK(name_ok(names[i]), "invalid %s name '%s'", action ? "action" : "state", names[i]);
            CHECK(index(m, names[i]) == (long)i, "name '%s' (%u) looks up as %ld", names[i], i,
                  index(m, names[i]));
        }
        if (i < 64 || i + 1 == count) {
            snprintf(idx, sizeof idx, "%u", (unsigned)i);
            CHECK(index(m, idx) == (long)i, "index '%s' looks up as %ld", idx, index(m, idx));
        }
    }
    snprintf(idx, sizeof idx, "%u", (unsigned)count);
    CHECK(index(m, idx) == -1, "index %s past the end is found", idx);
    CHECK(index(m, "") == -1 && index(m, "*") == -1, "'' or '*' is found as a name");
}

/* row_tol: how far a row may sum from 1 (rounding only, except in a
 * POMDP, whose rows are kept as written within prob_tol). */
static void check_model(const mdpm_model *m, const uint8_t *data, size_t size, double row_tol)
{
    uint32_t n = m->n_states, na = m->n_actions;
    CHECK(n >= 1 && na >= 1, "accepted %u states, %u actions", n, na);
    CHECK(16.0 * n * n * na <= MEM_LIMIT, "tables of %u x %u exceed the context limit", n, na);
    CHECK(m->P && m->R && m->r, "missing tables");
    CHECK(m->discount >= 0 && m->discount <= 1, "discount %g", m->discount);
    CHECK(m->values_cost == 0 || m->values_cost == 1, "values_cost %d", m->values_cost);
    size_t pairs = (size_t)n * na;
    double slack = 4.0 * (n + 1) * DBL_EPSILON;
    for (size_t p = 0; p < pairs; p++) {
        const double *row = m->P + p * n, *rrow = m->R + p * n;
        double sum = 0, er = 0, scale = 0;
        for (uint32_t t = 0; t < n; t++) {
            CHECK(row[t] >= 0 && row[t] <= 1 + 1e-5, "P[%zu][%u] = %g", p, t, row[t]);
            CHECK(isfinite(rrow[t]), "R[%zu][%u] = %g", p, t, rrow[t]);
            sum += row[t];
            er += row[t] * rrow[t];
            scale += fabs(row[t] * rrow[t]);
        }
        CHECK(fabs(sum - 1) <= slack + row_tol, "row %zu sums to %.17g", p, sum);
        CHECK(isfinite(m->r[p]), "expected reward r[%zu] = %g is not finite (R finite)", p,
              m->r[p]);
        CHECK(fabs(m->r[p] - er) <= 1e-12 * scale + 1e-300, "r[%zu] = %.17g, sum P R = %.17g", p,
              m->r[p], er);
    }
    if (m->start) {
        double sum = 0;
        for (uint32_t s = 0; s < n; s++) {
            CHECK(m->start[s] >= 0 && m->start[s] <= 1 + 1e-5, "start[%u] = %g", s, m->start[s]);
            sum += m->start[s];
        }
        CHECK(fabs(sum - 1) <= slack, "start sums to %.17g", sum);
    }
    check_names(m, 0);
    check_names(m, 1);
    CHECK(m->source_hash == mdpm_fnv1a64(data, size), "source_hash is not FNV-1a of the input");
}

static char *write_model(mdpm_ctx *ctx, const mdpm_model *m, size_t *len)
{
    char *text = NULL;
    FILE *f = open_memstream(&text, len);
    CHECK(f != NULL, "open_memstream failed");
    int rc = mdpm_model_write(ctx, m, f);
    CHECK(rc == 0, "mdpm_model_write failed: %d", rc);
    CHECK(fclose(f) == 0, "fclose of the memory stream failed");
    return text;
}

/* M2: the writer's output reads back bit for bit (formats/cassandra-mdp.md,
 * "The writer"). */
static void check_roundtrip(mdpm_ctx *ctx, const mdpm_model *m)
{
    size_t len, len2;
    char *text = write_model(ctx, m, &len);
    mdpm_model *b = NULL;
    int rc = mdpm_model_parse(ctx, text, len, "written.mdp", NULL, &b);
    CHECK(rc == 0, "the writer's output does not read back: %s:%u:%u: %s", mdpm_last_diag(ctx)->file,
          mdpm_last_diag(ctx)->line, mdpm_last_diag(ctx)->col, mdpm_last_diag(ctx)->message);
    uint32_t n = m->n_states, na = m->n_actions;
    size_t cells = (size_t)n * n * na;
    CHECK(b->n_states == n && b->n_actions == na, "counts change");
    CHECK(!memcmp(m->P, b->P, cells * sizeof(double)), "P changes in the round trip");
    CHECK(!memcmp(m->R, b->R, cells * sizeof(double)), "R changes in the round trip");
    CHECK(!memcmp(m->r, b->r, (size_t)n * na * sizeof(double)), "r changes in the round trip");
    CHECK(m->discount == b->discount, "discount changes");
    CHECK(!m->start == !b->start, "start appears or disappears");
    CHECK(!m->start || !memcmp(m->start, b->start, n * sizeof(double)), "start changes");
    CHECK(!m->state_names == !b->state_names && !m->action_names == !b->action_names,
          "names appear or disappear");
    for (uint32_t i = 0; m->state_names && i < n; i++)
        CHECK(!strcmp(m->state_names[i], b->state_names[i]), "state name %u changes", i);
    for (uint32_t i = 0; m->action_names && i < na; i++)
        CHECK(!strcmp(m->action_names[i], b->action_names[i]), "action name %u changes", i);
    char *text2 = write_model(ctx, b, &len2);
    CHECK(len == len2 && !memcmp(text, text2, len), "writing the read-back model differs");
    free(text2);
    free(text);
    mdpm_model_free(ctx, b);
}

/* M3: a tiny model compiles to finite distances (or fails with a reason),
 * and the writer either encodes them into a file the runtime accepts or
 * refuses values that no precision can hold. */
static void check_compile(mdpm_ctx *ctx, const mdpm_model *m)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.gamma = 0.9;
    o.ground_weight = 0.05;
    o.reward_weight = 0.05;
    o.max_iter = 25;
    o.threads = 1;
    o.tol = 1e-4;
    mdpm_metric *mt = NULL;
    int rc = mdpm_compile(ctx, m, &o, &mt);
    if (rc) { /* e.g. rewards so large that the metric overflows */
        CHECK(rc == MDPM_ERR_LIMIT || rc == MDPM_ERR_NOMEM, "compile of an accepted model: %d (%s)",
              rc, mdpm_last_diag(ctx)->message);
        CHECK(mdpm_last_diag(ctx)->message[0], "compile error %d without a message", rc);
        return;
    }
    uint32_t n = m->n_states, N = n * m->n_actions;
    double maxv = 0;
    for (size_t k = 0; k < (size_t)n * (n - 1) / 2; k++) {
        CHECK(isfinite(mt->d[k]) && mt->d[k] >= 0, "d*[%zu] = %g", k, mt->d[k]);
        maxv = fmax(maxv, mt->d[k]);
    }
    for (size_t k = 0; k < (size_t)N * (N - 1) / 2; k++) {
        CHECK(isfinite(mt->D[k]) && mt->D[k] >= 0, "D[%zu] = %g", k, mt->D[k]);
        maxv = fmax(maxv, mt->D[k]);
    }
    for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
        uint8_t *buf;
        size_t len;
        rc = mdpm_metric_encode(ctx, mt, m, prec, &buf, &len);
        if (rc) {
            CHECK(rc == MDPM_ERR_VALUE && maxv > 1e38, "encode (precision %d) of values up to %g: %d",
                  prec, maxv, rc);
            continue;
        }
        mdpm_rt_metric v;
        rc = mdpm_rt_open(&v, buf, len);
        CHECK(rc == 0, "the runtime refuses the writer's file (precision %d, values up to %g): %s",
              prec, maxv, mdpm_strerror(rc));
        mdpm_buffer_free(ctx, buf, len);
    }
    mdpm_metric_free(ctx, mt);
}

/* Seeds named "errN-pomdp-ok-*" are POMDPs that read with
 * ignore_observations; "errN-pomdp-*" fail with it too; "ok-*" read. */
static void expect_pomdp(int rc)
{
    const char *base = strrchr(fuzz_current, '/');
    base = base ? base + 1 : fuzz_current;
    const char *p = strstr(base, "-pomdp-");
    if (strncmp(base, "ok-", 3) == 0 || (p && strncmp(p, "-pomdp-ok-", 10) == 0))
        CHECK(rc == 0, "seed %s is refused with ignore_observations: %d", base, rc);
    else if (p && strncmp(base, "err", 3) == 0)
        CHECK(rc == -atoi(base + 3), "seed %s gives %d with ignore_observations", base, rc);
}

static void fuzz_one(const uint8_t *data, size_t size)
{
    fuzz_heap h;
    memset(&h, 0, sizeof h);
    mdpm_ctx *ctx = mdpm_ctx_new(fuzz_alloc, &h);
    CHECK(ctx != NULL, "no context");
    mdpm_ctx_set_mem_limit(ctx, MEM_LIMIT);
    const char *text = (const char *)data;

    mdpm_model *m = (mdpm_model *)&h; /* must be reset to NULL on failure */
    unsigned long before = h.count;
    int rc = mdpm_model_parse(ctx, text, size, FILE_NAME, NULL, &m);
    unsigned long allocs = h.count - before;
    int rc_plain = rc;
    fuzz_expect(rc);
    if (rc == 0) {
        CHECK(m != NULL, "success without a model");
        check_model(m, data, size, 0);
        size_t cells = (size_t)m->n_states * m->n_states * m->n_actions;
        if (cells <= ROUNDTRIP_CELLS)
            check_roundtrip(ctx, m);
        if (m->n_states <= 4 && m->n_actions <= 3)
            check_compile(ctx, m);
        mdpm_model_free(ctx, m);
    } else {
        CHECK(m == NULL, "failure %d leaves *out set", rc);
        fuzz_check_text_diag(ctx, rc, data, size, FILE_NAME);
    }
    CHECK(mdpm_ctx_mem_used(ctx) == 0, "%zu bytes still held after the model is freed",
          mdpm_ctx_mem_used(ctx));
    CHECK(mdpm_ctx_mem_peak(ctx) <= MEM_LIMIT, "peak %zu over the limit", mdpm_ctx_mem_peak(ctx));

    /* Fail one allocation of the same parse, and every one after it. */
    if (allocs > 0) {
        h.fail_at = h.count + 1 + mdpm_fnv1a64(data, size) % allocs;
        m = (mdpm_model *)&h;
        rc = mdpm_model_parse(ctx, text, size, FILE_NAME, NULL, &m);
        CHECK(h.failed > 0, "the injected failure was not reached (parse not deterministic?)");
        CHECK(rc == MDPM_ERR_NOMEM, "allocation failure gives %d (%s), not NOMEM", rc,
              mdpm_strerror(rc));
        CHECK(m == NULL, "failure leaves *out set");
        fuzz_check_text_diag(ctx, rc, data, size, FILE_NAME);
        CHECK(mdpm_ctx_mem_used(ctx) == 0, "%zu bytes leak when allocation %lu fails",
              mdpm_ctx_mem_used(ctx), h.fail_at - before);
        h.fail_at = 0;
    }

    /* P1: with ignore_observations an MDP reads the same; a POMDP that
     * reads is a well-formed MDP (rows within prob_tol, as written). */
    mdpm_parse_opts po;
    mdpm_parse_opts_default(&po);
    po.ignore_observations = 1;
    mdpm_model *mp = (mdpm_model *)&h;
    int rcp = mdpm_model_parse(ctx, text, size, FILE_NAME, &po, &mp);
    expect_pomdp(rcp);
    if (rcp == 0) {
        check_model(mp, data, size, 1e-5);
        if (rc_plain == 0) {
            mdpm_model *m0 = NULL;
            CHECK(mdpm_model_parse(ctx, text, size, FILE_NAME, NULL, &m0) == 0, "not deterministic");
            size_t cells = (size_t)m0->n_states * m0->n_states * m0->n_actions;
            /* P and R one by one: R has its own allocation since the reward
             * table can be dropped (mdpm_parse_opts.drop_reward_table), so
             * comparing 2 * cells from P read past P into whatever followed */
            CHECK(mp->n_states == m0->n_states && mp->n_actions == m0->n_actions &&
                      !memcmp(mp->P, m0->P, cells * sizeof(double)) &&
                      !memcmp(mp->R, m0->R, cells * sizeof(double)),
                  "ignore_observations changes an MDP");
            mdpm_model_free(ctx, m0);
        }
        mdpm_model_free(ctx, mp);
    } else {
        CHECK(mp == NULL, "failure %d leaves *out set", rcp);
        CHECK(rc_plain != 0, "an MDP that reads is refused with ignore_observations");
        fuzz_check_text_diag(ctx, rcp, data, size, FILE_NAME);
    }
    CHECK(mdpm_ctx_mem_used(ctx) == 0, "%zu bytes still held (ignore_observations)",
          mdpm_ctx_mem_used(ctx));
    mdpm_ctx_free(ctx);
    CHECK(h.live_blocks == 0 && h.live_bytes == 0, "%zu blocks (%zu bytes) never returned",
          h.live_blocks, h.live_bytes);
}
