/* SPDX-License-Identifier: MIT */
/*
 * test_model.c -- the Cassandra MDP reader and writer (formats/cassandra-mdp.md).
 * Expected values are worked out by hand in the comments next to them.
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

/* ------------------------------------------------------------ helpers */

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
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0); /* every model was freed */
    mdpm_ctx_free(ctx);
    return 0;
}

static double P_(const mdpm_model *m, uint32_t s, uint32_t a, uint32_t t)
{
    return m->P[((size_t)s * m->n_actions + a) * m->n_states + t];
}
static double R_(const mdpm_model *m, uint32_t s, uint32_t a, uint32_t t)
{
    return m->R[((size_t)s * m->n_actions + a) * m->n_states + t];
}
static double r_(const mdpm_model *m, uint32_t s, uint32_t a)
{
    return m->r[(size_t)s * m->n_actions + a];
}

static int parse_tol(mdpm_ctx *ctx, const char *text, double tol, mdpm_model **m)
{
    mdpm_parse_opts o;
    mdpm_parse_opts_default(&o);
    o.prob_tol = tol;
    return mdpm_model_parse(ctx, text, strlen(text), "t.mdp", &o, m);
}

static mdpm_model *ok(mdpm_ctx *ctx, const char *text)
{
    mdpm_model *m = NULL;
    int rc = mdpm_model_parse(ctx, text, strlen(text), "t.mdp", NULL, &m);
    if (rc) {
        fprintf(stderr, "unexpected failure %d on:\n%s\n", rc, text);
        mdpm_diag_print(ctx, stderr);
    }
    assert_int_equal(rc, 0);
    assert_non_null(m);
    assert_string_equal(mdpm_last_diag(ctx)->message, "");
    return m;
}

/* Parse `len` bytes expecting `code` at line:col with `needle` in the message. */
static void bad_n(mdpm_ctx *ctx, const char *text, size_t len, double tol, int code, unsigned line,
                  unsigned col, const char *needle)
{
    mdpm_model *m = (mdpm_model *)&m; /* must be reset to NULL */
    mdpm_parse_opts o;
    mdpm_parse_opts_default(&o);
    o.prob_tol = tol;
    int rc = mdpm_model_parse(ctx, text, len, "t.mdp", &o, &m);
    const mdpm_diag *d = mdpm_last_diag(ctx);
    if (rc != code || d->line != line || d->col != col || !strstr(d->message, needle)) {
        fprintf(stderr, "on input:\n%.*s\nwanted %d at %u:%u containing \"%s\", got %d: ", (int)len,
                text, code, line, col, needle, rc);
        mdpm_diag_print(ctx, stderr);
    }
    assert_int_equal(rc, code);
    assert_null(m);
    assert_string_equal(d->file, "t.mdp");
    assert_int_equal(d->line, line);
    assert_int_equal(d->col, col);
    assert_non_null(strstr(d->message, needle));
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0);
}

static void bad(mdpm_ctx *ctx, const char *text, unsigned line, unsigned col, const char *needle)
{
    bad_n(ctx, text, strlen(text), 1e-5, MDPM_ERR_PARSE, line, col, needle);
}

/* -------------------------------------------------------------- forms */

static void test_sparse(void **state)
{
    mdpm_ctx *ctx = *state;
    const char *text = "states: 3\n"
                       "actions: 2\n"
                       "T: 0 : 0 : 1 0.25\n"
                       "T: 0 : 0 : 2 0.75\n"
                       "T: 0 : 1 : 1 1.0\n"
                       "T: 0 : 2 : 0 1\n"
                       "T: 1 : * : 2 1.0\n"
                       "R: 0 : 0 : 1 4\n"
                       "R: 0 : 0 : 2 -2\n"
                       "R: 1 : * : * 1.5\n";
    mdpm_model *m = ok(ctx, text);
    assert_int_equal(m->n_states, 3);
    assert_int_equal(m->n_actions, 2);
    assert_true(m->discount == 1.0); /* default */
    assert_int_equal(m->values_cost, 0);
    assert_null(m->state_names);
    assert_null(m->action_names);
    assert_null(m->start);
    assert_true(m->source_hash == mdpm_fnv1a64(text, strlen(text)));
    assert_true(P_(m, 0, 0, 0) == 0.0);
    assert_true(P_(m, 0, 0, 1) == 0.25);
    assert_true(P_(m, 0, 0, 2) == 0.75);
    assert_true(P_(m, 1, 0, 1) == 1.0);
    assert_true(P_(m, 2, 0, 0) == 1.0);
    for (uint32_t s = 0; s < 3; s++) {
        assert_true(P_(m, s, 1, 2) == 1.0);
        assert_true(P_(m, s, 1, 0) == 0.0);
        for (uint32_t t = 0; t < 3; t++)
            assert_true(R_(m, s, 1, t) == 1.5);
    }
    assert_true(R_(m, 0, 0, 1) == 4.0);
    assert_true(R_(m, 0, 0, 2) == -2.0);
    assert_true(R_(m, 0, 0, 0) == 0.0);  /* missing R entries are 0 */
    assert_true(r_(m, 0, 0) == -0.5);    /* .25*4 + .75*-2 */
    assert_true(r_(m, 1, 0) == 0.0);
    assert_true(r_(m, 2, 1) == 1.5);
    mdpm_model_free(ctx, m);
}

static void test_row_matrix_identity_uniform(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = ok(ctx, "states: 2\nactions: 3\n"
                            "T: 0 identity\n"
                            "T: 1 uniform\n"
                            "T: 2\n0.1 0.9\n0.6 0.4\n"
                            "T: 1 : 1\n0.3 0.7\n"); /* overrides one row of uniform */
    assert_true(P_(m, 0, 0, 0) == 1.0 && P_(m, 0, 0, 1) == 0.0);
    assert_true(P_(m, 1, 0, 0) == 0.0 && P_(m, 1, 0, 1) == 1.0);
    assert_true(P_(m, 0, 1, 0) == 0.5 && P_(m, 0, 1, 1) == 0.5);
    assert_true(P_(m, 1, 1, 0) == 0.3 && P_(m, 1, 1, 1) == 0.7);
    assert_true(P_(m, 0, 2, 0) == 0.1 && P_(m, 0, 2, 1) == 0.9);
    assert_true(P_(m, 1, 2, 0) == 0.6 && P_(m, 1, 2, 1) == 0.4);
    mdpm_model_free(ctx, m);

    /* T: a : s uniform, and "uniform" over three states. */
    m = ok(ctx, "states: 3\nactions: 1\nT: 0 : * uniform\n");
    for (uint32_t s = 0; s < 3; s++)
        for (uint32_t t = 0; t < 3; t++)
            assert_true(fabs(P_(m, s, 0, t) - 1.0 / 3.0) < 1e-15);
    mdpm_model_free(ctx, m);
}

static void test_wildcards_and_overrides(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = ok(ctx, "states: a b c\nactions: x y\n"
                            "T: * : * : * 0\n"   /* every row zero (and touched) */
                            "T: * : a : b 1.0\n" /* (a,x) (a,y) -> b */
                            "T: x : * : c 1\n"   /* (*,x) -> c; (a,x) now b and c */
                            "T: x : a : b 0\n"   /* (a,x) -> c only */
                            "T: y : b : * 0.5\n" /* (b,y) = .5 .5 .5 */
                            "T: y : b : a 0\n"   /* (b,y) = 0 .5 .5 */
                            "T: y : c uniform\n"
                            "R: * : * : * : * 1\n"
                            "R: x : * : c 2\n"
                            "R: y : b : * -3\n"
                            "R: * : a : b 7\n");
    enum { a, b, c, x = 0, y = 1 };
    const double want[3][2][3] = {
        {{0, 0, 1}, {0, 1, 0}},
        {{0, 0, 1}, {0, 0.5, 0.5}},
        {{0, 0, 1}, {1.0 / 3, 1.0 / 3, 1.0 / 3}},
    };
    for (int s = 0; s < 3; s++)
        for (int act = 0; act < 2; act++)
            for (int t = 0; t < 3; t++)
                assert_true(fabs(P_(m, s, act, t) - want[s][act][t]) < 1e-15);
    assert_true(R_(m, a, x, a) == 1 && R_(m, a, x, b) == 7 && R_(m, a, x, c) == 2);
    assert_true(R_(m, b, y, a) == -3 && R_(m, b, y, c) == -3);
    assert_true(R_(m, a, y, b) == 7 && R_(m, c, y, a) == 1);
    assert_true(r_(m, a, x) == 2.0);  /* P(a,x,c) R(x,a,c) = 1*2 */
    assert_true(r_(m, a, y) == 7.0);  /* P(a,y,b) R(y,a,b) */
    assert_true(r_(m, b, x) == 2.0);
    assert_true(r_(m, b, y) == -3.0); /* .5*-3 + .5*-3 */
    assert_true(fabs(r_(m, c, y) - 1.0) < 1e-15);
    assert_string_equal(m->state_names[2], "c");
    assert_string_equal(m->action_names[1], "y");
    mdpm_model_free(ctx, m);
}

static void test_names_comments_colons(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = ok(ctx, "# leading comment\n"
                            "discount:0.95 values :reward # trailing\n"
                            "states:  s0 s1\n"
                            "actions : go\n"
                            "T:go:s0:s1 1.0   # attached colons\n"
                            "T : 0 : 1 : s0 0.5\n"
                            "\tT: go :s1: 1 0.5#comment attached\n"
                            "R:0:s0:1 10\n");
    assert_true(m->discount == 0.95);
    assert_true(P_(m, 0, 0, 1) == 1.0 && P_(m, 0, 0, 0) == 0.0);
    assert_true(P_(m, 1, 0, 0) == 0.5 && P_(m, 1, 0, 1) == 0.5);
    assert_true(r_(m, 0, 0) == 10.0);
    assert_true(r_(m, 1, 0) == 0.0);
    mdpm_model_free(ctx, m);

    /* A name list may span lines and ends at the next keyword + ':'. */
    m = ok(ctx, "states: T R\n  start\nactions: states\n"
                "T: states : T : R 1\nT: states : R : start 1\nT: states : start : T 1\n");
    assert_int_equal(m->n_states, 3);
    assert_string_equal(m->state_names[2], "start");
    assert_string_equal(m->action_names[0], "states");
    assert_true(P_(m, 2, 0, 0) == 1.0);
    mdpm_model_free(ctx, m);

    /* CRLF line ends. */
    m = ok(ctx, "states: 1\r\nactions: 1\r\nT: 0 identity\r\n");
    assert_true(P_(m, 0, 0, 0) == 1.0);
    mdpm_model_free(ctx, m);
}

static void check_start(mdpm_ctx *ctx, const char *line, double s0, double s1, double s2)
{
    char text[256];
    snprintf(text, sizeof text, "states: a b c\n%s\nactions: 1\nT: 0 uniform\n", line);
    mdpm_model *m = ok(ctx, text);
    assert_non_null(m->start);
    assert_true(fabs(m->start[0] - s0) < 1e-15);
    assert_true(fabs(m->start[1] - s1) < 1e-15);
    assert_true(fabs(m->start[2] - s2) < 1e-15);
    mdpm_model_free(ctx, m);
}

static void test_start(void **state)
{
    mdpm_ctx *ctx = *state;
    check_start(ctx, "start: 0.2 0.3 0.5", 0.2, 0.3, 0.5);
    check_start(ctx, "start: 0 1 0", 0, 1, 0); /* integers as probabilities */
    check_start(ctx, "start: b", 0, 1, 0);
    check_start(ctx, "start: 2", 0, 0, 1); /* a lone integer is a state */
    check_start(ctx, "start: uniform", 1.0 / 3, 1.0 / 3, 1.0 / 3);
    check_start(ctx, "start include: a c", 0.5, 0, 0.5);
    check_start(ctx, "start include: a 2 a", 0.5, 0, 0.5);
    check_start(ctx, "start exclude: a", 0, 0.5, 0.5);
    check_start(ctx, "start exclude : 1\n", 0.5, 0, 0.5);
    check_start(ctx, "start include: *", 1.0 / 3, 1.0 / 3, 1.0 / 3);
    check_start(ctx, "start:0.5 0.25\n0.25", 0.5, 0.25, 0.25);

    /* One state: "1.0" is a probability, "0" the state. */
    mdpm_model *m = ok(ctx, "states: 1\nstart: 1.0\nactions: 1\nT: 0 identity\n");
    assert_true(m->start[0] == 1.0);
    mdpm_model_free(ctx, m);
    m = ok(ctx, "states: 1\nstart: 0\nactions: 1\nT: 0 identity\n");
    assert_true(m->start[0] == 1.0);
    mdpm_model_free(ctx, m);
}

static void test_reward_forms(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = ok(ctx, "states: 2\nactions: 1\nT: 0 uniform\n"
                            "R: 0\n1 2\n3 4\n"     /* start x end */
                            "R: 0 : 1\n-1 2\n"     /* row of end states */
                            "R: 0 : 0 : 1 : * 3\n"); /* observation field '*' */
    assert_true(R_(m, 0, 0, 0) == 1 && R_(m, 0, 0, 1) == 3);
    assert_true(R_(m, 1, 0, 0) == -1 && R_(m, 1, 0, 1) == 2);
    assert_true(r_(m, 0, 0) == 2.0); /* .5*1 + .5*3 */
    assert_true(r_(m, 1, 0) == 0.5); /* .5*-1 + .5*2 */
    mdpm_model_free(ctx, m);

    m = ok(ctx, "states: 2\nactions: 1\nR: * : * 1e-3 -2.5e+2\nT: 0 identity\n");
    assert_true(R_(m, 0, 0, 0) == 1e-3 && R_(m, 1, 0, 1) == -250.0);
    assert_true(r_(m, 0, 0) == 1e-3 && r_(m, 1, 0) == -250.0);
    mdpm_model_free(ctx, m);
}

static void test_cost(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = ok(ctx, "values: cost\nstates: 2\nactions: 1\nT: 0 : 0 0.5 0.5\n"
                            "T: 0 : 1 : 1 1\nR: 0 : 0 : 0 5\nR: 0 : 0 : 1 -1\nR: 0 : 1 : 1 0\n");
    assert_int_equal(m->values_cost, 1);
    assert_true(R_(m, 0, 0, 0) == -5.0);
    assert_true(R_(m, 0, 0, 1) == 1.0);
    assert_true(R_(m, 1, 0, 1) == 0.0 && !signbit(R_(m, 1, 0, 1))); /* no -0 */
    assert_true(r_(m, 0, 0) == -2.0);                               /* .5*-5 + .5*1 */
    mdpm_model_free(ctx, m);
}

static void test_renormalize_and_tol(void **state)
{
    mdpm_ctx *ctx = *state;
    const char *near = "states: 2\nactions: 1\nT: 0 : 0 0.5 0.499995\nT: 0 : 1 : 1 1\n";
    mdpm_model *m = ok(ctx, near); /* |0.999995 - 1| = 5e-6 <= 1e-5 */
    assert_true(fabs(P_(m, 0, 0, 0) - 0.5 / 0.999995) < 1e-15);
    assert_true(fabs(P_(m, 0, 0, 1) - 0.499995 / 0.999995) < 1e-15);
    assert_true(fabs(P_(m, 0, 0, 0) + P_(m, 0, 0, 1) - 1.0) < 1e-15);
    mdpm_model_free(ctx, m);
    /* A tighter tolerance rejects the same file, at the T token of line 3. */
    bad_n(ctx, near, strlen(near), 1e-6, MDPM_ERR_PARSE, 3, 1, "sum to 0.999995");
    bad_n(ctx, near, strlen(near), 0.0, MDPM_ERR_PARSE, 3, 1, "T: 0 : 0");

    /* A looser one accepts what the default refuses. */
    const char *far = "states: 2\nactions: 1\nT: 0 : 0 0.5 0.499\nT: 0 : 1 : 1 1\n";
    bad(ctx, far, 3, 1, "sum to 0.999");
    assert_int_equal(parse_tol(ctx, far, 1e-2, &m), 0);
    assert_true(fabs(P_(m, 0, 0, 1) - 0.499 / 0.999) < 1e-15);
    mdpm_model_free(ctx, m);

    /* Single entries may exceed 1 by prob_tol. */
    const char *over = "states: 1\nactions: 1\nT: 0 : 0 : 0 1.000001\n";
    m = ok(ctx, over);
    assert_true(P_(m, 0, 0, 0) == 1.0); /* divided by its sum */
    mdpm_model_free(ctx, m);
    bad_n(ctx, over, strlen(over), 1e-7, MDPM_ERR_PARSE, 3, 14, "out of range");

    /* Bad tolerances. */
    assert_int_equal(parse_tol(ctx, near, -1, &m), MDPM_ERR_INVAL);
    assert_int_equal(parse_tol(ctx, near, NAN, &m), MDPM_ERR_INVAL);
    assert_int_equal(parse_tol(ctx, near, 1.0, &m), MDPM_ERR_INVAL);
    assert_null(m);
}

/* ------------------------------------------------------------- errors */

#define PRE "states: 2\nactions: 1\n" /* lines 1-2; statements start on line 3 */

static void test_errors_preamble(void **state)
{
    mdpm_ctx *ctx = *state;
    bad(ctx, "", 1, 1, "missing 'states:'");
    bad(ctx, "   # only a comment", 1, 20, "missing 'states:'");
    bad(ctx, "states: 2\n", 2, 1, "missing 'actions:'");
    bad(ctx, "observations: 2\n", 1, 1, "MDP reader");
    bad(ctx, PRE "observations: 3\n", 3, 1, "--ignore-observations");
    bad(ctx, PRE "O: 0 : 0 : 0 1.0\n", 3, 1, "POMDP");
    bad(ctx, "states: 2\nstates: 3\n", 2, 1, "duplicate 'states:' line (the first is at line 1)");
    bad(ctx, "discount: 0.5\ndiscount: 0.5\n", 2, 1, "duplicate 'discount:'");
    bad(ctx, "values: cost\nvalues: cost\n", 2, 1, "duplicate 'values:'");
    bad(ctx, "states: 1\nactions: 1\nT: 0 identity\ndiscount: 0.5\n", 4, 1,
        "must come before all T: and R: lines");
    bad(ctx, "states: 1\nactions: 1\nR: 0 : 0 : 0 1\nstart: 0\n", 4, 1, "must come before");
    bad(ctx, "states 2\n", 1, 8, "expected ':' after 'states'");
    bad(ctx, "states: 0\n", 1, 9, "at least one state");
    bad(ctx, "states: 2.0\n", 1, 9, "plain decimal digits");
    bad(ctx, "actions: +2\n", 1, 10, "plain decimal digits");
    bad(ctx, "states:\nactions: 2\n", 2, 1, "expected a count or a list of state names");
    bad(ctx, "states:", 1, 8, "found end of input");
    bad(ctx, "states: a 1b\n", 1, 11, "may not begin with a digit");
    bad(ctx, "states: a -x\n", 1, 11, "may not begin");
    bad(ctx, "states: a .x\n", 1, 11, "may not begin");
    bad(ctx, "states: a * b\n", 1, 11, "wildcard");
    bad(ctx, "states: a uniform\n", 1, 11, "reserved");
    bad(ctx, "actions: go identity\n", 1, 13, "reserved");
    bad(ctx, "states: a b a\n", 1, 13, "duplicate state name 'a' (also state 0)");
    bad(ctx, "states: a : b\n", 1, 11, "unexpected ':'");
    bad(ctx, "values: profit\n", 1, 9, "expected 'reward' or 'cost'");
    bad(ctx, "discount: 1.5\n", 1, 11, "out of range [0, 1]");
    bad(ctx, "discount: -0.1\n", 1, 11, "out of range");
    bad(ctx, "discount: abc\n", 1, 11, "expected a number after 'discount:'");
    bad(ctx, "discount: 0.9.1\n", 1, 11, "malformed number");
    bad(ctx, PRE "foo\n", 3, 1, "unexpected 'foo'");
    bad(ctx, PRE ":\n", 3, 1, "unexpected ':'");
    bad(ctx, "states: 2\nT: 0 identity\n", 2, 1, "before the 'actions:' line");
    bad(ctx, "actions: 2\nR: 0 : 0 : 0 1\n", 2, 1, "before the 'states:' line");
}

static void test_errors_T(void **state)
{
    mdpm_ctx *ctx = *state;
    bad(ctx, PRE, 3, 1, "missing row: no T: line gives action 0 in state 0");
    bad(ctx, PRE "T: 0 : 0 : 0 1.0\n", 4, 1, "action 0 in state 1");
    bad(ctx, "states: a b\nactions: x y\nT: x identity\n", 4, 1, "action y in state a");
    /* Row sum: reported at the last T line that touched the row (line 5). */
    bad(ctx, PRE "T: 0 : 0 : 0 0.5\nT: 0 : 1 uniform\n  T: * : 0 : 1 0.25\n", 5, 3,
        "probabilities of T: 0 : 0 sum to 0.75 (must be 1 within 1e-05)");
    bad(ctx, "states: a b\nactions: go\nT: go uniform\nT: go : b : a 0.75\n", 4, 1,
        "T: go : b sum to 1.25");
    bad(ctx, "states: a b\nactions: 1\nT: 0 : a : c 1.0\n", 3, 12, "unknown state 'c'");
    bad(ctx, PRE "T: 0 : 2 : 0 1.0\n", 3, 8, "state index '2' out of range 0..1");
    bad(ctx, PRE "T: 1 : 0 : 0 1.0\n", 3, 4, "action index '1' out of range 0..0");
    bad(ctx, PRE "T: 99999999999999999999999 : 0 : 0 1\n", 3, 4, "out of range 0..0");
    bad(ctx, PRE "T: go : 0 : 0 1\n", 3, 4, "unknown action 'go' (actions were declared as a count");
    bad(ctx, PRE "T: 0.5 : 0 : 0 1\n", 3, 4, "expected an action name, index or '*'");
    bad(ctx, PRE "T 0 : 0 : 0 1\n", 3, 3, "expected ':' after 'T', found '0'");
    bad(ctx, PRE "T: : 0 : 0 1\n", 3, 4, "expected an action after 'T:', found ':'");
    bad(ctx, PRE "T: 0 :", 3, 7, "expected a state after 'T: a :', found end of input");
    bad(ctx, PRE "T: 0 : 0 :\nT: 0 identity\n", 4, 1, "found the statement 'T'");
    bad(ctx, PRE "T: 0 : 0 : 1\n", 4, 1, "expected a probability for T: 0 : 0 : 1");
    bad(ctx, PRE "T: 0 : 0 0.5\nT: 0 : 1 uniform\n", 4, 1,
        "expected 2 probabilities for row of T: 0 : 0, found 1 before 'T'");
    bad(ctx, PRE "T: 0\n0.5 0.5\n1.0\n", 6, 1,
        "expected 4 probabilities for matrix of T: 0, found 3 before end of input");
    bad(ctx, PRE "T: 0 : 0 identity\n", 3, 10, "found 0 before 'identity'");
    bad(ctx, PRE "T: 0 : 0 : 0 1.5\n", 3, 14, "probability '1.5' is out of range [0, 1]");
    bad(ctx, PRE "T: 0 : 0 : 0 -0.1\n", 3, 14, "out of range");
    bad(ctx, PRE "T: 0 : 0 0.5 -inf\n", 3, 14, "non-finite number '-inf'");
    bad(ctx, PRE "T: 0 : 0 0.5 nan\n", 3, 14, "non-finite number 'nan'");
    bad(ctx, "states: 1\nactions: 1\nT: 0 : 0 : 0 1.0 0.5\n", 3, 18, "unexpected number '0.5'");
}

static void test_errors_R_numbers(void **state)
{
    mdpm_ctx *ctx = *state;
    bad(ctx, PRE "R: 0 : 0 : 0 1e999\n", 3, 14, "'1e999' is out of range (not finite)");
    bad(ctx, PRE "R: 0 : 0 : 0 -1e400\n", 3, 14, "not finite");
    bad(ctx, PRE "R: 0 : 0 : 0 -inf\n", 3, 14, "non-finite number '-inf'");
    bad(ctx, PRE "R: 0 : 0 : 0 +nan\n", 3, 14, "non-finite number '+nan'");
    bad(ctx, PRE "R: 0 : 0 : 0 inf\n", 3, 14, "non-finite number 'inf'");
    bad(ctx, PRE "R: 0 : 0 : 0 Infinity\n", 3, 14, "non-finite");
    bad(ctx, PRE "R: 0 : 0 : 0 1.2.3\n", 3, 14, "malformed number '1.2.3'");
    bad(ctx, PRE "R: 0 : 0 : 0 0x10\n", 3, 14, "malformed number '0x10'");
    bad(ctx, PRE "R: 0 : 0 : 0 1e\n", 3, 14, "malformed");
    bad(ctx, PRE "R: 0 : 0 : 0 .\n", 3, 14, "malformed");
    bad(ctx, PRE "R: 0 : 0 : 0 --1\n", 3, 14, "malformed");
    bad(ctx, PRE "R: 0 : 0 : 0 : 1 5\n", 3, 16, "observation field of 'R:' must be '*'");
    bad(ctx, PRE "R: 0 : 0 : 0 :", 3, 15, "found end of input");
    bad(ctx, PRE "R: 0 : 0 : 0 abc\n", 3, 14, "expected a value for R: 0 : 0 : 0");
    bad(ctx, PRE "R: 0 : 1\n5\n", 5, 1, "expected 2 values for row of R: 0 : 1, found 1");
    bad(ctx, PRE "R: 0\n1 2 3 x\n", 4, 7, "expected 4 values for matrix of R: 0, found 3");
    bad(ctx, PRE "R 0\n", 3, 3, "expected ':' after 'R'");
    /* Long numbers are fine (no fixed buffer), malformed long ones too. */
    char text[600];
    int w = snprintf(text, sizeof text, PRE "R: 0 : 0 : 0 0.");
    memset(text + w, '0', 300);
    snprintf(text + w + 300, sizeof text - (size_t)w - 300, "5x\n");
    bad(ctx, text, 3, 14, "malformed number");
    /* 0.000...0025 (300 zeros) = 2.5e-301, read through a heap copy. */
    snprintf(text + w + 300, sizeof text - (size_t)w - 300, "25\nT: 0 identity\n");
    mdpm_model *m = ok(ctx, text);
    assert_true(R_(m, 0, 0, 0) == 2.5e-301);
    mdpm_model_free(ctx, m);
}

static void test_errors_start(void **state)
{
    mdpm_ctx *ctx = *state;
    bad(ctx, "start: 0\nstates: 2\n", 1, 1, "'start' before the 'states:' line");
    bad(ctx, "states: 2\nstart: 0.5 0.4\n", 2, 1, "start probabilities sum to 0.9");
    bad(ctx, "states: 2\nstart: 0.5\n", 3, 1, "expected 2 probabilities for 'start:', found 1");
    bad(ctx, "states: 2\nstart: 5\n", 2, 8, "start state index '5' out of range 0..1");
    bad(ctx, "states: 1\nstart: 1\n", 2, 8, "needs a decimal point");
    bad(ctx, "states: a b\nstart: c\n", 2, 8, "unknown state 'c'");
    bad(ctx, "states: 2\nstart: 1.5 -0.5\n", 2, 8, "out of range");
    bad(ctx, "states: 2\nstart:\nactions: 1\n", 3, 1, "expected probabilities, a state or 'uniform'");
    bad(ctx, "states: 2\nstart: *\n", 2, 8, "expected probabilities");
    bad(ctx, "states: 2\nstart include:\nactions: 1\n", 3, 1, "expected at least one state");
    bad(ctx, "states: 2\nstart exclude: 0 1\n", 2, 1, "excludes every state");
    bad(ctx, "states: 2\nstart exclude: *\n", 2, 1, "excludes every state");
    bad(ctx, "states: 2\nstart include: 0 0.5\n", 2, 18, "expected a state name, index or '*'");
    bad(ctx, "states: 2\nstart: 0.5 0.5\nstart: 0\n", 3, 1, "duplicate 'start' line");
    bad(ctx, "states: 2\nstart 0\n", 2, 7, "expected ':' after 'start'");
    bad(ctx, "states: 2\nstart include 0\n", 2, 15, "expected ':' after 'start include'");
}

static void test_errors_bytes(void **state)
{
    mdpm_ctx *ctx = *state;
    static const char nul[] = "states: 2\nactions: a\0b\n";
    bad_n(ctx, nul, sizeof nul - 1, 1e-5, MDPM_ERR_PARSE, 2, 11, "NUL byte");
    /* A NUL inside a comment is harmless. */
    static const char cnul[] = "# \0 x\nstates: 1\nactions: 1\nT: 0 identity\n";
    mdpm_model *m = NULL;
    assert_int_equal(mdpm_model_parse(ctx, cnul, sizeof cnul - 1, "t.mdp", NULL, &m), 0);
    mdpm_model_free(ctx, m);
    /* Not NUL-terminated: only `len` bytes are read. */
    const char *cut = "states: 1\nactions: 1\nT: 0 identity\nGARBAGE";
    assert_int_equal(mdpm_model_parse(ctx, cut, strlen(cut) - 7, "t.mdp", NULL, &m), 0);
    mdpm_model_free(ctx, m);
    /* NULL text with length 0 is the empty file. */
    bad_n(ctx, NULL, 0, 1e-5, MDPM_ERR_PARSE, 1, 1, "missing 'states:'");
}

static void test_limits(void **state)
{
    mdpm_ctx *ctx = *state;
    bad_n(ctx, "states: 4000000000\n", 19, 1e-5, MDPM_ERR_LIMIT, 1, 9,
          "4000000000 states need");
    bad_n(ctx, "states: 99999999999999999999999999\n", 35, 1e-5, MDPM_ERR_LIMIT, 1, 9, "limit is 4 GiB");
    bad_n(ctx, "states: 20000\n", 14, 1e-5, MDPM_ERR_LIMIT, 1, 9, "limit is 4 GiB");
    bad_n(ctx, "actions: 1000000000\n", 20, 1e-5, MDPM_ERR_LIMIT, 1, 10, "1000000000 actions need");
    /* Each count alone fits; together they do not: reported at the second. */
    const char *two = "states: 10000\nactions: 100\n";
    bad_n(ctx, two, strlen(two), 1e-5, MDPM_ERR_LIMIT, 2, 10,
          "10000 states and 100 actions need");
    const char *rev = "actions: 3\nstates: 10000\n";
    bad_n(ctx, rev, strlen(rev), 1e-5, MDPM_ERR_LIMIT, 2, 9, "10000 states and 3 actions");

    /* The context's memory limit: the tables of 100 x 10 need 1.6 MB. */
    mdpm_ctx_set_mem_limit(ctx, 300000);
    const char *big = "states: 100\nactions: 10\n";
    bad_n(ctx, big, strlen(big), 1e-5, MDPM_ERR_NOMEM, 2, 10, "out of memory");
    mdpm_model *m = ok(ctx, "states: 10\nactions: 10\nT: * uniform\n");
    mdpm_model_free(ctx, m);
    mdpm_ctx_set_mem_limit(ctx, 0);
}

/* ------------------------------------------------------ writer, new */

static char *write_to_string(mdpm_ctx *ctx, const mdpm_model *m, size_t *len)
{
    FILE *f = tmpfile();
    assert_non_null(f);
    assert_int_equal(mdpm_model_write(ctx, m, f), 0);
    long n = ftell(f);
    assert_true(n >= 0);
    rewind(f);
    char *buf = malloc((size_t)n + 1);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
    buf[n] = 0;
    fclose(f);
    *len = (size_t)n;
    return buf;
}

static void assert_same_model(const mdpm_model *a, const mdpm_model *b)
{
    assert_int_equal(a->n_states, b->n_states);
    assert_int_equal(a->n_actions, b->n_actions);
    size_t cells = (size_t)a->n_states * a->n_states * a->n_actions;
    assert_memory_equal(a->P, b->P, cells * sizeof(double));
    assert_memory_equal(a->R, b->R, cells * sizeof(double));
    assert_memory_equal(a->r, b->r, (size_t)a->n_states * a->n_actions * sizeof(double));
    assert_true(a->discount == b->discount);
    assert_int_equal(!a->start, !b->start);
    if (a->start)
        assert_memory_equal(a->start, b->start, a->n_states * sizeof(double));
    assert_int_equal(!a->state_names, !b->state_names);
    for (uint32_t i = 0; a->state_names && i < a->n_states; i++)
        assert_string_equal(a->state_names[i], b->state_names[i]);
    assert_int_equal(!a->action_names, !b->action_names);
    for (uint32_t i = 0; a->action_names && i < a->n_actions; i++)
        assert_string_equal(a->action_names[i], b->action_names[i]);
}

static void round_trip(mdpm_ctx *ctx, const mdpm_model *m)
{
    size_t len;
    char *text = write_to_string(ctx, m, &len);
    mdpm_model *back = NULL;
    int rc = mdpm_model_parse(ctx, text, len, "written", NULL, &back);
    if (rc) {
        fprintf(stderr, "%s", text);
        mdpm_diag_print(ctx, stderr);
    }
    assert_int_equal(rc, 0);
    assert_same_model(m, back);
    /* Writing is deterministic: a second round gives the same text. */
    size_t len2;
    char *text2 = write_to_string(ctx, back, &len2);
    assert_int_equal(len, len2);
    assert_memory_equal(text, text2, len);
    free(text2);
    free(text);
    mdpm_model_free(ctx, back);
}

static void test_write_exact_text(void **state)
{
    mdpm_ctx *ctx = *state;
    const double P[] = {1, 0, 0.5, 0.5};
    const double R[] = {0, 2, 0, -1};
    const char *sn[] = {"a", "b"}, *an[] = {"go"};
    mdpm_model *m = NULL;
    assert_int_equal(mdpm_model_new(ctx, 2, 1, P, R, sn, an, &m), 0);
    size_t len;
    char *text = write_to_string(ctx, m, &len);
    /* a model from arrays has no discount: (has_discount 0), so none is written */
    assert_string_equal(text, "values: reward\n"
                              "states: a b\n"
                              "actions: go\n"
                              "T: go : a : a 1.0\n"
                              "T: go : b : a 0.5\n"
                              "T: go : b : b 0.5\n"
                              "R: go : a : b 2.0\n"
                              "R: go : b : b -1.0\n");
    free(text);
    mdpm_model_free(ctx, m);

    /* Unnamed, with a start distribution (a lone probability gets ".0"). */
    m = ok(ctx, "discount: 0.5\nstates: 1\nstart: 1.0\nactions: 1\nT: 0 identity\n");
    text = write_to_string(ctx, m, &len);
    assert_string_equal(text, "discount: 0.5\nvalues: reward\nstates: 1\nactions: 1\n"
                              "start: 1.0\nT: 0 : 0 : 0 1.0\n");
    free(text);
    round_trip(ctx, m);
    mdpm_model_free(ctx, m);
}

static void test_round_trip(void **state)
{
    mdpm_ctx *ctx = *state;
    /* Names, wildcards, uniform thirds, renormalized rows, cost, start. */
    mdpm_model *m = ok(ctx, "discount: 0.95\nvalues: cost\nstates: left mid right\n"
                            "actions: stay move\nstart: 0.1 0.2 0.7\n"
                            "T: stay identity\n"
                            "T: move uniform\n"
                            "T: move : left 0.3 0.3 0.399999\n"
                            "T: move : right : right 0.1\n" /* overridden by the next line */
                            "T: move : right 0.2 0.1 0.7\n"
                            "R: * : * : * 0.1\nR: move : mid : * -3.25\nR: stay : left : left 1e-300\n");
    round_trip(ctx, m);
    mdpm_model_free(ctx, m);

    /* Rows whose float sums are not exactly 1, before or after dividing:
     * 0.7+0.2+0.1 = 0.9999999999999999 (kept as written: rounding noise);
     * 0.1+0.2+0.3+0.399998 is divided, and its quotients still do not sum
     * to exactly 1, so a second read must not divide again. */
    m = ok(ctx, "states: 4\nactions: 2\nT: * identity\nT: 0 : 0 0.1 0.2 0.3 0.399998\n"
                "T: 1 : 2 0.7 0.2 0.1 0\n");
    assert_true(P_(m, 2, 1, 0) == 0.7 && P_(m, 2, 1, 1) == 0.2 && P_(m, 2, 1, 2) == 0.1);
    assert_true(fabs(P_(m, 0, 0, 3) - 0.399998 / 0.999998) < 1e-15);
    round_trip(ctx, m);
    mdpm_model_free(ctx, m);

    /* From arrays: thirds, tiny and large numbers, no names. */
    const double third = 1.0 / 3.0;
    const double P[] = {third, third, third, 0.1, 0.7, 0.2, 0, 0, 1,
                        1,     0,     0,     0.25, 0.25, 0.5, 0.9, 0.05, 0.05};
    /* n = 3, m = 2, p = s*2 + a: rows listed in that order */
    const double R[] = {1, 2, 3, -4, 5e-310, 6, 7, 8, 9, 1e300, 0, 0, 0, 0, -1, 2.5, 0, 0};
    mdpm_model *mm = NULL;
    assert_int_equal(mdpm_model_new(ctx, 3, 2, P, R, NULL, NULL, &mm), 0);
    round_trip(ctx, mm);
    mdpm_model_free(ctx, mm);
}

static void test_model_new(void **state)
{
    mdpm_ctx *ctx = *state;
    const double P[] = {0.25, 0.75, 1, 0};
    const double R[] = {4, -2, 3, 3};
    mdpm_model *m = NULL;
    assert_int_equal(mdpm_model_new(ctx, 2, 1, P, R, NULL, NULL, &m), 0);
    assert_true(r_(m, 0, 0) == -0.5); /* .25*4 + .75*-2 */
    assert_true(r_(m, 1, 0) == 3.0);
    assert_true(m->discount == 1.0);
    assert_int_equal(m->has_discount, 0);
    assert_null(m->start);
    double both[8];
    memcpy(both, P, sizeof P);
    memcpy(both + 4, R, sizeof R);
    assert_true(m->source_hash == mdpm_fnv1a64(both, sizeof both));
    mdpm_model_free(ctx, m);

    /* R NULL: all zero, hash over zeros. */
    assert_int_equal(mdpm_model_new(ctx, 2, 1, P, NULL, NULL, NULL, &m), 0);
    assert_true(m->R[0] == 0 && m->r[0] == 0 && m->r[1] == 0);
    memset(both + 4, 0, sizeof R);
    assert_true(m->source_hash == mdpm_fnv1a64(both, sizeof both));
    mdpm_model_free(ctx, m);

    const double badrow[] = {0.5, 0.4, 1, 0};
    assert_int_equal(mdpm_model_new(ctx, 2, 1, badrow, NULL, NULL, NULL, &m), MDPM_ERR_INVAL);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "sums to 0.9"));
    const double negp[] = {1.5, -0.5, 1, 0};
    assert_int_equal(mdpm_model_new(ctx, 2, 1, negp, NULL, NULL, NULL, &m), MDPM_ERR_INVAL);
    const double nanr[] = {0, NAN, 0, 0};
    assert_int_equal(mdpm_model_new(ctx, 2, 1, P, nanr, NULL, NULL, &m), MDPM_ERR_INVAL);
    const char *dup[] = {"a", "a"}, *digit[] = {"a", "1b"}, *space[] = {"a b", "c"};
    assert_int_equal(mdpm_model_new(ctx, 2, 1, P, NULL, dup, NULL, &m), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_model_new(ctx, 2, 1, P, NULL, digit, NULL, &m), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_model_new(ctx, 2, 1, P, NULL, space, NULL, &m), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_model_new(ctx, 0, 1, P, NULL, NULL, NULL, &m), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_model_new(ctx, 2, 1, NULL, NULL, NULL, NULL, &m), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_model_new(ctx, 100000, 1, P, NULL, NULL, NULL, &m), MDPM_ERR_LIMIT);
    assert_null(m);
}

static void test_index_lookup(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = ok(ctx, "states: a b c\nactions: go stop\nT: * uniform\n");
    assert_int_equal(mdpm_model_state_index(m, "a"), 0);
    assert_int_equal(mdpm_model_state_index(m, "c"), 2);
    assert_int_equal(mdpm_model_state_index(m, "1"), 1);
    assert_int_equal(mdpm_model_state_index(m, "3"), -1);
    assert_int_equal(mdpm_model_state_index(m, "d"), -1);
    assert_int_equal(mdpm_model_state_index(m, ""), -1);
    assert_int_equal(mdpm_model_state_index(m, "go"), -1);
    assert_int_equal(mdpm_model_action_index(m, "stop"), 1);
    assert_int_equal(mdpm_model_action_index(m, "0"), 0);
    assert_int_equal(mdpm_model_action_index(m, "2"), -1);
    assert_int_equal(mdpm_model_action_index(m, "-1"), -1);
    mdpm_model_free(ctx, m);
    m = ok(ctx, "states: 4\nactions: 1\nT: * uniform\n");
    assert_int_equal(mdpm_model_state_index(m, "3"), 3);
    assert_int_equal(mdpm_model_state_index(m, "x"), -1);
    assert_int_equal(mdpm_model_state_index(m, "99999999999999999999999"), -1);
    mdpm_model_free(ctx, m);
}

/* ------------------------------------------------------------ files */

static void data_path(char *buf, size_t cap, const char *rel)
{
    const char *dir = getenv("MDPM_TEST_DATA");
    snprintf(buf, cap, "%s/%s", dir ? dir : "tests/data", rel);
}

static void test_load(void **state)
{
    mdpm_ctx *ctx = *state;
    char path[1024];
    mdpm_model *m = NULL;
    data_path(path, sizeof path, "models/corridor.mdp");
    int rc = mdpm_model_load(ctx, path, NULL, &m);
    if (rc)
        mdpm_diag_print(ctx, stderr);
    assert_int_equal(rc, 0);
    /* corridor.mdp: 3 states, "right" moves one step right w.p. 0.8. */
    assert_int_equal(m->n_states, 3);
    assert_int_equal(m->n_actions, 2);
    assert_true(m->discount == 0.9);
    assert_true(P_(m, 0, 1, 1) == 0.8 && P_(m, 0, 1, 0) == 0.2);
    assert_true(P_(m, 2, 1, 2) == 1.0);
    assert_true(r_(m, 1, 1) == 0.8);  /* reaching end: 0.8 * 1 */
    assert_true(m->start[0] == 1.0);
    mdpm_model_free(ctx, m);

    data_path(path, sizeof path, "models/bad-row.mdp");
    assert_int_equal(mdpm_model_load(ctx, path, NULL, &m), MDPM_ERR_PARSE);
    assert_string_equal(mdpm_last_diag(ctx)->file, path);
    assert_int_equal(mdpm_last_diag(ctx)->line, 6);
    assert_int_equal(mdpm_last_diag(ctx)->col, 1);
    assert_null(m);

    data_path(path, sizeof path, "models/does-not-exist.mdp");
    assert_int_equal(mdpm_model_load(ctx, path, NULL, &m), MDPM_ERR_IO);
    assert_int_equal(mdpm_last_diag(ctx)->line, 0);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "cannot open"));
}

/* ------------------------------------------------------------- POMDPs */

static int parse_pomdp(mdpm_ctx *ctx, const char *text, mdpm_model **m)
{
    mdpm_parse_opts o;
    mdpm_parse_opts_default(&o);
    o.ignore_observations = 1;
    return mdpm_model_parse(ctx, text, strlen(text), "t.mdp", &o, m);
}

static void bad_pomdp(mdpm_ctx *ctx, const char *text, unsigned line, unsigned col,
                      const char *needle)
{
    mdpm_model *m = NULL;
    int rc = parse_pomdp(ctx, text, &m);
    const mdpm_diag *d = mdpm_last_diag(ctx);
    if (rc != MDPM_ERR_PARSE || d->line != line || d->col != col || !strstr(d->message, needle)) {
        fprintf(stderr, "on input:\n%s\nwanted %u:%u containing \"%s\", got %d: ", text, line,
                col, needle, rc);
        mdpm_diag_print(ctx, stderr);
    }
    assert_int_equal(rc, MDPM_ERR_PARSE);
    assert_null(m);
    assert_int_equal(d->line, line);
    assert_int_equal(d->col, col);
    assert_non_null(strstr(d->message, needle));
}

/* tests/data/models/obs_rewards.POMDP, worked by hand.  O(go, a) = (.5, .5),
 * O(go, b) = (.8, .2), O(stay, a) = (.9, .1), O(stay, b) = (.5, .5).  The
 * last matching R: line sets each R(a, s, t, o), except that a zero in an
 * `R: a : s` matrix is not stored (pomdp-solve's sparse matrices), so it
 * leaves the earlier -1.5 in place:
 *   R(go, a, b)   = .8*10 + .2*4            = 8.8
 *   R(go, a, a)   = .5*-1.5 + .5*4          = 1.25
 *   R(go, b, a)   = .5*2 + .5*3             = 2.5
 *   R(go, b, b)   = .8*-1.5 + .2*4          = -0.4
 *   R(stay, a, a) = .9*5 + .1*-1.5          = 4.35
 *   R(stay, a, b) = .5*7 + .5*6             = 6.5   (o2: 8, then 6)
 *   R(stay, b, .) = 1                              (the last line wins)
 * and r(s, a) = sum_t P R: r(a, go) = 8.8, r(b, go) = .7*2.5 + .3*-0.4 =
 * 1.63, r(a, stay) = 4.35, r(b, stay) = 1. */
static void test_pomdp_file(void **state)
{
    mdpm_ctx *ctx = *state;
    char path[1024];
    mdpm_model *m = NULL;
    const char *dir = getenv("MDPM_TEST_DATA");
    snprintf(path, sizeof path, "%s/models/obs_rewards.POMDP", dir ? dir : "tests/data");
    assert_int_equal(mdpm_model_load(ctx, path, NULL, &m), MDPM_ERR_PARSE);
    assert_int_equal(mdpm_last_diag(ctx)->line, 7);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "--ignore-observations"));
    mdpm_parse_opts o;
    mdpm_parse_opts_default(&o);
    o.ignore_observations = 1;
    int rc = mdpm_model_load(ctx, path, &o, &m);
    if (rc)
        mdpm_diag_print(ctx, stderr);
    assert_int_equal(rc, 0);
    assert_int_equal(m->n_states, 2);
    assert_int_equal(m->n_actions, 2);
    assert_true(m->discount == 0.9 && m->has_discount == 1);
    const double want_R[2][2][2] = {{{1.25, 8.8}, {4.35, 6.5}}, {{2.5, -0.4}, {1, 1}}};
    for (uint32_t s = 0; s < 2; s++)
        for (uint32_t a = 0; a < 2; a++)
            for (uint32_t t = 0; t < 2; t++)
                assert_true(fabs(R_(m, s, a, t) - want_R[s][a][t]) < 1e-12);
    assert_true(fabs(r_(m, 0, 0) - 8.8) < 1e-12);
    assert_true(fabs(r_(m, 1, 0) - 1.63) < 1e-12);
    assert_true(fabs(r_(m, 0, 1) - 4.35) < 1e-12);
    assert_true(fabs(r_(m, 1, 1) - 1.0) < 1e-12);
    assert_true(P_(m, 1, 0, 0) == 0.7 && P_(m, 1, 0, 1) == 0.3);
    mdpm_model_free(ctx, m);
}

/* drop_reward_table: the same r (worked by hand in the tests above), P
 * untouched, no R, N*n doubles less held, and no writing such a model. */
static void test_drop_reward_table(void **state)
{
    mdpm_ctx *ctx = *state;
    const char *text = "values: cost\nstates: 2\nactions: 1\nT: 0 : 0 0.5 0.5\n"
                       "T: 0 : 1 : 1 1\nR: 0 : 0 : 0 5\nR: 0 : 0 : 1 -1\nR: 0 : 1 : 1 0\n";
    mdpm_parse_opts o;
    mdpm_parse_opts_default(&o);
    assert_int_equal(o.drop_reward_table, 0);
    mdpm_model *keep = NULL, *drop = NULL;
    assert_int_equal(mdpm_model_parse(ctx, text, strlen(text), "t.mdp", &o, &keep), 0);
    size_t with_R = mdpm_ctx_mem_used(ctx);
    o.drop_reward_table = 1;
    assert_int_equal(mdpm_model_parse(ctx, text, strlen(text), "t.mdp", &o, &drop), 0);
    /* 2 states x 1 action x 2 successors: 4 doubles of R not held */
    assert_int_equal(mdpm_ctx_mem_used(ctx) - with_R, with_R - 4 * sizeof(double));
    assert_non_null(keep->R);
    assert_null(drop->R);
    assert_true(r_(drop, 0, 0) == -2.0); /* .5*-5 + .5*1, as test_cost */
    assert_true(r_(drop, 1, 0) == 0.0);
    assert_true(P_(drop, 0, 0, 0) == 0.5 && P_(drop, 1, 0, 1) == 1.0);
    FILE *f = tmpfile();
    assert_non_null(f);
    assert_int_equal(mdpm_model_write(ctx, drop, f), MDPM_ERR_INVAL);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "reward table"));
    assert_int_equal(mdpm_model_write(ctx, keep, f), 0);
    fclose(f);
    mdpm_model_free(ctx, keep);
    mdpm_model_free(ctx, drop);

    /* a POMDP's folded rewards (test_pomdp_file): r is computed before R goes */
    char path[1024];
    const char *dir = getenv("MDPM_TEST_DATA");
    snprintf(path, sizeof path, "%s/models/obs_rewards.POMDP", dir ? dir : "tests/data");
    o.ignore_observations = 1;
    assert_int_equal(mdpm_model_load(ctx, path, &o, &drop), 0);
    assert_null(drop->R);
    assert_true(fabs(r_(drop, 0, 0) - 8.8) < 1e-12);
    assert_true(fabs(r_(drop, 1, 0) - 1.63) < 1e-12);
    assert_true(fabs(r_(drop, 0, 1) - 4.35) < 1e-12);
    assert_true(fabs(r_(drop, 1, 1) - 1.0) < 1e-12);
    mdpm_model_free(ctx, drop);

    /* a parse that fails after the tables exist releases R too (teardown
     * checks that nothing is left) */
    const char *badt = "states: 2\nactions: 1\nT: 0 : 0 0.5 0.4\nT: 0 : 1 : 1 1\n";
    assert_int_equal(mdpm_model_parse(ctx, badt, strlen(badt), "t.mdp", &o, &drop), MDPM_ERR_PARSE);
    assert_null(drop);
}

#define POMDP "states: 2\nactions: 1\nobservations: x y\nT: 0 identity\n" /* lines 1-4 */

static void test_pomdp_forms(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = NULL;
    /* O matrix and single entries; a sign as its own token; rows kept as
     * written (0.999996 stays); cost negates the folded reward. */
    assert_int_equal(parse_pomdp(ctx,
                                 "values: cost\nstates: 2\nactions: 1\nobservations: x y\n"
                                 "T: 0 : 0 : 0 0.999996\nT: 0 : 1 : 1 1\n"
                                 "O: 0\n0.25 0.75\n1 0\nO: 0 : 1 : y 0\n"
                                 "R: 0 : 0 : 0 : y - 2\nR: 0 : * : * : x + 4\n",
                                 &m),
                     0);
    assert_true(P_(m, 0, 0, 0) == 0.999996);
    assert_true(fabs(R_(m, 0, 0, 0) - -(0.25 * 4 + 0.75 * -2)) < 1e-15);
    assert_true(fabs(R_(m, 1, 0, 1) - -4) < 1e-15);
    assert_true(fabs(r_(m, 0, 0) - -0.999996 * -0.5) < 1e-15);
    mdpm_model_free(ctx, m);
    /* A wildcard observation after a specific one overrides it; a row form. */
    assert_int_equal(parse_pomdp(ctx, POMDP "O: * : * uniform\nR: 0 : 0 : 0 3 5\n"
                                          "R: 0 : 1 : 1 : y 7\nR: 0 : 1 : * : * 1\n", &m), 0);
    assert_true(r_(m, 0, 0) == 4.0 && r_(m, 1, 0) == 1.0);
    mdpm_model_free(ctx, m);
    /* reset: back to the start distribution */
    assert_int_equal(parse_pomdp(ctx, "states: 2\nactions: 1\nobservations: 1\nstart: 0.25 0.75\n"
                                      "T: 0 : * reset\nO: 0 uniform\n", &m), 0);
    assert_true(P_(m, 1, 0, 0) == 0.25 && P_(m, 1, 0, 1) == 0.75);
    mdpm_model_free(ctx, m);

    bad_pomdp(ctx, POMDP "O: 0 : 0 uniform\n", 6, 1, "missing row: no O: line gives action 0 and end state 1");
    bad_pomdp(ctx, POMDP "O: 0 : * 0.5 0.25\n", 5, 1, "probabilities of O: 0 : 0 sum to 0.75");
    bad_pomdp(ctx, POMDP "O: 0 identity\n", 5, 6, "not a form of O:");
    bad_pomdp(ctx, POMDP "O: 0 : 0 : z 1\n", 5, 12, "unknown observation 'z'; did you mean 'x'?");
    bad_pomdp(ctx, POMDP "O: 0 : 0 1\n", 6, 1, "expected 2 probabilities for row of O: 0 : 0, found 1");
    bad_pomdp(ctx, POMDP "O: * uniform\nR: 0\n1 2 3 4\n", 7, 1, "MDP form");
    bad_pomdp(ctx, POMDP "O: * uniform\nR: 0 : 0\n1 2 3\n", 8, 1, "expected 4 values for matrix of R: 0 : 0");
    bad_pomdp(ctx, "states: 2\nactions: 1\nO: 0 uniform\n", 3, 1, "before the 'observations:' line");
    bad_pomdp(ctx, "states: 2\nactions: 1\nobservations: x x\n", 3, 17, "duplicate observation name");
    bad(ctx, PRE "T: 0 : 0 reset\n", 3, 10, "'reset' needs a 'start:' line");
}

static void test_sign_token_and_suggestions(void **state)
{
    mdpm_ctx *ctx = *state;
    mdpm_model *m = ok(ctx, "discount: + 0.5\nstates: a b\nactions: x\nT: x identity\n"
                            "R: x : a : a - 1.5\nR: x : b : b -\n2.5\n");
    assert_true(m->discount == 0.5);
    assert_true(R_(m, 0, 0, 0) == -1.5 && R_(m, 1, 0, 1) == -2.5);
    mdpm_model_free(ctx, m);
    bad(ctx, PRE "T: 0 identity\nR: 0 : 0 : 0 - -1\n", 4, 14, "malformed number '-'");
    bad(ctx, PRE "T: 0 : 0 : 0 - 0.5\n", 3, 14, "probability '-0.5' is out of range");
    /* the nearest name within 2 edits (and a third of the length); ties go
     * to the first declared */
    bad(ctx, "states: r1c2 r1c3 r2c3\nactions: go\nT: go : r1c3x : r1c3 1\n", 3, 9,
        "unknown state 'r1c3x'; did you mean 'r1c3'?");
    bad(ctx, "states: r1c2 r1c3\nactions: go\nT: go : r1c4 : r1c3 1\n", 3, 9,
        "did you mean 'r1c2'?");
    bad(ctx, "states: alpha beta\nactions: go\nT: go : zzz : beta 1\n", 3, 9, "unknown state 'zzz'");
    mdpm_model *m2 = NULL;
    mdpm_model_parse(ctx, "states: alpha beta\nactions: go\nT: go : zzz : beta 1\n", 51, "t.mdp",
                     NULL, &m2);
    assert_null(strstr(mdpm_last_diag(ctx)->message, "did you mean"));
    bad(ctx, "states: abcdef\nactions: go\nT: go : abcxyz : abcdef 1\n", 3, 9, "'abcxyz'");
    assert_null(strstr(mdpm_last_diag(ctx)->message, "did you mean")); /* 3 edits: too far */
}

/* ------------------------------------------------------------ robustness */

static int acceptable(int rc)
{
    return rc == 0 || rc == MDPM_ERR_PARSE || rc == MDPM_ERR_LIMIT || rc == MDPM_ERR_NOMEM;
}

static void test_prefixes_and_mutations(void **state)
{
    mdpm_ctx *ctx = *state;
    const char *text = "discount: 0.9 # c\nvalues: cost\nstates: a b c\nactions: x y\n"
                       "start include: a b\nT: x identity\nT: y : a 0.5 0.25 0.25\n"
                       "T: y : c : * 0.5\nT:y:c:a 0\nT: y : b uniform\nR: * : a : * : * -1\n"
                       "R: x\n1 2 3\n4 5 6\n7 8 9\nR: y : c\n1 2 3\n";
    size_t len = strlen(text);
    mdpm_model *m = ok(ctx, text);
    mdpm_model_free(ctx, m);
    mdpm_ctx_set_mem_limit(ctx, 1u << 24);
    char *buf = malloc(len);
    assert_non_null(buf);
    for (size_t k = 0; k <= len; k++) { /* every truncation */
        memcpy(buf, text, k);
        m = NULL;
        int rc = mdpm_model_parse(ctx, buf, k, "t", NULL, &m);
        assert_true(acceptable(rc));
        mdpm_model_free(ctx, m);
    }
    uint32_t seed = 12345;
    static const char alphabet[] = ":*#\n \t0123456789.-+eTRabcxy\0uniformstart";
    for (int iter = 0; iter < 3000; iter++) { /* random byte edits */
        memcpy(buf, text, len);
        for (int e = 0; e < 1 + iter % 4; e++) {
            seed = seed * 1103515245u + 12345u;
            size_t pos = (seed >> 8) % len;
            seed = seed * 1103515245u + 12345u;
            buf[pos] = (iter & 1) ? (char)(seed >> 16) : alphabet[(seed >> 16) % (sizeof alphabet - 1)];
        }
        m = NULL;
        int rc = mdpm_model_parse(ctx, buf, len, "t", NULL, &m);
        assert_true(acceptable(rc));
        if (rc)
            assert_true(mdpm_last_diag(ctx)->message[0] != 0);
        mdpm_model_free(ctx, m);
    }
    free(buf);
    mdpm_ctx_set_mem_limit(ctx, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_sparse, setup, teardown),
        cmocka_unit_test_setup_teardown(test_row_matrix_identity_uniform, setup, teardown),
        cmocka_unit_test_setup_teardown(test_wildcards_and_overrides, setup, teardown),
        cmocka_unit_test_setup_teardown(test_names_comments_colons, setup, teardown),
        cmocka_unit_test_setup_teardown(test_start, setup, teardown),
        cmocka_unit_test_setup_teardown(test_reward_forms, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cost, setup, teardown),
        cmocka_unit_test_setup_teardown(test_renormalize_and_tol, setup, teardown),
        cmocka_unit_test_setup_teardown(test_errors_preamble, setup, teardown),
        cmocka_unit_test_setup_teardown(test_errors_T, setup, teardown),
        cmocka_unit_test_setup_teardown(test_errors_R_numbers, setup, teardown),
        cmocka_unit_test_setup_teardown(test_errors_start, setup, teardown),
        cmocka_unit_test_setup_teardown(test_errors_bytes, setup, teardown),
        cmocka_unit_test_setup_teardown(test_limits, setup, teardown),
        cmocka_unit_test_setup_teardown(test_write_exact_text, setup, teardown),
        cmocka_unit_test_setup_teardown(test_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_model_new, setup, teardown),
        cmocka_unit_test_setup_teardown(test_index_lookup, setup, teardown),
        cmocka_unit_test_setup_teardown(test_load, setup, teardown),
        cmocka_unit_test_setup_teardown(test_pomdp_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_drop_reward_table, setup, teardown),
        cmocka_unit_test_setup_teardown(test_pomdp_forms, setup, teardown),
        cmocka_unit_test_setup_teardown(test_sign_token_and_suggestions, setup, teardown),
        cmocka_unit_test_setup_teardown(test_prefixes_and_mutations, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
