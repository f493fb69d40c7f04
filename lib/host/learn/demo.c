/* SPDX-License-Identifier: MIT */
/*
 * demo.c -- demonstration files (formats/demo.md) read against a metric's
 * names: states and actions by name or index, with a suggestion for a
 * name that is not there.
 */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/scan.h"

int mdpm_demo_alloc(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d)
{
    mdpm_rt_sample *s = mdpm__alloc(ctx, mdpm__mul(m->n_pairs, sizeof *s));
    if (!s || !mdpm__mul(m->n_pairs, sizeof *s)) {
        mdpm__free(ctx, s, 1);
        mdpm__diag(ctx, "", 0, 0, "out of memory for a demonstration of %u pairs", m->n_pairs);
        return MDPM_ERR_NOMEM;
    }
    mdpm_rt_demo_init(d, s, m->n_pairs);
    return MDPM_OK;
}

void mdpm_demo_release(mdpm_ctx *ctx, mdpm_rt_demo *d)
{
    if (d->samples)
        mdpm__free(ctx, d->samples, (size_t)d->capacity * sizeof *d->samples);
    d->samples = NULL;
    d->capacity = d->len = d->total = 0;
}

/* Name lookup: the names of one list, sorted, for binary search (a linear
 * walk per token would make a demonstration O(lines * n^2): the runtime
 * finds name k by walking k names). */
typedef struct name_index {
    const char **names; /* sorted */
    uint32_t *index;    /* original position of names[k] */
    uint32_t count;
    size_t bytes;
} name_index;

static int by_name(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static int index_build(mdpm_ctx *ctx, name_index *ix, const char *names, uint32_t len, uint32_t count)
{
    memset(ix, 0, sizeof *ix);
    if (!names)
        return MDPM_OK;
    ix->bytes = (size_t)count * (sizeof(char *) + sizeof(uint32_t) + sizeof(char *));
    const char **tmp = mdpm__alloc(ctx, ix->bytes);
    if (!tmp)
        return MDPM_ERR_NOMEM;
    ix->names = tmp;
    ix->index = (uint32_t *)(void *)(tmp + 2 * (size_t)count);
    const char **pairs = tmp + count; /* scratch: name pointers in file order */
    uint32_t k = 0, start = 0;
    for (uint32_t i = 0; i < len && k < count; i++)
        if (names[i] == 0) {
            pairs[k++] = names + start;
            start = i + 1;
        }
    /* sort pointers; recover positions by pointer order in the original list */
    memcpy(ix->names, pairs, (size_t)count * sizeof *pairs);
    qsort(ix->names, count, sizeof *ix->names, by_name);
    for (uint32_t j = 0; j < count; j++) {
        /* names are back to back in file order, so a pointer's rank in
         * `pairs` is its index; find it by binary search on addresses */
        uint32_t lo = 0, hi = count;
        while (lo + 1 < hi) {
            uint32_t mid = (lo + hi) / 2;
            if (pairs[mid] <= ix->names[j])
                lo = mid;
            else
                hi = mid;
        }
        ix->index[j] = lo;
    }
    ix->count = count;
    return MDPM_OK;
}

static void index_free(mdpm_ctx *ctx, name_index *ix)
{
    if (ix->names)
        mdpm__free(ctx, (void *)ix->names, ix->bytes);
    ix->names = NULL;
}

/* State or action by name (when the file has names) or 0-based index:
 * the index, -1 unknown, -2 out of range. */
static long lookup(const char *tok, size_t len, uint32_t count, const name_index *ix)
{
    if (len && isdigit((unsigned char)tok[0])) {
        unsigned long long v = 0;
        for (size_t i = 0; i < len; i++) {
            if (!isdigit((unsigned char)tok[i]))
                return -1;
            v = v * 10 + (unsigned)(tok[i] - '0');
            if (v > 0xFFFFFFFFull)
                return -2;
        }
        return v < count ? (long)v : -2;
    }
    uint32_t lo = 0, hi = ix->count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        const char *s = ix->names[mid];
        int c = strncmp(s, tok, len);
        if (c == 0 && s[len] != 0)
            c = 1; /* s is longer: it sorts after tok */
        if (c == 0)
            return (long)ix->index[mid];
        if (c < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    return -1;
}

/* "; did you mean 'x'?" from a metric file's name list, in file order. */
static const char *suggest(const char *names, uint32_t len, uint32_t count, const char *tok,
                           size_t tlen, char buf[MDPM__SHOW + 24])
{
    mdpm__near nr;
    mdpm__near_init(&nr, tok, tlen);
    for (uint32_t i = 0, k = 0; i < len && k < count; k++) {
        const char *z = memchr(names + i, 0, len - i);
        size_t l = z ? (size_t)(z - (names + i)) : len - i;
        mdpm__near_try(&nr, names + i, l);
        i += (uint32_t)l + 1;
    }
    return mdpm__near_text(&nr, buf);
}

int mdpm_demo_parse(mdpm_ctx *ctx, const char *text, size_t len, const char *filename,
                    const mdpm_rt_metric *m, mdpm_rt_demo *d)
{
    unsigned line = 1;
    size_t pos = 0;
    int rc = MDPM_OK;
    char nb[MDPM__SHOW + 24];
    mdpm__diag_clear(ctx);
    if ((rc = mdpm__not_metric(ctx, text, len, filename, "a demonstration")))
        return rc;
    name_index sx, ax;
    if (index_build(ctx, &sx, m->state_names, m->state_names_len, m->n_states) ||
        index_build(ctx, &ax, m->action_names, m->action_names_len, m->n_actions)) {
        index_free(ctx, &sx);
        mdpm__diag(ctx, filename, 0, 0, "out of memory indexing the metric file's names");
        return MDPM_ERR_NOMEM;
    }
    while (pos < len) {
        size_t eol = pos;
        while (eol < len && text[eol] != '\n')
            eol++;
        const char *tok[3];
        size_t tlen[3];
        unsigned tcol[3];
        int nt = 0;
        for (size_t i = pos; i < eol;) {
            unsigned char c = (unsigned char)text[i];
            if (c == '#')
                break;
            if (c == ' ' || c == '\t' || c == '\r') {
                i++;
                continue;
            }
            size_t j = i;
            while (j < eol && text[j] != ' ' && text[j] != '\t' && text[j] != '\r' && text[j] != '#')
                j++;
            /* Control bytes (NUL included) and invalid UTF-8 never reach a
             * lookup or a message unescaped. */
            if ((rc = mdpm__name_text(ctx, filename, line, (unsigned)(i - pos + 1), text + i, j - i)))
                goto out;
            if (nt == 2) {
                mdpm__diag(ctx, filename, line, (unsigned)(i - pos + 1),
                           "expected 'state action', found a third field");
                { rc = MDPM_ERR_PARSE; goto out; }
            }
            tok[nt] = text + i;
            tlen[nt] = j - i;
            tcol[nt] = (unsigned)(i - pos + 1);
            nt++;
            i = j;
        }
        if (nt == 1) {
            mdpm__diag(ctx, filename, line, (unsigned)(eol - pos + 1), "expected an action after the state");
            { rc = MDPM_ERR_PARSE; goto out; }
        }
        if (nt == 2) {
            long s = lookup(tok[0], tlen[0], m->n_states, &sx);
            long a = lookup(tok[1], tlen[1], m->n_actions, &ax);
            if (s < 0) {
                if (s == -2)
                    mdpm__diag(ctx, filename, line, tcol[0], "state index '%.*s' out of range (0..%u)",
                               (int)(tlen[0] > 64 ? 64 : tlen[0]), tok[0], m->n_states - 1);
                else
                    mdpm__diag(ctx, filename, line, tcol[0], "unknown state '%.*s'%s",
                               (int)(tlen[0] > 64 ? 64 : tlen[0]), tok[0],
                               m->state_names ? suggest(m->state_names, m->state_names_len, m->n_states,
                                                        tok[0], tlen[0], nb)
                                              : " (the metric file has no names: use indices)");
                { rc = MDPM_ERR_PARSE; goto out; }
            }
            if (a < 0) {
                if (a == -2)
                    mdpm__diag(ctx, filename, line, tcol[1], "action index '%.*s' out of range (0..%u)",
                               (int)(tlen[1] > 64 ? 64 : tlen[1]), tok[1], m->n_actions - 1);
                else
                    mdpm__diag(ctx, filename, line, tcol[1], "unknown action '%.*s'%s",
                               (int)(tlen[1] > 64 ? 64 : tlen[1]), tok[1],
                               m->action_names ? suggest(m->action_names, m->action_names_len,
                                                         m->n_actions, tok[1], tlen[1], nb)
                                               : " (the metric file has no names: use indices)");
                { rc = MDPM_ERR_PARSE; goto out; }
            }
            int arc = mdpm_rt_demo_add(d, m, (uint32_t)s, (uint32_t)a);
            if (arc) {
                mdpm__diag(ctx, filename, line, tcol[0], "demonstration too large: %s", mdpm_strerror(arc));
                { rc = MDPM_ERR_LIMIT; goto out; }
            }
        }
        pos = eol + 1;
        line++;
    }
out:
    index_free(ctx, &sx);
    index_free(ctx, &ax);
    return rc;
}

typedef struct load_args {
    const mdpm_rt_metric *m;
    mdpm_rt_demo *d;
} load_args;

static int parse_loaded(mdpm_ctx *ctx, const char *text, size_t len, const char *file, void *arg)
{
    load_args *la = arg;
    return mdpm_demo_parse(ctx, text, len, file, la->m, la->d);
}

int mdpm_demo_load(mdpm_ctx *ctx, const char *path, const mdpm_rt_metric *m, mdpm_rt_demo *d)
{
    load_args la = {m, d};
    return mdpm__load_text(ctx, path, parse_loaded, &la);
}
