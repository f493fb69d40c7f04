/* SPDX-License-Identifier: MIT */
/*
 * demo_lookup_time.c -- time bound of the demonstration reader's name lookup
 * (docs/security.md, I3): a regression test for a finding of the fuzzing
 * work, fixed in a485ae7 ("binary search over sorted names").
 *
 * Builds an n-state, 1-action u8 metric with names s0 .. s(n-1) in memory,
 * then parses `lines` demonstration lines naming the last state, and prints
 * the time per line.  The old lookup asked the runtime for name i, i = 0,
 * 1, ..., each a walk over i names: O(n^2) per line (measured: 1000 states
 * 0.9 ms/line, 3000 states 13 ms/line, 6000 states 55 ms/line; a 1 MB
 * demonstration against a 6000-state metric took about two hours).  Fails
 * (exit 1) when a line takes more than 1 ms on average, 100x what the binary
 * search needs; `meson test` runs it at 2000 states (about 2 ms/line before
 * the fix).
 *
 *     build/tests/fuzz/demo_lookup_time [STATES [LINES]]
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mdpm/mdpm.h"

int main(int argc, char **argv)
{
    uint32_t n = argc > 1 ? (uint32_t)atol(argv[1]) : 2000;
    int lines = argc > 2 ? atoi(argv[2]) : 200;
    if (n < 2 || lines < 1) {
        fprintf(stderr, "usage: %s [STATES [LINES]]\n", argv[0]);
        return 2;
    }
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_metric mt;
    memset(&mt, 0, sizeof mt);
    mt.n_states = n;
    mt.n_actions = 1;
    mt.d = calloc((size_t)n * (n - 1) / 2, sizeof(double));
    mt.D = calloc((size_t)n * (n - 1) / 2, sizeof(double));
    mt.gamma = 0.9;
    char **sn = malloc(n * sizeof *sn), *an[1] = {"a"};
    for (uint32_t i = 0; i < n; i++) {
        sn[i] = malloc(16);
        snprintf(sn[i], 16, "s%u", (unsigned)i);
    }
    mdpm_model names;
    memset(&names, 0, sizeof names);
    names.n_states = n;
    names.n_actions = 1;
    names.state_names = sn;
    names.action_names = an;
    uint8_t *buf;
    size_t len;
    mdpm_rt_metric v;
    if (!mt.d || !mt.D || mdpm_metric_encode(ctx, &mt, &names, MDPM_PREC_U8, &buf, &len) ||
        mdpm_rt_open(&v, buf, len)) {
        fprintf(stderr, "cannot build the metric\n");
        return 2;
    }
    char *text = malloc((size_t)lines * 20);
    size_t tl = 0;
    for (int i = 0; i < lines; i++)
        tl += (size_t)sprintf(text + tl, "s%u a\n", (unsigned)(n - 1));
    mdpm_rt_demo d;
    if (mdpm_demo_alloc(ctx, &v, &d))
        return 2;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int rc = mdpm_demo_parse(ctx, text, tl, "timed.demo", &v, &d);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    printf("%u states, %d lines (%zu bytes), metric %zu bytes: rc %d, %.3f s, %.3f ms/line\n", n,
           lines, tl, len, rc, s, 1e3 * s / lines);
    /* release everything: the sanitizer build runs this with leak checks */
    mdpm_demo_release(ctx, &d);
    mdpm_buffer_free(ctx, buf, len);
    mdpm_ctx_free(ctx);
    free(text);
    for (uint32_t i = 0; i < n; i++)
        free(sn[i]);
    free(sn);
    free(mt.d);
    free(mt.D);
    return rc == 0 && 1e3 * s / lines <= 1.0 ? 0 : 1;
}
