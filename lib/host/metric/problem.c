/* SPDX-License-Identifier: MIT */
/*
 * problem.c -- what the front door (compile.c) and the wings (metric/vi,
 * metric/pi) share about the problem: d0 and whether it is a metric, the
 * result's D, the out-of-memory diagnostic.  Apart from compile.c so that
 * the door calls the wings and the wings call this, never the door.
 */
#include <string.h>

#include "metric/solver.h"

/*
 * Is d0 a metric (the triangle inequality, to 1e-12)?  Then the
 * Kantorovich LPs need transport only p - q (Kantorovich-Rubinstein), as
 * the fast and the pi solvers do.  The computed grounds are metrics by
 * construction: 0/1, and hop counts in the undirected support graph over
 * the largest of them, with 1 (at least every finite one) between states
 * that no path joins; their test never failed, and is not run.  A matrix
 * given (a ground file, or opts.ground_matrix through the API) is tested
 * over every ordered triple of its n*n entries: n^3 comparisons, which no
 * order of the loops avoids (it is checking a min-plus product).
 *
 * The loops run x, z, y so that the innermost one reads rows x and z in
 * order: over y, then z, it strided a column and took 4x longer on one
 * core at 1152 states.  The comparison is the very same expression, so the
 * answer is the same for every matrix (NaN included: never a violation).
 * Rows x are handed out one at a time; every SETUP_TICK comparisons a
 * thread looks whether to stop (a violation found, or on the calling
 * thread a cancel).
 */
typedef struct metric_job {
    const double *d0;
    uint32_t n, next;         /* rows handed out (under the pool's lock) */
    int stop, bad, rc;        /* under the lock */
    mdpm_pool *pool;
    mdpm_report *rep;
} metric_job;

static int metric_stop(metric_job *j, int bad, int rc)
{
    mdpm__pool_lock(j->pool);
    if (bad)
        j->bad = 1;
    if (rc)
        j->rc = rc;
    j->stop |= bad || rc;
    int stop = j->stop;
    mdpm__pool_unlock(j->pool);
    return stop;
}

static void metric_work(void *ud, unsigned t)
{
    metric_job *j = ud;
    const double *d0 = j->d0;
    uint32_t n = j->n;
    uint64_t since = 0;
    for (;;) {
        mdpm__pool_lock(j->pool);
        int more = !j->stop && j->next < n;
        uint32_t x = more ? j->next++ : 0;
        mdpm__pool_unlock(j->pool);
        if (!more)
            return;
        const double *dx = d0 + (size_t)x * n;
        for (uint32_t z = 0; z < n; z++) {
            const double *dz = d0 + (size_t)z * n;
            double dxz = dx[z];
            int bad = 0;
            for (uint32_t y = 0; y < n; y++)
                bad |= dx[y] > dxz + dz[y] + 1e-12;
            if (bad) {
                metric_stop(j, 1, MDPM_OK);
                return;
            }
            if ((since += n) >= SETUP_TICK) {
                since = 0;
                if (metric_stop(j, 0, t == 0 ? mdpm__report(j->rep, 0) : MDPM_OK))
                    return;
            }
        }
    }
}

int mdpm__ground_is_metric(const double *d0, uint32_t n, mdpm_pool *pool, mdpm_report *rep, int *is_metric)
{
    metric_job j = {d0, n, 0, 0, 0, MDPM_OK, pool, rep};
    /* the workers only for a few milliseconds of work or more */
    int par = pool->threads > 1 && (uint64_t)n * n * n >= SETUP_TICK;
    if (par) {
        mdpm__pool_bind(pool, metric_work, NULL, &j);
        mdpm__pool_begin(pool);
    }
    metric_work(&j, 0);
    if (par)
        mdpm__pool_wait(pool);
    *is_metric = !j.bad;
    return j.rc;
}

int mdpm__problem_alloc_D(mdpm_problem *pb, mdpm_metric *mt)
{
    int rc = MDPM_OK;
    mt->D = mdpm__setup_array(&pb->rep, pb->res, pb->nlp ? pb->nlp : 1, sizeof(double), &rc); /* the part's */
    if (mt->D || rc != MDPM_ERR_NOMEM)
        return rc;
    return mdpm__compile_nomem(pb->ctx, "D", pb->n, pb->na);
}

int mdpm__compile_nomem(mdpm_ctx *ctx, const char *what, uint32_t n, uint32_t na)
{
    if (ctx->limit)
        mdpm__diag(ctx, "", 0, 0, "out of memory for %s of %u states x %u actions (the memory limit is %.3g GiB)",
                   what, n, na, ctx->limit / 1073741824.0);
    else
        mdpm__diag(ctx, "", 0, 0, "out of memory for %s of %u states x %u actions", what, n, na);
    return MDPM_ERR_NOMEM;
}

int mdpm__problem_ground(mdpm_problem *pb, double *d0)
{
    const mdpm_compile_opts *o = pb->o;
    if (o->ground == MDPM_GROUND_FILE) {
        memcpy(d0, o->ground_matrix, (size_t)pb->n * pb->n * sizeof(double));
        return MDPM_OK;
    }
    return mdpm__ground_compute(pb->ctx, pb->m, o->ground, d0, &pb->rep);
}
