/* SPDX-License-Identifier: MIT */
/*
 * test_learner.c -- the default learner (format 1.2): the learner section
 * (formats/mdpm-metric.md, "Learner section (format 1.2)" and check 11 of
 * "What a reader checks"), the runtime's use of it (mdpm_rt.h, "the default
 * learner": mdpm_rt_learner_of, mdpm_rt_hops, mdpm_rt_kernel,
 * mdpm_rt_classify_with, mdpm_rt_query_with) and the host's choice and
 * writer (mdpm.h: mdpm_learner_choose, mdpm_learner_attach) and the host's
 * use of a row's UNDECIDED flag (mdpm.h: mdpm_learner_pick).
 *
 * Every expected value is computed here, independently of the code under
 * test: hop distances by Floyd-Warshall on the model's transition table (and
 * by closed forms: |x - y| on a chain, the Manhattan distance on a grid),
 * n-hat by the formulas of the header written out with libm's exp, the row
 * of the bandwidth table by counting distinct states by hand, error codes
 * from the spec's list.  Learners for the runtime tests are built by hand
 * (mdpm_learner with our own rows and hop codes) so the table's contents
 * are known exactly; hand-built metrics use multiples of 1/64 so the f32
 * file stores them exactly (rt_testutil.h).  Every row gives its two
 * bandwidths different values, so reading the other member's is caught.
 * mdpm_learner_pick's leave-one-out is recomputed twice: through
 * mdpm_rt_classify_with on a demonstration rebuilt without the left-out
 * occurrence, and through the formulas with libm's exp; which member wins
 * is derived by hand from the fixture (test_pick_undecided).
 *
 * test_check_order holds the reader to the spec's order of checks 10 and 11
 * (a file failing both must report check 10's MDPM_ERR_VALUE);
 * test_choose_behaviour is a behavioural check of a design claim, not of a
 * formula (see there).
 */
#include "rt_testutil.h"

#include "mdpm/mdpm_format.h"

/* ------------------------------------------------------------ utilities */

static uint32_t rd32(const uint8_t *p) { return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24; }
static uint32_t rd16(const uint8_t *p) { return (uint32_t)p[0] | (uint32_t)p[1] << 8; }
static void wr32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> 8 * i);
}
static void wr16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static uint32_t fbits(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}

/* The CRC covers [0, 28) ++ [32, file_bytes). */
static uint32_t own_crc(const uint8_t *p, size_t len)
{
    uint32_t c = mdpm_crc32(0, p, 28);
    return mdpm_crc32(c, p + 32, len - 32);
}
static void fix_crc(uint8_t *p, size_t len) { wr32(p + 28, own_crc(p, len)); }

/* Directory entry i, and the learner section (entry 10's payload). */
static uint8_t *dir(uint8_t *p, uint32_t i) { return p + 128 + 16 * i; }
static uint8_t *lsec(uint8_t *p) { return p + rd32(dir(p, 10) + 8); }

/* Two names, either possibly NULL (a file without names). */
static void same_name(const char *a, const char *b)
{
    if (!a || !b)
        assert_ptr_equal(a, b);
    else
        assert_string_equal(a, b);
}

static size_t pad8(size_t v) { return (v + 7) & ~(size_t)7; }

/* Errors of checks 1-6 (the ones that come before or are the CRC). */
static int early_error(int rc)
{
    return rc == MDPM_ERR_TRUNCATED || rc == MDPM_ERR_MAGIC || rc == MDPM_ERR_VERSION ||
           rc == MDPM_ERR_ENDIAN || rc == MDPM_ERR_FLOAT || rc == MDPM_ERR_SIZE || rc == MDPM_ERR_HEADER ||
           rc == MDPM_ERR_CRC;
}

/* A model with deterministic transitions next[x * m + a]. */
static mdpm_model *det_model(mdpm_ctx *ctx, uint32_t n, uint32_t m, const uint32_t *next)
{
    double *P = calloc((size_t)n * m * n, sizeof *P);
    assert_non_null(P);
    for (uint32_t p = 0; p < n * m; p++)
        P[(size_t)p * n + next[p]] = 1.0;
    mdpm_model *md = NULL;
    assert_int_equal(mdpm_model_new(ctx, n, m, P, NULL, NULL, NULL, &md), 0);
    free(P);
    return md;
}

static mdpm_metric *compile_model(mdpm_ctx *ctx, const mdpm_model *md)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.threads = 1;
    mdpm_metric *mt = NULL;
    assert_int_equal(mdpm_compile(ctx, md, &o, &mt), 0);
    return mt;
}

static void encode_file(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *md, int store, int prec,
                        int names, uint8_t **buf, size_t *len)
{
    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.precision = prec;
    eo.store = store;
    eo.names = names ? md : NULL;
    eo.model = md;
    assert_int_equal(mdpm_metric_encode_opts(ctx, mt, &eo, buf, len), 0);
}

/* Reference hop distances: Floyd-Warshall over the undirected support graph
 * (edge x-y wherever P(x,a,y) > 0 or P(y,a,x) > 0), full n x n; unreachable
 * pairs get H, H = largest finite + 1 if some pair is unreachable, else the
 * largest finite, at least 1. */
static uint32_t *ref_hops(const mdpm_model *md, uint32_t *H_out)
{
    uint32_t n = md->n_states, m = md->n_actions;
    const uint32_t INF = UINT32_MAX / 4;
    uint32_t *d = malloc((size_t)n * n * sizeof *d);
    assert_non_null(d);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++)
            d[x * n + y] = x == y ? 0 : INF;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t a = 0; a < m; a++)
            for (uint32_t y = 0; y < n; y++)
                if (x != y && md->P[((size_t)x * m + a) * n + y] > 0)
                    d[x * n + y] = d[y * n + x] = 1;
    for (uint32_t k = 0; k < n; k++)
        for (uint32_t i = 0; i < n; i++)
            for (uint32_t j = 0; j < n; j++)
                if (d[i * n + k] + d[k * n + j] < d[i * n + j])
                    d[i * n + j] = d[i * n + k] + d[k * n + j];
    uint32_t far = 0, unreach = 0;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++) {
            if (d[x * n + y] >= INF)
                unreach = 1;
            else if (d[x * n + y] > far)
                far = d[x * n + y];
        }
    uint32_t H = far + unreach;
    if (H < 1)
        H = 1;
    for (size_t k = 0; k < (size_t)n * n; k++)
        if (d[k] >= INF)
            d[k] = H;
    *H_out = H;
    return d;
}

/* A learner built by hand: rows given, hop codes from a full n x n matrix. */
/* mdpm_learner_pick for the kernels' tests: the goal member, which a
 * file with a goal table may also choose (test_goals.c tests it), is
 * released again, so that why describes the kernel and owns nothing. */
static int pick_kernel(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, mdpm_learner_why *why)
{
    int rc = mdpm_learner_pick(ctx, m, d, why);
    mdpm_learner_why_free(ctx, why);
    return rc;
}

static void hand_learner(mdpm_learner *l, uint32_t n, const uint32_t *full, uint32_t H, uint32_t rows,
                         const mdpm_learner_row *rw, uint32_t prior, double alpha)
{
    memset(l, 0, sizeof *l);
    l->rows = rows;
    for (uint32_t r = 0; r < rows; r++)
        l->row[r] = rw[r];
    l->prior = prior;
    l->alpha = alpha;
    l->tasks = 24;
    l->score_pairs = 0.5;
    l->score_hops = 0.625;
    l->score_se = 0.0625;
    l->n_states = n;
    l->hop_max = H;
    size_t T = (size_t)n * (n - 1) / 2;
    l->hops = malloc((T + 1) * sizeof *l->hops);
    assert_non_null(l->hops);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++)
            l->hops[tri(n, x, y)] = full[x * n + y];
}

/* |x - y|, n x n (a chain's hop distances). */
static uint32_t *chain_hops(uint32_t n)
{
    uint32_t *h = malloc((size_t)n * n * sizeof *h);
    assert_non_null(h);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++)
            h[x * n + y] = x > y ? x - y : y - x;
    return h;
}

/* rows: {k_max, member, undecided, sigma_hops, sigma_pairs, score_hops, score_pairs}
 * (the scores are the host's, not in the file) */
static const mdpm_learner_row one_row_hops[1] = {{UINT32_MAX, MDPM_MEMBER_HOPS, 0, 1.0, 0.5, 0.5, 0.5}};

/* ------------------------------------------------------------- 1. hops */

/* compile + encode + choose + attach + open; the hop codes against the
 * reference (and against `want`, a closed form, when given). */
static void hops_pipeline(const char *what, mdpm_model *md, const uint32_t *want, uint32_t want_H)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    uint32_t n = md->n_states, H;
    uint32_t *ref = ref_hops(md, &H);
    if (want) {
        for (size_t k = 0; k < (size_t)n * n; k++)
            if (ref[k] != want[k])
                fail_msg("%s: reference hops disagree with the closed form at %zu", what, k);
        assert_int_equal(H, want_H);
    }
    mdpm_metric *mt = compile_model(ctx, md);
    uint8_t *buf, *ab;
    size_t len, alen;
    encode_file(ctx, mt, md, MDPM_STORE_PAIRS, MDPM_PREC_U16, 1, &buf, &len);
    mdpm_learner l;
    assert_int_equal(mdpm_learner_choose(ctx, md, mt, NULL, &l), 0);
    if (l.hop_max != H)
        fail_msg("%s: hop_max %u, want %u", what, l.hop_max, H);
    assert_int_equal(l.n_states, n);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++)
            if (l.hops[tri(n, x, y)] != ref[x * n + y])
                fail_msg("%s: learner hops(%u,%u) = %u, want %u", what, x, y, l.hops[tri(n, x, y)],
                         ref[x * n + y]);
    assert_int_equal(mdpm_learner_attach(ctx, buf, len, &l, &ab, &alen), 0);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, ab, alen), 0);
    assert_non_null(v.learner);
    assert_true(v.flags & MDPM_FLAG_LEARNER);
    const uint8_t *q = v.learner;
    assert_int_equal(rd32(q + 4), H);
    assert_int_equal(q[8], H <= 255 ? 1 : H <= 65535 ? 2 : 4);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++) {
            uint32_t got = mdpm_rt_hops(&v, x, y);
            if (got != ref[x * n + y])
                fail_msg("%s: mdpm_rt_hops(%u,%u) = %u, want %u", what, x, y, got, ref[x * n + y]);
        }
    /* names, when the model has them, survive the move */
    for (uint32_t x = 0; x < n; x++)
        if (md->state_names)
            same_name(mdpm_rt_state_name(&v, x), md->state_names[x]);
    for (uint32_t a = 0; a < md->n_actions; a++)
        if (md->action_names)
            same_name(mdpm_rt_action_name(&v, a), md->action_names[a]);
    mdpm_buffer_free(ctx, ab, alen);
    mdpm_buffer_free(ctx, buf, len);
    mdpm_learner_free(ctx, &l);
    assert_null(l.hops);
    mdpm_metric_free(ctx, mt);
    free(ref);
    mdpm_ctx_free(ctx);
}

static void test_hops_chain(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    /* 5-state chain: action 0 moves right (the end stays), action 1 stays.
     * Edges are directed in P, undirected for hops: h = |x - y|, H = 4. */
    uint32_t next[10];
    for (uint32_t x = 0; x < 5; x++) {
        next[x * 2] = x < 4 ? x + 1 : 4;
        next[x * 2 + 1] = x;
    }
    mdpm_model *md = det_model(ctx, 5, 2, next);
    uint32_t *want = chain_hops(5);
    hops_pipeline("chain 5", md, want, 4);
    free(want);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

static void test_hops_unreachable(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    /* components {0,1,2,3} (a chain, right moves), {4,5} (a swap), {6}
     * alone: largest finite 3, some pair unreachable, so H = 4 */
    uint32_t next[14];
    for (uint32_t x = 0; x < 7; x++) {
        next[x * 2 + 1] = x;
        next[x * 2] = x < 3 ? x + 1 : x == 4 ? 5 : x == 5 ? 4 : x;
    }
    mdpm_model *md = det_model(ctx, 7, 2, next);
    uint32_t want[49];
    for (uint32_t x = 0; x < 7; x++)
        for (uint32_t y = 0; y < 7; y++) {
            uint32_t cx = x < 4 ? 0 : x < 6 ? 1 : 2, cy = y < 4 ? 0 : y < 6 ? 1 : 2;
            want[x * 7 + y] = x == y ? 0 : cx != cy ? 4 : x > y ? x - y : y - x;
        }
    hops_pipeline("three components", md, want, 4);
    mdpm_model_free(ctx, md);

    /* a 3-cycle and an isolated state: largest finite 1, H = 2 */
    uint32_t next2[8] = {1, 0, 2, 1, 0, 2, 3, 3};
    md = det_model(ctx, 4, 2, next2);
    uint32_t want2[16] = {0, 1, 1, 2, 1, 0, 1, 2, 1, 1, 0, 2, 2, 2, 2, 0};
    hops_pipeline("cycle and isolated", md, want2, 2);
    mdpm_model_free(ctx, md);

    /* nothing connected: no finite pair, H = 0 + 1 = 1 and every code 1 */
    uint32_t next3[6] = {0, 0, 1, 1, 2, 2};
    md = det_model(ctx, 3, 2, next3);
    uint32_t want3[9] = {0, 1, 1, 1, 0, 1, 1, 1, 0};
    hops_pipeline("all isolated", md, want3, 1);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

static void test_hops_grid_random(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    /* a 4 x 3 grid with slip: every move reaches a neighbour, so h is the
     * Manhattan distance and H = 3 + 2 */
    mdpm_model *md = NULL;
    assert_int_equal(mdpm_gen_grid(ctx, 4, 3, 0.2, &md), 0);
    uint32_t n = 12, want[144];
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++) {
            int dr = (int)(x / 4) - (int)(y / 4), dc = (int)(x % 4) - (int)(y % 4);
            want[x * n + y] = (uint32_t)(abs(dr) + abs(dc));
        }
    hops_pipeline("grid 4x3", md, want, 5);
    mdpm_model_free(ctx, md);
    /* sparse random models (one or two successors a row): possibly
     * disconnected; against Floyd-Warshall only */
    for (uint64_t seed = 3; seed < 6; seed++) {
        assert_int_equal(mdpm_gen_random(ctx, 12, 3, 0.05, 0.15, seed, &md), 0);
        hops_pipeline("random 12x3 sparse", md, NULL, 0);
        mdpm_model_free(ctx, md);
    }
    mdpm_ctx_free(ctx);
}

/* hop_bytes 1, 2, 4 chosen from H, and the codes read back through each. */
static void test_hop_widths(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 5, 2);
    fill_generic(&t, 1);
    tm_encode(&t, MDPM_PREC_F32, &tv);
    static const uint32_t Hs[] = {1, 255, 256, 300, 65535, 65536, 70000, 0xFFFFFFFFu};
    for (size_t c = 0; c < sizeof Hs / sizeof Hs[0]; c++) {
        uint32_t H = Hs[c], full[25];
        for (uint32_t x = 0; x < 5; x++)
            for (uint32_t y = 0; y < 5; y++)
                full[x * 5 + y] = x == y ? 0 : 1u + (uint32_t)(((uint64_t)(H - 1) * (x + y)) / 8u);
        full[0 * 5 + 4] = full[4 * 5 + 0] = H; /* the largest code itself */
        mdpm_learner l;
        hand_learner(&l, 5, full, H, 1, one_row_hops, MDPM_PRIOR_LABELS, 1e-3);
        uint8_t *ab;
        size_t alen;
        assert_int_equal(mdpm_learner_attach(t.ctx, tv.buf, tv.len, &l, &ab, &alen), 0);
        mdpm_rt_metric v;
        assert_int_equal(mdpm_rt_open(&v, ab, alen), 0);
        uint32_t hb = H <= 255 ? 1 : H <= 65535 ? 2 : 4;
        assert_int_equal(v.learner[8], hb);
        assert_int_equal(rd32(dir(ab, 10) + 12), 32 + 16 + 10 * hb);
        for (uint32_t x = 0; x < 5; x++)
            for (uint32_t y = 0; y < 5; y++)
                if (mdpm_rt_hops(&v, x, y) != full[x * 5 + y])
                    fail_msg("H %u: hops(%u,%u) = %u, want %u", H, x, y, mdpm_rt_hops(&v, x, y),
                             full[x * 5 + y]);
        /* a code above H is refused, whatever the width */
        if (H < 0xFFFFFFFFu) {
            uint8_t *q = lsec(ab) + 32 + 16;
            uint32_t k = (uint32_t)tri(5, 1, 3), v1 = H + 1;
            for (uint32_t b = 0; b < hb; b++)
                q[k * hb + b] = (uint8_t)(v1 >> (8 * b));
            fix_crc(ab, alen);
            int rc = mdpm_rt_open(&v, ab, alen);
            if (((uint64_t)H + 1) >> (8 * hb))
                assert_int_equal(rc, 0); /* H + 1 wraps to 0 in hb bytes */
            else
                assert_int_equal(rc, MDPM_ERR_VALUE);
        }
        mdpm_buffer_free(t.ctx, ab, alen);
        free(l.hops);
    }
    tv_free(&t, &tv);
    tm_free(&t);
}

/* ----------------------------------------------- 2. classify_with by hand */

/* The runtime's n-hat for our hand-built 4-state, 2-action file with a
 * chain's hops; sigma, alpha, member, prior as asked. */
static void ref_nhat(const tmet *t, const uint32_t *hops, const uint32_t *cnt, int member, int prior,
                     double sigma, double alpha, uint32_t x, double *nhat)
{
    uint32_t m = t->m, c = 0, ca[16] = {0};
    for (uint32_t p = 0; p < t->N; p++) {
        ca[p % m] += cnt[p];
        c += cnt[p];
    }
    for (uint32_t a = 0; a < m; a++) {
        double s = 0;
        for (uint32_t p = 0; p < t->N; p++) {
            if (!cnt[p])
                continue;
            if (member == MDPM_MEMBER_PAIRS)
                s += exp(-t->D[(size_t)(x * m + a) * t->N + p] / sigma) * cnt[p];
            else if (p % m == a)
                s += exp(-(double)hops[x * t->n + p / m] / sigma) * cnt[p];
        }
        double al = prior == MDPM_PRIOR_UNIFORM ? alpha : alpha * m * (ca[a] + 1.0 / m) / (c + 1.0);
        nhat[a] = s + al;
    }
}

/* The 4 x 2 file of the hand tests, with a chain's hop codes attached. */
static void hand_file(tmet *t, tview *base, uint8_t **ab, size_t *alen, mdpm_rt_metric *v)
{
    tm_init(t, 4, 2);
    fill_generic(t, 2);
    tm_encode(t, MDPM_PREC_F32, base);
    uint32_t *h = chain_hops(4);
    mdpm_learner l;
    static const mdpm_learner_row rw[2] = {{2, MDPM_MEMBER_HOPS, 0, 1.0, 0.25, 0.5, 0.5},
                                           {UINT32_MAX, MDPM_MEMBER_PAIRS, 0, 0.75, 0.5, 0.5, 0.75}};
    hand_learner(&l, 4, h, 3, 2, rw, MDPM_PRIOR_LABELS, 0.1);
    assert_int_equal(mdpm_learner_attach(t->ctx, base->buf, base->len, &l, ab, alen), 0);
    assert_int_equal(mdpm_rt_open(v, *ab, *alen), 0);
    free(l.hops);
    free(h);
}

static void test_classify_with_hand(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    uint8_t *ab;
    size_t alen;
    mdpm_rt_metric v;
    hand_file(&t, &tv, &ab, &alen, &v);

    /* demo: (0,0) twice, (1,1) once, (3,0) once: c_0 = 3, c_1 = 1, c = 4 */
    mdpm_rt_sample st[8];
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, st, 8);
    assert_int_equal(mdpm_rt_demo_add(&d, &v, 0, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &v, 1, 1), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &v, 0, 0), 0);
    assert_int_equal(mdpm_rt_demo_add(&d, &v, 3, 0), 0);
    mdpm_real nh[2], pi[2];

    /* hops member, label prior, sigma 1, alpha 0.1:
     *   alpha_0 = 0.1 * 2 * (3 + 1/2) / 5 = 0.14, alpha_1 = 0.1 * 2 * (1 + 1/2) / 5 = 0.06 */
    mdpm_rt_learner L = {MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, 1.0, 0.1};
    /* state 2: h(2,0) = 2, h(2,3) = 1 for label 0; h(2,1) = 1 for label 1 */
    int r = mdpm_rt_classify_with(&v, &d, &L, 2, nh, pi);
    double w0 = 2 * exp(-2.0) + exp(-1.0) + 0.14, w1 = exp(-1.0) + 0.06;
    CHECK_CLOSE(nh[0], w0, 1e-12, 0);
    CHECK_CLOSE(nh[1], w1, 1e-12, 0);
    CHECK_CLOSE(pi[0], w0 / (w0 + w1), 1e-12, 0);
    CHECK_CLOSE(pi[1], w1 / (w0 + w1), 1e-12, 0);
    assert_int_equal(r, 0);
    /* state 1: label 0 from h(1,0) = 1 (twice) and h(1,3) = 2; label 1 at h 0:
     * 2/e + 1/e^2 + 0.14 = 1.0111 < 1 + 0.06: the state's own label wins */
    r = mdpm_rt_classify_with(&v, &d, &L, 1, nh, pi);
    w0 = 2 * exp(-1.0) + exp(-2.0) + 0.14;
    w1 = 1 + 0.06;
    CHECK_CLOSE(nh[0], w0, 1e-12, 0);
    CHECK_CLOSE(nh[1], w1, 1e-12, 0);
    assert_int_equal(r, 1);
    /* state 3, sigma 1/2: label 0 from h 3 (twice) and h 0; label 1 from h 2 */
    L.sigma = 0.5;
    r = mdpm_rt_classify_with(&v, &d, &L, 3, nh, NULL);
    CHECK_CLOSE(nh[0], 2 * exp(-6.0) + 1 + 0.14, 1e-12, 0);
    CHECK_CLOSE(nh[1], exp(-4.0) + 0.06, 1e-12, 0);
    assert_int_equal(r, 0);
    /* a subnormal sigma: h/sigma is +inf (kernel 0) except at h = 0, where
     * 0 * inf is read as distance 0 (kernel 1), as mdpm_rt_classify does */
    L.sigma = 4.9406564584124654e-324;
    r = mdpm_rt_classify_with(&v, &d, &L, 0, nh, NULL);
    CHECK_CLOSE(nh[0], 2.14, 1e-15, 0);
    CHECK_CLOSE(nh[1], 0.06, 1e-15, 0);
    assert_int_equal(r, 0);
    /* uniform prior: alpha_a = alpha; state 2, sigma 1 */
    L.sigma = 1.0;
    L.prior = MDPM_PRIOR_UNIFORM;
    r = mdpm_rt_classify_with(&v, &d, &L, 2, nh, pi);
    CHECK_CLOSE(nh[0], 2 * exp(-2.0) + exp(-1.0) + 0.1, 1e-12, 0);
    CHECK_CLOSE(nh[1], exp(-1.0) + 0.1, 1e-12, 0);

    /* every state, both members, both priors, several sigmas and alphas,
     * against the reference loop (libm exp over the full matrices) */
    uint32_t cnt[8];
    demo_counts(&d, t.N, cnt);
    uint32_t *hops = chain_hops(4);
    static const double sig[] = {0.05, 0.3, 1, 2.5, 40};
    static const double alp[] = {0, 1e-3, 0.1, 2};
    for (int member = 0; member < 2; member++)
        for (int prior = 0; prior < 2; prior++)
            for (size_t s = 0; s < 5; s++)
                for (size_t a = 0; a < 4; a++) {
                    mdpm_rt_learner l2 = {(uint32_t)member, (uint32_t)prior, sig[s], alp[a]};
                    for (uint32_t x = 0; x < 4; x++) {
                        double want[2], tot;
                        ref_nhat(&t, hops, cnt, member, prior, sig[s], alp[a], x, want);
                        r = mdpm_rt_classify_with(&v, &d, &l2, x, nh, pi);
                        tot = want[0] + want[1];
                        for (int b = 0; b < 2; b++) {
                            CHECK_CLOSE(nh[b], want[b], 1e-12, 1e-300);
                            if (tot > 0)
                                CHECK_CLOSE(pi[b], want[b] / tot, 1e-12, 1e-300);
                        }
                        assert_true(argmax_ok(want, 2, r, tie_rtol(8), 0));
                    }
                }

    /* the pairs member with the uniform prior is exactly mdpm_rt_classify */
    for (size_t s = 0; s < 5; s++)
        for (size_t a = 0; a < 4; a++) {
            mdpm_rt_learner l2 = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, sig[s], alp[a]};
            for (uint32_t x = 0; x < 4; x++) {
                mdpm_real n1[2], p1[2], n2[2], p2[2];
                int r1 = mdpm_rt_classify_with(&v, &d, &l2, x, n1, p1);
                int r2 = mdpm_rt_classify(&v, &d, sig[s], alp[a], x, n2, p2);
                assert_int_equal(r1, r2);
                assert_memory_equal(n1, n2, sizeof n1);
                assert_memory_equal(p1, p2, sizeof p1);
            }
        }

    /* the pairs member with the label prior: our own sum over the reader's D */
    {
        mdpm_rt_learner l2 = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_LABELS, 0.7, 0.25};
        for (uint32_t x = 0; x < 4; x++) {
            double want[2];
            for (uint32_t a = 0; a < 2; a++) {
                double s = 0;
                for (uint32_t k = 0; k < d.len; k++)
                    s += exp(-(double)mdpm_rt_pair_dist(&v, x * 2 + a, d.samples[k].pair) / 0.7) *
                         d.samples[k].count;
                uint32_t ca = a == 0 ? 3 : 1;
                want[a] = s + 0.25 * 2 * (ca + 0.5) / 5.0;
            }
            r = mdpm_rt_classify_with(&v, &d, &l2, x, nh, pi);
            CHECK_CLOSE(nh[0], want[0], 1e-12, 0);
            CHECK_CLOSE(nh[1], want[1], 1e-12, 0);
            assert_true(argmax_ok(want, 2, r, tie_rtol(8), 0));
        }
    }

    /* where no kernel reaches (tiny sigma), the label prior gives the most
     * frequent label, not a tie: demo (0,1) x2, (1,0), (3,1) -> label 1 */
    {
        mdpm_rt_sample s2[8];
        mdpm_rt_demo d2;
        mdpm_rt_demo_init(&d2, s2, 8);
        assert_int_equal(mdpm_rt_demo_add(&d2, &v, 0, 1), 0);
        assert_int_equal(mdpm_rt_demo_add(&d2, &v, 0, 1), 0);
        assert_int_equal(mdpm_rt_demo_add(&d2, &v, 1, 0), 0);
        assert_int_equal(mdpm_rt_demo_add(&d2, &v, 3, 1), 0);
        mdpm_rt_learner l2 = {MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, 1e-3, 0.1};
        r = mdpm_rt_classify_with(&v, &d2, &l2, 2, nh, pi);
        assert_int_equal(r, 1);
        CHECK_CLOSE(nh[0], 0.1 * 2 * 1.5 / 5, 1e-12, 0);
        CHECK_CLOSE(nh[1], 0.1 * 2 * 3.5 / 5, 1e-12, 0);
        assert_int_equal(mdpm_rt_top_count(pi, 2), 1);
        l2.prior = MDPM_PRIOR_UNIFORM; /* a tie then, to the lowest index */
        r = mdpm_rt_classify_with(&v, &d2, &l2, 2, nh, pi);
        assert_int_equal(r, 0);
        assert_int_equal(mdpm_rt_top_count(pi, 2), 2);
    }

    /* argument errors */
    {
        mdpm_rt_learner e;
        static const double bad_sigma[] = {0, -0.0, -1, NAN, INFINITY, -INFINITY};
        for (int member = 0; member < 2; member++)
            for (int prior = 0; prior < 2; prior++) {
                for (size_t k = 0; k < 6; k++) {
                    e = (mdpm_rt_learner){(uint32_t)member, (uint32_t)prior, bad_sigma[k], 0.1};
                    assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, 0, nh, pi), MDPM_ERR_INVAL);
                }
                static const double bad_alpha[] = {-1e-9, NAN, INFINITY, 2 * MDPM_RT_ALPHA_MAX};
                for (size_t k = 0; k < 4; k++) {
                    e = (mdpm_rt_learner){(uint32_t)member, (uint32_t)prior, 1, bad_alpha[k]};
                    assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, 0, nh, pi), MDPM_ERR_INVAL);
                }
                /* the largest alpha: n-hat large but finite, pi the prior's
                 * (uniform, or the label frequencies (c_a + 1/m)/(c + 1)) */
                e = (mdpm_rt_learner){(uint32_t)member, (uint32_t)prior, 1, MDPM_RT_ALPHA_MAX};
                assert_true(mdpm_rt_classify_with(&v, &d, &e, 0, nh, pi) >= 0);
                for (uint32_t a = 0; a < v.n_actions; a++) {
                    assert_true(nh[a] >= MDPM_RT_ALPHA_MAX / (d.total + 1) && nh[a] <= v.n_actions * MDPM_RT_ALPHA_MAX);
                    assert_true(pi[a] > 0 && pi[a] < 1);
                }
                e = (mdpm_rt_learner){(uint32_t)member, (uint32_t)prior, 1, 0.1};
                assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, 4, nh, pi), MDPM_ERR_RANGE);
                assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, UINT32_MAX, nh, pi), MDPM_ERR_RANGE);
                /* alpha 0 with an empty demonstration */
                mdpm_rt_demo z;
                mdpm_rt_demo_init(&z, NULL, 0);
                e.alpha = 0;
                assert_int_equal(mdpm_rt_classify_with(&v, &z, &e, 0, nh, pi), MDPM_ERR_INVAL);
                e.alpha = 0.5; /* but fine with alpha > 0: the prior alone */
                r = mdpm_rt_classify_with(&v, &z, &e, 0, nh, pi);
                assert_int_equal(r, 0);
                CHECK_CLOSE(nh[0], 0.5, 1e-15, 0);
                CHECK_CLOSE(nh[1], 0.5, 1e-15, 0);
            }
        e = (mdpm_rt_learner){2, MDPM_PRIOR_UNIFORM, 1, 0.1};
        assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, 0, nh, pi), MDPM_ERR_INVAL);
        e = (mdpm_rt_learner){2, MDPM_PRIOR_LABELS, 1, 0.1};
        assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, 0, nh, pi), MDPM_ERR_INVAL);
        e = (mdpm_rt_learner){MDPM_MEMBER_PAIRS, 2, 1, 0.1};
        assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, 0, nh, pi), MDPM_ERR_INVAL);
        e = (mdpm_rt_learner){MDPM_MEMBER_HOPS, 7, 1, 0.1};
        assert_int_equal(mdpm_rt_classify_with(&v, &d, &e, 0, nh, pi), MDPM_ERR_INVAL);
        /* the hops member needs a learner section; the pairs member does not */
        e = (mdpm_rt_learner){MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, 1, 0.1};
        assert_int_equal(mdpm_rt_classify_with(&tv.v, &d, &e, 0, nh, pi), MDPM_ERR_NO_LEARNER);
        e.prior = MDPM_PRIOR_UNIFORM;
        assert_int_equal(mdpm_rt_classify_with(&tv.v, &d, &e, 0, nh, pi), MDPM_ERR_NO_LEARNER);
        e.member = MDPM_MEMBER_PAIRS;
        e.prior = MDPM_PRIOR_LABELS;
        assert_true(mdpm_rt_classify_with(&tv.v, &d, &e, 0, nh, pi) >= 0);
        mdpm_rt_learner got;
        assert_int_equal(mdpm_rt_learner_of(&tv.v, &d, &got), MDPM_ERR_NO_LEARNER);
        assert_int_equal(mdpm_rt_hops(&tv.v, 0, 3), 0);
        assert_string_not_equal(mdpm_strerror(MDPM_ERR_NO_LEARNER), "unknown error");
    }
    free(hops);
    mdpm_buffer_free(t.ctx, ab, alen);
    tv_free(&t, &tv);
    tm_free(&t);
}

/* mdpm_rt_kernel, one pair at a time */
static void test_kernel(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    uint8_t *ab;
    size_t alen;
    mdpm_rt_metric v;
    hand_file(&t, &tv, &ab, &alen, &v);
    mdpm_rt_learner lp = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_LABELS, 0.375, 0.1};
    mdpm_rt_learner lh = {MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, 0.75, 0.1};
    for (uint32_t i = 0; i < t.N; i++)
        for (uint32_t j = 0; j < t.N; j++) {
            CHECK_CLOSE(mdpm_rt_kernel(&v, &lp, i, j), exp(-t.D[i * t.N + j] / 0.375), 1e-14, 0);
            uint32_t x = i / 2, y = j / 2;
            double hx = x > y ? x - y : y - x;
            double want = i % 2 == j % 2 ? exp(-hx / 0.75) : 0.0;
            mdpm_real got = mdpm_rt_kernel(&v, &lh, i, j);
            if (want == 0)
                assert_true(got == 0);
            else
                CHECK_CLOSE(got, want, 1e-14, 0);
        }
    mdpm_buffer_free(t.ctx, ab, alen);
    tv_free(&t, &tv);
    tm_free(&t);
}

/* mdpm_rt_query_with: the state of largest summed variance, ties low */
static void test_query_with(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    uint8_t *ab;
    size_t alen;
    mdpm_rt_metric v;
    hand_file(&t, &tv, &ab, &alen, &v);
    uint32_t *hops = chain_hops(4);
    mdpm_real work[8];
    assert_true(mdpm_rt_workspace(&v) <= sizeof work);
    mdpm_rt_sample st[8];
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, st, 8);
    uint32_t cnt[8];
    static const uint32_t xs[] = {0, 0, 3, 1, 3, 0}, as[] = {0, 1, 1, 0, 1, 0};
    for (size_t k = 0; k < 6; k++) {
        assert_int_equal(mdpm_rt_demo_add(&d, &v, xs[k], as[k]), 0);
        demo_counts(&d, t.N, cnt);
        for (int member = 0; member < 2; member++)
            for (int prior = 0; prior < 2; prior++) {
                mdpm_rt_learner l = {(uint32_t)member, (uint32_t)prior, 0.8, 0.05};
                double var[4];
                for (uint32_t x = 0; x < 4; x++) {
                    double nh[2];
                    ref_nhat(&t, hops, cnt, member, prior, 0.8, 0.05, x, nh);
                    var[x] = ref_var(nh, 2);
                }
                int q = mdpm_rt_query_with(&v, &d, &l, work);
                assert_true(argmax_ok(var, 4, q, 1e-12, 0));
                if (member == MDPM_MEMBER_PAIRS && prior == MDPM_PRIOR_UNIFORM)
                    assert_int_equal(q, mdpm_rt_query(&v, &d, 0.8, 0.05, work));
            }
    }
    /* exact ties go to the lowest state: an empty demonstration (every state
     * the prior alone), and with the hops member a demonstration symmetric
     * on the chain 0-1-2-3 ((1,0) and (2,0): states 0 and 3 alike, and
     * farthest from the evidence, so of largest variance) */
    {
        mdpm_rt_sample s2[4];
        mdpm_rt_demo e;
        mdpm_rt_demo_init(&e, s2, 4);
        for (int member = 0; member < 2; member++)
            for (int prior = 0; prior < 2; prior++) {
                mdpm_rt_learner l = {(uint32_t)member, (uint32_t)prior, 0.8, 0.05};
                assert_int_equal(mdpm_rt_query_with(&v, &e, &l, work), 0);
            }
        assert_int_equal(mdpm_rt_demo_add(&e, &v, 1, 0), 0);
        assert_int_equal(mdpm_rt_demo_add(&e, &v, 2, 0), 0);
        for (int prior = 0; prior < 2; prior++) {
            mdpm_rt_learner l = {MDPM_MEMBER_HOPS, (uint32_t)prior, 0.8, 0.05};
            double var[4];
            demo_counts(&e, t.N, cnt);
            for (uint32_t x = 0; x < 4; x++) {
                double nh[2];
                ref_nhat(&t, hops, cnt, MDPM_MEMBER_HOPS, prior, 0.8, 0.05, x, nh);
                var[x] = ref_var(nh, 2);
            }
            assert_true(var[0] == var[3] && var[0] > var[1] && var[0] > var[2]);
            assert_int_equal(mdpm_rt_query_with(&v, &e, &l, work), 0);
        }
    }
    /* errors pass through */
    mdpm_rt_learner bad = {MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, -1, 0.05};
    assert_int_equal(mdpm_rt_query_with(&v, &d, &bad, work), MDPM_ERR_INVAL);
    bad.sigma = 1;
    assert_int_equal(mdpm_rt_query_with(&tv.v, &d, &bad, work), MDPM_ERR_NO_LEARNER);
    free(hops);
    mdpm_buffer_free(t.ctx, ab, alen);
    tv_free(&t, &tv);
    tm_free(&t);
}

/* ------------------------------------------------ 3. the row of the table */

static void test_learner_of_rows(void **state)
{
    (void)state;
    tmet t;
    tview tv;
    tm_init(&t, 8, 3);
    fill_generic(&t, 1);
    tm_encode(&t, MDPM_PREC_U16, &tv);
    uint32_t ones[64];
    for (uint32_t k = 0; k < 64; k++)
        ones[k] = k / 8 == k % 8 ? 0 : 1;
    /* each row's two bandwidths differ, so the member's own is the only
     * right answer; the last row UNDECIDED, which mdpm_rt_learner_of ignores
     * (formats/mdpm-metric.md: "a reader that ignores it uses the member as
     * stored") */
    static const mdpm_learner_row rw[3] = {{2, MDPM_MEMBER_PAIRS, 0, 0.75, 0.25, 0.5, 0.5},
                                           {5, MDPM_MEMBER_HOPS, 0, 0.5, 1.25, 0.5, 0.5},
                                           {UINT32_MAX, MDPM_MEMBER_PAIRS, 1, 3.0, 2.0, 0.5, 0.5}};
    static const uint32_t want_member[3] = {MDPM_MEMBER_PAIRS, MDPM_MEMBER_HOPS, MDPM_MEMBER_PAIRS};
    static const double want_sigma[3] = {0.25, 0.5, 2.0}; /* pairs, hops, pairs */
    mdpm_learner l;
    hand_learner(&l, 8, ones, 1, 3, rw, MDPM_PRIOR_LABELS, 0.125);
    uint8_t *ab;
    size_t alen;
    assert_int_equal(mdpm_learner_attach(t.ctx, tv.buf, tv.len, &l, &ab, &alen), 0);
    free(l.hops);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, ab, alen), 0);

    /* demonstrations as lists of (state, action); want = the row index for
     * the number of DISTINCT states (two labels at one state count once) */
    static const struct {
        const char *what;
        uint32_t k, len, x[24], a[24];
        int want;
    } cases[] = {
        {"empty", 0, 0, {0}, {0}, 0},
        {"one state, three labels", 1, 4, {3, 3, 3, 3}, {0, 1, 2, 1}, 0},
        {"two states, four pairs", 2, 4, {0, 1, 0, 1}, {0, 0, 1, 2}, 0},
        {"three states", 3, 3, {0, 5, 7}, {0, 0, 0}, 1},
        {"three states, six pairs", 3, 6, {2, 4, 2, 6, 4, 6}, {0, 0, 1, 2, 2, 1}, 1},
        {"five states, eight pairs", 5, 8, {0, 1, 2, 3, 4, 0, 1, 2}, {0, 0, 0, 0, 0, 1, 2, 2}, 1},
        {"six states", 6, 6, {0, 1, 2, 3, 4, 5}, {1, 1, 1, 1, 1, 1}, 2},
        {"six states, repeats", 6, 9, {7, 6, 5, 4, 3, 2, 7, 6, 5}, {0, 1, 2, 0, 1, 2, 1, 2, 0}, 2},
        {"every pair", 8, 24, {0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5, 5, 5, 6, 6, 6, 7, 7, 7},
         {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2}, 2},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        mdpm_rt_sample st[32];
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, st, 32);
        for (uint32_t k = 0; k < cases[c].len; k++)
            assert_int_equal(mdpm_rt_demo_add(&d, &v, cases[c].x[k], cases[c].a[k]), 0);
        /* our own count of distinct states, to be sure of the fixture */
        uint32_t seen[8] = {0}, k = 0;
        for (uint32_t i = 0; i < cases[c].len; i++)
            k += !seen[cases[c].x[i]]++;
        assert_int_equal(k, cases[c].k);
        mdpm_rt_learner got;
        memset(&got, 0xA5, sizeof got);
        assert_int_equal(mdpm_rt_learner_of(&v, &d, &got), 0);
        int w = cases[c].want;
        if (got.member != want_member[w] || got.sigma != (mdpm_real)want_sigma[w])
            fail_msg("%s: member %u sigma %g, want row %d (member %u sigma %g)", cases[c].what, got.member,
                     (double)got.sigma, w, want_member[w], want_sigma[w]);
        assert_int_equal(got.prior, MDPM_PRIOR_LABELS);
        assert_true(got.alpha == 0.125);
    }

    /* a second table with a k_max 0 row, and the uniform prior */
    {
        static const mdpm_learner_row r4[4] = {{0, MDPM_MEMBER_HOPS, 1, 0.125, 0.5, 0, 0},
                                               {1, MDPM_MEMBER_PAIRS, 1, 4.0, 0.375, 0, 0},
                                               {3, MDPM_MEMBER_HOPS, 1, 1.5, 0.0625, 0, 0},
                                               {UINT32_MAX, MDPM_MEMBER_HOPS, 1, 6.0, 10.0, 0, 0}};
        static const uint32_t m4[4] = {MDPM_MEMBER_HOPS, MDPM_MEMBER_PAIRS, MDPM_MEMBER_HOPS, MDPM_MEMBER_HOPS};
        static const double s4[4] = {0.125, 0.375, 1.5, 6.0};
        hand_learner(&l, 8, ones, 1, 4, r4, MDPM_PRIOR_UNIFORM, 3.0);
        uint8_t *ab2;
        size_t alen2;
        assert_int_equal(mdpm_learner_attach(t.ctx, tv.buf, tv.len, &l, &ab2, &alen2), 0);
        free(l.hops);
        mdpm_rt_metric v2;
        assert_int_equal(mdpm_rt_open(&v2, ab2, alen2), 0);
        static const int want_row[9] = {0, 1, 2, 2, 3, 3, 3, 3, 3}; /* for 0..8 distinct states */
        for (uint32_t k = 0; k <= 8; k++) {
            mdpm_rt_sample st[32];
            mdpm_rt_demo d;
            mdpm_rt_demo_init(&d, st, 32);
            for (uint32_t x = 0; x < k; x++) { /* each state with two labels */
                assert_int_equal(mdpm_rt_demo_add(&d, &v2, x, x % 3), 0);
                assert_int_equal(mdpm_rt_demo_add(&d, &v2, x, (x + 1) % 3), 0);
            }
            mdpm_rt_learner got;
            assert_int_equal(mdpm_rt_learner_of(&v2, &d, &got), 0);
            int w = want_row[k];
            if (got.member != m4[w] || got.sigma != (mdpm_real)s4[w])
                fail_msg("%u states: member %u sigma %g, want row %d", k, got.member, (double)got.sigma,
                         want_row[k]);
            assert_int_equal(got.prior, MDPM_PRIOR_UNIFORM);
            assert_true(got.alpha == 3.0);
        }
        mdpm_buffer_free(t.ctx, ab2, alen2);
    }
    mdpm_buffer_free(t.ctx, ab, alen);
    tv_free(&t, &tv);
    tm_free(&t);
}

/* ----------------------------------------------------- 4. reader checks */

/* The base file of the reader checks: 5 x 2 at f32, three rows, a chain's
 * hops (H = 4, one byte each): payload 32 + 48 + 10 = 90 bytes, padded to
 * 96, so a length one too long still lies inside the file. */
typedef struct rfile {
    tmet t;
    tview tv;
    uint8_t *buf;
    size_t len;
} rfile;

/* Rows 0 and 2 UNDECIDED, row 1 not (the compiler sets it on all rows or
 * none; the reader checks each row's flags alone, and a mixed table shows
 * which bytes are whose). */
static const mdpm_learner_row rf_rows[3] = {{1, MDPM_MEMBER_HOPS, 1, 0.5, 0.25, 0.5, 0.5},
                                            {4, MDPM_MEMBER_PAIRS, 0, 2.0, 0.75, 0.5, 0.5},
                                            {UINT32_MAX, MDPM_MEMBER_HOPS, 1, 1.5, 1.0, 0.5, 0.5}};

static void rfile_make(rfile *f)
{
    tm_init(&f->t, 5, 2);
    fill_generic(&f->t, 1);
    tm_encode(&f->t, MDPM_PREC_F32, &f->tv);
    uint32_t *h = chain_hops(5);
    mdpm_learner l;
    hand_learner(&l, 5, h, 4, 3, rf_rows, MDPM_PRIOR_LABELS, 1e-3);
    assert_int_equal(mdpm_learner_attach(f->t.ctx, f->tv.buf, f->tv.len, &l, &f->buf, &f->len), 0);
    free(l.hops);
    free(h);
}

static void rfile_free(rfile *f)
{
    mdpm_buffer_free(f->t.ctx, f->buf, f->len);
    tv_free(&f->t, &f->tv);
    tm_free(&f->t);
}

/* The writer's bytes against the spec's layout, field by field. */
static void test_section_layout(void **state)
{
    (void)state;
    rfile f;
    rfile_make(&f);
    uint8_t *p = f.buf, *o = f.tv.buf;
    size_t olen = f.tv.len;
    assert_int_equal(f.len % 8, 0);
    assert_int_equal(rd32(p + 24), f.len);
    assert_int_equal(rd32(p + 28), own_crc(p, f.len));
    assert_int_equal(rd16(p + 8), 1);
    assert_int_equal(rd16(p + 10), 2); /* minor 2 */
    assert_int_equal(rd32(p + 12), 304);
    assert_int_equal(rd32(p + 44), rd32(o + 44) | 0x20u);
    /* everything before the directory but the edited fields is the old file's */
    assert_memory_equal(p + 32, o + 32, 12);
    assert_memory_equal(p + 48, o + 48, 80);
    /* entries 0-3 moved by 112, payloads unchanged; 4-9 empty */
    for (uint32_t i = 0; i < 4; i++) {
        assert_int_equal(rd32(dir(p, i)), i + 1);
        assert_int_equal(rd32(dir(p, i) + 4), 0);
        uint32_t ol = rd32(dir(o, i) + 12), oo = rd32(dir(o, i) + 8);
        assert_int_equal(rd32(dir(p, i) + 12), ol);
        if (ol) {
            assert_int_equal(rd32(dir(p, i) + 8), oo + 112);
            assert_memory_equal(p + oo + 112, o + oo, ol);
        } else {
            assert_int_equal(rd32(dir(p, i) + 8), 0);
        }
    }
    for (uint32_t i = 4; i < 10; i++) {
        assert_int_equal(rd32(dir(p, i)), i + 1);
        assert_int_equal(rd32(dir(p, i) + 4), 0);
        assert_int_equal(rd32(dir(p, i) + 8), 0);
        assert_int_equal(rd32(dir(p, i) + 12), 0);
    }
    assert_int_equal(rd32(dir(p, 10)), 11);
    assert_int_equal(rd32(dir(p, 10) + 4), 0);
    uint32_t lo = rd32(dir(p, 10) + 8), ll = rd32(dir(p, 10) + 12);
    assert_int_equal(lo % 8, 0);
    assert_int_equal(lo, 304 + pad8(olen - 192));
    assert_int_equal(ll, 32 + 16 * 3 + 10);
    assert_int_equal(f.len, lo + pad8(ll));
    const uint8_t *q = p + lo;
    assert_int_equal(rd32(q + 0), 3);
    assert_int_equal(rd32(q + 4), 4);
    assert_int_equal(q[8], 1);
    assert_int_equal(q[9], MDPM_PRIOR_LABELS);
    assert_int_equal(rd16(q + 10), 24);
    assert_int_equal(rd32(q + 12), fbits(1e-3f));
    assert_int_equal(rd32(q + 16), fbits(0.5f));
    assert_int_equal(rd32(q + 20), fbits(0.625f));
    assert_int_equal(rd32(q + 24), fbits(0.0625f)); /* score_se */
    for (int k = 28; k < 32; k++)
        assert_int_equal(q[k], 0);
    /* rows: u32 k_max, u16 member, u16 flags, f32 sigma_hops, f32 sigma_pairs,
     * every value written out here (not taken from rf_rows) */
    static const uint32_t kmax[3] = {1, 4, 0xFFFFFFFFu}, mem[3] = {1, 0, 1}, flg[3] = {1, 0, 1};
    static const float sh[3] = {0.5f, 2.0f, 1.5f}, sp[3] = {0.25f, 0.75f, 1.0f};
    for (uint32_t r = 0; r < 3; r++) {
        const uint8_t *w = q + 32 + 16 * r;
        assert_int_equal(rd32(w), kmax[r]);
        assert_int_equal(rd16(w + 4), mem[r]);
        assert_int_equal(rd16(w + 6), flg[r]);
        assert_int_equal(rd32(w + 8), fbits(sh[r]));
        assert_int_equal(rd32(w + 12), fbits(sp[r]));
    }
    assert_int_equal(MDPM_LRN_ROW_MEMBER, 4);
    assert_int_equal(MDPM_LRN_ROW_FLAGS, 6);
    assert_int_equal(MDPM_LRN_ROW_SIGMA_HOPS, 8);
    assert_int_equal(MDPM_LRN_ROW_SIGMA_PAIRS, 12);
    assert_int_equal(MDPM_LRN_SCORE_SE, 24);
    assert_int_equal(MDPM_LRN_RESERVED, 28);
    assert_int_equal(MDPM_LRN_UNDECIDED, 1);
    /* codes row by row over the strict upper triangle: (0,1) .. (3,4) */
    static const uint8_t codes[10] = {1, 2, 3, 4, 1, 2, 3, 1, 2, 1};
    assert_memory_equal(q + 80, codes, 10);
    for (uint32_t k = ll; k < pad8(ll); k++)
        assert_int_equal(q[k], 0);
    /* the runtime's view */
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, p, f.len), 0);
    assert_ptr_equal(v.learner, q);
    /* attach refuses: a file that has one, another model's file, a
     * length that is not the file's, no hops, no rows or too many */
    {
        mdpm_learner l;
        uint32_t *h = chain_hops(5);
        hand_learner(&l, 5, h, 4, 3, rf_rows, MDPM_PRIOR_LABELS, 1e-3);
        uint8_t *x = NULL;
        size_t xl = 0;
        assert_int_equal(mdpm_learner_attach(f.t.ctx, p, f.len, &l, &x, &xl), MDPM_ERR_INVAL);
        assert_int_equal(mdpm_learner_attach(f.t.ctx, o, olen - 8, &l, &x, &xl), MDPM_ERR_INVAL);
        l.n_states = 4;
        assert_int_equal(mdpm_learner_attach(f.t.ctx, o, olen, &l, &x, &xl), MDPM_ERR_INVAL);
        l.n_states = 5;
        l.rows = 0;
        assert_int_equal(mdpm_learner_attach(f.t.ctx, o, olen, &l, &x, &xl), MDPM_ERR_INVAL);
        l.rows = 9;
        assert_int_equal(mdpm_learner_attach(f.t.ctx, o, olen, &l, &x, &xl), MDPM_ERR_INVAL);
        l.rows = 3;
        uint32_t *keep = l.hops;
        l.hops = NULL;
        assert_int_equal(mdpm_learner_attach(f.t.ctx, o, olen, &l, &x, &xl), MDPM_ERR_INVAL);
        free(keep);
        free(h);
    }
    rfile_free(&f);
}

typedef void (*edit_fn)(uint8_t *p, size_t len);

#define Q(p) lsec(p)
#define ROW(p, r) (lsec(p) + 32 + 16 * (r))
static void e_rows0(uint8_t *p, size_t l) { (void)l; wr32(Q(p), 0); }
static void e_rows9(uint8_t *p, size_t l) { (void)l; wr32(Q(p), 9); }
static void e_rows2(uint8_t *p, size_t l) { (void)l; wr32(Q(p), 2); }
static void e_rows4(uint8_t *p, size_t l) { (void)l; wr32(Q(p), 4); }
static void e_hmax0(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 4, 0); }
static void e_hb3(uint8_t *p, size_t l) { (void)l; Q(p)[8] = 3; }
static void e_hb0(uint8_t *p, size_t l) { (void)l; Q(p)[8] = 0; }
static void e_hb2(uint8_t *p, size_t l) { (void)l; Q(p)[8] = 2; }
static void e_prior2(uint8_t *p, size_t l) { (void)l; Q(p)[9] = 2; }
static void e_res0(uint8_t *p, size_t l) { (void)l; Q(p)[28] = 2; /* 1 = a goal table, format 1.3 */ }
static void e_res3(uint8_t *p, size_t l) { (void)l; Q(p)[31] = 0x80; }
static void e_alpha_nan(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 12, 0x7FC00000u); }
static void e_alpha_neg(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 12, fbits(-1e-3f)); }
static void e_alpha_inf(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 12, 0x7F800000u); }
static void e_alpha_big(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 12, 0x5F800001u); } /* above 2^64 */
static void e_sp_big(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 16, fbits(1.5f)); }
static void e_sp_ulp(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 16, 0x3F800001u); }
static void e_sh_nan(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 20, 0x7FC00000u); }
static void e_sh_neg(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 20, fbits(-0.25f)); }
static void e_se_big(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 24, fbits(1.25f)); }
static void e_se_ulp(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 24, 0x3F800001u); }
static void e_se_nan(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 24, 0x7FC00000u); }
static void e_se_neg(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 24, fbits(-0.0625f)); }
static void e_se_inf(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 24, 0x7F800000u); }
static void e_k_equal(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1), 1); }
static void e_k_down(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1), 0); }
static void e_k_first_max(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 0), 0xFFFFFFFFu); }
static void e_k_last(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 2), 0xFFFFFFFEu); }
static void e_member2(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 0) + 4, 2); }
static void e_member_hi(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 1) + 4, 0x0100); }
static void e_member_top(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 2) + 4, 0x8001); }
static void e_member_max(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 2) + 4, 0xFFFFFFFFu); }
static void e_flags2(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 1) + 6, 2); }
static void e_flags3(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 0) + 6, 3); }
static void e_flags_hi(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 2) + 6, 0x0101); }
static void e_flags_top(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 1) + 6, 0x8000); }
static void e_sh0(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1) + 8, 0); }
static void e_sh_m0(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1) + 8, 0x80000000u); }
static void e_sgh_nan(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1) + 8, 0x7FC00000u); }
static void e_sh_negv(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 2) + 8, fbits(-1.5f)); }
static void e_sh_inf(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 0) + 8, 0x7F800000u); }
static void e_sp0(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 0) + 12, 0); }
static void e_sp_m0(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 2) + 12, 0x80000000u); }
static void e_sp_nan(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1) + 12, 0x7FC00000u); }
static void e_sp_negv(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1) + 12, fbits(-0.75f)); }
static void e_sp_inf(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 2) + 12, 0x7F800000u); }
static void e_sp_minf(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 0) + 12, 0xFF800000u); }
static void e_hop_above(uint8_t *p, size_t l) { (void)l; Q(p)[80 + 9] = 5; }
static void e_hop_255(uint8_t *p, size_t l) { (void)l; Q(p)[80] = 255; }
static void e_len_plus(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 12, rd32(dir(p, 10) + 12) + 1); }
static void e_len_minus(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 12, rd32(dir(p, 10) + 12) - 1); }
static void e_len_zero(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 12, 0); }
static void e_len_huge(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 12, 0xFFFFFFF0u); }
static void e_misalign(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 8, rd32(dir(p, 10) + 8) + 4); }
static void e_over_d(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 8, rd32(dir(p, 0) + 8)); }
static void e_over_D(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 8, rd32(dir(p, 1) + 8)); }
static void e_over_tail(uint8_t *p, size_t l)
{ /* the last 8-byte slot of D's payload: overlaps by 4 bytes */
    (void)l;
    wr32(dir(p, 10) + 8, (rd32(dir(p, 1) + 8) + rd32(dir(p, 1) + 12) - 1) & ~7u);
}
static void e_at_end(uint8_t *p, size_t l) { wr32(dir(p, 10) + 8, (uint32_t)l); }
static void e_past_end(uint8_t *p, size_t l) { wr32(dir(p, 10) + 8, (uint32_t)l - 8); }
static void e_far(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 8, 0xFFFFFFF8u); }
static void e_in_hdr(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 8, 296); }
static void e_zero_off(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 8, 0); }
static void e_kind10(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10), 12); }
static void e_kind10_0(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10), 0); }
static void e_res10(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 10) + 4, 1); }
static void e_e5_len(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 5) + 12, 8); }
static void e_e4_off(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 4) + 8, rd32(dir(p, 10) + 8)); }
static void e_e9_both(uint8_t *p, size_t l)
{
    (void)l;
    wr32(dir(p, 9) + 8, rd32(dir(p, 10) + 8));
    wr32(dir(p, 9) + 12, 8);
}
static void e_e9_kind(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 9), 9); }
static void e_e6_res(uint8_t *p, size_t l) { (void)l; wr32(dir(p, 6) + 4, 1); }
static void e_hdr296(uint8_t *p, size_t l) { (void)l; wr32(p + 12, 296); }
static void e_hdr288(uint8_t *p, size_t l) { (void)l; wr32(p + 12, 288); }
static void e_hdr192(uint8_t *p, size_t l) { (void)l; wr32(p + 12, 192); }
static void e_hdr300(uint8_t *p, size_t l) { (void)l; wr32(p + 12, 300); }
static void e_flag6(uint8_t *p, size_t l) { (void)l; wr32(p + 44, rd32(p + 44) | 0x40u); }
/* valid edits */
static void ok_minor0(uint8_t *p, size_t l) { (void)l; p[10] = 0; }
static void ok_minor9(uint8_t *p, size_t l) { (void)l; p[10] = 9; }
static void ok_alpha0(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 12, 0); }
static void ok_alpha_max(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 12, 0x5F800000u); } /* 2^64 */
static void ok_scores1(uint8_t *p, size_t l)
{
    (void)l;
    wr32(Q(p) + 16, 0x3F800000u);
    wr32(Q(p) + 20, 0);
    wr32(Q(p) + 24, 0x3F800000u);
}
static void ok_se0(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 24, 0); }
static void ok_se_sub(uint8_t *p, size_t l) { (void)l; Q(p)[24] = 1, Q(p)[25] = Q(p)[26] = Q(p)[27] = 0; }
static void ok_hop_H(uint8_t *p, size_t l) { (void)l; Q(p)[80 + 4] = 4; }
static void ok_sigma_sub(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 1) + 8, 1); }
static void ok_sigmap_sub(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 2) + 12, 1); }
static void ok_sigmas_max(uint8_t *p, size_t l)
{
    (void)l;
    wr32(ROW(p, 0) + 8, 0x7F7FFFFFu);
    wr32(ROW(p, 0) + 12, 0x7F7FFFFFu);
}
static void ok_flags_set(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 1) + 6, 1); }
static void ok_flags_clear(uint8_t *p, size_t l) { (void)l; wr16(ROW(p, 0) + 6, 0), wr16(ROW(p, 2) + 6, 0); }
static void ok_member_swap(uint8_t *p, size_t l)
{
    (void)l;
    wr16(ROW(p, 0) + 4, 0);
    wr16(ROW(p, 1) + 4, 1);
}
static void ok_k0(uint8_t *p, size_t l) { (void)l; wr32(ROW(p, 0), 0); }
static void ok_tasks(uint8_t *p, size_t l) { (void)l; Q(p)[10] = 0xFF, Q(p)[11] = 0xFF; }
static void ok_prior0(uint8_t *p, size_t l) { (void)l; Q(p)[9] = 0; }
static void ok_hmax_big(uint8_t *p, size_t l) { (void)l; wr32(Q(p) + 4, 0xFFFFFFFFu); }

static void test_reader_checks(void **state)
{
    (void)state;
    static const struct {
        const char *what;
        edit_fn edit;
        int want;
    } cases[] = {
        {"rows 0", e_rows0, MDPM_ERR_HEADER},
        {"rows 9", e_rows9, MDPM_ERR_HEADER},
        {"rows 2 (length mismatch)", e_rows2, MDPM_ERR_SIZE},
        {"rows 4 (length mismatch)", e_rows4, MDPM_ERR_SIZE},
        {"hop_max 0", e_hmax0, MDPM_ERR_HEADER},
        {"hop_bytes 3", e_hb3, MDPM_ERR_HEADER},
        {"hop_bytes 0", e_hb0, MDPM_ERR_HEADER},
        {"hop_bytes 2 (length mismatch)", e_hb2, MDPM_ERR_SIZE},
        {"prior 2", e_prior2, MDPM_ERR_HEADER},
        {"goals word 2", e_res0, MDPM_ERR_HEADER},
        {"reserved byte 31", e_res3, MDPM_ERR_HEADER},
        {"alpha NaN", e_alpha_nan, MDPM_ERR_VALUE},
        {"alpha negative", e_alpha_neg, MDPM_ERR_VALUE},
        {"alpha inf", e_alpha_inf, MDPM_ERR_VALUE},
        {"alpha just above 2^64", e_alpha_big, MDPM_ERR_VALUE},
        {"score_pairs 1.5", e_sp_big, MDPM_ERR_VALUE},
        {"score_pairs 1 + ulp", e_sp_ulp, MDPM_ERR_VALUE},
        {"score_hops NaN", e_sh_nan, MDPM_ERR_VALUE},
        {"score_hops negative", e_sh_neg, MDPM_ERR_VALUE},
        {"score_se 1.25", e_se_big, MDPM_ERR_VALUE},
        {"score_se 1 + ulp", e_se_ulp, MDPM_ERR_VALUE},
        {"score_se NaN", e_se_nan, MDPM_ERR_VALUE},
        {"score_se negative", e_se_neg, MDPM_ERR_VALUE},
        {"score_se inf", e_se_inf, MDPM_ERR_VALUE},
        {"k_max repeated", e_k_equal, MDPM_ERR_VALUE},
        {"k_max decreasing", e_k_down, MDPM_ERR_VALUE},
        {"first k_max 2^32-1", e_k_first_max, MDPM_ERR_VALUE},
        {"last k_max not 2^32-1", e_k_last, MDPM_ERR_VALUE},
        {"member 2", e_member2, MDPM_ERR_VALUE},
        {"member 0x0100 (high byte)", e_member_hi, MDPM_ERR_VALUE},
        {"member 0x8001", e_member_top, MDPM_ERR_VALUE},
        {"member and flags 0xFFFF", e_member_max, MDPM_ERR_VALUE},
        {"flags 2", e_flags2, MDPM_ERR_VALUE},
        {"flags 3", e_flags3, MDPM_ERR_VALUE},
        {"flags 0x0101 (high byte)", e_flags_hi, MDPM_ERR_VALUE},
        {"flags 0x8000", e_flags_top, MDPM_ERR_VALUE},
        {"sigma_hops 0", e_sh0, MDPM_ERR_VALUE},
        {"sigma_hops -0", e_sh_m0, MDPM_ERR_VALUE},
        {"sigma_hops NaN", e_sgh_nan, MDPM_ERR_VALUE},
        {"sigma_hops negative", e_sh_negv, MDPM_ERR_VALUE},
        {"sigma_hops inf", e_sh_inf, MDPM_ERR_VALUE},
        {"sigma_pairs 0", e_sp0, MDPM_ERR_VALUE},
        {"sigma_pairs -0", e_sp_m0, MDPM_ERR_VALUE},
        {"sigma_pairs NaN", e_sp_nan, MDPM_ERR_VALUE},
        {"sigma_pairs negative", e_sp_negv, MDPM_ERR_VALUE},
        {"sigma_pairs inf", e_sp_inf, MDPM_ERR_VALUE},
        {"sigma_pairs -inf", e_sp_minf, MDPM_ERR_VALUE},
        {"hop code H + 1", e_hop_above, MDPM_ERR_VALUE},
        {"hop code 255", e_hop_255, MDPM_ERR_VALUE},
        {"length + 1", e_len_plus, MDPM_ERR_SIZE},
        {"length - 1", e_len_minus, MDPM_ERR_SIZE},
        {"length 0", e_len_zero, MDPM_ERR_SIZE},
        {"length past the file", e_len_huge, MDPM_ERR_OFFSET},
        {"entry 10 misaligned", e_misalign, MDPM_ERR_ALIGN},
        {"entry 10 over d*", e_over_d, MDPM_ERR_OVERLAP},
        {"entry 10 over D", e_over_D, MDPM_ERR_OVERLAP},
        {"entry 10 over D's last bytes", e_over_tail, MDPM_ERR_OVERLAP},
        {"entry 10 at the end of the file", e_at_end, MDPM_ERR_OFFSET},
        {"entry 10 running past the end", e_past_end, MDPM_ERR_OFFSET},
        {"entry 10 far outside", e_far, MDPM_ERR_OFFSET},
        {"entry 10 inside the header", e_in_hdr, MDPM_ERR_OFFSET},
        {"entry 10 offset 0", e_zero_off, MDPM_ERR_OFFSET},
        {"entry 10 kind 12", e_kind10, MDPM_ERR_HEADER},
        {"entry 10 kind 0", e_kind10_0, MDPM_ERR_HEADER},
        {"entry 10 reserved", e_res10, MDPM_ERR_HEADER},
        {"entry 5 non-empty (length)", e_e5_len, MDPM_ERR_OFFSET},
        {"entry 4 non-empty (offset)", e_e4_off, MDPM_ERR_OFFSET},
        {"entry 9 non-empty", e_e9_both, MDPM_ERR_OFFSET},
        {"entry 9 kind 9", e_e9_kind, MDPM_ERR_HEADER},
        {"entry 6 reserved", e_e6_res, MDPM_ERR_HEADER},
        {"header_bytes 296", e_hdr296, MDPM_ERR_HEADER},
        {"header_bytes 288", e_hdr288, MDPM_ERR_HEADER},
        {"header_bytes 192", e_hdr192, MDPM_ERR_HEADER},
        {"header_bytes 300", e_hdr300, MDPM_ERR_HEADER},
        {"unknown flag bit 6", e_flag6, MDPM_ERR_HEADER},
        /* and edits that keep the file valid */
        {"minor 0", ok_minor0, 0},
        {"minor 9", ok_minor9, 0},
        {"alpha 0", ok_alpha0, 0},
        {"alpha 2^64", ok_alpha_max, 0},
        {"scores exactly 1 and 0", ok_scores1, 0},
        {"score_se 0", ok_se0, 0},
        {"score_se subnormal (byte 24, once reserved)", ok_se_sub, 0},
        {"a hop code equal to H", ok_hop_H, 0},
        {"a subnormal sigma_hops", ok_sigma_sub, 0},
        {"a subnormal sigma_pairs", ok_sigmap_sub, 0},
        {"both sigmas FLT_MAX", ok_sigmas_max, 0},
        {"UNDECIDED set on a decided row", ok_flags_set, 0},
        {"UNDECIDED cleared", ok_flags_clear, 0},
        {"members swapped", ok_member_swap, 0},
        {"a first k_max of 0", ok_k0, 0},
        {"tasks 65535", ok_tasks, 0},
        {"prior 0", ok_prior0, 0},
        {"hop_max 2^32-1", ok_hmax_big, 0},
    };
    rfile f;
    rfile_make(&f);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, f.buf, f.len), 0);
    uint8_t *copy = malloc(f.len);
    assert_non_null(copy);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        memcpy(copy, f.buf, f.len);
        cases[i].edit(copy, f.len);
        fix_crc(copy, f.len);
        int rc = mdpm_rt_open(&v, copy, f.len);
        if (rc != cases[i].want)
            fail_msg("%s: got %d (%s), want %d (%s)", cases[i].what, rc, mdpm_strerror(rc), cases[i].want,
                     mdpm_strerror(cases[i].want));
        /* the same through the states-store reader */
        uint64_t work[64];
        rc = mdpm_rt_open_states(&v, copy, f.len, work, sizeof work);
        if (rc != cases[i].want)
            fail_msg("%s (open_states): got %d (%s), want %d", cases[i].what, rc, mdpm_strerror(rc),
                     cases[i].want);
    }
    /* every byte of the reserved field */
    for (int k = 28; k < 32; k++) {
        memcpy(copy, f.buf, f.len);
        lsec(copy)[k] = 0x10;
        fix_crc(copy, f.len);
        assert_int_equal(mdpm_rt_open(&v, copy, f.len), MDPM_ERR_HEADER);
    }
    /* every bit of member and flags but bit 0, in every row */
    for (uint32_t r = 0; r < 3; r++)
        for (uint32_t off = 4; off <= 6; off += 2)
            for (uint32_t b = 1; b < 16; b++) {
                memcpy(copy, f.buf, f.len);
                wr16(ROW(copy, r) + off, rd16(ROW(copy, r) + off) | 1u << b);
                fix_crc(copy, f.len);
                int rc = mdpm_rt_open(&v, copy, f.len);
                if (rc != MDPM_ERR_VALUE)
                    fail_msg("row %u, %s bit %u: got %d (%s), want MDPM_ERR_VALUE", r, off == 4 ? "member" : "flags",
                             b, rc, mdpm_strerror(rc));
            }
    /* every hop code, one above H */
    for (int k = 0; k < 10; k++) {
        memcpy(copy, f.buf, f.len);
        lsec(copy)[80 + k] = 5;
        fix_crc(copy, f.len);
        assert_int_equal(mdpm_rt_open(&v, copy, f.len), MDPM_ERR_VALUE);
    }
    free(copy);
    rfile_free(&f);
}

/* Check 10 (f32 values) comes before check 11 (the learner section): a file
 * with both faults reports the first in the spec's order. */
static void test_check_order(void **state)
{
    (void)state;
    rfile f;
    rfile_make(&f);
    uint8_t *copy = malloc(f.len);
    memcpy(copy, f.buf, f.len);
    wr32(copy + rd32(dir(copy, 0) + 8), 0x7FC00000u); /* d*(0,1) NaN: check 10 */
    fix_crc(copy, f.len);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, copy, f.len), MDPM_ERR_VALUE);
    wr32(lsec(copy), 0); /* rows 0: check 11 */
    fix_crc(copy, f.len);
    int rc = mdpm_rt_open(&v, copy, f.len);
    if (rc != MDPM_ERR_VALUE)
        fail_msg("NaN d* and rows 0: got %d (%s), want %d (%s): check 10 comes before check 11", rc,
                 mdpm_strerror(rc), MDPM_ERR_VALUE, mdpm_strerror(MDPM_ERR_VALUE));
    free(copy);
    rfile_free(&f);
}

/* Every single-byte change without a CRC fix, and every truncation. */
static void test_every_byte_and_truncation(void **state)
{
    (void)state;
    rfile f;
    rfile_make(&f);
    uint8_t *copy = malloc(f.len + 8);
    mdpm_rt_metric v;
    static const uint8_t masks[] = {0x01, 0x10, 0x80, 0xFF};
    for (size_t i = 0; i < f.len; i++)
        for (size_t k = 0; k < sizeof masks; k++) {
            memcpy(copy, f.buf, f.len);
            copy[i] ^= masks[k];
            int rc = mdpm_rt_open(&v, copy, f.len);
            if (!early_error(rc))
                fail_msg("byte %zu ^ 0x%02x: got %d (%s), want the CRC or an earlier check", i, masks[k], rc,
                         mdpm_strerror(rc));
        }
    for (size_t l = 0; l < f.len; l++) {
        int rc = mdpm_rt_open(&v, f.buf, l);
        if (rc != MDPM_ERR_TRUNCATED)
            fail_msg("truncated to %zu: got %d (%s)", l, rc, mdpm_strerror(rc));
    }
    memcpy(copy, f.buf, f.len);
    memset(copy + f.len, 0, 8);
    assert_int_equal(mdpm_rt_open(&v, copy, f.len + 1), MDPM_ERR_SIZE);
    free(copy);
    rfile_free(&f);
}

/* ------------------------------------------------------- 5. both stores */

static void test_both_stores(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *md = NULL;
    assert_int_equal(mdpm_gen_random(ctx, 10, 3, 0.2, 0.4, 7, &md), 0);
    uint32_t n = md->n_states, na = md->n_actions, N = n * na, H;
    uint32_t *ref = ref_hops(md, &H);
    mdpm_metric *mt = compile_model(ctx, md);
    mdpm_learner l;
    assert_int_equal(mdpm_learner_choose(ctx, md, mt, NULL, &l), 0);
    double *before = malloc((size_t)N * N * sizeof *before);
    assert_non_null(before);

    for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
        /* states store */
        uint8_t *buf, *ab;
        size_t len, alen;
        encode_file(ctx, mt, md, MDPM_STORE_STATES, prec, 1, &buf, &len);
        size_t wl = MDPM_RT_STATES_WORKSPACE(n);
        void *w0 = malloc(wl), *w1 = malloc(wl);
        mdpm_rt_metric v0, v1;
        assert_int_equal(mdpm_rt_open_states(&v0, buf, len, w0, wl), 0);
        uint32_t K = mdpm_rt_max_support(&v0);
        assert_true(K >= 1 && K <= n);
        for (uint32_t i = 0; i < N; i++)
            for (uint32_t j = 0; j < N; j++)
                before[(size_t)i * N + j] = (double)mdpm_rt_pair_dist(&v0, i, j);
        assert_int_equal(mdpm_learner_attach(ctx, buf, len, &l, &ab, &alen), 0);
        assert_int_equal(rd32(ab + 12), 304);
        assert_int_equal(rd16(ab + 10), l.goals ? 3 : 2);
        assert_int_equal(alen % 8, 0);
        assert_int_equal(rd32(ab + 28), own_crc(ab, alen));
        for (uint32_t i = 4; i < 10; i++) /* the store's sections stay, aligned */
            assert_int_equal(rd32(dir(ab, i) + 8) % 8, 0);
        assert_int_equal(rd32(dir(ab, 4) + 12), 56);
        /* Size: the 288-byte header grows to 304, the section adds its padded length */
        assert_int_equal(rd32(dir(ab, 10) + 12), 32 + 16 * l.rows + n * (n - 1) / 2);
        /* ... and the goal table (format 1.3) after it: an 8-byte head,
         * n*n*m bits, padded to 8 */
        assert_int_equal(alen, len - 288 + 304 + pad8(rd32(dir(ab, 10) + 12)) +
                                   (l.goals ? pad8(8 + (n * n * na + 7) / 8) : 0));
        for (uint32_t i = 0; i < 10; i++) /* every section moved by 16, payload unchanged */
            if (rd32(dir(buf, i) + 12)) {
                assert_int_equal(rd32(dir(ab, i) + 8), rd32(dir(buf, i) + 8) + 16);
                assert_memory_equal(ab + rd32(dir(ab, i) + 8), buf + rd32(dir(buf, i) + 8), rd32(dir(buf, i) + 12));
            }
        mdpm_rt_metric tmp;
        assert_int_equal(mdpm_rt_open(&tmp, ab, alen), MDPM_ERR_STORE);
        /* exactly the workspace K needs */
        size_t wk = MDPM_RT_STATES_WORKSPACE(K);
        assert_int_equal(mdpm_rt_open_states(&v1, ab, alen, w1, wk - 1), MDPM_ERR_NOMEM);
        assert_int_equal(mdpm_rt_open_states(&v1, ab, alen, w1, wk), 0);
        assert_int_equal(mdpm_rt_max_support(&v1), K);
        assert_true(v1.flags & MDPM_FLAG_STATES);
        assert_true(v1.flags & MDPM_FLAG_LEARNER);
        assert_non_null(v1.learner);
        for (uint32_t i = 0; i < N; i++)
            for (uint32_t j = 0; j < N; j++) {
                double got = (double)mdpm_rt_pair_dist(&v1, i, j);
                if (memcmp(&got, &before[(size_t)i * N + j], sizeof got))
                    fail_msg("prec %d: states D(%u,%u) = %.17g after attaching, %.17g before", prec, i, j,
                             got, before[(size_t)i * N + j]);
            }
        for (uint32_t x = 0; x < n; x++) {
            for (uint32_t y = 0; y < n; y++) {
                assert_true(mdpm_rt_state_dist(&v1, x, y) == mdpm_rt_state_dist(&v0, x, y));
                assert_int_equal(mdpm_rt_hops(&v1, x, y), ref[x * n + y]);
            }
            same_name(mdpm_rt_state_name(&v1, x), mdpm_rt_state_name(&v0, x));
        }
        for (uint32_t a = 0; a < na; a++)
            same_name(mdpm_rt_action_name(&v1, a), mdpm_rt_action_name(&v0, a));
        /* the states store, truncated or changed anywhere, is refused */
        {
            uint8_t *copy = malloc(alen);
            for (size_t i = 0; i < alen; i++) {
                memcpy(copy, ab, alen);
                copy[i] ^= 0x5A;
                int rc = mdpm_rt_open_states(&tmp, copy, alen, w1, wk);
                if (!early_error(rc))
                    fail_msg("states prec %d: byte %zu: got %d (%s)", prec, i, rc, mdpm_strerror(rc));
            }
            for (size_t k = 0; k < alen; k += 3)
                assert_int_equal(mdpm_rt_open_states(&tmp, ab, k, w1, wk), MDPM_ERR_TRUNCATED);
            /* entry 10 over a store section; the learner's header size */
            memcpy(copy, ab, alen);
            wr32(dir(copy, 10) + 8, rd32(dir(copy, 8) + 8));
            fix_crc(copy, alen);
            assert_int_equal(mdpm_rt_open_states(&tmp, copy, alen, w1, wk), MDPM_ERR_OVERLAP);
            memcpy(copy, ab, alen);
            wr32(copy + 12, 288);
            fix_crc(copy, alen);
            assert_int_equal(mdpm_rt_open_states(&tmp, copy, alen, w1, wk), MDPM_ERR_HEADER);
            free(copy);
        }

        /* the hops member reads no D: the same n-hat from either store */
        uint8_t *pb, *pab;
        size_t pl, pal;
        encode_file(ctx, mt, md, MDPM_STORE_PAIRS, prec, 1, &pb, &pl);
        mdpm_rt_metric p0, p1;
        assert_int_equal(mdpm_rt_open(&p0, pb, pl), 0);
        assert_int_equal(mdpm_learner_attach(ctx, pb, pl, &l, &pab, &pal), 0);
        assert_int_equal(mdpm_rt_open(&p1, pab, pal), 0);
        assert_int_equal(mdpm_rt_open_states(&tmp, pab, pal, NULL, 0), 0); /* pairs: work unused */
        /* every d* and D entry unchanged by attaching, bit for bit */
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t y = 0; y < n; y++) {
                mdpm_real a = mdpm_rt_state_dist(&p0, x, y), b = mdpm_rt_state_dist(&p1, x, y);
                assert_memory_equal(&a, &b, sizeof a);
            }
        for (uint32_t i = 0; i < N; i++)
            for (uint32_t j = 0; j < N; j++) {
                mdpm_real a = mdpm_rt_pair_dist(&p0, i, j), b = mdpm_rt_pair_dist(&p1, i, j);
                assert_memory_equal(&a, &b, sizeof a);
            }
        for (uint32_t off = MDPM_OFF_GAMMA; off <= MDPM_OFF_BOUND; off += 8)
            assert_true(mdpm_rt_param_bits(&p1, off) == mdpm_rt_param_bits(&p0, off));
        assert_int_equal(p1.iterations, p0.iterations);
        assert_int_equal(p1.precision, p0.precision);
        assert_int_equal(p1.flags, p0.flags | MDPM_FLAG_LEARNER);
        assert_true(p1.state_scale == p0.state_scale && p1.pair_scale == p0.pair_scale);
        for (uint32_t x = 0; x < n; x++)
            same_name(mdpm_rt_state_name(&p1, x), mdpm_rt_state_name(&p0, x));
        /* the same learner section in both stores' files */
        assert_int_equal(rd32(dir(pab, 10) + 12), rd32(dir(ab, 10) + 12));
        assert_memory_equal(lsec(pab), lsec(ab), rd32(dir(ab, 10) + 12));
        {
            mdpm_rt_sample s1[16], s2[16];
            mdpm_rt_demo d1, d2;
            mdpm_rt_demo_init(&d1, s1, 16);
            mdpm_rt_demo_init(&d2, s2, 16);
            static const uint32_t xs[] = {0, 3, 3, 7, 9}, as[] = {1, 0, 2, 2, 1};
            for (int k = 0; k < 5; k++) {
                assert_int_equal(mdpm_rt_demo_add(&d1, &v1, xs[k], as[k]), 0);
                assert_int_equal(mdpm_rt_demo_add(&d2, &p1, xs[k], as[k]), 0);
            }
            mdpm_rt_learner lh = {MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, 1.0, 1e-3};
            for (uint32_t x = 0; x < n; x++) {
                mdpm_real n1[3], n2[3];
                int r1 = mdpm_rt_classify_with(&v1, &d1, &lh, x, n1, NULL);
                int r2 = mdpm_rt_classify_with(&p1, &d2, &lh, x, n2, NULL);
                assert_int_equal(r1, r2);
                assert_memory_equal(n1, n2, sizeof n1);
            }
            mdpm_rt_learner g1, g2;
            assert_int_equal(mdpm_rt_learner_of(&v1, &d1, &g1), 0);
            assert_int_equal(mdpm_rt_learner_of(&p1, &d2, &g2), 0);
            assert_memory_equal(&g1, &g2, sizeof g1);
        }
        mdpm_buffer_free(ctx, pab, pal);
        mdpm_buffer_free(ctx, pb, pl);
        mdpm_buffer_free(ctx, ab, alen);
        mdpm_buffer_free(ctx, buf, len);
        free(w0);
        free(w1);
    }
    free(before);
    free(ref);
    mdpm_learner_free(ctx, &l);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

/* ---------------------------------------------- 6. the compiler's choice */

static void same_learner(const mdpm_learner *a, const mdpm_learner *b)
{
    assert_int_equal(a->rows, b->rows);
    for (uint32_t r = 0; r < a->rows; r++) {
        assert_int_equal(a->row[r].k_max, b->row[r].k_max);
        assert_int_equal(a->row[r].member, b->row[r].member);
        assert_int_equal(a->row[r].undecided, b->row[r].undecided);
        assert_memory_equal(&a->row[r].sigma_hops, &b->row[r].sigma_hops, sizeof(double));
        assert_memory_equal(&a->row[r].sigma_pairs, &b->row[r].sigma_pairs, sizeof(double));
        assert_memory_equal(&a->row[r].score_hops, &b->row[r].score_hops, sizeof(double));
        assert_memory_equal(&a->row[r].score_pairs, &b->row[r].score_pairs, sizeof(double));
    }
    assert_int_equal(a->prior, b->prior);
    assert_memory_equal(&a->alpha, &b->alpha, sizeof(double));
    assert_int_equal(a->tasks, b->tasks);
    assert_memory_equal(&a->score_pairs, &b->score_pairs, sizeof(double));
    assert_memory_equal(&a->score_hops, &b->score_hops, sizeof(double));
    assert_memory_equal(&a->score_se, &b->score_se, sizeof(double));
    assert_int_equal(a->n_states, b->n_states);
    assert_int_equal(a->hop_max, b->hop_max);
    size_t T = (size_t)a->n_states * (a->n_states - 1) / 2;
    assert_memory_equal(a->hops, b->hops, T * sizeof *a->hops);
}

/* The documented shape of every choice (mdpm.h, docs/runtime.md, "The
 * default learner"; formats/mdpm-metric.md): label prior, alpha 1e-3,
 * k_max strictly increasing and last 2^32-1, one member in every row (the
 * one whose rows' best scores are higher on average, the averages being the
 * head's two scores), each row keeping both members' sigma from the
 * documented candidates (hops 0.3, 1, 3; pairs 0.2, 1, 3 times the median
 * positive d*), scores and their standard error in [0,1], UNDECIDED on
 * every row exactly when the averages differ by less than twice the
 * standard error; and the file it makes opens, holds those values, and
 * mdpm_rt_learner_of agrees with the struct row by row (the row's member
 * with that member's sigma). */
static void check_choice_shape(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_learner *l, uint32_t member)
{
    uint32_t n = mt->n_states;
    assert_true(l->rows >= 1 && l->rows <= MDPM_LRN_ROWS_MAX);
    assert_int_equal(l->prior, MDPM_PRIOR_LABELS);
    assert_true(l->alpha == 1e-3);
    assert_true(l->score_pairs >= 0 && l->score_pairs <= 1);
    assert_true(l->score_hops >= 0 && l->score_hops <= 1);
    assert_true(l->score_se >= 0 && l->score_se <= 1);
    if (member == MDPM_MEMBER_HOPS)
        assert_true(l->score_hops > l->score_pairs);
    else
        assert_true(l->score_pairs >= l->score_hops);
    /* the averages over the sizes are the head's scores */
    double mh = 0, mp = 0;
    for (uint32_t r = 0; r < l->rows; r++) {
        mh += l->row[r].score_hops / l->rows;
        mp += l->row[r].score_pairs / l->rows;
    }
    CHECK_CLOSE(l->score_hops, mh, 1e-12, 1e-15);
    CHECK_CLOSE(l->score_pairs, mp, 1e-12, 1e-15);
    int undecided = fabs(l->score_hops - l->score_pairs) < 2 * l->score_se;
    /* the median positive d*, both middles accepted */
    size_t T = (size_t)n * (n - 1) / 2, k = 0;
    double *v = malloc((T + 1) * sizeof *v);
    for (size_t i = 0; i < T; i++)
        if (mt->d[i] > 0)
            v[k++] = mt->d[i];
    for (size_t i = 1; i < k; i++) /* insertion sort */
        for (size_t j = i; j > 0 && v[j - 1] > v[j]; j--) {
            double t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    double med_lo = k ? v[(k - 1) / 2] : 1, med_hi = k ? v[k / 2] : 1;
    free(v);
    for (uint32_t r = 0; r < l->rows; r++) {
        const mdpm_learner_row *w = &l->row[r];
        if (r)
            assert_true(w->k_max > l->row[r - 1].k_max);
        assert_int_equal(w->member, member);
        if (w->undecided != undecided)
            fail_msg("row %u: undecided %d, want %d (scores %.17g / %.17g, se %.17g)", r, w->undecided, undecided,
                     l->score_hops, l->score_pairs, l->score_se);
        assert_true(w->score_hops >= 0 && w->score_hops <= 1);
        assert_true(w->score_pairs >= 0 && w->score_pairs <= 1);
        int okh = 0, okp = 0;
        for (int c = 0; c < 3; c++) {
            static const double hs[3] = {0.3, 1, 3}, ps[3] = {0.2, 1, 3};
            okh |= w->sigma_hops == hs[c];
            okp |= fabs(w->sigma_pairs - ps[c] * med_lo) <= 1e-12 * w->sigma_pairs ||
                   fabs(w->sigma_pairs - ps[c] * med_hi) <= 1e-12 * w->sigma_pairs;
        }
        if (!okh)
            fail_msg("row %u: sigma_hops %.17g is none of the candidates", r, w->sigma_hops);
        if (!okp)
            fail_msg("row %u: sigma_pairs %.17g is none of the candidates (median %g / %g)", r, w->sigma_pairs,
                     med_lo, med_hi);
    }
    assert_int_equal(l->row[l->rows - 1].k_max, UINT32_MAX);

    uint8_t *buf, *ab;
    size_t len, alen;
    assert_int_equal(mdpm_metric_encode(ctx, mt, NULL, MDPM_PREC_U16, &buf, &len), 0);
    assert_int_equal(mdpm_learner_attach(ctx, buf, len, l, &ab, &alen), 0);
    mdpm_rt_metric rv;
    assert_int_equal(mdpm_rt_open(&rv, ab, alen), 0);
    const uint8_t *q = rv.learner;
    assert_int_equal(rd32(q), l->rows);
    assert_int_equal(rd32(q + 12), fbits((float)l->alpha));
    assert_int_equal(rd32(q + 16), fbits((float)l->score_pairs));
    assert_int_equal(rd32(q + 20), fbits((float)l->score_hops));
    assert_int_equal(rd32(q + 24), fbits((float)l->score_se));
    assert_int_equal(rd32(q + 28), l->goals != NULL);
    assert_int_equal(rd16(q + 10), l->tasks);
    for (uint32_t r = 0; r < l->rows; r++) {
        const uint8_t *w = q + 32 + 16 * r;
        assert_int_equal(rd32(w), l->row[r].k_max);
        assert_int_equal(rd16(w + 4), l->row[r].member);
        assert_int_equal(rd16(w + 6), undecided ? 1 : 0);
        assert_int_equal(rd32(w + 8), fbits((float)l->row[r].sigma_hops));
        assert_int_equal(rd32(w + 12), fbits((float)l->row[r].sigma_pairs));
    }
    /* mdpm_rt_learner_of against the struct: k distinct states -> the first
     * row with k <= k_max, its member with that member's sigma */
    for (uint32_t kk = 0; kk <= n; kk++) {
        mdpm_rt_sample st[64];
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, st, 64);
        for (uint32_t x = 0; x < kk && x < 64; x++)
            assert_int_equal(mdpm_rt_demo_add(&d, &rv, x, 0), 0);
        uint32_t r = 0;
        while (l->row[r].k_max < kk)
            r++;
        mdpm_rt_learner g;
        assert_int_equal(mdpm_rt_learner_of(&rv, &d, &g), 0);
        assert_int_equal(g.member, l->row[r].member);
        double ws = member == MDPM_MEMBER_HOPS ? l->row[r].sigma_hops : l->row[r].sigma_pairs;
        assert_true(g.sigma == (mdpm_real)(float)ws);
        assert_true(g.alpha == (mdpm_real)(float)1e-3);
        assert_int_equal(g.prior, MDPM_PRIOR_LABELS);
    }
    mdpm_buffer_free(ctx, ab, alen);
    mdpm_buffer_free(ctx, buf, len);
}

/* Behavioural check of the design claim (docs/runtime.md, "The default
 * learner"): on an open deterministic grid "the same action nearby" (the
 * hops member) generalizes better, on a random MDP, where action labels
 * mean nothing across states, the paper's pairs kernel does; mdpm compile's
 * simulation is expected to find that.  Not a property of any formula: if
 * the simulation changes, these expectations may legitimately need review. */
static void test_choose_behaviour(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *grid = NULL, *rnd = NULL;
    assert_int_equal(mdpm_gen_grid(ctx, 6, 6, 0.0, &grid), 0);
    assert_int_equal(mdpm_gen_random(ctx, 30, 5, 0.2, 0.4, 7, &rnd), 0);
    mdpm_metric *mg = compile_model(ctx, grid), *mr = compile_model(ctx, rnd);

    /* determinism: the same inputs twice, and default options spelled out */
    mdpm_learner a, b, c;
    assert_int_equal(mdpm_learner_choose(ctx, grid, mg, NULL, &a), 0);
    assert_int_equal(mdpm_learner_choose(ctx, grid, mg, NULL, &b), 0);
    same_learner(&a, &b);
    mdpm_learner_opts o;
    mdpm_learner_opts_default(&o);
    assert_int_equal(o.tasks, 24);
    assert_true(o.seed == 1);
    assert_int_equal(o.eval_max, 256);
    assert_int_equal(mdpm_learner_choose(ctx, grid, mg, &o, &c), 0);
    same_learner(&a, &c);
    {
        uint8_t *buf, *a1, *a2;
        size_t len, l1, l2;
        assert_int_equal(mdpm_metric_encode(ctx, mg, NULL, MDPM_PREC_U8, &buf, &len), 0);
        assert_int_equal(mdpm_learner_attach(ctx, buf, len, &a, &a1, &l1), 0);
        assert_int_equal(mdpm_learner_attach(ctx, buf, len, &b, &a2, &l2), 0);
        assert_int_equal(l1, l2);
        assert_memory_equal(a1, a2, l1);
        mdpm_buffer_free(ctx, a1, l1);
        mdpm_buffer_free(ctx, a2, l2);
        mdpm_buffer_free(ctx, buf, len);
    }
    /* the grid's hops: Manhattan distance, H = 10 */
    assert_int_equal(a.hop_max, 10);
    for (uint32_t x = 0; x < 36; x++)
        for (uint32_t y = x + 1; y < 36; y++)
            assert_int_equal(a.hops[tri(36, x, y)],
                             (uint32_t)(abs((int)(x / 6) - (int)(y / 6)) + abs((int)(x % 6) - (int)(y % 6))));
    /* sizes 5/10/20/40/70 % of the 36 live states, to nearest: 2, 4, 7, 14,
     * 25; rows up to the geometric means: 2, 5, 9, 18, then 2^32-1 */
    assert_int_equal(a.rows, 5);
    static const uint32_t kmax[5] = {2, 5, 9, 18, UINT32_MAX};
    for (int r = 0; r < 5; r++)
        assert_int_equal(a.row[r].k_max, kmax[r]);
    assert_int_equal(a.tasks, 24);
    check_choice_shape(ctx, mg, &a, MDPM_MEMBER_HOPS);

    mdpm_learner ra, rb;
    assert_int_equal(mdpm_learner_choose(ctx, rnd, mr, NULL, &ra), 0);
    assert_int_equal(mdpm_learner_choose(ctx, rnd, mr, NULL, &rb), 0);
    same_learner(&ra, &rb);
    check_choice_shape(ctx, mr, &ra, MDPM_MEMBER_PAIRS);

    /* argument errors: another model's metric, no D, no tasks */
    mdpm_learner e;
    assert_int_equal(mdpm_learner_choose(ctx, rnd, mg, NULL, &e), MDPM_ERR_INVAL);
    o.tasks = 0;
    assert_int_equal(mdpm_learner_choose(ctx, grid, mg, &o, &e), MDPM_ERR_INVAL);
    mdpm_learner_opts_default(&o);
    o.eval_max = 0;
    assert_int_equal(mdpm_learner_choose(ctx, grid, mg, &o, &e), MDPM_ERR_INVAL);
    {
        mdpm_metric nod = *mg;
        nod.D = NULL;
        assert_int_equal(mdpm_learner_choose(ctx, grid, &nod, NULL, &e), MDPM_ERR_INVAL);
    }

    mdpm_learner_free(ctx, &a);
    mdpm_learner_free(ctx, &b);
    mdpm_learner_free(ctx, &c);
    mdpm_learner_free(ctx, &ra);
    mdpm_learner_free(ctx, &rb);
    mdpm_metric_free(ctx, mg);
    mdpm_metric_free(ctx, mr);
    mdpm_model_free(ctx, grid);
    mdpm_model_free(ctx, rnd);
    mdpm_ctx_free(ctx);
}

/* Degenerate models still give a learner that makes a valid file: every
 * state absorbing (nothing to simulate), and a single state. */
static void test_choose_degenerate(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    static const uint32_t loops[6] = {0, 0, 1, 1, 2, 2}, one[2] = {0, 0};
    const uint32_t *nexts[2] = {loops, one};
    const uint32_t ns[2] = {3, 1};
    for (int c = 0; c < 2; c++) {
        mdpm_model *md = det_model(ctx, ns[c], 2, nexts[c]);
        mdpm_metric *mt = compile_model(ctx, md);
        mdpm_learner l;
        assert_int_equal(mdpm_learner_choose(ctx, md, mt, NULL, &l), 0);
        assert_true(l.rows >= 1);
        assert_int_equal(l.row[l.rows - 1].k_max, UINT32_MAX);
        assert_int_equal(l.hop_max, 1);
        uint8_t *buf, *ab;
        size_t len, alen;
        encode_file(ctx, mt, md, MDPM_STORE_PAIRS, MDPM_PREC_F32, 0, &buf, &len);
        assert_int_equal(mdpm_learner_attach(ctx, buf, len, &l, &ab, &alen), 0);
        mdpm_rt_metric v;
        int rc = mdpm_rt_open(&v, ab, alen);
        if (rc)
            fail_msg("%u states: the attached file does not open: %d (%s)", ns[c], rc, mdpm_strerror(rc));
        assert_int_equal(rd32(dir(ab, 10) + 12), 32 + 16 * l.rows + ns[c] * (ns[c] - 1) / 2);
        for (uint32_t x = 0; x < ns[c]; x++)
            for (uint32_t y = 0; y < ns[c]; y++)
                assert_int_equal(mdpm_rt_hops(&v, x, y), x == y ? 0 : 1);
        mdpm_rt_sample st[4];
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, st, 4);
        assert_int_equal(mdpm_rt_demo_add(&d, &v, 0, 1), 0);
        mdpm_rt_learner g;
        assert_int_equal(mdpm_rt_learner_of(&v, &d, &g), 0);
        mdpm_real nh[2];
        assert_int_equal(mdpm_rt_classify_with(&v, &d, &g, 0, nh, NULL), 1);
        mdpm_buffer_free(ctx, ab, alen);
        mdpm_buffer_free(ctx, buf, len);
        mdpm_learner_free(ctx, &l);
        mdpm_metric_free(ctx, mt);
        mdpm_model_free(ctx, md);
    }
    mdpm_ctx_free(ctx);
}

/* ------------------------------------------------- 7. mdpm_learner_pick */

/* The fixture of the pick tests: a 6-state chain (hops |x - y|, H = 5), 2
 * actions, label prior, alpha 1/64, and a hand-made D in which a pair is
 * "good" when its action is its state's parity (a = x % 2):
 *
 *     D((x,a),(y,b)) = 0 for the same pair, 1/64 when both are good or both
 *     bad, 2 otherwise.
 *
 * So the pairs kernel predicts "the good action", the hops kernel "the
 * action of the nearest demonstrated states".  Rows, each bandwidth its own
 * value:
 *
 *     row 0  k_max 1       hops   sigma_hops 0.5   sigma_pairs 0.125
 *     row 1  k_max 5       pairs  sigma_hops 1     sigma_pairs 0.25
 *     row 2  k_max 2^32-1  hops   sigma_hops 0.75  sigma_pairs 0.375
 *
 * written with UNDECIDED clear; pk_flags() sets it by editing the flag
 * bytes and fixing the CRC. */
#define PK_N 6
#define PK_ALPHA 0.015625
static const double pk_sh[3] = {0.5, 1.0, 0.75}, pk_sp[3] = {0.125, 0.25, 0.375};
static const uint32_t pk_member[3] = {MDPM_MEMBER_HOPS, MDPM_MEMBER_PAIRS, MDPM_MEMBER_HOPS};

typedef struct pkfile {
    tmet t;
    tview tv;
    uint8_t *buf; /* with the learner section */
    size_t len;
    uint32_t *hops; /* full n x n */
} pkfile;

static int pk_good(uint32_t p) { return p % 2 == (p / 2) % 2; }

static void pk_make(pkfile *f, const double *sh, const double *sp, const uint32_t *member, uint32_t rows,
                    const uint32_t *kmax)
{
    tm_init(&f->t, PK_N, 2);
    for (uint32_t x = 0; x < PK_N; x++)
        for (uint32_t y = x + 1; y < PK_N; y++)
            set_d(&f->t, x, y, (y - x) / 8.0);
    for (uint32_t i = 0; i < f->t.N; i++)
        for (uint32_t j = i + 1; j < f->t.N; j++)
            set_D(&f->t, i, j, pk_good(i) == pk_good(j) ? 1.0 / 64 : 2.0);
    tm_encode(&f->t, MDPM_PREC_F32, &f->tv);
    f->hops = chain_hops(PK_N);
    mdpm_learner_row rw[3];
    for (uint32_t r = 0; r < rows; r++)
        rw[r] = (mdpm_learner_row){kmax[r], member[r], 0, sh[r], sp[r], 0.5, 0.5};
    mdpm_learner l;
    hand_learner(&l, PK_N, f->hops, PK_N - 1, rows, rw, MDPM_PRIOR_LABELS, PK_ALPHA);
    assert_int_equal(mdpm_learner_attach(f->t.ctx, f->tv.buf, f->tv.len, &l, &f->buf, &f->len), 0);
    free(l.hops);
}

static void pk_make_default(pkfile *f)
{
    static const uint32_t kmax[3] = {1, 5, UINT32_MAX};
    pk_make(f, pk_sh, pk_sp, pk_member, 3, kmax);
}

static void pk_free(pkfile *f)
{
    free(f->hops);
    mdpm_buffer_free(f->t.ctx, f->buf, f->len);
    tv_free(&f->t, &f->tv);
    tm_free(&f->t);
}

/* UNDECIDED on the rows in `mask` (bit r: row r), clear on the others, by
 * editing the flag bytes (+6 of each row) and fixing the CRC; then open. */
static void pk_flags(pkfile *f, uint32_t mask, mdpm_rt_metric *v)
{
    uint32_t rows = rd32(lsec(f->buf));
    for (uint32_t r = 0; r < rows; r++)
        wr16(lsec(f->buf) + 32 + 16 * r + 6, mask >> r & 1);
    fix_crc(f->buf, f->len);
    assert_int_equal(rd32(f->buf + 28), own_crc(f->buf, f->len));
    assert_int_equal(mdpm_rt_open(v, f->buf, f->len), 0);
    for (uint32_t r = 0; r < rows; r++)
        assert_int_equal(rd16(v->learner + 32 + 16 * r + 6), mask >> r & 1);
}

/* A demonstration from (state, action) lists, in order. */
static void pk_demo(const mdpm_rt_metric *v, mdpm_rt_demo *d, mdpm_rt_sample *st, uint32_t cap, const uint32_t *xs,
                    const uint32_t *as, uint32_t len)
{
    mdpm_rt_demo_init(d, st, cap);
    for (uint32_t k = 0; k < len; k++)
        assert_int_equal(mdpm_rt_demo_add(d, v, xs[k], as[k]), 0);
}

/* d holds the same samples as the snapshot (as a set: the same pairs, each
 * once, with the same counts; the same total), in the same storage. */
static void pk_same_set(const mdpm_rt_demo *d, const mdpm_rt_sample *storage, uint32_t cap, const mdpm_rt_sample *snap,
                        uint32_t len, uint32_t total)
{
    assert_ptr_equal(d->samples, storage);
    assert_int_equal(d->capacity, cap);
    assert_int_equal(d->len, len);
    assert_int_equal(d->total, total);
    uint32_t sum = 0;
    for (uint32_t i = 0; i < len; i++) {
        uint32_t found = 0;
        for (uint32_t j = 0; j < d->len; j++)
            if (d->samples[j].pair == snap[i].pair) {
                found++;
                if (d->samples[j].count != snap[i].count)
                    fail_msg("pair %u: count %u after the pick, %u before", snap[i].pair, d->samples[j].count,
                             snap[i].count);
            }
        if (found != 1)
            fail_msg("pair %u: %u entries after the pick, want 1", snap[i].pair, found);
        sum += d->samples[i].count;
    }
    assert_int_equal(sum, total);
}

/* Our leave-one-out: for each demonstrated occurrence (snapshot entry i,
 * count c_i, all c_i occurrences alike), a new demonstration holding
 * everything but that one occurrence, classified at its state with one
 * member at `sigma` (label prior, `alpha`); the sum of c_i times its
 * label's probability, through mdpm_rt_classify_with (*via) and, when t is
 * given (a hand-built metric with full hop matrix `hops`), through the
 * formulas with libm (ref_nhat; the return value, else *via). */
static double loo_ours(const tmet *t, const uint32_t *hops, const mdpm_rt_metric *v, const mdpm_rt_sample *snap,
                       uint32_t len, uint32_t member, double sigma, double alpha, double *via)
{
    uint32_t m = v->n_actions, N = v->n_pairs;
    double s_via = 0, s_ref = 0;
    assert_true(N <= 64 && len <= 32);
    for (uint32_t i = 0; i < len; i++) {
        mdpm_rt_sample st[32];
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, st, 32);
        uint32_t cnt[64] = {0};
        for (uint32_t j = 0; j < len; j++) {
            uint32_t c = snap[j].count - (j == i);
            for (uint32_t k = 0; k < c; k++)
                assert_int_equal(mdpm_rt_demo_add(&d, v, snap[j].pair / m, snap[j].pair % m), 0);
            cnt[snap[j].pair] += c;
        }
        uint32_t x = snap[i].pair / m, a = snap[i].pair % m;
        mdpm_rt_learner L = {member, MDPM_PRIOR_LABELS, sigma, alpha};
        mdpm_real nh[16], pi[16];
        assert_true(m <= 16);
        assert_true(mdpm_rt_classify_with(v, &d, &L, x, nh, pi) >= 0);
        s_via += snap[i].count * (double)pi[a];
        if (t) {
            double want[16], tot = 0;
            ref_nhat(t, hops, cnt, (int)member, MDPM_PRIOR_LABELS, sigma, alpha, x, want);
            for (uint32_t b = 0; b < m; b++)
                tot += want[b];
            s_ref += snap[i].count * want[a] / tot;
        }
    }
    *via = s_via;
    return t ? s_ref : s_via;
}

static double pk_loo(const pkfile *f, const mdpm_rt_metric *v, const mdpm_rt_sample *snap, uint32_t len,
                     uint32_t member, double sigma, double *via)
{
    return loo_ours(&f->t, f->hops, v, snap, len, member, sigma, PK_ALPHA, via);
}

/* The two demonstrations of the pick tests, derived by hand:
 *
 * A, all label 0 at states 0-4, (2,0) twice: 5 states, row 1 (file member
 * pairs, sigma_hops 1, sigma_pairs 0.25).  Hops: a left-out state's label 0
 * comes from its neighbours at 1-4 hops, label 1 from the prior alone
 * (alpha_1 = alpha 2 (0 + 1/2)/6 ~ 0.003): each occurrence ~0.99, the sum
 * ~5.99.  Pairs: labels 0 at even states are good, at odd ones bad; the
 * left-out label gets e^(-1/16) from each remaining occurrence of its kind
 * (1 from its twin), the other action from the other kind: (0,0) 3:2 ->
 * 0.6, (1,0) 1:4 -> 0.2, (2,0) 2.9:1.9 -> 0.6 each, (3,0) 0.2, (4,0) 0.6:
 * ~2.8.  Hops wins.
 *
 * B, the parity labels at states 0-5 (every pair good), (2,0) and (5,1)
 * twice: 6 states, row 2 (file member hops, sigma_hops 0.75, sigma_pairs
 * 0.375).  Pairs: the left-out label gets e^(-1/24) ~ 0.96 from every other
 * occurrence, the other action e^(-16/3) ~ 0.005: each ~0.99, the sum ~7.9.
 * Hops: the nearest states (1 hop) have the other label; with
 * e^(-h/0.75) = 0.264, 0.070, 0.018, 0.005, 0.001 at 1-5 hops, (0,0) gets
 * 0.144 : 0.284 -> 0.34, (1,1) 0.079 : 0.809 -> 0.09, (3,1) 0.21 : 0.81 ->
 * 0.20, (4,0) 0.14 : 0.81 -> 0.15, and the repeated ones keep their twin at
 * 0 hops: (2,0) 1.14 : 0.56 -> 0.67 each, (5,1) 1.07 : 0.30 -> 0.78 each:
 * ~3.7.  Pairs wins. */
static const uint32_t pkA_x[6] = {0, 1, 2, 3, 2, 4}, pkA_a[6] = {0, 0, 0, 0, 0, 0};
static const uint32_t pkB_x[8] = {0, 1, 2, 3, 4, 5, 2, 5}, pkB_a[8] = {0, 1, 0, 1, 0, 1, 0, 1};

/* (a) rows without UNDECIDED: the file's learner, nothing run. */
static void test_pick_decided(void **state)
{
    (void)state;
    pkfile f;
    pk_make_default(&f);
    mdpm_rt_metric v;
    pk_flags(&f, 0, &v);
    static const struct {
        const char *what;
        const uint32_t *x, *a;
        uint32_t len, states, member;
        double sigma, sigma_pairs;
    } cases[] = {
        {"A (5 states: row 1, pairs)", pkA_x, pkA_a, 6, 5, MDPM_MEMBER_PAIRS, 0.25, 0.25},
        {"B (6 states: row 2, hops)", pkB_x, pkB_a, 8, 6, MDPM_MEMBER_HOPS, 0.75, 0.375},
        {"one state (row 0, hops)", pkA_x, pkA_a, 1, 1, MDPM_MEMBER_HOPS, 0.5, 0.125},
        {"empty (row 0, hops)", pkA_x, pkA_a, 0, 0, MDPM_MEMBER_HOPS, 0.5, 0.125},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        mdpm_rt_sample st[16], snap[16];
        mdpm_rt_demo d;
        pk_demo(&v, &d, st, 16, cases[c].x, cases[c].a, cases[c].len);
        memcpy(snap, st, sizeof st);
        uint32_t len = d.len, total = d.total;
        mdpm_learner_why why;
        memset(&why, 0xA5, sizeof why);
        assert_int_equal(pick_kernel(f.t.ctx, &v, &d, &why), 0);
        if (why.l.member != cases[c].member || why.l.sigma != (mdpm_real)cases[c].sigma)
            fail_msg("%s: member %u sigma %g, want %u sigma %g", cases[c].what, why.l.member, (double)why.l.sigma,
                     cases[c].member, cases[c].sigma);
        assert_int_equal(why.l.prior, MDPM_PRIOR_LABELS);
        assert_true(why.l.alpha == (mdpm_real)PK_ALPHA);
        assert_int_equal(why.states, cases[c].states);
        assert_int_equal(why.file_member, cases[c].member);
        assert_int_equal(why.undecided, 0);
        assert_int_equal(why.challenged, 0);
        assert_true(why.loo_hops == 0 && why.loo_pairs == 0);
        assert_true(why.sigma_pairs == cases[c].sigma_pairs); /* the row's, whatever its member */
        /* and the same as mdpm_rt_learner_of */
        mdpm_rt_learner g;
        assert_int_equal(mdpm_rt_learner_of(&v, &d, &g), 0);
        assert_memory_equal(&g, &why.l, sizeof g);
        /* nothing run: the demonstration untouched, order included */
        pk_same_set(&d, st, 16, snap, len, total);
        assert_memory_equal(st, snap, len * sizeof *st);
    }
    /* a file without a learner section */
    {
        mdpm_rt_sample st[16];
        mdpm_rt_demo d;
        pk_demo(&f.tv.v, &d, st, 16, pkA_x, pkA_a, 6);
        mdpm_learner_why why;
        assert_int_equal(pick_kernel(f.t.ctx, &f.tv.v, &d, &why), MDPM_ERR_NO_LEARNER);
    }
    pk_free(&f);
}

/* One pick with UNDECIDED on the demonstration's row: the winner and the
 * two sums against ours, the demonstration restored. */
static void pk_challenge(pkfile *f, const mdpm_rt_metric *v, const char *what, const uint32_t *xs,
                         const uint32_t *as, uint32_t n, uint32_t row, uint32_t want_states, uint32_t want_member,
                         double want_sigma, double *got_hops, double *got_pairs)
{
    mdpm_rt_sample st[16], snap[16];
    mdpm_rt_demo d;
    pk_demo(v, &d, st, 16, xs, as, n);
    memcpy(snap, st, sizeof st);
    uint32_t len = d.len, total = d.total;
    double via_h, via_p;
    double ref_h = pk_loo(f, v, snap, len, MDPM_MEMBER_HOPS, pk_sh[row], &via_h);
    double ref_p = pk_loo(f, v, snap, len, MDPM_MEMBER_PAIRS, pk_sp[row], &via_p);
    /* the two computations of ours agree */
    CHECK_CLOSE(via_h, ref_h, 1e-12, 0);
    CHECK_CLOSE(via_p, ref_p, 1e-12, 0);
    mdpm_learner_why why;
    memset(&why, 0xA5, sizeof why);
    assert_int_equal(pick_kernel(f->t.ctx, v, &d, &why), 0);
    if (why.l.member != want_member || why.l.sigma != (mdpm_real)want_sigma)
        fail_msg("%s: member %u sigma %g, want %u sigma %g (loo hops %.17g pairs %.17g, ours %.17g %.17g)", what,
                 why.l.member, (double)why.l.sigma, want_member, want_sigma, why.loo_hops, why.loo_pairs, ref_h,
                 ref_p);
    assert_int_equal(why.l.prior, MDPM_PRIOR_LABELS);
    assert_true(why.l.alpha == (mdpm_real)PK_ALPHA);
    assert_int_equal(why.states, want_states);
    assert_int_equal(why.file_member, pk_member[row]);
    assert_int_equal(why.undecided, 1);
    assert_int_equal(why.challenged, 1);
    assert_true(why.sigma_pairs == pk_sp[row]);
    CHECK_CLOSE(why.loo_hops, via_h, 1e-12, 0);
    CHECK_CLOSE(why.loo_pairs, via_p, 1e-12, 0);
    pk_same_set(&d, st, 16, snap, len, total);
    *got_hops = why.loo_hops;
    *got_pairs = why.loo_pairs;
}

/* (b) UNDECIDED: the demonstration's own leave-one-out decides. */
static void test_pick_undecided(void **state)
{
    (void)state;
    pkfile f;
    pk_make_default(&f);
    mdpm_rt_metric v;
    double h, p;

    /* every row UNDECIDED (what the compiler writes) */
    pk_flags(&f, 7, &v);
    /* A: hops wins over the file's pairs, at row 1's sigma_hops */
    pk_challenge(&f, &v, "A", pkA_x, pkA_a, 6, 1, 5, MDPM_MEMBER_HOPS, 1.0, &h, &p);
    assert_true(h > 5.9 && h < 6); /* the hand estimates above */
    assert_true(p > 2.7 && p < 2.9);
    /* B: pairs wins over the file's hops, at row 2's sigma_pairs */
    pk_challenge(&f, &v, "B", pkB_x, pkB_a, 8, 2, 6, MDPM_MEMBER_PAIRS, 0.375, &h, &p);
    assert_true(p > 7.9 && p < 8);
    assert_true(h > 3.6 && h < 3.8);
    /* B with its samples in another order: the same choice and sums */
    {
        static const uint32_t x2[8] = {5, 5, 4, 3, 2, 2, 1, 0}, a2[8] = {1, 1, 0, 1, 0, 0, 1, 0};
        double h2, p2;
        pk_challenge(&f, &v, "B reversed", x2, a2, 8, 2, 6, MDPM_MEMBER_PAIRS, 0.375, &h2, &p2);
        CHECK_CLOSE(h2, h, 1e-12, 0);
        CHECK_CLOSE(p2, p, 1e-12, 0);
    }

    /* the flag is read from the demonstration's own row: row 1 only */
    pk_flags(&f, 2, &v);
    pk_challenge(&f, &v, "A, row 1 undecided", pkA_x, pkA_a, 6, 1, 5, MDPM_MEMBER_HOPS, 1.0, &h, &p);
    {
        mdpm_rt_sample st[16];
        mdpm_rt_demo d;
        pk_demo(&v, &d, st, 16, pkB_x, pkB_a, 8);
        mdpm_learner_why why;
        assert_int_equal(pick_kernel(f.t.ctx, &v, &d, &why), 0);
        assert_int_equal(why.undecided, 0);
        assert_int_equal(why.challenged, 0);
        assert_int_equal(why.l.member, MDPM_MEMBER_HOPS); /* the file's, though pairs would win */
        assert_true(why.l.sigma == 0.75);
    }
    /* row 2 only */
    pk_flags(&f, 4, &v);
    pk_challenge(&f, &v, "B, row 2 undecided", pkB_x, pkB_a, 8, 2, 6, MDPM_MEMBER_PAIRS, 0.375, &h, &p);
    {
        mdpm_rt_sample st[16];
        mdpm_rt_demo d;
        pk_demo(&v, &d, st, 16, pkA_x, pkA_a, 6);
        mdpm_learner_why why;
        assert_int_equal(pick_kernel(f.t.ctx, &v, &d, &why), 0);
        assert_int_equal(why.undecided, 0);
        assert_int_equal(why.challenged, 0);
        assert_int_equal(why.l.member, MDPM_MEMBER_PAIRS);
        assert_true(why.l.sigma == 0.25);
    }
    pk_free(&f);
}

/* A tie goes to the file's member: bandwidths so small (2^-100) that no
 * kernel reaches another state, so both members give every left-out label
 * its prior share alone.  By hand, with the label prior
 * alpha_a = alpha 2 (c_a + 1/2)/(c + 1):
 *   2 states, (0,0) (3,1): each left out, one occurrence of the other label
 *   remains: 0.5/(0.5 + 1.5) = 1/4 each, sum 1/2;
 *   3 states, (0,0) (2,1) (4,1): (0,0) out: 0.5/(0.5 + 2.5) = 1/6; (2,1)
 *   or (4,1) out: 1.5/(1.5 + 1.5) = 1/2 each; sum 7/6. */
static void test_pick_tie(void **state)
{
    (void)state;
    pkfile f;
    const double tiny = ldexp(1.0, -100);
    const double sh[2] = {tiny, tiny}, sp[2] = {tiny, tiny};
    static const uint32_t kmax[2] = {2, UINT32_MAX};
    static const struct {
        uint32_t member[2];
    } tables[2] = {{{MDPM_MEMBER_HOPS, MDPM_MEMBER_PAIRS}}, {{MDPM_MEMBER_PAIRS, MDPM_MEMBER_HOPS}}};
    static const uint32_t x2[2] = {0, 3}, a2[2] = {0, 1}, x3[3] = {0, 2, 4}, a3[3] = {0, 1, 1};
    for (int t = 0; t < 2; t++) {
        pk_make(&f, sh, sp, tables[t].member, 2, kmax);
        mdpm_rt_metric v;
        pk_flags(&f, 3, &v);
        for (int k = 0; k < 2; k++) {
            mdpm_rt_sample st[8];
            mdpm_rt_demo d;
            pk_demo(&v, &d, st, 8, k ? x3 : x2, k ? a3 : a2, k ? 3 : 2);
            mdpm_learner_why why;
            assert_int_equal(pick_kernel(f.t.ctx, &v, &d, &why), 0);
            assert_int_equal(why.challenged, 1);
            assert_int_equal(why.states, k ? 3 : 2);
            double want = k ? 7.0 / 6 : 0.5;
            CHECK_CLOSE(why.loo_hops, want, 1e-12, 0);
            CHECK_CLOSE(why.loo_pairs, want, 1e-12, 0);
            assert_true(why.loo_hops == why.loo_pairs); /* an exact tie */
            uint32_t fm = tables[t].member[k];
            if (why.l.member != fm)
                fail_msg("table %d, %d states: a tie chose member %u, want the file's %u", t, k ? 3 : 2,
                         why.l.member, fm);
            assert_int_equal(why.file_member, fm);
            assert_true(why.l.sigma == (mdpm_real)tiny);
            assert_true(why.sigma_pairs == tiny);
        }
        pk_free(&f);
    }
}

/* (c) UNDECIDED but fewer than two demonstrated states: nothing to leave
 * out against, the file's learner. */
static void test_pick_one_state(void **state)
{
    (void)state;
    pkfile f;
    pk_make_default(&f);
    mdpm_rt_metric v;
    pk_flags(&f, 7, &v);
    static const uint32_t xs[4] = {3, 3, 3, 3}, as[4] = {0, 1, 0, 0};
    for (uint32_t n = 0; n <= 4; n++) { /* empty, then one state with 1-4 occurrences and two labels */
        mdpm_rt_sample st[8], snap[8];
        mdpm_rt_demo d;
        pk_demo(&v, &d, st, 8, xs, as, n);
        memcpy(snap, st, sizeof st);
        uint32_t len = d.len, total = d.total;
        mdpm_learner_why why;
        memset(&why, 0xA5, sizeof why);
        assert_int_equal(pick_kernel(f.t.ctx, &v, &d, &why), 0);
        assert_int_equal(why.states, n ? 1 : 0);
        assert_int_equal(why.undecided, 1);
        assert_int_equal(why.challenged, 0);
        assert_int_equal(why.file_member, MDPM_MEMBER_HOPS);
        assert_int_equal(why.l.member, MDPM_MEMBER_HOPS); /* row 0 */
        assert_true(why.l.sigma == 0.5);
        assert_true(why.sigma_pairs == 0.125);
        assert_true(why.loo_hops == 0 && why.loo_pairs == 0);
        assert_memory_equal(st, snap, len * sizeof *st);
        assert_int_equal(d.len, len);
        assert_int_equal(d.total, total);
    }
    pk_free(&f);
}

/* A compiled model the simulation cannot decide, end to end: random 8 x 2
 * (successor fractions 0.3-0.6, seed 2), whose two members' averages are
 * about 1.1 standard errors apart (between 1 and 2, so a threshold of one
 * standard error, or none, is caught).  Like test_choose_behaviour this
 * fixture depends on the simulation: the explicit "undecided" below says
 * so if it stops being one.  Then the file: every row UNDECIDED, and
 * mdpm_learner_pick on it challenges a demonstration of several states,
 * with sums equal to ours at the row's two bandwidths, the larger sum's
 * member returned (the file's on a tie), the demonstration restored. */
static void test_choose_undecided(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *md = NULL;
    assert_int_equal(mdpm_gen_random(ctx, 8, 2, 0.3, 0.6, 2, &md), 0);
    mdpm_metric *mt = compile_model(ctx, md);
    mdpm_learner l;
    assert_int_equal(mdpm_learner_choose(ctx, md, mt, NULL, &l), 0);
    if (!(fabs(l.score_hops - l.score_pairs) < 2 * l.score_se))
        fail_msg("fixture: random 8x2 seed 2 is no longer undecided (hops %.4f pairs %.4f se %.4f): pick another",
                 l.score_hops, l.score_pairs, l.score_se);
    for (uint32_t r = 0; r < l.rows; r++)
        assert_int_equal(l.row[r].undecided, 1);
    check_choice_shape(ctx, mt, &l, l.score_hops > l.score_pairs ? MDPM_MEMBER_HOPS : MDPM_MEMBER_PAIRS);

    uint8_t *buf, *ab;
    size_t len, alen;
    encode_file(ctx, mt, md, MDPM_STORE_PAIRS, MDPM_PREC_F32, 0, &buf, &len);
    assert_int_equal(mdpm_learner_attach(ctx, buf, len, &l, &ab, &alen), 0);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, ab, alen), 0);
    for (uint32_t r = 0; r < l.rows; r++)
        assert_int_equal(rd16(v.learner + 32 + 16 * r + 6), MDPM_LRN_UNDECIDED);
    /* demonstrations of 2, 3, 5 and 8 states with repeats, labels mixed
     * (set 0) or all action 1 (set 1: the hops kernel sees the left-out
     * label at every other state and the other action only in the prior,
     * about one per occurrence, the most any member can get: hops wins
     * whatever the file's member) */
    static const uint32_t xs[12] = {0, 5, 5, 2, 7, 3, 1, 4, 6, 2, 0, 7};
    static const uint32_t as[2][12] = {{1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 1, 0}, {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1}};
    static const uint32_t lens[4] = {3, 4, 6, 12}, want_states[4] = {2, 3, 5, 8};
    for (int c = 0; c < 8; c++) {
        mdpm_rt_sample st[16], snap[16];
        mdpm_rt_demo d;
        pk_demo(&v, &d, st, 16, xs, as[c / 4], lens[c % 4]);
        memcpy(snap, st, sizeof st);
        uint32_t dl = d.len, total = d.total, r = 0;
        while (l.row[r].k_max < want_states[c % 4])
            r++;
        double sh = (float)l.row[r].sigma_hops, sp = (float)l.row[r].sigma_pairs, al = (float)l.alpha;
        double vh, vp;
        loo_ours(NULL, NULL, &v, snap, dl, MDPM_MEMBER_HOPS, sh, al, &vh);
        loo_ours(NULL, NULL, &v, snap, dl, MDPM_MEMBER_PAIRS, sp, al, &vp);
        mdpm_learner_why why;
        assert_int_equal(pick_kernel(ctx, &v, &d, &why), 0);
        assert_int_equal(why.states, want_states[c % 4]);
        assert_int_equal(why.undecided, 1);
        assert_int_equal(why.challenged, 1);
        assert_int_equal(why.file_member, l.row[r].member);
        assert_true(why.sigma_pairs == sp);
        CHECK_CLOSE(why.loo_hops, vh, 1e-12, 0);
        CHECK_CLOSE(why.loo_pairs, vp, 1e-12, 0);
        /* the larger sum's member at its own sigma (a near tie, which
         * rounding could turn either way, is not judged) */
        if (fabs(vh - vp) > 1e-9 * (vh + vp)) {
            uint32_t want = vh > vp ? MDPM_MEMBER_HOPS : MDPM_MEMBER_PAIRS;
            assert_int_equal(why.l.member, want);
            assert_true(why.l.sigma == (mdpm_real)(want == MDPM_MEMBER_HOPS ? sh : sp));
        }
        if (c >= 4) {
            assert_true(vh > 0.99 * total && vh < total);
            assert_int_equal(why.l.member, MDPM_MEMBER_HOPS);
            assert_true(why.l.sigma == (mdpm_real)sh);
        }
        assert_int_equal(why.l.prior, MDPM_PRIOR_LABELS);
        assert_true(why.l.alpha == (mdpm_real)al);
        pk_same_set(&d, st, 16, snap, dl, total);
    }
    mdpm_buffer_free(ctx, ab, alen);
    mdpm_buffer_free(ctx, buf, len);
    mdpm_learner_free(ctx, &l);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

/* ------------------------------------------- mdpm_learner_decision by hand */

/* The action column of `mdpm classify` with the default learner
 * (mdpm.h, mdpm_learner_decision): mdpm_decision's rule -- the unique top
 * action, or the lowest top action when the top actions are one action in
 * effect at x (D = 0 between them), else a tie -- and, for a tie left by
 * the hops member, the pairs kernel (same prior and alpha, sigma the row's
 * sigma_pairs) among the tied actions: the one of largest probability, a
 * tie (-1) if that ties too.
 *
 * The fixture: a star of 5 states (centre 0, leaves 1-4: h(0,leaf) = 1,
 * h(leaf,leaf') = 2, hop_max 2), 3 actions, one learner row (hops,
 * sigma_hops 1, sigma_pairs 1/2, the label prior, alpha 1/64), the pair
 * metric the L1 distance between points of the plane that each test places
 * by hand (multiples of 1/8: exact in f32; a true pseudometric, so D = 0
 * between two pairs makes their kernels equal everywhere).  Demonstrated
 * states at equal hop distance from x with the same number of occurrences
 * of each label give the hops kernel an exact tie (the same exponentials,
 * the same alpha_a).  Every expected action is derived by hand in the
 * test's comment and checked against our own n-hat (libm exp over the
 * hop matrix for the hops kernel, over mdpm_rt_pair_dist for the pairs
 * kernel); the hops posterior passed in is the runtime's (as `mdpm
 * classify` passes it) and, separately, ours. */
#define LD_N 5
#define LD_M 3
#define LD_ALPHA 0.015625
#define LD_SH 1.0
#define LD_SP 0.5

typedef struct ldfile {
    tmet t;
    tview tv;
    uint8_t *buf;
    size_t len;
    mdpm_rt_metric v;
    double pt[LD_N * LD_M][2];
} ldfile;

static uint32_t ld_hop(uint32_t x, uint32_t y) { return x == y ? 0 : x == 0 || y == 0 ? 1 : 2; }

/* Points: pairs not placed by the test sit far out, apart from each other. */
static void ld_points(double pt[LD_N * LD_M][2])
{
    for (uint32_t p = 0; p < LD_N * LD_M; p++)
        pt[p][0] = 16 + 2.0 * p, pt[p][1] = 16;
}

static void ld_make(ldfile *f, const double pt[LD_N * LD_M][2])
{
    memcpy(f->pt, pt, sizeof f->pt);
    tm_init(&f->t, LD_N, LD_M);
    for (uint32_t x = 0; x < LD_N; x++)
        for (uint32_t y = x + 1; y < LD_N; y++)
            set_d(&f->t, x, y, ld_hop(x, y) / 8.0);
    for (uint32_t i = 0; i < f->t.N; i++)
        for (uint32_t j = i + 1; j < f->t.N; j++)
            set_D(&f->t, i, j, fabs(pt[i][0] - pt[j][0]) + fabs(pt[i][1] - pt[j][1]));
    tm_encode(&f->t, MDPM_PREC_F32, &f->tv);
    uint32_t full[LD_N * LD_N];
    for (uint32_t x = 0; x < LD_N; x++)
        for (uint32_t y = 0; y < LD_N; y++)
            full[x * LD_N + y] = ld_hop(x, y);
    static const mdpm_learner_row rw[1] = {{UINT32_MAX, MDPM_MEMBER_HOPS, 0, LD_SH, LD_SP, 0.5, 0.5}};
    mdpm_learner l;
    hand_learner(&l, LD_N, full, 2, 1, rw, MDPM_PRIOR_LABELS, LD_ALPHA);
    assert_int_equal(mdpm_learner_attach(f->t.ctx, f->tv.buf, f->tv.len, &l, &f->buf, &f->len), 0);
    free(l.hops);
    assert_int_equal(mdpm_rt_open(&f->v, f->buf, f->len), 0);
    /* the file holds our D exactly, and our hops */
    for (uint32_t i = 0; i < f->t.N; i++)
        for (uint32_t j = 0; j < f->t.N; j++)
            assert_true((double)mdpm_rt_pair_dist(&f->v, i, j) == f->t.D[i * f->t.N + j]);
    for (uint32_t x = 0; x < LD_N; x++)
        for (uint32_t y = 0; y < LD_N; y++)
            assert_int_equal(mdpm_rt_hops(&f->v, x, y), ld_hop(x, y));
}

static void ld_free(ldfile *f)
{
    mdpm_buffer_free(f->t.ctx, f->buf, f->len);
    tv_free(&f->t, &f->tv);
    tm_free(&f->t);
}

/* Our n-hat and posterior at x: the hops kernel over ld_hop with action
 * identity, or the pairs kernel over mdpm_rt_pair_dist; libm exp; the label
 * prior alpha_a = alpha m (c_a + 1/m)/(c + 1) or the uniform alpha. */
static void ld_nhat(const mdpm_rt_metric *v, const mdpm_rt_demo *d, uint32_t member, uint32_t prior, double sigma,
                    double alpha, uint32_t x, double *pi)
{
    const uint32_t m = LD_M;
    double ca[LD_M] = {0}, c = 0, nh[LD_M], tot = 0;
    for (uint32_t k = 0; k < d->len; k++) {
        ca[d->samples[k].pair % m] += d->samples[k].count;
        c += d->samples[k].count;
    }
    for (uint32_t a = 0; a < m; a++) {
        double s = 0;
        for (uint32_t k = 0; k < d->len; k++) {
            uint32_t p = d->samples[k].pair, n = d->samples[k].count;
            if (member == MDPM_MEMBER_PAIRS)
                s += exp(-(double)mdpm_rt_pair_dist(v, x * m + a, p) / sigma) * n;
            else if (p % m == a)
                s += exp(-(double)ld_hop(x, p / m) / sigma) * n;
        }
        nh[a] = s + (prior == MDPM_PRIOR_UNIFORM ? alpha : alpha * m * (ca[a] + 1.0 / m) / (c + 1));
        tot += nh[a];
    }
    for (uint32_t a = 0; a < m; a++)
        pi[a] = nh[a] / tot;
}

/* The top actions of a posterior as a mask (the header's tolerance). */
static uint32_t ld_top(const double *pi)
{
    double mx = 0;
    uint32_t mask = 0;
    for (uint32_t a = 0; a < LD_M; a++)
        mx = pi[a] > mx ? pi[a] : mx;
    for (uint32_t a = 0; a < LD_M; a++)
        mask |= (uint32_t)(pi[a] >= mx - MDPM_RT_TIE_TOL) << a;
    return mask;
}

static void ld_demo(const mdpm_rt_metric *v, mdpm_rt_demo *d, mdpm_rt_sample *st, const uint32_t *xs,
                    const uint32_t *as, uint32_t len)
{
    mdpm_rt_demo_init(d, st, 8);
    for (uint32_t k = 0; k < len; k++)
        assert_int_equal(mdpm_rt_demo_add(d, v, xs[k], as[k]), 0);
}

/* The file's default learner for d, as `mdpm classify` gets it. */
static void ld_why(ldfile *f, mdpm_rt_demo *d, mdpm_learner_why *why)
{
    assert_int_equal(pick_kernel(f->t.ctx, &f->v, d, why), 0);
    assert_int_equal(why->l.member, MDPM_MEMBER_HOPS);
    assert_int_equal(why->l.prior, MDPM_PRIOR_LABELS);
    assert_true(why->l.sigma == LD_SH);
    assert_true(why->l.alpha == LD_ALPHA);
    assert_true(why->sigma_pairs == LD_SP);
}

/* Our pairs kernel's claim for a hand-derived answer among the actions in
 * `top`: want >= 0 beats every other one by far more than the tolerance;
 * want < 0: the largest of them is shared exactly. */
static void ld_pairs_claim(const char *what, const double *pp, uint32_t top, int want)
{
    double best = -1;
    uint32_t at = 0;
    for (uint32_t a = 0; a < LD_M; a++)
        if (top >> a & 1) {
            if (pp[a] > best)
                best = pp[a], at = 1;
            else if (pp[a] == best)
                at++;
        }
    for (uint32_t a = 0; a < LD_M; a++) {
        if (!(top >> a & 1))
            continue;
        if (want >= 0 && (uint32_t)want != a && !(pp[want] - pp[a] > 1e-6))
            fail_msg("%s: fixture: our pairs pi[%d] = %.17g does not beat pi[%u] = %.17g", what, want, pp[want], a,
                     pp[a]);
    }
    if (want >= 0 && !(top >> want & 1))
        fail_msg("%s: fixture: action %d is not tied", what, want);
    if (want < 0 && at < 2)
        fail_msg("%s: fixture: our pairs kernel does not tie among the tied actions", what);
}

/* One hops tie (or decision) from a demonstration: the file's learner, the
 * runtime's hops posterior against ours and its top actions against the
 * hand-derived `top`; then the decision, from the runtime's posterior and
 * from ours, must be `want`. */
static void ld_case(ldfile *f, const char *what, const uint32_t *xs, const uint32_t *as, uint32_t len, uint32_t x,
                    uint32_t top, const mdpm_learner_why *override, int want)
{
    mdpm_rt_sample st[8];
    mdpm_rt_demo d;
    ld_demo(&f->v, &d, st, xs, as, len);
    mdpm_learner_why why;
    ld_why(f, &d, &why);
    mdpm_real nh[LD_M], pi[LD_M], scratch[2 * LD_M];
    assert_true(mdpm_rt_classify_with(&f->v, &d, &why.l, x, nh, pi) >= 0);
    double ours[LD_M], lib[LD_M];
    ld_nhat(&f->v, &d, MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, LD_SH, LD_ALPHA, x, ours);
    for (uint32_t a = 0; a < LD_M; a++) {
        CHECK_CLOSE(pi[a], ours[a], 1e-12, 0);
        lib[a] = (double)pi[a];
    }
    if (ld_top(ours) != top || ld_top(lib) != top)
        fail_msg("%s: fixture: top actions %#x (ours) %#x (runtime), want %#x", what, ld_top(ours), ld_top(lib), top);
    if (override)
        why = *override;
    int got = mdpm_learner_decision(&f->v, &d, &why, x, pi, scratch);
    if (got != want)
        fail_msg("%s: mdpm_learner_decision = %d, want %d (member %u, sigma_pairs %g)", what, got, want, why.l.member,
                 why.sigma_pairs);
    mdpm_real mine[LD_M];
    for (uint32_t a = 0; a < LD_M; a++)
        mine[a] = (mdpm_real)ours[a];
    got = mdpm_learner_decision(&f->v, &d, &why, x, mine, scratch);
    if (got != want)
        fail_msg("%s (our posterior): mdpm_learner_decision = %d, want %d", what, got, want);
}

/* Our pairs posterior at x at sigma_pairs with the label prior. */
static void ld_pairs(ldfile *f, const uint32_t *xs, const uint32_t *as, uint32_t len, uint32_t x, double sigma,
                     uint32_t prior, double alpha, double *pp)
{
    mdpm_rt_sample st[8];
    mdpm_rt_demo d;
    ld_demo(&f->v, &d, st, xs, as, len);
    ld_nhat(&f->v, &d, MDPM_MEMBER_PAIRS, prior, sigma, alpha, x, pp);
}

/* The decision for a posterior given by hand (the function's input), with
 * the file's learner for the demonstration or `override`. */
static int ld_hand(ldfile *f, const uint32_t *xs, const uint32_t *as, uint32_t len, uint32_t x, const double *p,
                   const mdpm_learner_why *override)
{
    mdpm_rt_sample st[8];
    mdpm_rt_demo d;
    ld_demo(&f->v, &d, st, xs, as, len);
    mdpm_learner_why why;
    ld_why(f, &d, &why);
    if (override)
        why = *override;
    mdpm_real pi[LD_M], scratch[2 * LD_M];
    for (uint32_t a = 0; a < LD_M; a++)
        pi[a] = (mdpm_real)p[a];
    return mdpm_learner_decision(&f->v, &d, &why, x, pi, scratch);
}

/* The three learners a test runs each case under: the file's (hops, the
 * tie-break on), the pairs member (no tie-break), no pairs bandwidth. */
static void ld_variants(mdpm_learner_why w[3])
{
    memset(w, 0, 3 * sizeof *w);
    for (int k = 0; k < 3; k++) {
        w[k].l = (mdpm_rt_learner){MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, LD_SH, LD_ALPHA};
        w[k].states = 2;
        w[k].file_member = MDPM_MEMBER_HOPS;
        w[k].sigma_pairs = LD_SP;
    }
    w[1].l.member = MDPM_MEMBER_PAIRS;
    w[1].l.sigma = LD_SP;
    w[2].sigma_pairs = 0;
}

/* Fixture A (tests 1-3): demonstrated points (1,0) at (0,0), (2,1) at (1,0).
 * At the centre x = 0: (0,0) at (1/2,0), 1/2 from both; (0,1) at (0,1/8),
 * 1/8 and 9/8; (0,2) at (0,0), on (1,0).  At the leaf x = 3 the first two
 * swapped: (3,0) at (0,1/8), (3,1) at (1/2,0); (3,2) at (1,0), on (2,1).
 * With sigma_pairs 1/2 the kernel sums are
 *   x = 0: a0 2e^-1 = 0.736, a1 e^-1/4 + e^-9/4 = 0.884, a2 1 + e^-2 = 1.135
 * (x = 3 the same with a0 and a1 swapped): the pairs kernel's overall
 * favourite is action 2, and between 0 and 1 it is 1 at x = 0, 0 at x = 3.
 * (At sigma 1, the hops bandwidth, 0 and 1 would swap: 2e^-1/2 = 1.213 >
 * e^-1/8 + e^-9/8 = 1.207.)  The label prior gives both 4 alpha/3 (one
 * occurrence each) and action 2 alpha/3, so these orders hold for the
 * probabilities too. */
static void ld_fixture_a(ldfile *f)
{
    double pt[LD_N * LD_M][2];
    ld_points(pt);
    pt[1 * LD_M + 0][0] = 0, pt[1 * LD_M + 0][1] = 0;
    pt[2 * LD_M + 1][0] = 1, pt[2 * LD_M + 1][1] = 0;
    pt[0 * LD_M + 0][0] = 0.5, pt[0 * LD_M + 0][1] = 0;
    pt[0 * LD_M + 1][0] = 0, pt[0 * LD_M + 1][1] = 0.125;
    pt[0 * LD_M + 2][0] = 0, pt[0 * LD_M + 2][1] = 0;
    pt[3 * LD_M + 0][0] = 0, pt[3 * LD_M + 0][1] = 0.125;
    pt[3 * LD_M + 1][0] = 0.5, pt[3 * LD_M + 1][1] = 0;
    pt[3 * LD_M + 2][0] = 1, pt[3 * LD_M + 2][1] = 0;
    ld_make(f, pt);
}
static const uint32_t ldA_x[2] = {1, 2}, ldA_a[2] = {0, 1};

/* (1) a unique top action is the answer, whatever the member and the
 * pairs kernel (which at these states would pick another action). */
static void test_decision_unique(void **state)
{
    (void)state;
    ldfile f;
    ld_fixture_a(&f);
    mdpm_learner_why w[3];
    ld_variants(w);
    /* demonstrations with a unique hops top at the centre:
     *   (1,0) twice, (2,1): a0 2e^-1 + alpha 3 (2 + 1/3)/4 beats a1 e^-1 + alpha 3 (1 + 1/3)/4: 0;
     *     pairs there: a0 3e^-1 = 1.10, a1 2e^-1/4 + e^-9/4 = 1.66, a2 2 + e^-2: 2
     *   (1,0), (2,1) twice: 1; pairs a0 3e^-1 = 1.10, a1 e^-1/4 + 2e^-9/4 = 0.99,
     *     a2 1 + 2e^-2 = 1.27: 2 */
    static const uint32_t x1[3] = {1, 1, 2}, a1[3] = {0, 0, 1}, x2[3] = {1, 2, 2}, a2[3] = {0, 1, 1};
    double pp[LD_M];
    ld_pairs(&f, x1, a1, 3, 0, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("unique 0: pairs favour 2", pp, 7, 2);
    ld_pairs(&f, x2, a2, 3, 0, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("unique 1: pairs favour 2", pp, 7, 2);
    for (int k = 0; k < 3; k++) {
        ld_case(&f, "(1,0)x2 (2,1) at 0", x1, a1, 3, 0, 1, k ? &w[k] : NULL, 0);
        ld_case(&f, "(1,0) (2,1)x2 at 0", x2, a2, 3, 0, 2, k ? &w[k] : NULL, 1);
    }
    /* posteriors by hand at the centre, with the tie demonstration (where a
     * tie between 0 and 1 would go to 1, and one of all three to 2) */
    static const struct {
        double pi[LD_M];
        int want;
    } hp[] = {
        {{0.6, 0.4, 0}, 0},
        {{0.5, 0.5 - 1e-9, 0}, 0}, /* beyond the tolerance: not a tie */
        {{0.5 - 1e-9, 0.5, 0}, 1},
        {{0.25, 0.25, 0.5}, 2},
        {{0.3, 0.4, 0.3}, 1},
        {{0.5, 0.1, 0.4}, 0},
    };
    for (size_t c = 0; c < sizeof hp / sizeof hp[0]; c++)
        for (int k = 0; k < 3; k++) {
            int got = ld_hand(&f, ldA_x, ldA_a, 2, 0, hp[c].pi, k ? &w[k] : NULL);
            if (got != hp[c].want)
                fail_msg("pi {%.17g, %.17g, %.17g} variant %d: %d, want %d", hp[c].pi[0], hp[c].pi[1],
                         hp[c].pi[2], k, got, hp[c].want);
        }
    ld_free(&f);
}

/* Fixture B (test 2, three tied): (1,0) at (0,0), (2,1) at (1,0), (3,2) at
 * (2,0), one hop from the centre each: the hops kernel ties all three.  At
 * the centre (0,0) at (1,1/2): distances 3/2 1/2 3/2; (0,1) at (1,1): 2 1 2;
 * (0,2) at (1,1/4): 5/4 1/4 5/4.  Sigma 1/2: a0 2e^-3 + e^-1 = 0.468,
 * a1 2e^-4 + e^-2 = 0.172, a2 2e^-5/2 + e^-1/2 = 0.771: 2 (the last
 * tied, after a first that is not the best and a second that is worse). */
static void ld_fixture_b(ldfile *f)
{
    double pt[LD_N * LD_M][2];
    ld_points(pt);
    pt[1 * LD_M + 0][0] = 0, pt[1 * LD_M + 0][1] = 0;
    pt[2 * LD_M + 1][0] = 1, pt[2 * LD_M + 1][1] = 0;
    pt[3 * LD_M + 2][0] = 2, pt[3 * LD_M + 2][1] = 0;
    pt[0 * LD_M + 0][0] = 1, pt[0 * LD_M + 0][1] = 0.5;
    pt[0 * LD_M + 1][0] = 1, pt[0 * LD_M + 1][1] = 1;
    pt[0 * LD_M + 2][0] = 1, pt[0 * LD_M + 2][1] = 0.25;
    ld_make(f, pt);
}
static const uint32_t ldB_x[3] = {1, 2, 3}, ldB_a[3] = {0, 1, 2};

/* Fixture P (tests 2 and 5, the prior): (1,0) and (1,1) both at (0,0),
 * (2,2) at (1,0); at the centre (0,0) at (1/2,1/4) and (0,1) at (1/2,-1/4):
 * 3/4 from every demonstrated point, so their kernel sums are equal and only
 * the prior can order them.  Demonstration (1,0), (2,2) x3: c = (1,0,3),
 * alpha_0 = alpha 3 (4/3)/5 = 4 alpha/5 > alpha_1 = alpha/5: action 0 with
 * the label prior; (1,1), (2,2) x3: action 1; the uniform prior, or alpha 0:
 * a tie. */
static void ld_fixture_p(ldfile *f)
{
    double pt[LD_N * LD_M][2];
    ld_points(pt);
    pt[1 * LD_M + 0][0] = 0, pt[1 * LD_M + 0][1] = 0;
    pt[1 * LD_M + 1][0] = 0, pt[1 * LD_M + 1][1] = 0;
    pt[2 * LD_M + 2][0] = 1, pt[2 * LD_M + 2][1] = 0;
    pt[0 * LD_M + 0][0] = 0.5, pt[0 * LD_M + 0][1] = 0.25;
    pt[0 * LD_M + 1][0] = 0.5, pt[0 * LD_M + 1][1] = -0.25;
    ld_make(f, pt);
}
static const uint32_t ldP_x[4] = {1, 2, 2, 2}, ldP_a0[4] = {0, 2, 2, 2}, ldP_a1[4] = {1, 2, 2, 2};

/* (2) a hops tie between actions that differ in effect goes to the pairs
 * kernel's favourite among the tied actions. */
static void test_decision_tie_break(void **state)
{
    (void)state;
    ldfile f;
    ld_fixture_a(&f);
    double pp[LD_M];
    /* (1,0), (2,1): equidistant (1 hop from the centre, 2 from leaf 3),
     * different labels: the hops kernel ties 0 and 1 exactly, D > 0 */
    assert_true(mdpm_rt_pair_dist(&f.v, 0 * LD_M + 0, 0 * LD_M + 1) > 0);
    assert_true(mdpm_rt_pair_dist(&f.v, 3 * LD_M + 0, 3 * LD_M + 1) > 0);
    ld_pairs(&f, ldA_x, ldA_a, 2, 0, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("A at 0", pp, 3, 1);
    ld_pairs_claim("A at 0, overall", pp, 7, 2); /* not the tied set's */
    ld_pairs(&f, ldA_x, ldA_a, 2, 0, LD_SH, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("A at 0, hops sigma", pp, 3, 0); /* the wrong bandwidth's answer */
    ld_case(&f, "A at 0", ldA_x, ldA_a, 2, 0, 3, NULL, 1);
    ld_pairs(&f, ldA_x, ldA_a, 2, 3, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("A at 3", pp, 3, 0);
    ld_case(&f, "A at 3", ldA_x, ldA_a, 2, 3, 3, NULL, 0);
    /* the same ties given by hand, within the tolerance either way */
    static const double t1[LD_M] = {0.5, 0.5 - 1e-13, 0}, t2[LD_M] = {0.5 - 1e-13, 0.5, 0};
    assert_int_equal(ld_hand(&f, ldA_x, ldA_a, 2, 0, t1, NULL), 1);
    assert_int_equal(ld_hand(&f, ldA_x, ldA_a, 2, 0, t2, NULL), 1);
    assert_int_equal(ld_hand(&f, ldA_x, ldA_a, 2, 3, t1, NULL), 0);
    assert_int_equal(ld_hand(&f, ldA_x, ldA_a, 2, 3, t2, NULL), 0);
    /* all three tied by hand: the overall favourite, 2 */
    static const double t3[LD_M] = {1.0 / 3, 1.0 / 3, 1.0 / 3};
    assert_int_equal(ld_hand(&f, ldA_x, ldA_a, 2, 0, t3, NULL), 2);
    ld_free(&f);

    /* three tied by the hops kernel */
    ld_fixture_b(&f);
    ld_pairs(&f, ldB_x, ldB_a, 3, 0, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("B at 0", pp, 7, 2);
    ld_pairs_claim("B at 0 (0 beats 1)", pp, 3, 0);
    ld_case(&f, "B at 0", ldB_x, ldB_a, 3, 0, 7, NULL, 2);
    ld_free(&f);

    /* the learner's prior and alpha are the tie-break's: a tie given by
     * hand, which only the label prior decides */
    ld_fixture_p(&f);
    static const double t01[LD_M] = {0.5, 0.5, 0};
    ld_pairs(&f, ldP_x, ldP_a0, 4, 0, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("P0 at 0", pp, 3, 0);
    assert_int_equal(ld_hand(&f, ldP_x, ldP_a0, 4, 0, t01, NULL), 0);
    ld_pairs(&f, ldP_x, ldP_a1, 4, 0, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("P1 at 0", pp, 3, 1);
    assert_int_equal(ld_hand(&f, ldP_x, ldP_a1, 4, 0, t01, NULL), 1);
    ld_free(&f);
}

/* (3) the same ties with the pairs member, or without a pairs bandwidth:
 * no tie-break, -1. */
static void test_decision_no_break(void **state)
{
    (void)state;
    ldfile f;
    mdpm_learner_why w[3];
    ld_variants(w);
    ld_fixture_a(&f);
    ld_case(&f, "A at 0, file's learner", ldA_x, ldA_a, 2, 0, 3, &w[0], 1); /* the control */
    ld_case(&f, "A at 0, pairs member", ldA_x, ldA_a, 2, 0, 3, &w[1], -1);
    ld_case(&f, "A at 0, sigma_pairs 0", ldA_x, ldA_a, 2, 0, 3, &w[2], -1);
    ld_case(&f, "A at 3, pairs member", ldA_x, ldA_a, 2, 3, 3, &w[1], -1);
    ld_case(&f, "A at 3, sigma_pairs 0", ldA_x, ldA_a, 2, 3, 3, &w[2], -1);
    /* the pairs member at the hops bandwidth, and with sigma_pairs 0 too */
    mdpm_learner_why p = w[1];
    p.l.sigma = LD_SH;
    ld_case(&f, "A at 0, pairs member sigma 1", ldA_x, ldA_a, 2, 0, 3, &p, -1);
    p.sigma_pairs = 0;
    ld_case(&f, "A at 0, pairs member, sigma_pairs 0", ldA_x, ldA_a, 2, 0, 3, &p, -1);
    ld_free(&f);
    ld_fixture_b(&f);
    ld_case(&f, "B at 0, pairs member", ldB_x, ldB_a, 3, 0, 7, &w[1], -1);
    ld_case(&f, "B at 0, sigma_pairs 0", ldB_x, ldB_a, 3, 0, 7, &w[2], -1);
    ld_free(&f);
}

/* (4) a tie in effect: the lowest tied action, with no tie-break needed.
 * Fixture: the centre is absorbing, its three actions at one point (1/2,
 * 1/2), so D = 0 between them and their pairs kernels are equal (a
 * tie-break would tie: -1); (1,0) at (0,0), (2,1) at (1,0), (1,1) at (0,1),
 * (2,2) at (1,1), (3,2) at (2,0).  Leaf 4: (4,0) and (4,1) at (3,3) (one
 * action in effect: into a wall), (4,2) at (3,7/2), not. */
static void test_decision_same_effect(void **state)
{
    (void)state;
    ldfile f;
    double pt[LD_N * LD_M][2];
    ld_points(pt);
    for (uint32_t a = 0; a < LD_M; a++)
        pt[a][0] = pt[a][1] = 0.5;
    pt[1 * LD_M + 0][0] = 0, pt[1 * LD_M + 0][1] = 0;
    pt[2 * LD_M + 1][0] = 1, pt[2 * LD_M + 1][1] = 0;
    pt[1 * LD_M + 1][0] = 0, pt[1 * LD_M + 1][1] = 1;
    pt[2 * LD_M + 2][0] = 1, pt[2 * LD_M + 2][1] = 1;
    pt[3 * LD_M + 2][0] = 2, pt[3 * LD_M + 2][1] = 0;
    pt[4 * LD_M + 0][0] = 3, pt[4 * LD_M + 0][1] = 3;
    pt[4 * LD_M + 1][0] = 3, pt[4 * LD_M + 1][1] = 3;
    pt[4 * LD_M + 2][0] = 3, pt[4 * LD_M + 2][1] = 3.5;
    ld_make(&f, pt);
    for (uint32_t a = 0; a < LD_M; a++)
        for (uint32_t b = 0; b < LD_M; b++)
            assert_true(mdpm_rt_pair_dist(&f.v, a, b) == 0);
    assert_true(mdpm_rt_pair_dist(&f.v, 4 * LD_M + 0, 4 * LD_M + 1) == 0);
    assert_true(mdpm_rt_pair_dist(&f.v, 4 * LD_M + 0, 4 * LD_M + 2) > 0);
    mdpm_learner_why w[3];
    ld_variants(w);
    static const uint32_t x01[2] = {1, 2}, a01[2] = {0, 1}, x12[2] = {1, 2}, a12[2] = {1, 2};
    static const struct {
        const char *what;
        const uint32_t *x, *a;
        uint32_t len, at, top;
        int want;
    } cs[] = {
        {"(1,0) (2,1) at 0: 0 and 1 tied", x01, a01, 2, 0, 3, 0},
        {"(1,1) (2,2) at 0: 1 and 2 tied", x12, a12, 2, 0, 6, 1},
        {"(1,0) (2,1) (3,2) at 0: all tied", ldB_x, ldB_a, 3, 0, 7, 0},
        {"(1,0) (2,1) at 4: 0 and 1 tied, 2 not", x01, a01, 2, 4, 3, 0},
    };
    for (size_t c = 0; c < sizeof cs / sizeof cs[0]; c++) {
        double pp[LD_M];
        ld_pairs(&f, cs[c].x, cs[c].a, cs[c].len, cs[c].at, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
        ld_pairs_claim(cs[c].what, pp, cs[c].top, -1); /* the tie-break could not decide */
        for (int k = 0; k < 3; k++)
            ld_case(&f, cs[c].what, cs[c].x, cs[c].a, cs[c].len, cs[c].at, cs[c].top, k ? &w[k] : NULL, cs[c].want);
    }
    ld_free(&f);
}

/* (5) a tie the pairs kernel ties on too: -1.  Fixture: (1,0) at (0,0),
 * (2,1) at (1,0); at the centre (0,0) at (1/4,0) and (0,1) at (3/4,0):
 * distances 1/4 3/4 and 3/4 1/4, equal sums (D((0,0),(0,1)) = 1/2 > 0);
 * (0,2) at (0,0), the pairs kernel's favourite but not tied.  At leaf 3,
 * (3,0) at (1/2,1/4), (3,1) at (1/2,-1/4), 3/4 from both points; (3,2) at
 * (1,0). */
static void test_decision_pairs_tie(void **state)
{
    (void)state;
    ldfile f;
    double pt[LD_N * LD_M][2];
    ld_points(pt);
    pt[1 * LD_M + 0][0] = 0, pt[1 * LD_M + 0][1] = 0;
    pt[2 * LD_M + 1][0] = 1, pt[2 * LD_M + 1][1] = 0;
    pt[0 * LD_M + 0][0] = 0.25, pt[0 * LD_M + 0][1] = 0;
    pt[0 * LD_M + 1][0] = 0.75, pt[0 * LD_M + 1][1] = 0;
    pt[0 * LD_M + 2][0] = 0, pt[0 * LD_M + 2][1] = 0;
    pt[3 * LD_M + 0][0] = 0.5, pt[3 * LD_M + 0][1] = 0.25;
    pt[3 * LD_M + 1][0] = 0.5, pt[3 * LD_M + 1][1] = -0.25;
    pt[3 * LD_M + 2][0] = 1, pt[3 * LD_M + 2][1] = 0;
    ld_make(&f, pt);
    assert_true(mdpm_rt_pair_dist(&f.v, 0, 1) == 0.5);
    assert_true(mdpm_rt_pair_dist(&f.v, 3 * LD_M + 0, 3 * LD_M + 1) == 0.5);
    double pp[LD_M];
    ld_pairs(&f, ldA_x, ldA_a, 2, 0, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("at 0", pp, 3, -1);
    ld_pairs_claim("at 0, overall", pp, 7, 2);
    ld_case(&f, "at 0", ldA_x, ldA_a, 2, 0, 3, NULL, -1);
    ld_pairs(&f, ldA_x, ldA_a, 2, 3, LD_SP, MDPM_PRIOR_LABELS, LD_ALPHA, pp);
    ld_pairs_claim("at 3", pp, 3, -1);
    ld_pairs_claim("at 3, overall", pp, 7, 2);
    ld_case(&f, "at 3", ldA_x, ldA_a, 2, 3, 3, NULL, -1);
    ld_free(&f);

    /* fixture P's ties given by hand, with the uniform prior or alpha 0:
     * the kernel sums alone, equal */
    ld_fixture_p(&f);
    static const double t01[LD_M] = {0.5, 0.5, 0};
    mdpm_learner_why w[3];
    ld_variants(w);
    mdpm_learner_why u = w[0], z = w[0];
    u.l.prior = MDPM_PRIOR_UNIFORM;
    z.l.alpha = 0;
    const uint32_t *as[2] = {ldP_a0, ldP_a1};
    for (int k = 0; k < 2; k++) {
        ld_pairs(&f, ldP_x, as[k], 4, 0, LD_SP, MDPM_PRIOR_UNIFORM, LD_ALPHA, pp);
        ld_pairs_claim("P, uniform", pp, 3, -1);
        ld_pairs(&f, ldP_x, as[k], 4, 0, LD_SP, MDPM_PRIOR_LABELS, 0, pp);
        ld_pairs_claim("P, alpha 0", pp, 3, -1);
        assert_int_equal(ld_hand(&f, ldP_x, as[k], 4, 0, t01, &u), -1);
        assert_int_equal(ld_hand(&f, ldP_x, as[k], 4, 0, t01, &z), -1);
    }
    ld_free(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hops_chain),
        cmocka_unit_test(test_hops_unreachable),
        cmocka_unit_test(test_hops_grid_random),
        cmocka_unit_test(test_hop_widths),
        cmocka_unit_test(test_classify_with_hand),
        cmocka_unit_test(test_kernel),
        cmocka_unit_test(test_query_with),
        cmocka_unit_test(test_learner_of_rows),
        cmocka_unit_test(test_section_layout),
        cmocka_unit_test(test_reader_checks),
        cmocka_unit_test(test_check_order),
        cmocka_unit_test(test_every_byte_and_truncation),
        cmocka_unit_test(test_both_stores),
        cmocka_unit_test(test_choose_behaviour),
        cmocka_unit_test(test_choose_degenerate),
        cmocka_unit_test(test_pick_decided),
        cmocka_unit_test(test_pick_undecided),
        cmocka_unit_test(test_pick_tie),
        cmocka_unit_test(test_pick_one_state),
        cmocka_unit_test(test_choose_undecided),
        cmocka_unit_test(test_decision_unique),
        cmocka_unit_test(test_decision_tie_break),
        cmocka_unit_test(test_decision_no_break),
        cmocka_unit_test(test_decision_same_effect),
        cmocka_unit_test(test_decision_pairs_tie),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
