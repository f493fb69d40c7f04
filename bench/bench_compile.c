/* SPDX-License-Identifier: MIT */
/*
 * bench_compile.c -- the metric compiler's benchmark suite
 * (docs/performance.md).  For each fixed, seeded model:
 *   - the fast solver at 1 thread and at all threads (bit-identical check),
 *   - the floor: one cold exact pass over all pairs with the final cost d*
 *     (the LPs the output needs: ground distance d*, --max-iter 0),
 *   - the reference solver (fresh GLPK per LP): run to completion when that
 *     is quick, else timed for a budget of seconds and extrapolated from its
 *     time per LP to the LPs a full run solves (said in the output),
 *   - with --verify: fast against reference at the same iteration count
 *     (max-iter 2), every value within 1e-9, on the --quick models; on the
 *     others the reference's three passes take hours and the check is the
 *     `bench-models` test's (GLPK on samples at every iteration).
 * Prints one TSV row per model, and `--plot FILE` writes the gnuplot data.
 * Usage: bench_compile [--quick] [--model NAME] [--budget SECONDS] [--verify] [--plot FILE]
 *   --model NAME  only the models whose name contains NAME
 *   --budget 0    skip the reference solver; a budget long enough for it to
 *                 finish compares every value of the two (ref_max_diff)
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "mdpm/mdpm.h"

#include "bench_models.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double median(double *v, int k)
{
    for (int i = 1; i < k; i++) /* insertion sort: k <= 21 */
        for (int j = i; j > 0 && v[j] < v[j - 1]; j--) {
            double t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    return k % 2 ? v[k / 2] : 0.5 * (v[k / 2 - 1] + v[k / 2]);
}

typedef struct budget {
    double t0, limit;
    uint64_t lps;
    double elapsed;
    int cancelled;
} budget;

static int stop_after(void *ud, const mdpm_progress *p)
{
    budget *b = ud;
    b->lps = p->lps_solved;
    b->elapsed = now() - b->t0;
    if (b->elapsed > b->limit) {
        b->cancelled = 1;
        return 1;
    }
    return 0;
}

/* LPs the reference solves: all but identical rows and two point masses. */
static void reference_lp_counts(const mdpm_model *m, uint64_t *per_iter, uint64_t *final)
{
    uint32_t n = m->n_states, na = m->n_actions, N = n * na;
    uint32_t *len = calloc(N, sizeof *len);
    for (uint32_t p = 0; p < N; p++)
        for (uint32_t t = 0; t < n; t++)
            len[p] += m->P[(size_t)p * n + t] > 0;
    *per_iter = *final = 0;
    for (uint32_t i = 0; i < N; i++)
        for (uint32_t j = i + 1; j < N; j++) {
            if (len[i] == 1 && len[j] == 1)
                continue;
            if (!memcmp(m->P + (size_t)i * n, m->P + (size_t)j * n, n * sizeof(double)))
                continue;
            (*final)++;
            if (i / na != j / na)
                (*per_iter)++;
        }
    free(len);
}

static int run(mdpm_ctx *ctx, const mdpm_model *m, int solver, unsigned threads, uint32_t max_iter,
               mdpm_metric **mt, double *secs, mdpm_progress_fn cb, void *ud)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.threads = threads;
    o.max_iter = max_iter;
    o.progress = cb;
    o.progress_ud = ud;
    o.progress_interval = 0.05;
    double t = now();
    int rc = mdpm_compile(ctx, m, &o, mt);
    *secs = now() - t;
    return rc;
}

int main(int argc, char **argv)
{
    int quick = 0, verify = 0;
    double limit = 20;
    const char *only = NULL;
    const char *plot = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick"))
            quick = 1;
        else if (!strcmp(argv[i], "--verify"))
            verify = 1;
        else if (!strcmp(argv[i], "--budget") && i + 1 < argc)
            limit = atof(argv[++i]);
        else if (!strcmp(argv[i], "--plot") && i + 1 < argc)
            plot = argv[++i];
        else if (!strcmp(argv[i], "--model") && i + 1 < argc)
            only = argv[++i];
        else {
            fprintf(stderr, "usage: bench_compile [--quick] [--model NAME] [--budget S] [--verify] [--plot FILE]\n");
            return 2;
        }
    }
#if defined(__GLIBC__)
    /* A steady heap: freed memory stays with the process, so that repeated
     * compiles do not each fault fresh pages in.  Those page faults are
     * real (a compile in a fresh process pays them: clusters' floor is
     * 13 ms with them, 2.3 ms without) but the same for every compile of a
     * model, and on small models they would otherwise be most of a floor. */
    mallopt(M_MMAP_THRESHOLD, 1 << 30);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
    FILE *pf = plot ? fopen(plot, "w") : NULL;
    if (pf)
        fprintf(pf, "# model\tpairs(n*m)\tfast_s\tref_s\tfloor_s\n");
    printf("model\tn\tm\titers\tfast_s\tfast_1thr_s\tfloor_s\tfast/floor\tref_s\tref_how\tspeedup\t"
           "lps_solved\tlps_warm\tlps_bounded\tlps_closed\tanchored\tpeak_MiB\toutput_MiB\tidentical\tverify\t"
           "ref_max_diff\n");
    for (size_t k = 0; k < BENCH_MODELS; k++) {
        const bench_model *s = &bench_models[k];
        if ((quick && !s->quick) || (only && !strstr(s->name, only)))
            continue;
        mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
        mdpm_model *m = NULL;
        int rc = bench_model_make(ctx, s, &m);
        if (rc) {
            fprintf(stderr, "%s: %s\n", s->name, mdpm_last_diag(ctx)->message);
            return 1;
        }
        size_t base = mdpm_ctx_mem_used(ctx);
        mdpm_metric *fast, *fast1 = NULL, *floor_mt = NULL;
        double tf, tf1, tfloor;
        if (run(ctx, m, MDPM_SOLVER_FAST, 0, 1000, &fast, &tf, NULL, NULL))
            return 1;
        size_t peak = mdpm_ctx_mem_peak(ctx) - base;
        uint64_t N = (uint64_t)m->n_states * m->n_actions, ntri = N * (N - 1) / 2;
        /* The floor: every LP of the output solved once, cold.  Those are
         * the LPs of K_{d*}; a compile with ground distance d* and no
         * iteration solves exactly them (its ground term differs, its LPs
         * do not). */
        uint32_t n = m->n_states;
        double *gm = malloc(sizeof(double) * n * n);
        for (uint32_t x = 0; x < n; x++)
            for (uint32_t y = 0; y < n; y++)
                gm[x * n + y] = mdpm_metric_state(fast, x, y);
        mdpm_compile_opts fo;
        mdpm_compile_opts_default(&fo);
        fo.ground = MDPM_GROUND_FILE;
        fo.ground_matrix = gm;
        fo.max_iter = 0;
        fo.solver = MDPM_SOLVER_FAST; /* the floor is the fast solver's pass (auto's too) */
        /* Times are medians of reps runs, interleaved (all threads, one
         * thread, floor) so that the three see the same machine and the same
         * heap; the first run above warms the heap and is not counted.  Big
         * models: one run.  fast/floor is the median of each run's own
         * ratio: this machine's speed changes by 1.5x from one second to
         * the next, and a run and the floor after it see the same speed. */
        enum { REPS = 21 };
        int reps = tf < 0.5 ? REPS : tf < 2.0 ? 5 : 1;
        double ta[REPS], tb[REPS], tc[REPS], ratio[REPS];
        ta[0] = tf;
        for (int r = 0; r < reps; r++) {
            mdpm_metric *tmp;
            if (reps > 1) {
                if (run(ctx, m, MDPM_SOLVER_FAST, 0, 1000, &tmp, &ta[r], NULL, NULL))
                    return 1;
                mdpm_metric_free(ctx, tmp);
            }
            if (run(ctx, m, MDPM_SOLVER_FAST, 1, 1000, &tmp, &tb[r], NULL, NULL))
                return 1;
            if (fast1)
                mdpm_metric_free(ctx, tmp);
            else
                fast1 = tmp;
            double t = now();
            if (mdpm_compile(ctx, m, &fo, &tmp))
                return 1;
            tc[r] = now() - t;
            if (floor_mt)
                mdpm_metric_free(ctx, tmp);
            else
                floor_mt = tmp;
        }
        free(gm);
        for (int r = 0; r < reps; r++)
            ratio[r] = ta[r] / tc[r];
        double tratio = median(ratio, reps);
        tf = median(ta, reps);
        tf1 = median(tb, reps);
        tfloor = median(tc, reps);
        int identical = !memcmp(fast->D, fast1->D, ntri * sizeof(double)) &&
                        !memcmp(fast->d, fast1->d, (size_t)n * (n - 1) / 2 * sizeof(double));
        uint64_t per_iter, final;
        reference_lp_counts(m, &per_iter, &final);
        uint64_t ref_lps = per_iter * fast->iterations + final;
        budget b = {now(), limit, 0, 0, 0};
        mdpm_metric *ref = NULL;
        double tr = NAN, ref_diff = NAN; /* max |fast - reference| when it ran to the end */
        rc = limit > 0 ? run(ctx, m, MDPM_SOLVER_REFERENCE, 0, 1000, &ref, &tr, stop_after, &b) : -1;
        char how[96];
        if (limit <= 0) {
            snprintf(how, sizeof how, "not-run");
        } else if (rc == 0) {
            snprintf(how, sizeof how, "measured");
            /* a complete reference run: compare every value with the fast one */
            ref_diff = 0;
            for (uint64_t i = 0; i < ntri; i++)
                ref_diff = fmax(ref_diff, fabs(fast->D[i] - ref->D[i]));
            for (uint64_t i = 0; i < (uint64_t)n * (n - 1) / 2; i++)
                ref_diff = fmax(ref_diff, fabs(fast->d[i] - ref->d[i]));
            if (ref->iterations != fast->iterations)
                ref_diff = INFINITY;
        } else if (rc == MDPM_ERR_INTERRUPTED && b.lps > 0) {
            tr = b.elapsed / (double)b.lps * (double)ref_lps;
            snprintf(how, sizeof how, "extrapolated(%llu LPs in %.0fs)", (unsigned long long)b.lps, b.elapsed);
        } else {
            tr = NAN;
            snprintf(how, sizeof how, "failed");
        }
        const char *vres = "-";
        if (verify && !s->quick)
            vres = "test"; /* tests/test_bench_models.c */
        if (verify && s->quick) {
            /* same iteration count on both solvers: the same mathematics */
            mdpm_metric *a, *r;
            double ta, trr;
            run(ctx, m, MDPM_SOLVER_FAST, 0, 2, &a, &ta, NULL, NULL);
            run(ctx, m, MDPM_SOLVER_REFERENCE, 0, 2, &r, &trr, NULL, NULL);
            double worst = 0;
            for (uint64_t i = 0; i < ntri; i++)
                worst = fmax(worst, fabs(a->D[i] - r->D[i]));
            vres = worst <= 1e-9 ? "ok" : "MISMATCH";
            fprintf(stderr, "%s: fast vs reference at max-iter 2: max |dD| = %.3g\n", s->name, worst);
            mdpm_metric_free(ctx, a);
            mdpm_metric_free(ctx, r);
        }
        printf("%s\t%u\t%u\t%u\t%.3f\t%.3f\t%.3f\t%.2f\t%.1f\t%s\t%.0f\t%llu\t%llu\t%llu\t%llu\t%llu\t%.1f\t%.1f\t%s\t%s\t%.3g\n",
               s->name, m->n_states, m->n_actions, fast->iterations, tf, tf1, tfloor, tratio, tr,
               how, tr / tf, (unsigned long long)fast->lps_solved, (unsigned long long)fast->lps_warm,
               (unsigned long long)fast->lps_bounded, (unsigned long long)fast->lps_skipped,
               (unsigned long long)fast->pairs_anchored,
               peak / 1048576.0, ntri * 8 / 1048576.0, identical ? "yes" : "NO", vres, ref_diff);
        fflush(stdout);
        if (pf)
            fprintf(pf, "%s\t%llu\t%.4f\t%.4f\t%.4f\n", s->name, (unsigned long long)N, tf, tr, tfloor);
        mdpm_metric_free(ctx, fast);
        mdpm_metric_free(ctx, fast1);
        mdpm_metric_free(ctx, floor_mt);
        mdpm_metric_free(ctx, ref);
        mdpm_model_free(ctx, m);
        mdpm_ctx_free(ctx);
    }
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("# process max RSS %.1f MiB\n", ru.ru_maxrss / 1024.0);
    if (pf)
        fclose(pf);
    return 0;
}
