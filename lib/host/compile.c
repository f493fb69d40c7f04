/*
 * compile.c -- the metric compiler: the fixed point of F (docs/metric.md).
 *
 * Two solvers for the Kantorovich terms, selected by opts.solver:
 * - reference: a fresh GLPK simplex solve for every LP in every iteration,
 *   except the cases whose answer is known without an LP (identical
 *   distributions: 0; two point masses: d(u,v)) and gamma = 0, where the
 *   term is multiplied by zero.  The ground truth.
 * - fast (default): transport only p - q (exact when d0 is a metric), closed
 *   forms prepared once (two point masses, one side a single point, two
 *   points each side), and otherwise the exact transportation simplex of
 *   transport.c warm-started from the LP's basis of the previous iteration;
 *   GLPK as the fallback.  In iterations, bounds and per-state-pair anchors
 *   skip what cannot decide a Hausdorff max-min.  Threads split the work.
 * docs/performance.md measures both.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>
#if MDPM_HAVE_THREADS
#include <pthread.h>
#endif

#include "kantorovich.h"
#include "pi.h"
#include "transport.h"

void mdpm_compile_opts_default(mdpm_compile_opts *o)
{
    memset(o, 0, sizeof *o);
    o->gamma = 0.9;
    o->ground_weight = NAN;
    o->reward_weight = 0.0;
    o->tol = 1e-6;
    o->max_iter = 1000;
    o->ground = MDPM_GROUND_HOPS;
    o->solver = MDPM_SOLVER_FAST;
    o->progress_interval = 0.1;
    o->checkpoint_every = 10;
}

static double ground_weight_of(const mdpm_compile_opts *o)
{
    return isnan(o->ground_weight) ? 1.0 - o->gamma : o->ground_weight;
}

int mdpm_compile_opts_check(mdpm_ctx *ctx, const mdpm_compile_opts *o)
{
    double cg = ground_weight_of(o);
    if (!(o->gamma >= 0.0 && o->gamma <= 1.0)) {
        mdpm__diag(ctx, "", 0, 0, "gamma must be in [0, 1], got %g", o->gamma);
        return MDPM_ERR_INVAL;
    }
    if (!(cg >= 0.0) || !isfinite(cg)) {
        mdpm__diag(ctx, "", 0, 0, "ground weight must be a finite number >= 0, got %g", cg);
        return MDPM_ERR_INVAL;
    }
    if (!(o->reward_weight >= 0.0) || !isfinite(o->reward_weight)) {
        mdpm__diag(ctx, "", 0, 0, "reward weight must be a finite number >= 0, got %g",
                   o->reward_weight);
        return MDPM_ERR_INVAL;
    }
    if (cg + o->reward_weight > 1.0 + 1e-12) {
        mdpm__diag(ctx, "", 0, 0, "ground weight + reward weight must not exceed 1, got %g + %g",
                   cg, o->reward_weight);
        return MDPM_ERR_INVAL;
    }
    if (!(o->tol >= 0.0) || !isfinite(o->tol)) {
        mdpm__diag(ctx, "", 0, 0, "tolerance must be a finite number >= 0, got %g", o->tol);
        return MDPM_ERR_INVAL;
    }
    if (o->ground != MDPM_GROUND_HOPS && o->ground != MDPM_GROUND_ZERO_ONE &&
        o->ground != MDPM_GROUND_FILE) {
        mdpm__diag(ctx, "", 0, 0, "unknown ground distance kind %d", o->ground);
        return MDPM_ERR_INVAL;
    }
    if (o->ground == MDPM_GROUND_FILE && !o->ground_matrix) {
        mdpm__diag(ctx, "", 0, 0, "ground kind 'file' needs a ground matrix");
        return MDPM_ERR_INVAL;
    }
    if (o->solver != MDPM_SOLVER_REFERENCE && o->solver != MDPM_SOLVER_FAST &&
        o->solver != MDPM_SOLVER_PI) {
        mdpm__diag(ctx, "", 0, 0, "unknown solver %d", o->solver);
        return MDPM_ERR_INVAL;
    }
    return MDPM_OK;
}

/* ------------------------------------------------------------ the compiler */

/*
 * Work is split into chunks handed out under a mutex, so threads balance
 * themselves.  Every result is a pure function of its own LP (and, on the
 * fast path, of that LP's own stored basis), and the sup-norm change is a
 * max, so the output is bit-identical for every thread count.
 */
typedef struct compiler compiler;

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
#if MDPM_HAVE_THREADS
    pthread_t th;
#endif
} worker;

struct compiler {
    mdpm_ctx *ctx;
    const mdpm_model *m;
    const mdpm_compile_opts *o;
    uint32_t n, na, N;
    uint32_t maxlen;       /* the longest distribution's support */
    double gamma, cg, cr;
    int fast, reduce;      /* fast solver; transport only p-q (d0 is a metric) */
    mdpm_dist *dist;       /* per pair p = x*na + a */
    /* fast path: per state x, its distinct actions ua[x*na .. x*na+nu[x]),
     * the first of each group with the same distribution and reward */
    uint32_t *nu, *ua;
    double *d0;            /* n*n */
    /* fast path: a stored basis per LP (pair of pairs), cells of cell_bytes */
    uint64_t *basis_off;   /* N(N-1)/2 + 1 offsets, in cells */
    uint8_t *basis;
    uint8_t *basis_ok;     /* 1 once an LP has a stored basis */
    unsigned cell_bytes;
    /* fast path, intermediate iterations: the last exact K of each transport
     * LP and the iteration that computed it, to bound it without solving */
    uint8_t *lpclass;      /* LP_* below */
    uint64_t *cf_off;      /* closed forms: N(N-1)/2 + 1 offsets into cf_idx */
    uint32_t *cf_idx;      /* cost index u*n + v per term */
    double *cf_w;          /* weights, also at cf_off */
    double *klast;
    uint32_t *kiter;       /* 0: never solved */
    double *cum;           /* cum[t] = sum of the sup changes of iterations 1..t */
    uint32_t cum_cap, iter;
    /* anchors per state pair (triangle index): the comment above ANC_CAP */
    double *anc_cum, *anc_h;
    uint8_t *anc_n, *anc_nl;  /* candidates and lines; anc_n ANC_NONE: none */
    uint32_t acap, alines;    /* candidates and lines per anchor: ANC_CAP and
                               * ANC_LINES, or fewer when the states have
                               * fewer distinct actions */
    uint16_t *anc_e;          /* (a << 8 | b) per candidate */
    uint32_t *anc_l;          /* a bit mask over the candidates per line */
    uint32_t *anc_arg;        /* per candidate: its AK_* argument, anchor_compile() */
    int anc_ok;               /* closed-form offsets fit anc_arg: anchors allowed */
    uint8_t *anc_ks;          /* per pair: where each kind starts, kind_starts() */
    uint8_t *anc_k, *anc_cf;  /* per candidate its AK_* kind; per pair: all
                               * closed (1), not (0), not compiled (ANC_RAW) */
    double anc_slack;      /* H for anchors taken in this iteration; 0: none */
    /* the program store (prog_build()): state pairs whose every delta is a
     * closed form, as uniform programs grouped by shape */
    uint8_t *p_dense;      /* per pair: every delta closed, none of more than 2 terms */
    uint32_t *p_done;      /* per pair: the iteration the store evaluated it in */
    uint32_t *p_count;     /* PROG_KEYS: records per shape (prog_build()) */
    uint8_t *p_buf;        /* p_cap bytes from the context's allocator, not an
                            * arena (which would zero it); p_len used */
    size_t p_len, p_cap, p_limit;
    uint64_t p_stale;      /* anchors taken or narrowed since the store was built */
    int p_built, p_dense_in; /* built; with the unanchored pairs */
    int p_skip;            /* this pass: bounded_row() skips what prog_pass() did */
    int p_all;             /* prog_pass() did every pair */
    int p_go;              /* 1: this pass anchors the unanchored records; 2: done */
    uint64_t p_sparse;     /* anchored records in the store */
    int anc_go;            /* p_dense pairs are anchored (until then: in full) */
    uint64_t bounded;      /* Kantorovich terms decided by bounds alone */
    /* the current pass */
    const double *d;       /* cost of the Kantorovich terms */
    double *dn;            /* iteration output (n*n) */
    double *D;             /* final-pass output (triangle) */
    int final_pass;
    uint64_t next, total, done;
    int stop;
    worker *w;
    unsigned threads;
#if MDPM_HAVE_THREADS
    pthread_mutex_t mu;
    pthread_cond_t go, idle; /* a pass starts; the last worker is done */
    unsigned started;        /* threads running, the caller's included; 0: none yet */
    unsigned pass_gen, running;
    int spin;                /* waiters spin first: no more threads than CPUs */
    int quit;
#endif
    mdpm_progress prog;
    double t0, last_report, iter_time;
    double pass_work;      /* single-thread seconds a cold pass takes, roughly */
    double last_pass;      /* the last iteration pass, single-thread seconds */
    uint32_t iter_count;
    double rate;
};

static void lock(compiler *c)
{
#if MDPM_HAVE_THREADS
    if (c->threads > 1)
        pthread_mutex_lock(&c->mu);
#else
    (void)c;
#endif
}

static void unlock(compiler *c)
{
#if MDPM_HAVE_THREADS
    if (c->threads > 1)
        pthread_mutex_unlock(&c->mu);
#else
    (void)c;
#endif
}

static int dist_equal(const mdpm_dist *p, const mdpm_dist *q)
{
    if (p->len != q->len)
        return 0;
    for (uint32_t i = 0; i < p->len; i++)
        if (p->idx[i] != q->idx[i] || p->w[i] != q->w[i])
            return 0;
    return 1;
}

/* Never NaN here: plain comparisons, which inline (fmin/fmax are calls). */
static inline double dmin(double a, double b) { return b < a ? b : a; }
static inline double dmax(double a, double b) { return b > a ? b : a; }

enum { LP_ZERO = 0, LP_POINTS = 1, LP_CLOSED = 2, LP_TRANSPORT = 3, LP_CLOSED2 = 4 };

/* The masses the fast path transports: (p-q)+ and (q-p)+ when d0 is a
 * metric (Kantorovich-Rubinstein: K depends on p - q only), else p and q. */
static void reduced(const compiler *c, const mdpm_dist *p, const mdpm_dist *q, worker *w,
                    uint32_t *lm, uint32_t *ln)
{
    uint32_t k = 0, l = 0, s = 0, t = 0;
    if (!c->reduce) {
        for (; s < p->len; s++)
            w->ia[s] = p->idx[s], w->wa[s] = p->w[s];
        for (; t < q->len; t++)
            w->ib[t] = q->idx[t], w->wb[t] = q->w[t];
        *lm = p->len;
        *ln = q->len;
        return;
    }
    while (s < p->len || t < q->len) {
        uint32_t u = s < p->len ? p->idx[s] : UINT32_MAX, v = t < q->len ? q->idx[t] : UINT32_MAX;
        double diff;
        uint32_t at;
        if (u == v)
            diff = p->w[s++] - q->w[t++], at = u;
        else if (u < v)
            diff = p->w[s++], at = u;
        else
            diff = -q->w[t++], at = v;
        if (diff > 0)
            w->ia[k] = at, w->wa[k++] = diff;
        else if (diff < 0)
            w->ib[l] = at, w->wb[l++] = -diff;
    }
    *lm = k;
    *ln = l;
}

static int transport(compiler *c, worker *w, size_t k, const mdpm_dist *p, const mdpm_dist *q,
                     const double *d, double *out);

/* K of a 2x2 closed form (closed_form()); never below 0, which it is in
 * exact arithmetic, as the minimum of nonnegative costs. */
static inline double closed2_raw(const uint32_t *ix, const double *cw, const double *d)
{
    double c11 = d[ix[0]], c12 = d[ix[1]], c21 = d[ix[2]], c22 = d[ix[3]], S = c11 - c12 - c21 + c22;
    return cw[2] * c12 + cw[3] * c21 + cw[4] * c22 + dmin(cw[0] * S, cw[1] * S);
}

/* x -> dmax(0, x) is nondecreasing, so it commutes with min and max, to the
 * bit (every zero it gives is +0): a max-min of closed2() values is the
 * clamped max-min of closed2_raw() values, one test instead of one per
 * term. */
static inline double closed2(const uint32_t *ix, const double *cw, const double *d)
{
    return dmax(0.0, closed2_raw(ix, cw, d));
}

/* K_d of LP k (pairs i < j) when it has a closed form (not LP_TRANSPORT):
 * cheaper to evaluate than to bound, so these are never bounded. */
static inline double closed_value(const compiler *c, size_t k, uint32_t i, uint32_t j, const double *d)
{
    switch (c->lpclass[k]) {
    case LP_POINTS:
        return d[(size_t)c->dist[i].idx[0] * c->n + c->dist[j].idx[0]];
    case LP_CLOSED: { /* one coupling: sum of weight * cost (plan_bases) */
        const uint32_t *ix = c->cf_idx + c->cf_off[k];
        const double *cw = c->cf_w + c->cf_off[k];
        double z = 0;
        for (uint32_t t = 0, nc = (uint32_t)(c->cf_off[k + 1] - c->cf_off[k]); t < nc; t++)
            z += cw[t] * d[ix[t]];
        return z;
    }
    case LP_CLOSED2: /* 2x2: the better of the two end-point couplings */
        return closed2(c->cf_idx + c->cf_off[k], c->cf_w + c->cf_off[k], d);
    default: /* LP_ZERO */
        return 0;
    }
}

/* K_d between the distributions of pairs i < j; k is their triangle index
 * (SIZE_MAX: work it out). */
static int kanto(compiler *c, worker *w, uint32_t i, uint32_t j, size_t k, const double *d, double *out)
{
    const mdpm_dist *p = &c->dist[i], *q = &c->dist[j];
    uint32_t n = c->n;
    if (!c->fast) {
        if (dist_equal(p, q) || (p->len == 1 && q->len == 1)) {
            w->skipped++;
            *out = p->len == 1 && q->len == 1 ? d[(size_t)p->idx[0] * n + q->idx[0]] : 0;
            return MDPM_OK;
        }
        w->solved++;
        return mdpm__lp_solve(&w->lp, p, q, d, n, out);
    }
    if (k == SIZE_MAX)
        k = mdpm_tri_index(c->N, i, j);
    if (c->lpclass[k] == LP_TRANSPORT)
        return transport(c, w, k, p, q, d, out);
    w->skipped++;
    *out = closed_value(c, k, i, j, d);
    return MDPM_OK;
}

/* Closed forms of LP k, prepared once: LP_CLOSED when one side of the
 * reduced masses is a single point (the only coupling ships everything
 * there), LP_CLOSED2 for two points on each side (couplings x11 = t, x12 =
 * a1-t, x21 = b1-t, x22 = a2-b1+t for t in [max(0,b1-a2), min(a1,b1)]: the
 * cost is linear in t, so an end point is optimal).  Returns the number of
 * slots it takes at cf_off[k] in cf_idx and cf_w, and with write fills
 * them: a cost index and a weight per term; the 2x2 form has the four cost
 * indices c11 c12 c21 c22 and tlo, thi, a1, b1, a2-b1, for K = a1 c12 +
 * b1 c21 + (a2-b1) c22 + min over t in {tlo, thi} of t (c11-c12-c21+c22). */
static uint32_t closed_form(compiler *c, const worker *w, uint32_t lm, uint32_t ln, size_t k, int write)
{
    uint32_t n = c->n, nc = 0;
    uint32_t *ix = write ? c->cf_idx + c->cf_off[k] : NULL;
    double *cw = write ? c->cf_w + c->cf_off[k] : NULL;
    if (lm == 0 || ln == 0) /* LP_ZERO: equal up to rounding */
        return 0;
    if (lm == 1 || ln == 1) {
        for (uint32_t s = 0; s < lm; s++)
            for (uint32_t t = 0; t < ln; t++, nc++)
                if (write) {
                    ix[nc] = w->ia[s] * n + w->ib[t];
                    cw[nc] = lm == 1 ? w->wb[t] : w->wa[s];
                }
        return nc;
    }
    if (write) {
        double a1 = w->wa[0], a2 = w->wa[1], b1 = w->wb[0];
        double tlo = b1 - a2 > 0 ? b1 - a2 : 0, thi = a1 < b1 ? a1 : b1;
        if (tlo > thi)
            tlo = thi; /* the masses balance only up to rounding */
        cw[0] = tlo, cw[1] = thi, cw[2] = a1, cw[3] = b1, cw[4] = a2 - b1;
        for (uint32_t s = 0; s < 2; s++)
            for (uint32_t t = 0; t < 2; t++)
                ix[2 * s + t] = w->ia[s] * n + w->ib[t];
    }
    return 5; /* slots: 4 cost indices (and 1 unused), 5 weights */
}

/* A transport LP: the simplex of transport.c from the LP's stored basis. */
static int transport(compiler *c, worker *w, size_t k, const mdpm_dist *p, const mdpm_dist *q,
                     const double *d, double *out)
{
    uint32_t n = c->n, lm, ln;
    reduced(c, p, q, w, &lm, &ln);
    for (uint32_t s = 0; s < lm; s++)
        for (uint32_t t = 0; t < ln; t++)
            w->tp.cost[(size_t)s * ln + t] = d[(size_t)w->ia[s] * n + w->ib[t]];
    uint32_t ncell = lm + ln - 1;
    /* A basis optimal for d0 (iteration 1) is a poor start for d1, which
     * looks nothing like the ground distance: a cold least-cost start needs
     * fewer pivots (50x10: iteration 2 takes 0.91 s instead of 1.37 s, and
     * the bases it leaves make iterations 3-5 faster too).  Later bases stay
     * good starts; cold ones there were slower. */
    int warm = c->basis_ok[k] && c->kiter[k] > 1;
    uint8_t *store = c->basis + c->basis_off[k] * c->cell_bytes;
    if (warm)
        for (uint32_t e = 0; e < ncell; e++) {
            if (c->cell_bytes == 2)
                w->cells[e].i = store[2 * e], w->cells[e].j = store[2 * e + 1];
            else
                memcpy(&w->cells[e], store + 4 * e, 4);
        }
    uint32_t piv;
    int rc = mdpm__tp_solve(&w->tp, lm, ln, w->wa, w->wb, w->cells, warm, out, &piv);
    if (c->klast) {
        c->klast[k] = *out;
        c->kiter[k] = c->iter;
    }
    if (rc) {
        /* pivot cap: solve it with GLPK on the full supports instead */
        w->solved++;
        c->basis_ok[k] = 0;
        rc = mdpm__lp_solve(&w->lp, p, q, d, n, out);
        if (c->klast)
            c->klast[k] = *out;
        return rc;
    }
    w->solved++;
    if (warm && piv == 0)
        w->warm_hits++;
    for (uint32_t e = 0; e < ncell; e++) {
        if (c->cell_bytes == 2)
            store[2 * e] = (uint8_t)w->cells[e].i, store[2 * e + 1] = (uint8_t)w->cells[e].j;
        else
            memcpy(store + 4 * e, &w->cells[e], 4);
    }
    c->basis_ok[k] = 1;
    return MDPM_OK;
}

/* delta_d((x,a),(y,b)) for pairs i = x*na+a, j = y*na+b; k as for kanto(). */
static int delta(compiler *c, worker *w, uint32_t i, uint32_t j, size_t k, const double *d, double *out)
{
    uint32_t x = i / c->na, y = j / c->na;
    double v = c->cr * fabs(c->m->r[i] - c->m->r[j]) + c->cg * c->d0[(size_t)x * c->n + y];
    if (c->gamma > 0.0 && i != j) {
        double kv;
        int rc = i < j ? kanto(c, w, i, j, k, d, &kv) : kanto(c, w, j, i, k, d, &kv);
        if (rc) {
            w->rc = rc;
            w->err_i = i;
            w->err_j = j;
            return rc;
        }
        v += c->gamma * kv;
    } else {
        w->skipped++;
    }
    *out = v;
    return MDPM_OK;
}

/* Throttled progress callback; returns MDPM_ERR_INTERRUPTED on cancel.
 * Called from the main thread only. */
static int report(compiler *c, int force)
{
    if (!c->o->progress)
        return MDPM_OK;
    double now = mdpm__now();
    if (!force && now - c->last_report < c->o->progress_interval)
        return MDPM_OK;
    c->last_report = now;
    lock(c);
    c->prog.pairs_done = c->done;
    c->prog.lps_solved = c->prog.lps_skipped = 0;
    for (unsigned t = 0; t < c->threads; t++) {
        c->prog.lps_solved += c->w[t].pub_solved;
        c->prog.lps_skipped += c->w[t].pub_skipped;
    }
    unlock(c);
    c->prog.elapsed = now - c->t0;
    c->prog.remaining = -1;
    if (c->iter_count > 0) {
        double per_iter = c->iter_time / c->iter_count;
        double left_iters = 1.0; /* the final pass */
        if (!c->prog.final_pass && c->prog.change > c->prog.threshold && c->prog.change > 0) {
            double rate = c->rate > 0 && c->rate < 1 ? c->rate : c->gamma;
            if (rate > 0 && rate < 1)
                left_iters += ceil(log(c->prog.threshold / c->prog.change) / log(rate));
            else
                left_iters += c->o->max_iter - c->iter_count;
            if (left_iters > (double)c->o->max_iter - c->iter_count + 1)
                left_iters = (double)c->o->max_iter - c->iter_count + 1;
        }
        double frac = c->prog.pairs_total ? (double)c->prog.pairs_done / c->prog.pairs_total : 0;
        c->prog.remaining = per_iter * (left_iters - frac);
        if (c->prog.remaining < 0)
            c->prog.remaining = 0;
    }
    return c->o->progress(c->o->progress_ud, &c->prog) ? MDPM_ERR_INTERRUPTED : MDPM_OK;
}

/* Hand out the next chunk [*lo, *hi) of work units; 0 when done or stopped. */
static int grab(compiler *c, worker *w, uint64_t chunk, uint64_t finished, uint64_t *lo, uint64_t *hi)
{
    lock(c);
    c->done += finished;
    w->pub_solved = w->solved; /* for report(), which reads them under the lock */
    w->pub_skipped = w->skipped;
    int more = !c->stop && c->next < c->total;
    if (more) {
        *lo = c->next;
        *hi = c->next + chunk < c->total ? c->next + chunk : c->total;
        c->next = *hi;
    }
    unlock(c);
    return more;
}

/*
 * Hausdorff distance of one state pair when most deltas need not be solved.
 * Iteration k uses cost d_{k-1}; an LP last solved in iteration j (cost
 * d_{j-1}) has moved by at most ||d_{k-1} - d_{j-1}|| <= cum[k-1] -
 * cum[j-1] (K is 1-Lipschitz in the cost).  Each delta is then known to lie
 * in [lo, hi]; h = max over rows and columns of their minimum, and a line
 * needs exact values only while it could still be the maximum, and within a
 * line only entries whose lower bound is below the line's best value.  The
 * result is exact: every value that decides h is solved.
 *
 * Anchors make that cheaper in the later iterations, where most of a state
 * pair's entries are far from mattering: after a full evaluation in
 * iteration k0 with every delta in [lo, hi], take a slack H.  While all
 * deltas have moved by at most H since (gamma (cum[k-1] - cum[k0-1]) <= H),
 * a line L's minimum is attained among its entries with lo < u_L + 2H (u_L:
 * the line's least hi; an entry above that is above the one attaining u_L),
 * and a line with u_L + 2H <= B = max_L' (min lo over L') cannot be the
 * maximum (the line attaining B is kept).  Only those candidates are looked
 * at until the slack runs out; the pair is then evaluated in full and
 * anchored afresh.  While an anchor holds, the LPs outside its candidates
 * are not solved, so the evaluation after it meets wider intervals.  As d
 * settles, anchor_narrow() applies the same rule to the candidates alone
 * with a smaller slack (the argument is there).  bounded_row() runs a row of
 * state pairs; full_hausdorff() is the full evaluation, anchored_closed()
 * and anchored_general() the anchored one.
 */
#define ANC_CAP 32       /* candidate entries kept per state pair, at most */
#define ANC_LINES 16     /* candidate lines kept per state pair, at most */
#define ANC_NONE 0xFFu   /* no anchor */
#define ANC_RAW 2        /* anc_cf: anchor_compile() not run yet */
/* The slack of anchors taken in iteration k: f gamma ||d_{k-1} - d_{k-2}||.
 * Each change is at most gamma times the one before, so from here on d
 * moves by at most gamma/(1-gamma) times the last change: f = 1.05
 * gamma/(1-gamma) (at most ANC_SLACK) lets an anchor last to convergence,
 * and anchor_narrow() shrinks it as d settles (callgrind, clusters, gamma
 * 0.9: f = 2, 4, 9.45, 16: 438, 291, 175, 179 M instructions). */
#define ANC_SLACK 16.0
/* An anchor is narrowed when the iteration's slack is this many times smaller. */
#define ANC_NARROW 4.0
/* Pairs whose deltas are all closed forms are evaluated in full, not
 * anchored, until anchors would keep at most PROG_GO of their entries
 * (measured on every PROG_SAMPLE-th pair): before that an anchor keeps
 * nearly all of them and costs more than it saves. */
#define PROG_SAMPLE 64
#define PROG_GO 0.4

/* State pairs with an anchor slot (one spare: never zero-sized); none with
 * one action (the only entry is always solved), more than 64, or closed
 * forms too many for 32-bit offsets (anc_ok). */
static size_t anc_pairs(const compiler *c)
{
    return c->fast && c->anc_ok && c->na >= 2 && c->na <= 64 ? (size_t)c->n * (c->n - 1) / 2 + 1 : 0;
}


/* delta of entry (a, b) of state pair (x, y): exact (returns 1 in *exact)
 * or an interval from the LP's last exact value and the drift since. */
static int entry_bounds(compiler *c, worker *w, uint32_t x, uint32_t y, uint32_t a, uint32_t b,
                        double base, double *lo, double *hi, uint8_t *exact)
{
    uint32_t na = c->na, i = x * na + a, j = y * na + b, k = c->iter;
    size_t t = mdpm_tri_index(c->N, i, j);
    if (c->cr != 0)
        base += c->cr * fabs(c->m->r[i] - c->m->r[j]);
    if (c->lpclass[t] != LP_TRANSPORT || c->gamma == 0) {
        *exact = 1;
        w->skipped++;
        *lo = *hi = base + c->gamma * closed_value(c, t, i, j, c->d);
        return MDPM_OK;
    }
    if (c->kiter[t] != 0) {
        double kl = c->klast[t], drift = c->cum[k - 1] - c->cum[c->kiter[t] - 1];
        drift += 1e-12 * (drift + kl) + 1e-15; /* rounding of the sums */
        *lo = base + c->gamma * dmax(0.0, kl - drift);
        *hi = base + c->gamma * (kl + drift);
        *exact = 0;
        return MDPM_OK;
    }
    *exact = 1;
    if (delta(c, w, i, j, t, c->d, lo))
        return w->rc;
    *hi = *lo;
    return MDPM_OK;
}

/* One line's part in a state pair's max-min: its minimum, solving entries
 * lazily (the smallest lower bound first) only while the line could still
 * raise *best, which it then raises.  The line's entries are ix[0..k), as
 * indices into lo/hi/ex; each is entry a*na + b = code[ix]. */
static int line_max_min(compiler *c, worker *w, uint32_t x, uint32_t y, const uint32_t *ix, uint32_t k,
                        const uint32_t *code, double *lo, double *hi, uint8_t *ex, double *best)
{
    uint32_t na = c->na;
    double line_hi = INFINITY;
    for (uint32_t t = 0; t < k; t++)
        line_hi = dmin(line_hi, hi[ix[t]]);
    if (line_hi <= *best)
        return MDPM_OK; /* this line's minimum cannot raise the maximum */
    double cur = INFINITY;
    for (;;) {
        /* the unsolved entry with the smallest lower bound below cur */
        uint32_t pick = UINT32_MAX;
        for (uint32_t t = 0; t < k; t++)
            if (ex[ix[t]])
                cur = dmin(cur, lo[ix[t]]);
        double plo = cur;
        for (uint32_t t = 0; t < k; t++)
            if (!ex[ix[t]] && lo[ix[t]] < plo)
                plo = lo[ix[t]], pick = ix[t];
        if (pick == UINT32_MAX || cur <= *best)
            break;
        uint32_t e = code[pick], i = x * na + e / na, j = y * na + e % na;
        if (delta(c, w, i, j, mdpm_tri_index(c->N, i, j), c->d, &lo[pick]))
            return w->rc;
        hi[pick] = lo[pick];
        ex[pick] = 1;
    }
    *best = dmax(*best, cur);
    return MDPM_OK;
}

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

enum {
    AK_ZERO,  /* K = 0 (LP_ZERO, or gamma = 0: the term is not computed) */
    AK_POINT, /* d[arg] (LP_POINTS) */
    AK_C1,    /* one term, offset arg (LP_CLOSED) */
    AK_C2,    /* two terms, offset arg (LP_CLOSED) */
    AK_2X2,   /* LP_CLOSED2 at offset arg */
    AK_CN,    /* LP_CLOSED with more terms: closed_value() of LP arg */
    AK_TP     /* a transport LP (arg: its index): not closed */
};

/* anc_ks of state pair sp: where each kind's candidates start (they are in
 * order of kind); entry AK_TP + 1 is the count. */
static void kind_starts(compiler *c, size_t sp)
{
    uint8_t *ks = c->anc_ks + sp * 8;
    const uint8_t *kind = c->anc_k + sp * c->acap;
    uint32_t ne = c->anc_n[sp], q = 0;
    for (unsigned k = 0; k <= AK_TP; k++) {
        ks[k] = (uint8_t)q;
        while (q < ne && kind[q] == k)
            q++;
    }
    ks[AK_TP + 1] = (uint8_t)q;
}

/* Line masks over positions: bit q becomes bit pos[q]. */
static void remap_lines(uint32_t *lines, uint32_t nl, const uint8_t *pos)
{
    for (uint32_t l = 0; l < nl; l++) {
        uint32_t mask = 0;
        for (uint32_t old = lines[l]; old; old &= old - 1)
            mask |= UINT32_C(1) << pos[low_bit(old)];
        lines[l] = mask;
    }
}

/* Insert line mask with lower bound k into lines/key[0..*nl), kept in order
 * of the lower bound, highest first: the likeliest maximum first. */
static void insert_line(uint32_t *lines, double *key, uint32_t *nl, uint32_t mask, double k)
{
    uint32_t at = (*nl)++;
    while (at > 0 && key[at - 1] < k) {
        key[at] = key[at - 1];
        lines[at] = lines[at - 1];
        at--;
    }
    key[at] = k;
    lines[at] = mask;
}

/* An anchor's candidates, compiled for the anchored evaluation: a kind per
 * candidate and its argument (a cost index into d, an offset into
 * cf_idx/cf_w, or the LP index), so that evaluating it is closed_value()
 * without looking anything up; per pair whether every candidate has a
 * closed form. */
static void anchor_compile(compiler *c, size_t sp, uint32_t x, uint32_t y)
{
    uint32_t na = c->na, all = 1, ne = c->anc_n[sp];
    uint16_t *cand = c->anc_e + sp * c->acap;
    uint8_t kinds[ANC_CAP], rank[ANC_CAP];
    uint32_t args[ANC_CAP];
    for (uint32_t q = 0; q < ne; q++) {
        uint32_t i = x * na + (cand[q] >> 8), j = y * na + (cand[q] & 0xFF), t = mdpm_tri_index(c->N, i, j);
        uint8_t cls = c->gamma == 0 ? (uint8_t)LP_ZERO : c->lpclass[t], k;
        uint64_t arg = t, nc = 0; /* < 2^32: anc_ok */
        if (cls == LP_CLOSED || cls == LP_CLOSED2)
            nc = c->cf_off[t + 1] - c->cf_off[t];
        switch (cls) {
        case LP_ZERO:
            k = AK_ZERO;
            break;
        case LP_POINTS:
            k = AK_POINT, arg = (uint64_t)c->dist[i].idx[0] * c->n + c->dist[j].idx[0];
            break;
        case LP_CLOSED2:
            k = AK_2X2, arg = c->cf_off[t];
            break;
        case LP_CLOSED:
            k = nc == 1 ? AK_C1 : nc == 2 ? AK_C2 : AK_CN;
            if (nc <= 2)
                arg = c->cf_off[t];
            break;
        default:
            k = AK_TP;
        }
        kinds[q] = k, args[q] = (uint32_t)arg;
        all &= k != AK_TP;
    }
    /* in order of kind (stably), the masks remapped: anchored_closed()
     * evaluates each kind in a loop of its own */
    uint16_t c0[ANC_CAP];
    memcpy(c0, cand, ne * sizeof *cand);
    uint32_t r = 0;
    for (unsigned k = 0; k <= AK_TP; k++)
        for (uint32_t q = 0; q < ne; q++)
            if (kinds[q] == k) {
                rank[q] = (uint8_t)r;
                cand[r] = c0[q];
                c->anc_k[sp * c->acap + r] = (uint8_t)k;
                c->anc_arg[sp * c->acap + r] = args[q];
                r++;
            }
    remap_lines(c->anc_l + sp * c->alines, c->anc_nl[sp], rank);
    c->anc_cf[sp] = (uint8_t)all;
    kind_starts(c, sp);
}


/* How far above a line's least upper bound u an entry can be and still be
 * its minimum while every delta moves by at most H (generous: rounding). */
static inline double line_lim(double u, double H)
{
    return u + 2 * H + 1e-12 * (1 + fabs(u) + 2 * H);
}

/* anchor_narrow()'s rule on lines (bit masks over positions whose deltas
 * lie in lo..hi) for slack H2: the kept lines into out, highest lower bound
 * first, their count returned; the union of their masks in *kept and the
 * largest line minimum of lo in *Bout. */
static uint32_t narrow_lines(const uint32_t *lines, uint32_t nl, const double *lo, const double *hi, double H2,
                             uint32_t *out, uint32_t *kept, double *Bout)
{
    double B = -INFINITY, umin[ANC_LINES], key[ANC_LINES], okey[ANC_LINES];
    uint32_t nl2 = 0;
    for (uint32_t l = 0; l < nl; l++) {
        double m = INFINITY, u = INFINITY;
        for (uint32_t mask = lines[l]; mask; mask &= mask - 1) {
            m = dmin(m, lo[low_bit(mask)]);
            u = dmin(u, hi[low_bit(mask)]);
        }
        key[l] = m;
        umin[l] = u;
        B = dmax(B, m);
    }
    *kept = 0;
    for (uint32_t l = 0; l < nl; l++) {
        double lim = line_lim(umin[l], H2);
        if (lim <= B)
            continue;
        uint32_t mask = 0;
        for (uint32_t old = lines[l]; old; old &= old - 1) {
            unsigned q = low_bit(old);
            if (lo[q] < lim)
                mask |= UINT32_C(1) << q;
        }
        *kept |= mask;
        insert_line(out, okey, &nl2, mask, key[l]);
    }
    *Bout = B;
    return nl2;
}

/*
 * Narrow the anchor of state pair sp from its own candidates, evaluated now
 * (lo/hi per candidate), to slack H2 <= H - moved (H: its slack, moved: how
 * far the deltas have moved since it was taken).  This is anchor_try()'s
 * rule applied to the candidates alone, and it is enough: an entry left out
 * of the anchor had lo >= u_L + 2H then, so now it is above u_L + 2H -
 * 2 moved >= u_L + 2 H2 for the line's present least upper bound u_L; a
 * line left out had u_L + 2H <= B then, so now u_L + 2 H2 <= B.  The
 * anchor's candidates shrink as d converges without evaluating the pair in
 * full again (on the clusters, from about 11 candidates per pair to 4).
 */
static void anchor_narrow(compiler *c, size_t sp, const double *lo, const double *hi, double H2)
{
    uint32_t ne = c->anc_n[sp], nl = c->anc_nl[sp], ne2 = 0, all = 1;
    uint16_t *cand = c->anc_e + sp * c->acap;
    uint32_t *lines = c->anc_l + sp * c->alines;
    uint32_t *arg = c->anc_arg + sp * c->acap;
    uint8_t *kind = c->anc_k + sp * c->acap, pos[ANC_CAP];
    uint32_t out[ANC_LINES], kept;
    double B;
    /* the kept lines (masks over the old positions) and candidates */
    uint32_t nl2 = narrow_lines(lines, nl, lo, hi, H2, out, &kept, &B);
    /* candidates keep their order (anchor_compile() sorted them by kind), so
     * they compact in place */
    memset(pos, 0xFF, sizeof pos);
    for (uint32_t q = 0; q < ne; q++)
        if (kept >> q & 1) {
            pos[q] = (uint8_t)ne2;
            cand[ne2] = cand[q], arg[ne2] = arg[q], kind[ne2] = kind[q];
            all &= kind[q] != AK_TP;
            ne2++;
        }
    remap_lines(out, nl2, pos);
    memcpy(lines, out, nl2 * sizeof *lines);
    c->anc_n[sp] = (uint8_t)ne2;
    c->anc_nl[sp] = (uint8_t)nl2;
    c->anc_cum[sp] = c->cum[c->iter - 1];
    c->anc_h[sp] = H2;
    c->anc_cf[sp] = (uint8_t)all;
    kind_starts(c, sp);
}

/* max over the lines (bit masks over the candidates) of their minimum. */
static inline double lines_max_min(const uint32_t *lines, uint32_t nl, const double *lo)
{
    double best = -INFINITY;
    for (uint32_t l = 0; l < nl; l++) {
        double m = INFINITY;
        for (uint32_t mask = lines[l]; mask; mask &= mask - 1)
            m = dmin(m, lo[low_bit(mask)]);
        best = dmax(best, m);
    }
    return best;
}

/* What the anchored evaluation reads, loaded once per row. */
typedef struct akern {
    const double *d, *cw;
    const uint32_t *ci, *lines;
    const uint32_t *arg;
    const uint8_t *ks;
    double g;
    uint32_t acap, alines;
} akern;

/* The anchored evaluation of state pair sp when every candidate has a
 * closed form, without rewards (c_r = 0; else anchored_general()): the
 * max-min directly, each kind of candidate in a loop of its own (the
 * arithmetic of closed_value(), to the bit).  lo gets the candidates'
 * deltas.  (Cutting a line short once it cannot raise the maximum evaluated
 * 13 of 15.5 candidates on the clusters and cost more than it saved: its
 * lines are short.) */
static inline double anchored_closed(const compiler *c, const akern *K, size_t sp, uint32_t nl, double base,
                                     double *lo)
{
    const uint8_t *ks = K->ks + sp * 8;
    const uint32_t *arg = K->arg + sp * K->acap;
    const uint32_t *lines = K->lines + sp * K->alines, *ci = K->ci;
    const double *d = K->d, *cw = K->cw, g = K->g;
    uint32_t q = 0; /* kind k's candidates are [ks[k], ks[k + 1]) */
    for (; q < ks[AK_ZERO + 1]; q++)
        lo[q] = base + g * 0.0;
    for (; q < ks[AK_POINT + 1]; q++)
        lo[q] = base + g * d[arg[q]];
    for (; q < ks[AK_C1 + 1]; q++) {
        uint32_t o = arg[q];
        lo[q] = base + g * (cw[o] * d[ci[o]]);
    }
    for (; q < ks[AK_C2 + 1]; q++) {
        uint32_t o = arg[q];
        lo[q] = base + g * (cw[o] * d[ci[o]] + cw[o + 1] * d[ci[o + 1]]);
    }
    for (; q < ks[AK_2X2 + 1]; q++)
        lo[q] = base + g * closed2(ci + arg[q], cw + arg[q], d);
    for (; q < ks[AK_CN + 1]; q++)
        lo[q] = base + g * closed_value(c, (size_t)arg[q], 0, 0, d);
    return lines_max_min(lines, nl, lo);
}

/* The anchored evaluation of state pair sp with transport LPs among the
 * candidates: intervals, and the lines' minima solved lazily. */
static int anchored_general(compiler *c, worker *w, uint32_t x, uint32_t y, size_t sp, double base,
                            double *lo, double *hi, double *out)
{
    uint32_t na = c->na, ne = c->anc_n[sp], nl = c->anc_nl[sp];
    const uint16_t *cand = c->anc_e + sp * c->acap;
    const uint32_t *lines = c->anc_l + sp * c->alines;
    uint8_t ex[ANC_CAP];
    double best = -INFINITY;
    for (uint32_t q = 0; q < ne; q++)
        if (entry_bounds(c, w, x, y, cand[q] >> 8, cand[q] & 0xFF, base, &lo[q], &hi[q], &ex[q]))
            return w->rc;
    uint32_t code[ANC_CAP], ix[ANC_CAP];
    for (uint32_t q = 0; q < ne; q++)
        code[q] = (cand[q] >> 8) * na + (cand[q] & 0xFF);
    for (uint32_t l = 0; l < nl; l++) {
        uint32_t k = 0;
        for (uint32_t mask = lines[l]; mask; mask &= mask - 1)
            ix[k++] = low_bit(mask);
        if (line_max_min(c, w, x, y, ix, k, code, lo, hi, ex, &best))
            return w->rc;
    }
    uint32_t nsolved = 0;
    for (uint32_t q = 0; q < ne; q++)
        nsolved += ex[q];
    w->bounded += na * na - nsolved;
    *out = best;
    return MDPM_OK;
}

/* Candidates of state pair sp for slack H from a full evaluation's lo/hi
 * (mx rows of my entries, entry e is code[e] = a*na + b) and its lines'
 * least lo and hi; 0 if they do not fit. */
static int anchor_try(compiler *c, worker *w, size_t sp, uint32_t mx, uint32_t my, const uint32_t *code,
                      const double *lo, const double *lmin, const double *umin, double B, double H)
{
    uint32_t na = c->na, ne = 0, nl = 0;
    uint8_t *pos = w->mark; /* position in cand[] per entry, 0xFF = none */
    memset(pos, 0xFF, (size_t)mx * my);
    uint16_t *cand = c->anc_e + sp * c->acap;
    uint32_t *lines = c->anc_l + sp * c->alines;
    double key[ANC_LINES];
    for (int dir = 0; dir < 2; dir++)
        for (uint32_t l = 0, nlines = dir ? my : mx; l < nlines; l++) {
            double u = umin[dir * mx + l];
            double lim = line_lim(u, H);
            if (lim <= B)
                continue; /* cannot be the maximum */
            if (nl == c->alines)
                return 0;
            uint32_t mask = 0;
            for (uint32_t t = 0, len = dir ? mx : my; t < len; t++) {
                uint32_t e = dir ? t * my + l : l * my + t;
                if (!(lo[e] < lim))
                    continue;
                if (pos[e] == 0xFF) {
                    if (ne == c->acap)
                        return 0;
                    pos[e] = (uint8_t)ne;
                    cand[ne++] = (uint16_t)((code[e] / na) << 8 | (code[e] % na));
                }
                mask |= UINT32_C(1) << pos[e];
            }
            insert_line(lines, key, &nl, mask, lmin[dir * mx + l]);
        }
    c->anc_n[sp] = (uint8_t)ne;
    c->anc_nl[sp] = (uint8_t)nl;
    c->anc_cum[sp] = c->cum[c->iter - 1];
    c->anc_h[sp] = H;
    return 1;
}

/* anchor()'s tries, from the line minima of lo and of hi and their largest
 * B: the iteration's slack or, when the candidates do not fit, a quarter
 * of it, and so on; 1 if anchored. */
static int anchor_lines(compiler *c, worker *w, size_t sp, uint32_t mx, uint32_t my, const uint32_t *code,
                        const double *lo, const double *lmin, const double *umin, double B)
{
    double H = c->anc_slack;
    for (int tries = 0; tries < 4; tries++, H /= 4)
        if (anchor_try(c, w, sp, mx, my, code, lo, lmin, umin, B, H)) {
            c->anc_cf[sp] = ANC_RAW; /* compiled when first used */
            return 1;
        }
    c->anc_n[sp] = ANC_NONE;
    return 0;
}

/* Anchor state pair sp (triangle index) from a full evaluation's
 * lo/hi (as for anchor_try()): anchor_lines(). */
static void anchor(compiler *c, worker *w, size_t sp, uint32_t mx, uint32_t my,
                   const uint32_t *code, const double *lo, const double *hi)
{
    double B = -INFINITY, lmin[2 * 64], umin[2 * 64];
    w->stale++; /* not in the program store */
    for (int dir = 0; dir < 2; dir++)
        for (uint32_t l = 0, nlines = dir ? my : mx; l < nlines; l++) {
            double m = INFINITY, u = INFINITY;
            for (uint32_t t = 0, len = dir ? mx : my; t < len; t++) {
                uint32_t e = dir ? t * my + l : l * my + t;
                m = dmin(m, lo[e]);
                u = dmin(u, hi[e]);
            }
            lmin[dir * mx + l] = m;
            umin[dir * mx + l] = u;
            B = dmax(B, m);
        }
    anchor_lines(c, w, sp, mx, my, code, lo, lmin, umin, B);
}

/* Every delta of state pair (x, y) over the distinct actions ax, ay when
 * all of them are closed forms and there are no rewards, as entry_bounds()
 * would compute them (to the bit), into lo (entry s*my + t, code[e] = a*na
 * + b); 0 as soon as one is a transport LP. */
static int full_closed(const compiler *c, uint32_t x, uint32_t y, uint32_t mx, uint32_t my, const uint32_t *ax,
                       const uint32_t *ay, double base, double *lo, uint32_t *code)
{
    uint32_t na = c->na, N = c->N;
    const double *d = c->d, g = c->gamma;
    for (uint32_t s = 0; s < mx; s++) {
        uint32_t i = x * na + ax[s];
        size_t row = (size_t)mdpm_tri_index(N, i, i + 1) - i - 1; /* LP (i, j) is row + j, j > i */
        for (uint32_t t = 0; t < my; t++) {
            uint32_t j = y * na + ay[t], e = s * my + t;
            size_t k = row + j;
            if (c->lpclass[k] == LP_TRANSPORT && g != 0)
                return 0;
            code[e] = ax[s] * na + ay[t];
            lo[e] = base + g * closed_value(c, k, i, j, d);
        }
    }
    return 1;
}

/* max over rows and columns of their minimum: the Hausdorff distance of a
 * state pair from all its deltas lo (mx rows of my). */
static inline double max_min(const double *lo, uint32_t mx, uint32_t my)
{
    double best = -INFINITY;
    for (uint32_t s = 0; s < mx; s++) {
        double m = INFINITY;
        for (uint32_t t = 0; t < my; t++)
            m = dmin(m, lo[s * my + t]);
        best = dmax(best, m);
    }
    for (uint32_t t = 0; t < my; t++) {
        double m = INFINITY;
        for (uint32_t s = 0; s < mx; s++)
            m = dmin(m, lo[s * my + t]);
        best = dmax(best, m);
    }
    return best;
}

/* How many of the entries of a state pair (exact deltas lo, mx rows of my)
 * an anchor taken now would keep: anchor_try()'s rule with this iteration's
 * slack, on every PROG_SAMPLE-th pair, into w->samp_c of w->samp_e. */
static void sample(const compiler *c, worker *w, size_t sp, const double *lo, uint32_t mx, uint32_t my)
{
    double H = c->anc_slack, lmin[2 * 64], B = -INFINITY;
    if (!(H > 0) || sp % PROG_SAMPLE != 0)
        return;
    for (uint32_t l = 0; l < mx + my; l++) {
        double m = INFINITY;
        for (uint32_t t = 0, len = l < mx ? my : mx; t < len; t++)
            m = dmin(m, lo[l < mx ? l * my + t : t * my + (l - mx)]);
        lmin[l] = m;
        B = dmax(B, m);
    }
    uint32_t kept = 0;
    for (uint32_t e = 0; e < mx * my; e++) {
        double u1 = lmin[e / my], u2 = lmin[mx + e % my];
        double lim1 = line_lim(u1, H), lim2 = line_lim(u2, H);
        kept += (lim1 > B && lo[e] < lim1) || (lim2 > B && lo[e] < lim2);
    }
    w->samp_c += kept;
    w->samp_e += mx * my;
}

/* The full evaluation of state pair (x, y), triangle index sp, anchored
 * afresh.  Only the distinct actions of x and y are looked at: the Hausdorff
 * distance of {x}xA and {y}xA does not see an action twice, and duplicates
 * (the same distribution and reward; e.g. "noop" and walking into a wall)
 * have the same deltas (closed forms bit for bit; transport LPs the same
 * optimum, up to rounding). */
static int full_hausdorff(compiler *c, worker *w, uint32_t x, uint32_t y, size_t sp, double *out)
{
    uint32_t na = c->na;
    const uint32_t *ax = c->ua + (size_t)x * na, *ay = c->ua + (size_t)y * na;
    uint32_t mx = c->nu[x], my = c->nu[y];
    double *lo = w->lo, *hi = w->hi, base = c->cg * c->d0[(size_t)x * c->n + y];
    uint32_t *code = w->code;
    double best = -INFINITY;
    if (c->cr == 0 && full_closed(c, x, y, mx, my, ax, ay, base, lo, code)) {
        /* every entry a closed form: the max-min directly */
        best = max_min(lo, mx, my);
        w->skipped += mx * my;
        w->bounded += na * na - mx * my;
        *out = best;
        if (c->p_dense && c->p_dense[sp] && !c->anc_go) {
            sample(c, w, sp, lo, mx, my);
            return MDPM_OK; /* not anchored yet: prog_build() */
        }
        if (c->anc_n && c->anc_slack > 0)
            anchor(c, w, sp, mx, my, code, lo, lo);
        return MDPM_OK;
    }
    for (uint32_t s = 0; s < mx; s++)
        for (uint32_t t = 0; t < my; t++) {
            uint32_t e = s * my + t;
            code[e] = ax[s] * na + ay[t];
            if (entry_bounds(c, w, x, y, ax[s], ay[t], base, &lo[e], &hi[e], &w->exact[e]))
                return w->rc;
        }
    /* lines: rows (dir 0: entries (s, t) for t) then columns (dir 1) */
    for (int dir = 0; dir < 2; dir++)
        for (uint32_t l = 0, nlines = dir ? my : mx; l < nlines; l++) {
            uint32_t len = dir ? mx : my;
            for (uint32_t t = 0; t < len; t++)
                w->line[t] = dir ? t * my + l : l * my + t;
            if (line_max_min(c, w, x, y, w->line, len, code, lo, hi, w->exact, &best))
                return w->rc;
        }
    uint32_t nsolved = 0;
    for (uint32_t e = 0; e < mx * my; e++)
        nsolved += w->exact[e];
    w->bounded += na * na - nsolved;
    *out = best;
    if (c->anc_n && c->anc_slack > 0)
        anchor(c, w, sp, mx, my, code, lo, hi);
    return MDPM_OK;
}

/* One iteration's row x of state pairs (x, y > x), bounded: from the
 * pair's anchor while it holds, else in full (and anchored afresh). */
static int bounded_row(compiler *c, worker *w, uint32_t x)
{
    uint32_t n = c->n, na = c->na;
    if (x + 1 >= n)
        return MDPM_OK;
    size_t sp = mdpm_tri_index(n, x, x + 1);
    const double *drow = c->d + (size_t)x * n, *d0row = c->d0 + (size_t)x * n;
    double *dnrow = c->dn + (size_t)x * n, lo[ANC_CAP], hi[ANC_CAP], change = w->change;
    double cumk = c->cum[c->iter - 1], g = c->gamma, slack = c->anc_slack, narrow_at = ANC_NARROW * slack;
    uint64_t anchored = 0, closed = 0, closed_terms = 0;
    akern K = {c->d, c->cf_w, c->cf_idx, c->anc_l, c->anc_arg, c->anc_ks, g, c->acap, c->alines};
    const uint8_t *an = c->anc_n, *acf = c->anc_cf, *anl = c->anc_nl;
    const double *acum = c->anc_cum, *ah = c->anc_h, cg = c->cg;
    int plain = c->cr == 0; /* anchored_closed() applies */
    const uint32_t *done = c->p_skip ? c->p_done : NULL, it = c->iter;
    for (uint32_t y = x + 1; y < n; y++, sp++) {
        double h = 0;
        if (done && done[sp] == it)
            continue; /* evaluated by prog_pass() */
        unsigned ne = an ? an[sp] : ANC_NONE;
        if (ne != ANC_NONE) {
            double moved = g * (cumk - acum[sp]), H = ah[sp];
            moved += 1e-12 * (moved + 1) + 1e-15; /* rounding of the sums */
            if (moved <= H) {
                const double *hv = hi; /* upper bounds, for anchor_narrow() */
                unsigned cf = acf[sp];
                if (cf == ANC_RAW) {
                    anchor_compile(c, sp, x, y);
                    cf = acf[sp];
                }
                double base = cg * d0row[y];
                if (cf && plain) {
                    h = anchored_closed(c, &K, sp, anl[sp], base, lo);
                    hv = lo;
                    closed++;
                    closed_terms += ne;
                } else if (anchored_general(c, w, x, y, sp, base, lo, hi, &h)) {
                    return w->rc;
                }
                anchored++;
                /* the slack it was taken with is far more than is left to move */
                if (slack > 0 && narrow_at <= H) {
                    double H2 = dmin(slack, H - moved);
                    if (H2 > 0) {
                        anchor_narrow(c, sp, lo, hv, H2);
                        w->stale++;
                    }
                }
                goto store;
            }
        }
        if (full_hausdorff(c, w, x, y, sp, &h))
            return w->rc;
    store:
        dnrow[y] = h;
        change = dmax(change, fabs(h - drow[y]));
    }
    w->change = change;
    w->anchored += anchored;
    w->skipped += closed_terms;
    w->bounded += closed * na * na - closed_terms;
    return MDPM_OK;
}

/*
 * The program store.  A single-thread pass spends most of its time on the
 * bookkeeping around a few closed forms per pair: the kind of each
 * candidate, line masks of varying length, lookups through the LP index.
 * prog_build() writes every state pair whose deltas are all closed forms as
 * a record of uniform 2x2 programs (uniform()), grouped by shape (anchored:
 * candidates and lines; unanchored: rows and columns), so that prog_pass()
 * reads memory in order.  The pass that anchors the unanchored pairs writes
 * their anchored records over them (anchor_dense(); those stay in pair
 * order, which measured the same).  Anchored records narrow themselves
 * (prog_narrow()); a record goes stale when its anchor changes
 * (bounded_row() took the pair: its record had run out of slack), and the
 * store is rebuilt once an eighth of it is stale.
 * Only single-thread passes use it; results are the same either way, to
 * the bit, so the thread count still does not change them.
 */
#define PROG_KEYS 8192
/* Shape keys: anchored records 1 + (ne-1)*16 + (nl-1); unanchored ones
 * KEY_DENSE + (mx-1)*64 + (my-1). */
#define KEY_DENSE 1024u
typedef struct prec {
    uint32_t sp, at;    /* triangle index of the state pair (x, y); x*n + y */
    uint32_t size;      /* bytes, this header included */
    uint16_t ne;        /* programs: mx*my entries, or those of the nl runs */
    uint8_t nl, mx, my; /* anchored: nl runs, mx = 0; else mx rows of my */
    double base;        /* cg * d0(x, y) */
    double cum, h;      /* anchored: as anc_cum and anc_h (prog_narrow()) */
    double lim;         /* anchored: it holds while cum[iter-1] <= lim (stamp()) */
} prec;
/* One program: closed2()'s cost indices and weights. */
typedef struct prog {
    uint32_t ix[4];
    double w[5];
} prog;
/* A program of an anchored record: its lines are runs of these, one after
 * the other, and x marks where each ends (+inf at a run's last program,
 * else -inf), so that the max of mins is one loop with no branch
 * (run_max_min()); 64 bytes.  A candidate on two lines is in both runs. */
typedef struct rprog {
    prog p;
    double x;
} rprog;
/* Unanchored records are followed by their mx*my programs, row by row;
 * anchored ones by their runs, in line order. */

/* Stamp anchored record r as taken at cumulative change cum with slack H:
 * lim is a cumulative change up to which bounded_row()'s test holds,
 * gamma (cum[k-1] - cum) plus its rounding allowance <= H.  That test is
 * nondecreasing in cum[k-1] (every operation in it is), so checking it at
 * lim checks it below; lim errs low, which only hands a pair to
 * bounded_row() a little early. */
static void stamp(prec *r, double cum, double H, double g)
{
    double x = cum + (H - 1e-15 - 1e-12) / (g * (1 + 2e-12)) * (1 - 1e-12);
    r->cum = cum, r->h = H, r->lim = -INFINITY;
    for (int i = 0; i < 4 && x >= cum; i++, x = cum + (x - cum) * (1 - 1e-9)) {
        double moved = g * (x - cum);
        moved += 1e-12 * (moved + 1) + 1e-15; /* as bounded_row() */
        if (moved <= H) {
            r->lim = x;
            return;
        }
    }
}

static size_t prec_size(uint32_t ne, int anchored)
{
    return sizeof(prec) + (anchored ? sizeof(rprog) : sizeof(prog)) * (size_t)ne;
}

/* The programs of runs copied from these lines, one run per line. */
static uint32_t lines_bits(const uint32_t *lines, uint32_t nl)
{
    uint32_t ne = 0;
    for (uint32_t l = 0; l < nl; l++)
        ne += bit_count(lines[l]);
    return ne;
}

/* Mark the ends of the runs of programs p, copied one after the other from
 * these lines (one run per line, as long as the line has bits; nl > 0). */
static void mark_runs(rprog *p, const uint32_t *lines, uint32_t nl)
{
    for (uint32_t l = 0; l < nl; l++)
        for (uint32_t k = bit_count(lines[l]); k; k--, p++)
            p->x = k == 1 ? INFINITY : -INFINITY;
}

/* LP t (pairs i < j) as a 2x2 form for closed2(), which then computes what
 * closed_value() does, to the bit: the unused weights are zero and add
 * exact zeros (LP_POINTS: 1 * c12; LP_CLOSED, one or two terms: w c12 + w'
 * c21; LP_ZERO: 0). */
static inline void uniform(const compiler *c, size_t t, uint32_t i, uint32_t j, uint32_t *ix, double *w)
{
    uint32_t a = 0, b = 0;
    if (c->lpclass[t] == LP_CLOSED2) {
        memcpy(ix, c->cf_idx + c->cf_off[t], 4 * sizeof *ix);
        memcpy(w, c->cf_w + c->cf_off[t], 5 * sizeof *w);
        return;
    }
    memset(w, 0, 5 * sizeof *w);
    switch (c->lpclass[t]) {
    case LP_POINTS:
        a = b = c->dist[i].idx[0] * c->n + c->dist[j].idx[0];
        w[2] = 1;
        break;
    case LP_CLOSED: {
        const uint32_t *ci = c->cf_idx + c->cf_off[t];
        const double *cw = c->cf_w + c->cf_off[t];
        a = b = ci[0];
        w[2] = cw[0];
        if (c->cf_off[t + 1] - c->cf_off[t] == 2)
            b = ci[1], w[3] = cw[1];
        break;
    }
    default: /* LP_ZERO */
        break;
    }
    ix[0] = a, ix[1] = a, ix[2] = b, ix[3] = a;
}

/* The shape key of state pair sp in the store (0: not in it). */
static unsigned prog_key(compiler *c, size_t sp, uint32_t x, uint32_t y, int dense)
{
    if (c->anc_n[sp] == ANC_NONE)
        return dense && c->p_dense[sp] ? KEY_DENSE + (c->nu[x] - 1) * 64 + (c->nu[y] - 1) : 0;
    /* a p_dense pair's candidates are closed forms of at most 2 terms: its
     * anchor need not be compiled for the store */
    if (!c->p_dense[sp]) {
        if (c->anc_cf[sp] == ANC_RAW)
            anchor_compile(c, sp, x, y);
        const uint8_t *ks = c->anc_ks + sp * 8;
        if (c->anc_cf[sp] != 1 || ks[AK_CN] != ks[AK_TP])
            return 0; /* a transport LP, or a closed form of more terms */
    }
    uint32_t ne = lines_bits(c->anc_l + sp * c->alines, c->anc_nl[sp]);
    if (ne > ANC_CAP)
        return 0; /* runs too long for prog_narrow() */
    return 1 + (ne - 1) * 16u + (c->anc_nl[sp] - 1);
}

static size_t key_size(unsigned key)
{
    if (key >= KEY_DENSE)
        return prec_size(((key - KEY_DENSE) / 64 + 1) * ((key - KEY_DENSE) % 64 + 1), 0);
    return prec_size((key - 1) / 16 + 1, 1);
}

static void prec_write(const compiler *c, size_t sp, uint32_t x, uint32_t y, unsigned key, uint8_t *at)
{
    uint32_t n = c->n, na = c->na, N = c->N;
    prec *r = (prec *)at;
    r->sp = (uint32_t)sp;
    r->at = x * n + y;
    r->size = (uint32_t)key_size(key);
    r->base = c->cg * c->d0[(size_t)x * n + y];
    if (key >= KEY_DENSE) {
        uint32_t mx = c->nu[x], my = c->nu[y];
        const uint32_t *ax = c->ua + (size_t)x * na, *ay = c->ua + (size_t)y * na;
        r->ne = (uint16_t)(mx * my), r->nl = 0, r->mx = (uint8_t)mx, r->my = (uint8_t)my;
        prog *pg = (prog *)(r + 1);
        for (uint32_t s = 0; s < mx; s++)
            for (uint32_t t = 0; t < my; t++, pg++) {
                uint32_t i = x * na + ax[s], j = y * na + ay[t];
                uniform(c, mdpm_tri_index(N, i, j), i, j, pg->ix, pg->w);
            }
        return;
    }
    uint32_t nl = c->anc_nl[sp], ne = 0;
    const uint16_t *cand = c->anc_e + sp * c->acap;
    const uint32_t *al = c->anc_l + sp * c->alines;
    rprog *p = (rprog *)(r + 1);
    r->nl = (uint8_t)nl, r->mx = r->my = 0;
    stamp(r, c->anc_cum[sp], c->anc_h[sp], c->gamma);
    for (uint32_t l = 0; l < nl; l++)
        for (uint32_t mask = al[l]; mask; mask &= mask - 1, ne++) {
            uint32_t q = low_bit(mask), i = x * na + (cand[q] >> 8), j = y * na + (cand[q] & 0xFF);
            uniform(c, mdpm_tri_index(N, i, j), i, j, p[ne].p.ix, p[ne].p.w);
        }
    r->ne = (uint16_t)ne;
    mark_runs(p, al, nl);
}

/* Rebuild the store from the present anchors (and, until anchors go on,
 * the unanchored pairs in full, when they fit p_limit).  Without the memory
 * the store stays empty: slower, not wrong. */
static void prog_build(compiler *c)
{
    uint32_t n = c->n, *cnt = c->p_count;
    size_t sp, dense_bytes = 0, sparse_bytes = 0;
    memset(cnt, 0, PROG_KEYS * sizeof *cnt);
    c->p_built = 1;
    c->p_stale = 0;
    c->p_len = 0;
    c->p_sparse = 0;
    sp = 0;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++, sp++) {
            unsigned k = prog_key(c, sp, x, y, !c->anc_go);
            if (k)
                cnt[k]++, *(k >= KEY_DENSE ? &dense_bytes : &sparse_bytes) += key_size(k);
        }
    c->p_dense_in = dense_bytes > 0 && dense_bytes + sparse_bytes <= c->p_limit;
    size_t need = sparse_bytes + (c->p_dense_in ? dense_bytes : 0);
    if (need == 0 || need > UINT32_MAX)
        return;
    if (need > c->p_cap) {
        mdpm__free(c->ctx, c->p_buf, c->p_cap);
        c->p_cap = 0;
        c->p_buf = mdpm__alloc(c->ctx, need + need / 4);
        if (!c->p_buf)
            return;
        c->p_cap = need + need / 4;
    }
    /* counts become each shape's offset */
    uint32_t at = 0;
    for (unsigned k = 1; k < PROG_KEYS; k++) {
        uint32_t m = k >= KEY_DENSE && !c->p_dense_in ? 0 : cnt[k];
        cnt[k] = at;
        if (m)
            at += m * (uint32_t)key_size(k);
    }
    sp = 0;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++, sp++) {
            unsigned k = prog_key(c, sp, x, y, c->p_dense_in);
            if (!k)
                continue;
            prec_write(c, sp, x, y, k, c->p_buf + cnt[k]);
            cnt[k] += (uint32_t)key_size(k);
            c->p_sparse += k < KEY_DENSE;
        }
    c->p_len = need;
}

/* An unanchored record's max-min: the arithmetic of full_hausdorff(), to
 * the bit.  The max-min is taken over the Kantorovich terms K and mapped to
 * base + gamma K once: x -> fl(base + fl(g x)) is nondecreasing (g > 0), so
 * it commutes with min and max exactly. */
static inline double prog_eval(const prec *r, const double *d, double g)
{
    const prog *pg = (const prog *)(r + 1);
    uint32_t mx = r->mx, my = r->my;
    double best = -INFINITY, col[64];
    /* max_min() as the entries come: rows and columns at once */
    for (uint32_t t = 0; t < my; t++)
        col[t] = INFINITY;
    for (uint32_t s = 0; s < mx; s++) {
        double m = INFINITY;
        for (uint32_t t = 0; t < my; t++, pg++) {
            double v = closed2_raw(pg->ix, pg->w, d); /* clamped below */
            m = dmin(m, v);
            col[t] = dmin(col[t], v);
        }
        best = dmax(best, m);
    }
    for (uint32_t t = 0; t < my; t++)
        best = dmax(best, col[t]);
    return r->base + g * dmax(0.0, best);
}

/* prog_eval() with its terms K in lo and their line minima in lk (rows,
 * then columns), for sample() and anchor_dense(). */
static double prog_eval_lines(const prec *r, const double *d, double g, double *lo, double *lk)
{
    const prog *pg = (const prog *)(r + 1);
    uint32_t mx = r->mx, my = r->my;
    double best = -INFINITY, *col = lk + mx;
    for (uint32_t t = 0; t < my; t++)
        col[t] = INFINITY;
    for (uint32_t s = 0; s < mx; s++) {
        double m = INFINITY;
        for (uint32_t t = 0; t < my; t++, pg++) {
            double v = closed2(pg->ix, pg->w, d);
            *lo++ = v;
            m = dmin(m, v);
            col[t] = dmin(col[t], v);
        }
        lk[s] = m;
        best = dmax(best, m);
    }
    for (uint32_t t = 0; t < my; t++)
        best = dmax(best, col[t]);
    return r->base + g * best; /* clamped terms: as prog_eval() */
}

/* The max over an anchored record's runs of their minima of K, as
 * anchored_closed() takes it over lines (same values, so the same bits: min
 * and max are exact; the clamp of closed2() once, at the end).  At a run's
 * end (x = +inf) best sees its minimum, min(m, x) = m, and m starts afresh,
 * max(m, x) = +inf; elsewhere (x = -inf) best sees -inf and m carries on
 * (values are finite). */
static inline double run_max_min(const rprog *p, uint32_t ne, const double *d)
{
    double m = INFINITY, best = -INFINITY;
    for (; ne; ne--, p++) {
        m = dmin(m, closed2_raw(p->p.ix, p->p.w, d));
        best = dmax(best, dmin(m, p->x));
        m = dmax(m, p->x);
    }
    return dmax(0.0, best);
}

/* run_max_min(), and the least and greatest K of the record in lo and hi. */
static inline double run_span(const rprog *p, uint32_t ne, const double *d, double *lo, double *hi)
{
    double m = INFINITY, best = -INFINITY, a = INFINITY, b = -INFINITY;
    for (; ne; ne--, p++) {
        double v = closed2_raw(p->p.ix, p->p.w, d);
        a = dmin(a, v);
        b = dmax(b, v);
        m = dmin(m, v);
        best = dmax(best, dmin(m, p->x));
        m = dmax(m, p->x);
    }
    *lo = dmax(0.0, a), *hi = dmax(0.0, b);
    return dmax(0.0, best);
}

/* Anchor unanchored record r's pair from its deltas w->lo (lk: the line
 * minima of its terms K) as full_hausdorff() would (anchor(), to the bit),
 * and write its anchored record at dst when it fits in room bytes (dst may
 * be r itself: r is read first).  Returns the bytes written; 0 leaves the
 * pair to bounded_row() and the next prog_build(). */
static size_t anchor_dense(compiler *c, worker *w, const prec *r, const double *lk, uint8_t *dst, size_t room)
{
    uint32_t na = c->na, n = c->n, x = r->at / n, y = r->at % n, mx = r->mx, my = r->my, sp = r->sp;
    uint32_t at = r->at, E = mx * my;
    const uint32_t *ax = c->ua + (size_t)x * na, *ay = c->ua + (size_t)y * na;
    double lmin[2 * 64], B = -INFINITY, base = r->base, g = c->gamma;
    /* a line's least delta is its least K mapped (monotone: the same bits) */
    for (uint32_t l = 0; l < mx + my; l++) {
        lmin[l] = base + g * lk[l];
        B = dmax(B, lmin[l]);
    }
    for (uint32_t s = 0; s < mx; s++)
        for (uint32_t t = 0; t < my; t++)
            w->code[s * my + t] = ax[s] * na + ay[t];
    if (!anchor_lines(c, w, sp, mx, my, w->code, w->lo, lmin, lmin, B))
        return 0;
    /* the record: prec_write()'s, its programs taken from r's */
    uint32_t nl = c->anc_nl[sp], ent[ANC_CAP];
    const uint32_t *al = c->anc_l + sp * c->alines;
    uint32_t ne = lines_bits(al, nl);
    size_t size = prec_size(ne, 1);
    if (ne > ANC_CAP || size > room) {
        w->stale++; /* anchored, not in the store */
        return 0;
    }
    for (uint32_t e = 0; e < E; e++)
        if (w->mark[e] != 0xFF) /* anchor_try(): position per entry */
            ent[w->mark[e]] = e;
    rprog tmp[ANC_CAP];
    const prog *pg = (const prog *)(r + 1);
    double cum = c->anc_cum[sp], h = c->anc_h[sp];
    for (uint32_t l = 0, k = 0; l < nl; l++)
        for (uint32_t mask = al[l]; mask; mask &= mask - 1)
            tmp[k++].p = pg[ent[low_bit(mask)]];
    prec *a = (prec *)dst;
    a->sp = sp, a->at = at;
    a->size = (uint32_t)size;
    a->ne = (uint16_t)ne, a->nl = (uint8_t)nl, a->mx = a->my = 0;
    a->base = base;
    stamp(a, cum, h, g);
    memcpy(a + 1, tmp, ne * sizeof *tmp);
    mark_runs((rprog *)(a + 1), al, nl);
    return size;
}

/* Narrow anchored record r in place to slack H2, from cost d (cum: the
 * cumulative change it is taken at), by anchor_narrow()'s rule (the
 * argument is there).  Only the record narrows: its anchor keeps the wider
 * candidates, still valid, for bounded_row(), checkpoints and the next
 * prog_build(). */
static void prog_narrow(prec *r, const double *d, double g, double H2, double cum)
{
    uint32_t ne = r->ne, nl = 0, ne2 = 0, lines[ANC_LINES] = {0}, keep[ANC_LINES], kept;
    rprog *p = (rprog *)(r + 1), tmp[ANC_CAP];
    double v[ANC_CAP], B;
    for (uint32_t q = 0; q < ne; q++) {
        lines[nl] |= UINT32_C(1) << q;
        nl += p[q].x > 0; /* a run's end */
        v[q] = r->base + g * closed2(p[q].p.ix, p[q].p.w, d); /* as full_closed() */
    }
    memcpy(tmp, p, ne * sizeof *p);
    uint32_t nl2 = narrow_lines(lines, nl, v, v, H2, keep, &kept, &B);
    /* still runs, but in narrow_lines()' order */
    for (uint32_t l = 0; l < nl2; l++)
        for (uint32_t m = keep[l]; m; m &= m - 1)
            p[ne2++] = tmp[low_bit(m)];
    mark_runs(p, keep, nl2);
    r->ne = (uint16_t)ne2, r->nl = (uint8_t)nl2;
    stamp(r, cum, H2, g);
}

/* prog_pass() on unanchored record r, which ends at off, when it is
 * sampled or anchored (anc_slack > 0): its max-min, sampled for PROG_GO or,
 * in the pass that anchors them, anchored and
 * written at *wp (anchored in place: the records shrink, so what is written
 * stays behind what is still to be read).  Out of line: prog_pass()'s loop
 * over anchored records keeps its registers. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static double prog_dense(compiler *c, worker *w, prec *r, size_t off, size_t *wp)
{
    const double g = c->gamma;
    double lk[2 * 64]; /* line minima of K */
    double h = prog_eval_lines(r, c->d, g, w->lo, lk);
    for (uint32_t e = 0; e < r->ne; e++)
        w->lo[e] = r->base + g * w->lo[e]; /* as full_closed() */
    if (c->p_go != 1) {
        sample(c, w, r->sp, w->lo, r->mx, r->my);
        return h;
    }
    if (*wp == SIZE_MAX)
        *wp = off - r->size;
    *wp += anchor_dense(c, w, r, lk, c->p_buf + *wp, off - *wp);
    return h;
}

/* A single-thread pass over the store: every unanchored record, and every
 * anchored one whose anchor holds (the others are left to bounded_row()),
 * narrowed when it is due. */
static void prog_pass(compiler *c, worker *w)
{
    const double *d = c->d, g = c->gamma;
    double *dn = c->dn, change = w->change;
    double cumk = c->cum[c->iter - 1], slack = c->anc_slack, narrow_at = ANC_NARROW * slack;
    uint32_t it = c->iter, na2 = c->na * c->na;
    uint64_t anchored = 0, terms = 0, pairs = 0;
    int go = c->p_go == 1;
    size_t wp = SIZE_MAX; /* go: where the next anchored record goes */
    for (size_t off = 0; off < c->p_len;) {
        prec *r = (prec *)(c->p_buf + off);
        uint32_t sp = r->sp, at = r->at; /* (r may be overwritten: prog_dense()) */
        double h;
        off += r->size;
        if (!r->mx) {
            if (!(cumk <= r->lim))
                continue; /* bounded_row(): from the anchor, or anchored afresh */
            anchored++;
            terms += r->ne;
            const rprog *p = (const rprog *)(r + 1);
            double H = r->h;
            /* the slack it was taken with is far more than is left to move */
            if (narrow_at <= H && slack > 0) {
                double moved = g * (cumk - r->cum);
                moved += 1e-12 * (moved + 1) + 1e-15; /* as bounded_row() */
                double H2 = dmin(slack, H - moved), lo, hi;
                h = r->base + g * run_span(p, r->ne, d, &lo, &hi);
                /* Nothing to drop when every candidate lies below the
                 * lowest line's limit (line_lim() grows with the line
                 * minimum, so every line and candidate passes
                 * narrow_lines()' tests): a new stamp is all.  Three
                 * narrowings in four on the clusters. */
                if (!(H2 > 0))
                    ;
                else if (r->base + g * hi < line_lim(r->base + g * lo, H2))
                    stamp(r, cumk, H2, g);
                else
                    prog_narrow(r, d, g, H2, cumk);
            } else {
                h = r->base + g * run_max_min(p, r->ne, d);
            }
        } else {
            terms += r->ne;
            if (go || (slack > 0 && sp % PROG_SAMPLE == 0))
                h = prog_dense(c, w, r, off, &wp);
            else
                h = prog_eval(r, d, g);
        }
        pairs++;
        c->p_done[sp] = it;
        dn[at] = h;
        change = dmax(change, fabs(h - d[at]));
    }
    if (go && wp != SIZE_MAX) { /* the unanchored records are gone */
        c->p_len = wp;
        c->p_dense_in = 0;
        c->p_sparse = 0;
        for (size_t off = 0; off < c->p_len; off += ((const prec *)(c->p_buf + off))->size)
            c->p_sparse++;
    }
    w->change = change;
    w->anchored += anchored;
    w->skipped += terms;
    w->bounded += pairs * na2 - terms;
    c->p_all = pairs == (uint64_t)c->n * (c->n - 1) / 2;
}

/* The store's arrays, for models with closed-form state pairs and no
 * rewards in delta (else nothing: the store is not used). */
static int prog_plan(compiler *c, mdpm_arena *arena)
{
    size_t ns = anc_pairs(c), sp = 0, ndense = 0;
    uint32_t n = c->n, na = c->na, N = c->N;
    if (ns == 0 || c->cr != 0 || c->gamma == 0)
        return MDPM_OK;
    c->p_dense = mdpm_arena_array(arena, ns, 1);
    c->p_done = mdpm_arena_array(arena, ns, sizeof(uint32_t));
    c->p_count = mdpm_arena_array(arena, PROG_KEYS, sizeof(uint32_t));
    if (!c->p_dense || !c->p_done || !c->p_count)
        return MDPM_ERR_NOMEM;
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++, sp++) {
            int ok = 1;
            for (uint32_t s = 0; ok && s < c->nu[x]; s++)
                for (uint32_t t = 0; ok && t < c->nu[y]; t++) {
                    uint32_t i = x * na + c->ua[(size_t)x * na + s], j = y * na + c->ua[(size_t)y * na + t];
                    size_t k = mdpm_tri_index(N, i, j);
                    uint8_t cls = c->lpclass[k];
                    ok = cls != LP_TRANSPORT && !(cls == LP_CLOSED && c->cf_off[k + 1] - c->cf_off[k] > 2);
                }
            c->p_dense[sp] = (uint8_t)ok;
            ndense += ok;
        }
    if (ndense == 0)
        c->anc_go = 1;
    /* the unanchored records take 56 bytes per delta: allowed up to four
     * times the output (the grid's would be seven times) */
    c->p_limit = 4 * ((size_t)N * (N - 1) / 2 * sizeof(double)) + ((size_t)4 << 20);
    return MDPM_OK;
}

/* Iteration unit u: state x's row (all y > x), written to the upper
 * triangle of dn only (the caller mirrors it: two threads on neighbouring
 * rows would share the cache lines of the lower one).  Final-pass unit: pair
 * i's row (all j > i).  Rows keep each chunk's memory writes together. */
static void run_unit(compiler *c, worker *w, uint64_t u)
{
    uint32_t n = c->n, na = c->na;
    if (!c->final_pass && c->klast && c->iter <= c->cum_cap) {
        bounded_row(c, w, (uint32_t)u);
    } else if (!c->final_pass) {
        uint32_t x = (uint32_t)u;
        for (uint32_t y = x + 1; y < n; y++) {
            for (uint32_t a = 0; a < na; a++)
                for (uint32_t b = 0; b < na; b++)
                    if (delta(c, w, x * na + a, y * na + b, SIZE_MAX, c->d, &w->dbuf[a * na + b]))
                        return;
            /* Hausdorff distance between {x}xA and {y}xA under delta. */
            double h = 0.0;
            for (uint32_t a = 0; a < na; a++) {
                double mn = INFINITY;
                for (uint32_t b = 0; b < na; b++)
                    mn = dmin(mn, w->dbuf[a * na + b]);
                h = dmax(h, mn);
            }
            for (uint32_t b = 0; b < na; b++) {
                double mn = INFINITY;
                for (uint32_t a = 0; a < na; a++)
                    mn = dmin(mn, w->dbuf[a * na + b]);
                h = dmax(h, mn);
            }
            c->dn[(size_t)x * n + y] = h;
            w->change = dmax(w->change, fabs(h - c->d[(size_t)x * n + y]));
        }
    } else {
        uint32_t i = (uint32_t)u, N = c->N;
        double *row = c->D + (i + 1 < N ? mdpm_tri_index(N, i, i + 1) : 0);
        for (uint32_t j = i + 1; j < N; j++)
            if (delta(c, w, i, j, mdpm_tri_index(N, i, j), c->d, &row[j - i - 1]))
                return;
    }
}

static uint64_t unit_weight(const compiler *c, uint64_t u)
{
    return c->final_pass ? c->N - 1 - u : c->n - 1 - u;
}

static void work(compiler *c, worker *w, int main_thread)
{
    uint64_t lo, hi, finished = 0;
    while (grab(c, w, 1, finished, &lo, &hi)) {
        finished = 0;
        for (uint64_t u = lo; u < hi; u++) {
            run_unit(c, w, u);
            if (w->rc) {
                lock(c);
                c->stop = 1;
                unlock(c);
                return;
            }
            finished += unit_weight(c, u);
        }
        if (main_thread && report(c, 0)) {
            lock(c);
            c->stop = 1;
            c->done += finished;
            unlock(c);
            w->rc = MDPM_ERR_INTERRUPTED;
            return;
        }
    }
}

#if MDPM_HAVE_THREADS
/* pass_gen and running are read outside the lock while spinning, so every
 * access is atomic where the compiler has the builtins; elsewhere nobody
 * spins and the lock alone orders them. */
#if defined(__GNUC__)
#define MDPM_SPIN 1
#define LOAD(v) __atomic_load_n(&(v), __ATOMIC_ACQUIRE)
#define STORE(v, x) __atomic_store_n(&(v), (x), __ATOMIC_RELEASE)
#else
#define MDPM_SPIN 0
#define LOAD(v) (v)
#define STORE(v, x) ((v) = (x))
#endif

/* Spin (MDPM_SPIN) for up to 200 us until *v != old (want_zero: until *v ==
 * 0); 1 if it happened.  Passes follow each other within microseconds, and
 * waking a sleeping thread takes tens of them: on the clusters (89 passes
 * of 0.1 ms) 2 threads ran slower than 1 until waiters spun first. */
static int spin_until(const unsigned *v, unsigned old, int want_zero)
{
#if MDPM_SPIN
    double t0 = 0;
    for (unsigned k = 1;; k++) {
        unsigned now = LOAD(*v);
        if (want_zero ? now == 0 : now != old)
            return 1;
        if (k % 256 == 0) {
            double t = mdpm__now();
            if (t0 == 0)
                t0 = t;
            else if (t - t0 > 200e-6)
                return 0;
        }
    }
#else
    (void)v, (void)old, (void)want_zero;
    return 0;
#endif
}

/* Workers live for the whole compile and wait for each pass: starting them
 * per pass cost more than a late iteration's work on small models
 * (clusters, 89 passes of ~0.3 ms: 2 threads ran 2x slower than 1; with
 * workers that wait, 1.3x faster). */
static void *work_thread(void *arg)
{
    worker *w = arg;
    compiler *c = w->c;
    unsigned seen = 0;
    for (;;) {
        if (c->spin)
            spin_until(&c->pass_gen, seen, 0);
        pthread_mutex_lock(&c->mu);
        while (!c->quit && LOAD(c->pass_gen) == seen)
            pthread_cond_wait(&c->go, &c->mu);
        int quit = c->quit;
        seen = LOAD(c->pass_gen);
        pthread_mutex_unlock(&c->mu);
        if (quit)
            break;
        work(c, w, 0);
        pthread_mutex_lock(&c->mu);
        unsigned left = LOAD(c->running) - 1;
        STORE(c->running, left);
        if (left == 0)
            pthread_cond_signal(&c->idle);
        pthread_mutex_unlock(&c->mu);
    }
    /* GLPK objects live in this thread's environment: release them here
     * (the scratch arrays are context memory, freed by the main thread). */
    mdpm__lp_release_glpk(&w->lp);
    mdpm__lp_thread_done();
    return NULL;
}

static void pool_stop(compiler *c)
{
    pthread_mutex_lock(&c->mu);
    c->quit = 1;
    pthread_cond_broadcast(&c->go);
    pthread_mutex_unlock(&c->mu);
    for (unsigned t = 1; t < c->started; t++)
        pthread_join(c->w[t].th, NULL);
    c->started = 1;
}
#endif

/* Run one pass (an iteration or the final pass) on every worker. */
static int run_pass(compiler *c)
{
    c->next = 0;
    c->done = 0;
    c->stop = 0;
    c->total = c->final_pass ? c->N : c->n;
    for (unsigned t = 0; t < c->threads; t++) {
        c->w[t].change = 0;
        c->w[t].rc = 0;
    }
    /* Workers only for passes of a millisecond or more: each pass rewrites
     * d, and a second core must fetch the lines the first one wrote (on the
     * clusters, with 2 threads, each of 89 passes of 0.1 ms took longer than
     * on one, and so did the 0.6 ms final pass).  The estimate is the last
     * iteration's time (single-thread equivalent), or for the first
     * iteration and the final pass the cold pass over every LP.  A pass
     * that builds the store or anchors its unanchored records does so once:
     * its time is not an estimate of the next one (on a slow moment of this
     * machine the clusters' anchoring pass took over 1 ms, and the next
     * passes went to the workers and the row path, at twice the time). */
    double est = c->final_pass || c->iter_count == 0 ? c->pass_work : c->last_pass;
    int pool = c->threads > 1 && (!c->fast || est >= 1e-3), once = 0;
    double start = mdpm__now();
    c->p_skip = !pool && c->p_done && !c->final_pass && c->klast && c->iter <= c->cum_cap;
    if (c->p_skip) {
        /* the first pass with anchors on anchors the unanchored records
         * from their own evaluation, in place */
        if (c->p_dense_in && c->anc_go && c->p_go == 0 && c->anc_slack > 0)
            c->p_go = 1, once = 1;
        else if (!c->p_built || c->p_stale * 8 > c->p_sparse || (c->p_dense_in && c->anc_go))
            prog_build(c), once = 1;
        prog_pass(c, &c->w[0]);
        if (c->p_go == 1)
            c->p_go = 2;
    }
#if MDPM_HAVE_THREADS
    if (pool) {
        if (c->started == 0)
            for (c->started = 1; c->started < c->threads; c->started++)
                if (pthread_create(&c->w[c->started].th, NULL, work_thread, &c->w[c->started]) != 0)
                    break; /* fewer threads is slower, not wrong */
        pthread_mutex_lock(&c->mu);
        STORE(c->running, c->started - 1);
        STORE(c->pass_gen, c->pass_gen + 1);
        pthread_cond_broadcast(&c->go);
        pthread_mutex_unlock(&c->mu);
    }
#endif
    if (!(c->p_skip && c->p_all))
        work(c, &c->w[0], 1);
    else if (report(c, 0))
        c->w[0].rc = MDPM_ERR_INTERRUPTED;
#if MDPM_HAVE_THREADS
    if (pool) {
        if (c->spin)
            spin_until(&c->running, 0, 1);
        pthread_mutex_lock(&c->mu);
        while (LOAD(c->running) > 0)
            pthread_cond_wait(&c->idle, &c->mu);
        pthread_mutex_unlock(&c->mu);
    }
#endif
    if (!c->final_pass && !once) {
        double took = mdpm__now() - start;
#if MDPM_HAVE_THREADS
        if (pool)
            took *= c->started;
#endif
        c->last_pass = took;
    }
    (void)pool;
    for (unsigned t = 0; t < c->threads; t++) {
        worker *w = &c->w[t];
        if (w->rc && w->rc != MDPM_ERR_INTERRUPTED) {
            const mdpm_model *m = c->m;
            uint32_t x = w->err_i / c->na, a = w->err_i % c->na, y = w->err_j / c->na,
                     b = w->err_j % c->na;
            char sx[32], sy[32], sa[32], sb[32];
#define NAME_OF(buf, names, k) (names ? names[k] : (snprintf(buf, sizeof buf, "%u", (unsigned)(k)), buf))
            mdpm__diag(c->ctx, "", 0, 0,
                       "Kantorovich LP for (%s,%s)-(%s,%s) failed: %s (GLPK rc %d, status %d)",
                       NAME_OF(sx, m->state_names, x), NAME_OF(sa, m->action_names, a),
                       NAME_OF(sy, m->state_names, y), NAME_OF(sb, m->action_names, b),
                       mdpm_strerror(w->rc), w->lp.last_glpk_rc, w->lp.last_status);
#undef NAME_OF
            return w->rc;
        }
    }
    for (unsigned t = 0; t < c->threads; t++)
        if (c->w[t].rc)
            return c->w[t].rc;
    return MDPM_OK;
}

static void metric_release(mdpm_ctx *ctx, mdpm_metric *mt)
{
    mdpm_arena *a = mt->priv_;
    mdpm_arena copy = *a;
    mdpm_arena_release(&copy); /* the metric and its arena live in the arena */
    (void)ctx;
}

void mdpm_metric_free(mdpm_ctx *ctx, mdpm_metric *mt)
{
    if (mt)
        metric_release(ctx, mt);
}

/* Is d0 a metric (triangle inequality)?  Needed for transporting p - q only. */
static int is_metric(const double *d0, uint32_t n)
{
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = 0; y < n; y++)
            for (uint32_t z = 0; z < n; z++)
                if (d0[(size_t)x * n + y] > d0[(size_t)x * n + z] + d0[(size_t)z * n + y] + 1e-12)
                    return 0;
    return 1;
}

/* Fast path set-up: each state's distinct actions; offsets of every LP's
 * stored basis; the closed forms. */
static int plan_bases(compiler *c, mdpm_arena *arena)
{
    uint32_t N = c->N, maxs = 0, na = c->na, maxu = 1;
    size_t ntri = (size_t)N * (N - 1) / 2;
    c->nu = mdpm_arena_array(arena, c->n ? c->n : 1, sizeof(uint32_t));
    c->ua = mdpm_arena_array(arena, N ? N : 1, sizeof(uint32_t));
    if (!c->nu || !c->ua)
        return MDPM_ERR_NOMEM;
    for (uint32_t x = 0; x < c->n; x++) {
        uint32_t *u = c->ua + (size_t)x * na, k = 0;
        for (uint32_t a = 0; a < na; a++) {
            uint32_t i = x * na + a, s = 0;
            while (s < k && !(dist_equal(&c->dist[i], &c->dist[x * na + u[s]]) &&
                              (c->cr == 0 || c->m->r[i] == c->m->r[x * na + u[s]])))
                s++;
            if (s == k)
                u[k++] = a;
        }
        c->nu[x] = k;
        if (k > maxu)
            maxu = k;
    }
    c->acap = maxu * maxu < ANC_CAP ? maxu * maxu : ANC_CAP;
    c->alines = 2 * maxu < ANC_LINES ? 2 * maxu : ANC_LINES;
    /* a closed form takes at most max(5, longest distribution) slots */
    c->anc_ok = (uint64_t)ntri * (c->maxlen > 5 ? c->maxlen : 5) <= UINT32_MAX;
    c->basis_off = mdpm_arena_array(arena, ntri + 1, sizeof(uint64_t));
    c->basis_ok = mdpm_arena_array(arena, ntri ? ntri : 1, 1);
    if (!c->basis_off || !c->basis_ok)
        return MDPM_ERR_NOMEM;
    c->lpclass = mdpm_arena_array(arena, ntri ? ntri : 1, 1);
    c->klast = mdpm_arena_array(arena, ntri ? ntri : 1, sizeof(double));
    c->kiter = mdpm_arena_array(arena, ntri ? ntri : 1, sizeof(uint32_t));
    c->cum_cap = c->o->max_iter < (1u << 20) ? c->o->max_iter + 1 : (1u << 20);
    c->cum = mdpm_arena_array(arena, (size_t)c->cum_cap + 1, sizeof(double));
    if (!c->lpclass || !c->klast || !c->kiter || !c->cum)
        return MDPM_ERR_NOMEM;
    size_t ns = anc_pairs(c);
    if (ns == 0)
        goto no_anchors;
    c->anc_cum = mdpm_arena_array(arena, ns, sizeof(double));
    c->anc_h = mdpm_arena_array(arena, ns, sizeof(double));
    c->anc_n = mdpm_arena_array(arena, ns, 1);
    c->anc_nl = mdpm_arena_array(arena, ns, 1);
    c->anc_e = mdpm_arena_array(arena, ns * c->acap, sizeof(uint16_t));
    c->anc_l = mdpm_arena_array(arena, ns * c->alines, sizeof(uint32_t));
    c->anc_arg = mdpm_arena_array(arena, ns * c->acap, sizeof(uint32_t));
    c->anc_k = mdpm_arena_array(arena, ns * c->acap, 1);
    c->anc_cf = mdpm_arena_array(arena, ns, 1);
    c->anc_ks = mdpm_arena_array(arena, ns * 8, 1);
    if (!c->anc_cum || !c->anc_h || !c->anc_n || !c->anc_nl || !c->anc_e || !c->anc_l || !c->anc_arg ||
        !c->anc_k || !c->anc_cf || !c->anc_ks)
        return MDPM_ERR_NOMEM;
    for (size_t t = 0; t < ns; t++)
        c->anc_n[t] = ANC_NONE;
no_anchors:;
    worker *w = &c->w[0];
    uint64_t cells = 0, ncf = 0, ntp = 0;
    size_t k = 0;
    for (uint32_t i = 0; i < N; i++)
        for (uint32_t j = i + 1; j < N; j++, k++) {
            c->basis_off[k] = cells;
            uint32_t lm, ln;
            c->lpclass[k] = LP_ZERO;
            if (dist_equal(&c->dist[i], &c->dist[j]))
                continue;
            c->lpclass[k] = LP_POINTS;
            if (c->dist[i].len == 1 && c->dist[j].len == 1)
                continue;
            reduced(c, &c->dist[i], &c->dist[j], w, &lm, &ln);
            int tp = lm > 1 && ln > 1 && !(lm == 2 && ln == 2);
            c->lpclass[k] = tp                     ? LP_TRANSPORT
                            : lm == 0 || ln == 0   ? LP_ZERO /* equal up to rounding */
                            : lm == 2 && ln == 2 ? LP_CLOSED2
                                                 : LP_CLOSED;
            if (!tp)
                ncf += closed_form(c, w, lm, ln, k, 0);
            if (tp) {
                ntp++;
                cells += lm + ln - 1;
                if (lm > maxs)
                    maxs = lm;
                if (ln > maxs)
                    maxs = ln;
            }
        }
    c->basis_off[ntri] = cells;
    /* single-thread seconds of a cold pass over every LP, roughly (a 2x2
     * closed form ~10 ns, a transport LP ~5 us), for run_pass() */
    c->pass_work = 5e-6 * (double)ntp + 1e-8 * (double)(ntri - ntp);
    c->cell_bytes = maxs <= 256 ? 2 : 4;
    c->basis = mdpm_arena_array(arena, cells ? cells : 1, c->cell_bytes);
    if (!c->basis)
        return MDPM_ERR_NOMEM;
    /* closed forms: cost indices and weights, written in a second sweep */
    if (ncf == 0)
        return MDPM_OK; /* none (only point masses): no LP_CLOSED to look up */
    c->cf_off = mdpm_arena_array(arena, ntri + 1, sizeof(uint64_t));
    c->cf_idx = mdpm_arena_array(arena, ncf, sizeof(uint32_t));
    c->cf_w = mdpm_arena_array(arena, ncf, sizeof(double));
    if (!c->cf_off || !c->cf_idx || !c->cf_w)
        return MDPM_ERR_NOMEM;
    uint64_t at = 0;
    k = 0;
    for (uint32_t i = 0; i < N; i++)
        for (uint32_t j = i + 1; j < N; j++, k++) {
            c->cf_off[k] = at;
            if (c->lpclass[k] == LP_CLOSED || c->lpclass[k] == LP_CLOSED2) {
                uint32_t lm, ln;
                reduced(c, &c->dist[i], &c->dist[j], w, &lm, &ln);
                at += closed_form(c, w, lm, ln, k, 1);
            }
        }
    c->cf_off[ntri] = at;
    return MDPM_OK;
}

/* ------------------------------------------------------------ checkpoints */

/*
 * A checkpoint is the whole state after an iteration: d, the cumulative
 * changes and, on the fast path, every LP's basis and last value -- the
 * warm starts and bounds change which (equally optimal) basis an LP ends in
 * and so the last bits of its value, so anything less would not resume to a
 * bit-identical file.  Layout (little-endian host order is assumed; the file
 * is for the same machine): formats/checkpoint.md.
 */
#define CKPT_MAGIC "MDPMCKP1"

typedef struct ckpt_head {
    char magic[8];
    uint32_t version, solver;
    uint64_t model_hash, d0_hash;
    double gamma, cg, cr, tol;
    uint32_t n, na, ground, cell_bytes;
    uint64_t basis_cells;
    uint32_t iter, cum_len;
    double change;
} ckpt_head;

/* The body after the head, in file order: one list serves the size, the
 * save and the load.  p == NULL: zeros on save, skipped on load (cum of the
 * reference solver). */
typedef struct ckpt_field {
    void *p;
    size_t bytes;
} ckpt_field;
#define CKPT_FIELDS 12

static unsigned ckpt_fields(const compiler *c, double *d, uint32_t it, ckpt_field *f)
{
    size_t ntri = (size_t)c->N * (c->N - 1) / 2, ns = anc_pairs(c);
    unsigned k = 0;
    f[k++] = (ckpt_field){d, (size_t)c->n * c->n * sizeof(double)};
    f[k++] = (ckpt_field){c->cum, ((size_t)it + 1) * sizeof(double)};
    if (c->fast) {
        f[k++] = (ckpt_field){c->basis_ok, ntri};
        f[k++] = (ckpt_field){c->basis, c->basis_off[ntri] * c->cell_bytes};
        f[k++] = (ckpt_field){c->klast, ntri * sizeof(double)};
        f[k++] = (ckpt_field){c->kiter, ntri * sizeof(uint32_t)};
        if (ns) {
            f[k++] = (ckpt_field){c->anc_cum, ns * sizeof(double)};
            f[k++] = (ckpt_field){c->anc_h, ns * sizeof(double)};
            f[k++] = (ckpt_field){c->anc_n, ns};
            f[k++] = (ckpt_field){c->anc_nl, ns};
            f[k++] = (ckpt_field){c->anc_e, ns * c->acap * sizeof(uint16_t)};
            f[k++] = (ckpt_field){c->anc_l, ns * c->alines * sizeof(uint32_t)};
        }
    }
    return k;
}

static size_t ckpt_size(const compiler *c, uint32_t it)
{
    ckpt_field f[CKPT_FIELDS];
    size_t z = sizeof(ckpt_head) + 4; /* and the CRC-32 */
    for (unsigned k = 0, nf = ckpt_fields(c, NULL, it, f); k < nf; k++)
        z += f[k].bytes;
    return z;
}

static void ckpt_head_fill(const compiler *c, ckpt_head *h, uint32_t it, double change)
{
    memset(h, 0, sizeof *h);
    memcpy(h->magic, CKPT_MAGIC, 8);
    h->version = 3;
    h->solver = (uint32_t)c->o->solver;
    h->model_hash = c->m->source_hash;
    h->d0_hash = mdpm_fnv1a64(c->d0, (size_t)c->n * c->n * sizeof(double));
    h->gamma = c->gamma, h->cg = c->cg, h->cr = c->cr, h->tol = c->o->tol;
    h->n = c->n, h->na = c->na, h->ground = (uint32_t)c->o->ground;
    h->cell_bytes = c->fast ? c->cell_bytes : 0;
    h->basis_cells = c->fast ? c->basis_off[(size_t)c->N * (c->N - 1) / 2] : 0;
    h->iter = it;
    h->cum_len = it + 1;
    h->change = change;
}

static int ckpt_save(compiler *c, double *d, uint32_t it, double change)
{
    size_t z = ckpt_size(c, it);
    uint8_t *buf = mdpm__alloc(c->ctx, z), *p = buf;
    if (!buf) {
        mdpm__diag(c->ctx, c->o->checkpoint_path, 0, 0, "out of memory writing a checkpoint");
        return MDPM_ERR_NOMEM;
    }
    ckpt_head h;
    ckpt_head_fill(c, &h, it, change);
    memcpy(p, &h, sizeof h);
    p += sizeof h;
    ckpt_field f[CKPT_FIELDS];
    for (unsigned k = 0, nf = ckpt_fields(c, d, it, f); k < nf; p += f[k].bytes, k++)
        if (f[k].p)
            memcpy(p, f[k].p, f[k].bytes);
        else
            memset(p, 0, f[k].bytes);
    uint32_t crc = mdpm_crc32(0, buf, (size_t)(p - buf));
    memcpy(p, &crc, 4);
    int rc = mdpm_write_atomic(c->ctx, c->o->checkpoint_path, buf, z);
    mdpm__free(c->ctx, buf, z);
    return rc;
}

/* The solver state of a checkpoint indexes arrays: check it before use
 * (the CRC catches accidents; this keeps a crafted file from reaching
 * out-of-bounds reads and writes). */
static int ckpt_state_ok(const compiler *c, uint32_t it)
{
    size_t ntri = (size_t)c->N * (c->N - 1) / 2, ns = anc_pairs(c);
    for (size_t t = 0; t < ntri; t++)
        if (c->kiter[t] > it || (c->basis_ok[t] > 1) || !isfinite(c->klast[t]))
            return 0;
    for (uint32_t t = 0; t <= it; t++)
        if (!isfinite(c->cum[t]) || (t && c->cum[t] < c->cum[t - 1]))
            return 0;
    for (size_t sp = 0; sp < ns; sp++) {
        uint32_t ne = c->anc_n[sp], nl = c->anc_nl[sp];
        if (ne == ANC_NONE)
            continue;
        if (ne == 0 || ne > c->acap || nl == 0 || nl > c->alines || !isfinite(c->anc_cum[sp]) ||
            !(c->anc_h[sp] >= 0) || !isfinite(c->anc_h[sp]))
            return 0;
        for (uint32_t q = 0; q < ne; q++) {
            uint16_t e = c->anc_e[sp * c->acap + q];
            if ((e >> 8) >= c->na || (e & 0xFF) >= c->na)
                return 0;
        }
        for (uint32_t l = 0; l < nl; l++) {
            uint32_t mask = c->anc_l[sp * c->alines + l];
            if (mask == 0 || (ne < 32 && mask >> ne))
                return 0;
        }
    }
    return 1;
}

/* Restore a checkpoint into d and the solver state; *it and *change get the
 * iteration it was taken after.  MDPM_ERR_IO when the file does not exist. */
static int ckpt_load(compiler *c, double *d, uint32_t *it, double *change)
{
    const char *path = c->o->checkpoint_path;
    uint8_t *buf;
    size_t len;
    int rc = mdpm_read_file(c->ctx, path, &buf, &len);
    if (rc)
        return rc;
    ckpt_head h, want;
    rc = MDPM_ERR_PARSE;
    if (len < sizeof h + 4) {
        mdpm__diag(c->ctx, path, 0, 0, "not an mdpm checkpoint (too short)");
        goto out;
    }
    memcpy(&h, buf, sizeof h);
    uint32_t crc;
    memcpy(&crc, buf + len - 4, 4);
    if (memcmp(h.magic, CKPT_MAGIC, 8) || h.version != 3) {
        mdpm__diag(c->ctx, path, 0, 0, "not an mdpm checkpoint of this version");
        goto out;
    }
    if (crc != mdpm_crc32(0, buf, len - 4)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint is corrupted (checksum mismatch)");
        goto out;
    }
    ckpt_head_fill(c, &want, h.iter, h.change);
    if (memcmp(&h, &want, sizeof h) != 0) {
        mdpm__diag(c->ctx, path, 0, 0,
                   "checkpoint was made for another model or other parameters; "
                   "resume needs the same model, flags and solver");
        rc = MDPM_ERR_INVAL;
        goto out;
    }
    if (len != ckpt_size(c, h.iter) || h.iter > c->o->max_iter || (c->cum && h.iter >= c->cum_cap)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint does not fit this compile (size or --max-iter)");
        rc = MDPM_ERR_INVAL;
        goto out;
    }
    const uint8_t *p = buf + sizeof h;
ckpt_field f[CKPT_FIELDS];
    for (unsigned k = 0, nf = ckpt_fields(c, d, h.iter, f); k < nf; p += f[k].bytes, k++)
        if (f[k].p)
            memcpy(f[k].p, p, f[k].bytes);
    if (c->fast && !ckpt_state_ok(c, h.iter)) {
        mdpm__diag(c->ctx, path, 0, 0, "checkpoint holds solver state out of range");
        rc = MDPM_ERR_PARSE;
        goto out;
    }
    for (size_t sp = 0, ns = anc_pairs(c); sp < ns; sp++) {
        c->anc_cf[sp] = ANC_RAW; /* not in the file: compiled when first used */
        if (c->p_dense && c->p_dense[sp] && c->anc_n[sp] != ANC_NONE)
            c->anc_go = 1; /* they were anchored: keep on */
    }
    c->p_built = 0; /* the store: rebuilt from these anchors */
    *it = h.iter;
    *change = h.change;
    rc = MDPM_OK;
out:
    mdpm_buffer_free(c->ctx, buf, len);
    return rc;
}

static unsigned default_threads(void)
{
#if MDPM_HAVE_THREADS && defined(_SC_NPROCESSORS_ONLN)
    long k = sysconf(_SC_NPROCESSORS_ONLN);
    return k > 0 ? (unsigned)(k > 64 ? 64 : k) : 1;
#else
    return 1;
#endif
}

int mdpm_compile(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o,
                 mdpm_metric **out)
{
    mdpm_compile_opts defaults;
    if (!o) {
        mdpm_compile_opts_default(&defaults);
        o = &defaults;
    }
    *out = NULL;
    int rc = mdpm_compile_opts_check(ctx, o);
    if (rc)
        return rc;
    if (o->solver == MDPM_SOLVER_PI)
        return mdpm__compile_pi(ctx, m, o, out); /* pi.c */

    compiler c;
    memset(&c, 0, sizeof c);
    c.ctx = ctx;
    c.m = m;
    c.o = o;
    c.n = m->n_states;
    c.na = m->n_actions;
    c.gamma = o->gamma;
    c.cg = ground_weight_of(o);
    c.cr = o->reward_weight;
    c.fast = o->solver == MDPM_SOLVER_FAST;
    c.threads = o->threads ? o->threads : default_threads();
#if !MDPM_HAVE_THREADS
    c.threads = 1;
#endif
    uint64_t N = (uint64_t)c.n * c.na;
    /* With the default count, tiny models start no workers (a compile of a
     * few milliseconds); results never depend on the count. */
    if (!o->threads && N * (N - 1) / 2 < 4096)
        c.threads = 1;
    if (N > 0xFFFFFFFFu || N * (N - 1) / 2 > 0xFFFFFFFFu / 4u) {
        mdpm__diag(ctx, "", 0, 0, "model too large: %u states x %u actions", c.n, c.na);
        return MDPM_ERR_LIMIT;
    }
    c.N = (uint32_t)N;

    /* Everything, the result included, lives in one arena; the result's
     * arena header is copied into itself at the end. */
    mdpm_arena arena;
    mdpm_arena_init(&arena, ctx);
    size_t nn = (size_t)c.n * c.n;
    size_t ntri_s = (size_t)c.n * (c.n - 1) / 2, ntri_p = (size_t)c.N * (c.N - 1) / 2;
    mdpm_metric *mt = mdpm_arena_alloc(&arena, sizeof *mt);
    mdpm_arena *self = mdpm_arena_alloc(&arena, sizeof *self);
    double *d = mdpm_arena_array(&arena, nn, sizeof(double));
    double *dn = mdpm_arena_array(&arena, nn, sizeof(double));
    c.d0 = mdpm_arena_array(&arena, nn, sizeof(double));
    c.dist = mdpm_arena_array(&arena, c.N, sizeof(mdpm_dist));
    c.w = mdpm_arena_array(&arena, c.threads, sizeof(worker));
    if (mt) {
        mt->d = mdpm_arena_array(&arena, ntri_s ? ntri_s : 1, sizeof(double));
        mt->D = mdpm_arena_array(&arena, ntri_p ? ntri_p : 1, sizeof(double));
    }
    if (!mt || !self || !d || !dn || !c.d0 || !c.dist || !c.w || !mt->d || !mt->D)
        goto nomem;
    uint32_t maxlen = 1;
    for (uint32_t p = 0; p < c.N; p++) {
        const double *row = m->P + (size_t)p * c.n;
        uint32_t len = 0;
        for (uint32_t t = 0; t < c.n; t++)
            len += row[t] > 0;
        c.dist[p].idx = mdpm_arena_array(&arena, len ? len : 1, sizeof(uint32_t));
        c.dist[p].w = mdpm_arena_array(&arena, len ? len : 1, sizeof(double));
        if (!c.dist[p].idx || !c.dist[p].w)
            goto nomem;
        for (uint32_t t = 0; t < c.n; t++)
            if (row[t] > 0) {
                c.dist[p].idx[c.dist[p].len] = t;
                c.dist[p].w[c.dist[p].len++] = row[t];
            }
        if (c.dist[p].len == 0) {
            mdpm_arena_release(&arena);
            mdpm__diag(ctx, "", 0, 0, "transition row of pair %u is empty", p);
            return MDPM_ERR_INVAL;
        }
        if (c.dist[p].len > maxlen)
            maxlen = c.dist[p].len;
    }
    c.maxlen = maxlen;
    for (unsigned t = 0; t < c.threads; t++) {
        worker *w = &c.w[t];
        w->c = &c;
        mdpm__lp_init(&w->lp, ctx);
        w->dbuf = mdpm_arena_array(&arena, (size_t)c.na * c.na, sizeof(double));
        w->wa = mdpm_arena_array(&arena, 2 * (size_t)maxlen, sizeof(double));
        w->ia = mdpm_arena_array(&arena, 2 * (size_t)maxlen, sizeof(uint32_t));
        w->cells = mdpm_arena_array(&arena, 2 * (size_t)maxlen, sizeof(mdpm_tp_cell));
        w->lo = mdpm_arena_array(&arena, 2 * (size_t)c.na * c.na, sizeof(double));
        w->exact = mdpm_arena_array(&arena, (size_t)c.na * c.na, 1);
        w->mark = mdpm_arena_array(&arena, (size_t)c.na * c.na, 1);
        w->line = mdpm_arena_array(&arena, c.na, sizeof(uint32_t));
        w->code = mdpm_arena_array(&arena, (size_t)c.na * c.na, sizeof(uint32_t));
        if (!w->dbuf || !w->wa || !w->ia || !w->cells || !w->lo || !w->exact || !w->mark || !w->line ||
            !w->code)
            goto nomem;
        w->hi = w->lo + (size_t)c.na * c.na;
        w->wb = w->wa + maxlen;
        w->ib = w->ia + maxlen;
        if (c.fast && mdpm__tp_init(&w->tp, ctx, maxlen, maxlen))
            goto nomem;
        if (mdpm__lp_reserve(&w->lp, maxlen))
            goto nomem;
    }
    if (o->ground == MDPM_GROUND_FILE) {
        memcpy(c.d0, o->ground_matrix, nn * sizeof(double));
    } else if ((rc = mdpm_ground_compute(ctx, m, o->ground, c.d0))) {
        goto fail;
    }
    c.reduce = c.fast && is_metric(c.d0, c.n);
    if (c.fast && ((rc = plan_bases(&c, &arena)) || (rc = prog_plan(&c, &arena))))
        goto nomem;
    memcpy(d, c.d0, nn * sizeof(double));
#if MDPM_HAVE_THREADS
    c.spin = c.threads <= default_threads();
    if (c.threads > 1) {
        pthread_mutex_init(&c.mu, NULL);
        pthread_cond_init(&c.go, NULL);
        pthread_cond_init(&c.idle, NULL);
    }
#endif

    c.prog.threshold = c.gamma < 1.0 ? (c.gamma > 0 ? o->tol * (1.0 - c.gamma) / c.gamma : INFINITY)
                                     : o->tol;
    c.prog.change = -1;
    c.prog.bound = -1;
    c.t0 = c.last_report = mdpm__now();

    double change = 0.0, prev_change = -1;
    double slack_factor = c.gamma < 1 ? dmin(ANC_SLACK, 1.05 * c.gamma / (1 - c.gamma)) : ANC_SLACK;
    int converged = 0;
    uint32_t it, first = 1;
    if (o->checkpoint_path && o->resume) {
        uint32_t done_it;
        rc = ckpt_load(&c, d, &done_it, &change);
        if (rc == MDPM_OK) {
            first = done_it + 1; /* checkpoints are only taken before convergence */
            prev_change = change;
            c.prog.change = change;
        } else if (rc != MDPM_ERR_IO) {
            goto fail; /* exists but unusable: say so rather than start over */
        }
        rc = MDPM_OK;
    }
    for (it = first; it <= o->max_iter && !converged; it++) {
        double ts = mdpm__now();
        c.prog.iteration = it;
        c.iter = it;
        c.anc_slack = it > 1 && prev_change > 0 ? slack_factor * c.gamma * prev_change : 0;
        c.prog.pairs_total = ntri_s;
        c.d = d;
        c.dn = dn;
        for (uint32_t x = 0; x < c.n; x++)
            dn[(size_t)x * c.n + x] = 0.0;
        if ((rc = run_pass(&c)))
            goto fail;
        for (uint32_t x = 0; x < c.n; x++)
            for (uint32_t y = x + 1; y < c.n; y++)
                dn[(size_t)y * c.n + x] = dn[(size_t)x * c.n + y];
        {
            uint64_t kept = 0, seen = 0;
            for (unsigned t = 0; t < c.threads; t++) {
                kept += c.w[t].samp_c, seen += c.w[t].samp_e;
                c.p_stale += c.w[t].stale;
                c.w[t].samp_c = c.w[t].samp_e = c.w[t].stale = 0;
            }
            if (seen && (double)kept <= PROG_GO * (double)seen)
                c.anc_go = 1; /* from the next iteration on */
        }
        change = 0;
        for (unsigned t = 0; t < c.threads; t++)
            change = dmax(change, c.w[t].change);
        if (c.cum && it <= c.cum_cap)
            c.cum[it] = c.cum[it - 1] + change;
        double *t = d;
        d = dn;
        dn = t;
        c.iter_time += mdpm__now() - ts;
        c.iter_count++;
        if (prev_change > 0 && change > 0)
            c.rate = change / prev_change;
        prev_change = change;
        c.prog.change = change;
        c.prog.bound = c.gamma < 1.0 ? c.gamma / (1.0 - c.gamma) * change : -1;
        if ((rc = report(&c, 1)))
            goto fail;
        if (o->on_iterate && o->on_iterate(o->on_iterate_ud, it, dn, d)) {
            rc = MDPM_ERR_INTERRUPTED;
            goto fail;
        }
        if (change <= c.prog.threshold) {
            converged = 1;
            break;
        }
        if (o->checkpoint_path && o->checkpoint_every && it % o->checkpoint_every == 0 &&
            (rc = ckpt_save(&c, d, it, change)))
            goto fail;
    }
    if (it > o->max_iter)
        it = o->max_iter; /* 0 when asked for no iteration: D = delta_{d0} */

    /* Final pass: D = delta_{d_N} over every pair of state-action pairs. */
    c.final_pass = c.prog.final_pass = 1;
    c.iter = it + 1;
    c.prog.iteration = it + 1;
    c.prog.pairs_total = ntri_p;
    c.d = d;
    c.D = mt->D;
    if ((rc = run_pass(&c)))
        goto fail;
    {
        size_t k = 0;
        for (uint32_t x = 0; x < c.n; x++)
            for (uint32_t y = x + 1; y < c.n; y++)
                mt->d[k++] = d[(size_t)x * c.n + y];
    }
    if ((rc = report(&c, 1)))
        goto fail;

    mt->n_states = c.n;
    mt->n_actions = c.na;
    mt->gamma = c.gamma;
    mt->ground_weight = c.cg;
    mt->reward_weight = c.cr;
    mt->tol = o->tol;
    mt->ground = o->ground;
    mt->iterations = it;
    mt->last_change = change;
    mt->bound_valid = c.gamma < 1.0 && it > 0;
    mt->bound = mt->bound_valid ? c.gamma / (1.0 - c.gamma) * change : 0.0;
    mt->converged = converged;
    mt->model_hash = m->source_hash;
    for (unsigned t = 0; t < c.threads; t++) {
        mt->lps_solved += c.w[t].solved;
        mt->lps_skipped += c.w[t].skipped;
        mt->lps_warm += c.w[t].warm_hits;
        mt->lps_bounded += c.w[t].bounded;
        mt->pairs_anchored += c.w[t].anchored;
    }
    rc = MDPM_OK;
    goto done;

nomem:
    mdpm__diag(ctx, "", 0, 0, "out of memory for the metric of %u states x %u actions", c.n, c.na);
    rc = MDPM_ERR_NOMEM;
fail:
done:
#if MDPM_HAVE_THREADS
    if (c.threads > 1 && c.started > 1)
        pool_stop(&c);
#endif
    if (c.w)
        for (unsigned t = 0; t < c.threads; t++) {
            if (c.w[t].c) {
                mdpm__lp_fini(&c.w[t].lp); /* GLPK parts of t > 0 went with their threads */
                mdpm__tp_fini(&c.w[t].tp);
            }
        }
#if MDPM_HAVE_THREADS
    if (c.threads > 1 && c.t0 > 0) {
        pthread_mutex_destroy(&c.mu);
        pthread_cond_destroy(&c.go);
        pthread_cond_destroy(&c.idle);
    }
#endif
    mdpm__free(ctx, c.p_buf, c.p_cap);
    if (rc) {
        mdpm_arena_release(&arena);
        return rc;
    }
    *self = arena;
    mt->priv_ = self;
    *out = mt;
    return MDPM_OK;
}

double mdpm_metric_state(const mdpm_metric *mt, uint32_t x, uint32_t y)
{
    if (x == y)
        return 0.0;
    if (x > y) {
        uint32_t t = x;
        x = y;
        y = t;
    }
    return mt->d[mdpm_tri_index(mt->n_states, x, y)];
}

double mdpm_metric_pair(const mdpm_metric *mt, uint32_t i, uint32_t j)
{
    if (i == j)
        return 0.0;
    if (i > j) {
        uint32_t t = i;
        i = j;
        j = t;
    }
    return mt->D[mdpm_tri_index(mt->n_states * mt->n_actions, i, j)];
}
