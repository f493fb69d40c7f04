/* SPDX-License-Identifier: MIT */
/* layout.h -- a policy drawn as a grid: text arrows and SVG (mdpm classify,
 * score and solve --layout / --svg). */
#ifndef MDPM_LAYOUT_H
#define MDPM_LAYOUT_H

#include <stdint.h>
#include <stdio.h>

#include "mdpm/mdpm.h"

/* A policy to draw: state x sits in row x / cols, column x % cols (the
 * order of `mdpm gen grid`).  action[x] is the chosen action, or -1 for a
 * tie ('?'); marked[x] (may be NULL) flags a demonstrated state; top[x]
 * (may be NULL: 1) the top posterior probability, which shades SVG cells.
 * action_names[a] may be NULL: the action's index is drawn. */
/* layout_policy.action: an action, -1 for a tie ('?'), LAYOUT_ALL where
 * every action is optimal ('*') */
#define LAYOUT_ALL (-2)

typedef struct layout_policy {
    uint32_t n_states, n_actions;
    const char *const *action_names;
    const int32_t *action;
    const uint8_t *marked;
    const double *top;
} layout_policy;

/* Parse COLSxROWS (both >= 1, at most 4096 cells per side, and cols * rows
 * = n_states unless n_states is 0: the syntax only, checked right after the
 * options); on failure print a usage error for `cmd` and exit 2. */
void layout_parse(const char *cmd, const char *s, uint32_t n_states, uint32_t *cols,
                  uint32_t *rows);

/* The glyph of every action into g[0..n_actions-1]: an arrow for
 * up/down/left/right and north/south/east/west (any case), otherwise its
 * first letter or digit, or when an earlier action has that one its next
 * letter or digit that none has (grab g, give i), then any free one; '*'
 * when it has none; the index's last digit for an unnamed action.  Returns
 * 1 when a first letter was taken (or two actions still share a glyph):
 * the text then needs a legend.  A tie is drawn "?". */
int layout_glyphs(const layout_policy *p, char (*g)[8]);

/* Rows of cells: " X " or "[X]" for a demonstrated state, "   " past the
 * last state; then, when layout_glyphs says so, one line "legend: G NAME,
 * ...".  Returns nonzero on a write error. */
int layout_text(FILE *f, const layout_policy *p, uint32_t cols, uint32_t rows);

/* The same as an SVG image written atomically to `path`; each cell's blue
 * is the top probability (white at 1/n_actions or less), demonstrated cells
 * framed.  Prints the reason and returns nonzero on failure. */
int layout_svg(mdpm_ctx *ctx, const char *cmd, const char *path, const layout_policy *p,
               uint32_t cols, uint32_t rows);

#endif
