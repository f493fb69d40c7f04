/* SPDX-License-Identifier: MIT */
/* pi.h -- the policy-iteration solver (pi.c and the files of pi_int.h; internal). */
#ifndef MDPM_PI_H
#define MDPM_PI_H

#include "internal.h"

/*
 * mdpm_compile() for opts.solver == MDPM_SOLVER_PI, called by the driver
 * after mdpm_compile_opts_check().  Same contract and outputs as the
 * driver's (docs/metric.md); how it gets there: docs/performance.md,
 * "Policy iteration".
 */
int mdpm__compile_pi(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o,
                     mdpm_metric **out);

#endif
