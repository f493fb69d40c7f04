/* SPDX-License-Identifier: MIT */
/*
 * offs.h -- the compiler's per-LP offsets into packed arrays (not
 * installed): the stored bases and the closed forms of lpterm.c.
 */
#ifndef MDPM_OFFS_H
#define MDPM_OFFS_H

#include <stddef.h>
#include <stdint.h>

#include "base/internal.h"

/* Per-LP offsets into a packed array, in two levels: LP k's is
 * blk[k >> sh] + rel[k], with 16-bit rel and sh chosen (offs_alloc()) so
 * that a block's offsets fit them.  One u64 per LP was the largest single
 * item of a compile's memory (two of them: 16 of ~68 bytes per LP on a
 * slippery grid); this is 2 bytes and a fraction. */
typedef struct offs {
    uint64_t *blk;
    uint16_t *rel;
    unsigned sh;
} offs;

static inline uint64_t offs_at(const offs *o, size_t k) { return o->blk[k >> o->sh] + o->rel[k]; }

/* Set in increasing k, each LP's entries at most `most` (offs_alloc()). */
static inline void offs_set(offs *o, size_t k, uint64_t v)
{
    if (!(k & (((size_t)1 << o->sh) - 1)))
        o->blk[k >> o->sh] = v;
    o->rel[k] = (uint16_t)(v - o->blk[k >> o->sh]);
}

/* For count offsets (LPs + 1), each LP taking at most `most` entries:
 * the largest block (at most 4096 LPs) whose last offset fits 16 bits. */
static inline int offs_alloc(offs *o, mdpm_arena *arena, size_t count, uint64_t most)
{
    unsigned sh = 0;
    while (sh < 12 && (((uint64_t)2 << sh) - 1) * most <= 0xFFFFu)
        sh++;
    o->sh = sh;
    o->blk = mdpm__arena_array(arena, (count >> sh) + 1, sizeof(uint64_t));
    o->rel = mdpm__arena_array(arena, count, sizeof(uint16_t));
    return o->blk && o->rel ? MDPM_OK : MDPM_ERR_NOMEM;
}

#endif
