/* SPDX-License-Identifier: MIT */
/*
 * pi_rows.c -- one row of each of the solver's jobs: rows_*.
 *
 * A Bellman pass row picks the next policy (each state pair's entry and,
 * per LP, the transport basis the simplex ends in); the policy's operator
 * recomputes each coupling from that basis (or reads the stored matrix);
 * the final pass fills D.  Every value is a function of its own LP's stored
 * basis and of the shared iterate F, so the rows can run on any thread.
 */
#include "metric/pi/pi_int.h"

/* K_F between pairs i < j (LP k): the simplex from the LP's kept basis. */
static int rows_lp_value(pi_c *c, pw *w, uint32_t i, uint32_t j, size_t k, const double *F,
                         double *out)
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
            w->cells[e] = mdpm__cell_get(c->cell_bytes, st, e);
    int rc = mdpm__tp_solve(&w->tp, lm, ln, w->wa, w->wb, w->cells, warm, out, &piv);
    if (rc) {
        w->rc = rc;
        w->err_i = i, w->err_j = j;
        return rc;
    }
    w->solved++;
    w->warm += warm && piv == 0;
    for (uint32_t e = 0; e < ncell; e++)
        mdpm__cell_put(c->cell_bytes, st, e, w->cells[e]);
    c->bok[k] = 1;
    if (*out < 0)
        *out = 0;
    return MDPM_OK;
}

/* sum coupling(u,v) F(u,v) for the coupling LP k holds (its basis's flows,
 * recomputed: the basis is stored parents first, so one forward sweep finds
 * each edge's child and one backward sweep its flow). */
static double rows_lp_apply(const pi_c *c, pw *w, uint32_t i, uint32_t j, size_t k, const double *F,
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
        mdpm_tp_cell cell = mdpm__cell_get(c->cell_bytes, st, e);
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
static void rows_pass(pi_c *c, pw *w, uint32_t x)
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
                    if (rows_lp_value(c, w, i, j, mdpm_tri_index(c->N, i, j), c->F, &kv))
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
static void rows_apply(pi_c *c, pw *w, uint32_t x)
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
                rows_lp_apply(c, w, i, j, mdpm_tri_index(c->N, i, j), c->F, si, sw);
            continue;
        }
        if (c->product) { /* gamma = 1, the first policy: p x q (prepass_undiscounted_ok()) */
            const mdpm_dist *p = &c->dist[i], *q = &c->dist[j];
            for (uint32_t s = 0; s < p->len; s++) {
                const double *row = c->F + (size_t)p->idx[s] * n;
                double z = 0;
                for (uint32_t t = 0; t < q->len; t++)
                    z += q->w[t] * row[q->idx[t]];
                mv += p->w[s] * z;
            }
        } else if (c->cp_idx) { /* the terms and order of rows_lp_apply(): the same bits */
            const uint32_t *si = c->cp_idx + sp * c->slot;
            const double *sw = c->cp_w + sp * c->slot;
            for (uint32_t t = 0; t < c->slot; t++)
                mv += sw[t] * c->F[si[t]];
        } else if (c->gamma > 0) {
            mv = rows_lp_apply(c, w, i, j, mdpm_tri_index(c->N, i, j), c->F, NULL, NULL);
        }
        if (c->job == JOB_AV)
            c->vout[sp] = c->vin[sp] - c->gamma * mv;
        else
            c->vout[sp] = entry_cost(c, i, j, c->d0[sp]) + c->gamma * mv - c->vin[sp];
    }
}

/* Rows x of F from the triangle v: the upper part in place, the lower one
 * through tiles (a column write per element would miss the cache each time). */
static void rows_scatter(pi_c *c, uint32_t band)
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

static void rows_final(pi_c *c, pw *w, uint32_t i)
{
    uint32_t N = c->N, na = c->na, n = c->n, x = i / na;
    double *row = c->vout + (i + 1 < N ? mdpm_tri_index(N, i, i + 1) : 0);
    for (uint32_t j = i + 1; j < N; j++) {
        uint32_t y = j / na;
        double d0 = x == y ? 0 : c->d0[sp_index(n, x, y)], v = entry_cost(c, i, j, d0), kv = 0;
        if (c->gamma > 0) {
            if (rows_lp_value(c, w, i, j, mdpm_tri_index(N, i, j), c->F, &kv))
                return;
            v += c->gamma * kv;
        }
        row[j - i - 1] = v;
    }
}

