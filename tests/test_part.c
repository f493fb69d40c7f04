/*
 * test_part.c -- the pieces of a compile spread over processes
 * (mdpm_part.h): the streamed metric-file writer against
 * mdpm_metric_encode(), byte for byte.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
