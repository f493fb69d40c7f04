/* SPDX-License-Identifier: MIT */
/*
 * model_build.c -- a model's tables and names: sized and named by a file's
 * declarations (`states:`, `actions:`, `observations:`; called from the
 * grammar in model.c) or given as arrays (mdpm_model_new), the rules both
 * share (names, row sums, size limits), the Cassandra writer
 * (mdpm_model_write) and name lookups.
 * formats/cassandra-mdp.md is the contract.
 */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model/model_int.h"

#define SHOW MDPM__SHOW
typedef mdpm__model_priv model_priv;

double mdpm__table_bytes(double n, double m) { return 16.0 * n * n * m + 32.0 * n * m; }

double mdpm__table_limit(void)
{
    return (double)SIZE_MAX < MDPM__TABLE_LIMIT ? (double)SIZE_MAX : MDPM__TABLE_LIMIT;
}

/* Tokens never hold whitespace, ':' or '#'; names handed to mdpm_model_new
 * are checked for them here. */
const char *mdpm__name_problem(const char *s, size_t len)
{
    if (len == 0)
        return "is empty";
    if (mdpm__num_start((unsigned char)s[0]))
        return "may not begin with a digit, '+', '-' or '.'";
    if (len == 1 && s[0] == '*')
        return "is the wildcard '*'";
    if ((len == 7 && memcmp(s, "uniform", 7) == 0) || (len == 8 && memcmp(s, "identity", 8) == 0))
        return "is a reserved word";
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c == ' ' || (c >= '\t' && c <= '\r') || c == ':' || c == '#')
            return "contains whitespace, ':' or '#'";
    }
    if (mdpm_text_check(s, len) != len)
        return "contains a control character or invalid UTF-8";
    return NULL;
}

/* Within tol of 1 is accepted; rows off by more than rounding noise are
 * divided by their sum, others are kept bit for bit (so that written files
 * read back exactly). */
double mdpm__row_sum(const double *row, uint32_t n)
{
    double sum = 0;
    for (uint32_t t = 0; t < n; t++)
        sum += row[t];
    return sum;
}

void mdpm__renormalize(double *row, uint32_t n, double sum)
{
    if (fabs(sum - 1.0) <= (double)n * DBL_EPSILON)
        return;
    for (uint32_t t = 0; t < n; t++)
        row[t] /= sum;
}

int mdpm__model_begin(mdpm_ctx *ctx, mdpm_arena *a, mdpm_model **m)
{
    mdpm__arena_init(a, ctx);
    *m = mdpm__arena_alloc(a, sizeof **m);
    model_priv *pv = *m ? mdpm__arena_alloc(a, sizeof *pv) : NULL;
    if (!pv) {
        mdpm__arena_release(a);
        return MDPM_ERR_NOMEM;
    }
    (*m)->priv_ = pv;
    (*m)->discount = 1.0;
    (*m)->has_discount = 0; /* only a file's `discount:` line sets it */
    return 0;
}

/* Nothing may be allocated from `a` afterwards. */
void mdpm__model_end(mdpm_arena *a, mdpm_model *m) { ((model_priv *)m->priv_)->arena = *a; }

void mdpm_model_free(mdpm_ctx *ctx, mdpm_model *m)
{
    (void)ctx; /* the arena remembers its context */
    if (!m)
        return;
    /* The arena struct lives inside its own chunks: release from a copy. */
    mdpm_arena a = ((model_priv *)m->priv_)->arena;
    mdpm__model_drop_R(a.ctx, m);
    mdpm__arena_release(&a);
}

void mdpm__model_drop_R(mdpm_ctx *ctx, mdpm_model *m)
{
    model_priv *pv = m->priv_;
    if (pv->R_own)
        mdpm__free(ctx, pv->R_own, pv->R_bytes);
    pv->R_own = NULL;
    m->R = NULL;
}

/* %.17g, with ".0" added to integers so that a lone start probability of 1
 * is not read back as a state index. */
static void fmt_num(char buf[40], double v)
{
    snprintf(buf, 40, "%.17g", v);
    if (!strpbrk(buf, ".eE"))
        strcat(buf, ".0");
}

static int write_list(FILE *f, const char *kw, char **names, uint32_t count)
{
    if (fprintf(f, "%s:", kw) < 0)
        return -1;
    if (!names)
        return fprintf(f, " %u\n", (unsigned)count) < 0 ? -1 : 0;
    for (uint32_t i = 0; i < count; i++)
        if (fprintf(f, " %s", names[i]) < 0)
            return -1;
    return fputc('\n', f) == EOF ? -1 : 0;
}

static void write_ref(char buf[24], char **names, uint32_t i, const char **out)
{
    if (names) {
        *out = names[i];
    } else {
        snprintf(buf, 24, "%u", (unsigned)i);
        *out = buf;
    }
}

int mdpm_model_write(mdpm_ctx *ctx, const mdpm_model *m, FILE *f)
{
    if (!ctx)
        return MDPM_ERR_INVAL;
    if (!m || !f) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_model_write: NULL argument");
        return MDPM_ERR_INVAL;
    }
    if (!(m->discount >= 0 && m->discount <= 1)) {
        mdpm__diag(ctx, "", 0, 0, "discount %g is out of range [0, 1]", m->discount);
        return MDPM_ERR_INVAL;
    }
    if (!m->R) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_model_write: the model was read without its reward table "
                                  "(drop_reward_table)");
        return MDPM_ERR_INVAL;
    }
    uint32_t n = m->n_states, na = m->n_actions;
    char num[40], ba[24], bs[24], bt[24];
    const char *sa, *ss, *st;
    int bad = 0;
    /* a model without a discount: line (has_discount 0: generated, or read
     * from a file without one) is written without one, so the tools' defaults
     * apply to it as they did to the original */
    fmt_num(num, m->discount);
    if (m->has_discount)
        bad |= fprintf(f, "discount: %s\n", num) < 0;
    bad |= fputs("values: reward\n", f) == EOF;
    bad |= write_list(f, "states", m->state_names, n);
    bad |= write_list(f, "actions", m->action_names, na);
    if (m->start) {
        bad |= fputs("start:", f) == EOF;
        for (uint32_t s = 0; s < n && !bad; s++) {
            fmt_num(num, m->start[s]);
            bad |= fprintf(f, " %s", num) < 0;
        }
        bad |= fputc('\n', f) == EOF;
    }
    for (int which = 0; which < 2 && !bad; which++) {
        const double *tab = which ? m->R : m->P;
        for (uint32_t a = 0; a < na && !bad; a++) {
            write_ref(ba, m->action_names, a, &sa);
            for (uint32_t s = 0; s < n && !bad; s++) {
                write_ref(bs, m->state_names, s, &ss);
                const double *row = tab + ((size_t)s * na + a) * n;
                for (uint32_t t = 0; t < n && !bad; t++) {
                    if (which ? row[t] == 0 : !(row[t] > 0))
                        continue;
                    write_ref(bt, m->state_names, t, &st);
                    fmt_num(num, row[t]);
                    bad |= fprintf(f, "%s: %s : %s : %s %s\n", which ? "R" : "T", sa, ss, st,
                                   num) < 0;
                }
            }
        }
    }
    if (bad || ferror(f)) {
        mdpm__diag(ctx, "", 0, 0, "write error: %s", strerror(errno));
        return MDPM_ERR_IO;
    }
    return 0;
}

/* Copy names into the model, checking them as the reader would. */
static int copy_names(mdpm_ctx *ctx, mdpm_arena *a, mdpm__nametab *nt, const char *const *src,
                      uint32_t count, const char *what, char ***dst)
{
    if (!src)
        return 0;
    if (mdpm__nametab_alloc(a, nt, count))
        goto nomem;
    for (uint32_t i = 0; i < count; i++) {
        if (!src[i]) {
            mdpm__diag(ctx, "", 0, 0, "%s name %u is NULL", what, (unsigned)i);
            return MDPM_ERR_INVAL;
        }
        size_t len = strlen(src[i]);
        const char *why = mdpm__name_problem(src[i], len);
        if (why) {
            mdpm__diag(ctx, "", 0, 0, "%s name '%.*s' %s", what, SHOW, src[i], why);
            return MDPM_ERR_INVAL;
        }
        if (!(nt->names[i] = mdpm__arena_strndup(a, src[i], len)))
            goto nomem;
        long prev = mdpm__nametab_insert(nt, i);
        if (prev >= 0) {
            mdpm__diag(ctx, "", 0, 0, "duplicate %s name '%.*s' (%s %ld and %u)", what, SHOW,
                       src[i], what, prev, (unsigned)i);
            return MDPM_ERR_INVAL;
        }
    }
    *dst = nt->names;
    return 0;
nomem:
    mdpm__diag(ctx, "", 0, 0, "out of memory storing %s names", what);
    return MDPM_ERR_NOMEM;
}

static int build_model(mdpm_ctx *ctx, mdpm_arena *ar, mdpm_model *m, const double *P,
                       const double *R, const char *const *sn, const char *const *an)
{
    uint32_t n = m->n_states, na = m->n_actions;
    size_t pairs = (size_t)n * na, cells = pairs * n;
    double tol = 1e-5;
    model_priv *pv = m->priv_;
    m->P = mdpm__arena_array(ar, 2 * cells, sizeof(double));
    m->r = mdpm__arena_array(ar, pairs, sizeof(double));
    if (!m->P || !m->r) {
        mdpm__diag(ctx, "", 0, 0, "out of memory allocating the model tables (%.3g MiB)",
                   mdpm__table_bytes(n, na) / 1048576.0);
        return MDPM_ERR_NOMEM;
    }
    m->R = m->P + cells;
    for (size_t p = 0; p < pairs; p++) {
        double *row = m->P + p * n;
        for (uint32_t t = 0; t < n; t++) {
            double v = P[p * n + t];
            if (!(v >= 0 && v <= 1 + tol)) {
                mdpm__diag(ctx, "", 0, 0, "P(%u, %u, %u) = %g is not a probability",
                           (unsigned)(p / na), (unsigned)(p % na), (unsigned)t, v);
                return MDPM_ERR_INVAL;
            }
            row[t] = v + 0.0;
        }
        double sum = mdpm__row_sum(row, n);
        if (!(fabs(sum - 1.0) <= tol)) {
            mdpm__diag(ctx, "", 0, 0,
                       "row of state %u, action %u sums to %.9g (must be 1 within %g)",
                       (unsigned)(p / na), (unsigned)(p % na), sum, tol);
            return MDPM_ERR_INVAL;
        }
        mdpm__renormalize(row, n, sum);
    }
    for (size_t i = 0; R && i < cells; i++) {
        if (!isfinite(R[i])) {
            mdpm__diag(ctx, "", 0, 0, "R entry %zu is not finite", i);
            return MDPM_ERR_INVAL;
        }
        m->R[i] = R[i] + 0.0;
    }
    int rc = copy_names(ctx, ar, &pv->states, sn, n, "state", &m->state_names);
    if (!rc)
        rc = copy_names(ctx, ar, &pv->actions, an, na, "action", &m->action_names);
    if (rc)
        return rc;
    for (size_t p = 0; p < pairs; p++) {
        double acc = 0;
        for (uint32_t t = 0; t < n; t++)
            acc += m->P[p * n + t] * m->R[p * n + t];
        m->r[p] = acc;
    }
    /* P and R are one block, so this is FNV-1a of P's bytes then R's. */
    m->source_hash = mdpm_fnv1a64(m->P, 2 * cells * sizeof(double));
    return 0;
}

int mdpm_model_new(mdpm_ctx *ctx, uint32_t n_states, uint32_t n_actions, const double *P,
                   const double *R, const char *const *state_names,
                   const char *const *action_names, mdpm_model **out)
{
    if (!ctx)
        return MDPM_ERR_INVAL;
    mdpm__diag_clear(ctx);
    if (!out || !P || !n_states || !n_actions) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_model_new: NULL argument or zero count");
        return MDPM_ERR_INVAL;
    }
    *out = NULL;
    double need = mdpm__table_bytes(n_states, n_actions);
    if (need > mdpm__table_limit()) {
        mdpm__diag(ctx, "", 0, 0,
                   "%u states and %u actions need %.3g GiB of transition and reward tables; "
                   "the limit is 4 GiB",
                   (unsigned)n_states, (unsigned)n_actions, need / 1073741824.0);
        return MDPM_ERR_LIMIT;
    }
    mdpm_arena ar;
    mdpm_model *m;
    if (mdpm__model_begin(ctx, &ar, &m)) {
        mdpm__diag(ctx, "", 0, 0, "out of memory");
        return MDPM_ERR_NOMEM;
    }
    m->n_states = n_states;
    m->n_actions = n_actions;
    int rc = build_model(ctx, &ar, m, P, R, state_names, action_names);
    if (rc) {
        mdpm__arena_release(&ar);
        return rc;
    }
    mdpm__model_end(&ar, m);
    *out = m;
    return 0;
}

static long index_of(const mdpm_model *m, int action, const char *s)
{
    if (!m || !s)
        return -1;
    const model_priv *pv = m->priv_;
    uint32_t count = action ? m->n_actions : m->n_states;
    size_t len = strlen(s);
    if (mdpm__is_uint(s, len)) {
        uint64_t v = mdpm__uint(s, len);
        return v < count ? (long)v : -1;
    }
    return pv ? mdpm__nametab_find(action ? &pv->actions : &pv->states, s, len) : -1;
}

long mdpm_model_state_index(const mdpm_model *m, const char *s) { return index_of(m, 0, s); }
long mdpm_model_action_index(const mdpm_model *m, const char *s) { return index_of(m, 1, s); }
