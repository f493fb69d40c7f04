/* SPDX-License-Identifier: MIT */
/*
 * vi_int.h -- the value-iteration wing of the compiler (solvers
 * reference and fast) and what its rooms share (not installed).
 *
 * The front door (compile.c, solver.h) resolves the options, sets up the
 * problem and makes the result; this wing computes the fixed point of F
 * (docs/metric.md) by value iteration in six files, one concern each, with
 * a per-file prefix so that a call names its file:
 *
 *   vi.c          mdpm__vi_run(), vi_*: the wing's set-up, the iteration
 *                 driver, a part's sync
 *   lpterm.c      term_*:  the Kantorovich terms -- reduced distributions,
 *                 closed forms, transport calls and their stored bases
 *   anchor.c      anc_*:   entry bounds, per-state-pair anchors, narrowing,
 *                 the bounded rows of an iteration
 *   prog.c       store_*: the program store (records of closed forms) and
 *                 its single-thread passes
 *   pass.c        pass_*:  work units, one pass on the shared pool (pool.c)
 *   checkpoint.c  ckpt_*:  saving and restoring the whole solver state
 *
 * They are built as one translation unit, vi_all.c (as Lua's onelua.c
 * does): the hot loops cross the files (an anchored row calls into the
 * terms for every LP it solves; the closed forms below are inlined into
 * both the anchors and the store), and a build of separate objects ran
 * more instructions (docs/architecture.md has the numbers).  The functions
 * the files share are therefore static (MDPM_CF) and their names need no
 * library prefix; a file compiled on its own (MDPM_CF defined empty) links
 * too, for measuring exactly that.
 *
 * struct compiler is split into its parts; each part is written by the one
 * file named at it (set-up aside: vi.c copies the problem from the front
 * door's mdpm_problem).  Where one concern hands something to another, it
 * is an argument or a returned value, never a field the other reads.
 */
#ifndef MDPM_VI_INT_H
#define MDPM_VI_INT_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "metric/ckpt_head.h" /* CKPT_MISSING */
#include "metric/lp.h"
#include "mdpm/mdpm_part.h"
#include "metric/solver.h" /* the problem, the pool, the reporter */
#include "metric/offs.h" /* offs: per-LP offsets */
#include "metric/transport.h"

#ifndef MDPM_CF
#define MDPM_CF static
#endif

/* ================================================================ tunables
 *
 * Every number of the compiler that trades one cost against another, with
 * what it trades and how it was chosen.  None of them changes an answer:
 * each only decides which exact method computes a value (the results are
 * bit-identical for every setting), so they are measured in time and
 * instructions (docs/performance.md, "Anchors" onwards, has the runs).
 * Rounding allowances (1e-12 relative, 1e-15 absolute, in the bounds) are
 * not among them: they keep the bounds sound and are not traded.
 */

/* Anchors (anchor.c).  Candidate entries and lines kept per state pair, at
 * most: a pair whose candidates do not fit is evaluated in full (slower,
 * not wrong).  32 candidates fit a 32-bit line mask. */
#define ANC_CAP 32
#define ANC_LINES 16
/* The slack of anchors taken in iteration k: f gamma ||d_{k-1} - d_{k-2}||.
 * Each change is at most gamma times the one before, so from here on d
 * moves by at most gamma/(1-gamma) times the last change: f = ANC_MARGIN
 * gamma/(1-gamma) (at most ANC_SLACK) lets an anchor last to convergence,
 * and anc_narrow() shrinks it as d settles (callgrind, clusters, gamma
 * 0.9: f = 2, 4, 9.45, 16: 438, 291, 175, 179 M instructions). */
#define ANC_SLACK 16.0
#define ANC_MARGIN 1.05
/* When the candidates for the iteration's slack do not fit ANC_CAP or
 * ANC_LINES, anc_lines() tries ANC_TRIES slacks, each ANC_SHRINK times
 * smaller, before giving up on the pair. */
#define ANC_TRIES 4
#define ANC_SHRINK 4.0
/* An anchor is narrowed when the iteration's slack is this many times
 * smaller than its own (narrowing at 16x: 142 M on the clusters; then 4x
 * once the store's narrowing got cheap, docs/performance.md). */
#define ANC_NARROW 4.0

/* The program store (prog.c).  Pairs whose deltas are all closed forms are
 * evaluated in full, not anchored, until anchors would keep at most
 * PROG_GO of their entries (measured on every PROG_SAMPLE-th pair): before
 * that an anchor keeps nearly all of them and costs more than it saves
 * (anchoring from iteration 2 instead of 16 on the clusters: 166 against
 * 159 M instructions). */
#define PROG_SAMPLE 64
#define PROG_GO 0.4
/* The unanchored records take 56 bytes per delta: allowed up to
 * PROG_LIMIT times the output plus PROG_LIMIT_EXTRA bytes (the grid's
 * would be seven times); beyond that the store holds anchored records
 * only. */
#define PROG_LIMIT 4
#define PROG_LIMIT_EXTRA ((size_t)4 << 20)
/* The store is rebuilt once more than one record in PROG_STALE is stale
 * (its anchor changed under it). */
#define PROG_STALE 8

/* The passes (pass.c).  Workers run only passes whose single-thread
 * estimate is at least POOL_MIN_PASS seconds: each pass rewrites d, and a
 * second core must fetch the lines the first one wrote (clusters, 2
 * threads: each of 89 passes of 0.1 ms took longer than on one).  Waiters
 * spin for up to POOL_SPIN seconds before they sleep (solver.h).  With the
 * default thread count, models with fewer than POOL_TINY LPs start no
 * workers at all (the table of solvers, compile.c; POOL_TINY in solver.h). */
#define POOL_MIN_PASS 1e-3
/* The cost model of a cold pass, single-thread seconds per LP (a transport
 * LP ~5 us, a 2x2 closed form ~10 ns, measured on the benchmark models),
 * for the first iteration's and the final pass's POOL_MIN_PASS test. */
#define TERM_TP_SECONDS 5e-6
#define TERM_CF_SECONDS 1e-8

/* ============================================================ small helpers */

/* Never NaN here: plain comparisons, which inline (fmin/fmax are calls). */
static inline double dmin(double a, double b) { return b < a ? b : a; }
static inline double dmax(double a, double b) { return b > a ? b : a; }

/* Set bits of mask (few: a line's candidates). */
static inline unsigned bit_count(uint32_t mask)
{
    unsigned k = 0;
    for (; mask; mask &= mask - 1)
        k++;
    return k;
}

/* Index of the lowest set bit of mask (not 0). */
static inline unsigned low_bit(uint32_t mask)
{
#if defined(__GNUC__)
    return (unsigned)__builtin_ctzl((unsigned long)mask);
#else
    unsigned q = 0;
    while (!(mask >> q & 1))
        q++;
    return q;
#endif
}

/* ================================================================ the parts */

/* How each LP (pair of state-action pairs i < j) is computed (lpterm.c). */
enum { LP_ZERO = 0, LP_POINTS = 1, LP_CLOSED = 2, LP_TRANSPORT = 3, LP_CLOSED2 = 4 };

/* The Kantorovich terms (lpterm.c writes; set up by term_plan()). */
typedef struct cterm {
    /* per state x, its distinct actions ua[x*na .. x*na+nu[x]), the first
     * of each group with the same distribution and reward */
    uint32_t *nu, *ua;
    /* a stored basis per LP, cells of cell_bytes */
    offs basis_off;        /* N(N-1)/2 + 1 offsets, in cells */
    uint8_t *basis;
    uint8_t *basis_ok;     /* 1 once an LP has a stored basis */
    unsigned cell_bytes;
    uint8_t *lpclass;      /* LP_* above */
    offs cf_off;           /* closed forms: N(N-1)/2 + 1 offsets into cf_idx */
    uint32_t *cf_idx;      /* cost index u*n + v per term */
    double *cf_w;          /* weights, also at cf_off */
    /* the last exact K of each transport LP and the iteration that
     * computed it, to bound it without solving */
    double *klast;
    uint32_t *kiter;       /* 0: never solved */
    double pass_work;      /* single-thread seconds a cold pass takes, roughly */
} cterm;

#define ANC_NONE 0xFFu     /* anc.n: no anchor */
/* anc.cf per state pair: whether every candidate has a closed form. */
enum anc_cf { ANC_CF_OPEN = 0, ANC_CF_CLOSED = 1, ANC_CF_RAW = 2 /* anc_compile() not run yet */ };

/* Kinds of anchored candidates (anc_compile()), in the order they are
 * evaluated. */
enum {
    AK_ZERO,  /* K = 0 (LP_ZERO, or gamma = 0: the term is not computed) */
    AK_POINT, /* d[arg] (LP_POINTS) */
    AK_C1,    /* one term, offset arg (LP_CLOSED) */
    AK_C2,    /* two terms, offset arg (LP_CLOSED) */
    AK_2X2,   /* LP_CLOSED2 at offset arg */
    AK_CN,    /* LP_CLOSED with more terms: term_closed_value() of LP arg */
    AK_TP     /* a transport LP (arg: its index): not closed */
};

/* Anchors per state pair, by triangle index (anchor.c writes; anc_plan()). */
typedef struct canc {
    double *cum, *h;       /* the cumulative change and slack taken at */
    uint8_t *n, *nl;       /* candidates and lines; n ANC_NONE: none */
    uint32_t cap, lines;   /* candidates and lines per anchor: ANC_CAP and
                            * ANC_LINES, or fewer when the states have
                            * fewer distinct actions */
    uint16_t *e;           /* (a << 8 | b) per candidate */
    uint32_t *l;           /* a bit mask over the candidates per line */
    uint32_t *arg;         /* per candidate: its AK_* argument, anc_compile() */
    int ok;                /* closed-form offsets fit arg: anchors allowed */
    uint8_t *ks;           /* per pair: where each kind starts, anc_kind_starts() */
    uint8_t *k, *cf;       /* per candidate its AK_* kind; per pair enum anc_cf */
} canc;

/* Which pass anchors the store's unanchored records (prog.c). */
enum pstore_go { STORE_GO_WAIT = 0, STORE_GO_NOW = 1, STORE_GO_DONE = 2 };

/* The program store (prog.c writes; pstore_plan(), pstore_build()): state
 * pairs whose every delta is a closed form, as uniform programs grouped by
 * shape. */
typedef struct cpstore {
    uint8_t *dense;        /* per pair: every delta closed, none of more than 2 terms */
    uint32_t *done;        /* per pair: the iteration the store evaluated it in */
    uint32_t *count;       /* PROG_KEYS: records per shape (pstore_build()) */
    uint8_t *buf;          /* cap bytes from the context's allocator, not an
                            * arena (which would zero it); len used */
    size_t len, cap, limit;
    uint64_t stale;        /* anchors taken or narrowed since the store was built */
    int built, dense_in;   /* built; with the unanchored pairs */
    int go;                /* enum pstore_go */
    uint64_t sparse;       /* anchored records in the store */
    int anc_go;            /* dense pairs are anchored (until then: in full) */
} cpstore;

typedef struct compiler compiler;

/* One thread's scratch and counters (pass.c hands it to the others). */
typedef struct worker {
    compiler *c;
    mdpm_lp lp;
    mdpm_tp tp;
    double *dbuf;          /* na*na deltas of one state pair */
    double *wa, *wb;       /* reduced masses */
    uint32_t *ia, *ib;     /* and their states */
    mdpm_tp_cell *cells;   /* basis scratch */
    uint64_t solved, skipped, warm_hits, bounded;
    uint64_t pub_solved, pub_skipped; /* copies published under the lock */
    double *lo, *hi;       /* na*na interval of each delta (bounded iterations) */
    uint8_t *exact;        /* na*na: delta known exactly */
    uint8_t *mark;         /* na*na scratch */
    uint32_t *line;        /* na: the entries of one line */
    uint32_t *code;        /* na*na: entry -> a*na + b (bounded iterations) */
    uint64_t anchored;     /* state pairs evaluated from an anchor */
    uint64_t stale;        /* anchors this pass took or narrowed */
    uint64_t samp_c, samp_e; /* sampled pairs' would-be candidates and entries */
    double change;
    int rc;
    uint32_t err_i, err_j;
} worker;

/* The pass in progress (pass.c writes). */
typedef struct cpass {
    uint64_t next, total, done;
    uint64_t unit0;          /* the pass's first work unit (a part's first row) */
    int stop;
    const uint32_t *pstore_done; /* this pass: store.done when the store ran it */
    double last_pass;      /* the last iteration pass, single-thread seconds */
} cpass;

struct compiler {
    /* the problem (vi.c copies it from mdpm_problem, once) */
    mdpm_ctx *ctx;
    const mdpm_model *m;
    const mdpm_compile_opts *o;
    uint32_t n, na, N;
    uint32_t maxlen;       /* the longest distribution's support */
    double gamma, cg, cr;
    int fast, reduce;      /* fast solver; transport only p-q (d0 is a metric) */
    mdpm_dist *dist;       /* per pair p = x*na + a */
    double *d0;            /* n*n */
    worker *w;
    unsigned threads;
    mdpm_pool *pool;       /* the front door's (solver.h) */
    mdpm_report *rep;
    /* the iteration (vi.c) */
    double *cum;           /* cum[t] = sum of the sup changes of iterations 1..t */
    uint32_t cum_cap, iter;
    double anc_slack;      /* H for anchors taken in this iteration; 0: none */
    const double *d;       /* this pass's cost of the Kantorovich terms */
    double *dn;            /* iteration output (n*n) */
    double *D;             /* final-pass output (triangle) */
    int final_pass;
    mdpm_progress *prog;   /* rep's: vi.c's fields, and pass_fill()'s counts */
    double iter_time;
    uint32_t iter_count;
    double rate, prev_rate;  /* the last two ratios of successive changes */
    double first_iter, iter_wall[3]; /* wall seconds of the first and the last three iterations */
    uint64_t solved_iters;   /* LPs the iterations solved (for the final pass's estimate) */
    /* a part (mdpm_compile_part()): state rows [x0, x1), whose LPs are
     * [k0, k0 + nlp) and state pairs [sp0, sp0 + nsp) in the triangles; the
     * per-LP and per-state-pair arrays hold those only, indexed from 0
     * (lp_at(), sp_at()).  A whole compile is the part of every row. */
    const mdpm_part *part;
    uint32_t x0, x1;
    size_t k0, nlp, sp0, nsp;
    /* the rooms */
    cterm term;
    canc anc;
    cpstore pstore;
    cpass pass;
};

/* Index of LP (i < j) in the per-LP arrays, and of state pair (x < y) in
 * the per-state-pair ones: triangle indices less the part's first. */
static inline size_t lp_at(const compiler *c, uint32_t i, uint32_t j)
{
    return mdpm_tri_index(c->N, i, j) - c->k0;
}

static inline size_t sp_at(const compiler *c, uint32_t x, uint32_t y)
{
    return mdpm_tri_index(c->n, x, y) - c->sp0;
}

/* ============================================ what the files offer each other */

/* lpterm.c */
/* iter: the arrays only iterations use (last K and its iteration), which
 * the wing releases before the final pass */
MDPM_CF int term_plan(compiler *c, mdpm_arena *arena, mdpm_arena *iter);
MDPM_CF int term_delta(compiler *c, worker *w, uint32_t i, uint32_t j, size_t k, const double *d,
                       double *out);

/* K of a 2x2 closed form (term_closed_form()); never below 0, which it is
 * in exact arithmetic, as the minimum of nonnegative costs. */
static inline double term_closed2_raw(const uint32_t *ix, const double *cw, const double *d)
{
    double c11 = d[ix[0]], c12 = d[ix[1]], c21 = d[ix[2]], c22 = d[ix[3]], S = c11 - c12 - c21 + c22;
    return cw[2] * c12 + cw[3] * c21 + cw[4] * c22 + dmin(cw[0] * S, cw[1] * S);
}

/* x -> dmax(0, x) is nondecreasing, so it commutes with min and max, to the
 * bit (every zero it gives is +0): a max-min of term_closed2() values is
 * the clamped max-min of term_closed2_raw() values, one test instead of one
 * per term. */
static inline double term_closed2(const uint32_t *ix, const double *cw, const double *d)
{
    return dmax(0.0, term_closed2_raw(ix, cw, d));
}

/* K_d of LP k (pairs i < j) when it has a closed form (not LP_TRANSPORT):
 * cheaper to evaluate than to bound, so these are never bounded. */
static inline double term_closed_value(const compiler *c, size_t k, uint32_t i, uint32_t j,
                                       const double *d)
{
    switch (c->term.lpclass[k]) {
    case LP_POINTS:
        return d[(size_t)c->dist[i].idx[0] * c->n + c->dist[j].idx[0]];
    case LP_CLOSED: { /* one coupling: sum of weight * cost (term_plan()) */
        uint64_t at = offs_at(&c->term.cf_off, k);
        const uint32_t *ix = c->term.cf_idx + at;
        const double *cw = c->term.cf_w + at;
        double z = 0;
        for (uint32_t t = 0, nc = (uint32_t)(offs_at(&c->term.cf_off, k + 1) - at); t < nc; t++)
            z += cw[t] * d[ix[t]];
        return z;
    }
    case LP_CLOSED2: { /* 2x2: the better of the two end-point couplings */
        uint64_t at = offs_at(&c->term.cf_off, k);
        return term_closed2(c->term.cf_idx + at, c->term.cf_w + at, d);
    }
    default: /* LP_ZERO */
        return 0;
    }
}

/* anchor.c */
MDPM_CF size_t anc_pairs(const compiler *c);
MDPM_CF int anc_plan(compiler *c, mdpm_arena *arena);
MDPM_CF int anc_row(compiler *c, worker *w, uint32_t x, const uint32_t *pstore_done);
MDPM_CF void anc_compile(compiler *c, size_t sp, uint32_t x, uint32_t y);
MDPM_CF int anc_lines(compiler *c, uint8_t *pos, size_t sp, uint32_t mx, uint32_t my, const uint32_t *code,
                      const double *lo, const double *lmin, const double *umin, double B);
MDPM_CF uint32_t anc_narrow_lines(const uint32_t *lines, uint32_t nl, const double *lo, const double *hi,
                                  double H2, uint32_t *out, uint32_t *kept, double *Bout);
MDPM_CF void anc_sample(const compiler *c, worker *w, size_t sp, const double *lo, uint32_t mx, uint32_t my);
MDPM_CF void anc_resumed(compiler *c);

/* How far above a line's least upper bound u an entry can be and still be
 * its minimum while every delta moves by at most H (generous: rounding). */
static inline double anc_line_lim(double u, double H)
{
    return u + 2 * H + 1e-12 * (1 + fabs(u) + 2 * H);
}

/* prog.c */
/* What a store pass did: built or anchored the store (a one-off, whose time
 * is no estimate of the next pass), and evaluated every state pair. */
typedef struct pstore_ran {
    int once, all;
} pstore_ran;
MDPM_CF int pstore_plan(compiler *c, mdpm_arena *arena);
MDPM_CF pstore_ran pstore_run(compiler *c, worker *w);
MDPM_CF void pstore_collect(compiler *c, uint64_t *kept, uint64_t *seen);
MDPM_CF void pstore_fold(compiler *c, uint64_t kept, uint64_t seen);
MDPM_CF void pstore_resumed(compiler *c);

/* pass.c */
MDPM_CF void pass_fill(void *ud, mdpm_progress *p);
MDPM_CF int pass_report(compiler *c, int force);
MDPM_CF int pass_run(compiler *c);
MDPM_CF void pass_thread(void *ud, unsigned t);
MDPM_CF void pass_thread_exit(void *ud, unsigned t);

/* checkpoint.c */
/* ckpt_load(): CKPT_MISSING (ckpt_head.h) when there is no checkpoint file (start from d0) */
MDPM_CF int ckpt_save(compiler *c, const char *path, double *d, uint32_t it, double change);
MDPM_CF int ckpt_load(compiler *c, const char *path, double *d, uint32_t *it, double *change);
MDPM_CF const char *ckpt_find(compiler *c);

#endif
