/*
 * pi.c -- the fixed point of F (docs/metric.md) by policy iteration.
 *
 * F(d)(x,y) is a max (the Hausdorff lines) of mins (the entries of a line,
 * and inside each entry the Kantorovich LP: a min over couplings) of
 * functions linear in d.  A policy fixes every choice: for each state pair
 * the entry (a,b) that decides the max-min, and for each entry an optimal
 * coupling (the transport basis the simplex ends in).  Under a policy, d is
 * the solution of the linear system
 *
 *     d(x,y) = c(x,y) + gamma * sum_{u,v} coupling(u,v) d(u,v),
 *
 * with c = c_r |r(x,a) - r(y,b)| + c_g d0(x,y) of the chosen entry.  One
 * iteration here is a Bellman pass e = F(d) from the kept bases (it also
 * picks the next policy: the entries and couplings optimal for d) followed
 * by an evaluation of that policy, which becomes the next d.  Since F is a
 * gamma-contraction, the pass also gives the bound that the driver's value
 * iteration reports: ||e - d*|| <= gamma/(1-gamma) ||e - d||; the iteration
 * stops, as value iteration does, when ||e - d|| <= tol (1-gamma)/gamma,
 * and e is stored as d*.  So the answer carries the same guarantee whatever
 * the evaluation did; the evaluation only decides how few passes it takes.
 *
 * The evaluation: BiCGSTAB on (I - gamma M) d = c, matrix-free (each
 * product recomputes a row's coupling from its stored basis: no matrix is
 * held), started from e and solved only as far as the pass's residual
 * warrants (an inexact Newton step: policy iteration is Newton's method on
 * F).  Why a Krylov method, and why not Gauss-Seidel or elimination:
 * docs/performance.md.  For one action (min only) this is policy iteration
 * proper and converges in a handful of passes; with several actions the
 * Hausdorff max makes it a game, where switching both players' choices at
 * once can in principle cycle: a pass whose residual is not below the one
 * before it is followed by a plain value-iteration step (d = e), and after
 * PI_FAILS such passes the rest of the run is value iteration, which
 * contracts.
 *
 * The Kantorovich LPs transport (p - q)+ to (q - p)+ when d0 is a metric,
 * as the fast path does: that is the LP over the couplings that leave the
 * common mass in place, a subset of all couplings, so the operator is still
 * a gamma-contraction and its fixed point is still d* (a pseudometric,
 * where both LPs agree); evaluated policies need not be pseudometrics, and
 * need not be.
 *
 * Determinism: every value is a function of its own LP's stored basis and
 * of the shared iterate, threads split rows of state pairs, and the vector
 * operations and dot products of the evaluation run on the calling thread
 * in a fixed order: the output is bit-identical for every thread count.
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

#define PI_GAME 200       /* passes with several actions before value iteration only */
#define PI_FAILS 8       /* passes that did not improve before value iteration only */
#define PI_LIN_MAX 300   /* BiCGSTAB iterations per evaluation, at most */
#define PI_STALL 3       /* passes without progress at the rounding floor: stop */
#define PI_PAR_MIN 20000 /* state pairs below which one thread does everything */
#define PI_STORE_MAX ((size_t)1536 << 20) /* bytes for the policy's matrix, at most */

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
#if MDPM_HAVE_THREADS
    pthread_t th;
#endif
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
     * and the value of sig's line, es (the comment above mdpm__compile_pi) */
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
#if MDPM_HAVE_THREADS
    pthread_mutex_t mu;
#endif
    mdpm_progress prog;
    double t0, last_report;
    uint64_t matvecs;
    uint32_t pass;         /* 1-based Bellman pass; the final pass is max_iter + 1 */
    int product;           /* the policy is the product coupling (gamma = 1, at first) */
};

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

/* Basic cells as stored: a byte of two nibbles (supports up to 16), two
 * bytes (up to 256), or an mdpm_tp_cell.  A 10,000-state chain has 50 M
 * LPs: a byte a cell is half a gigabyte less. */
static inline mdpm_tp_cell cell_get(const pi_c *c, const uint8_t *st, uint32_t e)
{
    mdpm_tp_cell cell;
    if (c->cell_bytes == 1)
        cell.i = st[e] >> 4, cell.j = st[e] & 15;
    else if (c->cell_bytes == 2)
        cell.i = st[2 * e], cell.j = st[2 * e + 1];
    else
        memcpy(&cell, st + 4 * e, 4);
    return cell;
}

static inline void cell_put(const pi_c *c, uint8_t *st, uint32_t e, mdpm_tp_cell cell)
{
    if (c->cell_bytes == 1)
        st[e] = (uint8_t)(cell.i << 4 | cell.j);
    else if (c->cell_bytes == 2)
        st[2 * e] = (uint8_t)cell.i, st[2 * e + 1] = (uint8_t)cell.j;
    else
        memcpy(st + 4 * e, &cell, 4);
}

/* K_F between pairs i < j (LP k): the simplex from the LP's kept basis. */
static int lp_value(pi_c *c, pw *w, uint32_t i, uint32_t j, size_t k, const double *F, double *out)
{
    uint32_t n = c->n, lm, ln;
    reduced(c, i, j, w, &lm, &ln);
    if (lm == 0 || ln == 0) {
        w->closed++;
        *out = 0;
        return MDPM_OK;
    }
    if (lm == 1 || ln == 1) { /* one coupling: ship everything to the single point */
        double z = 0;
        for (uint32_t s = 0; s < lm; s++)
            for (uint32_t t = 0; t < ln; t++)
                z += (lm == 1 ? w->wb[t] : w->wa[s]) * F[(size_t)w->ia[s] * n + w->ib[t]];
        w->closed++;
        *out = z;
        return MDPM_OK;
    }
    for (uint32_t s = 0; s < lm; s++) {
        const double *row = F + (size_t)w->ia[s] * n;
        for (uint32_t t = 0; t < ln; t++)
            w->tp.cost[(size_t)s * ln + t] = row[w->ib[t]];
    }
    uint32_t ncell = lm + ln - 1, piv;
    uint8_t *st = slot_of(c, k);
    int warm = c->bok[k] && c->pass > 2; /* d0's bases are poor starts (as on the fast path) */
    if (warm)
        for (uint32_t e = 0; e < ncell; e++)
            w->cells[e] = cell_get(c, st, e);
    int rc = mdpm__tp_solve(&w->tp, lm, ln, w->wa, w->wb, w->cells, warm, out, &piv);
    if (rc) {
        w->rc = rc;
        w->err_i = i, w->err_j = j;
        return rc;
    }
    w->solved++;
    w->warm += warm && piv == 0;
    for (uint32_t e = 0; e < ncell; e++)
        cell_put(c, st, e, w->cells[e]);
    c->bok[k] = 1;
    if (*out < 0)
        *out = 0;
    return MDPM_OK;
}

/* sum coupling(u,v) F(u,v) for the coupling LP k holds (its basis's flows,
 * recomputed: the basis is stored parents first, so one forward sweep finds
 * each edge's child and one backward sweep its flow). */
static double lp_apply(const pi_c *c, pw *w, uint32_t i, uint32_t j, size_t k, const double *F,
                       uint32_t *sidx, double *sw)
{
    uint32_t n = c->n, lm, ln, nt = 0;
    reduced(c, i, j, w, &lm, &ln);
    if (lm == 0 || ln == 0)
        return 0;
    double z = 0;
#define TERM(f, at)                                                                                \
    do {                                                                                           \
        size_t at_ = (at);                                                                         \
        z += (f) * F[at_];                                                                         \
        if (sidx)                                                                                  \
            sidx[nt] = (uint32_t)at_, sw[nt++] = (f);                                              \
    } while (0)
    if (lm == 1 || ln == 1) {
        for (uint32_t s = 0; s < lm; s++)
            for (uint32_t t = 0; t < ln; t++)
                TERM(lm == 1 ? w->wb[t] : w->wa[s], (size_t)w->ia[s] * n + w->ib[t]);
        return z;
    }
    uint32_t nodes = lm + ln, ncell = nodes - 1;
    const uint8_t *st = slot_of(c, k);
    uint32_t ci[2 * 256], CJ[2 * 256], CH[2 * 256]; /* ncell < 512: maxlen <= 256 */
    /* supplies and demands, then edges children first */
    for (uint32_t s = 0; s < lm; s++)
        w->rem[s] = w->wa[s];
    for (uint32_t t = 0; t < ln; t++)
        w->rem[lm + t] = w->wb[t];
    memset(w->seen, 0, nodes);
    w->seen[0] = 1;
    for (uint32_t e = 0; e < ncell; e++) {
        mdpm_tp_cell cell = cell_get(c, st, e);
        uint32_t r = cell.i, col = cell.j;
        ci[e] = r, CJ[e] = col;
        uint32_t cn = lm + col, ch = w->seen[r] ? cn : r;
        w->seen[ch] = 1;
        CH[e] = ch;
    }
    for (uint32_t e = ncell; e-- > 0;) {
        uint32_t ch = CH[e], par = ch == ci[e] ? lm + CJ[e] : ci[e];
        double f = w->rem[ch];
        w->rem[par] -= f;
        TERM(f, (size_t)w->ia[ci[e]] * n + w->ib[CJ[e]]);
    }
#undef TERM
    return z;
}

static inline double entry_cost(const pi_c *c, uint32_t i, uint32_t j, double d0)
{
    return c->cr * fabs(c->m->r[i] - c->m->r[j]) + c->cg * d0;
}

/* One row of state pairs (x, y > x) of the Bellman pass: e = F(d) with the
 * policy it picks. */
static void pass_row(pi_c *c, pw *w, uint32_t x)
{
    uint32_t n = c->n, na = c->na;
    for (uint32_t y = x + 1; y < n; y++) {
        size_t sp = sp_index(n, x, y);
        double *db = w->dbuf;
        for (uint32_t a = 0; a < na; a++)
            for (uint32_t b = 0; b < na; b++) {
                uint32_t i = x * na + a, j = y * na + b;
                double v = entry_cost(c, i, j, c->d0[sp]), kv = 0;
                if (c->gamma > 0) {
                    if (lp_value(c, w, i, j, mdpm_tri_index(c->N, i, j), c->F, &kv))
                        return;
                    v += c->gamma * kv;
                }
                db[a * na + b] = v;
            }
        /* Hausdorff: max over lines (rows a = line a, columns b = line na + b)
         * of their minimum; ties go to the first in this order */
        double h = -1, hs = INFINITY;
        uint32_t best = 0, bline = 0, sl = c->sig ? c->sig[sp] : 0, sbest = 0;
        for (uint32_t l = 0; l < 2 * na; l++) {
            uint32_t at = l < na ? l * na : l - na;
            for (uint32_t q = 1; q < na; q++) {
                uint32_t e = l < na ? l * na + q : q * na + (l - na);
                if (db[e] < db[at])
                    at = e;
            }
            if (db[at] > h)
                h = db[at], best = at, bline = l;
            if (l == sl)
                hs = db[at], sbest = at;
        }
        if (c->sig) {
            c->pick[sp] = (uint16_t)sbest;
            c->pickf[sp] = (uint16_t)best;
            c->linef[sp] = (uint16_t)bline;
            c->es[sp] = hs;
        }
        c->vout[sp] = h;
        w->change = dmax(w->change, fabs(h - c->vin[sp]));
        w->change_s = dmax(w->change_s, fabs(hs - c->vin[sp]));
    }
}

/* One row of the policy's operator: JOB_AV out = v - gamma M v, JOB_RES out
 * = c + gamma M v - v (T_pi(v) - v); v is read from F, its full copy. */
static void apply_row(pi_c *c, pw *w, uint32_t x)
{
    uint32_t n = c->n, na = c->na;
    for (uint32_t y = x + 1; y < n; y++) {
        size_t sp = sp_index(n, x, y);
        uint32_t ent = c->pick ? c->pick[sp] : 0, i = x * na + ent / na, j = y * na + ent % na;
        double mv = 0;
        if (c->job == JOB_STORE) {
            uint32_t *si = c->cp_idx + sp * c->slot;
            double *sw = c->cp_w + sp * c->slot;
            memset(si, 0, c->slot * sizeof *si);
            memset(sw, 0, c->slot * sizeof *sw);
            if (c->gamma > 0)
                lp_apply(c, w, i, j, mdpm_tri_index(c->N, i, j), c->F, si, sw);
            continue;
        }
        if (c->product) { /* gamma = 1, the first policy: p x q (pi_undiscounted()) */
            const mdpm_dist *p = &c->dist[i], *q = &c->dist[j];
            for (uint32_t s = 0; s < p->len; s++) {
                const double *row = c->F + (size_t)p->idx[s] * n;
                double z = 0;
                for (uint32_t t = 0; t < q->len; t++)
                    z += q->w[t] * row[q->idx[t]];
                mv += p->w[s] * z;
            }
        } else if (c->cp_idx) { /* the same terms in the same order as lp_apply(): the same bits */
            const uint32_t *si = c->cp_idx + sp * c->slot;
            const double *sw = c->cp_w + sp * c->slot;
            for (uint32_t t = 0; t < c->slot; t++)
                mv += sw[t] * c->F[si[t]];
        } else if (c->gamma > 0) {
            mv = lp_apply(c, w, i, j, mdpm_tri_index(c->N, i, j), c->F, NULL, NULL);
        }
        if (c->job == JOB_AV)
            c->vout[sp] = c->vin[sp] - c->gamma * mv;
        else
            c->vout[sp] = entry_cost(c, i, j, c->d0[sp]) + c->gamma * mv - c->vin[sp];
    }
}

/* Rows x of F from the triangle v: the upper part in place, the lower one
 * through tiles (a column write per element would miss the cache each time). */
#define TILE 64u
static void scatter_band(pi_c *c, uint32_t band)
{
    uint32_t n = c->n, x0 = band * TILE, x1 = x0 + TILE < n ? x0 + TILE : n;
    const double *v = c->vin;
    for (uint32_t x = x0; x < x1; x++) {
        double *row = c->F + (size_t)x * n;
        row[x] = 0;
        if (x + 1 < n)
            memcpy(row + x + 1, v + sp_index(n, x, x + 1), (n - x - 1) * sizeof(double));
    }
    /* lower part of rows y in [x0, x1): F[y][x] = v(x, y) for x < y, by tiles of x */
    for (uint32_t xt = 0; xt < x1; xt += TILE)
        for (uint32_t y = x0; y < x1; y++) {
            uint32_t xe = xt + TILE < y ? xt + TILE : y;
            double *row = c->F + (size_t)y * n;
            for (uint32_t x = xt; x < xe; x++)
                row[x] = v[sp_index(n, x, y)];
        }
}

static void final_row(pi_c *c, pw *w, uint32_t i)
{
    uint32_t N = c->N, na = c->na, n = c->n, x = i / na;
    double *row = c->vout + (i + 1 < N ? mdpm_tri_index(N, i, i + 1) : 0);
    for (uint32_t j = i + 1; j < N; j++) {
        uint32_t y = j / na;
        double d0 = x == y ? 0 : c->d0[sp_index(n, x, y)], v = entry_cost(c, i, j, d0), kv = 0;
        if (c->gamma > 0) {
            if (lp_value(c, w, i, j, mdpm_tri_index(N, i, j), c->F, &kv))
                return;
            v += c->gamma * kv;
        }
        row[j - i - 1] = v;
    }
}

/* The work counter's lock, taken only when there are threads. */
static void lock(pi_c *c, int on)
{
#if MDPM_HAVE_THREADS
    if (c->threads > 1)
        (on ? pthread_mutex_lock : pthread_mutex_unlock)(&c->mu);
#else
    (void)c, (void)on;
#endif
}

static int report(pi_c *c, int force)
{
    if (!c->o->progress)
        return MDPM_OK;
    double now = mdpm__now();
    if (!force && now - c->last_report < c->o->progress_interval)
        return MDPM_OK;
    c->last_report = now;
    c->prog.elapsed = now - c->t0;
    c->prog.remaining = -1;
    c->prog.lps_solved = c->prog.lps_skipped = 0;
    for (unsigned t = 0; t < c->threads; t++) {
        c->prog.lps_solved += c->w[t].solved;
        c->prog.lps_skipped += c->w[t].closed;
    }
    return c->o->progress(c->o->progress_ud, &c->prog) ? MDPM_ERR_INTERRUPTED : MDPM_OK;
}

static void work(pi_c *c, pw *w, int main_thread)
{
    uint64_t chunk = c->job == JOB_SCATTER ? 1 : (c->job == JOB_FINAL ? 1 : 8);
    for (;;) {
        lock(c, 1);
        uint64_t lo = c->next, hi = lo + chunk < c->total ? lo + chunk : c->total;
        int more = !c->stop && lo < c->total;
        c->next = hi;
        if (main_thread)
            c->prog.pairs_done = lo;
        lock(c, 0);
        if (!more)
            return;
        for (uint64_t u = lo; u < hi && !w->rc; u++) {
            switch (c->job) {
            case JOB_PASS: pass_row(c, w, (uint32_t)u); break;
            case JOB_FINAL: final_row(c, w, (uint32_t)u); break;
            case JOB_SCATTER: scatter_band(c, (uint32_t)u); break;
            default: apply_row(c, w, (uint32_t)u); break;
            }
        }
        if (!w->rc && main_thread && (c->job == JOB_PASS || c->job == JOB_FINAL) && report(c, 0))
            w->rc = MDPM_ERR_INTERRUPTED;
        if (w->rc) {
            lock(c, 1);
            c->stop = 1;
            lock(c, 0);
            return;
        }
    }
}

#if MDPM_HAVE_THREADS
static void *work_thread(void *arg)
{
    pw *w = arg;
    work(w->c, w, 0);
    return NULL;
}
#endif

/* Run a job over its rows on every thread (threads started per job: jobs
 * here take milliseconds to seconds, and small models use one thread). */
static int run(pi_c *c, int job, const double *vin, double *vout)
{
    c->job = job;
    c->vin = vin;
    c->vout = vout;
    c->next = 0;
    c->stop = 0;
    c->total = job == JOB_FINAL ? c->N : job == JOB_SCATTER ? (c->n + TILE - 1) / TILE : c->n;
    for (unsigned t = 0; t < c->threads; t++)
        c->w[t].change = c->w[t].change_s = 0, c->w[t].rc = 0;
    unsigned started = 1;
#if MDPM_HAVE_THREADS
    for (; started < c->threads; started++)
        if (pthread_create(&c->w[started].th, NULL, work_thread, &c->w[started]) != 0)
            break; /* fewer threads: slower, not different */
#endif
    work(c, &c->w[0], 1);
#if MDPM_HAVE_THREADS
    for (unsigned t = 1; t < started; t++)
        pthread_join(c->w[t].th, NULL);
#endif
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

static double pass_change(const pi_c *c)
{
    double ch = 0;
    for (unsigned t = 0; t < c->threads; t++)
        ch = dmax(ch, c->w[t].change);
    return ch;
}

/* out = policy operator applied to v (JOB_AV or JOB_RES), through F. */
static int apply(pi_c *c, int job, const double *v, double *out)
{
    int rc = run(c, JOB_SCATTER, v, NULL);
    if (!rc)
        rc = run(c, job, v, out);
    if (!rc)
        rc = report(c, 0); /* a product takes seconds on large chains: stay cancellable */
    c->matvecs++;
    return rc;
}

static double dot(const double *a, const double *b, size_t len)
{
    double s = 0;
    for (size_t k = 0; k < len; k++)
        s += a[k] * b[k];
    return s;
}

static double norm_inf(const double *a, size_t len)
{
    double s = 0;
    for (size_t k = 0; k < len; k++)
        s = dmax(s, fabs(a[k]));
    return s;
}

/*
 * Evaluate the policy: x ~ (I - gamma M)^{-1} c, BiCGSTAB from x (on entry
 * the pass's e, which is T_pi of the previous iterate), until the residual
 * T_pi(x) - x is at most tol in the sup norm.  x is left at the best
 * iterate seen (by the recurrence's residual); breakdowns end the solve
 * early, which costs passes, not correctness.
 */
static int evaluate(pi_c *c, double *x, double *r, double *rh, double *p, double *v, double *t,
                    size_t len, double tol)
{
    int rc = apply(c, JOB_RES, x, r);
    if (rc)
        return rc;
    memcpy(rh, r, len * sizeof(double));
    memset(p, 0, len * sizeof(double));
    memset(v, 0, len * sizeof(double));
    double rho = 1, alpha = 1, omega = 1, rn = norm_inf(r, len);
    for (int it = 0; it < PI_LIN_MAX && rn > tol; it++) {
        double rho1 = dot(rh, r, len);
        if (rho1 == 0 || !isfinite(rho1))
            break;
        double beta = (rho1 / rho) * (alpha / omega);
        for (size_t k = 0; k < len; k++)
            p[k] = r[k] + beta * (p[k] - omega * v[k]);
        if ((rc = apply(c, JOB_AV, p, v)))
            return rc;
        double hv = dot(rh, v, len);
        if (hv == 0 || !isfinite(hv))
            break;
        alpha = rho1 / hv;
        for (size_t k = 0; k < len; k++)
            r[k] -= alpha * v[k]; /* s */
        if (norm_inf(r, len) <= tol) {
            for (size_t k = 0; k < len; k++)
                x[k] += alpha * p[k];
            break;
        }
        if ((rc = apply(c, JOB_AV, r, t)))
            return rc;
        double tt = dot(t, t, len), ts = dot(t, r, len);
        if (tt == 0 || !isfinite(tt))
            break;
        omega = ts / tt;
        for (size_t k = 0; k < len; k++) {
            x[k] += alpha * p[k] + omega * r[k];
            r[k] -= omega * t[k];
        }
        rn = norm_inf(r, len);
        rho = rho1;
        if (omega == 0)
            break;
    }
    return MDPM_OK;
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

static int is_metric_tri(const double *d0, uint32_t n)
{
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++)
            for (uint32_t z = 0; z < n; z++) {
                if (z == x || z == y)
                    continue;
                double xz = d0[x < z ? sp_index(n, x, z) : sp_index(n, z, x)];
                double zy = d0[z < y ? sp_index(n, z, y) : sp_index(n, y, z)];
                if (d0[sp_index(n, x, y)] > xz + zy + 1e-12)
                    return 0;
            }
    return 1;
}

/*
 * gamma = 1 (the undiscounted distance of Tang and van Breugel's setting):
 * d(x,y) = c(x,y) + K_d(P(x), P(y)) accumulates the immediate term along
 * the coupled walk until it reaches the diagonal, where d = 0: a stochastic
 * shortest path in which the coupling is the control.  Accepted when:
 * - one action (a Markov chain; several would make the Hausdorff max a game
 *   of unbounded length);
 * - c(x,y) > 0 for x != y: c_g > 0 and d0 > 0 off the diagonal.  Then a
 *   coupling that does not reach the diagonal almost surely costs infinitely
 *   much, the fixed point is unique, and with zero-cost pairs it need not
 *   be (two states that loop forever at distance 0 apart: any d is a fixed
 *   point);
 * - every pair reaches the diagonal in the product graph (u, v) for u in
 *   supp P(x), v in supp P(y): every coupling's support lies in it, so a
 *   pair that cannot reach the diagonal there is at distance infinity (the
 *   graph pre-pass; Tang and van Breugel find their distance-1 pairs so),
 *   and when every pair can, the product coupling reaches it almost surely
 *   and d is finite.
 * The pre-pass is a backward search from the diagonal over predecessor
 * lists.
 */
static int undiscounted_ok(pi_c *c)
{
    mdpm_ctx *ctx = c->ctx;
    uint32_t n = c->n;
    if (c->na != 1) {
        mdpm__diag(ctx, "", 0, 0,
                   "gamma = 1 needs a model with one action (a Markov chain): with several the "
                   "distance need not be finite; use gamma < 1");
        return MDPM_ERR_INVAL;
    }
    int pos = c->cg > 0;
    for (size_t k = 0; pos && k < (size_t)n * (n - 1) / 2; k++)
        pos = c->d0[k] > 0;
    if (!pos) {
        mdpm__diag(ctx, "", 0, 0,
                   "gamma = 1 needs --ground-weight > 0 and a ground distance > 0 between distinct "
                   "states (the default weight 1 - gamma is 0): without a cost on every step the "
                   "fixed point is not unique");
        return MDPM_ERR_INVAL;
    }
    size_t npairs = (size_t)n * (n - 1) / 2;
    mdpm_arena a;
    mdpm_arena_init(&a, ctx);
    uint32_t *off = mdpm_arena_array(&a, (size_t)n + 1, sizeof(uint32_t)), *pred = NULL;
    uint8_t *good = mdpm_arena_array(&a, npairs ? npairs : 1, 1);
    uint32_t *queue = mdpm_arena_array(&a, npairs ? 2 * npairs : 2, sizeof(uint32_t));
    size_t edges = 0;
    for (uint32_t x = 0; x < n; x++)
        edges += c->dist[x].len;
    if (off)
        pred = mdpm_arena_array(&a, edges ? edges : 1, sizeof(uint32_t));
    if (!off || !good || !queue || !pred) {
        mdpm_arena_release(&a);
        mdpm__diag(ctx, "", 0, 0, "out of memory for the gamma = 1 pre-pass");
        return MDPM_ERR_NOMEM;
    }
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t s = 0; s < c->dist[x].len; s++)
            off[c->dist[x].idx[s] + 1]++;
    for (uint32_t v = 0; v < n; v++)
        off[v + 1] += off[v];
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t s = 0; s < c->dist[x].len; s++)
            pred[off[c->dist[x].idx[s]]++] = x;
    for (uint32_t v = n; v > 0; v--)
        off[v] = off[v - 1];
    off[0] = 0;
    /* seeds: pairs with a common successor (they step onto the diagonal) */
    size_t head = 0, tail = 0;
    for (uint32_t u = 0; u < n; u++)
        for (uint32_t s = off[u]; s < off[u + 1]; s++)
            for (uint32_t t = s + 1; t < off[u + 1]; t++) {
                uint32_t x = pred[s], y = pred[t];
                if (x == y)
                    continue;
                size_t k = x < y ? sp_index(n, x, y) : sp_index(n, y, x);
                if (!good[k])
                    good[k] = 1, queue[2 * tail] = x, queue[2 * tail + 1] = y, tail++;
            }
    while (head < tail) {
        uint32_t u = queue[2 * head], v = queue[2 * head + 1];
        head++;
        for (uint32_t s = off[u]; s < off[u + 1]; s++)
            for (uint32_t t = off[v]; t < off[v + 1]; t++) {
                uint32_t x = pred[s], y = pred[t];
                if (x == y)
                    continue;
                size_t k = x < y ? sp_index(n, x, y) : sp_index(n, y, x);
                if (!good[k])
                    good[k] = 1, queue[2 * tail] = x, queue[2 * tail + 1] = y, tail++;
            }
    }
    int rc = MDPM_OK;
    if (tail < npairs) {
        uint32_t bx = 0, by = 1;
        for (uint32_t x = 0; x < n && rc == MDPM_OK; x++)
            for (uint32_t y = x + 1; y < n; y++)
                if (!good[sp_index(n, x, y)]) {
                    bx = x, by = y, rc = MDPM_ERR_INVAL;
                    break;
                }
        char sx[64], sy[64];
        const char *nx = c->m->state_names ? c->m->state_names[bx] : (snprintf(sx, sizeof sx, "%u", bx), sx);
        const char *ny = c->m->state_names ? c->m->state_names[by] : (snprintf(sy, sizeof sy, "%u", by), sy);
        mdpm__diag(ctx, "", 0, 0,
                   "gamma = 1: %zu state pairs, among them %s and %s, are at infinite distance "
                   "(no coupling of their walks ever meets); use gamma < 1",
                   npairs - tail, nx, ny);
    }
    mdpm_arena_release(&a);
    return rc;
}

int mdpm__compile_pi(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o,
                     mdpm_metric **out)
{
    *out = NULL;
    if (o->checkpoint_path) {
        mdpm__diag(ctx, "", 0, 0,
                   "the pi solver does not write or resume checkpoints (a compile takes a "
                   "handful of passes); drop --checkpoint or use --solver fast");
        return MDPM_ERR_INVAL;
    }
    pi_c c;
    memset(&c, 0, sizeof c);
    c.ctx = ctx;
    c.m = m;
    c.o = o;
    c.n = m->n_states;
    c.na = m->n_actions;
    c.gamma = o->gamma;
    c.cg = isnan(o->ground_weight) ? 1.0 - o->gamma : o->ground_weight;
    c.cr = o->reward_weight;
    uint64_t N = (uint64_t)c.n * c.na;
    if (N > 0xFFFFFFFFu || N * (N - 1) / 2 > 0xFFFFFFFFu / 4u || c.na > 255) {
        mdpm__diag(ctx, "", 0, 0, "model too large: %u states x %u actions", c.n, c.na);
        return MDPM_ERR_LIMIT;
    }
    c.N = (uint32_t)N;
    size_t ntri_s = (size_t)c.n * (c.n - 1) / 2, ntri_p = (size_t)c.N * (c.N - 1) / 2;
    c.threads = o->threads ? o->threads : default_threads();
    if (!o->threads && ntri_s < PI_PAR_MIN)
        c.threads = 1;
#if !MDPM_HAVE_THREADS
    c.threads = 1;
#endif
    int rc = MDPM_OK;
    size_t cp_len = 0;
    mdpm_arena res, wk; /* the result; the working state */
    mdpm_arena_init(&res, ctx);
    mdpm_arena_init(&wk, ctx);
    mdpm_metric *mt = mdpm_arena_alloc(&res, sizeof *mt);
    mdpm_arena *self = mdpm_arena_alloc(&res, sizeof *self);
    if (mt) {
        mt->d = mdpm_arena_array(&res, ntri_s ? ntri_s : 1, sizeof(double));
        mt->D = mdpm_arena_array(&res, ntri_p ? ntri_p : 1, sizeof(double));
    }
    c.dist = mdpm_arena_array(&wk, c.N ? c.N : 1, sizeof(mdpm_dist));
    c.w = mdpm_arena_array(&wk, c.threads, sizeof(pw));
    c.d0 = mdpm_arena_array(&wk, ntri_s ? ntri_s : 1, sizeof(double));
    if (!mt || !self || !mt->d || !mt->D || !c.dist || !c.w || !c.d0)
        goto nomem;
    uint32_t maxlen = 1;
    for (uint32_t p = 0; p < c.N; p++) {
        const double *row = m->P + (size_t)p * c.n;
        uint32_t len = 0;
        for (uint32_t t = 0; t < c.n; t++)
            len += row[t] > 0;
        if (len == 0) {
            mdpm__diag(ctx, "", 0, 0, "transition row of pair %u is empty", p);
            rc = MDPM_ERR_INVAL;
            goto fail;
        }
        c.dist[p].idx = mdpm_arena_array(&wk, len, sizeof(uint32_t));
        c.dist[p].w = mdpm_arena_array(&wk, len, sizeof(double));
        if (!c.dist[p].idx || !c.dist[p].w)
            goto nomem;
        for (uint32_t t = 0; t < c.n; t++)
            if (row[t] > 0) {
                c.dist[p].idx[c.dist[p].len] = t;
                c.dist[p].w[c.dist[p].len++] = row[t];
            }
        maxlen = len > maxlen ? len : maxlen;
    }
    c.maxlen = maxlen;
    {
        /* d0 as a triangle: the n*n matrix only while it is computed */
        size_t nn = (size_t)c.n * c.n;
        double *full = (double *)o->ground_matrix;
        if (o->ground != MDPM_GROUND_FILE) {
            full = mdpm__alloc(ctx, mdpm__mul(nn ? nn : 1, sizeof(double)));
            if (!full)
                goto nomem;
            if ((rc = mdpm_ground_compute(ctx, m, o->ground, full))) {
                mdpm__free(ctx, full, nn * sizeof(double));
                goto fail;
            }
        }
        for (uint32_t x = 0; x < c.n; x++)
            for (uint32_t y = x + 1; y < c.n; y++)
                c.d0[sp_index(c.n, x, y)] = full[(size_t)x * c.n + y];
        if (o->ground != MDPM_GROUND_FILE)
            mdpm__free(ctx, full, nn * sizeof(double));
        c.reduce = o->ground != MDPM_GROUND_FILE || is_metric_tri(c.d0, c.n);
    }
    if (c.gamma >= 1.0 && (rc = undiscounted_ok(&c)))
        goto fail;
    c.slot = 2 * maxlen - 1;
    c.cell_bytes = maxlen <= 16 ? 1 : maxlen <= 256 ? 2 : 4;
    c.bas = mdpm_arena_array(&wk, mdpm__mul(ntri_p ? ntri_p : 1, (size_t)c.slot * c.cell_bytes), 1);
    c.bok = mdpm_arena_array(&wk, ntri_p ? ntri_p : 1, 1);
    c.F = mdpm_arena_array(&wk, mdpm__mul(c.n, c.n) ? (size_t)c.n * c.n : 1, sizeof(double));
    if (c.na > 1) {
        size_t k = ntri_s ? ntri_s : 1;
        c.pick = mdpm_arena_array(&wk, k, sizeof(uint16_t));
        c.sig = mdpm_arena_array(&wk, k, sizeof(uint16_t));
        c.pickf = mdpm_arena_array(&wk, k, sizeof(uint16_t));
        c.linef = mdpm_arena_array(&wk, k, sizeof(uint16_t));
        c.es = mdpm_arena_array(&wk, k, sizeof(double));
    }
    if (!c.bas || !c.bok || !c.F || (c.na > 1 && (!c.pick || !c.sig || !c.pickf || !c.linef || !c.es)))
        goto nomem;
    for (unsigned t = 0; t < c.threads; t++) {
        pw *w = &c.w[t];
        w->c = &c;
        w->wa = mdpm_arena_array(&wk, 2 * (size_t)maxlen, sizeof(double));
        w->ia = mdpm_arena_array(&wk, 2 * (size_t)maxlen, sizeof(uint32_t));
        w->rem = mdpm_arena_array(&wk, 2 * (size_t)maxlen, sizeof(double));
        w->seen = mdpm_arena_array(&wk, 2 * (size_t)maxlen, 1);
        w->cells = mdpm_arena_array(&wk, 2 * (size_t)maxlen, sizeof(mdpm_tp_cell));
        w->dbuf = mdpm_arena_array(&wk, (size_t)c.na * c.na, sizeof(double));
        if (!w->wa || !w->ia || !w->rem || !w->seen || !w->cells || !w->dbuf)
            goto nomem;
        w->wb = w->wa + maxlen;
        w->ib = w->ia + maxlen;
        if (mdpm__tp_init(&w->tp, ctx, maxlen, maxlen))
            goto nomem;
    }
    if (maxlen > 256) {
        mdpm__diag(ctx, "", 0, 0, "the pi solver supports supports of at most 256 states");
        rc = MDPM_ERR_LIMIT;
        goto fail;
    }
    /* the iterate and the evaluation's vectors, all state-pair triangles */
    size_t len = ntri_s;
    double *x = mdpm_arena_array(&wk, len ? len : 1, sizeof(double));
    double *e = mt->d; /* the pass's output: what is stored as d* */
    double *vr = mdpm_arena_array(&wk, len ? len : 1, sizeof(double));
    double *vh = mdpm_arena_array(&wk, len ? len : 1, sizeof(double));
    double *vp = mdpm_arena_array(&wk, len ? len : 1, sizeof(double));
    double *vv = mdpm_arena_array(&wk, len ? len : 1, sizeof(double));
    double *vt = mdpm_arena_array(&wk, len ? len : 1, sizeof(double));
    double *obs = NULL, *obs2 = NULL;
    if (o->on_iterate) {
        size_t nn = c.n ? (size_t)c.n * c.n : 1;
        obs = mdpm_arena_array(&wk, nn, sizeof(double));
        obs2 = mdpm_arena_array(&wk, nn, sizeof(double));
    }
    if (!x || !vr || !vh || !vp || !vv || !vt || (o->on_iterate && (!obs || !obs2)))
        goto nomem;
    if (c.gamma > 0 && (double)len * c.slot * (sizeof(uint32_t) + sizeof(double)) <= (double)PI_STORE_MAX) {
        /* left out when it cannot be had: slower, not different */
        c.cp_idx = mdpm__alloc(ctx, len * c.slot * sizeof(uint32_t));
        c.cp_w = c.cp_idx ? mdpm__alloc(ctx, len * c.slot * sizeof(double)) : NULL;
        if (!c.cp_w) {
            mdpm__free(ctx, c.cp_idx, len * c.slot * sizeof(uint32_t));
            c.cp_idx = NULL;
        }
        cp_len = len;
    }
#if MDPM_HAVE_THREADS
    if (c.threads > 1)
        pthread_mutex_init(&c.mu, NULL);
#endif
    memcpy(x, c.d0, len * sizeof(double));
    memcpy(e, c.d0, len * sizeof(double));
    double thr = c.gamma >= 1.0 ? o->tol : c.gamma > 0 ? o->tol * (1.0 - c.gamma) / c.gamma : INFINITY;
    if (c.gamma >= 1.0 && o->max_iter > 0) {
        /* the first policy: the product coupling, proper by undiscounted_ok();
         * the greedy policies after it stay proper (an improper one would cost
         * infinitely much), so every evaluation has a solution */
        c.product = 1;
        for (size_t k = 0; k < len; k++)
            x[k] = c.cg * c.d0[k];
        if ((rc = evaluate(&c, x, vr, vh, vp, vv, vt, len, 0.1 * thr)))
            goto fail;
        c.product = 0;
        for (size_t k = 0; k < len; k++)
            if (!isfinite(x[k]) || x[k] < 0) {
                mdpm__diag(ctx, "", 0, 0, "gamma = 1: the first evaluation failed to converge");
                rc = MDPM_ERR_LP;
                goto fail;
            }
    }
    c.prog.threshold = thr;
    c.prog.change = c.prog.bound = -1;
    c.t0 = c.last_report = mdpm__now();
    double change = 0, prev = INFINITY, best = INFINITY;
    int converged = 0, fails = 0, vi_only = 0, stall = 0, vi_next = 0;
    uint32_t it;
    for (it = 1; it <= o->max_iter; it++) {
        c.prog.iteration = c.pass = it;
        c.prog.pairs_total = c.n;
        if ((rc = run(&c, JOB_SCATTER, x, NULL)) || (rc = run(&c, JOB_PASS, x, e)))
            goto fail;
        change = pass_change(&c);
        c.prog.change = change;
            c.prog.bound = c.gamma < 1.0 ? c.gamma / (1.0 - c.gamma) * change : -1;
        if ((rc = report(&c, 1)))
            goto fail;
        if (o->on_iterate) {
            memcpy(obs, c.F, (size_t)c.n * c.n * sizeof(double));
            for (uint32_t a = 0; a < c.n; a++) {
                obs2[(size_t)a * c.n + a] = 0;
                for (uint32_t b = a + 1; b < c.n; b++)
                    obs2[(size_t)a * c.n + b] = obs2[(size_t)b * c.n + a] = e[sp_index(c.n, a, b)];
            }
            if (o->on_iterate(o->on_iterate_ud, it, obs, obs2)) {
                rc = MDPM_ERR_INTERRUPTED;
                goto fail;
            }
        }
        if (change <= thr) {
            converged = 1;
            break;
        }
        /* no progress for PI_STALL passes: the rounding floor of the LPs and
         * the evaluation is above the threshold; stop with the bound reached */
        stall = change < best ? 0 : stall + 1;
        best = dmin(best, change);
        if (stall >= (c.sig ? 10 * PI_STALL : PI_STALL))
            break;
        /* One action: the last evaluation made things worse (rounding, or a
         * broken solve): a value-iteration step, and after PI_FAILS of them
         * only those.  Several actions: the whole residual is not monotone
         * under Hoffman-Karp (below); after PI_GAME passes value iteration
         * takes over, which contracts whatever happened. */
        int vi = vi_only || vi_next;
        if (!vi && !c.sig && change > prev) {
            vi = 1;
            vi_only = ++fails >= PI_FAILS;
        }
        if (c.sig && it >= PI_GAME)
            vi = vi_only = 1;
        vi_next = 0;
        prev = change;
        if (c.sig && !vi) {
            /* Hoffman-Karp: the max player's lines change only once the
             * min player's best reply to them is nearly evaluated (its own
             * residual a tenth of the whole one), and only where another
             * line is strictly better; until then the min player improves
             * against the lines kept.  Switching both at once cycled on the
             * clusters.  x: the policy's operator applied to d, the
             * evaluation's start. */
            double rs = 0;
            for (unsigned t = 0; t < c.threads; t++)
                rs = dmax(rs, c.w[t].change_s);
            int improve = it == 1 || rs <= 0.3 * change || rs <= thr;
            /* lines better by less than this are kept: exact ties and
             * rounding would switch them back and forth */
            double margin = 0;
            for (size_t k = 0; k < len; k++) {
                if (improve && e[k] > c.es[k] + margin) {
                    c.sig[k] = c.linef[k];
                    c.pick[k] = c.pickf[k];
                    x[k] = e[k];
                } else {
                    x[k] = c.es[k];
                }
            }
        } else {
            memcpy(x, e, len * sizeof(double));
        }
        if (!vi && c.cp_idx && (rc = run(&c, JOB_STORE, x, NULL)))
            goto fail;
        if (!vi) {
            double lt = dmax(0.2 * thr, 1e-3 * change);
            if ((rc = evaluate(&c, x, vr, vh, vp, vv, vt, len, lt)))
                goto fail;
            for (size_t k = 0; k < len; k++)
                if (!isfinite(x[k])) { /* a broken solve: take the pass's value */
                    memcpy(x, e, len * sizeof(double));
                    vi_next = 1;
                    break;
                }
        }
    }
    if (it > o->max_iter)
        it = o->max_iter;
    if (it == 0)
        memcpy(e, c.d0, len * sizeof(double));
    /* Final pass: D = delta_e over every pair of state-action pairs. */
    c.prog.final_pass = 1;
    c.prog.iteration = c.pass = it + 1;
    c.prog.pairs_total = c.N;
    if ((rc = run(&c, JOB_SCATTER, e, NULL)) || (rc = run(&c, JOB_FINAL, e, mt->D)) ||
        (rc = report(&c, 1)))
        goto fail;
    mt->n_states = c.n;
    mt->n_actions = c.na;
    mt->gamma = c.gamma;
    mt->ground_weight = c.cg;
    mt->reward_weight = c.cr;
    mt->tol = o->tol;
    mt->ground = o->ground;
    mt->iterations = it;
    mt->last_change = it ? change : 0;
    mt->bound_valid = c.gamma < 1.0 && it > 0; /* gamma = 1: no contraction, no bound */
    mt->bound = mt->bound_valid ? c.gamma / (1.0 - c.gamma) * change : 0.0;
    mt->converged = converged;
    mt->model_hash = m->source_hash;
    mt->policy_iteration = 1;
    mt->matvecs = c.matvecs;
    for (unsigned t = 0; t < c.threads; t++) {
        mt->lps_solved += c.w[t].solved;
        mt->lps_skipped += c.w[t].closed;
        mt->lps_warm += c.w[t].warm;
    }
    goto done;
nomem:
    mdpm__diag(ctx, "", 0, 0, "out of memory for the metric of %u states x %u actions", c.n, c.na);
    rc = MDPM_ERR_NOMEM;
fail:
done:
#if MDPM_HAVE_THREADS
    if (c.threads > 1 && c.t0 > 0)
        pthread_mutex_destroy(&c.mu);
#endif
    if (c.w)
        for (unsigned t = 0; t < c.threads; t++)
            if (c.w[t].c)
                mdpm__tp_fini(&c.w[t].tp);
    if (c.cp_idx) {
        mdpm__free(ctx, c.cp_idx, cp_len * c.slot * sizeof(uint32_t));
        mdpm__free(ctx, c.cp_w, cp_len * c.slot * sizeof(double));
    }
    mdpm_arena_release(&wk);
    if (rc) {
        mdpm_arena_release(&res);
        return rc;
    }
    *self = res;
    mt->priv_ = self;
    *out = mt;
    return MDPM_OK;
}
