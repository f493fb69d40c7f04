/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
/*
 * test_pi.c -- the policy-iteration solver (--solver pi) against a second
 * solver run far tighter, and against answers worked by hand.
 *
 * Every answer must lie within its own reported bound of the reference:
 * |d_pi - d_ref| <= bound_pi + bound_ref on every value of d*, and D (which
 * is delta of the stored d*, gamma-Lipschitz) within gamma times that.  The
 * reference is the GLPK reference solver at tol 1e-12 where it takes
 * seconds, the fast solver (itself checked against the reference to 1e-15,
 * docs/performance.md) at 1e-12 on the clusters.  Policy iteration must also
 * get there in few passes: a broken evaluation still converges, by the
 * contraction, but not in a handful of passes.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "mdpm/mdpm.h"
#include "mdpm/mdpm_part.h" /* mdpm_checkpoint_probe() */

static mdpm_ctx *ctx;

static int setup(void **state)
{
    (void)state;
    ctx = mdpm_ctx_new(NULL, NULL);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0);
    mdpm_ctx_free(ctx);
    return 0;
}

static mdpm_metric *run(const mdpm_model *mod, int solver, double gamma, double cr, double tol,
                        unsigned threads)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.gamma = gamma;
    o.reward_weight = cr;
    if (cr > 0)
        o.ground_weight = (1 - gamma) / 2;
    o.tol = tol;
    o.max_iter = 20000; /* the fast solver at gamma 0.99 needs ~3000 to 1e-12 */
    o.threads = threads;
    mdpm_metric *mt;
    int rc = mdpm_compile(ctx, mod, &o, &mt);
    if (rc)
        fail_msg("compile failed: %s: %s", mdpm_strerror(rc), mdpm_last_diag(ctx)->message);
    return mt;
}

/* pi at tol 1e-10 against `ref_solver` at 1e-12: within the bounds; few passes. */
static void against(const mdpm_model *mod, int ref_solver, double gamma, double cr, uint32_t max_passes)
{
    mdpm_metric *ref = run(mod, ref_solver, gamma, cr, 1e-12, 1);
    mdpm_metric *pi = run(mod, MDPM_SOLVER_PI, gamma, cr, 1e-10, 1);
    assert_true(pi->policy_iteration && !ref->policy_iteration);
    assert_true(pi->converged && pi->bound_valid && pi->bound <= 1e-10);
    if (pi->iterations > max_passes)
        fail_msg("pi took %u passes (at most %u expected)", pi->iterations, max_passes);
    double eps = pi->bound + ref->bound + 1e-13, worst = 0;
    size_t ns = (size_t)mod->n_states * (mod->n_states - 1) / 2;
    size_t N = (size_t)mod->n_states * mod->n_actions, np = N * (N - 1) / 2;
    for (size_t k = 0; k < ns; k++) {
        double diff = fabs(pi->d[k] - ref->d[k]);
        worst = diff > worst ? diff : worst;
        if (!(diff <= eps))
            fail_msg("d* entry %zu: pi %.17g, reference %.17g (bounds %.3g + %.3g)", k, pi->d[k],
                     ref->d[k], pi->bound, ref->bound);
    }
    for (size_t k = 0; k < np; k++)
        if (!(fabs(pi->D[k] - ref->D[k]) <= gamma * eps + 1e-13))
            fail_msg("D entry %zu: pi %.17g, reference %.17g", k, pi->D[k], ref->D[k]);
    fprintf(stderr, "  %u x %u, gamma %g: pi %u passes, %llu products, largest |d_pi - d_ref| %.2e <= %.2e\n",
            mod->n_states, mod->n_actions, gamma, pi->iterations, (unsigned long long)pi->matvecs,
            worst, eps);
    mdpm_metric_free(ctx, ref);
    mdpm_metric_free(ctx, pi);
}

/* Markov chains (one action): policy iteration proper. */
static void test_chains(void **state)
{
    (void)state;
    static const double g[3] = {0.5, 0.9, 0.99};
    for (int k = 0; k < 3; k++) {
        mdpm_model *mod;
        assert_int_equal(mdpm_gen_random(ctx, 40, 1, 0.08, 0.15, 100 + k, &mod), 0);
        against(mod, MDPM_SOLVER_REFERENCE, g[k], 0, 12);
        mdpm_model_free(ctx, mod);
    }
}

/* Several actions: the Hausdorff choices are part of the policy; with
 * rewards (c_r > 0) too. */
static void test_actions(void **state)
{
    (void)state;
    for (int k = 0; k < 3; k++) {
        mdpm_model *mod;
        assert_int_equal(mdpm_gen_random(ctx, 10 + k, 3 + k, 0.2, 0.4, 7 + k, &mod), 0);
        for (uint32_t p = 0; p < mod->n_states * mod->n_actions; p++)
            mod->r[p] = (double)((p * 2654435761u) % 97) / 97.0; /* rewards, for c_r */
        against(mod, MDPM_SOLVER_REFERENCE, 0.9, k == 1 ? 0.3 : 0, 30);
        mdpm_model_free(ctx, mod);
    }
}

/* The clusters: duplicate actions, exact ties, closed forms; gamma 0.9
 * and 0.99 against the fast solver at 1e-12. */
static void test_clusters(void **state)
{
    (void)state;
    mdpm_model *mod;
    assert_int_equal(mdpm_gen_clusters(ctx, 0.3, &mod), 0);
    against(mod, MDPM_SOLVER_FAST, 0.9, 0, 30);
    against(mod, MDPM_SOLVER_FAST, 0.99, 0, 80);
    mdpm_model_free(ctx, mod);
}

/*
 * By hand: states 0 and 1 absorbing, 2 -> 0 or 1 with 1/2 each, one action.
 * Hops: d0(0,2) = d0(1,2) = 1/2, d0(0,1) = 1 (largest finite is 2).
 * d(0,1) = c_g + g d(0,1) = c_g/(1-g); d(0,2) = c_g/2 + g (d(0,0)/2 +
 * d(0,1)/2) = c_g/2 + g c_g/(2(1-g)); d(1,2) likewise.
 */
static void test_by_hand(void **state)
{
    (void)state;
    double P[9] = {1, 0, 0, 0, 1, 0, 0.5, 0.5, 0};
    mdpm_model *mod;
    assert_int_equal(mdpm_model_new(ctx, 3, 1, P, NULL, NULL, NULL, &mod), 0);
    double g = 0.95, cg = 1 - g;
    mdpm_metric *mt = run(mod, MDPM_SOLVER_PI, g, 0, 1e-12, 1);
    double d01 = cg / (1 - g), d02 = cg / 2 + g * d01 / 2;
    assert_true(fabs(mdpm_metric_state(mt, 0, 1) - d01) <= 1e-12);
    assert_true(fabs(mdpm_metric_state(mt, 0, 2) - d02) <= 1e-12);
    assert_true(fabs(mdpm_metric_state(mt, 1, 2) - d02) <= 1e-12);
    /* the policy is optimal from the start: one evaluation, then a pass that
     * confirms it */
    assert_true(mt->iterations <= 3);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mod);
}

/* The same bits for every thread count. */
static void test_threads(void **state)
{
    (void)state;
    mdpm_model *mod;
    assert_int_equal(mdpm_gen_random(ctx, 300, 1, 0.015, 0.02, 5, &mod), 0);
    mdpm_metric *a = run(mod, MDPM_SOLVER_PI, 0.9, 0, 1e-6, 1);
    for (unsigned t = 2; t <= 3; t++) {
        mdpm_metric *b = run(mod, MDPM_SOLVER_PI, 0.9, 0, 1e-6, t);
        size_t ns = (size_t)300 * 299 / 2;
        assert_int_equal(a->iterations, b->iterations);
        assert_memory_equal(a->d, b->d, ns * sizeof(double));
        assert_memory_equal(a->D, b->D, ns * sizeof(double));
        assert_memory_equal(&a->bound, &b->bound, sizeof(double));
        mdpm_metric_free(ctx, b);
    }
    mdpm_metric_free(ctx, a);
    mdpm_model_free(ctx, mod);
}

/* The flag in the file, and only for pi. */
static void test_refusals_and_flag(void **state)
{
    (void)state;
    mdpm_model *mod;
    assert_int_equal(mdpm_gen_random(ctx, 8, 2, 0.3, 0.5, 3, &mod), 0);
    mdpm_metric *mt = NULL;
    for (int s = 0; s < 2; s++) {
        mt = run(mod, s ? MDPM_SOLVER_PI : MDPM_SOLVER_FAST, 0.9, 0, 1e-6, 1);
        uint8_t *buf;
        size_t len;
        assert_int_equal(mdpm_metric_encode(ctx, mt, NULL, MDPM_PREC_F32, &buf, &len), 0);
        mdpm_rt_metric v;
        assert_int_equal(mdpm_rt_open(&v, buf, len), 0);
        assert_int_equal((v.flags & MDPM_FLAG_POLICY_ITERATION) != 0, s);
        mdpm_buffer_free(ctx, buf, len);
        mdpm_metric_free(ctx, mt);
    }
    mdpm_model_free(ctx, mod);
}

/* Interrupt a compile once it reaches pass `at` (the checkpoint of pass
 * at - 1 is then on disk). */
static int stop_at(void *ud, const mdpm_progress *p)
{
    return !p->final_pass && p->iteration >= *(const uint32_t *)ud;
}

static int ckpt_run(const mdpm_model *mod, double gamma, double gw, const char *path, int resume,
                    uint32_t at, unsigned threads, mdpm_metric **mt)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = MDPM_SOLVER_PI;
    o.gamma = gamma;
    if (gw > 0)
        o.ground_weight = gw;
    o.tol = 1e-9;
    o.threads = threads;
    o.checkpoint_path = path;
    o.checkpoint_every = 1;
    o.resume = resume;
    if (at) {
        o.progress = stop_at;
        o.progress_ud = &at;
        o.progress_interval = 0;
    }
    *mt = NULL;
    return mdpm_compile(ctx, mod, &o, mt);
}

static void same_metric(const mdpm_metric *a, const mdpm_metric *b)
{
    size_t ns = (size_t)a->n_states * (a->n_states - 1) / 2;
    size_t N = (size_t)a->n_states * a->n_actions, np = N * (N - 1) / 2;
    assert_int_equal(a->iterations, b->iterations);
    assert_memory_equal(a->d, b->d, ns * sizeof(double));
    assert_memory_equal(a->D, b->D, np * sizeof(double));
    assert_memory_equal(&a->bound, &b->bound, sizeof(double));
    assert_memory_equal(&a->last_change, &b->last_change, sizeof(double));
}

static void put_file(const char *path, const uint8_t *buf, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(buf, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
}

/*
 * Checkpoints: a compile interrupted at every pass in turn and resumed from
 * the checkpoint of the pass before gives the uninterrupted run's metric to
 * the bit (a chain; several actions, where the checkpoint also holds the
 * Hoffman-Karp choices; gamma = 1; resumed on another thread count).  A
 * fast-solver checkpoint, a corrupted one and one with state out of range
 * (its CRC made right) are refused, each with its own message.
 */
static void test_checkpoint_resume(void **state)
{
    (void)state;
    char path[64];
    snprintf(path, sizeof path, "/tmp/mdpm-test-pi-%ld.ckpt", (long)getpid());
    struct {
        uint32_t n, na;
        double lo, hi, gamma, gw;
    } cases[] = {{120, 1, 0.03, 0.05, 0.9, 0}, {25, 3, 0.2, 0.4, 0.9, 0}, {60, 1, 0.06, 0.1, 1.0, 0.1}};
    for (unsigned q = 0; q < sizeof cases / sizeof cases[0]; q++) {
        mdpm_model *mod;
        assert_int_equal(mdpm_gen_random(ctx, cases[q].n, cases[q].na, cases[q].lo, cases[q].hi, 7, &mod), 0);
        mdpm_metric *whole, *mt;
        unlink(path);
        assert_int_equal(ckpt_run(mod, cases[q].gamma, cases[q].gw, NULL, 0, 0, 1, &whole), 0);
        assert_true(whole->iterations >= 3);
        unsigned resumed = 0;
        for (uint32_t at = 2; at <= whole->iterations; at++) {
            unlink(path);
            assert_int_equal(ckpt_run(mod, cases[q].gamma, cases[q].gw, path, 0, at, 1, &mt),
                             MDPM_ERR_INTERRUPTED);
            assert_null(mt);
            assert_int_equal(access(path, F_OK), 0);
            uint32_t it, rows[2];
            assert_int_equal(mdpm_checkpoint_probe(ctx, path, &it, rows), 0);
            assert_int_equal(it, at - 1);
            assert_true(rows[0] == 0 && rows[1] == cases[q].n);
            int rc = ckpt_run(mod, cases[q].gamma, cases[q].gw, path, 1, 0, 1 + at % 2, &mt);
            if (rc)
                fail_msg("resume at pass %u: %s: %s", at, mdpm_strerror(rc), mdpm_last_diag(ctx)->message);
            same_metric(whole, mt);
            /* it did resume: the passes before `at` were not run again */
            assert_true(mt->lps_solved < whole->lps_solved);
            mdpm_metric_free(ctx, mt);
            resumed++;
        }
        fprintf(stderr, "  %u states x %u actions, gamma %g: %u passes, resumed after each of %u\n",
                cases[q].n, cases[q].na, cases[q].gamma, whole->iterations, resumed);

        if (q == 0) {
            /* the checkpoint of pass 1, then spoiled in three ways */
            assert_int_equal(ckpt_run(mod, 0.9, 0, path, 0, 2, 1, &mt), MDPM_ERR_INTERRUPTED);
            uint8_t *buf;
            size_t len;
            assert_int_equal(mdpm_read_file(ctx, path, &buf, &len), 0);
            /* formats/checkpoint.md: a 112-byte head, then the driver (prev,
             * best: f64; stall, fails, vi_only, vi_next: u32), x, ... */
            const size_t head = 112;
            size_t ns = (size_t)cases[q].n * (cases[q].n - 1) / 2;
            assert_true(len > head + 32 + ns * 8 + 4);
            double prev, best;
            memcpy(&prev, buf + head, 8);
            memcpy(&best, buf + head + 8, 8);
            assert_true(prev > 0 && isfinite(prev) && best == prev); /* pass 1's change, twice */
            uint8_t *copy = malloc(len);
            assert_non_null(copy);
            memcpy(copy, buf, len);
            copy[len / 2] ^= 0x40; /* corrupted */
            put_file(path, copy, len);
            assert_int_equal(ckpt_run(mod, 0.9, 0, path, 1, 0, 1, &mt), MDPM_ERR_PARSE);
            assert_non_null(strstr(mdpm_last_diag(ctx)->message, "checksum"));
            /* a stall count out of range, the CRC made right */
            memcpy(copy, buf, len);
            uint32_t bad = 1000000;
            memcpy(copy + head + 16, &bad, 4);
            uint32_t crc = mdpm_crc32(0, copy, len - 4);
            memcpy(copy + len - 4, &crc, 4);
            put_file(path, copy, len);
            assert_int_equal(ckpt_run(mod, 0.9, 0, path, 1, 0, 1, &mt), MDPM_ERR_PARSE);
            assert_non_null(strstr(mdpm_last_diag(ctx)->message, "out of range"));
            free(copy);
            mdpm_buffer_free(ctx, buf, len);
            /* a checkpoint of the fast solver, resumed with pi */
            mdpm_compile_opts o;
            mdpm_compile_opts_default(&o);
            o.checkpoint_path = path;
            o.checkpoint_every = 1;
            o.max_iter = 3;
            unlink(path);
            assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), 0);
            mdpm_metric_free(ctx, mt);
            assert_int_equal(access(path, F_OK), 0);
            assert_int_equal(ckpt_run(mod, 0.9, 0, path, 1, 0, 1, &mt), MDPM_ERR_INVAL);
            assert_non_null(strstr(mdpm_last_diag(ctx)->message, "another model or other parameters"));
        }
        unlink(path);
        mdpm_metric_free(ctx, whole);
        mdpm_model_free(ctx, mod);
    }
}

static mdpm_metric *undiscounted(const mdpm_model *mod, int solver, double tol, int *rc)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = solver;
    o.gamma = 1;
    o.ground_weight = 0.1;
    o.tol = tol;
    o.max_iter = 20000;
    mdpm_metric *mt = NULL;
    *rc = mdpm_compile(ctx, mod, &o, &mt);
    return mt;
}

/*
 * gamma = 1.  By hand: 0 -> 1 -> 2 -> 2, hops d0(0,1) = d0(1,2) = 1/2,
 * d0(0,2) = 1: d(1,2) = c_g/2 + d(2,2) = c_g/2, d(0,1) = c_g/2 + d(1,2) =
 * c_g, d(0,2) = c_g + d(1,2) = 3 c_g/2.  A random chain against value
 * iteration run to a change of 1e-14 (no bound at gamma = 1: the chains
 * here mix fast, so 1e-9 is far above its error).  Refused: several
 * actions, no ground weight, and pairs that never meet.
 */
static void test_undiscounted(void **state)
{
    (void)state;
    int rc;
    double P[9] = {0, 1, 0, 0, 0, 1, 0, 0, 1};
    mdpm_model *mod;
    assert_int_equal(mdpm_model_new(ctx, 3, 1, P, NULL, NULL, NULL, &mod), 0);
    mdpm_metric *mt = undiscounted(mod, MDPM_SOLVER_PI, 1e-12, &rc);
    assert_int_equal(rc, 0);
    assert_true(fabs(mdpm_metric_state(mt, 1, 2) - 0.05) <= 1e-12);
    assert_true(fabs(mdpm_metric_state(mt, 0, 1) - 0.1) <= 1e-12);
    assert_true(fabs(mdpm_metric_state(mt, 0, 2) - 0.15) <= 1e-12);
    assert_true(mt->converged && !mt->bound_valid && mt->policy_iteration);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, mod);

    assert_int_equal(mdpm_gen_random(ctx, 40, 1, 0.08, 0.15, 3, &mod), 0);
    mdpm_metric *pi = undiscounted(mod, MDPM_SOLVER_PI, 1e-12, &rc);
    assert_int_equal(rc, 0);
    mdpm_metric *ref = undiscounted(mod, MDPM_SOLVER_FAST, 1e-14, &rc);
    assert_int_equal(rc, 0);
    assert_true(ref->converged && pi->converged && pi->iterations <= 12);
    double worst = 0;
    for (size_t k = 0; k < 40 * 39 / 2; k++) {
        double diff = fabs(pi->d[k] - ref->d[k]);
        worst = diff > worst ? diff : worst;
        assert_true(pi->d[k] > 0.1 * 0.05); /* at least c_g times the smallest hop */
    }
    fprintf(stderr, "  gamma 1, 40 states: pi %u passes, value iteration %u, largest difference %.2e\n",
            pi->iterations, ref->iterations, worst);
    assert_true(worst <= 1e-9);
    mdpm_metric_free(ctx, pi);
    mdpm_metric_free(ctx, ref);
    mdpm_model_free(ctx, mod);

    /* 0 and 1 absorbing: never meet */
    double Q[9] = {1, 0, 0, 0, 1, 0, 0.5, 0.5, 0};
    assert_int_equal(mdpm_model_new(ctx, 3, 1, Q, NULL, NULL, NULL, &mod), 0);
    assert_null(undiscounted(mod, MDPM_SOLVER_PI, 1e-9, &rc));
    assert_int_equal(rc, MDPM_ERR_INVAL);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "infinite distance"));
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.solver = MDPM_SOLVER_PI;
    o.gamma = 1; /* the default ground weight 1 - gamma = 0 */
    assert_int_equal(mdpm_compile(ctx, mod, &o, &mt), MDPM_ERR_INVAL);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "--ground-weight"));
    mdpm_model_free(ctx, mod);
    assert_int_equal(mdpm_gen_clusters(ctx, 0.3, &mod), 0);
    assert_null(undiscounted(mod, MDPM_SOLVER_PI, 1e-9, &rc));
    assert_int_equal(rc, MDPM_ERR_INVAL);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "one action"));
    mdpm_model_free(ctx, mod);
}

/* The encoded file of a metric (f32, no names): what mdpm compile writes. */
static void encoded(const mdpm_metric *mt, uint8_t **buf, size_t *len)
{
    assert_int_equal(mdpm_metric_encode(ctx, mt, NULL, MDPM_PREC_F32, buf, len), 0);
}

/* A default compile (MDPM_SOLVER_AUTO) and one with `solver`: the same
 * metric and the same file, to the bit. */
static mdpm_metric *auto_is(const mdpm_model *mod, int solver)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    mdpm_metric *a, *b;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &a), 0);
    o.solver = solver;
    assert_int_equal(mdpm_compile(ctx, mod, &o, &b), 0);
    same_metric(a, b);
    assert_int_equal(a->policy_iteration, solver == MDPM_SOLVER_PI);
    assert_int_equal(b->policy_iteration, a->policy_iteration);
    uint8_t *fa, *fb;
    size_t la, lb;
    encoded(a, &fa, &la);
    encoded(b, &fb, &lb);
    assert_int_equal(la, lb);
    assert_memory_equal(fa, fb, la);
    mdpm_buffer_free(ctx, fa, la);
    mdpm_buffer_free(ctx, fb, lb);
    mdpm_metric_free(ctx, b);
    return a;
}

/*
 * --solver auto, the default (docs/performance.md, "The default solver"):
 * mdpm_compile_solver()'s rule on each of its conditions and their
 * boundaries, and a default compile is the picked solver's to the bit --
 * pi on a chain whose rows reach 3 to 16 states (and within the bounds of
 * the fast solver's answer), fast on several actions and on a chain of
 * rows of 1 or 2 states.
 */
static void test_auto(void **state)
{
    (void)state;
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    assert_int_equal(o.solver, MDPM_SOLVER_AUTO);
    assert_int_equal(mdpm_compile_opts_check(ctx, &o), 0);
    mdpm_model *chain, *two, *narrow, *r16, *r17, *wide;
    assert_int_equal(mdpm_gen_random(ctx, 40, 1, 0.08, 0.15, 7, &chain), 0);   /* 3 to 6 successors */
    assert_int_equal(mdpm_gen_random(ctx, 30, 2, 0.1, 0.2, 7, &two), 0);
    assert_int_equal(mdpm_gen_random(ctx, 40, 1, 0.025, 0.05, 7, &narrow), 0); /* 1 or 2 */
    assert_int_equal(mdpm_gen_random(ctx, 40, 1, 0.4, 0.4, 7, &r16), 0);       /* 16 */
    assert_int_equal(mdpm_gen_random(ctx, 40, 1, 0.425, 0.425, 7, &r17), 0);   /* 17 */
    assert_int_equal(mdpm_gen_random(ctx, 300, 1, 0.9, 1.0, 7, &wide), 0);     /* 270 to 300 */
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_PI);
    assert_int_equal(mdpm_compile_solver(chain, NULL), MDPM_SOLVER_PI);
    assert_int_equal(mdpm_compile_solver(two, &o), MDPM_SOLVER_FAST);
    assert_int_equal(mdpm_compile_solver(narrow, &o), MDPM_SOLVER_FAST);
    assert_int_equal(mdpm_compile_solver(r16, &o), MDPM_SOLVER_PI);
    assert_int_equal(mdpm_compile_solver(r17, &o), MDPM_SOLVER_FAST);
    assert_int_equal(mdpm_compile_solver(wide, &o), MDPM_SOLVER_FAST);
    /* value iteration's count to the stopping rule: 104 at 0.86, 96 at 0.85 */
    o.gamma = 0.86;
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_PI);
    o.gamma = 0.85;
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_FAST);
    o.gamma = 0.99;
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_PI);
    o.gamma = 1; /* pi may refuse it (test_undiscounted) */
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_FAST);
    o.gamma = 0;
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_FAST);
    o.gamma = 0.9, o.tol = 1e-2; /* 65 */
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_FAST);
    o.tol = 0; /* until the change is 0: --max-iter */
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_PI);
    o.max_iter = 99;
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_FAST);
    o.max_iter = 100;
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_PI);
    o.tol = 1e-6, o.max_iter = 0;
    assert_int_equal(mdpm_compile_solver(chain, &o), MDPM_SOLVER_FAST);
    o.max_iter = 1000;
    for (int s = MDPM_SOLVER_REFERENCE; s <= MDPM_SOLVER_PI; s++) { /* asked for: as asked */
        o.solver = s;
        assert_int_equal(mdpm_compile_solver(two, &o), s);
    }

    mdpm_metric *a = auto_is(chain, MDPM_SOLVER_PI);
    mdpm_metric *f = run(chain, MDPM_SOLVER_FAST, 0.9, 0, 1e-6, 0);
    double eps = a->bound + f->bound + 1e-13;
    for (size_t k = 0; k < 40 * 39 / 2; k++)
        if (!(fabs(a->d[k] - f->d[k]) <= eps))
            fail_msg("d* entry %zu: auto (pi) %.17g, fast %.17g (bounds %.3g + %.3g)", k, a->d[k], f->d[k],
                     a->bound, f->bound);
    for (size_t k = 0; k < 40 * 39 / 2; k++) /* one action: as many pairs as states; gamma-Lipschitz */
        assert_true(fabs(a->D[k] - f->D[k]) <= 0.9 * eps + 1e-13);
    mdpm_metric_free(ctx, f);
    mdpm_metric_free(ctx, a);
    mdpm_metric_free(ctx, auto_is(two, MDPM_SOLVER_FAST));
    mdpm_metric_free(ctx, auto_is(narrow, MDPM_SOLVER_FAST));
    mdpm_model_free(ctx, chain);
    mdpm_model_free(ctx, two);
    mdpm_model_free(ctx, narrow);
    mdpm_model_free(ctx, r16);
    mdpm_model_free(ctx, r17);
    mdpm_model_free(ctx, wide);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_by_hand),  cmocka_unit_test(test_chains),
        cmocka_unit_test(test_actions),  cmocka_unit_test(test_clusters),
        cmocka_unit_test(test_threads),  cmocka_unit_test(test_refusals_and_flag),
        cmocka_unit_test(test_undiscounted), cmocka_unit_test(test_checkpoint_resume),
        cmocka_unit_test(test_auto),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
