/* SPDX-License-Identifier: MIT */
/*
 * test_states_bland.c -- the states store's solver with Bland's rule from
 * the first pivot (lib/rt/states.c built here with BLAND_AFTER = 0): its
 * entering rule (the first cell in row-major order with a negative reduced
 * cost) and leaving rule (the first, in that order, among the cells the
 * cycle empties) are what ends a long degenerate run, and no benchmark or
 * test model runs that long.  Every D entry of a few models, at every
 * precision, must equal the library's solver's (Dantzig's rule), which
 * test_format.c's test_states_solver_exact checks against the host's
 * exact simplex: the integer problem has one optimal value, whatever the
 * pivots.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdlib.h>

#include "mdpm/mdpm.h"
#include "mdpm/mdpm_format.h"
#include "mdpm/mdpm_rt.h"

/* A second copy of the solver, under other names, Bland's rule throughout. */
#define BLAND_AFTER(nn) 0u
#define mdpm_rt_open_states bland_open_states
#define mdpm_rt_max_support bland_max_support
#include "../lib/rt/states.c"
#undef mdpm_rt_open_states
#undef mdpm_rt_max_support

static void test_bland_equals_dantzig(void **state)
{
    (void)state;
    struct {
        int grid;
        uint32_t n, m;
        double lo, hi;
    } cases[] = {{0, 30, 4, 0.3, 0.3}, {0, 12, 3, 1.0, 1.0}, {0, 60, 3, 0.05, 0.2}, {1, 4, 4, 0, 0}};
    uint64_t differ_from_zero = 0;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
        mdpm_model *md = NULL;
        assert_int_equal(cases[c].grid ? mdpm_gen_grid(ctx, cases[c].n, cases[c].m, 0.2, &md)
                                       : mdpm_gen_random(ctx, cases[c].n, cases[c].m, cases[c].lo, cases[c].hi, 11, &md),
                         0);
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.threads = 1;
        mdpm_metric *mt = NULL;
        assert_int_equal(mdpm_compile(ctx, md, &o, &mt), 0);
        uint32_t n = md->n_states, N = n * md->n_actions;
        for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
            mdpm_encode_opts eo;
            mdpm_encode_opts_default(&eo);
            eo.precision = prec;
            eo.store = MDPM_STORE_STATES;
            eo.model = md;
            uint8_t *buf;
            size_t len;
            assert_int_equal(mdpm_metric_encode_opts(ctx, mt, &eo, &buf, &len), 0);
            size_t wl = MDPM_RT_STATES_WORKSPACE(n);
            void *w1 = malloc(wl), *w2 = malloc(wl);
            mdpm_rt_metric dz, bl;
            assert_int_equal(mdpm_rt_open_states(&dz, buf, len, w1, wl), 0);
            assert_int_equal(bland_open_states(&bl, buf, len, w2, wl), 0);
            assert_true(dz.pair_fn != bl.pair_fn); /* two solvers, not one */
            for (uint32_t i = 0; i < N; i++)
                for (uint32_t j = 0; j < N; j++) {
                    mdpm_real a = mdpm_rt_pair_dist(&dz, i, j), b = mdpm_rt_pair_dist(&bl, i, j);
                    differ_from_zero += a != 0;
                    if (a != b)
                        fail_msg("case %zu prec %d: D(%u,%u) = %.17g under Dantzig, %.17g under Bland", c, prec, i,
                                 j, (double)a, (double)b);
                }
            free(w1);
            free(w2);
            mdpm_buffer_free(ctx, buf, len);
        }
        mdpm_metric_free(ctx, mt);
        mdpm_model_free(ctx, md);
        mdpm_ctx_free(ctx);
    }
    assert_true(differ_from_zero > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_bland_equals_dantzig)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
