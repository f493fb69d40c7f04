/* SPDX-License-Identifier: MIT */
/*
 * test_export.c -- `mdpm export-c` output compiles into a program and opens
 * with the runtime in place.  fig1_metric.h is generated at build time from
 * examples/fig1.mdp (f32); the distances are those derived by hand in
 * docs/metric.md's Fig. 1 example: d*(s1,s2) = 1 - gamma, d*(s1,s3) = 1.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>

#include "fig1_metric.h"
#include "mdpm/mdpm_rt.h"

static void test_exported_array(void **state)
{
    (void)state;
    mdpm_rt_metric m;
    assert_int_equal(((uintptr_t)fig1.bytes) % 8, 0);
    assert_int_equal(sizeof fig1.bytes, FIG1_LEN);
    assert_int_equal(mdpm_rt_open(&m, fig1.bytes, FIG1_LEN), 0);
    assert_int_equal(m.n_states, 3);
    assert_int_equal(m.n_actions, 3);
    mdpm_real d01 = mdpm_rt_state_dist(&m, 0, 1), d02 = mdpm_rt_state_dist(&m, 0, 2);
    assert_true(d01 > 0.1 - 1e-6 && d01 < 0.1 + 1e-6);
    assert_true(d02 > 1 - 1e-6 && d02 < 1 + 1e-6);
    assert_string_equal(mdpm_rt_state_name(&m, 2), "s3");
    assert_string_equal(mdpm_rt_action_name(&m, 2), "c");
    /* a demonstration of c in s1 generalizes to c in s2 (the paper's Fig. 1 point) */
    mdpm_rt_sample store[4];
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, store, 4);
    assert_int_equal(mdpm_rt_demo_add(&d, &m, 0, 2), 0);
    mdpm_real nhat[3], pi[3];
    assert_int_equal(mdpm_rt_classify(&m, &d, (mdpm_real)0.1, (mdpm_real)1e-3, 1, nhat, pi), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_exported_array)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
