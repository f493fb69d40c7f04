/* SPDX-License-Identifier: MIT */
/* kantorovich.h -- transport LPs with GLPK (internal). */
#ifndef MDPM_KANTOROVICH_H
#define MDPM_KANTOROVICH_H

#include <glpk.h>
#include <setjmp.h>

#include "internal.h"

/* A sparse distribution: len support points, indices ascending. */
typedef struct mdpm_dist {
    uint32_t *idx;
    double *w;
    uint32_t len;
} mdpm_dist;

/*
 * The masses a transport LP between p and q ships: with `reduce`, (p-q)+
 * from ia/wa and (q-p)+ to ib/wb (Kantorovich-Rubinstein: K depends on p - q
 * only when the cost is a pseudometric; in general it is the LP over the
 * couplings that keep the common mass in place), else p and q themselves.
 * ia/wa and ib/wb hold up to p->len and q->len entries.
 */
void mdpm__dist_reduce(const mdpm_dist *p, const mdpm_dist *q, int reduce, uint32_t *ia, double *wa,
                       uint32_t *lm, uint32_t *ib, double *wb, uint32_t *ln);

/* The N rows of P (n successors each) as sparse distributions, their arrays
 * from arena a; *maxlen the largest support.  MDPM_ERR_NOMEM, or
 * MDPM_ERR_INVAL with a diagnostic for an empty row, or
 * MDPM_ERR_INTERRUPTED when the set-up reporter r cancels (may be NULL). */
int mdpm__dists_build(mdpm_ctx *ctx, mdpm_arena *a, const double *P, uint32_t N, uint32_t n,
                      mdpm_dist *dist, uint32_t *maxlen, struct mdpm_report *r);

/* One LP solver: a reusable GLPK problem object.  Not shared between
 * threads (GLPK's environment is thread-local). */
typedef struct mdpm_lp {
    mdpm_ctx *ctx;
    glp_prob *prob;
    glp_smcp parm;
    jmp_buf jb;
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
