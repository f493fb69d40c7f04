/* SPDX-License-Identifier: MIT */
/*
 * test_ground.c -- ground distances: hops on hand-drawn graphs, zero-one,
 * and the user file (formats/ground-distance.md).
 */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm.h"

static int setup(void **state)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    assert_non_null(ctx);
    *state = ctx;
    return 0;
}

static int teardown(void **state)
{
    mdpm_ctx *ctx = *state;
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0);
    mdpm_ctx_free(ctx);
    return 0;
}

static mdpm_model *parse(mdpm_ctx *ctx, const char *text)
{
    mdpm_model *m = NULL;
    int rc = mdpm_model_parse(ctx, text, strlen(text), "g.mdp", NULL, &m);
    if (rc)
        mdpm_diag_print(ctx, stderr);
    assert_int_equal(rc, 0);
    return m;
}

/* Compare d0 with the hand-worked matrix `want` (hop counts over `scale`). */
static void check(const double *d0, const double *want, uint32_t n, double scale)
{
    for (uint32_t i = 0; i < n * n; i++) {
        double w = want[i] < 0 ? 1.0 : want[i] / scale; /* -1: unreachable */
        if (fabs(d0[i] - w) > 1e-15)
            fprintf(stderr, "d0(%u,%u) = %.17g, want %.17g\n", i / n, i % n, d0[i], w);
        assert_true(fabs(d0[i] - w) <= 1e-15);
    }
}

static void test_hops_path(void **state)
{
    mdpm_ctx *ctx = *state;
    /* 0 -> 1 -> 2 -> 3 (3 loops): the path 0-1-2-3, longest distance 3. */
    mdpm_model *m = parse(ctx, "states: 4\nactions: 1\n"
                               "T: 0 : 0 : 1 1\nT: 0 : 1 : 2 1\nT: 0 : 2 : 3 1\nT: 0 : 3 : 3 1\n");
    double d0[16];
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, d0), 0);
    const double want[16] = {0, 1, 2, 3, 1, 0, 1, 2, 2, 1, 0, 1, 3, 2, 1, 0};
    check(d0, want, 4, 3.0);
    mdpm_model_free(ctx, m);
}

static void test_hops_disconnected(void **state)
{
    mdpm_ctx *ctx = *state;
    /* Component 0-1-2 (longest 2) and the isolated state 3. */
    mdpm_model *m = parse(ctx, "states: 4\nactions: 1\n"
                               "T: 0 : 0 : 1 1\nT: 0 : 1 : 2 1\nT: 0 : 2 : 2 1\nT: 0 : 3 : 3 1\n");
    double d0[16];
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, d0), 0);
    const double want[16] = {0, 1, 2, -1, 1, 0, 1, -1, 2, 1, 0, -1, -1, -1, -1, 0};
    check(d0, want, 4, 2.0);
    mdpm_model_free(ctx, m);
}

static void test_hops_directed_both_ways(void **state)
{
    mdpm_ctx *ctx = *state;
    /* Action 0 stays put.  Action 1: 1 -> 0 (half) and 2 -> 1 only; nothing
     * leaves 0 towards 2, yet 0 and 2 are two hops apart undirected. */
    mdpm_model *m = parse(ctx, "states: 3\nactions: 2\nT: 0 identity\n"
                               "T: 1 : 0 : 0 1\nT: 1 : 1 0.5 0.5 0\nT: 1 : 2 : 1 1\n");
    double d0[9];
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, d0), 0);
    const double want[9] = {0, 1, 2, 1, 0, 1, 2, 1, 0};
    check(d0, want, 3, 2.0);
    mdpm_model_free(ctx, m);

    /* A star: leaves 1..3 all point at 0.  Leaves are 2 apart, max 2. */
    m = parse(ctx, "states: 4\nactions: 1\nT: 0 : * : 0 1\n");
    double s0[16];
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, s0), 0);
    const double star[16] = {0, 1, 1, 1, 1, 0, 2, 2, 1, 2, 0, 2, 1, 2, 2, 0};
    check(s0, star, 4, 2.0);
    mdpm_model_free(ctx, m);
}

static void test_hops_degenerate(void **state)
{
    mdpm_ctx *ctx = *state;
    /* Only self loops: no finite distance above 0, so divide by 1. */
    mdpm_model *m = parse(ctx, "states: 3\nactions: 2\nT: * identity\n");
    double d0[9];
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, d0), 0);
    const double want[9] = {0, -1, -1, -1, 0, -1, -1, -1, 0};
    check(d0, want, 3, 1.0);
    mdpm_model_free(ctx, m);

    m = parse(ctx, "states: 1\nactions: 1\nT: 0 identity\n");
    double one = 7;
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, &one), 0);
    assert_true(one == 0.0);
    mdpm_model_free(ctx, m);
}

static void test_zero_one_and_kinds(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = parse(ctx, "states: 3\nactions: 1\nT: 0 : * : 0 1\n");
    double d0[9];
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_ZERO_ONE, d0), 0);
    const double want[9] = {0, 1, 1, 1, 0, 1, 1, 1, 0};
    assert_memory_equal(d0, want, sizeof want);
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_FILE, d0), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_ground_compute(ctx, m, 99, d0), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_ground_compute(ctx, m, MDPM_GROUND_HOPS, NULL), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_ground_compute(ctx, NULL, MDPM_GROUND_HOPS, d0), MDPM_ERR_INVAL);
    mdpm_model_free(ctx, m);
}

/* ------------------------------------------------------------ the file */

static const char *ABC = "states: a b c\nactions: 1\nT: 0 uniform\n";

static void test_file_valid(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = parse(ctx, ABC);
    double d0[9];
    const char *text = "# x y d\n"
                       "a\tb\t0.5\n"
                       "b c 0.25   # trailing comment\n"
                       "\n"
                       "   \t\n"
                       "0 2 1\n"
                       "a a 0\n"
                       "b a 0.5\n"; /* repeated, same value: fine */
    assert_int_equal(mdpm_ground_parse(ctx, text, strlen(text), "g.tsv", m, d0), 0);
    const double want[9] = {0, 0.5, 1, 0.5, 0, 0.25, 1, 0.25, 0};
    assert_memory_equal(d0, want, sizeof want);
    mdpm_model_free(ctx, m);

    /* Indices only, CRLF, no final newline. */
    m = parse(ctx, "states: 3\nactions: 1\nT: 0 uniform\n");
    const char *crlf = "0 1 0.1\r\n1 2 0.2\r\n0 2 0.3";
    assert_int_equal(mdpm_ground_parse(ctx, crlf, strlen(crlf), "g.tsv", m, d0), 0);
    const double w2[9] = {0, 0.1, 0.3, 0.1, 0, 0.2, 0.3, 0.2, 0};
    assert_memory_equal(d0, w2, sizeof w2);
    mdpm_model_free(ctx, m);

    /* One state: nothing to give. */
    m = parse(ctx, "states: 1\nactions: 1\nT: 0 identity\n");
    assert_int_equal(mdpm_ground_parse(ctx, "", 0, "g.tsv", m, d0), 0);
    assert_true(d0[0] == 0.0);
    mdpm_model_free(ctx, m);
}

static void gbad_n(mdpm_ctx *ctx, const mdpm_model *m, const char *text, size_t len,
                   unsigned line, unsigned col, const char *needle)
{
    double d0[9];
    int rc = mdpm_ground_parse(ctx, text, len, "g.tsv", m, d0);
    const mdpm_diag *d = mdpm_last_diag(ctx);
    if (rc != MDPM_ERR_PARSE || d->line != line || d->col != col || !strstr(d->message, needle)) {
        fprintf(stderr, "on input:\n%.*s\nwanted %u:%u \"%s\", got %d: ", (int)len, text, line,
                col, needle, rc);
        mdpm_diag_print(ctx, stderr);
    }
    assert_int_equal(rc, MDPM_ERR_PARSE);
    assert_string_equal(d->file, "g.tsv");
    assert_int_equal(d->line, line);
    assert_int_equal(d->col, col);
    assert_non_null(strstr(d->message, needle));
}

static void gbad(mdpm_ctx *ctx, const mdpm_model *m, const char *text, unsigned line,
                 unsigned col, const char *needle)
{
    gbad_n(ctx, m, text, strlen(text), line, col, needle);
}

static void test_file_invalid(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = parse(ctx, ABC);
    gbad(ctx, m, "a b 1.5\n", 1, 5, "'1.5' is out of range [0, 1]");
    gbad(ctx, m, "a b -0.1\n", 1, 5, "out of range");
    gbad(ctx, m, "a b nan\n", 1, 5, "non-finite");
    gbad(ctx, m, "a b -inf\n", 1, 5, "non-finite");
    gbad(ctx, m, "a b 1e999\n", 1, 5, "not finite");
    gbad(ctx, m, "a b x\n", 1, 5, "malformed number 'x'");
    gbad(ctx, m, "a\tb\t0.5.1\n", 1, 5, "malformed");
    gbad(ctx, m, "# c\na a 0.5\n", 2, 5, "d(a, a) must be 0");
    gbad(ctx, m, "a b 0.5\nb a 0.25\n", 2, 5, "d(b, a) given again as '0.25'");
    gbad(ctx, m, "a b 0.5\nb c 0.5\n", 3, 1, "missing distance for the pair (a, c)");
    gbad(ctx, m, "a b 0.5\nb c 0.5", 2, 8, "missing distance for the pair (a, c)");
    gbad(ctx, m, "", 1, 1, "missing distance for the pair (a, b)");
    gbad(ctx, m, "a d 0.5\n", 1, 3, "unknown state 'd'");
    gbad(ctx, m, "  a 3 0.5\n", 1, 5, "state index '3' out of range 0..2");
    gbad(ctx, m, "a b\n", 1, 4, "expected 3 fields 'x y d', found 2");
    gbad(ctx, m, "a b # 0.5\n", 1, 4, "found 2");
    gbad(ctx, m, "a b 0.5 x\n", 1, 9, "fourth field");
    static const char nul[] = "a b 0.5\nb\0 c 1\n";
    gbad_n(ctx, m, nul, sizeof nul - 1, 2, 2, "NUL byte");
    mdpm_model_free(ctx, m);

    m = parse(ctx, "states: 3\nactions: 1\nT: 0 uniform\n");
    gbad(ctx, m, "0 1 0.5\na 2 0.5\n", 2, 1, "no names");
    mdpm_model_free(ctx, m);
}

static void test_file_load(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = parse(ctx, ABC);
    double d0[9];
    char path[1024];
    const char *dir = getenv("MDPM_TEST_DATA");
    snprintf(path, sizeof path, "%s/ground/abc.tsv", dir ? dir : "tests/data");
    int rc = mdpm_ground_load(ctx, path, m, d0);
    if (rc)
        mdpm_diag_print(ctx, stderr);
    assert_int_equal(rc, 0);
    const double want[9] = {0, 0.25, 1, 0.25, 0, 0.75, 1, 0.75, 0};
    assert_memory_equal(d0, want, sizeof want);

    snprintf(path, sizeof path, "%s/ground/abc-missing.tsv", dir ? dir : "tests/data");
    assert_int_equal(mdpm_ground_load(ctx, path, m, d0), MDPM_ERR_PARSE);
    assert_string_equal(mdpm_last_diag(ctx)->file, path);
    assert_int_equal(mdpm_last_diag(ctx)->line, 4);
    assert_int_equal(mdpm_last_diag(ctx)->col, 1);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "(b, c)"));

    snprintf(path, sizeof path, "%s/ground/nope.tsv", dir ? dir : "tests/data");
    assert_int_equal(mdpm_ground_load(ctx, path, m, d0), MDPM_ERR_IO);
    mdpm_model_free(ctx, m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_hops_path, setup, teardown),
        cmocka_unit_test_setup_teardown(test_hops_disconnected, setup, teardown),
        cmocka_unit_test_setup_teardown(test_hops_directed_both_ways, setup, teardown),
        cmocka_unit_test_setup_teardown(test_hops_degenerate, setup, teardown),
        cmocka_unit_test_setup_teardown(test_zero_one_and_kinds, setup, teardown),
        cmocka_unit_test_setup_teardown(test_file_valid, setup, teardown),
        cmocka_unit_test_setup_teardown(test_file_invalid, setup, teardown),
        cmocka_unit_test_setup_teardown(test_file_load, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
