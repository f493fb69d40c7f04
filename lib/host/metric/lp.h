/* SPDX-License-Identifier: MIT */
/* lp.h -- transport LPs with GLPK (internal; lp.c).  GLPK itself (<glpk.h>,
 * <setjmp.h>) stays in lp.c: the solver object keeps its GLPK part behind
 * a pointer, so the files that call these functions never see GLPK. */
#ifndef MDPM_LP_H
#define MDPM_LP_H

#include "metric/dist.h"

struct mdpm__glpk; /* lp.c: the problem object, its parameters, the error escape */

/* One LP solver: a reusable GLPK problem object.  Not shared between
 * threads (GLPK's environment is thread-local). */
typedef struct mdpm_lp {
    mdpm_ctx *ctx;
    struct mdpm__glpk *g; /* context memory, from the first reserve */
    int *ia, *ja;
    double *ar;
    size_t cap;
    int last_glpk_rc, last_status;
} mdpm_lp;

void mdpm__lp_init(mdpm_lp *lp, mdpm_ctx *ctx);
/* Scratch for LPs with supports up to max_support, allocated up front so
 * that worker threads never call the (not thread-safe) context allocator. */
int mdpm__lp_reserve(mdpm_lp *lp, uint32_t max_support);
/* Delete the GLPK problem: must run on the thread that used the solver
 * (GLPK objects belong to that thread's environment). */
void mdpm__lp_release_glpk(mdpm_lp *lp);
/* release_glpk plus the scratch arrays (context memory: main thread). */
void mdpm__lp_fini(mdpm_lp *lp);
/* A worker thread's goodbye: free its thread-local GLPK environment. */
void mdpm__lp_thread_done(void);

/* K_d(p, q) with cost matrix d (n*n, row-major) by a fresh simplex solve. */
int mdpm__lp_solve(mdpm_lp *lp, const mdpm_dist *p, const mdpm_dist *q, const double *d,
                   uint32_t n, double *out);

#endif
