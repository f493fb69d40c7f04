/* SPDX-License-Identifier: MIT */
/*
 * app.c -- a firmware-style consumer of the runtime (no libc, no heap): it
 * opens the metric of examples/fig1.mdp, linked in as an array by
 * `mdpm export-c` (fig1_metric.h, made by the test), and checks it against
 * the answers worked by hand in the paper (Melo & Lopes, Fig. 1; the
 * comment in examples/fig1.mdp): d*(s1,s2) = 1 - gamma = 0.05 and
 * d*(s1,s3) = d*(s2,s3) = 1, three states named s1..s3, three actions; a
 * demonstration of c in s1 makes c the decision there.  Prints one line
 * ending in "ok" and exits 0, or names the first failed check and exits 1.
 * Built natively (board_host.c) and for a Cortex-M4F (board.c of
 * examples/firmware, run under QEMU).
 */
#include <stdint.h>

#include "board.h"
#include "fig1_metric.h"
#include "mdpm/mdpm_rt.h"

static void print_milli(mdpm_real v)
{
    uint32_t m = (uint32_t)(v * 1000 + (mdpm_real)0.5);
    char b[8] = {(char)('0' + m / 1000u % 10u), '.', (char)('0' + m / 100u % 10u),
                 (char)('0' + m / 10u % 10u), (char)('0' + m % 10u), ' ', 0, 0};
    board_print(b);
}

static int near(mdpm_real v, mdpm_real want)
{
    return v > want - (mdpm_real)1e-3 && v < want + (mdpm_real)1e-3;
}

static void fail(const char *what)
{
    board_print("FAIL ");
    board_print(what);
    board_print("\n");
    board_exit(1);
}

int main(void)
{
    static mdpm_rt_metric m;
    static mdpm_rt_sample storage[4];
    static mdpm_rt_demo demo;
    static mdpm_real nhat[3], pi[3];
    const char *s1;
    int a;

    if (mdpm_rt_open(&m, fig1_metric.bytes, FIG1_METRIC_LEN) != 0)
        fail("mdpm_rt_open");
    if (m.n_states != 3 || m.n_actions != 3)
        fail("3 states, 3 actions");
    board_print("fig1: d12 ");
    print_milli(mdpm_rt_state_dist(&m, 0, 1));
    board_print("d13 ");
    print_milli(mdpm_rt_state_dist(&m, 0, 2));
    board_print(sizeof(mdpm_real) == 4 ? "float " : "double ");
    if (!near(mdpm_rt_state_dist(&m, 0, 1), (mdpm_real)0.05) ||
        !near(mdpm_rt_state_dist(&m, 1, 0), (mdpm_real)0.05))
        fail("d*(s1,s2) = 1 - gamma");
    if (!near(mdpm_rt_state_dist(&m, 0, 2), 1) || !near(mdpm_rt_state_dist(&m, 1, 2), 1))
        fail("d*(s1,s3) = d*(s2,s3) = 1");
    s1 = mdpm_rt_state_name(&m, 0);
    if (!s1 || s1[0] != 's' || s1[1] != '1' || s1[2] != 0)
        fail("state 0 is named s1");
    mdpm_rt_demo_init(&demo, storage, 4);
    if (mdpm_rt_demo_add(&demo, &m, 0, 2) != 0)
        fail("mdpm_rt_demo_add");
    a = mdpm_rt_classify(&m, &demo, (mdpm_real)0.1, (mdpm_real)0.001, 0, nhat, pi);
    if (a != 2 || !(pi[2] > (mdpm_real)0.5))
        fail("c demonstrated in s1 is the decision there");
    board_print("ok\n");
    return 0;
}
