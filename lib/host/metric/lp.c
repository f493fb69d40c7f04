/* SPDX-License-Identifier: MIT */
/*
 * lp.c -- the GLPK wrapper, the only file that sees GLPK: the Kantorovich (earth mover's) distance as a transport LP
 * solved by GLPK's primal simplex.
 *
 * For distributions p (support U) and q (support V) and cost d:
 *     min  sum_{u in U, v in V} d(u,v) l(u,v)
 *     s.t. sum_v l(u,v) = p(u)  for u in U
 *          sum_u l(u,v) = q(v)  for v in V except the last
 *          l >= 0
 * Restricting to the supports is exact (mass off the supports is zero).  The
 * last column constraint is implied by the others and is dropped so that the
 * rows are linearly independent and tiny rounding in the sums cannot make
 * the LP infeasible.
 *
 * GLPK prints to the terminal and calls abort() on internal errors; both are
 * intercepted: a terminal hook swallows output and an error hook longjmps
 * back here, where the environment is freed and MDPM_ERR_LP returned.
 */
#include <glpk.h>
#include <math.h>
#include <setjmp.h>
#include <stdlib.h>
#include <string.h>

#include "metric/lp.h"

/* The GLPK part of a solver (lp.h keeps it behind a pointer). */
struct mdpm__glpk {
    glp_prob *prob;
    glp_smcp parm;
    jmp_buf jb;
};

static int quiet_hook(void *info, const char *s)
{
    (void)info;
    (void)s;
    return 1; /* non-zero: GLPK must not print */
}

static void error_hook(void *info)
{
    mdpm_lp *lp = info;
    longjmp(lp->g->jb, 1);
}

void mdpm__lp_init(mdpm_lp *lp, mdpm_ctx *ctx)
{
    memset(lp, 0, sizeof *lp);
    lp->ctx = ctx;
}

/* Grow the index/value scratch arrays to hold `nz` matrix entries. */
static int lp_reserve(mdpm_lp *lp, uint32_t ncols, size_t nz)
{
    if (!lp->g) {
        lp->g = mdpm__alloc(lp->ctx, sizeof *lp->g);
        if (!lp->g)
            return MDPM_ERR_NOMEM;
        lp->g->prob = NULL;
    }
    if (nz + 1 > lp->cap) {
        size_t cap = nz + 1 > 2 * lp->cap ? nz + 1 : 2 * lp->cap;
        int *ia = mdpm__alloc(lp->ctx, mdpm__mul(cap, sizeof(int)));
        int *ja = mdpm__alloc(lp->ctx, mdpm__mul(cap, sizeof(int)));
        double *ar = mdpm__alloc(lp->ctx, mdpm__mul(cap, sizeof(double)));
        if (!ia || !ja || !ar || !mdpm__mul(cap, sizeof(double))) {
            mdpm__free(lp->ctx, ia, cap * sizeof(int));
            mdpm__free(lp->ctx, ja, cap * sizeof(int));
            mdpm__free(lp->ctx, ar, cap * sizeof(double));
            return MDPM_ERR_NOMEM;
        }
        mdpm__free(lp->ctx, lp->ia, lp->cap * sizeof(int));
        mdpm__free(lp->ctx, lp->ja, lp->cap * sizeof(int));
        mdpm__free(lp->ctx, lp->ar, lp->cap * sizeof(double));
        lp->ia = ia;
        lp->ja = ja;
        lp->ar = ar;
        lp->cap = cap;
    }
    (void)ncols;
    return MDPM_OK;
}

/* GLPK's environment is per thread: hooks are installed in the calling
 * thread's environment before every use. */
static void hooks_on(mdpm_lp *lp)
{
    glp_term_hook(quiet_hook, NULL);
    glp_error_hook(error_hook, lp);
}

int mdpm__lp_reserve(mdpm_lp *lp, uint32_t max_support)
{
    return lp_reserve(lp, 0, 2u * (size_t)max_support * max_support);
}

void mdpm__lp_release_glpk(mdpm_lp *lp)
{
    if (lp->g && lp->g->prob) {
        hooks_on(lp);
        if (setjmp(lp->g->jb) == 0)
            glp_delete_prob(lp->g->prob);
        else
            glp_free_env();
        glp_error_hook(NULL, NULL);
        lp->g->prob = NULL;
    }
}

void mdpm__lp_fini(mdpm_lp *lp)
{
    mdpm__lp_release_glpk(lp);
    mdpm__free(lp->ctx, lp->ia, lp->cap * sizeof(int));
    mdpm__free(lp->ctx, lp->ja, lp->cap * sizeof(int));
    mdpm__free(lp->ctx, lp->ar, lp->cap * sizeof(double));
    mdpm__free(lp->ctx, lp->g, sizeof *lp->g);
    lp->g = NULL;
    lp->ia = lp->ja = NULL;
    lp->ar = NULL;
    lp->cap = 0;
}

/* The GLPK part, isolated so that nothing with automatic storage in this
 * frame is modified between setjmp and a longjmp (C99 7.13.2.1). */
static int lp_run(mdpm_lp *lp, const mdpm_dist *p, const mdpm_dist *q, const double *d,
                  uint32_t n, double *out)
{
    uint32_t np = p->len, nq = q->len, nrow = np + nq - 1, ncol = np * nq;
    glp_prob *P;
    if (!lp->g->prob) {
        lp->g->prob = glp_create_prob();
        glp_init_smcp(&lp->g->parm);
        lp->g->parm.msg_lev = GLP_MSG_OFF;
        lp->g->parm.presolve = GLP_OFF;
        /* GLPK's default tolerances (1e-7) let a basis with slightly negative
         * reduced costs pass as optimal, a few 1e-9 off the true value; the
         * reference must be exact to well below the 1e-9 the fast path is
         * held to.  Transport LPs are well conditioned, so tight is safe. */
        lp->g->parm.tol_bnd = 1e-12;
        lp->g->parm.tol_dj = 1e-12;
        /* Fault injection for the tests (tests/cli_test.sh): a simplex
         * iteration limit makes GLPK give up the way it would on numerical
         * trouble, exercising the error path end to end. */
        const char *itlim = getenv("MDPM_FAULT_LP_ITLIM");
        if (itlim && atoi(itlim) > 0)
            lp->g->parm.it_lim = atoi(itlim);
    } else {
        glp_erase_prob(lp->g->prob);
    }
    P = lp->g->prob;
    glp_set_obj_dir(P, GLP_MIN);
    glp_add_rows(P, (int)nrow);
    glp_add_cols(P, (int)ncol);
    for (uint32_t i = 0; i < np; i++)
        glp_set_row_bnds(P, (int)i + 1, GLP_FX, p->w[i], p->w[i]);
    for (uint32_t j = 0; j + 1 < nq; j++)
        glp_set_row_bnds(P, (int)(np + j) + 1, GLP_FX, q->w[j], q->w[j]);
    size_t k = 0;
    for (uint32_t i = 0; i < np; i++) {
        for (uint32_t j = 0; j < nq; j++) {
            int col = (int)(i * nq + j) + 1;
            glp_set_col_bnds(P, col, GLP_LO, 0.0, 0.0);
            glp_set_obj_coef(P, col, d[(size_t)p->idx[i] * n + q->idx[j]]);
            k++;
            lp->ia[k] = (int)i + 1;
            lp->ja[k] = col;
            lp->ar[k] = 1.0;
            if (j + 1 < nq) {
                k++;
                lp->ia[k] = (int)(np + j) + 1;
                lp->ja[k] = col;
                lp->ar[k] = 1.0;
            }
        }
    }
    glp_load_matrix(P, (int)k, lp->ia, lp->ja, lp->ar);
    int rc = glp_simplex(P, &lp->g->parm);
    if (rc != 0 || glp_get_status(P) != GLP_OPT) {
        /* One retry from a fresh standard basis with the dual simplex: it
         * copes with the degenerate transport vertices that occasionally
         * stall the primal method. */
        glp_std_basis(P);
        glp_smcp alt = lp->g->parm;
        alt.meth = GLP_DUALP;
        rc = glp_simplex(P, &alt);
        if (rc != 0 || glp_get_status(P) != GLP_OPT) {
            lp->last_glpk_rc = rc;
            lp->last_status = glp_get_status(P);
            return MDPM_ERR_LP;
        }
    }
    *out = glp_get_obj_val(P);
    return MDPM_OK;
}

int mdpm__lp_solve(mdpm_lp *lp, const mdpm_dist *p, const mdpm_dist *q, const double *d,
                   uint32_t n, double *out)
{
    if (p->len == 0 || q->len == 0)
        return MDPM_ERR_INVAL;
    if ((uint64_t)p->len * q->len > 0x3FFFFFFFu)
        return MDPM_ERR_LIMIT;
    int rc = lp_reserve(lp, p->len * q->len, 2u * (size_t)p->len * q->len);
    if (rc)
        return rc;
    volatile int failed = 0;
    hooks_on(lp);
    if (setjmp(lp->g->jb) == 0) {
        rc = lp_run(lp, p, q, d, n, out);
    } else {
        /* GLPK hit an internal error: its environment is unusable; free it
         * (it is recreated on the next call) and report instead of abort. */
        failed = 1;
        lp->g->prob = NULL;
        glp_free_env();
    }
    glp_error_hook(NULL, NULL);
    if (failed)
        return MDPM_ERR_LP;
    if (rc == MDPM_OK && !(*out >= -1e-12 && isfinite(*out)))
        return MDPM_ERR_LP;
    if (rc == MDPM_OK && *out < 0)
        *out = 0;
    return rc;
}

void mdpm__lp_thread_done(void) { glp_free_env(); }

int mdpm_kantorovich(mdpm_ctx *ctx, uint32_t k, const double *p, const double *q,
                     const double *cost, double *out)
{
    if (!ctx || !p || !q || !cost || !out || k == 0)
        return MDPM_ERR_INVAL;
    uint32_t *idx = mdpm__alloc(ctx, mdpm__mul(2u * (size_t)k, sizeof(uint32_t)));
    double *w = mdpm__alloc(ctx, mdpm__mul(2u * (size_t)k, sizeof(double)));
    int rc = MDPM_ERR_NOMEM;
    if (idx && w) {
        mdpm_dist dp = {idx, w, 0}, dq = {idx + k, w + k, 0};
        double sp = 0, sq = 0;
        for (uint32_t i = 0; i < k; i++) {
            if (!(p[i] >= 0) || !(q[i] >= 0) || !isfinite(p[i]) || !isfinite(q[i])) {
                rc = MDPM_ERR_INVAL;
                goto out;
            }
            sp += p[i];
            sq += q[i];
            if (p[i] > 0) {
                dp.idx[dp.len] = i;
                dp.w[dp.len++] = p[i];
            }
            if (q[i] > 0) {
                dq.idx[dq.len] = i;
                dq.w[dq.len++] = q[i];
            }
        }
        if (fabs(sp - 1) > 1e-9 || fabs(sq - 1) > 1e-9) {
            rc = MDPM_ERR_INVAL;
            goto out;
        }
        mdpm_lp lp;
        mdpm__lp_init(&lp, ctx);
        rc = mdpm__lp_solve(&lp, &dp, &dq, cost, k, out);
        mdpm__lp_fini(&lp);
    }
out:
    mdpm__free(ctx, idx, 2u * (size_t)k * sizeof(uint32_t));
    mdpm__free(ctx, w, 2u * (size_t)k * sizeof(double));
    return rc;
}
