/* SPDX-License-Identifier: MIT */
/*
 * scan.c -- the text scanner of the model, ground-distance and
 * demonstration readers (scan.h): tokens, numbers, name checks and tables,
 * suggestions, and reading a whole file.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm_format.h"
#include "base/scan.h"

/* ------------------------------------------------------------ characters */

int mdpm__is_digit(int c) { return c >= '0' && c <= '9'; }
int mdpm__num_start(int c) { return mdpm__is_digit(c) || c == '.' || c == '+' || c == '-'; }
int mdpm__is_ws(int c) { return c == ' ' || (c >= '\t' && c <= '\r'); }

unsigned mdpm__add_sat(unsigned a, size_t b)
{
    return b > UINT_MAX - a ? UINT_MAX : a + (unsigned)b;
}

int mdpm__tok_is(const mdpm__tok *t, const char *w)
{
    size_t n = strlen(w);
    return t->len == n && memcmp(t->s, w, n) == 0;
}

int mdpm__is_uint(const char *s, size_t len)
{
    if (!len)
        return 0;
    for (size_t i = 0; i < len; i++)
        if (!mdpm__is_digit(s[i]))
            return 0;
    return 1;
}

uint64_t mdpm__uint(const char *s, size_t len)
{
    uint64_t v = 0;
    for (size_t i = 0; i < len; i++) {
        unsigned d = (unsigned)(s[i] - '0');
        if (v > (UINT64_MAX - d) / 10)
            return UINT64_MAX;
        v = v * 10 + d;
    }
    return v;
}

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

int mdpm__nonfinite_word(const char *s, size_t len)
{
    if (len && (s[0] == '+' || s[0] == '-'))
        s++, len--;
    return (len == 3 && (word_ci(s, len, "inf") || word_ci(s, len, "nan"))) ||
           (len == 8 && word_ci(s, len, "infinity"));
}

const char *mdpm__found(const mdpm__tok *t, char buf[MDPM__SHOW + 8])
{
    if (!t->len)
        return "end of input";
    snprintf(buf, MDPM__SHOW + 8, "'%.*s%s'", (int)(t->len > MDPM__SHOW ? MDPM__SHOW : t->len),
             t->s, t->len > MDPM__SHOW ? "..." : "");
    return buf;
}

/* ----------------------------------------------------------------- lexer */

void mdpm__lex_init(mdpm__lexer *lx, const char *text, size_t len)
{
    lx->p = text;
    lx->end = text + len;
    lx->line = lx->col = 1;
}

void mdpm__lex_next(mdpm__lexer *lx, mdpm__tok *t)
{
    while (lx->p < lx->end) {
        char c = *lx->p;
        if (c == '\n') {
            lx->p++;
            lx->line = mdpm__add_sat(lx->line, 1);
            lx->col = 1;
        } else if (mdpm__is_ws((unsigned char)c)) {
            lx->p++;
            lx->col = mdpm__add_sat(lx->col, 1);
        } else if (c == '#') {
            const char *q = memchr(lx->p, '\n', (size_t)(lx->end - lx->p));
            if (!q)
                q = lx->end;
            lx->col = mdpm__add_sat(lx->col, (size_t)(q - lx->p));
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
        while (q < lx->end && !mdpm__is_ws((unsigned char)*q) && *q != ':' && *q != '#')
            q++;
    t->len = (size_t)(q - lx->p);
    lx->col = mdpm__add_sat(lx->col, t->len);
    lx->p = q;
}

/* --------------------------------------------------------------- numbers */

/* The syntax is checked here, strtod does the rounding; hex floats, inf
 * and nan are refused on purpose. */
int mdpm__parse_number(mdpm_ctx *ctx, const char *file, unsigned line, unsigned col,
                       const char *s, size_t len, double *v)
{
    int shown = (int)(len > MDPM__SHOW ? MDPM__SHOW : len);
    size_t i = 0, digits = 0;
    if (i < len && (s[i] == '+' || s[i] == '-'))
        i++;
    while (i < len && mdpm__is_digit(s[i]))
        i++, digits++;
    if (i < len && s[i] == '.')
        for (i++; i < len && mdpm__is_digit(s[i]); i++)
            digits++;
    if (digits && i < len && (s[i] == 'e' || s[i] == 'E')) {
        size_t j = i + 1;
        if (j < len && (s[j] == '+' || s[j] == '-'))
            j++;
        if (j < len && mdpm__is_digit(s[j])) {
            while (j < len && mdpm__is_digit(s[j]))
                j++;
            i = j;
        }
    }
    if (!digits || i != len) {
        if (mdpm__nonfinite_word(s, len))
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

/* ----------------------------------------------------------------- names */

int mdpm__name_text(mdpm_ctx *ctx, const char *file, unsigned line, unsigned col, const char *s,
                    size_t len)
{
    size_t ok = mdpm_text_check(s, len);
    if (ok == len)
        return 0;
    unsigned char c = (unsigned char)s[ok];
    mdpm__diag(ctx, file, line, mdpm__add_sat(col, ok), "%s 0x%02x in a name",
               c < 0x20 || c == 0x7f ? "control character" : "invalid UTF-8 byte", c);
    return MDPM_ERR_PARSE;
}

int mdpm__nametab_alloc(mdpm_arena *a, mdpm__nametab *nt, uint32_t count)
{
    size_t cap = 8;
    while (cap < 2 * (size_t)count)
        cap <<= 1;
    nt->names = mdpm__arena_array(a, count, sizeof *nt->names);
    nt->slot = mdpm__arena_array(a, cap, sizeof *nt->slot);
    nt->mask = cap - 1;
    nt->count = count;
    return nt->names && nt->slot ? 0 : MDPM_ERR_NOMEM;
}

long mdpm__nametab_find(const mdpm__nametab *nt, const char *s, size_t len)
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

long mdpm__nametab_insert(mdpm__nametab *nt, uint32_t idx)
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

/* ----------------------------------------------------------- suggestions */

#define NEAR_MAX 64 /* longer names get no suggestion (and cost nothing) */

void mdpm__near_init(mdpm__near *nr, const char *s, size_t len)
{
    nr->s = s;
    nr->len = len;
    unsigned third = (unsigned)(len / 3);
    nr->limit = len > NEAR_MAX ? 0 : third < 1 ? 1 : third > 2 ? 2 : third;
    nr->best_d = nr->limit + 1;
    nr->best = NULL;
    nr->best_len = 0;
}

void mdpm__near_try(mdpm__near *nr, const char *name, size_t len)
{
    size_t m = nr->len;
    if (!nr->limit || len > NEAR_MAX || (len > m ? len - m : m - len) >= nr->best_d)
        return;
    /* Three rows of the edit-distance table (optimal string alignment: a
     * swap of two neighbours is one edit, the commonest typo); a row whose
     * minimum is already past the best so far cannot lead to a better one. */
    unsigned row[3][NEAR_MAX + 1];
    for (size_t j = 0; j <= len; j++)
        row[0][j] = (unsigned)j;
    for (size_t i = 1; i <= m; i++) {
        unsigned *prev = row[(i - 1) % 3], *cur = row[i % 3], *pp = row[(i + 1) % 3], lo;
        cur[0] = lo = (unsigned)i;
        for (size_t j = 1; j <= len; j++) {
            unsigned d = prev[j - 1] + (nr->s[i - 1] != name[j - 1]);
            if (prev[j] + 1 < d)
                d = prev[j] + 1;
            if (cur[j - 1] + 1 < d)
                d = cur[j - 1] + 1;
            if (i > 1 && j > 1 && nr->s[i - 1] == name[j - 2] && nr->s[i - 2] == name[j - 1] &&
                pp[j - 2] + 1 < d)
                d = pp[j - 2] + 1;
            cur[j] = d;
            if (d < lo)
                lo = d;
        }
        if (lo >= nr->best_d)
            return;
    }
    unsigned d = row[m % 3][len];
    if (d < nr->best_d && d > 0) {
        nr->best_d = d;
        nr->best = name;
        nr->best_len = len;
    }
}

const char *mdpm__near_text(const mdpm__near *nr, char buf[MDPM__SHOW + 24])
{
    if (!nr->best)
        return "";
    snprintf(buf, MDPM__SHOW + 24, "; did you mean '%.*s'?", (int)nr->best_len, nr->best);
    return buf;
}

/* ----------------------------------------------------------------- files */

int mdpm__read_text(mdpm_ctx *ctx, const char *path, const char *shown, char **buf, size_t *len,
                    size_t *cap)
{
    int is_stdin = strcmp(path, "-") == 0;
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
    /* Grow by doubling until a read leaves room: then the text is whole
     * and there is a byte left for the terminating NUL. */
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
    int err = errno;
    if (!b) {
        mdpm__diag(ctx, shown, 0, 0, "out of memory reading the file (%zu bytes so far)", n);
        rc = MDPM_ERR_NOMEM;
    } else if (ferror(f)) {
        mdpm__diag(ctx, shown, 0, 0, "read error: %s", strerror(err));
        mdpm__free(ctx, b, c);
        rc = MDPM_ERR_IO;
    }
    if (!is_stdin)
        fclose(f);
    if (rc)
        return rc;
    b[n] = 0;
    *buf = b;
    *len = n;
    *cap = c;
    return 0;
}

int mdpm__load_text(mdpm_ctx *ctx, const char *path, mdpm__parse_fn fn, void *arg)
{
    const char *shown = strcmp(path, "-") ? path : "<stdin>";
    char *buf;
    size_t len, cap;
    int rc = mdpm__read_text(ctx, path, shown, &buf, &len, &cap);
    if (rc)
        return rc;
    rc = fn(ctx, buf, len, shown, arg);
    mdpm__free(ctx, buf, cap);
    return rc;
}

int mdpm__not_metric(mdpm_ctx *ctx, const char *text, size_t len, const char *file,
                     const char *what)
{
    if (len < MDPM_MAGIC_LEN || memcmp(text, MDPM_MAGIC_BYTES, MDPM_MAGIC_LEN) != 0)
        return 0;
    mdpm__diag(ctx, "", 0, 0, "%s is an mdpm metric file, not %s",
               file && *file ? file : "the input", what);
    return MDPM_ERR_PARSE;
}
