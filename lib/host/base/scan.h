/* SPDX-License-Identifier: MIT */
/*
 * scan.h -- the text scanner shared by the three text readers (the model,
 * ground-distance and demonstration files): tokens with positions,
 * numbers, name checks, name tables, "did you mean" suggestions, and the
 * one load wrapper that reads a file and hands it to a parser.  Not
 * installed; every function here reports through mdpm__diag(), so every
 * message is one escaped line.
 */
#ifndef MDPM_SCAN_H
#define MDPM_SCAN_H

#include <stddef.h>
#include <stdint.h>

#include "base/internal.h"

/* Bytes of a token quoted in a message. */
#define MDPM__SHOW 60

/* --------------------------------------------------------------- tokens */

/* A token of the model grammar: a run of bytes other than whitespace, ':'
 * and '#', or a lone ':'.  len is 0 only at the end of input. */
typedef struct mdpm__tok {
    const char *s;
    size_t len;
    unsigned line, col; /* 1-based, byte columns */
} mdpm__tok;

typedef struct mdpm__lexer {
    const char *p, *end;
    unsigned line, col;
} mdpm__lexer;

void mdpm__lex_init(mdpm__lexer *lx, const char *text, size_t len);
/* Skips whitespace and comments, then stores the next token in t. */
void mdpm__lex_next(mdpm__lexer *lx, mdpm__tok *t);

unsigned mdpm__add_sat(unsigned a, size_t b); /* a + b, saturating */
int mdpm__is_ws(int c);                        /* space, \t \n \v \f \r */
int mdpm__is_digit(int c);
int mdpm__num_start(int c); /* a digit, '.', '+' or '-' */
int mdpm__tok_is(const mdpm__tok *t, const char *w);
int mdpm__is_uint(const char *s, size_t len);      /* plain decimal digits */
uint64_t mdpm__uint(const char *s, size_t len);    /* saturates at UINT64_MAX */
int mdpm__nonfinite_word(const char *s, size_t len); /* [+-]inf, nan, infinity */

/* "'text'" (shortened to MDPM__SHOW bytes) or "end of input". */
const char *mdpm__found(const mdpm__tok *t, char buf[MDPM__SHOW + 8]);

/*
 * A finite decimal number filling the whole of s[0..len): [+-] (digits [.
 * [digits]] | . digits) [e [+-] digits].  Else MDPM_ERR_PARSE with a
 * diagnostic at file:line:col.  -0 is stored as +0.
 */
int mdpm__parse_number(mdpm_ctx *ctx, const char *file, unsigned line, unsigned col,
                       const char *s, size_t len, double *v);

/*
 * Names: 0 when s[0..len) is printable UTF-8; else MDPM_ERR_PARSE with
 * "control character 0x1b in a name" (C0, DEL) or "invalid UTF-8 byte
 * 0x9b in a name" (anything else, C1 controls included) at the column of
 * the first bad byte (col is the token's).
 */
int mdpm__name_text(mdpm_ctx *ctx, const char *file, unsigned line, unsigned col, const char *s,
                    size_t len);

/* ----------------------------------------------------------- name tables */

/* Open addressing over names[]: slot holds index + 1, 0 is empty. */
typedef struct mdpm__nametab {
    char **names;
    uint32_t *slot;
    size_t mask;
    uint32_t count;
} mdpm__nametab;

int mdpm__nametab_alloc(mdpm_arena *a, mdpm__nametab *nt, uint32_t count);
long mdpm__nametab_find(const mdpm__nametab *nt, const char *s, size_t len); /* -1: none */
/* Insert names[idx]; returns the earlier index of the same name, or -1. */
long mdpm__nametab_insert(mdpm__nametab *nt, uint32_t idx);

/*
 * "Did you mean": the known name nearest to a misspelt one by edit
 * distance (insertions, deletions, substitutions, swaps of neighbours),
 * offered only when close
 * -- at most 2 edits and at most a third of the misspelt name's length
 * (at least 1).  Ties go to the name offered first (the lowest index), so
 * the suggestion is deterministic.
 */
typedef struct mdpm__near {
    const char *s;
    size_t len;
    unsigned limit; /* the largest distance still offered */
    unsigned best_d;
    const char *best; /* NULL: nothing close enough */
    size_t best_len;
} mdpm__near;

void mdpm__near_init(mdpm__near *nr, const char *s, size_t len);
void mdpm__near_try(mdpm__near *nr, const char *name, size_t len);
/* "; did you mean 'x'?" or "", into buf (for the end of a message). */
const char *mdpm__near_text(const mdpm__near *nr, char buf[MDPM__SHOW + 24]);

/* --------------------------------------------------------------- files */

/*
 * The one whole-file reader ("-" = standard input): the bytes in ctx
 * memory, NUL-terminated; free with mdpm__free(ctx, *buf, *cap).
 * Diagnostics name the file as `shown`.
 */
int mdpm__read_text(mdpm_ctx *ctx, const char *path, const char *shown, char **buf, size_t *len,
                    size_t *cap);

/* What a text parser is handed by mdpm__load_text(). */
typedef int (*mdpm__parse_fn)(mdpm_ctx *ctx, const char *text, size_t len, const char *file,
                              void *arg);

/* The load wrapper of the text readers: read `path` (named "<stdin>" for
 * "-"), parse it with fn(ctx, text, len, name, arg), free the text. */
int mdpm__load_text(mdpm_ctx *ctx, const char *path, mdpm__parse_fn fn, void *arg);

/*
 * A metric file handed to a text reader: MDPM_ERR_PARSE with "FILE is an
 * mdpm metric file, not WHAT" when the text starts with the metric magic,
 * else 0.  Checked before anything else, so the user never sees "NUL byte
 * in the input" for it.
 */
int mdpm__not_metric(mdpm_ctx *ctx, const char *text, size_t len, const char *file,
                     const char *what);

#endif
