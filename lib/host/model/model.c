/* SPDX-License-Identifier: MIT */
/*
 * model.c -- Cassandra's POMDP file format in MDP mode: the grammar and the
 * parse entry points.  formats/cassandra-mdp.md is the contract; every rule
 * below is stated there.  Tokens, numbers and names come from the scanner
 * (base/scan.c) through the parser's plumbing (parse.c), the declarations
 * from decl.c, the observation part of a POMDP from pomdp.c, models built
 * from arrays and the writer from model_build.c (model_int.h: the order).
 *
 * The reader is a hand-written LL(2) parser over an in-memory text.  It
 * checks every size before allocating, reports every error with file, line
 * and byte column, and keeps no state outside the parser struct.
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "model/model_int.h"

typedef mdpm__tok tok;
typedef mdpm__parser parser;
#define SHOW MDPM__SHOW
#define found mdpm__found
#define tok_is mdpm__tok_is
#define adv mdpm__adv

static int is_colon(const tok *t) { return t->len == 1 && t->s[0] == ':'; }
static int is_eof(const tok *t) { return t->len == 0; }
static int is_uint(const tok *t) { return mdpm__is_uint(t->s, t->len); }
#define is_num mdpm__is_num
#define starts_statement mdpm__starts_statement
#define label mdpm__label
#define parse_value mdpm__parse_value
#define describe mdpm__describe
#define expect_colon mdpm__expect_colon

static tok peek(const parser *ps)
{
    mdpm__lexer l = ps->lx;
    tok t;
    mdpm__lex_next(&l, &t);
    return t;
}

/* Set T(a, s, t) = v, each of a, s, t possibly -1 for all, and remember
 * which T token last touched each row (row-sum errors point there). */
static void set_T(parser *ps, long a, long s, long t, double v, const tok *kw)
{
    uint32_t n = ps->n, na = ps->na;
    uint32_t a0 = a < 0 ? 0 : (uint32_t)a, a1 = a < 0 ? na : (uint32_t)a + 1;
    uint32_t s0 = s < 0 ? 0 : (uint32_t)s, s1 = s < 0 ? n : (uint32_t)s + 1;
    for (uint32_t aa = a0; aa < a1; aa++)
        for (uint32_t ss = s0; ss < s1; ss++) {
            size_t p = (size_t)ss * na + aa;
            double *row = ps->m->P + p * n;
            if (t < 0)
                for (uint32_t tt = 0; tt < n; tt++)
                    row[tt] = v;
            else
                row[t] = v;
            ps->touched[p] = 1;
            ps->last_line[p] = kw->line;
            ps->last_col[p] = kw->col;
        }
}

/* Where the k-th number of a row (start state ps->row_s) or of a matrix goes. */
typedef void (*put_fn)(parser *ps, long a, size_t k, double v, const tok *kw);

static void put_T_row(parser *ps, long a, size_t k, double v, const tok *kw)
{
    set_T(ps, a, ps->row_s, (long)k, v, kw);
}
static void put_T_mat(parser *ps, long a, size_t k, double v, const tok *kw)
{
    set_T(ps, a, (long)(k / ps->n), (long)(k % ps->n), v, kw);
}
static void put_R_row(parser *ps, long a, size_t k, double v, const tok *kw)
{
    (void)kw;
    mdpm__set_R(ps, a, ps->row_s, (long)k, v);
}
static void put_R_mat(parser *ps, long a, size_t k, double v, const tok *kw)
{
    (void)kw;
    mdpm__set_R(ps, a, (long)(k / ps->n), (long)(k % ps->n), v);
}
static void put_start(parser *ps, long a, size_t k, double v, const tok *kw)
{
    (void)a;
    (void)kw;
    ps->m->start[k] = v;
}

/* Read `count` numbers, e.g. "expected 4 probabilities for row of T: a : s, found 3". */
static int parse_values(parser *ps, int prob, size_t count, const char *desc, put_fn put, long a,
                        const tok *kw)
{
    char fb[SHOW + 8];
    for (size_t k = 0; k < count; k++) {
        double v;
        tok *t = &ps->t;
        if (!is_num(t) && !mdpm__nonfinite_word(t->s, t->len))
            return PERR(ps, t, "expected %zu %s for %s, found %zu before %s", count,
                        prob ? "probabilities" : "values", desc, k, found(t, fb));
        int rc = parse_value(ps, prob, "", &v);
        if (rc)
            return rc;
        put(ps, a, k, v, kw);
    }
    return 0;
}

/* T:, O: and R: need the whole preamble's counts. */
static int need_counts(parser *ps, const tok *kw)
{
    if (!ps->n)
        return PERR(ps, kw, "'%.*s:' before the 'states:' line (the preamble must come first)",
                    (int)kw->len, kw->s);
    if (!ps->na)
        return PERR(ps, kw, "'%.*s:' before the 'actions:' line (the preamble must come first)",
                    (int)kw->len, kw->s);
    ps->body = 1;
    return 0;
}

/* ------------------------------------------------------------ statements */

static int parse_T(parser *ps)
{
    tok kw = ps->t, ta, ts, tt;
    const tok *parts[3] = {&ta, &ts, &tt};
    char desc[128];
    long a, s, t;
    double v;
    int rc;
    size_t n = ps->n;

    adv(ps);
    if ((rc = expect_colon(ps, "'T'")) || (rc = need_counts(ps, &kw)))
        return rc;
    ta = ps->t;
    if ((rc = mdpm__parse_ref(ps, 1, "'T:'", &a)))
        return rc;
    if (!is_colon(&ps->t)) { /* T: a  followed by a matrix */
        describe(desc, sizeof desc, "matrix of T:", parts, 1);
        if (tok_is(&ps->t, "uniform") || tok_is(&ps->t, "identity")) {
            int id = tok_is(&ps->t, "identity");
            for (uint32_t i = 0; i < n; i++)
                for (uint32_t j = 0; j < n; j++)
                    set_T(ps, a, i, j, id ? (i == j) : 1.0 / (double)n, &kw);
            adv(ps);
            return 0;
        }
        return parse_values(ps, 1, n * n, desc, put_T_mat, a, &kw);
    }
    adv(ps);
    ts = ps->t;
    if ((rc = mdpm__parse_ref(ps, 0, "'T: a :'", &s)))
        return rc;
    if (!is_colon(&ps->t)) { /* T: a : s  followed by a row */
        describe(desc, sizeof desc, "row of T:", parts, 2);
        if (tok_is(&ps->t, "uniform")) {
            set_T(ps, a, s, -1, 1.0 / (double)n, &kw);
            adv(ps);
            return 0;
        }
        if (tok_is(&ps->t, "reset")) {
            /* Back to the start: the start distribution, uniform in a POMDP
             * without one (pomdp-solve's default belief). */
            const double *st = ps->m->start;
            if (!st && !ps->no)
                return PERR(ps, &ps->t, "'reset' needs a 'start:' line");
            for (uint32_t j = 0; j < n; j++)
                set_T(ps, a, s, j, st ? st[j] : 1.0 / (double)n, &kw);
            adv(ps);
            return 0;
        }
        ps->row_s = s;
        return parse_values(ps, 1, n, desc, put_T_row, a, &kw);
    }
    adv(ps);
    tt = ps->t;
    if ((rc = mdpm__parse_ref(ps, 0, "'T: a : s :'", &t)))
        return rc;
    describe(desc, sizeof desc, "a probability for T:", parts, 3);
    if ((rc = parse_value(ps, 1, desc, &v)))
        return rc;
    set_T(ps, a, s, t, v, &kw);
    return 0;
}

static int parse_R(parser *ps)
{
    tok kw = ps->t, ta, ts, tt;
    const tok *parts[3] = {&ta, &ts, &tt};
    char desc[128], fb[SHOW + 8];
    long a, s, t;
    double v;
    int rc;
    size_t n = ps->n;

    adv(ps);
    if ((rc = expect_colon(ps, "'R'")) || (rc = need_counts(ps, &kw)))
        return rc;
    ps->seq++;
    ta = ps->t;
    if ((rc = mdpm__parse_ref(ps, 1, "'R:'", &a)))
        return rc;
    if (!is_colon(&ps->t)) {
        if (ps->no)
            return PERR(ps, &ps->t,
                        "expected ':' after 'R: a' in a POMDP, found %s ('R: a' followed by a "
                        "matrix is an MDP form)",
                        found(&ps->t, fb));
        describe(desc, sizeof desc, "matrix of R:", parts, 1);
        return parse_values(ps, 0, n * n, desc, put_R_mat, a, &kw);
    }
    adv(ps);
    ts = ps->t;
    if ((rc = mdpm__parse_ref(ps, 0, "'R: a :'", &s)))
        return rc;
    if (!is_colon(&ps->t)) {
        if (ps->no) { /* a matrix over end states and observations */
            describe(desc, sizeof desc, "matrix of R:", parts, 2);
            return mdpm__parse_R_obs(ps, a, s, -2, &kw, desc);
        }
        describe(desc, sizeof desc, "row of R:", parts, 2);
        ps->row_s = s;
        return parse_values(ps, 0, n, desc, put_R_row, a, &kw);
    }
    adv(ps);
    tt = ps->t;
    if ((rc = mdpm__parse_ref(ps, 0, "'R: a : s :'", &t)))
        return rc;
    if (ps->no) {
        describe(desc, sizeof desc, is_colon(&ps->t) ? "a value for R:" : "row of R:", parts, 3);
        return mdpm__parse_R_obs(ps, a, s, t, &kw, desc);
    }
    if (is_colon(&ps->t)) { /* the observation field of a POMDP reward */
        adv(ps);
        if (!tok_is(&ps->t, "*"))
            return PERR(ps, &ps->t,
                        "the observation field of 'R:' must be '*' (an MDP has no "
                        "observations), found %s",
                        found(&ps->t, fb));
        adv(ps);
    }
    describe(desc, sizeof desc, "a value for R:", parts, 3);
    if ((rc = parse_value(ps, 0, desc, &v)))
        return rc;
    mdpm__set_R(ps, a, s, t, v);
    return 0;
}
/* start: with the current token on the 'start' keyword. */
static int parse_start(parser *ps)
{
    tok kw = ps->t;
    char fb[SHOW + 8], desc[64];
    mdpm_model *m = ps->m;
    int mode = 0; /* 0 start:, 1 include, 2 exclude */
    int rc;

    adv(ps);
    if (tok_is(&ps->t, "include") || tok_is(&ps->t, "exclude")) {
        mode = tok_is(&ps->t, "include") ? 1 : 2;
        adv(ps);
    }
    if ((rc = expect_colon(ps, mode == 1 ? "'start include'"
                               : mode   ? "'start exclude'"
                                        : "'start'")))
        return rc;
    if (!ps->n)
        return PERR(ps, &kw, "'start' before the 'states:' line");
    m->start = mdpm__arena_array(ps->ma, ps->n, sizeof(double));
    if (!m->start)
        return mdpm__fail(ps, MDPM_ERR_NOMEM, &kw, "out of memory storing the start distribution");

    if (mode) {
        /* Mark the listed states (each marked once), then spread the mass. */
        unsigned char *in = mdpm__arena_alloc(&ps->tmp, ps->n);
        if (!in)
            return mdpm__fail(ps, MDPM_ERR_NOMEM, &kw, "out of memory");
        size_t listed = 0, k = 0;
        const char *after = mode == 1 ? "'start include:'" : "'start exclude:'";
        while (!is_eof(&ps->t) && !starts_statement(&ps->t, &ps->lx)) {
            long s;
            if ((rc = mdpm__parse_ref(ps, 0, after, &s)))
                return rc;
            for (uint32_t i = s < 0 ? 0 : (uint32_t)s; i < (s < 0 ? ps->n : (uint32_t)s + 1); i++)
                in[i] = 1;
            listed++;
        }
        if (!listed)
            return PERR(ps, &ps->t, "expected at least one state after %s, found %s", after,
                        found(&ps->t, fb));
        for (uint32_t i = 0; i < ps->n; i++)
            k += (in[i] == (mode == 1));
        if (!k)
            return PERR(ps, &kw, "'start exclude:' excludes every state");
        for (uint32_t i = 0; i < ps->n; i++)
            m->start[i] = in[i] == (mode == 1) ? 1.0 / (double)k : 0.0;
        return 0;
    }

    tok t = ps->t, next = peek(ps);
    if (tok_is(&t, "uniform")) {
        for (uint32_t i = 0; i < ps->n; i++)
            m->start[i] = 1.0 / (double)ps->n;
        adv(ps);
        return 0;
    }
    if (is_uint(&t) && !is_num(&next)) { /* a lone integer names a state */
        uint64_t i = mdpm__uint(t.s, t.len);
        if (i >= ps->n)
            return PERR(ps, &t,
                        "start state index %s out of range 0..%u (a single probability "
                        "needs a decimal point: 1.0)",
                        found(&t, fb), (unsigned)(ps->n - 1));
        m->start[i] = 1.0;
        adv(ps);
        return 0;
    }
    if (is_num(&t) || mdpm__nonfinite_word(t.s, t.len)) {
        snprintf(desc, sizeof desc, "'start:'");
        if ((rc = parse_values(ps, 1, ps->n, desc, put_start, 0, &kw)))
            return rc;
        double sum = mdpm__row_sum(m->start, ps->n);
        if (!(fabs(sum - 1.0) <= ps->tol))
            return PERR(ps, &kw, "start probabilities sum to %.9g (must be 1 within %g)", sum,
                        ps->tol);
        mdpm__renormalize(m->start, ps->n, sum);
        return 0;
    }
    if (is_eof(&t) || starts_statement(&t, &ps->lx) || is_colon(&t) || tok_is(&t, "*"))
        return PERR(ps, &t,
                    "expected probabilities, a state or 'uniform' after 'start:', found %s",
                    found(&t, fb));
    long s;
    if ((rc = mdpm__parse_ref(ps, 0, "'start:'", &s)))
        return rc;
    m->start[s] = 1.0;
    return 0;
}

static int parse_statement(parser *ps)
{
    tok kw = ps->t;
    char fb[SHOW + 8];
    int k = tok_is(&kw, "discount") ? PRE_DISCOUNT
            : tok_is(&kw, "values") ? PRE_VALUES
            : tok_is(&kw, "states") ? PRE_STATES
            : tok_is(&kw, "actions") ? PRE_ACTIONS
            : tok_is(&kw, "start")  ? PRE_START
            : tok_is(&kw, "observations") && ps->pomdp_ok ? PRE_OBS
                                    : -1;
    int rc;

    if (tok_is(&kw, "T"))
        return parse_T(ps);
    if (tok_is(&kw, "R"))
        return parse_R(ps);
    if (tok_is(&kw, "O") && ps->pomdp_ok)
        return mdpm__parse_O(ps);
    if ((tok_is(&kw, "observations") || tok_is(&kw, "O")) && !ps->pomdp_ok)
        return PERR(ps, &kw,
                    "'%.*s' belongs to a POMDP, which this MDP reader refuses unless asked to "
                    "use the underlying MDP (--ignore-observations; "
                    "mdpm_parse_opts.ignore_observations)",
                    (int)kw.len, kw.s);
    if (k < 0) {
        if (is_num(&kw))
            return PERR(ps, &kw,
                        "unexpected number %s (too many values for the previous statement?)",
                        found(&kw, fb));
        if (is_colon(&kw))
            return PERR(ps, &kw, "unexpected ':'");
        return PERR(ps, &kw, "unexpected %s; expected a preamble line, 'start', 'T:' or 'R:'",
                    found(&kw, fb));
    }
    if (ps->body)
        return PERR(ps, &kw, "'%s' must come before all T: and R: lines", mdpm__pre_name[k]);
    if (!is_eof(&ps->pre[k]))
        return PERR(ps, &kw, "duplicate '%s' line (the first is at line %u)", mdpm__pre_name[k],
                    ps->pre[k].line);
    ps->pre[k] = kw;
    if (k == PRE_START)
        return parse_start(ps);

    adv(ps);
    char after[24];
    snprintf(after, sizeof after, "'%.*s'", (int)kw.len, kw.s);
    if ((rc = expect_colon(ps, after)))
        return rc;
    tok t = ps->t;
    switch (k) {
    case PRE_DISCOUNT:
        if ((rc = parse_value(ps, 0, "a number after 'discount:'", &ps->m->discount)))
            return rc;
        if (!(ps->m->discount >= 0 && ps->m->discount <= 1))
            return PERR(ps, &t, "discount %s is out of range [0, 1]", found(&t, fb));
        ps->m->has_discount = 1;
        return 0;
    case PRE_VALUES:
        if (!tok_is(&t, "reward") && !tok_is(&t, "cost"))
            return PERR(ps, &t, "expected 'reward' or 'cost' after 'values:', found %s",
                        found(&t, fb));
        ps->m->values_cost = tok_is(&t, "cost");
        adv(ps);
        return 0;
    default:
        return mdpm__parse_decl(ps, k == PRE_ACTIONS ? 1 : k == PRE_OBS ? 2 : 0, &kw);
    }
}

/* After the last token: completeness, row sums, derived fields. */
static int finish(parser *ps, const char *text, size_t len)
{
    mdpm_model *m = ps->m;
    const tok *eof = &ps->t;
    char b1[SHOW + 8], b2[SHOW + 8];
    if (!ps->n)
        return PERR(ps, eof, "missing 'states:' line");
    if (!ps->na)
        return PERR(ps, eof, "missing 'actions:' line");
    uint32_t n = ps->n, na = ps->na;
    for (uint32_t a = 0; a < na; a++)
        for (uint32_t s = 0; s < n; s++)
            if (!ps->touched[(size_t)s * na + a])
                return PERR(ps, eof, "missing row: no T: line gives action %s in state %s",
                            label(ps, 1, a, b1), label(ps, 0, s, b2));
    for (uint32_t a = 0; a < na; a++)
        for (uint32_t s = 0; s < n; s++) {
            size_t p = (size_t)s * na + a;
            double *row = m->P + p * n, sum = mdpm__row_sum(row, n);
            if (!(fabs(sum - 1.0) <= ps->tol)) {
                tok at = {0};
                at.line = ps->last_line[p];
                at.col = ps->last_col[p];
                return PERR(ps, &at,
                            "probabilities of T: %s : %s sum to %.9g (must be 1 within %g)",
                            label(ps, 1, a, b1), label(ps, 0, s, b2), sum, ps->tol);
            }
            /* A POMDP's rows stay as written: pomdp-solve, whose reading of
             * these files is the reference, does not renormalize them. */
            if (!ps->no)
                mdpm__renormalize(row, n, sum);
        }
    int rc = ps->O ? mdpm__obs_finish(ps) : 0;
    if (rc)
        return rc;
    size_t pairs = (size_t)n * na, cells = pairs * n;
    if (m->values_cost)
        for (size_t i = 0; i < cells; i++)
            if (m->R[i] != 0)
                m->R[i] = -m->R[i];
    double rmin = 0, rmax = 0;
    for (size_t p = 0; p < pairs; p++) {
        double acc = 0;
        for (uint32_t t = 0; t < n; t++)
            acc += m->P[p * n + t] * m->R[p * n + t];
        m->r[p] = acc;
        /* finite rewards can still sum, or differ, past the double range:
         * the metric's reward term would then be inf or NaN */
        if (!isfinite(acc))
            return PERR(ps, eof, "expected reward of action %s in state %s overflows (rewards too large)",
                        label(ps, 1, (uint32_t)(p % na), b1), label(ps, 0, (uint32_t)(p / na), b2));
        rmin = p ? fmin(rmin, acc) : acc;
        rmax = p ? fmax(rmax, acc) : acc;
    }
    if (!(rmax - rmin <= 1e300))
        return PERR(ps, eof, "expected rewards span %g .. %g: their differences overflow", rmin, rmax);
    m->source_hash = mdpm_fnv1a64(text, len);
    return 0;
}

/* ------------------------------------------------------------------- API */

void mdpm_parse_opts_default(mdpm_parse_opts *o)
{
    o->prob_tol = 1e-5;
    o->ignore_observations = 0;
    o->drop_reward_table = 0;
}

static int check_tol(mdpm_ctx *ctx, double tol)
{
    if (tol >= 0 && tol < 1)
        return 0;
    mdpm__diag(ctx, "", 0, 0, "prob_tol %g must be in [0, 1)", tol);
    return MDPM_ERR_INVAL;
}

int mdpm_model_parse(mdpm_ctx *ctx, const char *text, size_t len, const char *filename,
                     const mdpm_parse_opts *opts, mdpm_model **out)
{
    if (!ctx)
        return MDPM_ERR_INVAL;
    mdpm__diag_clear(ctx);
    if (!out || (!text && len)) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_model_parse: NULL argument");
        return MDPM_ERR_INVAL;
    }
    *out = NULL;
    mdpm_parse_opts o;
    mdpm_parse_opts_default(&o);
    if (opts)
        o = *opts;
    int rc = check_tol(ctx, o.prob_tol);
    if (rc)
        return rc;
    if (!text)
        text = "";
    if ((rc = mdpm__not_metric(ctx, text, len, filename, "a model")))
        return rc;

    parser ps;
    memset(&ps, 0, sizeof ps);
    ps.ctx = ctx;
    ps.file = filename ? filename : "";
    ps.tol = o.prob_tol;
    ps.pomdp_ok = o.ignore_observations != 0;
    mdpm_arena ma;
    if (mdpm__model_begin(ctx, &ma, &ps.m)) {
        mdpm__diag(ctx, ps.file, 0, 0, "out of memory");
        return MDPM_ERR_NOMEM;
    }
    ps.ma = &ma;
    ps.pv = ps.m->priv_;
    mdpm__arena_init(&ps.tmp, ctx);
    mdpm__lex_init(&ps.lx, text, len);

    /* A NUL outside a comment would cut names short: refuse it up front. */
    mdpm__lexer scan = ps.lx;
    tok t;
    for (mdpm__lex_next(&scan, &t); !is_eof(&t); mdpm__lex_next(&scan, &t)) {
        const char *z = memchr(t.s, 0, t.len);
        if (z) {
            t.col = mdpm__add_sat(t.col, (size_t)(z - t.s));
            rc = PERR(&ps, &t, "NUL byte in the input");
            break;
        }
    }
    if (!rc) {
        adv(&ps);
        while (!rc && !is_eof(&ps.t))
            rc = parse_statement(&ps);
        if (!rc)
            rc = finish(&ps, text, len);
    }
    mdpm__arena_release(&ps.tmp);
    if (rc || o.drop_reward_table)
        mdpm__model_drop_R(ctx, ps.m);
    if (rc) {
        mdpm__arena_release(&ma);
        return rc;
    }
    mdpm__model_end(&ma, ps.m);
    *out = ps.m;
    return 0;
}

typedef struct load_args {
    const mdpm_parse_opts *opts;
    mdpm_model **out;
} load_args;

static int parse_loaded(mdpm_ctx *ctx, const char *text, size_t len, const char *file, void *arg)
{
    load_args *la = arg;
    return mdpm_model_parse(ctx, text, len, file, la->opts, la->out);
}

int mdpm_model_load(mdpm_ctx *ctx, const char *path, const mdpm_parse_opts *opts,
                    mdpm_model **out)
{
    if (!ctx)
        return MDPM_ERR_INVAL;
    if (!path || !out) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_model_load: NULL argument");
        return MDPM_ERR_INVAL;
    }
    *out = NULL;
    load_args la = {opts, out};
    return mdpm__load_text(ctx, path, parse_loaded, &la);
}
