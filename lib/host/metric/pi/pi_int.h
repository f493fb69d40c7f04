/* SPDX-License-Identifier: MIT */
/*
 * pi_int.h -- the policy-iteration wing of the compiler and what its files
 * share (not installed; the wing's entry point, mdpm__pi_run(), is in the
 * front door's solver.h).
 *
 * mdpm__pi_run() (docs/performance.md, "Policy iteration") in six files,
 * one concern each, with a per-file prefix so that a call names its file:
 *
 *   pi.c          mdpm__pi_run(): the wing's set-up, the pass/evaluation
 *                 driver
 *   pi_rows.c     rows_*:    one row of a job -- the Bellman pass, the
 *                 policy's operator, the final pass, F from the triangle;
 *                 the Kantorovich LPs from their kept bases
 *   pi_jobs.c     jobs_*:    a job over its rows on the shared pool's
 *                 threads (pool.c), progress and cancellation
 *   pi_eval.c     eval_*:    the policy's evaluation (BiCGSTAB on
 *                 (I - gamma M) d = c)
 *   pi_prepass.c  prepass_*: checks before the first pass (the gamma = 1
 *                 graph pre-pass; whether d0 is a metric: the front door)
 *   pi_ckpt.c     pick_*:    checkpoints (after a pass and its evaluation)
 *
 * They are built as one translation unit, pi_all.c (as compile_all.c builds
 * the fixed-point compiler): the rows run inside the jobs' loops and the
 * small helpers below inside the rows, and as one unit the cut changes no
 * instruction count (docs/architecture.md).  Every function they share is
 * therefore static.
 */
#ifndef MDPM_PI_INT_H
#define MDPM_PI_INT_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "metric/ckpt_head.h" /* CKPT_MISSING */
#include "metric/dist.h"
#include "metric/solver.h" /* the problem, the pool, the reporter */
#include "metric/transport.h"

/* The solver's tunables (what each trades: docs/performance.md). */
#define PI_GAME 200       /* passes with several actions before value iteration only */
#define PI_FAILS 8       /* passes that did not improve before value iteration only */
#define PI_LIN_MAX 300   /* BiCGSTAB iterations per evaluation, at most */
#define PI_STALL 3       /* passes without progress at the rounding floor: stop */
/* PI_PAR_MIN (state pairs below which one thread does everything): solver.h */
#define PI_STORE_MAX ((size_t)1536 << 20) /* bytes for the policy's matrix, at most */
#define TILE 64u         /* rows of F per band when scattering the triangle (pi_rows.c) */

typedef struct pi_c pi_c;

typedef struct pw {
    pi_c *c;
    mdpm_tp tp;
    double *wa, *wb, *flow, *rem, *dbuf;
    uint32_t *ia, *ib;
    uint8_t *seen;
    mdpm_tp_cell *cells;
    uint64_t solved, warm, closed;
    double change, change_s; /* a pass's sup change; that of the kept lines */
    int rc;
    uint32_t err_i, err_j;
} pw;

enum { JOB_PASS, JOB_FINAL, JOB_SCATTER, JOB_AV, JOB_RES, JOB_STORE };

struct pi_c {
    mdpm_ctx *ctx;
    const mdpm_model *m;
    const mdpm_compile_opts *o;
    uint32_t n, na, N, maxlen, slot;
    double gamma, cg, cr;
    int reduce;
    mdpm_dist *dist;
    double *d0;            /* state-pair triangle */
    uint8_t *bas, *bok;    /* per LP (pair-of-pairs triangle): basis cells, valid */
    unsigned cell_bytes;
    /* several actions (na > 1), per state pair: the max player's line sig
     * (a: row a, na + b: column b) and the min player's entry a*na + b in
     * it, pick; a pass also leaves the greedy line and entry (linef, pickf)
     * and the value of sig's line, es (the comment at the top of pi.c) */
    uint16_t *pick, *sig, *pickf, *linef;
    double *es;
    /* the policy's matrix, when it fits PI_STORE_MAX: per state pair `slot`
     * terms (F index, weight; unused ones weight 0 at index 0, F's zero
     * diagonal), else every product recomputes them from the bases */
    uint32_t *cp_idx;
    double *cp_w;
    double *F;             /* n*n: the iterate the rows read, symmetric, zero diagonal */
    /* the current job */
    int job;
    const double *vin;     /* JOB_PASS: iterate (triangle); JOB_AV/RES: v */
    double *vout;          /* JOB_PASS: e; JOB_AV/RES: the product; JOB_FINAL: D */
    uint64_t next, total;
    int stop;
    pw *w;
    unsigned threads;
    mdpm_pool *pool;       /* the front door's (solver.h) */
    mdpm_report *rep;
    mdpm_progress *prog;   /* rep's */
    uint64_t matvecs;
    uint64_t d0_hash;      /* of d0's triangle, for checkpoints (pi_ckpt.c) */
    uint32_t pass;         /* 1-based Bellman pass; the final pass is max_iter + 1 */
    int product;           /* the policy is the product coupling (gamma = 1, at first) */
};

/* The driver's state between passes (mdpm__pi_run), as a checkpoint
 * holds it: the last change and the best one, the passes without progress,
 * the evaluations that made things worse, value iteration only, and a
 * value-iteration step next.  Four u32 after two f64: no padding. */
typedef struct pi_drive {
    double prev, best;
    uint32_t stall, fails, vi_only, vi_next;
} pi_drive;

static inline double dmin(double a, double b) { return b < a ? b : a; }
static inline double dmax(double a, double b) { return b > a ? b : a; }

/* Triangle index of the state pair x < y. */
static inline size_t sp_index(uint32_t n, uint32_t x, uint32_t y)
{
    return (size_t)x * (2 * (size_t)n - x - 1) / 2 + (y - x - 1);
}

/* The masses an LP transports (kantorovich.c): see the comment at the top. */
static inline void reduced(const pi_c *c, uint32_t i, uint32_t j, pw *w, uint32_t *lm, uint32_t *ln)
{
    mdpm__dist_reduce(&c->dist[i], &c->dist[j], c->reduce, w->ia, w->wa, lm, w->ib, w->wb, ln);
}

static uint8_t *slot_of(const pi_c *c, size_t k) { return c->bas + k * c->slot * c->cell_bytes; }

/* pi_rows.c: one row x (or pair i, for JOB_FINAL; band, for JOB_SCATTER) of a job */
static void rows_pass(pi_c *c, pw *w, uint32_t x);
static void rows_apply(pi_c *c, pw *w, uint32_t x);
static void rows_scatter(pi_c *c, uint32_t band);
static void rows_final(pi_c *c, pw *w, uint32_t i);

/* pi_jobs.c */
static int jobs_report(pi_c *c, int force);
static void jobs_work(pi_c *c, pw *w, int main_thread);
static int jobs_run(pi_c *c, int job, const double *vin, double *vout);
static double jobs_change(const pi_c *c);

/* pi_eval.c */
static int eval_solve(pi_c *c, double *x, double *r, double *rh, double *p, double *v, double *t,
                      size_t len, double tol);

/* pi_ckpt.c (CKPT_MISSING, ckpt_head.h: no checkpoint file, start afresh) */
static int pick_save(pi_c *c, double *x, pi_drive *dv, uint32_t it, double change);
static int pick_load(pi_c *c, double *x, pi_drive *dv, uint32_t *it);

/* pi_prepass.c */
static int prepass_undiscounted_ok(pi_c *c);

#endif
