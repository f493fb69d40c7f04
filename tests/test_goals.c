/* SPDX-License-Identifier: MIT */
/*
 * test_goals.c -- the goal member of the default learner (format 1.3):
 * the goal table that mdpm_learner_choose() computes and
 * mdpm_learner_attach() writes after every section, the runtime's reader
 * and posterior (mdpm_rt.h, "the goal member": mdpm_rt_goals_open, _fit,
 * _classify, _prefer) and the host's use of it (mdpm.h: mdpm_learner_pick,
 * mdpm_learner_classify, mdpm_learner_decision, mdpm_learner_why_free).
 *
 * Every expected value is computed here, independently of the code under
 * test:
 *   - optimal actions worked out by hand (a corridor with walls that
 *     bounce, a corridor with a "stay" action, a lottery whose answer
 *     depends on where gamma is clamped) and by our own value iteration
 *     (Jacobi sweeps in long double, to the fixed point), with the table's
 *     bits decoded by our own reader of the documented layout;
 *   - posteriors and pi from the documented formulas in long double with
 *     logarithms (log-sum-exp), never the library's product-and-rescale;
 *   - both leave-one-out likelihoods of mdpm_rt_goals_prefer() by literally
 *     removing each occurrence from a count vector: the goal member from
 *     the other samples' posterior, the kernel from the formulas of
 *     mdpm_rt_classify_with() with libm's exp, our own hop distances
 *     (Floyd-Warshall) and the file's D;
 *   - reader outcomes from our own validator of the documented rules.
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
static uint32_t fbits(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}
static float bitsf(uint32_t u)
{
    float f;
    memcpy(&f, &u, 4);
    return f;
}

/* The CRC covers [0, 28) ++ [32, file_bytes). */
static void fix_crc(uint8_t *p, size_t len)
{
    uint32_t c = mdpm_crc32(0, p, 28);
    wr32(p + 28, mdpm_crc32(c, p + 32, len - 32));
}

/* Directory entry i (16 bytes: kind, reserved, offset, length). */
static uint8_t *dir(uint8_t *p, uint32_t i) { return p + 128 + 16 * i; }
static size_t pad8(size_t v) { return (v + 7) & ~(size_t)7; }

/* Bit (g*n + x)*m + a of a table, bit i%8 of byte i/8. */
static int tbit(const uint8_t *bits, uint32_t n, uint32_t m, uint32_t g, uint32_t x, uint32_t a)
{
    size_t i = ((size_t)g * n + x) * m + a;
    return bits[i >> 3] >> (i & 7) & 1;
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

/* 1 x n corridor, actions left (0) and right (1), walls bounce (stay);
 * with stay = 1 a third action 1 = stay and right becomes 2. */
static mdpm_model *corridor(mdpm_ctx *ctx, uint32_t n, int stay)
{
    uint32_t m = stay ? 3 : 2, *next = malloc((size_t)n * m * sizeof *next);
    assert_non_null(next);
    for (uint32_t x = 0; x < n; x++) {
        next[x * m + 0] = x ? x - 1 : 0;
        if (stay)
            next[x * m + 1] = x;
        next[x * m + m - 1] = x + 1 < n ? x + 1 : x;
    }
    mdpm_model *md = det_model(ctx, n, m, next);
    free(next);
    return md;
}

/* The file under test: model -> compile (gamma) -> encode -> choose ->
 * attach -> open -> goals_open, with the layout checked on the way. */
typedef struct gfile {
    mdpm_ctx *ctx;
    mdpm_model *md;
    mdpm_metric *mt;
    uint32_t n, m;
    uint8_t *buf;
    size_t len;
    size_t at; /* the goal table's offset, from the directory (our computation) */
    mdpm_rt_metric v;
    mdpm_rt_goals g;
    const uint8_t *bits; /* buf + at + 8 */
} gfile;

static void gf_make(gfile *f, mdpm_ctx *ctx, mdpm_model *md, double gamma)
{
    memset(f, 0, sizeof *f);
    f->ctx = ctx;
    f->md = md;
    f->n = md->n_states;
    f->m = md->n_actions;
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.threads = 1;
    o.gamma = gamma;
    assert_int_equal(mdpm_compile(ctx, md, &o, &f->mt), 0);
    assert_true(f->mt->gamma == gamma);
    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.precision = MDPM_PREC_F32;
    eo.store = MDPM_STORE_PAIRS;
    eo.model = md;
    uint8_t *raw;
    size_t rawlen;
    assert_int_equal(mdpm_metric_encode_opts(ctx, f->mt, &eo, &raw, &rawlen), 0);
    mdpm_learner l;
    assert_int_equal(mdpm_learner_choose(ctx, md, f->mt, NULL, &l), 0);
    assert_non_null(l.goals);
    uint32_t n = f->n, m = f->m;
    size_t nbits = (size_t)n * n * m;
    assert_int_equal(l.goal_bytes, (nbits + 7) / 8);
    assert_true(l.goal_eps == 0.1);
    assert_int_equal(mdpm_learner_attach(ctx, raw, rawlen, &l, &f->buf, &f->len), 0);
    mdpm_learner_free(ctx, &l);
    assert_null(l.goals);
    mdpm_buffer_free(ctx, raw, rawlen);
    /* the layout, from the documented fields */
    uint8_t *p = f->buf;
    assert_int_equal(rd16(p + 10), 3); /* format 1.3 */
    assert_int_equal(rd32(p + 24), f->len);
    assert_int_equal(rd32(p + 12), 304);
    assert_int_equal(rd32(dir(p, 10)), 11);
    size_t lo = rd32(dir(p, 10) + 8), ll = rd32(dir(p, 10) + 12), end = 0;
    for (uint32_t i = 0; i < 11; i++) {
        size_t e = (size_t)rd32(dir(p, i) + 8) + rd32(dir(p, i) + 12);
        end = e > end ? e : end;
    }
    assert_int_equal(end, lo + ll); /* the learner section is the last */
    assert_int_equal(rd32(p + lo + 28), 1);
    f->at = pad8(lo + ll);
    assert_int_equal(f->len, f->at + pad8(8 + (nbits + 7) / 8));
    assert_int_equal(rd32(p + f->at), fbits(0.1f));
    assert_int_equal(rd32(p + f->at + 4), 0);
    for (size_t i = f->at + 8 + (nbits + 7) / 8; i < f->len; i++)
        assert_int_equal(p[i], 0);
    if (nbits & 7)
        assert_int_equal(p[f->at + 8 + nbits / 8] >> (nbits & 7), 0);
    f->bits = p + f->at + 8;
    assert_int_equal(mdpm_rt_open(&f->v, f->buf, f->len), 0);
    assert_non_null(f->v.learner);
    assert_int_equal(mdpm_rt_goals_open(&f->v, &f->g), 0);
    assert_ptr_equal(f->g.bits, f->bits);
    assert_true(f->g.eps == (mdpm_real)0.1f);
    assert_int_equal(f->g.n_states, n);
    assert_int_equal(f->g.n_actions, m);
    assert_int_equal(mdpm_rt_goals_workspace(&f->v), n * sizeof(mdpm_real));
}

static void gf_free(gfile *f)
{
    mdpm_buffer_free(f->ctx, f->buf, f->len);
    mdpm_metric_free(f->ctx, f->mt);
}

/* gamma as documented: the metric's, clamped to [0.5, 0.95] */
static long double clamp_gamma(double g) { return g < 0.5 ? 0.5L : g > 0.95 ? 0.95L : (long double)g; }

/* Our value iteration for "reward 1 in g" (R(x,a) = [x == g]): Jacobi
 * sweeps in long double until nothing changes; Q out (n*m). */
static void ref_q(const mdpm_model *md, long double gamma, uint32_t g, long double *Q)
{
    uint32_t n = md->n_states, m = md->n_actions;
    long double *V = calloc(n, sizeof *V), *W = calloc(n, sizeof *W);
    assert_true(V && W);
    for (int it = 0; it < 20000; it++) {
        long double ch = 0;
        for (uint32_t x = 0; x < n; x++) {
            long double best = -1;
            for (uint32_t a = 0; a < m; a++) {
                const double *row = md->P + ((size_t)x * m + a) * n;
                long double q = 0;
                for (uint32_t y = 0; y < n; y++)
                    q += (long double)row[y] * V[y];
                q = (x == g) + gamma * q;
                Q[x * m + a] = q;
                best = q > best ? q : best;
            }
            W[x] = best;
            long double d = fabsl(best - V[x]);
            ch = d > ch ? d : ch;
        }
        memcpy(V, W, n * sizeof *V);
        if (ch == 0 || (it > 50 && ch < 1e-17L))
            break;
    }
    free(V);
    free(W);
}

/* The documented p(a | x, g) for a table `bits` with error rate eps. */
static long double ref_p(const uint8_t *bits, uint32_t n, uint32_t m, long double eps, uint32_t g, uint32_t x,
                         uint32_t a)
{
    uint32_t k = 0;
    for (uint32_t b = 0; b < m; b++)
        k += (uint32_t)tbit(bits, n, m, g, x, b);
    assert_true(k > 0);
    return (tbit(bits, n, m, g, x, a) ? (1 - eps) / k : 0) + eps / m;
}

/* The documented posterior from a count vector cnt[n*m], in logs:
 * w_g = exp(log L_g - max log L), L_g = prod p(b|x,g)^cnt. */
static void ref_post(const uint8_t *bits, uint32_t n, uint32_t m, long double eps, const uint32_t *cnt,
                     long double *w)
{
    long double *lg = malloc(n * sizeof *lg), mx = -INFINITY;
    assert_non_null(lg);
    for (uint32_t g = 0; g < n; g++) {
        lg[g] = 0;
        for (uint32_t p = 0; p < n * m; p++)
            if (cnt[p])
                lg[g] += cnt[p] * logl(ref_p(bits, n, m, eps, g, p / m, p % m));
        mx = lg[g] > mx ? lg[g] : mx;
    }
    for (uint32_t g = 0; g < n; g++)
        w[g] = expl(lg[g] - mx);
    free(lg);
}

/* pi at x from posterior weights. */
static void ref_pi(const uint8_t *bits, uint32_t n, uint32_t m, long double eps, const long double *w,
                   uint32_t x, long double *pi)
{
    long double z = 0;
    for (uint32_t a = 0; a < m; a++)
        pi[a] = 0;
    for (uint32_t g = 0; g < n; g++) {
        z += w[g];
        for (uint32_t a = 0; a < m; a++)
            pi[a] += w[g] * ref_p(bits, n, m, eps, g, x, a);
    }
    for (uint32_t a = 0; a < m; a++)
        pi[a] /= z;
}

/* A demo from a count vector, pairs in increasing order. */
static void demo_from(mdpm_rt_demo *d, mdpm_rt_sample *st, uint32_t cap, const mdpm_rt_metric *v,
                      const uint32_t *cnt)
{
    mdpm_rt_demo_init(d, st, cap);
    uint32_t m = v->n_actions;
    for (uint32_t p = 0; p < v->n_states * m; p++)
        for (uint32_t k = 0; k < cnt[p]; k++)
            assert_int_equal(mdpm_rt_demo_add(d, v, p / m, p % m), 0);
}

/* ------------------------------------------- 1. hand-worked tables */

/* 1 x 5 corridor, left/right, walls bounce.  R(x) = [x == g], so with V
 * the optimal value: from x < g every step right is a step closer and
 * left is one further (or a bounce at the wall that wastes a step): right
 * only; x > g: left only, symmetrically.  At x == g an end: the move
 * into the wall stays at g (Q = 1 + gamma V(g) = 1/(1-gamma)), the other
 * leaves and at best comes back after 2 steps (1 + gamma^2 V(g)): only
 * the wall move.  At x == g in the middle no action stays; each move goes
 * to a neighbour from which the best is to come straight back, V(g -+ 1)
 * = gamma V(g) on both sides: both moves have Q = 1 + gamma^2 V(g) and
 * both are optimal, for every gamma in (0,1). */
static int corridor_opt(uint32_t n, uint32_t g, uint32_t x, uint32_t a)
{
    if (x < g)
        return a == 1;
    if (x > g)
        return a == 0;
    return g == 0 ? a == 0 : g == n - 1 ? a == 1 : 1;
}

/* With a "stay" action (0 left, 1 stay, 2 right): at g staying collects 1
 * every step (1/(1-gamma)); a move that leaves loses at least one step's
 * reward, so it is optimal only where it does not leave: into the wall at
 * either end (a bounce is a stay).  Elsewhere the shortest way, which is
 * unique (the step away or the bounce at the far wall is one step more). */
static int corridor3_opt(uint32_t n, uint32_t g, uint32_t x, uint32_t a)
{
    if (x != g)
        return x < g ? a == 2 : a == 0;
    return a == 1 || (a == 0 && g == 0) || (a == 2 && g == n - 1);
}

static void test_hand_tables(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    static const double gammas[] = {0.9, 0.3, 0.99};
    for (int gi = 0; gi < 3; gi++) {
        mdpm_model *md = corridor(ctx, 5, 0);
        gfile f;
        gf_make(&f, ctx, md, gammas[gi]);
        for (uint32_t g = 0; g < 5; g++)
            for (uint32_t x = 0; x < 5; x++)
                for (uint32_t a = 0; a < 2; a++)
                    if (tbit(f.bits, 5, 2, g, x, a) != corridor_opt(5, g, x, a))
                        fail_msg("corridor gamma %g: bit (g %u, x %u, a %u) = %d, want %d", gammas[gi], g, x, a,
                                 tbit(f.bits, 5, 2, g, x, a), corridor_opt(5, g, x, a));
        gf_free(&f);
        mdpm_model_free(ctx, md);
    }
    {
        mdpm_model *md = corridor(ctx, 4, 1);
        gfile f;
        gf_make(&f, ctx, md, 0.9);
        for (uint32_t g = 0; g < 4; g++)
            for (uint32_t x = 0; x < 4; x++)
                for (uint32_t a = 0; a < 3; a++)
                    if (tbit(f.bits, 4, 3, g, x, a) != corridor3_opt(4, g, x, a))
                        fail_msg("corridor+stay: bit (g %u, x %u, a %u) = %d, want %d", g, x, a,
                                 tbit(f.bits, 4, 3, g, x, a), corridor3_opt(4, g, x, a));
        gf_free(&f);
        mdpm_model_free(ctx, md);
    }
    mdpm_ctx_free(ctx);
}

/*
 * The lottery: where gamma is clamped decides the answer.  States 0 = s,
 * 1 = G (absorbing), 2 = trap (absorbing), 3 = u1, 4 = u2.  At s action 0
 * reaches G with probability p (else the trap), action 1 walks the sure
 * way to G in k steps (s -> u1 -> G, or s -> u1 -> u2 -> G).  For the goal
 * G, V(G) = 1/(1 - gamma), V(trap) = 0, so
 *     Q(s, 0) = gamma p V(G),  Q(s, 1) = gamma^k V(G):
 * the lottery is optimal iff p >= gamma^(k-1), the sure way iff p <=
 * gamma^(k-1).  With k = 2, p = 1/2: a tie exactly at gamma = 0.5, so a
 * metric with gamma 0.3 (clamped to 0.5) has both optimal, one with 0.9
 * the sure way only (unclamped 0.3 would give the lottery only).  With
 * k = 3, p = 0.9025 = 0.95^2: a tie at 0.95, so gamma 0.99 (clamped to
 * 0.95) has both, gamma 0.9 the lottery only (0.99 itself: the sure way).
 * For the goal "trap", only the lottery ever gets there: action 0 alone.
 */
static mdpm_model *lottery(mdpm_ctx *ctx, double p, int k)
{
    const uint32_t n = 5, m = 2;
    double P[5 * 2 * 5] = {0};
#define T(x, a, y) P[((x) * m + (a)) * n + (y)]
    T(0, 0, 1) = p;
    T(0, 0, 2) = 1 - p;
    T(0, 1, 3) = 1;
    for (uint32_t a = 0; a < m; a++) {
        T(1, a, 1) = 1;
        T(2, a, 2) = 1;
        if (k == 2)
            T(3, a, 1) = 1;
        else
            T(3, a, 4) = 1;
        T(4, a, 1) = 1;
    }
#undef T
    mdpm_model *md = NULL;
    assert_int_equal(mdpm_model_new(ctx, n, m, P, NULL, NULL, NULL, &md), 0);
    return md;
}

static void test_gamma_clamp(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    struct {
        double p;
        int k;
        double gamma;
        int want0, want1; /* at s for the goal G */
    } cs[] = {
        {0.5, 2, 0.3, 1, 1},
        {0.5, 2, 0.9, 0, 1},
        {0.9025, 3, 0.99, 1, 1},
        {0.9025, 3, 0.9, 1, 0},
        /* the relative tie tolerance 1e-7: k = 2, gamma 0.9, p = 0.9 (1 +
         * delta): Q(s,0) / Q(s,1) = 1 + delta, best about 8.1 > 1 */
        {0.9 * (1 + 1e-6), 2, 0.9, 1, 0},
        {0.9 * (1 - 1e-6), 2, 0.9, 0, 1},
        {0.9 * (1 + 1e-8), 2, 0.9, 1, 1},
        {0.9 * (1 - 1e-8), 2, 0.9, 1, 1},
        /* relative, not absolute: a gap of 2.4e-7 is within 1e-7 * 8.1 */
        {0.9 * (1 + 3e-8), 2, 0.9, 1, 1},
        {0.9 * (1 - 3e-8), 2, 0.9, 1, 1},
    };
    for (unsigned c = 0; c < sizeof cs / sizeof cs[0]; c++) {
        mdpm_model *md = lottery(ctx, cs[c].p, cs[c].k);
        gfile f;
        gf_make(&f, ctx, md, cs[c].gamma);
        int b0 = tbit(f.bits, 5, 2, 1, 0, 0), b1 = tbit(f.bits, 5, 2, 1, 0, 1);
        if (b0 != cs[c].want0 || b1 != cs[c].want1)
            fail_msg("lottery p %g k %d gamma %g: goal G at s has bits %d%d, want %d%d", cs[c].p, cs[c].k,
                     cs[c].gamma, b0, b1, cs[c].want0, cs[c].want1);
        /* the trap: the lottery only */
        assert_int_equal(tbit(f.bits, 5, 2, 2, 0, 0), 1);
        assert_int_equal(tbit(f.bits, 5, 2, 2, 0, 1), 0);
        /* where both actions do the same, both are optimal for every goal */
        for (uint32_t g = 0; g < 5; g++)
            for (uint32_t x = 1; x < 5; x++)
                assert_true(tbit(f.bits, 5, 2, g, x, 0) && tbit(f.bits, 5, 2, g, x, 1));
        /* at s for the goal s: the reward now, never again: a tie; for u1:
         * only action 1 gets there; for u2: with k = 3 only action 1, with
         * k = 2 nothing reaches it: a tie (Q = 0 for both) */
        assert_true(tbit(f.bits, 5, 2, 0, 0, 0) && tbit(f.bits, 5, 2, 0, 0, 1));
        assert_true(!tbit(f.bits, 5, 2, 3, 0, 0) && tbit(f.bits, 5, 2, 3, 0, 1));
        assert_int_equal(tbit(f.bits, 5, 2, 4, 0, 0), cs[c].k == 2);
        assert_int_equal(tbit(f.bits, 5, 2, 4, 0, 1), 1);
        gf_free(&f);
        mdpm_model_free(ctx, md);
    }
    mdpm_ctx_free(ctx);
}

/* ------------------------------------------------------ 2. posterior */

/*
 * Corridor 1x5, demonstration (1, right), (3, right).  With eps the file's
 * f32 0.1 and m = 2: pu = 1 - eps/2 for the unique optimal action, pn =
 * eps/2 for the other, 1/2 each where both are optimal.  By hand:
 *   g = 0: right is wrong at 1 and 3           L = pn pn
 *   g = 1: at 1 both optimal, at 3 left only   L = 1/2 pn
 *   g = 2: right at 1, left at 3               L = pu pn
 *   g = 3: right at 1, both at 3               L = pu / 2
 *   g = 4: right at both                       L = pu pu   (the largest)
 */
static void test_posterior_corridor(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *md = corridor(ctx, 5, 0);
    gfile f;
    gf_make(&f, ctx, md, 0.9);
    const uint32_t n = 5, m = 2;
    long double eps = (long double)0.1f, pu = 1 - eps / 2, pn = eps / 2;
    long double L[5] = {pn * pn, 0.5L * pn, pu * pn, pu * 0.5L, pu * pu};
    long double want[5];
    for (uint32_t g = 0; g < n; g++)
        want[g] = L[g] / L[4];

    /* the same from the general formulas on the hand-worked sets */
    uint8_t hand[8] = {0};
    for (uint32_t g = 0; g < n; g++)
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t a = 0; a < m; a++)
                if (corridor_opt(n, g, x, a)) {
                    size_t i = ((size_t)g * n + x) * m + a;
                    hand[i >> 3] |= (uint8_t)(1u << (i & 7));
                }
    uint32_t cnt[10] = {0};
    cnt[1 * m + 1] = 1;
    cnt[3 * m + 1] = 1;
    long double w2[5];
    ref_post(hand, n, m, eps, cnt, w2);
    for (uint32_t g = 0; g < n; g++)
        CHECK_CLOSE(w2[g], want[g], 1e-15, 0);

    mdpm_rt_sample st[8];
    mdpm_rt_demo d;
    demo_from(&d, st, 8, &f.v, cnt);
    mdpm_real w[5];
    assert_int_equal(mdpm_rt_goals_fit(&f.g, &d, w), 0);
    for (uint32_t g = 0; g < n; g++)
        CHECK_CLOSE(w[g], want[g], 1e-9, 0);
    assert_true(w[4] == 1.0);
    /* pi everywhere, and its argmax */
    for (uint32_t x = 0; x < n; x++) {
        long double pw[2];
        ref_pi(hand, n, m, eps, want, x, pw);
        /* by hand at x = 0: left optimal only for g = 0 */
        if (x == 0) {
            long double z = 0, pl = 0;
            for (uint32_t g = 0; g < n; g++)
                z += want[g], pl += want[g] * (g == 0 ? pu : pn);
            CHECK_CLOSE(pw[0], pl / z, 1e-15, 0);
        }
        mdpm_real pi[2];
        int r = mdpm_rt_goals_classify(&f.g, w, x, pi);
        for (uint32_t a = 0; a < m; a++)
            CHECK_CLOSE(pi[a], pw[a], 1e-9, 0);
        assert_int_equal(r, pw[1] > pw[0] ? 1 : 0);
    }
    /* with this demonstration right wins everywhere, even at 0 */
    mdpm_real pi[2];
    for (uint32_t x = 0; x < n; x++)
        assert_int_equal(mdpm_rt_goals_classify(&f.g, w, x, pi), 1);
    assert_int_equal(mdpm_rt_goals_classify(&f.g, w, n, pi), MDPM_ERR_RANGE);

    /* an exact tie (one goal in the middle, at its own state): both moves
     * p = 1/2 exactly; the lowest index */
    mdpm_real e2[5] = {0, 0, 1, 0, 0};
    assert_int_equal(mdpm_rt_goals_classify(&f.g, e2, 2, pi), 0);
    assert_true(pi[0] == pi[1]);
    CHECK_CLOSE(pi[0], 0.5, 1e-15, 0);

    /* an empty demonstration: every goal equally likely */
    mdpm_rt_demo e;
    mdpm_rt_demo_init(&e, st, 8);
    assert_int_equal(mdpm_rt_goals_fit(&f.g, &e, w), 0);
    for (uint32_t g = 0; g < n; g++)
        assert_true(w[g] == 1.0);
    /* a sample past the table */
    mdpm_rt_sample bad[1] = {{n * m, 1}};
    mdpm_rt_demo bd = {bad, 1, 1, 1};
    assert_int_equal(mdpm_rt_goals_fit(&f.g, &bd, w), MDPM_ERR_RANGE);

    gf_free(&f);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

/* --------------------------------------- 3. table vs value iteration */

static void test_table_vs_vi(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    struct {
        uint32_t n, m;
        uint64_t seed;
        double lo, hi, gamma;
    } cs[] = {
        {6, 2, 1, 0.1, 0.4, 0.9},  {8, 3, 2, 0.1, 0.3, 0.9},   {10, 3, 3, 0.05, 0.25, 0.9},
        {12, 2, 4, 0.1, 0.3, 0.9}, {9, 4, 5, 0.1, 0.5, 0.3},   {7, 3, 6, 0.2, 0.4, 0.99},
        {11, 3, 7, 0.05, 0.2, 0.7}, {12, 4, 8, 0.1, 0.2, 0.9},
    };
    size_t compared = 0, skipped = 0, set = 0, multi = 0;
    for (unsigned c = 0; c < sizeof cs / sizeof cs[0]; c++) {
        mdpm_model *md = NULL;
        assert_int_equal(mdpm_gen_random(ctx, cs[c].n, cs[c].m, cs[c].lo, cs[c].hi, cs[c].seed, &md), 0);
        gfile f;
        gf_make(&f, ctx, md, cs[c].gamma);
        uint32_t n = f.n, m = f.m;
        long double gam = clamp_gamma(f.mt->gamma), *Q = malloc((size_t)n * m * sizeof *Q);
        assert_non_null(Q);
        for (uint32_t g = 0; g < n; g++) {
            ref_q(md, gam, g, Q);
            for (uint32_t x = 0; x < n; x++) {
                long double best = -1;
                for (uint32_t a = 0; a < m; a++)
                    best = Q[x * m + a] > best ? Q[x * m + a] : best;
                long double tol = 1e-7L * (fabsl(best) > 1 ? fabsl(best) : 1);
                uint32_t k = 0;
                for (uint32_t a = 0; a < m; a++) {
                    long double gap = best - Q[x * m + a];
                    int got = tbit(f.bits, n, m, g, x, a);
                    if (gap > 0.5L * tol && gap < 2 * tol) {
                        skipped++;
                        continue;
                    }
                    int want = gap <= 0.5L * tol;
                    k += (uint32_t)want;
                    compared++;
                    set += (size_t)want;
                    if (got != want)
                        fail_msg("seed %llu n %u m %u: goal %u x %u a %u: bit %d, want %d (Q gap %Lg, tol %Lg)",
                                 (unsigned long long)cs[c].seed, n, m, g, x, a, got, want, gap, tol);
                }
                multi += k > 1;
            }
        }
        free(Q);
        gf_free(&f);
        mdpm_model_free(ctx, md);
    }
    print_message("table vs VI: %zu bits compared (%zu set, %zu rows with several optimal), %zu near-ties skipped\n",
                  compared, set, multi, skipped);
    assert_true(compared > 0 && skipped * 100 <= compared);
    assert_true(set > 0 && set < compared);
    mdpm_ctx_free(ctx);
}

/* ------------------------------------------------- 4. reader checks */

/* Our validator of the documented rules: the outcome of goals_open on a
 * file whose size is right. */
static int predict_open(const uint8_t *p, size_t len, size_t at, uint32_t n, uint32_t m)
{
    size_t nbits = (size_t)n * n * m, tab = 8 + (nbits + 7) / 8;
    for (size_t i = at + tab; i < len; i++)
        if (p[i])
            return MDPM_ERR_VALUE;
    float e = bitsf(rd32(p + at));
    if (!(e >= 0x1p-24f && e < 1)) /* check 18: eps in [2^-24, 1) */
        return MDPM_ERR_VALUE;
    if (rd32(p + at + 4))
        return MDPM_ERR_VALUE;
    const uint8_t *b = p + at + 8;
    for (uint32_t g = 0; g < n; g++)
        for (uint32_t x = 0; x < n; x++) {
            int any = 0;
            for (uint32_t a = 0; a < m; a++)
                any |= tbit(b, n, m, g, x, a);
            if (!any)
                return MDPM_ERR_VALUE;
        }
    for (size_t i = nbits; i < (tab - 8) * 8; i++)
        if (b[i >> 3] >> (i & 7) & 1)
            return MDPM_ERR_VALUE;
    return MDPM_OK;
}

/* A valid table as decoded: p(a|x,g) through classify with w = e_g. */
static void check_decoded(const mdpm_rt_goals *g, const uint8_t *bits, uint32_t n, uint32_t m, float eps)
{
    mdpm_real *w = calloc(n, sizeof *w), pi[8];
    assert_non_null(w);
    assert_true(m <= 8);
    assert_true(g->eps == (mdpm_real)eps);
    for (uint32_t s = 0; s < n; s++) {
        w[s] = 1;
        for (uint32_t x = 0; x < n; x++) {
            assert_true(mdpm_rt_goals_classify(g, w, x, pi) >= 0);
            for (uint32_t a = 0; a < m; a++)
                CHECK_CLOSE(pi[a], ref_p(bits, n, m, eps, s, x, a), 1e-13, 0);
        }
        w[s] = 0;
    }
    free(w);
}

static void reader_on(gfile *f)
{
    uint32_t n = f->n, m = f->m;
    size_t len = f->len, at = f->at;
    uint8_t *c = malloc(len + 8);
    assert_non_null(c);
    mdpm_rt_metric v;
    mdpm_rt_goals g;
    unsigned ok = 0, bad = 0;
    /* every byte of the table region, every single-bit flip, 0x00, 0xFF */
    for (size_t j = at; j < len; j++)
        for (int k = 0; k < 10; k++) {
            memcpy(c, f->buf, len);
            c[j] = k < 8 ? (uint8_t)(c[j] ^ (1u << k)) : k == 8 ? 0 : 0xFF;
            if (c[j] == f->buf[j])
                continue;
            fix_crc(c, len);
            if (mdpm_rt_open(&v, c, len) != 0)
                fail_msg("byte %zu of %zu := 0x%02x: mdpm_rt_open refused", j - at, len - at, c[j]);
            int want = predict_open(c, len, at, n, m), got = mdpm_rt_goals_open(&v, &g);
            if (got != want)
                fail_msg("byte %zu of the table := 0x%02x: goals_open %d, want %d", j - at, c[j], got, want);
            if (got == MDPM_OK) {
                ok++;
                check_decoded(&g, c + at + 8, n, m, bitsf(rd32(c + at)));
            } else
                bad++;
        }
    assert_true(ok > 0 && bad > 0);

    /* a row made empty, for several (g, x) */
    for (uint32_t r = 0; r < n * n; r += 1 + n / 2) {
        memcpy(c, f->buf, len);
        for (uint32_t a = 0; a < m; a++) {
            size_t i = (size_t)r * m + a;
            c[at + 8 + (i >> 3)] &= (uint8_t)~(1u << (i & 7));
        }
        fix_crc(c, len);
        assert_int_equal(mdpm_rt_open(&v, c, len), 0);
        assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_VALUE);
    }
    /* every bit of a row set: valid, and decoded so */
    {
        memcpy(c, f->buf, len);
        uint32_t r = n + 1; /* g = 1, x = 1 */
        for (uint32_t a = 0; a < m; a++) {
            size_t i = (size_t)r * m + a;
            c[at + 8 + (i >> 3)] |= (uint8_t)(1u << (i & 7));
        }
        fix_crc(c, len);
        assert_int_equal(mdpm_rt_open(&v, c, len), 0);
        assert_int_equal(mdpm_rt_goals_open(&v, &g), 0);
        mdpm_real *w = calloc(n, sizeof *w), pi[8];
        assert_non_null(w);
        w[1] = 1;
        assert_int_equal(mdpm_rt_goals_classify(&g, w, 1, pi), 0); /* a tie of all: the lowest */
        for (uint32_t a = 0; a < m; a++)
            CHECK_CLOSE(pi[a], 1.0 / m, 1e-15, 0);
        free(w);
    }
    /* eps */
    struct {
        uint32_t bits;
        int want;
    } es[] = {
        {0, MDPM_ERR_VALUE},
        {fbits(1.0f), MDPM_ERR_VALUE},
        {0x7FC00000u, MDPM_ERR_VALUE},
        {0xFFC00000u, MDPM_ERR_VALUE},
        {fbits(-0.1f), MDPM_ERR_VALUE},
        {0x80000000u, MDPM_ERR_VALUE},
        {0x7F800000u, MDPM_ERR_VALUE},
        {fbits(1.5f), MDPM_ERR_VALUE},
        {0x3F7FFFFFu, MDPM_OK},     /* the largest float below 1 */
        {0x33800000u, MDPM_OK},     /* 2^-24, the smallest allowed */
        {0x337FFFFFu, MDPM_ERR_VALUE}, /* just below 2^-24 */
        {1u, MDPM_ERR_VALUE},       /* the smallest positive (subnormal): eps/m underflows in float */
        {fbits(0.5f), MDPM_OK},
    };
    for (unsigned e = 0; e < sizeof es / sizeof es[0]; e++) {
        memcpy(c, f->buf, len);
        wr32(c + at, es[e].bits);
        fix_crc(c, len);
        assert_int_equal(mdpm_rt_open(&v, c, len), 0);
        int got = mdpm_rt_goals_open(&v, &g);
        if (got != es[e].want)
            fail_msg("eps bits 0x%08x: goals_open %d, want %d", es[e].bits, got, es[e].want);
        if (got == 0)
            check_decoded(&g, c + at + 8, n, m, bitsf(es[e].bits));
    }
    /* reserved */
    for (int k = 0; k < 4; k++) {
        memcpy(c, f->buf, len);
        c[at + 4 + k] = 0x01;
        fix_crc(c, len);
        assert_int_equal(mdpm_rt_open(&v, c, len), 0);
        assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_VALUE);
    }
    /* truncated by 8, grown by 8 (file_bytes and CRC follow) */
    memcpy(c, f->buf, len);
    wr32(c + 24, (uint32_t)(len - 8));
    fix_crc(c, len - 8);
    assert_int_equal(mdpm_rt_open(&v, c, len - 8), 0);
    assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_SIZE);
    memcpy(c, f->buf, len);
    memset(c + len, 0, 8);
    wr32(c + 24, (uint32_t)(len + 8));
    fix_crc(c, len + 8);
    assert_int_equal(mdpm_rt_open(&v, c, len + 8), 0);
    assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_SIZE);
    /* the learner's goals word */
    size_t lo = rd32(dir(f->buf, 10) + 8);
    memcpy(c, f->buf, len);
    wr32(c + lo + 28, 2);
    fix_crc(c, len);
    assert_int_equal(mdpm_rt_open(&v, c, len), MDPM_ERR_HEADER);
    wr32(c + lo + 28, 0xFFFFFFFFu);
    fix_crc(c, len);
    assert_int_equal(mdpm_rt_open(&v, c, len), MDPM_ERR_HEADER);
    wr32(c + lo + 28, 0);
    fix_crc(c, len);
    assert_int_equal(mdpm_rt_open(&v, c, len), 0);
    assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_NO_LEARNER);
    {
        /* the kernel learner still works, and as on the original file */
        mdpm_rt_sample st[4];
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, st, 4);
        assert_int_equal(mdpm_rt_demo_add(&d, &v, 1, m - 1), 0);
        assert_int_equal(mdpm_rt_demo_add(&d, &v, 2, 0), 0);
        mdpm_rt_learner l;
        assert_int_equal(mdpm_rt_learner_of(&v, &d, &l), 0);
        mdpm_real nh[8], pi[8], nh0[8], pi0[8];
        for (uint32_t x = 0; x < n; x++) {
            int r = mdpm_rt_classify_with(&v, &d, &l, x, nh, pi);
            assert_true(r >= 0);
            assert_int_equal(mdpm_rt_classify_with(&f->v, &d, &l, x, nh0, pi0), r);
            for (uint32_t a = 0; a < m; a++)
                assert_true(pi[a] == pi0[a]);
        }
    }
    free(c);
}

static void test_reader(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    /* corridor: 50 bits, 6 past the table, one padding byte */
    mdpm_model *md = corridor(ctx, 5, 0);
    gfile f;
    gf_make(&f, ctx, md, 0.9);
    assert_int_equal(f.len - f.at, 16);
    reader_on(&f);
    gf_free(&f);
    mdpm_model_free(ctx, md);
    /* random 6 x 3: 108 bits, 4 past the table, two padding bytes */
    md = NULL;
    assert_int_equal(mdpm_gen_random(ctx, 6, 3, 0.2, 0.5, 11, &md), 0);
    gf_make(&f, ctx, md, 0.9);
    assert_int_equal(f.len - f.at, 24);
    reader_on(&f);
    gf_free(&f);
    /* 8 x 1: 64 bits, no bits past the table, no padding */
    mdpm_model_free(ctx, md);
    {
        uint32_t next[8];
        for (uint32_t x = 0; x < 8; x++)
            next[x] = x + 1 < 8 ? x + 1 : 0;
        md = det_model(ctx, 8, 1, next);
    }
    gf_make(&f, ctx, md, 0.9);
    assert_int_equal(f.len - f.at, 16);
    for (size_t i = 0; i < 8; i++)
        assert_int_equal(f.bits[i], 0xFF); /* one action: always optimal */
    reader_on(&f);

    /* a 1.2 file (a learner without a table): NO_LEARNER; its goals word
     * set to 1 without a table: SIZE */
    {
        mdpm_encode_opts eo;
        mdpm_encode_opts_default(&eo);
        eo.model = md;
        uint8_t *raw, *ab;
        size_t rawlen, alen;
        assert_int_equal(mdpm_metric_encode_opts(ctx, f.mt, &eo, &raw, &rawlen), 0);
        mdpm_rt_metric v;
        mdpm_rt_goals g;
        assert_int_equal(mdpm_rt_open(&v, raw, rawlen), 0);
        assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_NO_LEARNER); /* no learner at all */
        mdpm_learner l;
        assert_int_equal(mdpm_learner_choose(ctx, md, f.mt, NULL, &l), 0);
        uint8_t *gt = l.goals;
        size_t gb = l.goal_bytes;
        l.goals = NULL;
        assert_int_equal(mdpm_learner_attach(ctx, raw, rawlen, &l, &ab, &alen), 0);
        l.goals = gt;
        l.goal_bytes = gb;
        mdpm_learner_free(ctx, &l);
        assert_int_equal(rd16(ab + 10), 2);
        assert_int_equal(mdpm_rt_open(&v, ab, alen), 0);
        assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_NO_LEARNER);
        size_t lo = rd32(dir(ab, 10) + 8);
        wr32(ab + lo + 28, 1);
        fix_crc(ab, alen);
        assert_int_equal(mdpm_rt_open(&v, ab, alen), 0);
        assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_SIZE);
        mdpm_buffer_free(ctx, ab, alen);
        mdpm_buffer_free(ctx, raw, rawlen);
    }
    gf_free(&f);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

/* ----------------------------------------------------------- 5. prefer */

/* Hop distances, Floyd-Warshall over the undirected support graph;
 * unreachable pairs at (largest finite) + 1 (at least 1). */
static uint32_t *own_hops(const mdpm_model *md)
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
    for (size_t k = 0; k < (size_t)n * n; k++)
        if (d[k] >= INF)
            unreach = 1;
        else if (d[k] > far)
            far = d[k];
    uint32_t H = far + unreach < 1 ? 1 : far + unreach;
    for (size_t k = 0; k < (size_t)n * n; k++)
        if (d[k] >= INF)
            d[k] = H;
    return d;
}

/* The kernel's leave-one-out log-likelihood, by the formulas of
 * mdpm_rt_classify_with (mdpm_rt.h, "the default learner"). */
static long double ref_kernel_loo(const gfile *f, const uint32_t *hops, const mdpm_rt_learner *l, uint32_t *cnt)
{
    uint32_t n = f->n, m = f->m, N = n * m;
    long double ll = 0;
    for (uint32_t p = 0; p < N; p++) {
        uint32_t c = cnt[p];
        for (uint32_t k = 0; k < c; k++) {
            cnt[p]--;
            uint32_t x = p / m, tot = 0;
            for (uint32_t q = 0; q < N; q++)
                tot += cnt[q];
            long double nh[8], z = 0;
            for (uint32_t a = 0; a < m; a++) {
                long double acc = 0;
                uint32_t ca = 0;
                for (uint32_t q = 0; q < N; q++) {
                    if (!cnt[q])
                        continue;
                    long double kv;
                    if (l->member == MDPM_MEMBER_PAIRS)
                        kv = expl(-(long double)mdpm_rt_pair_dist(&f->v, x * m + a, q) / l->sigma);
                    else
                        kv = q % m == a ? expl(-(long double)hops[x * n + q / m] / l->sigma) : 0;
                    acc += kv * cnt[q];
                    ca += q % m == a ? cnt[q] : 0;
                }
                long double al = l->prior == MDPM_PRIOR_LABELS
                                     ? (long double)l->alpha * m * (ca + 1.0L / m) / (tot + 1.0L)
                                     : (long double)l->alpha;
                nh[a] = acc + al;
                z += nh[a];
            }
            ll += logl(nh[p % m] / z);
            cnt[p]++;
        }
    }
    return ll;
}

/* The goal member's: each occurrence's label from the other samples'
 * posterior. */
static long double ref_goal_loo(const gfile *f, long double eps, uint32_t *cnt)
{
    uint32_t n = f->n, m = f->m, N = n * m;
    long double ll = 0, *w = malloc(n * sizeof *w), pi[8];
    assert_non_null(w);
    for (uint32_t p = 0; p < N; p++) {
        uint32_t c = cnt[p];
        if (!c)
            continue;
        cnt[p]--;
        ref_post(f->bits, n, m, eps, cnt, w);
        ref_pi(f->bits, n, m, eps, w, p / m, pi);
        ll += c * logl(pi[p % m]);
        cnt[p]++;
    }
    free(w);
    return ll;
}

static void test_prefer(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    unsigned decided[2] = {0, 0}, undecidable = 0, pick_checked[2] = {0, 0}, kernel_zero = 0;
    rng_state = 12345;
    for (int mi = 0; mi < 4; mi++) {
        mdpm_model *md = NULL;
        if (mi == 3)
            md = corridor(ctx, 7, 0);
        else
            assert_int_equal(mdpm_gen_random(ctx, 8 + (uint32_t)mi, 3, 0.1, 0.3, 100 + (uint64_t)mi, &md), 0);
        gfile f;
        gf_make(&f, ctx, md, 0.9);
        uint32_t n = f.n, m = f.m, N = n * m;
        uint32_t *hops = own_hops(md);
        long double eps = (long double)bitsf(rd32(f.buf + f.at));
        uint32_t *cnt = calloc(N, sizeof *cnt), *after = calloc(N, sizeof *after);
        mdpm_rt_sample *st = calloc(N, sizeof *st);
        mdpm_real *w = malloc(n * sizeof *w), work[16];
        assert_true(cnt && after && st && w);
        for (int trial = 0; trial < 24; trial++) {
            /* a demonstration: 2..6 distinct states, labels mostly a
             * random goal's optimal actions, counts 1..3 */
            memset(cnt, 0, N * sizeof *cnt);
            uint32_t goal = urand_below(n), k = 2 + urand_below(5), noise = urand_below(4);
            for (uint32_t i = 0; i < k; i++) {
                uint32_t x = urand_below(n), a = urand_below(m);
                if (urand_below(4) >= noise)
                    for (uint32_t t = 0; t < m; t++)
                        if (tbit(f.bits, n, m, goal, x, (a + t) % m)) {
                            a = (a + t) % m;
                            break;
                        }
                cnt[x * m + a] += 1 + urand_below(3);
            }
            mdpm_rt_demo d;
            demo_from(&d, st, N, &f.v, cnt);
            /* the kernels: the file's, and hand-picked ones of both members */
            mdpm_rt_learner ls[5];
            assert_int_equal(mdpm_rt_learner_of(&f.v, &d, &ls[0]), 0);
            ls[1] = (mdpm_rt_learner){MDPM_MEMBER_HOPS, MDPM_PRIOR_LABELS, 1.0, 1e-3};
            ls[2] = (mdpm_rt_learner){MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, 0.25, 0.01};
            ls[3] = (mdpm_rt_learner){MDPM_MEMBER_HOPS, MDPM_PRIOR_UNIFORM, 0.5, 0.1};
            /* alpha 0: a left-out label nobody else shows has kernel
             * probability 0 (log-likelihood -inf: the goal member wins) */
            ls[4] = (mdpm_rt_learner){MDPM_MEMBER_HOPS, MDPM_PRIOR_UNIFORM, 1.0, 0};
            assert_int_equal(mdpm_rt_goals_fit(&f.g, &d, w), 0);
            long double lg = ref_goal_loo(&f, eps, cnt);
            for (int li = 0; li < 5; li++) {
                long double lk = ref_kernel_loo(&f, hops, &ls[li], cnt);
                mdpm_rt_demo before = d;
                int r = mdpm_rt_goals_prefer(&f.v, &f.g, &d, &ls[li], w, work);
                assert_true(r == 0 || r == 1);
                /* restored: the same multiset */
                assert_ptr_equal(d.samples, before.samples);
                assert_int_equal(d.capacity, before.capacity);
                assert_int_equal(d.len, before.len);
                assert_int_equal(d.total, before.total);
                memset(after, 0, N * sizeof *after);
                for (uint32_t i = 0; i < d.len; i++)
                    after[d.samples[i].pair] += d.samples[i].count;
                assert_memory_equal(after, cnt, N * sizeof *cnt);
                if (fabsl(lg - lk) > 1e-6L) {
                    int want = lg > lk;
                    if (r != want)
                        fail_msg("model %d trial %d learner %d: prefer %d, want %d (goal LOO %.12Lg, kernel %.12Lg)",
                                 mi, trial, li, r, want, lg, lk);
                    decided[want]++;
                } else
                    undecidable++;
                kernel_zero += isinf(lk) != 0;
            }
            /* the host's pick: the goal member exactly when our LOO says so
             * against the kernel it chose */
            mdpm_learner_why why;
            assert_int_equal(mdpm_learner_pick(ctx, &f.v, &d, &why), 0);
            assert_int_equal(why.has_goals, 1);
            uint32_t states = 0;
            for (uint32_t x = 0; x < n; x++) {
                uint32_t any = 0;
                for (uint32_t a = 0; a < m; a++)
                    any |= cnt[x * m + a];
                states += any != 0;
            }
            long double lk = ref_kernel_loo(&f, hops, &why.l, cnt);
            if (states >= 2 && fabsl(lg - lk) > 1e-6L) {
                int want = lg > lk;
                if (why.goals != want)
                    fail_msg("model %d trial %d: pick's goals %d, want %d", mi, trial, why.goals, want);
                pick_checked[want]++;
            }
            if (states < 2)
                assert_int_equal(why.goals, 0);
            if (why.goals) {
                assert_non_null(why.goal_w);
                long double rw[16], pw[8];
                assert_true(n <= 16);
                ref_post(f.bits, n, m, eps, cnt, rw);
                for (uint32_t g = 0; g < n; g++)
                    CHECK_CLOSE(why.goal_w[g], rw[g], 1e-9, 0);
                for (uint32_t x = 0; x < n; x++) {
                    mdpm_real nh[8], pi[8];
                    ref_pi(f.bits, n, m, eps, rw, x, pw);
                    assert_true(mdpm_learner_classify(&f.v, &d, &why, x, nh, pi) >= 0);
                    for (uint32_t a = 0; a < m; a++) {
                        CHECK_CLOSE(pi[a], pw[a], 1e-9, 0);
                        assert_true(nh[a] == pi[a]);
                    }
                }
            }
            mdpm_learner_why_free(ctx, &why);
            assert_null(why.goal_w);
            assert_int_equal(why.goals, 0);
        }
        free(cnt);
        free(after);
        free(st);
        free(w);
        free(hops);
        gf_free(&f);
        mdpm_model_free(ctx, md);
    }
    print_message("prefer: %u kernel, %u goal decisions checked (%u with a zero kernel probability), %u within "
                  "1e-6; pick: %u kernel, %u goal\n",
                  decided[0], decided[1], kernel_zero, undecidable, pick_checked[0], pick_checked[1]);
    assert_true(decided[0] > 0 && decided[1] > 0 && kernel_zero > 0);
    assert_true(pick_checked[0] + pick_checked[1] > 0);
    mdpm_ctx_free(ctx);
}

/* ------------------------------------------------------- 6. properties */

static void test_properties(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    rng_state = 777;
    unsigned concentrated = 0;
    for (int mi = 0; mi < 3; mi++) {
        mdpm_model *md = NULL;
        assert_int_equal(mdpm_gen_random(ctx, 9 + (uint32_t)mi, 3, 0.1, 0.3, 200 + (uint64_t)mi, &md), 0);
        gfile f;
        gf_make(&f, ctx, md, 0.9);
        uint32_t n = f.n, m = f.m, N = n * m;
        long double eps = (long double)bitsf(rd32(f.buf + f.at));
        uint32_t *cnt = calloc(N, sizeof *cnt);
        mdpm_rt_sample *st = calloc(2 * N, sizeof *st);
        mdpm_real *w = malloc(n * sizeof *w), *w2 = malloc(n * sizeof *w2), pi[8];
        long double *rw = malloc(n * sizeof *rw), *Q = malloc(N * sizeof *Q);
        assert_true(cnt && st && w && w2 && rw && Q);

        /* random demonstrations: w in [0,1] with max exactly 1, pi sums to 1 */
        for (int trial = 0; trial < 10; trial++) {
            memset(cnt, 0, N * sizeof *cnt);
            for (uint32_t i = 0, k = 1 + urand_below(8); i < k; i++)
                cnt[urand_below(N)] += 1 + urand_below(4);
            mdpm_rt_demo d;
            demo_from(&d, st, N, &f.v, cnt);
            assert_int_equal(mdpm_rt_goals_fit(&f.g, &d, w), 0);
            ref_post(f.bits, n, m, eps, cnt, rw);
            mdpm_real mx = 0;
            for (uint32_t g = 0; g < n; g++) {
                assert_true(w[g] >= 0 && w[g] <= 1);
                mx = w[g] > mx ? w[g] : mx;
                CHECK_CLOSE(w[g], rw[g], 1e-9, 1e-300);
            }
            assert_true(mx == 1.0);
            for (uint32_t x = 0; x < n; x++) {
                int r = mdpm_rt_goals_classify(&f.g, w, x, pi);
                assert_true(r >= 0 && (uint32_t)r < m);
                double s = 0;
                for (uint32_t a = 0; a < m; a++) {
                    s += pi[a];
                    assert_true(pi[a] <= pi[r]);
                    if (a < (uint32_t)r)
                        assert_true(pi[a] < pi[r]); /* the lowest on ties */
                }
                CHECK_CLOSE(s, 1.0, 0, 1e-12);
            }
            /* counts doubled == the demonstration listed twice == every
             * occurrence a sample of its own, in reverse order */
            mdpm_rt_sample dbl[64], twice[128], ones[512];
            uint32_t nd = 0, no = 0;
            assert_true(d.len <= 64);
            for (uint32_t i = 0; i < d.len; i++) {
                dbl[i] = (mdpm_rt_sample){d.samples[i].pair, 2 * d.samples[i].count};
                twice[i] = twice[i + d.len] = d.samples[i];
                nd += 2 * d.samples[i].count;
            }
            for (uint32_t i = d.len; i-- > 0;)
                for (uint32_t c = 0; c < 2 * d.samples[i].count; c++)
                    ones[no++] = (mdpm_rt_sample){d.samples[i].pair, 1};
            assert_true(no <= 512);
            mdpm_rt_demo dd = {dbl, d.len, d.len, nd}, dt = {twice, 2 * d.len, 2 * d.len, nd},
                         d1 = {ones, no, no, nd};
            mdpm_real wt[16], w1[16];
            assert_true(n <= 16);
            assert_int_equal(mdpm_rt_goals_fit(&f.g, &dd, w), 0);
            assert_int_equal(mdpm_rt_goals_fit(&f.g, &dt, wt), 0);
            assert_int_equal(mdpm_rt_goals_fit(&f.g, &d1, w1), 0);
            for (uint32_t i = 0; i < N; i++)
                cnt[i] *= 2;
            ref_post(f.bits, n, m, eps, cnt, rw);
            for (uint32_t g = 0; g < n; g++) {
                CHECK_CLOSE(w[g], wt[g], 1e-12, 1e-300);
                CHECK_CLOSE(w[g], w1[g], 1e-12, 1e-300);
                CHECK_CLOSE(w[g], rw[g], 1e-9, 1e-300);
            }
        }

        /* a demonstration that only g* explains: g*'s unique optimal
         * actions (our own value iteration) at states until every other
         * goal is contradicted somewhere; then with c samples each the
         * posterior concentrates on g* */
        long double gam = clamp_gamma(f.mt->gamma);
        for (uint32_t gs = 0; gs < n; gs++) {
            /* unique[x] = g*'s unique optimal action at x, or m */
            uint32_t *uniq = malloc(n * sizeof *uniq);
            unsigned char *opt = malloc((size_t)n * N);
            assert_true(uniq && opt);
            for (uint32_t g = 0; g < n; g++) {
                ref_q(md, gam, g, Q);
                for (uint32_t x = 0; x < n; x++) {
                    long double best = -1;
                    for (uint32_t a = 0; a < m; a++)
                        best = Q[x * m + a] > best ? Q[x * m + a] : best;
                    long double tol = 1e-7L * (best > 1 ? best : 1);
                    for (uint32_t a = 0; a < m; a++)
                        opt[(size_t)g * N + x * m + a] = best - Q[x * m + a] <= tol;
                }
            }
            for (uint32_t x = 0; x < n; x++) {
                uint32_t k = 0, b = m;
                for (uint32_t a = 0; a < m; a++)
                    if (opt[(size_t)gs * N + x * m + a])
                        k++, b = a;
                uniq[x] = k == 1 ? b : m;
            }
            /* every state where g*'s action is unique */
            memset(cnt, 0, N * sizeof *cnt);
            for (uint32_t x = 0; x < n; x++)
                if (uniq[x] < m)
                    cnt[x * m + uniq[x]] = 1;
            int alone = 1;
            for (uint32_t g = 0; g < n && alone; g++) {
                if (g == gs)
                    continue;
                int contra = 0;
                for (uint32_t x = 0; x < n; x++)
                    if (uniq[x] < m && !opt[(size_t)g * N + x * m + uniq[x]])
                        contra = 1;
                alone = contra;
            }
            if (alone) {
                for (uint32_t c = 1; c <= 64; c *= 4) {
                    for (uint32_t x = 0; x < n; x++)
                        if (uniq[x] < m)
                            cnt[x * m + uniq[x]] = c;
                    mdpm_rt_demo d;
                    demo_from(&d, st, N, &f.v, cnt);
                    assert_int_equal(mdpm_rt_goals_fit(&f.g, &d, w), 0);
                    assert_true(w[gs] == 1.0);
                    /* every other goal misses at least one sample: w <=
                     * ((eps/m) / (1 - eps + eps/m))^c */
                    long double lim = powl((eps / m) / (1 - eps + eps / m), c) * (1 + 1e-9L);
                    for (uint32_t g = 0; g < n; g++)
                        if (g != gs && !(w[g] <= lim))
                            fail_msg("g* %u, c %u: w[%u] = %g > %Lg", gs, c, g, w[g], lim);
                    if (c < 16)
                        continue;
                    for (uint32_t x = 0; x < n; x++) {
                        int r = mdpm_rt_goals_classify(&f.g, w, x, pi);
                        if (uniq[x] < m) {
                            assert_int_equal(r, uniq[x]);
                            CHECK_CLOSE(pi[uniq[x]], 1 - eps + eps / m, 1e-6, 0);
                        }
                        for (uint32_t a = 0; a < m; a++) /* pi is g*'s own */
                            CHECK_CLOSE(pi[a], ref_p(f.bits, n, m, eps, gs, x, a), 1e-6, 0);
                    }
                    concentrated++;
                }
            }
            free(uniq);
            free(opt);
        }
        free(cnt);
        free(st);
        free(w);
        free(w2);
        free(rw);
        free(Q);
        gf_free(&f);
        mdpm_model_free(ctx, md);
    }
    print_message("properties: %u concentrated posteriors checked\n", concentrated);
    assert_true(concentrated > 0);
    mdpm_ctx_free(ctx);
}

/* -------------------------------------------- decision's tie-breaking */

/*
 * mdpm_learner_decision with the goal member: at a state where the goal
 * pi ties exactly (corridor, the one goal g = 2 in the middle, at 2: both
 * moves 1/2) the kernel breaks it; where the goal pi does not tie, the
 * goal member decides whatever the kernel says.  Kernel: hops, sigma 1,
 * uniform prior alpha 1e-3, one sample, so at 2 its nhat favours that
 * sample's action (exp(-1) + alpha against alpha).
 */
static void test_decision_ties(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *md = corridor(ctx, 5, 0);
    gfile f;
    gf_make(&f, ctx, md, 0.9);
    mdpm_real w[5] = {0, 0, 1, 0, 0}, pi[2], scratch[4];
    for (uint32_t lab = 0; lab < 2; lab++) {
        mdpm_rt_sample st[2];
        mdpm_rt_demo d;
        mdpm_rt_demo_init(&d, st, 2);
        assert_int_equal(mdpm_rt_demo_add(&d, &f.v, lab ? 3 : 1, lab), 0);
        mdpm_learner_why why;
        memset(&why, 0, sizeof why);
        why.l = (mdpm_rt_learner){MDPM_MEMBER_HOPS, MDPM_PRIOR_UNIFORM, 1.0, 1e-3};
        why.has_goals = why.goals = 1;
        why.g = f.g;
        why.goal_w = w;
        mdpm_real nh[2];
        assert_true(mdpm_learner_classify(&f.v, &d, &why, 2, nh, pi) >= 0);
        assert_true(pi[0] == pi[1]);
        assert_int_equal(mdpm_learner_decision(&f.v, &d, &why, 2, pi, scratch), (int)lab);
        /* at 1 right, at 3 left, for g = 2, whatever the kernel */
        assert_true(mdpm_learner_classify(&f.v, &d, &why, 1, nh, pi) >= 0);
        assert_int_equal(mdpm_learner_decision(&f.v, &d, &why, 1, pi, scratch), 1);
        assert_true(mdpm_learner_classify(&f.v, &d, &why, 3, nh, pi) >= 0);
        assert_int_equal(mdpm_learner_decision(&f.v, &d, &why, 3, pi, scratch), 0);
        /* the kernel tied too (a sample on each side at the same distance):
         * the lowest index */
        assert_int_equal(mdpm_rt_demo_add(&d, &f.v, lab ? 1 : 3, 1 - lab), 0);
        assert_true(mdpm_learner_classify(&f.v, &d, &why, 2, nh, pi) >= 0);
        assert_int_equal(mdpm_learner_decision(&f.v, &d, &why, 2, pi, scratch), 0);
    }
    gf_free(&f);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

/* ------------------------------------------------ the states store */

/* The same learner attached to a states-store file: the table after every
 * section there too, byte for byte the pairs store's, read through
 * mdpm_rt_open_states. */
static void test_states_store(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *md = NULL;
    assert_int_equal(mdpm_gen_random(ctx, 8, 3, 0.2, 0.4, 3, &md), 0);
    gfile f;
    gf_make(&f, ctx, md, 0.9);
    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.store = MDPM_STORE_STATES;
    eo.model = md;
    uint8_t *raw, *ab;
    size_t rawlen, alen;
    assert_int_equal(mdpm_metric_encode_opts(ctx, f.mt, &eo, &raw, &rawlen), 0);
    mdpm_learner l;
    assert_int_equal(mdpm_learner_choose(ctx, md, f.mt, NULL, &l), 0);
    assert_int_equal(mdpm_learner_attach(ctx, raw, rawlen, &l, &ab, &alen), 0);
    mdpm_learner_free(ctx, &l);
    size_t end = 0;
    for (uint32_t i = 0; i < 11; i++) {
        size_t e = (size_t)rd32(dir(ab, i) + 8) + rd32(dir(ab, i) + 12);
        end = e > end ? e : end;
    }
    size_t at = pad8(end), tb = f.len - f.at;
    assert_int_equal(alen, at + tb);
    assert_memory_equal(ab + at, f.buf + f.at, tb);
    size_t wl = MDPM_RT_STATES_WORKSPACE(8);
    void *w = malloc(wl);
    assert_non_null(w);
    mdpm_rt_metric v;
    mdpm_rt_goals g;
    assert_int_equal(mdpm_rt_open_states(&v, ab, alen, w, wl), 0);
    assert_int_equal(mdpm_rt_goals_open(&v, &g), 0);
    assert_ptr_equal(g.bits, ab + at + 8);
    /* and its reader checks there: row (g 0, x 0) made empty */
    for (uint32_t a = 0; a < 3; a++)
        ab[at + 8 + (a >> 3)] &= (uint8_t)~(1u << a); /* row (g 0, x 0): bits 0..2 */
    fix_crc(ab, alen);
    assert_int_equal(mdpm_rt_open_states(&v, ab, alen, w, wl), 0);
    assert_int_equal(mdpm_rt_goals_open(&v, &g), MDPM_ERR_VALUE);
    free(w);
    mdpm_buffer_free(ctx, ab, alen);
    mdpm_buffer_free(ctx, raw, rawlen);
    gf_free(&f);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

/* ------------------------------------------------------- 7. the limit */

/*
 * MDPM_GOALS_MAX_STATES: a one-action cycle of 1024 states gets a table
 * (every bit set: the only action is optimal), one of 1025 none.  The
 * metric is hand-built (d = D = 1 everywhere, gamma 0.9): the table reads
 * only the model and gamma, and compiling 1025 states would be slow.
 */
static void limit_case(mdpm_ctx *ctx, uint32_t n, int want_table)
{
    double *P = calloc((size_t)n * n, sizeof *P);
    assert_non_null(P);
    for (uint32_t x = 0; x < n; x++)
        P[(size_t)x * n + (x + 1) % n] = 1;
    mdpm_model *md = NULL;
    assert_int_equal(mdpm_model_new(ctx, n, 1, P, NULL, NULL, NULL, &md), 0);
    free(P);
    size_t T = (size_t)n * (n - 1) / 2;
    mdpm_metric mt;
    memset(&mt, 0, sizeof mt);
    mt.n_states = n;
    mt.n_actions = 1;
    mt.d = malloc(T * sizeof *mt.d);
    mt.D = malloc(T * sizeof *mt.D);
    assert_true(mt.d && mt.D);
    for (size_t k = 0; k < T; k++)
        mt.d[k] = mt.D[k] = 1;
    mt.gamma = 0.9;
    mdpm_learner_opts o;
    mdpm_learner_opts_default(&o);
    o.tasks = 2;
    o.eval_max = 16;
    mdpm_learner l;
    assert_int_equal(mdpm_learner_choose(ctx, md, &mt, &o, &l), 0);
    if (want_table) {
        assert_non_null(l.goals);
        assert_int_equal(l.goal_bytes, (size_t)n * n / 8);
        for (size_t i = 0; i < l.goal_bytes; i++)
            assert_int_equal(l.goals[i], 0xFF);
    } else {
        assert_null(l.goals);
        assert_int_equal(l.goal_bytes, 0);
    }
    mdpm_learner_free(ctx, &l);
    free(mt.d);
    free(mt.D);
    mdpm_model_free(ctx, md);
}

static void test_limit(void **state)
{
    (void)state;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    assert_int_equal(MDPM_GOALS_MAX_STATES, 1024);
    limit_case(ctx, 1024, 1);
    limit_case(ctx, 1025, 0);
    mdpm_ctx_free(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hand_tables),  cmocka_unit_test(test_gamma_clamp),
        cmocka_unit_test(test_posterior_corridor), cmocka_unit_test(test_table_vs_vi),
        cmocka_unit_test(test_reader),       cmocka_unit_test(test_prefer),
        cmocka_unit_test(test_properties),   cmocka_unit_test(test_decision_ties),
        cmocka_unit_test(test_states_store), cmocka_unit_test(test_limit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
