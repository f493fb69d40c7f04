/* SPDX-License-Identifier: MIT */
/* layout.c -- a policy drawn as a grid of arrows, as text or SVG. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli.h"
#include "layout.h"

void layout_parse(const char *cmd, const char *s, uint32_t n_states, uint32_t *cols, uint32_t *rows)
{
    char *end;
    unsigned long c = strtoul(s, &end, 10), r = 0;
    int ok = end != s && (*end == 'x' || *end == 'X') && s[0] >= '0' && s[0] <= '9';
    if (ok) {
        const char *t = end + 1;
        r = strtoul(t, &end, 10);
        ok = end != t && !*end && t[0] >= '0' && t[0] <= '9';
    }
    if (!ok || c < 1 || r < 1 || c > 4096 || r > 4096)
        cli_usage_error(cmd, "--layout must be COLSxROWS with 1..4096 each, got '%s'", s);
    if (n_states && (uint64_t)c * r != n_states)
        cli_usage_error(cmd, "--layout %lux%lu has %lu cells, but the %s has %u state%s", c, r, c * r,
                        strcmp(cmd, "classify") ? "model" : "metric", n_states, n_states == 1 ? "" : "s");
    *cols = (uint32_t)c;
    *rows = (uint32_t)r;
}

static const struct {
    const char *name, *glyph;
} arrows[] = {{"up", "\xe2\x86\x91"},   {"north", "\xe2\x86\x91"}, {"down", "\xe2\x86\x93"},
              {"south", "\xe2\x86\x93"}, {"left", "\xe2\x86\x90"},  {"west", "\xe2\x86\x90"},
              {"right", "\xe2\x86\x92"}, {"east", "\xe2\x86\x92"}};

static int is_alnum(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

static int used(char (*g)[8], uint32_t upto, const char *s)
{
    for (uint32_t b = 0; b < upto; b++)
        if (!strcmp(g[b], s))
            return 1;
    return 0;
}

int layout_glyphs(const layout_policy *p, char (*g)[8])
{
    int shared = 0;
    for (uint32_t a = 0; a < p->n_actions; a++) {
        const char *name = p->action_names ? p->action_names[a] : NULL;
        g[a][0] = 0;
        if (!name) {
            snprintf(g[a], 8, "%u", a % 10);
            shared |= a >= 10;
            continue;
        }
        for (size_t i = 0; i < sizeof arrows / sizeof arrows[0] && !g[a][0]; i++)
            if (!strcasecmp(name, arrows[i].name))
                snprintf(g[a], 8, "%s", arrows[i].glyph);
        if (g[a][0]) {
            shared |= used(g, a, g[a]);
            continue;
        }
        /* its first letter or digit (never a control byte or a partial
         * UTF-8 sequence); when an earlier action has it, the next of its
         * own that none has, then any free letter or digit */
        char first = 0;
        for (const char *c = name; *c; c++)
            if (is_alnum(*c)) {
                char t[2] = {*c, 0};
                if (!first)
                    first = *c;
                if (!used(g, a, t)) {
                    memcpy(g[a], t, 2);
                    break;
                }
            }
        if (!first) {
            snprintf(g[a], 8, "*");
            shared |= used(g, a, "*");
            continue;
        }
        if (g[a][0] != first)
            shared = 1;
        static const char pool[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
        for (const char *c = pool; !g[a][0] && *c; c++) {
            char t[2] = {*c, 0};
            if (!used(g, a, t))
                memcpy(g[a], t, 2);
        }
        if (!g[a][0]) {
            g[a][0] = first, g[a][1] = 0;
            shared = 1;
        }
    }
    return shared;
}

/* -1: a tie ('?'); LAYOUT_ALL: every action is right there ('*', e.g. an
 * absorbing goal in solve's optimal policy) */
static const char *glyph(char (*g)[8], int32_t action)
{
    return action == LAYOUT_ALL ? "*" : action < 0 ? "?" : g[action];
}

int layout_text(FILE *f, const layout_policy *p, uint32_t cols, uint32_t rows)
{
    char (*g)[8] = malloc((p->n_actions ? p->n_actions : 1) * sizeof *g);
    if (!g)
        return 1;
    int shared = layout_glyphs(p, g);
    for (uint32_t r = 0; r < rows; r++) {
        for (uint32_t c = 0; c < cols; c++) {
            uint64_t x = (uint64_t)r * cols + c;
            if (x >= p->n_states) {
                fputs("   ", f);
                continue;
            }
            int mk = p->marked && p->marked[x];
            fprintf(f, "%c%s%c", mk ? '[' : ' ', glyph(g, p->action[x]), mk ? ']' : ' ');
        }
        fputc('\n', f);
    }
    if (shared) {
        /* first letters would have collided: say which glyph is which action */
        fputs("legend:", f);
        for (uint32_t a = 0; a < p->n_actions; a++) {
            char num[16];
            snprintf(num, sizeof num, "%u", a);
            fprintf(f, "%s %s %s", a ? "," : "", g[a],
                    p->action_names ? cli_esc(p->action_names[a]) : num);
        }
        fputc('\n', f);
    }
    free(g);
    return ferror(f);
}

/* A growing text buffer (the SVG is written in one atomic step). */
typedef struct sbuf {
    char *s;
    size_t n, cap;
    int failed;
} sbuf;

static void sb_printf(sbuf *b, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        size_t room = b->cap - b->n;
        int k = b->failed ? 0 : vsnprintf(b->s ? b->s + b->n : NULL, room, fmt, ap);
        va_end(ap);
        if (b->failed || k < 0) {
            b->failed = 1;
            return;
        }
        if ((size_t)k < room) {
            b->n += (size_t)k;
            return;
        }
        size_t cap = (b->cap + (size_t)k + 1) * 2;
        char *t = realloc(b->s, cap);
        if (!t) {
            b->failed = 1;
            return;
        }
        b->s = t;
        b->cap = cap;
    }
}

int layout_svg(mdpm_ctx *ctx, const char *cmd, const char *path, const layout_policy *p,
               uint32_t cols, uint32_t rows)
{
    enum { CELL = 40 };
    sbuf b = {0};
    char (*g)[8] = malloc((p->n_actions ? p->n_actions : 1) * sizeof *g);
    if (!g) {
        fprintf(stderr, "mdpm %s: out of memory drawing %s\n", cmd, cli_esc(path));
        return 1;
    }
    layout_glyphs(p, g);
    double floor = p->n_actions ? 1.0 / p->n_actions : 0;
    sb_printf(&b,
              "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
              "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%u\" height=\"%u\" "
              "font-family=\"sans-serif\" font-size=\"22\" text-anchor=\"middle\">\n",
              cols * CELL, rows * CELL);
    for (uint32_t x = 0; x < p->n_states; x++) {
        uint32_t r = x / cols, c = x % cols;
        double t = p->top ? p->top[x] : 1;
        /* shade: 0 at a uniform posterior, 1 when one action has all the mass */
        double s = floor < 1 ? (t - floor) / (1 - floor) : 1;
        s = s < 0 ? 0 : s > 1 ? 1 : s;
        int mk = p->marked && p->marked[x];
        sb_printf(&b,
                  "<rect x=\"%u\" y=\"%u\" width=\"%d\" height=\"%d\" fill=\"rgb(%d,%d,255)\" "
                  "stroke=\"%s\" stroke-width=\"%d\"/>\n",
                  c * CELL, r * CELL, CELL, CELL, (int)(255 - 175 * s + 0.5), (int)(255 - 115 * s + 0.5),
                  mk ? "black" : "#bbb", mk ? 3 : 1);
        sb_printf(&b, "<text x=\"%u\" y=\"%u\">%s</text>\n", c * CELL + CELL / 2, r * CELL + 29,
                  glyph(g, p->action[x]));
    }
    sb_printf(&b, "</svg>\n");
    int rc = 1;
    if (b.failed)
        fprintf(stderr, "mdpm %s: out of memory drawing %s\n", cmd, path);
    else if (mdpm_write_atomic(ctx, path, b.s, b.n))
        mdpm_diag_print(ctx, stderr);
    else
        rc = 0;
    free(b.s);
    free(g);
    return rc;
}
