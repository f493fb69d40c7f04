/* SPDX-License-Identifier: MIT */
/*
 * bench_runtime.c -- metric file sizes of both stores at every precision
 * for the benchmark models (bench/bench_models.h) and a 200x8 model at 5 %
 * branching, and the cost of classifying every state from a 20-sample
 * demonstration from each store.
 *
 * Sizes depend on the counts only (n, m, the transition supports, names),
 * not on the distances, and a real compile of these models takes minutes;
 * so d* is a stand-in pseudometric with the compiled metric's shape (half
 * the Euclidean distance of random points in the unit square, plus the
 * ground term) and the pairs store's D random values.  The states store's
 * transport problems are then those of the real transition rows.
 * Prints medians over repeated runs, and the states/pairs ratio measured
 * in the same run (the machine is shared and noisy).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_models.h"
#include "mdpm/mdpm.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static uint64_t rng = 42;
static double urand(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng >> 11) / 9007199254740992.0;
}

/* Median seconds to classify every state from demo. */
static double classify_all(const mdpm_rt_metric *v, const mdpm_rt_demo *demo, int reps)
{
    double t[32], sink = 0;
    mdpm_real nhat[64], pi[64];
    for (int r = 0; r < reps; r++) {
        double t0 = now();
        for (uint32_t x = 0; x < v->n_states; x++) {
            mdpm_rt_classify(v, demo, (mdpm_real)0.1, (mdpm_real)1e-3, x, nhat, pi);
            sink += pi[0];
        }
        t[r] = now() - t0;
    }
    if (sink < 0)
        printf("impossible\n");
    qsort(t, (size_t)reps, sizeof t[0], cmp);
    return t[reps / 2];
}

static int bench(mdpm_ctx *ctx, const char *name, mdpm_model *md, int timing)
{
    uint32_t n = md->n_states, m = md->n_actions, N = n * m;
    size_t ns = (size_t)n * (n - 1) / 2, np = (size_t)N * (N - 1) / 2;
    double *px = malloc(sizeof(double) * 2 * n), *d = malloc(sizeof(double) * (ns ? ns : 1));
    double *D = malloc(sizeof(double) * (np ? np : 1)), *d0 = malloc(sizeof(double) * n * n);
    if (!px || !d || !D || !d0 || mdpm_ground_compute(ctx, md, MDPM_GROUND_HOPS, d0))
        return 1;
    for (uint32_t i = 0; i < 2 * n; i++)
        px[i] = urand();
    for (uint32_t x = 0, k = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++, k++)
            d[k] = 0.1 * d0[x * n + y] + 0.45 * hypot(px[2 * x] - px[2 * y], px[2 * x + 1] - px[2 * y + 1]);
    for (size_t i = 0; i < np; i++)
        D[i] = urand();
    mdpm_metric mt;
    memset(&mt, 0, sizeof mt);
    mt.n_states = n, mt.n_actions = m, mt.d = d, mt.D = D, mt.gamma = 0.9, mt.ground_weight = 0.1;
    mt.tol = 1e-6, mt.iterations = 1, mt.bound_valid = 1, mt.converged = 1, mt.ground = MDPM_GROUND_HOPS;
    static const char *pn[] = {"", "f32", "u16", "u8"};
    size_t sz[2][4];
    double tm[2][4] = {{0}};
    uint32_t K = 0;
    for (int store = 0; store < 2; store++)
        for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
            mdpm_encode_opts o;
            mdpm_encode_opts_default(&o);
            o.precision = prec;
            o.store = store ? MDPM_STORE_STATES : MDPM_STORE_PAIRS;
            o.names = md;
            o.model = md;
            uint8_t *buf;
            size_t len;
            if (mdpm_metric_encode_opts(ctx, &mt, &o, &buf, &len)) {
                mdpm_diag_print(ctx, stderr);
                return 1;
            }
            sz[store][prec] = len;
            if (timing) {
                mdpm_rt_metric v;
                size_t wl = MDPM_RT_STATES_WORKSPACE(n);
                void *work = malloc(wl);
                if (mdpm_rt_open_states(&v, buf, len, work, wl))
                    return 1;
                if (store)
                    K = mdpm_rt_max_support(&v);
                mdpm_rt_sample st[20];
                mdpm_rt_demo demo;
                mdpm_rt_demo_init(&demo, st, 20);
                for (uint32_t i = 0; i < 20; i++)
                    mdpm_rt_demo_add(&demo, &v, (i * 37u + 5u) % n, (i * 3u) % m);
                tm[store][prec] = classify_all(&v, &demo, store ? 3 : 21);
                free(work);
            }
            mdpm_buffer_free(ctx, buf, len);
        }
    for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
        printf("%s\t%ux%u\t%s\t%zu\t%zu\t%.1f", name, n, m, pn[prec], sz[0][prec], sz[1][prec],
               (double)sz[0][prec] / (double)sz[1][prec]);
        if (timing)
            printf("\t%u\t%.3f\t%.3f\t%.0f", K, tm[0][prec] * 1e3, tm[1][prec] * 1e3,
                   tm[1][prec] / tm[0][prec]);
        printf("\n");
    }
    free(px);
    free(d);
    free(D);
    free(d0);
    return 0;
}

int main(int argc, char **argv)
{
    int quick = argc > 1 && !strcmp(argv[1], "--quick");
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    setvbuf(stdout, NULL, _IOLBF, 0);
    printf("runtime benchmark: file sizes of both stores; classifying every state from a 20-sample\n"
           "demonstration, sigma 0.1 (median of 21 runs pairs, 3 runs states; host double runtime)\n");
    printf("model\tn x m\tprecision\tpairs_bytes\tstates_bytes\tpairs/states\tmax_support"
           "\tpairs_ms\tstates_ms\tstates/pairs\n");
    for (size_t i = 0; i < BENCH_MODELS; i++) {
        if (quick && !bench_models[i].quick)
            continue;
        mdpm_model *md;
        /* Timing where the supports are small (the states store's use);
         * the 20-40 % branching models have supports of 10-80 states. */
        int timing = bench_models[i].lo <= 0.05 || bench_models[i].kind != 0 || bench_models[i].n <= 30;
        if (bench_model_make(ctx, &bench_models[i], &md) || bench(ctx, bench_models[i].name, md, timing))
            return 1;
        mdpm_model_free(ctx, md);
    }
    mdpm_model *md;
    if (mdpm_gen_random(ctx, 200, 8, 0.05, 0.05, 1, &md) || bench(ctx, "random-200x8-5%", md, 1))
        return 1;
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
    return 0;
}
