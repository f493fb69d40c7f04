/* SPDX-License-Identifier: MIT */
/*
 * host.c -- a consumer of the installed compiler library (mdpm::mdpm from
 * find_package, or pkg-config): host_app MODEL METRIC compiles MODEL
 * (examples/fig1.mdp) with the library and opens METRIC, the same model
 * compiled by the installed `mdpm` tool, with the runtime; both must give
 * the paper's hand-worked d*(s1,s2) = 1 - gamma = 0.05 and d*(s1,s3) = 1.
 * Prints "host: ... ok" and exits 0, or the failed check and 1.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "mdpm/mdpm.h"

static int fail(const char *what, int rc)
{
    printf("FAIL %s (%d: %s)\n", what, rc, mdpm_strerror(rc));
    return 1;
}

int main(int argc, char **argv)
{
    static unsigned char buf[1 << 16];
    mdpm_ctx *ctx;
    mdpm_model *model = NULL;
    mdpm_metric *mt = NULL;
    mdpm_compile_opts o;
    mdpm_rt_metric rt;
    FILE *f;
    size_t len;
    int rc;

    if (argc != 3) {
        fprintf(stderr, "usage: host_app MODEL METRIC\n");
        return 2;
    }
    ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        return fail("mdpm_ctx_new", MDPM_ERR_NOMEM);
    if ((rc = mdpm_model_load(ctx, argv[1], NULL, &model)) != 0)
        return fail("mdpm_model_load", rc);
    mdpm_compile_opts_default(&o);
    o.gamma = model->discount; /* 0.95, as `mdpm compile` takes it from the file */
    if ((rc = mdpm_compile(ctx, model, &o, &mt)) != 0)
        return fail("mdpm_compile", rc);
    if (fabs(mdpm_metric_state(mt, 0, 1) - 0.05) > 1e-4 || fabs(mdpm_metric_state(mt, 0, 2) - 1) > 1e-4)
        return fail("compiled d* is the paper's", 0);
    f = fopen(argv[2], "rb");
    if (!f)
        return fail("open METRIC", MDPM_ERR_IO);
    len = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if ((rc = mdpm_rt_open(&rt, buf, len)) != 0)
        return fail("mdpm_rt_open", rc);
    if (rt.n_states != 3 || fabs((double)mdpm_rt_state_dist(&rt, 0, 1) - 0.05) > 1e-3 ||
        fabs((double)mdpm_rt_state_dist(&rt, 0, 2) - 1) > 1e-3)
        return fail("the file's d* is the paper's", 0);
    printf("host: compiled d12 %.3f d13 %.3f, file d12 %.3f: ok\n", mdpm_metric_state(mt, 0, 1),
           mdpm_metric_state(mt, 0, 2), (double)mdpm_rt_state_dist(&rt, 0, 1));
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, model);
    mdpm_ctx_free(ctx);
    return 0;
}
