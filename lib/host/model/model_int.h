/* SPDX-License-Identifier: MIT */
/*
 * model_int.h -- what the Cassandra reader's files share (not installed),
 * each using only those listed after it:
 *   model.c        the MDP grammar and the parse entry points
 *   decl.c         the declarations (states:, actions:, observations:)
 *   pomdp.c        the observation part (mdpm_parse_opts.ignore_observations)
 *   parse.c        the parser's plumbing: tokens, references, numbers, errors
 *   model_build.c  models from arrays, the writer, lookups (no parser)
 * gen.c (the generators) builds through model_build.c.
 */
#ifndef MDPM_MODEL_INT_H
#define MDPM_MODEL_INT_H

#include "base/scan.h"

/* Dense tables (16 n^2 m bytes) plus per-pair bookkeeping (32 n m) must fit in this. */
#define MDPM__TABLE_LIMIT 4294967296.0

typedef struct mdpm__model_priv {
    mdpm_arena arena; /* owns the model, this struct and every array */
    mdpm__nametab states, actions;
    double *R_own;    /* a reader's R, allocated apart (mdpm__model_drop_R) */
    size_t R_bytes;
} mdpm__model_priv;

double mdpm__table_bytes(double n, double m);
double mdpm__table_limit(void);
/* Why `s` cannot be a name, or NULL. */
const char *mdpm__name_problem(const char *s, size_t len);
double mdpm__row_sum(const double *row, uint32_t n);
/* Divide by the sum unless it is within rounding noise of 1. */
void mdpm__renormalize(double *row, uint32_t n, double sum);
/* A model and its private part, carved from a fresh arena; model_end hands
 * the arena to the model. */
int mdpm__model_begin(mdpm_ctx *ctx, mdpm_arena *a, mdpm_model **m);
void mdpm__model_end(mdpm_arena *a, mdpm_model *m);
/* Release a reader's R (m->R = NULL); mdpm_model_free calls it too. */
void mdpm__model_drop_R(mdpm_ctx *ctx, mdpm_model *m);

/* ------------------------------------------------ the parser (parse.c) */

enum { PRE_DISCOUNT, PRE_VALUES, PRE_STATES, PRE_ACTIONS, PRE_OBS, PRE_START, PRE_N };

/* One observation-dependent reward (POMDP `R:` with a given observation):
 * a, s, t are -1 for a wildcard; seq orders it among the R statements. */
typedef struct mdpm__obs_reward {
    int32_t a, s, t, o;
    uint32_t seq;
    double v;
} mdpm__obs_reward;

typedef struct mdpm__parser {
    mdpm_ctx *ctx;
    const char *file;
    mdpm__lexer lx; /* positioned just after t */
    mdpm__tok t;    /* the current token */
    double tol;
    mdpm_arena *ma; /* the model's arena */
    mdpm_arena tmp; /* bookkeeping, released when the parse ends */
    mdpm_model *m;
    mdpm__model_priv *pv;
    uint32_t n, na, no;         /* 0 until declared */
    char ntext[40], natext[40]; /* the counts as written, for limit messages */
    mdpm__tok pre[PRE_N];       /* first token of each preamble line (len 0: none yet) */
    int body;                   /* a T:, O: or R: line has been seen */
    unsigned char *touched;     /* per pair p: some T line set this row */
    unsigned *last_line, *last_col; /* per pair p: the last T token that did */
    long row_s;                 /* start state of the row being read (-1: all) */

    /* POMDP part (pomdp.c), with ignore_observations */
    int pomdp_ok;               /* the option: observations may be declared */
    mdpm__nametab obs;          /* observation names (tmp arena) */
    double *O;                  /* O[(a n + t) no + o] = O(a, t, o) */
    unsigned char *o_touched;   /* per (a, t): some O line set this row */
    unsigned *o_line, *o_col;   /* per (a, t): the last O token that did */
    uint32_t *r_seq;            /* per cell p n + t: the R statement that last set it */
    uint32_t seq;               /* R statements so far */
    mdpm__obs_reward *rec;      /* observation-dependent rewards, in file order */
    size_t n_rec, cap_rec;
} mdpm__parser;

int mdpm__fail(mdpm__parser *ps, int code, const mdpm__tok *at, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
#define PERR(ps, at, ...) mdpm__fail((ps), MDPM_ERR_PARSE, (at), __VA_ARGS__)

void mdpm__adv(mdpm__parser *ps);
int mdpm__expect_colon(mdpm__parser *ps, const char *after);
/* A state (kind 0), action (1) or observation (2) at the current token:
 * '*' (-1), an index or a declared name; `after` names what precedes it. */
int mdpm__parse_ref(mdpm__parser *ps, int kind, const char *after, long *out);
/* A number at the current token (a sign may be a token of its own). */
int mdpm__parse_value(mdpm__parser *ps, int prob, const char *expect, double *v);
int mdpm__is_num(const mdpm__tok *t);
/* Does t begin a statement (a keyword then ':', or 'start include :')? */
int mdpm__starts_statement(const mdpm__tok *t, const mdpm__lexer *after);
/* "T: a0 : s1" from the tokens as written, for messages. */
void mdpm__describe(char *buf, size_t cap, const char *head, const mdpm__tok *const *parts,
                    int k);
/* Set R(a, s, t) = v over wildcards (-1), remembering the statement. */
void mdpm__set_R(mdpm__parser *ps, long a, long s, long t, double v);
/* A state or action as written, or its index when unnamed. */
const char *mdpm__label(const mdpm__parser *ps, int action, uint32_t i, char buf[MDPM__SHOW + 8]);

/* decl.c: `states:` / `actions:` / `observations:` (kind 0, 1, 2)
 * with the current token just after the ':'; allocates the tables once
 * the counts are known. */
int mdpm__parse_decl(mdpm__parser *ps, int kind, const mdpm__tok *kw);
extern const char *const mdpm__pre_name[PRE_N]; /* "states:", ... for messages */

/* pomdp.c */
int mdpm__obs_alloc(mdpm__parser *ps, const mdpm__tok *at);
int mdpm__parse_O(mdpm__parser *ps);
/* The observation forms of R: (after `R: a : s`, or `R: a : s : t`). */
int mdpm__parse_R_obs(mdpm__parser *ps, long a, long s, long t, const mdpm__tok *kw,
                      const char *desc);
/* After the last token: O rows complete and summing to 1, rewards folded. */
int mdpm__obs_finish(mdpm__parser *ps);

#endif
