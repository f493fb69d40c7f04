/* SPDX-License-Identifier: MIT */
/*
 * bench_models.h -- the compiler benchmark's fixed, seeded models
 * (docs/performance.md, docs/generators.md), shared by bench/bench_compile.c
 * and tests/test_bench_models.c so that the test checks exactly the models
 * the benchmark times.
 */
#ifndef MDPM_BENCH_MODELS_H
#define MDPM_BENCH_MODELS_H

#include "mdpm/mdpm.h"

typedef struct bench_model {
    const char *name;
    int kind; /* 0 random, 1 clusters, 2 grid */
    uint32_t n, m;   /* states and actions (grid: width and height) */
    double lo, hi;   /* random: branching range */
    uint64_t seed;
    int quick;       /* in `bench_compile --quick` (and its --verify) */
    int cheap_ref;   /* the reference at max-iter 2 takes seconds */
} bench_model;

static const bench_model bench_models[] = {
    {"random-30x5", 0, 30, 5, 0.2, 0.4, 1, 1, 1},
    {"random-50x10", 0, 50, 10, 0.2, 0.4, 2, 1, 0},
    {"random-100x10", 0, 100, 10, 0.2, 0.4, 3, 0, 0},
    {"clusters-72x5", 1, 72, 5, 0, 0, 0, 1, 1},
    {"grid-400x4", 2, 20, 20, 0, 0, 0, 1, 1},
    {"random-200x10-5%", 0, 200, 10, 0.05, 0.05, 4, 0, 0},
};
#define BENCH_MODELS (sizeof bench_models / sizeof bench_models[0])

static inline int bench_model_make(mdpm_ctx *ctx, const bench_model *s, mdpm_model **m)
{
    return s->kind == 0   ? mdpm_gen_random(ctx, s->n, s->m, s->lo, s->hi, s->seed, m)
           : s->kind == 1 ? mdpm_gen_clusters(ctx, 0.3, m)
                          : mdpm_gen_grid(ctx, s->n, s->m, 0.0, m);
}

#endif
