/* SPDX-License-Identifier: MIT */
/*
 * decl.c -- the preamble's declarations: `states:`, `actions:` and
 * `observations:` (mdpm__parse_decl), their limits, and the model's tables
 * allocated once the counts are known.  The grammar (model.c) calls it;
 * it calls the plumbing (parse.c) and the observation part (pomdp.c).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model/model_int.h"

typedef mdpm__tok tok;
typedef mdpm__parser parser;
#define SHOW MDPM__SHOW
#define found mdpm__found
#define adv mdpm__adv
#define is_num mdpm__is_num
#define starts_statement mdpm__starts_statement
static int is_eof(const tok *t) { return t->len == 0; }
static int is_colon(const tok *t) { return t->len == 1 && t->s[0] == ':'; }
static int is_uint(const tok *t) { return mdpm__is_uint(t->s, t->len); }

/* ------------------------------------------------- declarations */


static int check_limit(parser *ps, const tok *at, uint64_t n, uint64_t na)
{
    double need = mdpm__table_bytes((double)(n ? n : 1), (double)(na ? na : 1));
    if (need <= mdpm__table_limit())
        return 0;
    if (n && na)
        return mdpm__fail(ps, MDPM_ERR_LIMIT, at,
                          "%s states and %s actions need %.3g GiB of transition and reward "
                          "tables; the limit is 4 GiB",
                          ps->ntext, ps->natext, need / 1073741824.0);
    return mdpm__fail(ps, MDPM_ERR_LIMIT, at,
                      "%s %s need %.3g GiB of transition and reward tables even with one %s; "
                      "the limit is 4 GiB",
                      n ? ps->ntext : ps->natext, n ? "states" : "actions", need / 1073741824.0,
                      n ? "action" : "state");
}

static int alloc_tables(parser *ps, const tok *at)
{
    mdpm_model *m = ps->m;
    size_t pairs = (size_t)ps->n * ps->na, cells = pairs * ps->n;
    m->n_states = ps->n;
    m->n_actions = ps->na;
    /* R apart from the arena: drop_reward_table releases it once r is known */
    m->P = mdpm__arena_array(ps->ma, cells, sizeof(double));
    size_t rb = mdpm__mul(cells, sizeof(double));
    m->R = rb ? mdpm__alloc(ps->ctx, rb) : NULL;
    if (m->R) {
        memset(m->R, 0, rb);
        ps->pv->R_own = m->R, ps->pv->R_bytes = rb;
    }
    m->r = mdpm__arena_array(ps->ma, pairs, sizeof(double));
    ps->touched = mdpm__arena_alloc(&ps->tmp, pairs);
    ps->last_line = mdpm__arena_array(&ps->tmp, pairs, sizeof(unsigned));
    ps->last_col = mdpm__arena_array(&ps->tmp, pairs, sizeof(unsigned));
    if (!m->P || !m->R || !m->r || !ps->touched || !ps->last_line || !ps->last_col)
        return mdpm__fail(ps, MDPM_ERR_NOMEM, at,
                          "out of memory allocating the transition and reward tables (%.3g MiB)",
                          mdpm__table_bytes(ps->n, ps->na) / 1048576.0);
    return 0;
}

/* `states:` / `actions:` / `observations:` (kind 0, 1, 2) with the current
 * token just after the ':'. */
int mdpm__parse_decl(parser *ps, int kind, const tok *kw)
{
    static const char *const whats[3] = {"state", "action", "observation"};
    static const int pre[3] = {PRE_STATES, PRE_ACTIONS, PRE_OBS};
    const char *what = whats[kind];
    char fb[SHOW + 8], otext[40];
    tok t = ps->t;
    uint64_t count;
    char *text = kind == 0 ? ps->ntext : kind == 1 ? ps->natext : otext;
    mdpm__nametab *nt = kind == 0 ? &ps->pv->states : kind == 1 ? &ps->pv->actions : &ps->obs;
    mdpm_arena *ar = kind == 2 ? &ps->tmp : ps->ma;

    if (is_eof(&t) || starts_statement(&t, &ps->lx))
        return PERR(ps, &t, "expected a count or a list of %s names after '%s', found %s", what,
                    mdpm__pre_name[pre[kind]], found(&t, fb));
    if (is_uint(&t)) {
        count = mdpm__uint(t.s, t.len);
        if (count == 0)
            return PERR(ps, &t, "there must be at least one %s", what);
        snprintf(text, sizeof otext, "%.*s%s", (int)(t.len > 30 ? 30 : t.len), t.s,
                 t.len > 30 ? "..." : "");
    } else if (is_num(&t)) {
        return PERR(ps, &t, "a %s count must be plain decimal digits, found %s", what,
                    found(&t, fb));
    } else {
        /* A name list: count it first, so that the limit is checked before
         * anything is allocated, then read it. */
        mdpm__lexer l = ps->lx;
        tok u = t;
        count = 0;
        while (!is_eof(&u) && !starts_statement(&u, &l)) {
            count++;
            mdpm__lex_next(&l, &u);
        }
        snprintf(text, sizeof otext, "%llu", (unsigned long long)count);
    }
    const tok *at = is_uint(&t) ? &t : kw;
    int rc = kind == 2 ? (count > UINT32_MAX / 2
                              ? mdpm__fail(ps, MDPM_ERR_LIMIT, at, "%s observations are too many",
                                           otext)
                              : 0)
                       : check_limit(ps, at, kind ? ps->n : count, kind ? count : ps->na);
    if (rc)
        return rc;
    if (kind == 0)
        ps->n = (uint32_t)count;
    else if (kind == 1)
        ps->na = (uint32_t)count;
    else
        ps->no = (uint32_t)count;

    if (is_uint(&t)) {
        adv(ps);
    } else {
        if (mdpm__nametab_alloc(ar, nt, (uint32_t)count))
            return mdpm__fail(ps, MDPM_ERR_NOMEM, kw, "out of memory storing %s names", what);
        for (uint32_t i = 0; i < count; i++, adv(ps)) {
            tok *u = &ps->t;
            if (is_colon(u))
                return PERR(ps, u, "unexpected ':' in the list of %s names", what);
            if ((rc = mdpm__name_text(ps->ctx, ps->file, u->line, u->col, u->s, u->len)))
                return rc;
            const char *why = mdpm__name_problem(u->s, u->len);
            if (why)
                return PERR(ps, u, "%s name %s %s", what, found(u, fb), why);
            nt->names[i] = mdpm__arena_strndup(ar, u->s, u->len);
            if (!nt->names[i])
                return mdpm__fail(ps, MDPM_ERR_NOMEM, u, "out of memory storing %s names", what);
            long prev = mdpm__nametab_insert(nt, i);
            if (prev >= 0)
                return PERR(ps, u, "duplicate %s name %s (also %s %ld)", what, found(u, fb),
                            what, prev);
        }
        if (kind == 1)
            ps->m->action_names = nt->names;
        else if (kind == 0)
            ps->m->state_names = nt->names;
    }
    if (kind < 2 && ps->n && ps->na && (rc = alloc_tables(ps, at)))
        return rc;
    if (ps->n && ps->na && ps->no && !ps->O)
        return mdpm__obs_alloc(ps, at);
    return 0;
}
