/* SPDX-License-Identifier: MIT */
/*
 * test_part.c -- a compile split into parts (mdpm_part.h) against the whole
 * compile, without MPI: each part runs in a thread of its own, and the
 * parts' sync callbacks meet at a barrier.  d* and D from the parts must be
 * the whole compile's to the bit, and the file the streamed writer puts
 * together from them mdpm_metric_encode()'s file byte for byte; resumes
 * from the parts' alternating checkpoints too.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "mdpm/mdpm.h"
#include "mdpm/mdpm_part.h"

#define MAXP 8

typedef struct job job;
typedef struct part_run {
    job *j;
    unsigned r;
    mdpm_ctx *ctx;
    mdpm_part part;
    mdpm_metric *mt;
    int rc;
    char ck[2][128];
} part_run;

struct job {
    const mdpm_model *m;
    mdpm_compile_opts o;
    unsigned np;
    uint32_t bounds[MAXP + 1];
    pthread_barrier_t bar;
    double *tri, change[MAXP];
    uint64_t sums[MAXP][2];
    uint32_t stop_at; /* interrupt every part after this iteration (0: never) */
    part_run p[MAXP];
};

static int sync_cb(void *ud, mdpm_part_sync *s)
{
    part_run *pr = ud;
    job *j = pr->j;
    memcpy(j->tri + s->first, s->d + s->first, s->count * sizeof(double));
    j->change[pr->r] = s->change;
    j->sums[pr->r][0] = s->sums[0], j->sums[pr->r][1] = s->sums[1];
    pthread_barrier_wait(&j->bar);
    size_t nt = (size_t)j->m->n_states * (j->m->n_states - 1) / 2;
    memcpy(s->d, j->tri, nt * sizeof(double));
    s->change = 0, s->sums[0] = s->sums[1] = 0;
    for (unsigned r = 0; r < j->np; r++) {
        s->change = fmax(s->change, j->change[r]);
        s->sums[0] += j->sums[r][0], s->sums[1] += j->sums[r][1];
    }
    pthread_barrier_wait(&j->bar); /* nobody writes before everyone has read */
    return 0;
}

static int stop_cb(void *ud, uint32_t k, const double *prev, const double *d)
{
    (void)prev, (void)d;
    return k == ((part_run *)ud)->j->stop_at;
}

static void *run_part(void *arg)
{
    part_run *pr = arg;
    mdpm_compile_opts o = pr->j->o;
    if (o.checkpoint_path) {
        o.checkpoint_path = pr->ck[0];
        pr->part.checkpoint_alt = pr->ck[1];
    }
    if (pr->j->stop_at)
        o.on_iterate = stop_cb, o.on_iterate_ud = pr;
    pr->rc = mdpm_compile_part(pr->ctx, pr->j->m, &o, &pr->part, &pr->mt);
    return NULL;
}

/* Run the job's parts; 0 when every part succeeded. */
static int run_job(job *j, uint32_t resume_iter)
{
    size_t nt = (size_t)j->m->n_states * (j->m->n_states - 1) / 2;
    j->tri = calloc(nt ? nt : 1, sizeof(double));
    assert_non_null(j->tri);
    pthread_barrier_init(&j->bar, NULL, j->np);
    pthread_t th[MAXP];
    for (unsigned r = 0; r < j->np; r++) {
        part_run *pr = &j->p[r];
        pr->j = j, pr->r = r;
        pr->ctx = mdpm_ctx_new(NULL, NULL);
        memset(&pr->part, 0, sizeof pr->part);
        pr->part.x0 = j->bounds[r], pr->part.x1 = j->bounds[r + 1];
        pr->part.sync = sync_cb, pr->part.ud = pr;
        pr->part.resume_iter = resume_iter;
        pr->mt = NULL;
        snprintf(pr->ck[0], sizeof pr->ck[0], "test_part.ck.%u.%u.a", (unsigned)getpid(), r);
        snprintf(pr->ck[1], sizeof pr->ck[1], "test_part.ck.%u.%u.b", (unsigned)getpid(), r);
        assert_int_equal(pthread_create(&th[r], NULL, run_part, pr), 0);
    }
    int bad = 0;
    for (unsigned r = 0; r < j->np; r++) {
        pthread_join(th[r], NULL);
        bad |= j->p[r].rc != 0;
    }
    pthread_barrier_destroy(&j->bar);
    free(j->tri);
    return bad;
}

static void free_job(job *j)
{
    for (unsigned r = 0; r < j->np; r++) {
        mdpm_metric_free(j->p[r].ctx, j->p[r].mt);
        mdpm_ctx_free(j->p[r].ctx);
        remove(j->p[r].ck[0]);
        remove(j->p[r].ck[1]);
    }
}

/* The parts' d* and D against the whole compile's, to the bit, and the
 * streamed file against mdpm_metric_encode()'s. */
static void check_against(job *j, mdpm_ctx *ctx, const mdpm_metric *whole, int precision)
{
    uint32_t n = j->m->n_states;
    size_t nt = (size_t)n * (n - 1) / 2;
    uint64_t at = 0;
    double mx = 0;
    for (unsigned r = 0; r < j->np; r++) {
        const mdpm_metric *mt = j->p[r].mt;
        assert_memory_equal(mt->d, whole->d, nt * sizeof(double));
        assert_int_equal(mt->iterations, whole->iterations);
        assert_true(j->p[r].part.pairs_first == at);
        assert_memory_equal(mt->D, whole->D + at, j->p[r].part.pairs_count * sizeof(double));
        at += j->p[r].part.pairs_count;
        for (uint64_t k = 0; k < j->p[r].part.pairs_count; k++)
            mx = fmax(mx, mt->D[k]);
    }
    uint64_t N = (uint64_t)n * j->m->n_actions;
    assert_true(at == N * (N - 1) / 2);
    uint8_t *buf;
    size_t len;
    assert_int_equal(mdpm_metric_encode(ctx, whole, j->m, precision, &buf, &len), 0);
    char path[64];
    snprintf(path, sizeof path, "test_part.%u.mdpm", (unsigned)getpid());
    mdpm_writer *w;
    assert_int_equal(mdpm_writer_open(ctx, path, j->p[0].mt, j->m, precision, mx, &w), 0);
    for (unsigned r = 0; r < j->np; r++) /* in pieces of 1000 */
        for (uint64_t k = 0; k < j->p[r].part.pairs_count; k += 1000) {
            uint64_t c = j->p[r].part.pairs_count - k < 1000 ? j->p[r].part.pairs_count - k : 1000;
            assert_int_equal(mdpm_writer_pairs(w, j->p[r].mt->D + k, (size_t)c), 0);
        }
    assert_int_equal(mdpm_writer_commit(w), 0);
    uint8_t *got;
    size_t glen;
    assert_int_equal(mdpm_read_file(ctx, path, &got, &glen), 0);
    assert_int_equal(glen, len);
    assert_memory_equal(got, buf, len);
    mdpm_buffer_free(ctx, got, glen);
    mdpm_buffer_free(ctx, buf, len);
    remove(path);
}

typedef struct tmodel {
    const char *name;
    int kind; /* 0 file, 1 random, 2 clusters, 3 slippery grid */
    uint32_t a, b;
} tmodel;

static mdpm_model *make(mdpm_ctx *ctx, const tmodel *t)
{
    mdpm_model *m = NULL;
    char path[512];
    int rc;
    if (t->kind == 0) {
        const char *dir = getenv("MDPM_EXAMPLES");
        snprintf(path, sizeof path, "%s/%s", dir ? dir : "examples", t->name);
        rc = mdpm_model_load(ctx, path, NULL, &m);
    } else if (t->kind == 1) {
        rc = mdpm_gen_random(ctx, t->a, t->b, 0.2, 0.4, 1, &m);
    } else if (t->kind == 2) {
        rc = mdpm_gen_clusters(ctx, 0.3, &m);
    } else {
        rc = mdpm_gen_grid(ctx, t->a, t->b, 0.2, &m);
    }
    assert_int_equal(rc, 0);
    return m;
}

static const tmodel models[] = {
    {"fig1.mdp", 0, 0, 0}, {"grid.mdp", 0, 0, 0}, {"random", 1, 30, 5},
    {"clusters", 2, 0, 0}, {"grid-8x8-slip", 3, 8, 8},
};

/* Parts from the planner and from every split point of a small model. */
static void test_parts_bit_identical(void **st)
{
    (void)st;
    static const unsigned counts[] = {1, 2, 3, 5};
    for (size_t t = 0; t < sizeof models / sizeof models[0]; t++)
        for (int variant = 0; variant < 3; variant++) {
            mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
            mdpm_model *m = make(ctx, &models[t]);
            job j;
            memset(&j, 0, sizeof j);
            j.m = m;
            mdpm_compile_opts_default(&j.o);
            j.o.threads = variant == 1 ? 2 : 1;
            if (variant == 2)
                j.o.reward_weight = 0.05, j.o.gamma = 0.8;
            mdpm_metric *whole;
            assert_int_equal(mdpm_compile(ctx, m, &j.o, &whole), 0);
            for (size_t c = 0; c < sizeof counts / sizeof counts[0]; c++) {
                j.np = counts[c];
                assert_int_equal(mdpm_part_plan(ctx, m, j.np, j.bounds), 0);
                assert_int_equal(j.bounds[0], 0);
                assert_int_equal(j.bounds[j.np], m->n_states);
                assert_int_equal(run_job(&j, 0), 0);
                check_against(&j, ctx, whole, c % 2 ? MDPM_PREC_U16 : MDPM_PREC_F32);
                free_job(&j);
            }
            mdpm_metric_free(ctx, whole);
            mdpm_model_free(ctx, m);
            mdpm_ctx_free(ctx);
        }
}

/* Interrupted after iteration 7 with checkpoints every 2 (files: 4 and 6),
 * one part's later file lost: the parts agree on 4 and resume to the whole
 * compile's answer. */
static void test_parts_resume(void **st)
{
    (void)st;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    tmodel t = {"grid-8x8-slip", 3, 8, 8};
    mdpm_model *m = make(ctx, &t);
    job j;
    memset(&j, 0, sizeof j);
    j.m = m;
    mdpm_compile_opts_default(&j.o);
    j.o.threads = 1;
    mdpm_metric *whole;
    assert_int_equal(mdpm_compile(ctx, m, &j.o, &whole), 0);
    j.np = 3;
    assert_int_equal(mdpm_part_plan(ctx, m, j.np, j.bounds), 0);
    j.o.checkpoint_path = "set per part";
    j.o.checkpoint_every = 2;
    j.stop_at = 7;
    assert_int_not_equal(run_job(&j, 0), 0);
    for (unsigned r = 0; r < j.np; r++) {
        assert_int_equal(j.p[r].rc, MDPM_ERR_INTERRUPTED);
        mdpm_metric_free(j.p[r].ctx, j.p[r].mt);
        mdpm_ctx_free(j.p[r].ctx);
    }
    uint32_t it, rows[2];
    assert_int_equal(mdpm_checkpoint_probe(ctx, j.p[1].ck[0], &it, rows), 0);
    assert_int_equal(it, 4);
    assert_int_equal(rows[0], j.bounds[1]);
    assert_int_equal(rows[1], j.bounds[2]);
    assert_int_equal(mdpm_checkpoint_probe(ctx, j.p[1].ck[1], &it, rows), 0);
    assert_int_equal(it, 6);
    remove(j.p[1].ck[1]);
    j.stop_at = 0;
    j.o.resume = 1;
    /* two parts cannot resume three parts' files (other rows) */
    j.np = 2;
    assert_int_equal(mdpm_part_plan(ctx, m, j.np, j.bounds), 0);
    assert_int_not_equal(run_job(&j, 4), 0);
    for (unsigned r = 0; r < j.np; r++) {
        assert_int_equal(j.p[r].rc, MDPM_ERR_INVAL);
        mdpm_ctx_free(j.p[r].ctx);
    }
    j.np = 3;
    assert_int_equal(mdpm_part_plan(ctx, m, j.np, j.bounds), 0);
    assert_int_equal(run_job(&j, 4), 0);
    check_against(&j, ctx, whole, MDPM_PREC_U16);
    free_job(&j);
    mdpm_metric_free(ctx, whole);
    mdpm_model_free(ctx, m);
    mdpm_ctx_free(ctx);
}

/* --solver auto, the default, on a chain: the whole compile runs policy
 * iteration, which does not split, and the parts run the fast solver: they
 * give its answer to the bit (not a refusal, not pi's answer). */
static void test_parts_auto(void **st)
{
    (void)st;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *m;
    assert_int_equal(mdpm_gen_random(ctx, 40, 1, 0.08, 0.15, 5, &m), 0);
    job j;
    memset(&j, 0, sizeof j);
    j.m = m;
    mdpm_compile_opts_default(&j.o);
    assert_int_equal(j.o.solver, MDPM_SOLVER_AUTO);
    mdpm_metric *whole;
    assert_int_equal(mdpm_compile(ctx, m, &j.o, &whole), 0);
    assert_true(whole->policy_iteration);
    mdpm_metric_free(ctx, whole);
    mdpm_compile_opts fast = j.o;
    fast.solver = MDPM_SOLVER_FAST;
    assert_int_equal(mdpm_compile(ctx, m, &fast, &whole), 0);
    j.np = 2;
    assert_int_equal(mdpm_part_plan(ctx, m, j.np, j.bounds), 0);
    assert_int_equal(run_job(&j, 0), 0);
    for (unsigned r = 0; r < j.np; r++)
        assert_false(j.p[r].mt->policy_iteration);
    check_against(&j, ctx, whole, MDPM_PREC_U16);
    free_job(&j);
    mdpm_metric_free(ctx, whole);
    mdpm_model_free(ctx, m);
    mdpm_ctx_free(ctx);
}

/* The streamed writer alone, from a whole compile: the bytes of
 * mdpm_metric_encode() at every precision, with and without names; a
 * value above the stated maximum, too few values, or an abort leave no
 * file. */
static void test_writer(void **st)
{
    (void)st;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    tmodel t = {"grid.mdp", 0, 0, 0};
    mdpm_model *m = make(ctx, &t);
    mdpm_metric *mt;
    assert_int_equal(mdpm_compile(ctx, m, NULL, &mt), 0);
    uint64_t N = (uint64_t)m->n_states * m->n_actions, np = N * (N - 1) / 2;
    double mx = 0;
    for (uint64_t k = 0; k < np; k++)
        mx = fmax(mx, mt->D[k]);
    char path[64];
    snprintf(path, sizeof path, "test_writer.%u.mdpm", (unsigned)getpid());
    static const int precs[] = {MDPM_PREC_F32, MDPM_PREC_U16, MDPM_PREC_U8};
    for (int p = 0; p < 3; p++)
        for (int names = 0; names < 2; names++) {
            uint8_t *buf, *got;
            size_t len, glen;
            assert_int_equal(mdpm_metric_encode(ctx, mt, names ? m : NULL, precs[p], &buf, &len), 0);
            mdpm_writer *w;
            assert_int_equal(mdpm_writer_open(ctx, path, mt, names ? m : NULL, precs[p], mx, &w), 0);
            for (uint64_t k = 0; k < np; k += 7)
                assert_int_equal(mdpm_writer_pairs(w, mt->D + k, (size_t)(np - k < 7 ? np - k : 7)), 0);
            assert_int_equal(mdpm_writer_commit(w), 0);
            assert_int_equal(mdpm_read_file(ctx, path, &got, &glen), 0);
            assert_int_equal(glen, len);
            assert_memory_equal(got, buf, len);
            mdpm_buffer_free(ctx, got, glen);
            mdpm_buffer_free(ctx, buf, len);
            remove(path);
        }
    mdpm_writer *w;
    /* a value above the maximum it was opened with */
    assert_int_equal(mdpm_writer_open(ctx, path, mt, m, MDPM_PREC_U16, mx / 2, &w), 0);
    assert_int_equal(mdpm_writer_pairs(w, mt->D, (size_t)np), MDPM_ERR_VALUE);
    mdpm_writer_abort(w);
    assert_int_not_equal(access(path, F_OK), 0);
    /* too few values */
    assert_int_equal(mdpm_writer_open(ctx, path, mt, m, MDPM_PREC_U16, mx, &w), 0);
    assert_int_equal(mdpm_writer_pairs(w, mt->D, (size_t)np - 1), 0);
    assert_int_not_equal(mdpm_writer_commit(w), 0);
    assert_int_not_equal(access(path, F_OK), 0);
    /* too many */
    assert_int_equal(mdpm_writer_open(ctx, path, mt, m, MDPM_PREC_U16, mx, &w), 0);
    assert_int_equal(mdpm_writer_pairs(w, mt->D, (size_t)np), 0);
    assert_int_not_equal(mdpm_writer_pairs(w, mt->D, 1), 0);
    mdpm_writer_abort(w);
    assert_int_not_equal(access(path, F_OK), 0);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, m);
    mdpm_ctx_free(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_writer),
        cmocka_unit_test(test_parts_bit_identical),
        cmocka_unit_test(test_parts_resume),
        cmocka_unit_test(test_parts_auto),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
