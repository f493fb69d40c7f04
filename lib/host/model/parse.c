/* SPDX-License-Identifier: MIT */
/*
 * parse.c -- the Cassandra reader's plumbing, shared by the grammar
 * (model.c) and the observation part (pomdp.c): tokens, statement starts,
 * the error message, references to states, actions and observations,
 * numbers, R over wildcards.  It needs nothing of either, so that the
 * grammar calls pomdp.c and both call this, in one direction.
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

const char *const mdpm__pre_name[PRE_N] = {"discount:", "values:",       "states:",
                                          "actions:",  "observations:", "start"};

/* ---------------------------------------------------------------- tokens */


static int is_colon(const tok *t) { return t->len == 1 && t->s[0] == ':'; }
static int is_eof(const tok *t) { return t->len == 0; }
static int is_uint(const tok *t) { return mdpm__is_uint(t->s, t->len); }
int mdpm__is_num(const tok *t) { return t->len && mdpm__num_start((unsigned char)t->s[0]); }
#define is_num mdpm__is_num

static int is_keyword(const tok *t)
{
    static const char *const kw[] = {"discount", "values", "states", "actions", "observations",
                                     "start",    "T",      "R",      "O"};
    for (size_t i = 0; i < sizeof kw / sizeof kw[0]; i++)
        if (tok_is(t, kw[i]))
            return 1;
    return 0;
}

/* Name lists end at a statement. */
int mdpm__starts_statement(const tok *t, const mdpm__lexer *after)
{
    if (!is_keyword(t))
        return 0;
    mdpm__lexer l = *after;
    tok n1, n2;
    mdpm__lex_next(&l, &n1);
    if (is_colon(&n1))
        return 1;
    if (!tok_is(t, "start") || !(tok_is(&n1, "include") || tok_is(&n1, "exclude")))
        return 0;
    mdpm__lex_next(&l, &n2);
    return is_colon(&n2);
}
#define starts_statement mdpm__starts_statement

/* --------------------------------------------------------------- helpers */

int mdpm__fail(parser *ps, int code, const tok *at, const char *fmt, ...)
{
    /* Formatted here, escaped (and kept to one line) by mdpm__diag. */
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    mdpm__diag(ps->ctx, ps->file, at->line, at->col, "%s", msg);
    return code;
}

void mdpm__adv(parser *ps) { mdpm__lex_next(&ps->lx, &ps->t); }

static tok peek(const parser *ps)
{
    mdpm__lexer l = ps->lx;
    tok t;
    mdpm__lex_next(&l, &t);
    return t;
}

const char *mdpm__label(const parser *ps, int action, uint32_t i, char buf[SHOW + 8])
{
    char **names = action ? ps->m->action_names : ps->m->state_names;
    if (names)
        snprintf(buf, SHOW + 8, "%.*s", SHOW, names[i]);
    else
        snprintf(buf, SHOW + 8, "%u", (unsigned)i);
    return buf;
}
#define label mdpm__label

/* ------------------------------------------------------------ references */

int mdpm__parse_ref(parser *ps, int kind, const char *after, long *out)
{
    static const char *const whats[3] = {"state", "action", "observation"};
    const char *what = whats[kind], *an = kind == 0 ? "a" : "an";
    uint32_t count = kind == 0 ? ps->n : kind == 1 ? ps->na : ps->no;
    const mdpm__nametab *nt = kind == 0   ? &ps->pv->states
                              : kind == 1 ? &ps->pv->actions
                                          : &ps->obs;
    char fb[SHOW + 8], nb[SHOW + 24];
    tok *t = &ps->t;

    if (is_eof(t) || is_colon(t))
        return PERR(ps, t, "expected %s %s after %s, found %s", an, what, after, found(t, fb));
    if (tok_is(t, "*")) {
        *out = -1;
    } else if (is_uint(t)) {
        uint64_t v = mdpm__uint(t->s, t->len);
        if (v >= count)
            return PERR(ps, t, "%s index %s out of range 0..%u", what, found(t, fb),
                        (unsigned)(count - 1));
        *out = (long)v;
    } else if (is_num(t)) {
        return PERR(ps, t, "expected %s %s name, index or '*' after %s, found %s", an, what,
                    after, found(t, fb));
    } else {
        long i = mdpm__nametab_find(nt, t->s, t->len);
        if (i < 0) {
            if (starts_statement(t, &ps->lx))
                return PERR(ps, t, "expected %s %s after %s, found the statement %s", an, what,
                            after, found(t, fb));
            int rc = mdpm__name_text(ps->ctx, ps->file, t->line, t->col, t->s, t->len);
            if (rc)
                return rc;
            if (!nt->names)
                return PERR(ps, t, "unknown %s %s (%ss were declared as a count; use 0..%u)",
                            what, found(t, fb), what, (unsigned)(count - 1));
            mdpm__near nr;
            mdpm__near_init(&nr, t->s, t->len);
            for (uint32_t k = 0; k < count; k++)
                mdpm__near_try(&nr, nt->names[k], strlen(nt->names[k]));
            return PERR(ps, t, "unknown %s %s%s", what, found(t, fb), mdpm__near_text(&nr, nb));
        }
        *out = i;
    }
    adv(ps);
    return 0;
}

/* ---------------------------------------------------------------- values */

int mdpm__parse_value(parser *ps, int prob, const char *expect, double *v)
{
    tok *t = &ps->t, sign = {0};
    char fb[SHOW + 8];
    if (!is_num(t)) {
        if (mdpm__nonfinite_word(t->s, t->len))
            return PERR(ps, t, "non-finite number %s is not allowed", found(t, fb));
        return PERR(ps, t, "expected %s, found %s", expect, found(t, fb));
    }
    /* Cassandra's grammar reads a sign as a token of its own (`- 1.5`). */
    if (t->len == 1 && (t->s[0] == '-' || t->s[0] == '+')) {
        tok nx = peek(ps);
        if (nx.len && (mdpm__is_digit((unsigned char)nx.s[0]) || nx.s[0] == '.')) {
            sign = *t;
            adv(ps);
        }
    }
    int rc = mdpm__parse_number(ps->ctx, ps->file, t->line, t->col, t->s, t->len, v);
    if (rc)
        return rc;
    if (sign.len && sign.s[0] == '-')
        *v = -*v + 0.0;
    if (prob && (*v < 0 || *v > 1 + ps->tol))
        return PERR(ps, sign.len ? &sign : t, "probability '%s%.*s' is out of range [0, 1]",
                    sign.len ? (sign.s[0] == '-' ? "-" : "+") : "",
                    (int)(t->len > SHOW ? SHOW : t->len), t->s);
    adv(ps);
    return 0;
}
#define parse_value mdpm__parse_value

void mdpm__set_R(parser *ps, long a, long s, long t, double v)
{
    uint32_t n = ps->n, na = ps->na;
    uint32_t a0 = a < 0 ? 0 : (uint32_t)a, a1 = a < 0 ? na : (uint32_t)a + 1;
    uint32_t s0 = s < 0 ? 0 : (uint32_t)s, s1 = s < 0 ? n : (uint32_t)s + 1;
    uint32_t t0 = t < 0 ? 0 : (uint32_t)t, t1 = t < 0 ? n : (uint32_t)t + 1;
    for (uint32_t aa = a0; aa < a1; aa++)
        for (uint32_t ss = s0; ss < s1; ss++) {
            size_t c = ((size_t)ss * na + aa) * n;
            for (uint32_t tt = t0; tt < t1; tt++) {
                ps->m->R[c + tt] = v;
                if (ps->r_seq) /* a POMDP: later observation rewards override this */
                    ps->r_seq[c + tt] = ps->seq;
            }
        }
}

void mdpm__describe(char *buf, size_t cap, const char *head, const tok *const *parts, int k)
{
    int w = snprintf(buf, cap, "%s", head);
    for (int i = 0; i < k && w >= 0 && (size_t)w < cap; i++)
        w += snprintf(buf + w, cap - (size_t)w, "%s%.*s", i ? " : " : " ",
                      (int)(parts[i]->len > 24 ? 24 : parts[i]->len), parts[i]->s);
}
#define describe mdpm__describe

int mdpm__expect_colon(parser *ps, const char *after)
{
    char fb[SHOW + 8];
    if (!is_colon(&ps->t))
        return PERR(ps, &ps->t, "expected ':' after %s, found %s", after, found(&ps->t, fb));
    adv(ps);
    return 0;
}
#define expect_colon mdpm__expect_colon
