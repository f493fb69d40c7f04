/* SPDX-License-Identifier: MIT */
/*
 * pi_jobs.c -- a job over its rows on every thread: jobs_*.
 *
 * Threads (the shared pool's, pool.c) take chunks of rows from one counter
 * under the pool's lock; the thread that called reports progress (the
 * shared reporter) and notices cancellation.
 */
#include "metric/pi/pi_int.h"

/* The work counter's lock, taken only when there are threads. */
static void jobs_lock(pi_c *c, int on)
{
    if (on)
        mdpm__pool_lock(c->pool);
    else
        mdpm__pool_unlock(c->pool);
}

/* Throttled progress (the reporter, with pi_fill()); MDPM_ERR_INTERRUPTED on cancel. */
static int jobs_report(pi_c *c, int force)
{
    return mdpm__report(c->rep, force);
}

static void jobs_work(pi_c *c, pw *w, int main_thread)
{
    uint64_t chunk = c->job == JOB_SCATTER ? 1 : (c->job == JOB_FINAL ? 1 : 8);
    for (;;) {
        jobs_lock(c, 1);
        uint64_t lo = c->next, hi = lo + chunk < c->total ? lo + chunk : c->total;
        int more = !c->stop && lo < c->total;
        c->next = hi;
        if (main_thread)
            c->prog->pairs_done = lo;
        jobs_lock(c, 0);
        if (!more)
            return;
        for (uint64_t u = lo; u < hi && !w->rc; u++) {
            switch (c->job) {
            case JOB_PASS: rows_pass(c, w, (uint32_t)u); break;
            case JOB_FINAL: rows_final(c, w, (uint32_t)u); break;
            case JOB_SCATTER: rows_scatter(c, (uint32_t)u); break;
            default: rows_apply(c, w, (uint32_t)u); break;
            }
        }
        if (!w->rc && main_thread && (c->job == JOB_PASS || c->job == JOB_FINAL) &&
            jobs_report(c, 0))
            w->rc = MDPM_ERR_INTERRUPTED;
        if (w->rc) {
            jobs_lock(c, 1);
            c->stop = 1;
            jobs_lock(c, 0);
            return;
        }
    }
}

/* Run a job over its rows on every thread (the pool's workers wait between
 * jobs: each matrix product of an evaluation is two jobs). */
static int jobs_run(pi_c *c, int job, const double *vin, double *vout)
{
    c->job = job;
    c->vin = vin;
    c->vout = vout;
    c->next = 0;
    c->stop = 0;
    c->total = job == JOB_FINAL ? c->N : job == JOB_SCATTER ? (c->n + TILE - 1) / TILE : c->n;
    for (unsigned t = 0; t < c->threads; t++)
        c->w[t].change = c->w[t].change_s = 0, c->w[t].rc = 0;
    mdpm__pool_begin(c->pool); /* fewer threads than asked: slower, not different */
    jobs_work(c, &c->w[0], 1);
    mdpm__pool_wait(c->pool);
    unsigned started = mdpm__pool_started(c->pool);
    for (unsigned t = 0; t < started; t++) {
        pw *w = &c->w[t];
        if (w->rc && w->rc != MDPM_ERR_INTERRUPTED) {
            mdpm__diag(c->ctx, "", 0, 0,
                       "transportation simplex for pairs %u-%u hit its pivot cap: %s", w->err_i,
                       w->err_j, mdpm_strerror(w->rc));
            return MDPM_ERR_LP;
        }
    }
    for (unsigned t = 0; t < started; t++)
        if (c->w[t].rc)
            return c->w[t].rc;
    return MDPM_OK;
}

static double jobs_change(const pi_c *c)
{
    double ch = 0;
    for (unsigned t = 0; t < c->threads; t++)
        ch = dmax(ch, c->w[t].change);
    return ch;
}
