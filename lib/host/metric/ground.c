/* SPDX-License-Identifier: MIT */
/*
 * ground.c -- ground distances d0 between states: computed from the support
 * graph (hops, zero-one) or read from a user file (formats/ground-distance.md).
 */
#include <limits.h>
#include <math.h>
#include <string.h>

#include "base/scan.h"

#define SHOW MDPM__SHOW

/*
 * Hop distances: BFS from every state over the undirected support graph,
 * stored as adjacency lists (each undirected edge at most twice per end, which
 * BFS tolerates).  O(n (n + E)) time, O(n + E) extra memory.  Each row of
 * P read and each search tells r (mdpm__report_work()) of its steps:
 * seconds of set-up on large models, which a cancel must not wait for.
 */
static int hops(mdpm_ctx *ctx, const mdpm_model *m, double *d0, struct mdpm_report *r)
{
    uint32_t n = m->n_states, na = m->n_actions;
    mdpm_arena a;
    mdpm__arena_init(&a, ctx);
    size_t *off = mdpm__arena_array(&a, (size_t)n + 1, sizeof *off);
    uint32_t *mark = mdpm__arena_array(&a, n, sizeof *mark);
    uint32_t *queue = mdpm__arena_array(&a, n, sizeof *queue);
    uint32_t *adj = NULL;
    int rc = 0;
    if (!off || !mark || !queue)
        goto nomem;

    /* Pass 0 counts degrees, pass 1 fills the lists; mark[y] == x + 1 means
     * the edge x -> y was already seen in row x (deduplicates actions). */
    for (int pass = 0; pass < 2; pass++) {
        size_t *fill = off; /* pass 1 advances off[x] as a cursor, undone below */
        memset(mark, 0, (size_t)n * sizeof *mark);
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t act = 0; act < na; act++) {
                if ((rc = mdpm__report_work(r, n)))
                    goto done;
                const double *row = m->P + ((size_t)x * na + act) * n;
                for (uint32_t y = 0; y < n; y++) {
                    if (!(row[y] > 0) || y == x || mark[y] == x + 1)
                        continue;
                    mark[y] = x + 1;
                    if (pass == 0) {
                        off[x + 1]++;
                        off[y + 1]++;
                    } else {
                        adj[fill[x]++] = y;
                        adj[fill[y]++] = x;
                    }
                }
            }
        if (pass == 0) {
            for (uint32_t x = 0; x < n; x++)
                off[x + 1] += off[x];
            adj = mdpm__arena_array(&a, off[n] ? off[n] : 1, sizeof *adj);
            if (!adj)
                goto nomem;
            /* Turn off[] into start cursors: off[x] is the start of x's list. */
        } else {
            /* After filling, off[x] is the end of x's list = start of x + 1. */
            for (uint32_t x = n; x > 0; x--)
                off[x] = off[x - 1];
            off[0] = 0;
        }
    }

    /* Raw hop counts in d0, -1 for unreachable; then scale. */
    double maxd = 0;
    for (uint32_t src = 0; src < n; src++) {
        if ((rc = mdpm__report_work(r, (uint64_t)n + off[n])))
            goto done;
        double *row = d0 + (size_t)src * n;
        for (uint32_t y = 0; y < n; y++)
            row[y] = -1;
        size_t head = 0, tail = 0;
        row[src] = 0;
        queue[tail++] = src;
        while (head < tail) {
            uint32_t u = queue[head++];
            for (size_t k = off[u]; k < off[u + 1]; k++) {
                uint32_t v = adj[k];
                if (row[v] < 0) {
                    row[v] = row[u] + 1;
                    if (row[v] > maxd)
                        maxd = row[v];
                    queue[tail++] = v;
                }
            }
        }
    }
    if (maxd == 0)
        maxd = 1;
    for (size_t i = 0; i < (size_t)n * n; i++)
        d0[i] = d0[i] < 0 ? 1.0 : d0[i] / maxd;
    goto done;
nomem:
    mdpm__diag(ctx, "", 0, 0, "out of memory computing hop distances for %u states",
               (unsigned)n);
    rc = MDPM_ERR_NOMEM;
done:
    mdpm__arena_release(&a);
    return rc;
}

int mdpm_ground_compute(mdpm_ctx *ctx, const mdpm_model *m, int kind, double *d0)
{
    return mdpm__ground_compute(ctx, m, kind, d0, NULL);
}

int mdpm__ground_compute(mdpm_ctx *ctx, const mdpm_model *m, int kind, double *d0, struct mdpm_report *r)
{
    if (!ctx)
        return MDPM_ERR_INVAL;
    if (!m || !d0 || !m->P || !m->n_states || !m->n_actions) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_ground_compute: NULL argument or empty model");
        return MDPM_ERR_INVAL;
    }
    uint32_t n = m->n_states;
    switch (kind) {
    case MDPM_GROUND_HOPS:
        return hops(ctx, m, d0, r);
    case MDPM_GROUND_ZERO_ONE:
        for (size_t i = 0; i < (size_t)n * n; i++)
            d0[i] = i / n == i % n ? 0.0 : 1.0;
        return 0;
    default:
        mdpm__diag(ctx, "", 0, 0,
                   "ground distance kind %d cannot be computed (a user file is read with "
                   "mdpm_ground_load)",
                   kind);
        return MDPM_ERR_INVAL;
    }
}

/* ------------------------------------------------------------ the file */

typedef struct field {
    const char *s;
    size_t len;
    unsigned col;
} field;

static int is_blank(int c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

#define add_sat mdpm__add_sat

static void show(char buf[SHOW + 8], const mdpm_model *m, uint32_t i)
{
    if (m->state_names)
        snprintf(buf, SHOW + 8, "%.*s", SHOW, m->state_names[i]);
    else
        snprintf(buf, SHOW + 8, "%u", (unsigned)i);
}

static int state_field(mdpm_ctx *ctx, const char *file, unsigned line, const field *f,
                       const mdpm_model *m, uint32_t *out)
{
    int shown = (int)(f->len > SHOW ? SHOW : f->len);
    size_t i = 0;
    uint64_t v = 0;
    while (i < f->len && f->s[i] >= '0' && f->s[i] <= '9') {
        if (v < UINT64_MAX / 16)
            v = v * 10 + (uint64_t)(f->s[i] - '0');
        i++;
    }
    if (i == f->len) { /* all digits */
        if (v >= m->n_states) {
            mdpm__diag(ctx, file, line, f->col, "state index '%.*s' out of range 0..%u", shown,
                       f->s, (unsigned)(m->n_states - 1));
            return MDPM_ERR_PARSE;
        }
        *out = (uint32_t)v;
        return 0;
    }
    /* Names are NUL-free C strings: look the field up through a copy. */
    char small[256], *buf = small;
    if (f->len >= sizeof small && !(buf = mdpm__alloc(ctx, f->len + 1))) {
        mdpm__diag(ctx, file, line, f->col, "out of memory");
        return MDPM_ERR_NOMEM;
    }
    memcpy(buf, f->s, f->len);
    buf[f->len] = 0;
    long k = m->state_names ? mdpm_model_state_index(m, buf) : -1;
    if (buf != small)
        mdpm__free(ctx, buf, f->len + 1);
    if (k < 0) {
        int rc = mdpm__name_text(ctx, file, line, f->col, f->s, f->len);
        if (rc)
            return rc;
        mdpm__near nr;
        char nb[SHOW + 24];
        mdpm__near_init(&nr, f->s, f->len);
        for (uint32_t i = 0; m->state_names && i < m->n_states; i++)
            mdpm__near_try(&nr, m->state_names[i], strlen(m->state_names[i]));
        mdpm__diag(ctx, file, line, f->col, "unknown state '%.*s'%s", shown, f->s,
                   m->state_names ? mdpm__near_text(&nr, nb)
                                  : " (the model's states have no names; use indices)");
        return MDPM_ERR_PARSE;
    }
    *out = (uint32_t)k;
    return 0;
}

int mdpm_ground_parse(mdpm_ctx *ctx, const char *text, size_t len, const char *filename,
                      const mdpm_model *m, double *d0)
{
    if (!ctx)
        return MDPM_ERR_INVAL;
    mdpm__diag_clear(ctx);
    if (!m || !d0 || (!text && len) || !m->n_states) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_ground_parse: NULL argument or empty model");
        return MDPM_ERR_INVAL;
    }
    const char *file = filename ? filename : "";
    int rc0 = mdpm__not_metric(ctx, text, len, filename, "a ground-distance file");
    if (rc0)
        return rc0;
    uint32_t n = m->n_states;
    char b1[SHOW + 8], b2[SHOW + 8];

    /* NaN marks "not given yet"; the diagonal is 0 by definition. */
    for (size_t i = 0; i < (size_t)n * n; i++)
        d0[i] = i / n == i % n ? 0.0 : NAN;

    const char *p = text ? text : "", *end = p + len;
    unsigned line = 1;
    for (; p < end || line == 1; line = add_sat(line, 1)) {
        field f[4];
        int k = 0;
        unsigned col = 1;
        while (p < end && *p != '\n') {
            if (is_blank((unsigned char)*p)) {
                p++, col = add_sat(col, 1);
                continue;
            }
            if (*p == '#') {
                while (p < end && *p != '\n')
                    p++;
                break;
            }
            const char *q = p;
            while (q < end && *q != '\n' && *q != '#' && !is_blank((unsigned char)*q))
                q++;
            const char *z = memchr(p, 0, (size_t)(q - p));
            if (z) {
                mdpm__diag(ctx, file, line, add_sat(col, (size_t)(z - p)), "NUL byte in the input");
                return MDPM_ERR_PARSE;
            }
            if (k == 3) {
                mdpm__diag(ctx, file, line, col,
                           "unexpected fourth field '%.*s'; a line is 'x y d'",
                           (int)((size_t)(q - p) > SHOW ? SHOW : (size_t)(q - p)), p);
                return MDPM_ERR_PARSE;
            }
            f[k].s = p;
            f[k].len = (size_t)(q - p);
            f[k].col = col;
            k++;
            col = add_sat(col, (size_t)(q - p));
            p = q;
        }
        if (p < end)
            p++; /* the newline */
        if (k == 0) {
            if (p >= end)
                break;
            continue;
        }
        if (k < 3) {
            /* Reported just after the last field, where the next one belongs. */
            mdpm__diag(ctx, file, line, add_sat(f[k - 1].col, f[k - 1].len),
                       "expected 3 fields 'x y d', found %d", k);
            return MDPM_ERR_PARSE;
        }
        uint32_t x, y;
        double d;
        int rc;
        if ((rc = state_field(ctx, file, line, &f[0], m, &x)) ||
            (rc = state_field(ctx, file, line, &f[1], m, &y)) ||
            (rc = mdpm__parse_number(ctx, file, line, f[2].col, f[2].s, f[2].len, &d)))
            return rc;
        int shown = (int)(f[2].len > SHOW ? SHOW : f[2].len);
        if (!(d >= 0 && d <= 1)) {
            mdpm__diag(ctx, file, line, f[2].col, "distance '%.*s' is out of range [0, 1]",
                       shown, f[2].s);
            return MDPM_ERR_PARSE;
        }
        show(b1, m, x);
        show(b2, m, y);
        if (x == y) {
            if (d != 0) {
                mdpm__diag(ctx, file, line, f[2].col, "d(%s, %s) must be 0, found '%.*s'", b1,
                           b2, shown, f[2].s);
                return MDPM_ERR_PARSE;
            }
            continue;
        }
        double old = d0[(size_t)x * n + y];
        if (!isnan(old) && old != d) {
            mdpm__diag(ctx, file, line, f[2].col,
                       "d(%s, %s) given again as '%.*s'; an earlier line gave %.17g", b1, b2,
                       shown, f[2].s, old);
            return MDPM_ERR_PARSE;
        }
        d0[(size_t)x * n + y] = d0[(size_t)y * n + x] = d;
    }

    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++)
            if (isnan(d0[(size_t)x * n + y])) {
                /* Reported at the end of the input. */
                unsigned l = 1, c = 1;
                for (const char *q = text ? text : ""; q < end; q++)
                    if (*q == '\n')
                        l = add_sat(l, 1), c = 1;
                    else
                        c = add_sat(c, 1);
                show(b1, m, x);
                show(b2, m, y);
                mdpm__diag(ctx, file, l, c, "missing distance for the pair (%s, %s)", b1, b2);
                return MDPM_ERR_PARSE;
            }
    return 0;
}

typedef struct load_args {
    const mdpm_model *m;
    double *d0;
} load_args;

static int parse_loaded(mdpm_ctx *ctx, const char *text, size_t len, const char *file, void *arg)
{
    load_args *la = arg;
    return mdpm_ground_parse(ctx, text, len, file, la->m, la->d0);
}

int mdpm_ground_load(mdpm_ctx *ctx, const char *path, const mdpm_model *m, double *d0)
{
    if (!ctx)
        return MDPM_ERR_INVAL;
    if (!path) {
        mdpm__diag(ctx, "", 0, 0, "mdpm_ground_load: NULL path");
        return MDPM_ERR_INVAL;
    }
    load_args la = {m, d0};
    return mdpm__load_text(ctx, path, parse_loaded, &la);
}
