/* SPDX-License-Identifier: MIT */
/*
 * pi_all.c -- the policy-iteration solver as one translation unit (as
 * compile_all.c builds the compiler): the files pi_int.h lists, in the
 * order a reader meets them.  The rows run inside the jobs' loops and stay
 * inlined there.
 */
#include "metric/pi/pi_int.h"

#include "pi_rows.c"
#include "pi_jobs.c"
#include "pi_eval.c"
#include "pi_prepass.c"
#include "pi_ckpt.c"
#include "pi.c"
