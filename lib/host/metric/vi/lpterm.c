/* SPDX-License-Identifier: MIT */
/*
 * lpterm.c -- the Kantorovich terms K_d(P(x,a), P(y,b)) of delta
 * (docs/metric.md) and their set-up: term_*.
 *
 * Two solvers, selected by opts.solver:
 * - reference: a fresh GLPK simplex solve for every LP in every iteration,
 *   except the cases whose answer is known without an LP (identical
 *   distributions: 0; two point masses: d(u,v)) and gamma = 0, where the
 *   term is multiplied by zero.  The ground truth.
 * - fast (default): transport only p - q (exact when d0 is a metric), closed
 *   forms prepared once (two point masses, one side a single point, two
 *   points each side: term_closed_form()), and otherwise the exact
 *   transportation simplex of transport.c warm-started from the LP's basis
 *   of the previous iteration; GLPK as the fallback.
 * Every result is a pure function of its own LP (and, on the fast path, of
 * that LP's own stored basis), so the output is the same for every thread
 * count and every order of evaluation.
 */
#include "metric/vi/vi_int.h"

static int term_dist_equal(const mdpm_dist *p, const mdpm_dist *q)
{
    if (p->len != q->len)
        return 0;
    for (uint32_t i = 0; i < p->len; i++)
        if (p->idx[i] != q->idx[i] || p->w[i] != q->w[i])
            return 0;
    return 1;
}


/* The masses the fast path transports: (p-q)+ and (q-p)+ when d0 is a
 * metric (Kantorovich-Rubinstein: K depends on p - q only), else p and q
 * (mdpm__dist_reduce(), shared with pi_int.h). */
static void term_reduced(const compiler *c, const mdpm_dist *p, const mdpm_dist *q, worker *w,
                         uint32_t *lm, uint32_t *ln)
{
    mdpm__dist_reduce(p, q, c->reduce, w->ia, w->wa, lm, w->ib, w->wb, ln);
}

static int term_transport(compiler *c, worker *w, size_t k, const mdpm_dist *p, const mdpm_dist *q,
                          const double *d, double *out);

/* K_d between the distributions of pairs i < j; k is their triangle index
 * (SIZE_MAX: work it out). */
static int term_kanto(compiler *c, worker *w, uint32_t i, uint32_t j, size_t k, const double *d, double *out)
{
    const mdpm_dist *p = &c->dist[i], *q = &c->dist[j];
    uint32_t n = c->n;
    if (!c->fast) {
        if (term_dist_equal(p, q) || (p->len == 1 && q->len == 1)) {
            w->skipped++;
            *out = p->len == 1 && q->len == 1 ? d[(size_t)p->idx[0] * n + q->idx[0]] : 0;
            return MDPM_OK;
        }
        w->solved++;
        return mdpm__lp_solve(&w->lp, p, q, d, n, out);
    }
    if (k == SIZE_MAX)
        k = lp_at(c, i, j);
    if (c->term.lpclass[k] == LP_TRANSPORT)
        return term_transport(c, w, k, p, q, d, out);
    w->skipped++;
    *out = term_closed_value(c, k, i, j, d);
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
static uint32_t term_closed_form(compiler *c, const worker *w, uint32_t lm, uint32_t ln, size_t k, int write)
{
    uint32_t n = c->n, nc = 0;
    uint64_t at = write ? offs_at(&c->term.cf_off, k) : 0;
    uint32_t *ix = write ? c->term.cf_idx + at : NULL;
    double *cw = write ? c->term.cf_w + at : NULL;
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
static int term_transport(compiler *c, worker *w, size_t k, const mdpm_dist *p, const mdpm_dist *q,
                     const double *d, double *out)
{
    uint32_t n = c->n, lm, ln;
    term_reduced(c, p, q, w, &lm, &ln);
    for (uint32_t s = 0; s < lm; s++)
        for (uint32_t t = 0; t < ln; t++)
            w->tp.cost[(size_t)s * ln + t] = d[(size_t)w->ia[s] * n + w->ib[t]];
    uint32_t ncell = lm + ln - 1;
    /* A basis optimal for d0 (iteration 1) is a poor start for d1, which
     * looks nothing like the ground distance: a cold least-cost start needs
     * fewer pivots (50x10: iteration 2 takes 0.91 s instead of 1.37 s, and
     * the bases it leaves make iterations 3-5 faster too).  Later bases stay
     * good starts; cold ones there were slower. */
    int warm = c->term.basis_ok[k] && (!c->term.kiter || c->term.kiter[k] > 1); /* final pass: vi.c folded it */
    uint8_t *store = c->term.basis + offs_at(&c->term.basis_off, k) * c->term.cell_bytes;
    if (warm)
        for (uint32_t e = 0; e < ncell; e++)
            w->cells[e] = mdpm__cell_get(c->term.cell_bytes, store, e);
    uint32_t piv;
    int rc = mdpm__tp_solve(&w->tp, lm, ln, w->wa, w->wb, w->cells, warm, out, &piv);
    if (c->term.klast) {
        c->term.klast[k] = *out;
        c->term.kiter[k] = c->iter;
    }
    if (rc) {
        /* pivot cap: solve it with GLPK on the full supports instead */
        w->solved++;
        c->term.basis_ok[k] = 0;
        rc = mdpm__lp_solve(&w->lp, p, q, d, n, out);
        if (c->term.klast)
            c->term.klast[k] = *out;
        return rc;
    }
    w->solved++;
    if (warm && piv == 0)
        w->warm_hits++;
    for (uint32_t e = 0; e < ncell; e++)
        mdpm__cell_put(c->term.cell_bytes, store, e, w->cells[e]);
    c->term.basis_ok[k] = 1;
    return MDPM_OK;
}

/* delta_d((x,a),(y,b)) for pairs i = x*na+a, j = y*na+b; k as for term_kanto(). */
MDPM_CF int term_delta(compiler *c, worker *w, uint32_t i, uint32_t j, size_t k, const double *d, double *out)
{
    uint32_t x = i / c->na, y = j / c->na;
    double v = c->cr * fabs(c->m->r[i] - c->m->r[j]) + c->cg * c->d0[(size_t)x * c->n + y];
    if (c->gamma > 0.0 && i != j) {
        double kv;
        int rc = i < j ? term_kanto(c, w, i, j, k, d, &kv) : term_kanto(c, w, j, i, k, d, &kv);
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

/* Fast path set-up: each state's distinct actions; offsets of every LP's
 * stored basis; the closed forms.  Its arrays and sweeps are the most of
 * the set-up (docs/performance.md, "Set-up"), and report to c->rep:
 * MDPM_ERR_NOMEM or MDPM_ERR_INTERRUPTED.  iter: the arrays only
 * iterations use (last K and its iteration), which vi.c releases before
 * the final pass. */
MDPM_CF int term_plan(compiler *c, mdpm_arena *arena, mdpm_arena *iter)
{
    uint32_t N = c->N, maxs = 0, na = c->na;
    size_t ntri = c->nlp; /* this part's LPs */
    int rc = MDPM_OK;
    c->term.nu = mdpm__arena_array(arena, c->n ? c->n : 1, sizeof(uint32_t));
    c->term.ua = mdpm__arena_array(arena, N ? N : 1, sizeof(uint32_t));
    if (!c->term.nu || !c->term.ua)
        return MDPM_ERR_NOMEM;
    for (uint32_t x = 0; x < c->n; x++) {
        uint32_t *u = c->term.ua + (size_t)x * na, k = 0;
        for (uint32_t a = 0; a < na; a++) {
            uint32_t i = x * na + a, s = 0;
            while (s < k && !(term_dist_equal(&c->dist[i], &c->dist[x * na + u[s]]) &&
                              (c->cr == 0 || c->m->r[i] == c->m->r[x * na + u[s]])))
                s++;
            if (s == k)
                u[k++] = a;
        }
        c->term.nu[x] = k;
    }
    /* an LP's cells: lm + ln - 1 <= 2 maxlen - 1; its closed-form slots:
     * max(lm, ln) <= maxlen, or 5 */
    uint64_t most = 2 * (uint64_t)c->maxlen + 5;
    if (offs_alloc(&c->term.basis_off, arena, ntri + 1, most))
        return MDPM_ERR_NOMEM;
    c->term.basis_ok = mdpm__setup_array(c->rep, arena, ntri ? ntri : 1, 1, &rc);
    c->term.lpclass = mdpm__setup_array(c->rep, arena, ntri ? ntri : 1, 1, &rc);
    c->term.klast = mdpm__setup_array(c->rep, iter, ntri ? ntri : 1, sizeof(double), &rc);
    c->term.kiter = mdpm__setup_array(c->rep, iter, ntri ? ntri : 1, sizeof(uint32_t), &rc);
    if (rc)
        return rc;
    worker *w = &c->w[0];
    uint64_t cells = 0, ncf = 0, ntp = 0;
    size_t k = 0;
    for (uint32_t i = c->x0 * na; i < c->x1 * na; i++) {
        if ((rc = mdpm__report_work(c->rep, 16 * (uint64_t)(N - i))))
            return rc;
        for (uint32_t j = i + 1; j < N; j++, k++) {
            offs_set(&c->term.basis_off, k, cells);
            uint32_t lm, ln;
            c->term.lpclass[k] = LP_ZERO;
            if (term_dist_equal(&c->dist[i], &c->dist[j]))
                continue;
            c->term.lpclass[k] = LP_POINTS;
            if (c->dist[i].len == 1 && c->dist[j].len == 1)
                continue;
            term_reduced(c, &c->dist[i], &c->dist[j], w, &lm, &ln);
            int tp = lm > 1 && ln > 1 && !(lm == 2 && ln == 2);
            c->term.lpclass[k] = tp                   ? LP_TRANSPORT
                                 : lm == 0 || ln == 0 ? LP_ZERO /* equal up to rounding */
                                 : lm == 2 && ln == 2 ? LP_CLOSED2
                                                      : LP_CLOSED;
            if (!tp)
                ncf += term_closed_form(c, w, lm, ln, k, 0);
            if (tp) {
                ntp++;
                cells += lm + ln - 1;
                if (lm > maxs)
                    maxs = lm;
                if (ln > maxs)
                    maxs = ln;
            }
        }
    }
    offs_set(&c->term.basis_off, ntri, cells);
    /* single-thread seconds of a cold pass over every LP, roughly, for
     * pass_run() */
    c->term.pass_work = TERM_TP_SECONDS * (double)ntp + TERM_CF_SECONDS * (double)(ntri - ntp);
    c->term.cell_bytes = mdpm__cell_bytes(maxs);
    c->term.basis = mdpm__setup_array(c->rep, arena, cells ? cells : 1, c->term.cell_bytes, &rc);
    if (rc)
        return rc;
    /* closed forms: cost indices and weights, written in a second sweep */
    if (ncf == 0)
        return MDPM_OK; /* none (only point masses): no LP_CLOSED to look up */
    if (offs_alloc(&c->term.cf_off, arena, ntri + 1, most))
        return MDPM_ERR_NOMEM;
    c->term.cf_idx = mdpm__setup_array(c->rep, arena, ncf, sizeof(uint32_t), &rc);
    c->term.cf_w = mdpm__setup_array(c->rep, arena, ncf, sizeof(double), &rc);
    if (rc)
        return rc;
    uint64_t at = 0;
    k = 0;
    for (uint32_t i = c->x0 * na; i < c->x1 * na; i++) {
        if ((rc = mdpm__report_work(c->rep, 16 * (uint64_t)(N - i))))
            return rc;
        for (uint32_t j = i + 1; j < N; j++, k++) {
            offs_set(&c->term.cf_off, k, at);
            if (c->term.lpclass[k] == LP_CLOSED || c->term.lpclass[k] == LP_CLOSED2) {
                uint32_t lm, ln;
                term_reduced(c, &c->dist[i], &c->dist[j], w, &lm, &ln);
                at += term_closed_form(c, w, lm, ln, k, 1);
            }
        }
    }
    offs_set(&c->term.cf_off, ntri, at);
    return MDPM_OK;
}
