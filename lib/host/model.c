/*
 * model.c -- Cassandra's POMDP file format in MDP mode: the reader, the
 * writer, and models built from arrays.  formats/cassandra-mdp.md is the
 * contract; every rule below is stated there.
 *
 * The reader is a hand-written LL(2) parser over an in-memory text.  It
 * checks every size before allocating, reports every error with file, line
 * and byte column, and keeps no state outside the parser struct.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"


/* Dense tables (16 n^2 m bytes) plus per-pair bookkeeping (32 n m) must fit in this. */
#define TABLE_LIMIT 4294967296.0
#define SHOW 60 /* bytes of a token quoted in a message */

/* ------------------------------------------------------------ numbers */

static int is_digit(int c) { return c >= '0' && c <= '9'; }
static int num_start(int c) { return is_digit(c) || c == '.' || c == '+' || c == '-'; }

static int word_ci(const char *s, size_t len, const char *w)
{
    size_t n = strlen(w);
    if (len < n)
        return 0;
    for (size_t i = 0; i < n; i++)
        if ((s[i] | 0x20) != w[i])
            return 0;
    return 1;
}

/* inf, infinity, nan with optional sign: named in messages as non-finite. */
static int nonfinite_word(const char *s, size_t len)
{
    if (len && (s[0] == '+' || s[0] == '-'))
        s++, len--;
    return (len == 3 && (word_ci(s, len, "inf") || word_ci(s, len, "nan"))) ||
           (len == 8 && word_ci(s, len, "infinity"));
}

/*
 * Decimal numbers only: [+-] (digits [. digits] | . digits) [e [+-] digits].
 * The syntax is checked here, strtod does the rounding; hex floats, inf and
 * nan are refused on purpose.
 */
int mdpm__parse_number(mdpm_ctx *ctx, const char *file, unsigned line, unsigned col,
                       const char *s, size_t len, double *v)
{
    int shown = (int)(len > SHOW ? SHOW : len);
    size_t i = 0, digits = 0;
    if (i < len && (s[i] == '+' || s[i] == '-'))
        i++;
    while (i < len && is_digit(s[i]))
        i++, digits++;
    if (i < len && s[i] == '.')
        for (i++; i < len && is_digit(s[i]); i++)
            digits++;
    if (digits && i < len && (s[i] == 'e' || s[i] == 'E')) {
        size_t j = i + 1;
        if (j < len && (s[j] == '+' || s[j] == '-'))
            j++;
        if (j < len && is_digit(s[j])) {
            while (j < len && is_digit(s[j]))
                j++;
            i = j;
        }
    }
    if (!digits || i != len) {
        if (nonfinite_word(s, len))
            mdpm__diag(ctx, file, line, col, "non-finite number '%.*s' is not allowed", shown, s);
        else
            mdpm__diag(ctx, file, line, col, "malformed number '%.*s'", shown, s);
        return MDPM_ERR_PARSE;
    }
    char small[128], *buf = small;
    if (len >= sizeof small) {
        buf = mdpm__alloc(ctx, len + 1);
        if (!buf) {
            mdpm__diag(ctx, file, line, col, "out of memory reading a %zu-byte number", len);
            return MDPM_ERR_NOMEM;
        }
    }
    memcpy(buf, s, len);
    buf[len] = 0;
    char *end;
    double x = strtod(buf, &end);
    int whole = end == buf + len; /* false only under a non-"C" LC_NUMERIC */
    if (buf != small)
        mdpm__free(ctx, buf, len + 1);
    if (!whole) {
        mdpm__diag(ctx, file, line, col, "malformed number '%.*s'", shown, s);
        return MDPM_ERR_PARSE;
    }
    if (!isfinite(x)) {
        mdpm__diag(ctx, file, line, col, "number '%.*s' is out of range (not finite)", shown, s);
        return MDPM_ERR_PARSE;
    }
    *v = x + 0.0; /* -0 becomes +0 so that written files read back bit for bit */
    return 0;
}

/* --------------------------------------------------------------- files */

int mdpm__read_text(mdpm_ctx *ctx, const char *path, char **buf, size_t *len, size_t *cap)
{
    int is_stdin = strcmp(path, "-") == 0;
    const char *shown = is_stdin ? "<stdin>" : path;
    FILE *f = is_stdin ? stdin : fopen(path, "rb");
    *buf = NULL;
    *len = *cap = 0;
    if (!f) {
        mdpm__diag(ctx, shown, 0, 0, "cannot open: %s", strerror(errno));
        return MDPM_ERR_IO;
    }
    size_t n = 0, c = 65536;
    char *b = mdpm__alloc(ctx, c);
    int rc = 0;
    while (b) {
        n += fread(b + n, 1, c - n, f);
        if (n < c)
            break;
        size_t c2 = c * 2;
        char *b2 = c2 > c ? mdpm__alloc(ctx, c2) : NULL;
        if (b2)
            memcpy(b2, b, n);
        mdpm__free(ctx, b, c);
        b = b2;
        c = c2;
    }
    if (!b) {
        mdpm__diag(ctx, shown, 0, 0, "out of memory reading the file (%zu bytes so far)", n);
        rc = MDPM_ERR_NOMEM;
    } else if (ferror(f)) {
        mdpm__diag(ctx, shown, 0, 0, "read error: %s", strerror(errno));
        mdpm__free(ctx, b, c);
        rc = MDPM_ERR_IO;
    }
    if (!is_stdin)
        fclose(f);
    if (rc)
        return rc;
    *buf = b;
    *len = n;
    *cap = c;
    return 0;
}

/* --------------------------------------------------------------- names */

/* Open-addressing table of names: slot holds index + 1, 0 is empty. */
typedef struct nametab {
    char **names;
    uint32_t *slot;
    size_t mask;
    uint32_t count;
} nametab;

typedef struct model_priv {
    mdpm_arena arena; /* owns the model, this struct and every array */
    nametab states, actions;
} model_priv;

static int nametab_alloc(mdpm_arena *a, nametab *nt, uint32_t count)
{
    size_t cap = 8;
    while (cap < 2 * (size_t)count)
        cap <<= 1;
    nt->names = mdpm_arena_array(a, count, sizeof *nt->names);
    nt->slot = mdpm_arena_array(a, cap, sizeof *nt->slot);
    nt->mask = cap - 1;
    nt->count = count;
    return nt->names && nt->slot ? 0 : MDPM_ERR_NOMEM;
}

static long nametab_find(const nametab *nt, const char *s, size_t len)
{
    if (!nt->slot)
        return -1;
    for (size_t h = (size_t)mdpm_fnv1a64(s, len) & nt->mask;; h = (h + 1) & nt->mask) {
        uint32_t k = nt->slot[h];
        if (!k)
            return -1;
        const char *n = nt->names[k - 1];
        if (strlen(n) == len && memcmp(n, s, len) == 0)
            return (long)(k - 1);
    }
}

/* Insert names[idx]; returns the earlier index of the same name, or -1. */
static long nametab_insert(nametab *nt, uint32_t idx)
{
    const char *s = nt->names[idx];
    size_t len = strlen(s);
    size_t h = (size_t)mdpm_fnv1a64(s, len) & nt->mask;
    for (; nt->slot[h]; h = (h + 1) & nt->mask)
        if (strcmp(nt->names[nt->slot[h] - 1], s) == 0)
            return (long)(nt->slot[h] - 1);
    nt->slot[h] = idx + 1;
    return -1;
}

/* Why `s` cannot be a name, or NULL.  Tokens never hold whitespace, ':' or
 * '#'; names handed to mdpm_model_new are checked for them here. */
static const char *name_problem(const char *s, size_t len)
{
    if (len == 0)
        return "is empty";
    if (num_start((unsigned char)s[0]))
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
    return NULL;
}

/* ------------------------------------------------------------- lexer */

typedef struct tok {
    const char *s;
    size_t len; /* 0 only at the end of input */
    unsigned line, col;
} tok;

typedef struct lexer {
    const char *p, *end;
    unsigned line, col;
} lexer;

static int is_ws(int c) { return c == ' ' || (c >= '\t' && c <= '\r'); }

static unsigned add_sat(unsigned a, size_t b) { return b > UINT_MAX - a ? UINT_MAX : a + (unsigned)b; }

static void lex_next(lexer *lx, tok *t)
{
    while (lx->p < lx->end) {
        char c = *lx->p;
        if (c == '\n') {
            lx->p++;
            lx->line = add_sat(lx->line, 1);
            lx->col = 1;
        } else if (is_ws((unsigned char)c)) {
            lx->p++;
            lx->col = add_sat(lx->col, 1);
        } else if (c == '#') {
            const char *q = memchr(lx->p, '\n', (size_t)(lx->end - lx->p));
            if (!q)
                q = lx->end;
            lx->col = add_sat(lx->col, (size_t)(q - lx->p));
            lx->p = q;
        } else
            break;
    }
    t->s = lx->p;
    t->line = lx->line;
    t->col = lx->col;
    const char *q = lx->p;
    if (q < lx->end && *q == ':')
        q++;
    else
        while (q < lx->end && !is_ws((unsigned char)*q) && *q != ':' && *q != '#')
            q++;
    t->len = (size_t)(q - lx->p);
    lx->col = add_sat(lx->col, t->len);
    lx->p = q;
}

static int tok_is(const tok *t, const char *w)
{
    size_t n = strlen(w);
    return t->len == n && memcmp(t->s, w, n) == 0;
}

static int is_colon(const tok *t) { return t->len == 1 && t->s[0] == ':'; }
static int is_eof(const tok *t) { return t->len == 0; }
static int is_num(const tok *t) { return t->len && num_start((unsigned char)t->s[0]); }

static int is_uint(const tok *t)
{
    if (!t->len)
        return 0;
    for (size_t i = 0; i < t->len; i++)
        if (!is_digit(t->s[i]))
            return 0;
    return 1;
}

/* Plain decimal digits, saturating at UINT64_MAX. */
static uint64_t tok_uint(const tok *t)
{
    uint64_t v = 0;
    for (size_t i = 0; i < t->len; i++) {
        unsigned d = (unsigned)(t->s[i] - '0');
        if (v > (UINT64_MAX - d) / 10)
            return UINT64_MAX;
        v = v * 10 + d;
    }
    return v;
}

static int is_keyword(const tok *t)
{
    static const char *const kw[] = {"discount", "values", "states", "actions", "observations",
                                     "start",    "T",      "R",      "O"};
    for (size_t i = 0; i < sizeof kw / sizeof kw[0]; i++)
        if (tok_is(t, kw[i]))
            return 1;
    return 0;
}

/* Does `t` (followed by the text in `after`) begin a statement: a keyword
 * then ':', or 'start include :' / 'start exclude :'?  Name lists end here. */
static int starts_statement(const tok *t, const lexer *after)
{
    if (!is_keyword(t))
        return 0;
    lexer l = *after;
    tok n1, n2;
    lex_next(&l, &n1);
    if (is_colon(&n1))
        return 1;
    if (!tok_is(t, "start") || !(tok_is(&n1, "include") || tok_is(&n1, "exclude")))
        return 0;
    lex_next(&l, &n2);
    return is_colon(&n2);
}

/* ------------------------------------------------------------- parser */

enum { PRE_DISCOUNT, PRE_VALUES, PRE_STATES, PRE_ACTIONS, PRE_START, PRE_N };
static const char *const pre_name[PRE_N] = {"discount:", "values:", "states:", "actions:",
                                            "start"};

typedef struct parser {
    mdpm_ctx *ctx;
    const char *file;
    lexer lx; /* positioned just after t */
    tok t;    /* the current token */
    double tol;
    mdpm_arena *ma; /* the model's arena */
    mdpm_arena tmp; /* bookkeeping, released when the parse ends */
    mdpm_model *m;
    model_priv *pv;
    uint32_t n, na;          /* 0 until declared */
    char ntext[40], natext[40]; /* the counts as written, for limit messages */
    tok pre[PRE_N];          /* first token of each preamble line (len 0: none yet) */
    int body;                /* a T: or R: line has been seen */
    unsigned char *touched;  /* per pair p: some T line set this row */
    unsigned *last_line, *last_col; /* per pair p: the last T token that did */
    long row_s;              /* start state of the row being read (-1: all) */
} parser;

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static int fail(parser *ps, int code, const tok *at, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    mdpm__diag(ps->ctx, ps->file, at->line, at->col, "%s", msg);
    return code;
}

#define PERR(ps, at, ...) fail((ps), MDPM_ERR_PARSE, (at), __VA_ARGS__)

/* "'text'" (shortened) or "end of input", for "found ..." in messages. */
static const char *found(const tok *t, char buf[SHOW + 8])
{
    if (is_eof(t))
        return "end of input";
    snprintf(buf, SHOW + 8, "'%.*s%s'", (int)(t->len > SHOW ? SHOW : t->len), t->s,
             t->len > SHOW ? "..." : "");
    return buf;
}

static void adv(parser *ps) { lex_next(&ps->lx, &ps->t); }

static tok peek(const parser *ps)
{
    lexer l = ps->lx;
    tok t;
    lex_next(&l, &t);
    return t;
}

/* A state or action as written, or its index when unnamed, for messages. */
static const char *label(const parser *ps, int action, uint32_t i, char buf[SHOW + 8])
{
    char **names = action ? ps->m->action_names : ps->m->state_names;
    if (names)
        snprintf(buf, SHOW + 8, "%.*s", SHOW, names[i]);
    else
        snprintf(buf, SHOW + 8, "%u", (unsigned)i);
    return buf;
}

static double table_bytes(double n, double m) { return 16.0 * n * n * m + 32.0 * n * m; }

static double table_limit(void)
{
    return (double)SIZE_MAX < TABLE_LIMIT ? (double)SIZE_MAX : TABLE_LIMIT;
}

static int check_limit(parser *ps, const tok *at, uint64_t n, uint64_t na)
{
    double need = table_bytes((double)(n ? n : 1), (double)(na ? na : 1));
    if (need <= table_limit())
        return 0;
    if (n && na)
        return fail(ps, MDPM_ERR_LIMIT, at,
                    "%s states and %s actions need %.3g GiB of transition and reward tables; "
                    "the limit is 4 GiB",
                    ps->ntext, ps->natext, need / 1073741824.0);
    return fail(ps, MDPM_ERR_LIMIT, at,
                "%s %s need %.3g GiB of transition and reward tables even with one %s; the "
                "limit is 4 GiB",
                n ? ps->ntext : ps->natext, n ? "states" : "actions", need / 1073741824.0,
                n ? "action" : "state");
}

static int alloc_tables(parser *ps, const tok *at)
{
    mdpm_model *m = ps->m;
    size_t pairs = (size_t)ps->n * ps->na, cells = pairs * ps->n;
    m->n_states = ps->n;
    m->n_actions = ps->na;
    m->P = mdpm_arena_array(ps->ma, 2 * cells, sizeof(double));
    m->R = m->P ? m->P + cells : NULL;
    m->r = mdpm_arena_array(ps->ma, pairs, sizeof(double));
    ps->touched = mdpm_arena_alloc(&ps->tmp, pairs);
    ps->last_line = mdpm_arena_array(&ps->tmp, pairs, sizeof(unsigned));
    ps->last_col = mdpm_arena_array(&ps->tmp, pairs, sizeof(unsigned));
    if (!m->P || !m->r || !ps->touched || !ps->last_line || !ps->last_col)
        return fail(ps, MDPM_ERR_NOMEM, at,
                    "out of memory allocating the transition and reward tables (%.3g MiB)",
                    table_bytes(ps->n, ps->na) / 1048576.0);
    return 0;
}

/* `states:` / `actions:` with the current token just after the ':'. */
static int parse_decl(parser *ps, int action, const tok *kw)
{
    const char *what = action ? "action" : "state";
    char fb[SHOW + 8];
    tok t = ps->t;
    uint64_t count;
    char *text = action ? ps->natext : ps->ntext;
    nametab *nt = action ? &ps->pv->actions : &ps->pv->states;

    if (is_eof(&t) || starts_statement(&t, &ps->lx))
        return PERR(ps, &t, "expected a count or a list of %s names after '%s', found %s", what,
                    pre_name[action ? PRE_ACTIONS : PRE_STATES], found(&t, fb));
    if (is_uint(&t)) {
        count = tok_uint(&t);
        if (count == 0)
            return PERR(ps, &t, "there must be at least one %s", what);
        snprintf(text, sizeof ps->ntext, "%.*s%s", (int)(t.len > 30 ? 30 : t.len), t.s,
                 t.len > 30 ? "..." : "");
    } else if (is_num(&t)) {
        return PERR(ps, &t, "a %s count must be plain decimal digits, found %s", what,
                    found(&t, fb));
    } else {
        /* A name list: count it first, so that the limit is checked before
         * anything is allocated, then read it. */
        lexer l = ps->lx;
        tok u = t;
        count = 0;
        while (!is_eof(&u) && !starts_statement(&u, &l)) {
            count++;
            lex_next(&l, &u);
        }
        snprintf(text, sizeof ps->ntext, "%llu", (unsigned long long)count);
    }
    int rc = check_limit(ps, is_uint(&t) ? &t : kw, action ? ps->n : count,
                         action ? count : ps->na);
    if (rc)
        return rc;
    if (action)
        ps->na = (uint32_t)count;
    else
        ps->n = (uint32_t)count;

    if (is_uint(&t)) {
        adv(ps);
    } else {
        if (nametab_alloc(ps->ma, nt, (uint32_t)count))
            return fail(ps, MDPM_ERR_NOMEM, kw, "out of memory storing %s names", what);
        for (uint32_t i = 0; i < count; i++, adv(ps)) {
            tok *u = &ps->t;
            if (is_colon(u))
                return PERR(ps, u, "unexpected ':' in the list of %s names", what);
            const char *why = name_problem(u->s, u->len);
            if (why)
                return PERR(ps, u, "%s name %s %s", what, found(u, fb), why);
            nt->names[i] = mdpm_arena_strndup(ps->ma, u->s, u->len);
            if (!nt->names[i])
                return fail(ps, MDPM_ERR_NOMEM, u, "out of memory storing %s names", what);
            long prev = nametab_insert(nt, i);
            if (prev >= 0)
                return PERR(ps, u, "duplicate %s name %s (also %s %ld)", what, found(u, fb),
                            what, prev);
        }
        if (action)
            ps->m->action_names = nt->names;
        else
            ps->m->state_names = nt->names;
    }
    if (ps->n && ps->na)
        return alloc_tables(ps, is_uint(&t) ? &t : kw);
    return 0;
}

/*
 * A state or action reference at the current token: '*' (-1), a 0-based
 * index, or a declared name.  `after` names what precedes it, for messages.
 */
static int parse_ref(parser *ps, int action, const char *after, long *out)
{
    const char *what = action ? "action" : "state";
    uint32_t count = action ? ps->na : ps->n;
    const nametab *nt = action ? &ps->pv->actions : &ps->pv->states;
    char fb[SHOW + 8];
    tok *t = &ps->t;

    if (is_eof(t) || is_colon(t))
        return PERR(ps, t, "expected %s %s after %s, found %s", action ? "an" : "a", what, after,
                    found(t, fb));
    if (tok_is(t, "*")) {
        *out = -1;
    } else if (is_uint(t)) {
        uint64_t v = tok_uint(t);
        if (v >= count)
            return PERR(ps, t, "%s index %s out of range 0..%u", what, found(t, fb),
                        (unsigned)(count - 1));
        *out = (long)v;
    } else if (is_num(t)) {
        return PERR(ps, t, "expected %s name, index or '*' after %s, found %s",
                    action ? "an action" : "a state", after, found(t, fb));
    } else {
        long i = nametab_find(nt, t->s, t->len);
        if (i < 0) {
            if (starts_statement(t, &ps->lx))
                return PERR(ps, t, "expected %s %s after %s, found the statement %s",
                            action ? "an" : "a", what, after, found(t, fb));
            if (!nt->names)
                return PERR(ps, t, "unknown %s %s (%ss were declared as a count; use 0..%u)",
                            what, found(t, fb), what, (unsigned)(count - 1));
            return PERR(ps, t, "unknown %s %s", what, found(t, fb));
        }
        *out = i;
    }
    adv(ps);
    return 0;
}

/* A number at the current token; `expect` describes it for messages. */
static int parse_value(parser *ps, int prob, const char *expect, double *v)
{
    tok *t = &ps->t;
    char fb[SHOW + 8];
    if (!is_num(t)) {
        if (nonfinite_word(t->s, t->len))
            return PERR(ps, t, "non-finite number %s is not allowed", found(t, fb));
        return PERR(ps, t, "expected %s, found %s", expect, found(t, fb));
    }
    int rc = mdpm__parse_number(ps->ctx, ps->file, t->line, t->col, t->s, t->len, v);
    if (rc)
        return rc;
    if (prob && (*v < 0 || *v > 1 + ps->tol))
        return PERR(ps, t, "probability %s is out of range [0, 1]", found(t, fb));
    adv(ps);
    return 0;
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

static void set_R(parser *ps, long a, long s, long t, double v)
{
    uint32_t n = ps->n, na = ps->na;
    uint32_t a0 = a < 0 ? 0 : (uint32_t)a, a1 = a < 0 ? na : (uint32_t)a + 1;
    uint32_t s0 = s < 0 ? 0 : (uint32_t)s, s1 = s < 0 ? n : (uint32_t)s + 1;
    for (uint32_t aa = a0; aa < a1; aa++)
        for (uint32_t ss = s0; ss < s1; ss++) {
            double *row = ps->m->R + ((size_t)ss * na + aa) * n;
            if (t < 0)
                for (uint32_t tt = 0; tt < n; tt++)
                    row[tt] = v;
            else
                row[t] = v;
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
    set_R(ps, a, ps->row_s, (long)k, v);
}
static void put_R_mat(parser *ps, long a, size_t k, double v, const tok *kw)
{
    (void)kw;
    set_R(ps, a, (long)(k / ps->n), (long)(k % ps->n), v);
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
        if (!is_num(t) && !nonfinite_word(t->s, t->len))
            return PERR(ps, t, "expected %zu %s for %s, found %zu before %s", count,
                        prob ? "probabilities" : "values", desc, k, found(t, fb));
        int rc = parse_value(ps, prob, "", &v);
        if (rc)
            return rc;
        put(ps, a, k, v, kw);
    }
    return 0;
}

/* "T: a0 : s1" from the tokens as written, for messages. */
static void describe(char *buf, size_t cap, const char *head, const tok *const *parts, int k)
{
    int w = snprintf(buf, cap, "%s", head);
    for (int i = 0; i < k && w >= 0 && (size_t)w < cap; i++)
        w += snprintf(buf + w, cap - (size_t)w, "%s%.*s", i ? " : " : " ",
                      (int)(parts[i]->len > 24 ? 24 : parts[i]->len), parts[i]->s);
}

static int expect_colon(parser *ps, const char *after)
{
    char fb[SHOW + 8];
    if (!is_colon(&ps->t))
        return PERR(ps, &ps->t, "expected ':' after %s, found %s", after, found(&ps->t, fb));
    adv(ps);
    return 0;
}

/* T: and R: need the whole preamble's counts. */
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
    if ((rc = parse_ref(ps, 1, "'T:'", &a)))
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
    if ((rc = parse_ref(ps, 0, "'T: a :'", &s)))
        return rc;
    if (!is_colon(&ps->t)) { /* T: a : s  followed by a row */
        describe(desc, sizeof desc, "row of T:", parts, 2);
        if (tok_is(&ps->t, "uniform")) {
            set_T(ps, a, s, -1, 1.0 / (double)n, &kw);
            adv(ps);
            return 0;
        }
        ps->row_s = s;
        return parse_values(ps, 1, n, desc, put_T_row, a, &kw);
    }
    adv(ps);
    tt = ps->t;
    if ((rc = parse_ref(ps, 0, "'T: a : s :'", &t)))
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
    ta = ps->t;
    if ((rc = parse_ref(ps, 1, "'R:'", &a)))
        return rc;
    if (!is_colon(&ps->t)) {
        describe(desc, sizeof desc, "matrix of R:", parts, 1);
        return parse_values(ps, 0, n * n, desc, put_R_mat, a, &kw);
    }
    adv(ps);
    ts = ps->t;
    if ((rc = parse_ref(ps, 0, "'R: a :'", &s)))
        return rc;
    if (!is_colon(&ps->t)) {
        describe(desc, sizeof desc, "row of R:", parts, 2);
        ps->row_s = s;
        return parse_values(ps, 0, n, desc, put_R_row, a, &kw);
    }
    adv(ps);
    tt = ps->t;
    if ((rc = parse_ref(ps, 0, "'R: a : s :'", &t)))
        return rc;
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
    set_R(ps, a, s, t, v);
    return 0;
}

/* Within tol of 1 is accepted; rows off by more than rounding noise are
 * divided by their sum, others are kept bit for bit (so that written files
 * read back exactly). */
static double row_sum(const double *row, uint32_t n)
{
    double sum = 0;
    for (uint32_t t = 0; t < n; t++)
        sum += row[t];
    return sum;
}

static void renormalize(double *row, uint32_t n, double sum)
{
    if (fabs(sum - 1.0) <= (double)n * DBL_EPSILON)
        return;
    for (uint32_t t = 0; t < n; t++)
        row[t] /= sum;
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
    m->start = mdpm_arena_array(ps->ma, ps->n, sizeof(double));
    if (!m->start)
        return fail(ps, MDPM_ERR_NOMEM, &kw, "out of memory storing the start distribution");

    if (mode) {
        /* Mark the listed states (each marked once), then spread the mass. */
        unsigned char *in = mdpm_arena_alloc(&ps->tmp, ps->n);
        if (!in)
            return fail(ps, MDPM_ERR_NOMEM, &kw, "out of memory");
        size_t listed = 0, k = 0;
        const char *after = mode == 1 ? "'start include:'" : "'start exclude:'";
        while (!is_eof(&ps->t) && !starts_statement(&ps->t, &ps->lx)) {
            long s;
            if ((rc = parse_ref(ps, 0, after, &s)))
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
        uint64_t i = tok_uint(&t);
        if (i >= ps->n)
            return PERR(ps, &t,
                        "start state index %s out of range 0..%u (a single probability "
                        "needs a decimal point: 1.0)",
                        found(&t, fb), (unsigned)(ps->n - 1));
        m->start[i] = 1.0;
        adv(ps);
        return 0;
    }
    if (is_num(&t) || nonfinite_word(t.s, t.len)) {
        snprintf(desc, sizeof desc, "'start:'");
        if ((rc = parse_values(ps, 1, ps->n, desc, put_start, 0, &kw)))
            return rc;
        double sum = row_sum(m->start, ps->n);
        if (!(fabs(sum - 1.0) <= ps->tol))
            return PERR(ps, &kw, "start probabilities sum to %.9g (must be 1 within %g)", sum,
                        ps->tol);
        renormalize(m->start, ps->n, sum);
        return 0;
    }
    if (is_eof(&t) || starts_statement(&t, &ps->lx) || is_colon(&t) || tok_is(&t, "*"))
        return PERR(ps, &t,
                    "expected probabilities, a state or 'uniform' after 'start:', found %s",
                    found(&t, fb));
    long s;
    if ((rc = parse_ref(ps, 0, "'start:'", &s)))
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
                                    : -1;
    int rc;

    if (tok_is(&kw, "T"))
        return parse_T(ps);
    if (tok_is(&kw, "R"))
        return parse_R(ps);
    if (tok_is(&kw, "observations") || tok_is(&kw, "O"))
        return PERR(ps, &kw,
                    "'%.*s' belongs to a POMDP; this is an MDP reader and POMDPs (observations) "
                    "are not supported",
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
        return PERR(ps, &kw, "'%s' must come before all T: and R: lines", pre_name[k]);
    if (!is_eof(&ps->pre[k]))
        return PERR(ps, &kw, "duplicate '%s' line (the first is at line %u)", pre_name[k],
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
        return parse_decl(ps, k == PRE_ACTIONS, &kw);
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
            double *row = m->P + p * n, sum = row_sum(row, n);
            if (!(fabs(sum - 1.0) <= ps->tol)) {
                tok at = {0};
                at.line = ps->last_line[p];
                at.col = ps->last_col[p];
                return PERR(ps, &at,
                            "probabilities of T: %s : %s sum to %.9g (must be 1 within %g)",
                            label(ps, 1, a, b1), label(ps, 0, s, b2), sum, ps->tol);
            }
            renormalize(row, n, sum);
        }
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

/* ---------------------------------------------------------------- API */

void mdpm_parse_opts_default(mdpm_parse_opts *o)
{
    o->prob_tol = 1e-5;
    o->ignore_observations = 0;
}

/* A model and its private part, carved from a fresh arena. */
static int model_begin(mdpm_ctx *ctx, mdpm_arena *a, mdpm_model **m)
{
    mdpm_arena_init(a, ctx);
    *m = mdpm_arena_alloc(a, sizeof **m);
    model_priv *pv = *m ? mdpm_arena_alloc(a, sizeof *pv) : NULL;
    if (!pv) {
        mdpm_arena_release(a);
        return MDPM_ERR_NOMEM;
    }
    (*m)->priv_ = pv;
    (*m)->discount = 1.0;
    return 0;
}

/* Hand the arena to the model; nothing may be allocated from `a` afterwards. */
static void model_end(mdpm_arena *a, mdpm_model *m) { ((model_priv *)m->priv_)->arena = *a; }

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

    parser ps;
    memset(&ps, 0, sizeof ps);
    ps.ctx = ctx;
    ps.file = filename ? filename : "";
    ps.tol = o.prob_tol;
    mdpm_arena ma;
    if (model_begin(ctx, &ma, &ps.m)) {
        mdpm__diag(ctx, ps.file, 0, 0, "out of memory");
        return MDPM_ERR_NOMEM;
    }
    ps.ma = &ma;
    ps.pv = ps.m->priv_;
    mdpm_arena_init(&ps.tmp, ctx);
    ps.lx.p = text;
    ps.lx.end = text + len;
    ps.lx.line = ps.lx.col = 1;

    /* A NUL outside a comment would cut names short: refuse it up front. */
    lexer scan = ps.lx;
    tok t;
    for (lex_next(&scan, &t); !is_eof(&t); lex_next(&scan, &t)) {
        const char *z = memchr(t.s, 0, t.len);
        if (z) {
            t.col = add_sat(t.col, (size_t)(z - t.s));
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
    mdpm_arena_release(&ps.tmp);
    if (rc) {
        mdpm_arena_release(&ma);
        return rc;
    }
    model_end(&ma, ps.m);
    *out = ps.m;
    return 0;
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
    char *buf;
    size_t len, cap;
    int rc = mdpm__read_text(ctx, path, &buf, &len, &cap);
    if (rc)
        return rc;
    rc = mdpm_model_parse(ctx, buf, len, strcmp(path, "-") ? path : "<stdin>", opts, out);
    mdpm__free(ctx, buf, cap);
    return rc;
}

void mdpm_model_free(mdpm_ctx *ctx, mdpm_model *m)
{
    (void)ctx; /* the arena remembers its context */
    if (!m)
        return;
    /* The arena struct lives inside its own chunks: release from a copy. */
    mdpm_arena a = ((model_priv *)m->priv_)->arena;
    mdpm_arena_release(&a);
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
static int copy_names(mdpm_ctx *ctx, mdpm_arena *a, nametab *nt, const char *const *src,
                      uint32_t count, const char *what, char ***dst)
{
    if (!src)
        return 0;
    if (nametab_alloc(a, nt, count))
        goto nomem;
    for (uint32_t i = 0; i < count; i++) {
        if (!src[i]) {
            mdpm__diag(ctx, "", 0, 0, "%s name %u is NULL", what, (unsigned)i);
            return MDPM_ERR_INVAL;
        }
        size_t len = strlen(src[i]);
        const char *why = name_problem(src[i], len);
        if (why) {
            mdpm__diag(ctx, "", 0, 0, "%s name '%.*s' %s", what, SHOW, src[i], why);
            return MDPM_ERR_INVAL;
        }
        if (!(nt->names[i] = mdpm_arena_strndup(a, src[i], len)))
            goto nomem;
        long prev = nametab_insert(nt, i);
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
    m->P = mdpm_arena_array(ar, 2 * cells, sizeof(double));
    m->r = mdpm_arena_array(ar, pairs, sizeof(double));
    if (!m->P || !m->r) {
        mdpm__diag(ctx, "", 0, 0, "out of memory allocating the model tables (%.3g MiB)",
                   table_bytes(n, na) / 1048576.0);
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
        double sum = row_sum(row, n);
        if (!(fabs(sum - 1.0) <= tol)) {
            mdpm__diag(ctx, "", 0, 0,
                       "row of state %u, action %u sums to %.9g (must be 1 within %g)",
                       (unsigned)(p / na), (unsigned)(p % na), sum, tol);
            return MDPM_ERR_INVAL;
        }
        renormalize(row, n, sum);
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
    double need = table_bytes(n_states, n_actions);
    if (need > table_limit()) {
        mdpm__diag(ctx, "", 0, 0,
                   "%u states and %u actions need %.3g GiB of transition and reward tables; "
                   "the limit is 4 GiB",
                   (unsigned)n_states, (unsigned)n_actions, need / 1073741824.0);
        return MDPM_ERR_LIMIT;
    }
    mdpm_arena ar;
    mdpm_model *m;
    if (model_begin(ctx, &ar, &m)) {
        mdpm__diag(ctx, "", 0, 0, "out of memory");
        return MDPM_ERR_NOMEM;
    }
    m->n_states = n_states;
    m->n_actions = n_actions;
    int rc = build_model(ctx, &ar, m, P, R, state_names, action_names);
    if (rc) {
        mdpm_arena_release(&ar);
        return rc;
    }
    model_end(&ar, m);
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
    tok t = {s, len, 0, 0};
    if (is_uint(&t)) {
        uint64_t v = tok_uint(&t);
        return v < count ? (long)v : -1;
    }
    return pv ? nametab_find(action ? &pv->actions : &pv->states, s, len) : -1;
}

long mdpm_model_state_index(const mdpm_model *m, const char *s) { return index_of(m, 0, s); }
long mdpm_model_action_index(const mdpm_model *m, const char *s) { return index_of(m, 1, s); }
