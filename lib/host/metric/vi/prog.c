/* SPDX-License-Identifier: MIT */
/*
 * prog.c -- the program store and its single-thread passes: store_*.
 *
 * A single-thread pass spends most of its time on the
 * bookkeeping around a few closed forms per pair: the kind of each
 * candidate, line masks of varying length, lookups through the LP index.
 * pstore_build() writes every state pair whose deltas are all closed forms as
 * a record of uniform 2x2 programs (pstore_uniform()), grouped by shape (anchored:
 * candidates and lines; unanchored: rows and columns), so that pstore_pass()
 * reads memory in order.  The pass that anchors the unanchored pairs writes
 * their anchored records over them (pstore_anchor(); those stay in pair
 * order, which measured the same).  Anchored records narrow themselves
 * (pstore_narrow()); a record goes stale when its anchor changes
 * (anc_row() took the pair: its record had run out of slack), and the
 * store is rebuilt once one record in PROG_STALE is stale.
 * Only single-thread passes use it; results are the same either way, to
 * the bit, so the thread count still does not change them.
 */
#include "metric/vi/vi_int.h"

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
    double cum, h;      /* anchored: as anc_cum and anc_h (pstore_narrow()) */
    double lim;         /* anchored: it holds while cum[iter-1] <= lim (pstore_stamp()) */
} prec;
/* One program: term_closed2()'s cost indices and weights. */
typedef struct prog {
    uint32_t ix[4];
    double w[5];
} prog;
/* A program of an anchored record: its lines are runs of these, one after
 * the other, and x marks where each ends (+inf at a run's last program,
 * else -inf), so that the max of mins is one loop with no branch
 * (pstore_run_max_min()); 64 bytes.  A candidate on two lines is in both runs. */
typedef struct rprog {
    prog p;
    double x;
} rprog;
/* Unanchored records are followed by their mx*my programs, row by row;
 * anchored ones by their runs, in line order. */

/* Stamp anchored record r as taken at cumulative change cum with slack H:
 * lim is a cumulative change up to which anc_row()'s test holds,
 * gamma (cum[k-1] - cum) plus its rounding allowance <= H.  That test is
 * nondecreasing in cum[k-1] (every operation in it is), so checking it at
 * lim checks it below; lim errs low, which only hands a pair to
 * anc_row() a little early. */
static void pstore_stamp(prec *r, double cum, double H, double g)
{
    double x = cum + (H - 1e-15 - 1e-12) / (g * (1 + 2e-12)) * (1 - 1e-12);
    r->cum = cum, r->h = H, r->lim = -INFINITY;
    for (int i = 0; i < 4 && x >= cum; i++, x = cum + (x - cum) * (1 - 1e-9)) {
        double moved = g * (x - cum);
        moved += 1e-12 * (moved + 1) + 1e-15; /* as anc_row() */
        if (moved <= H) {
            r->lim = x;
            return;
        }
    }
}

static size_t pstore_rec_size(uint32_t ne, int anchored)
{
    return sizeof(prec) + (anchored ? sizeof(rprog) : sizeof(prog)) * (size_t)ne;
}

/* The programs of runs copied from these lines, one run per line. */
static uint32_t pstore_lines_bits(const uint32_t *lines, uint32_t nl)
{
    uint32_t ne = 0;
    for (uint32_t l = 0; l < nl; l++)
        ne += bit_count(lines[l]);
    return ne;
}

/* Mark the ends of the runs of programs p, copied one after the other from
 * these lines (one run per line, as long as the line has bits; nl > 0). */
static void pstore_mark_runs(rprog *p, const uint32_t *lines, uint32_t nl)
{
    for (uint32_t l = 0; l < nl; l++)
        for (uint32_t k = bit_count(lines[l]); k; k--, p++)
            p->x = k == 1 ? INFINITY : -INFINITY;
}

/* LP t (pairs i < j) as a 2x2 form for term_closed2(), which then computes what
 * term_closed_value() does, to the bit: the unused weights are zero and add
 * exact zeros (LP_POINTS: 1 * c12; LP_CLOSED, one or two terms: w c12 + w'
 * c21; LP_ZERO: 0). */
static inline void pstore_uniform(const compiler *c, size_t t, uint32_t i, uint32_t j, uint32_t *ix, double *w)
{
    uint32_t a = 0, b = 0;
    if (c->term.lpclass[t] == LP_CLOSED2) {
        uint64_t at = offs_at(&c->term.cf_off, t);
        memcpy(ix, c->term.cf_idx + at, 4 * sizeof *ix);
        memcpy(w, c->term.cf_w + at, 5 * sizeof *w);
        return;
    }
    memset(w, 0, 5 * sizeof *w);
    switch (c->term.lpclass[t]) {
    case LP_POINTS:
        a = b = c->dist[i].idx[0] * c->n + c->dist[j].idx[0];
        w[2] = 1;
        break;
    case LP_CLOSED: {
        uint64_t at = offs_at(&c->term.cf_off, t);
        const uint32_t *ci = c->term.cf_idx + at;
        const double *cw = c->term.cf_w + at;
        a = b = ci[0];
        w[2] = cw[0];
        if (offs_at(&c->term.cf_off, t + 1) - at == 2)
            b = ci[1], w[3] = cw[1];
        break;
    }
    default: /* LP_ZERO */
        break;
    }
    ix[0] = a, ix[1] = a, ix[2] = b, ix[3] = a;
}

/* The shape key of state pair sp in the store (0: not in it). */
static unsigned pstore_key(compiler *c, size_t sp, uint32_t x, uint32_t y, int dense)
{
    if (c->anc.n[sp] == ANC_NONE)
        return dense && c->pstore.dense[sp] ? KEY_DENSE + (c->term.nu[x] - 1) * 64 + (c->term.nu[y] - 1) : 0;
    /* a p_dense pair's candidates are closed forms of at most 2 terms: its
     * anchor need not be compiled for the store */
    if (!c->pstore.dense[sp]) {
        if (c->anc.cf[sp] == ANC_CF_RAW)
            anc_compile(c, sp, x, y);
        const uint8_t *ks = c->anc.ks + sp * 8;
        if (c->anc.cf[sp] != ANC_CF_CLOSED || ks[AK_CN] != ks[AK_TP])
            return 0; /* a transport LP, or a closed form of more terms */
    }
    uint32_t ne = pstore_lines_bits(c->anc.l + sp * c->anc.lines, c->anc.nl[sp]);
    if (ne > ANC_CAP)
        return 0; /* runs too long for pstore_narrow() */
    return 1 + (ne - 1) * 16u + (c->anc.nl[sp] - 1);
}

static size_t pstore_key_size(unsigned key)
{
    if (key >= KEY_DENSE)
        return pstore_rec_size(((key - KEY_DENSE) / 64 + 1) * ((key - KEY_DENSE) % 64 + 1), 0);
    return pstore_rec_size((key - 1) / 16 + 1, 1);
}

static void pstore_write(const compiler *c, size_t sp, uint32_t x, uint32_t y, unsigned key, uint8_t *at)
{
    uint32_t n = c->n, na = c->na;
    prec *r = (prec *)at;
    r->sp = (uint32_t)sp;
    r->at = x * n + y;
    r->size = (uint32_t)pstore_key_size(key);
    r->base = c->cg * c->d0[(size_t)x * n + y];
    if (key >= KEY_DENSE) {
        uint32_t mx = c->term.nu[x], my = c->term.nu[y];
        const uint32_t *ax = c->term.ua + (size_t)x * na, *ay = c->term.ua + (size_t)y * na;
        r->ne = (uint16_t)(mx * my), r->nl = 0, r->mx = (uint8_t)mx, r->my = (uint8_t)my;
        prog *pg = (prog *)(r + 1);
        for (uint32_t s = 0; s < mx; s++)
            for (uint32_t t = 0; t < my; t++, pg++) {
                uint32_t i = x * na + ax[s], j = y * na + ay[t];
                pstore_uniform(c, lp_at(c, i, j), i, j, pg->ix, pg->w);
            }
        return;
    }
    uint32_t nl = c->anc.nl[sp], ne = 0;
    const uint16_t *cand = c->anc.e + sp * c->anc.cap;
    const uint32_t *al = c->anc.l + sp * c->anc.lines;
    rprog *p = (rprog *)(r + 1);
    r->nl = (uint8_t)nl, r->mx = r->my = 0;
    pstore_stamp(r, c->anc.cum[sp], c->anc.h[sp], c->gamma);
    for (uint32_t l = 0; l < nl; l++)
        for (uint32_t mask = al[l]; mask; mask &= mask - 1, ne++) {
            uint32_t q = low_bit(mask), i = x * na + (cand[q] >> 8), j = y * na + (cand[q] & 0xFF);
            pstore_uniform(c, lp_at(c, i, j), i, j, p[ne].p.ix, p[ne].p.w);
        }
    r->ne = (uint16_t)ne;
    pstore_mark_runs(p, al, nl);
}

/* Rebuild the store from the present anchors (and, until anchors go on,
 * the unanchored pairs in full, when they fit p_limit).  Without the memory
 * the store stays empty: slower, not wrong. */
static void pstore_build(compiler *c)
{
    uint32_t n = c->n, *cnt = c->pstore.count;
    size_t sp, dense_bytes = 0, sparse_bytes = 0;
    memset(cnt, 0, PROG_KEYS * sizeof *cnt);
    c->pstore.built = 1;
    c->pstore.stale = 0;
    c->pstore.len = 0;
    c->pstore.sparse = 0;
    sp = 0;
    for (uint32_t x = c->x0; x < c->x1; x++)
        for (uint32_t y = x + 1; y < n; y++, sp++) {
            unsigned k = pstore_key(c, sp, x, y, !c->pstore.anc_go);
            if (k)
                cnt[k]++, *(k >= KEY_DENSE ? &dense_bytes : &sparse_bytes) += pstore_key_size(k);
        }
    c->pstore.dense_in = dense_bytes > 0 && dense_bytes + sparse_bytes <= c->pstore.limit;
    size_t need = sparse_bytes + (c->pstore.dense_in ? dense_bytes : 0);
    if (need == 0 || need > UINT32_MAX)
        return;
    if (need > c->pstore.cap) {
        mdpm__free(c->ctx, c->pstore.buf, c->pstore.cap);
        c->pstore.cap = 0;
        c->pstore.buf = mdpm__alloc(c->ctx, need + need / 4);
        if (!c->pstore.buf)
            return;
        c->pstore.cap = need + need / 4;
    }
    /* counts become each shape's offset */
    uint32_t at = 0;
    for (unsigned k = 1; k < PROG_KEYS; k++) {
        uint32_t m = k >= KEY_DENSE && !c->pstore.dense_in ? 0 : cnt[k];
        cnt[k] = at;
        if (m)
            at += m * (uint32_t)pstore_key_size(k);
    }
    sp = 0;
    for (uint32_t x = c->x0; x < c->x1; x++)
        for (uint32_t y = x + 1; y < n; y++, sp++) {
            unsigned k = pstore_key(c, sp, x, y, c->pstore.dense_in);
            if (!k)
                continue;
            pstore_write(c, sp, x, y, k, c->pstore.buf + cnt[k]);
            cnt[k] += (uint32_t)pstore_key_size(k);
            c->pstore.sparse += k < KEY_DENSE;
        }
    c->pstore.len = need;
}

/* An unanchored record's max-min: the arithmetic of anc_full(), to
 * the bit.  The max-min is taken over the Kantorovich terms K and mapped to
 * base + gamma K once: x -> fl(base + fl(g x)) is nondecreasing (g > 0), so
 * it commutes with min and max exactly. */
static inline double pstore_eval(const prec *r, const double *d, double g)
{
    const prog *pg = (const prog *)(r + 1);
    uint32_t mx = r->mx, my = r->my;
    double best = -INFINITY, col[64];
    /* anc_max_min() as the entries come: rows and columns at once */
    for (uint32_t t = 0; t < my; t++)
        col[t] = INFINITY;
    for (uint32_t s = 0; s < mx; s++) {
        double m = INFINITY;
        for (uint32_t t = 0; t < my; t++, pg++) {
            double v = term_closed2_raw(pg->ix, pg->w, d); /* clamped below */
            m = dmin(m, v);
            col[t] = dmin(col[t], v);
        }
        best = dmax(best, m);
    }
    for (uint32_t t = 0; t < my; t++)
        best = dmax(best, col[t]);
    return r->base + g * dmax(0.0, best);
}

/* pstore_eval() with its terms K in lo and their line minima in lk (rows,
 * then columns), for anc_sample() and pstore_anchor(). */
static double pstore_eval_lines(const prec *r, const double *d, double g, double *lo, double *lk)
{
    const prog *pg = (const prog *)(r + 1);
    uint32_t mx = r->mx, my = r->my;
    double best = -INFINITY, *col = lk + mx;
    for (uint32_t t = 0; t < my; t++)
        col[t] = INFINITY;
    for (uint32_t s = 0; s < mx; s++) {
        double m = INFINITY;
        for (uint32_t t = 0; t < my; t++, pg++) {
            double v = term_closed2(pg->ix, pg->w, d);
            *lo++ = v;
            m = dmin(m, v);
            col[t] = dmin(col[t], v);
        }
        lk[s] = m;
        best = dmax(best, m);
    }
    for (uint32_t t = 0; t < my; t++)
        best = dmax(best, col[t]);
    return r->base + g * best; /* clamped terms: as pstore_eval() */
}

/* The max over an anchored record's runs of their minima of K, as
 * anc_eval_closed() takes it over lines (same values, so the same bits: min
 * and max are exact; the clamp of term_closed2() once, at the end).  At a run's
 * end (x = +inf) best sees its minimum, min(m, x) = m, and m starts afresh,
 * max(m, x) = +inf; elsewhere (x = -inf) best sees -inf and m carries on
 * (values are finite). */
static inline double pstore_run_max_min(const rprog *p, uint32_t ne, const double *d)
{
    double m = INFINITY, best = -INFINITY;
    for (; ne; ne--, p++) {
        m = dmin(m, term_closed2_raw(p->p.ix, p->p.w, d));
        best = dmax(best, dmin(m, p->x));
        m = dmax(m, p->x);
    }
    return dmax(0.0, best);
}

/* pstore_run_max_min(), and the least and greatest K of the record in lo and hi. */
static inline double pstore_run_span(const rprog *p, uint32_t ne, const double *d, double *lo, double *hi)
{
    double m = INFINITY, best = -INFINITY, a = INFINITY, b = -INFINITY;
    for (; ne; ne--, p++) {
        double v = term_closed2_raw(p->p.ix, p->p.w, d);
        a = dmin(a, v);
        b = dmax(b, v);
        m = dmin(m, v);
        best = dmax(best, dmin(m, p->x));
        m = dmax(m, p->x);
    }
    *lo = dmax(0.0, a), *hi = dmax(0.0, b);
    return dmax(0.0, best);
}

/* Anchor unanchored record r's pair from its deltas lo (lk: the line
 * minima of its terms K) as anc_full() would (anc_take(), to the bit),
 * and write its anchored record at dst when it fits in room bytes (dst may
 * be r itself: r is read first).  Returns the bytes written; 0 leaves the
 * pair to anc_row() and the next pstore_build(). */
static size_t pstore_anchor(compiler *c, worker *w, const prec *r, const double *lo, const double *lk, uint8_t *dst,
                           size_t room)
{
    uint32_t na = c->na, n = c->n, x = r->at / n, y = r->at % n, mx = r->mx, my = r->my, sp = r->sp;
    uint32_t at = r->at, E = mx * my;
    const uint32_t *ax = c->term.ua + (size_t)x * na, *ay = c->term.ua + (size_t)y * na;
    double lmin[2 * 64], B = -INFINITY, base = r->base, g = c->gamma;
    /* a line's least delta is its least K mapped (monotone: the same bits) */
    for (uint32_t l = 0; l < mx + my; l++) {
        lmin[l] = base + g * lk[l];
        B = dmax(B, lmin[l]);
    }
    uint8_t *pos = w->mark; /* each entry's position among the candidates */
    for (uint32_t s = 0; s < mx; s++)
        for (uint32_t t = 0; t < my; t++)
            w->code[s * my + t] = ax[s] * na + ay[t];
    if (!anc_lines(c, pos, sp, mx, my, w->code, lo, lmin, lmin, B))
        return 0;
    /* the record: pstore_write()'s, its programs taken from r's */
    uint32_t nl = c->anc.nl[sp], ent[ANC_CAP];
    const uint32_t *al = c->anc.l + sp * c->anc.lines;
    uint32_t ne = pstore_lines_bits(al, nl);
    size_t size = pstore_rec_size(ne, 1);
    if (ne > ANC_CAP || size > room) {
        w->stale++; /* anchored, not in the store */
        return 0;
    }
    for (uint32_t e = 0; e < E; e++)
        if (pos[e] != 0xFF)
            ent[pos[e]] = e;
    rprog tmp[ANC_CAP];
    const prog *pg = (const prog *)(r + 1);
    double cum = c->anc.cum[sp], h = c->anc.h[sp];
    for (uint32_t l = 0, k = 0; l < nl; l++)
        for (uint32_t mask = al[l]; mask; mask &= mask - 1)
            tmp[k++].p = pg[ent[low_bit(mask)]];
    prec *a = (prec *)dst;
    a->sp = sp, a->at = at;
    a->size = (uint32_t)size;
    a->ne = (uint16_t)ne, a->nl = (uint8_t)nl, a->mx = a->my = 0;
    a->base = base;
    pstore_stamp(a, cum, h, g);
    memcpy(a + 1, tmp, ne * sizeof *tmp);
    pstore_mark_runs((rprog *)(a + 1), al, nl);
    return size;
}

/* Narrow anchored record r in place to slack H2, from cost d (cum: the
 * cumulative change it is taken at), by anc_narrow()'s rule (the
 * argument is there).  Only the record narrows: its anchor keeps the wider
 * candidates, still valid, for anc_row(), checkpoints and the next
 * pstore_build(). */
static void pstore_narrow(prec *r, const double *d, double g, double H2, double cum)
{
    uint32_t ne = r->ne, nl = 0, ne2 = 0, lines[ANC_LINES] = {0}, keep[ANC_LINES], kept;
    rprog *p = (rprog *)(r + 1), tmp[ANC_CAP];
    double v[ANC_CAP], B;
    for (uint32_t q = 0; q < ne; q++) {
        lines[nl] |= UINT32_C(1) << q;
        nl += p[q].x > 0; /* a run's end */
        v[q] = r->base + g * term_closed2(p[q].p.ix, p[q].p.w, d); /* as anc_full_closed() */
    }
    memcpy(tmp, p, ne * sizeof *p);
    uint32_t nl2 = anc_narrow_lines(lines, nl, v, v, H2, keep, &kept, &B);
    /* still runs, but in anc_narrow_lines()' order */
    for (uint32_t l = 0; l < nl2; l++)
        for (uint32_t m = keep[l]; m; m &= m - 1)
            p[ne2++] = tmp[low_bit(m)];
    pstore_mark_runs(p, keep, nl2);
    r->ne = (uint16_t)ne2, r->nl = (uint8_t)nl2;
    pstore_stamp(r, cum, H2, g);
}

/* pstore_pass() on unanchored record r, which ends at off, when it is
 * sampled or anchored (anc_slack > 0): its max-min, sampled for PROG_GO or,
 * in the pass that anchors them, anchored and
 * written at *wp (anchored in place: the records shrink, so what is written
 * stays behind what is still to be read).  Out of line: pstore_pass()'s loop
 * over anchored records keeps its registers. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static double pstore_dense(compiler *c, worker *w, prec *r, size_t off, size_t *wp)
{
    const double g = c->gamma;
    double lk[2 * 64]; /* line minima of K */
    double h = pstore_eval_lines(r, c->d, g, w->lo, lk);
    for (uint32_t e = 0; e < r->ne; e++)
        w->lo[e] = r->base + g * w->lo[e]; /* as anc_full_closed() */
    if (c->pstore.go != STORE_GO_NOW) {
        anc_sample(c, w, r->sp, w->lo, r->mx, r->my);
        return h;
    }
    if (*wp == SIZE_MAX)
        *wp = off - r->size;
    *wp += pstore_anchor(c, w, r, w->lo, lk, c->pstore.buf + *wp, off - *wp);
    return h;
}

/* A single-thread pass over the store: every unanchored record, and every
 * anchored one whose anchor holds (the others are left to anc_row()),
 * narrowed when it is due; 1 if that was every state pair. */
static int pstore_pass(compiler *c, worker *w)
{
    const double *d = c->d, g = c->gamma;
    double *dn = c->dn, change = w->change;
    double cumk = c->cum[c->iter - 1], slack = c->anc_slack, narrow_at = ANC_NARROW * slack;
    uint32_t it = c->iter, na2 = c->na * c->na;
    uint64_t anchored = 0, terms = 0, pairs = 0;
    int go = c->pstore.go == STORE_GO_NOW;
    size_t wp = SIZE_MAX; /* go: where the next anchored record goes */
    for (size_t off = 0; off < c->pstore.len;) {
        prec *r = (prec *)(c->pstore.buf + off);
        uint32_t sp = r->sp, at = r->at; /* (r may be overwritten: pstore_dense()) */
        double h;
        off += r->size;
        if (!r->mx) {
            if (!(cumk <= r->lim))
                continue; /* anc_row(): from the anchor, or anchored afresh */
            anchored++;
            terms += r->ne;
            const rprog *p = (const rprog *)(r + 1);
            double H = r->h;
            /* the slack it was taken with is far more than is left to move */
            if (narrow_at <= H && slack > 0) {
                double moved = g * (cumk - r->cum);
                moved += 1e-12 * (moved + 1) + 1e-15; /* as anc_row() */
                double H2 = dmin(slack, H - moved), lo, hi;
                h = r->base + g * pstore_run_span(p, r->ne, d, &lo, &hi);
                /* Nothing to drop when every candidate lies below the
                 * lowest line's limit (anc_line_lim() grows with the line
                 * minimum, so every line and candidate passes
                 * anc_narrow_lines()' tests): a new stamp is all.  Three
                 * narrowings in four on the clusters. */
                if (!(H2 > 0))
                    ;
                else if (r->base + g * hi < anc_line_lim(r->base + g * lo, H2))
                    pstore_stamp(r, cumk, H2, g);
                else
                    pstore_narrow(r, d, g, H2, cumk);
            } else {
                h = r->base + g * pstore_run_max_min(p, r->ne, d);
            }
        } else {
            terms += r->ne;
            if (go || (slack > 0 && (sp + c->sp0) % PROG_SAMPLE == 0))
                h = pstore_dense(c, w, r, off, &wp);
            else
                h = pstore_eval(r, d, g);
        }
        pairs++;
        c->pstore.done[sp] = it;
        dn[at] = h;
        change = dmax(change, fabs(h - d[at]));
    }
    if (go && wp != SIZE_MAX) { /* the unanchored records are gone */
        c->pstore.len = wp;
        c->pstore.dense_in = 0;
        c->pstore.sparse = 0;
        for (size_t off = 0; off < c->pstore.len; off += ((const prec *)(c->pstore.buf + off))->size)
            c->pstore.sparse++;
    }
    w->change = change;
    w->anchored += anchored;
    w->skipped += terms;
    w->bounded += pairs * na2 - terms;
    return pairs == c->nsp;
}

/* The store's arrays, for models with closed-form state pairs and no
 * rewards in delta (else nothing: the store is not used): MDPM_ERR_NOMEM,
 * or MDPM_ERR_INTERRUPTED when c->rep cancels. */
MDPM_CF int pstore_plan(compiler *c, mdpm_arena *arena)
{
    size_t ns = anc_pairs(c), sp = 0, ndense = 0;
    uint32_t n = c->n, na = c->na;
    if (ns == 0 || c->cr != 0 || c->gamma == 0)
        return MDPM_OK;
    int rc = MDPM_OK;
    c->pstore.dense = mdpm__setup_array(c->rep, arena, ns, 1, &rc);
    c->pstore.done = mdpm__setup_array(c->rep, arena, ns, sizeof(uint32_t), &rc);
    c->pstore.count = mdpm__setup_array(c->rep, arena, PROG_KEYS, sizeof(uint32_t), &rc);
    if (rc)
        return rc;
    for (uint32_t x = c->x0; x < c->x1; x++) {
        if ((rc = mdpm__report_work(c->rep, 16 * (uint64_t)(n - x) * c->term.nu[x])))
            return rc;
        for (uint32_t y = x + 1; y < n; y++, sp++) {
            int ok = 1;
            for (uint32_t s = 0; ok && s < c->term.nu[x]; s++)
                for (uint32_t t = 0; ok && t < c->term.nu[y]; t++) {
                    uint32_t i = x * na + c->term.ua[(size_t)x * na + s],
                             j = y * na + c->term.ua[(size_t)y * na + t];
                    size_t k = lp_at(c, i, j);
                    uint8_t cls = c->term.lpclass[k];
                    ok = cls != LP_TRANSPORT &&
                         !(cls == LP_CLOSED && offs_at(&c->term.cf_off, k + 1) - offs_at(&c->term.cf_off, k) > 2);
                }
            c->pstore.dense[sp] = (uint8_t)ok;
            ndense += ok;
        }
    }
    if (ndense == 0)
        c->pstore.anc_go = 1;
    c->pstore.limit = PROG_LIMIT * (c->nlp * sizeof(double)) + PROG_LIMIT_EXTRA;
    return MDPM_OK;
}

/* The store's part of a single-thread iteration pass (pass_run()), ahead
 * of the rows: the first pass with anchors on anchors the unanchored
 * records from their own evaluation, in place; else the store is (re)built
 * when it is missing, stale or still holds unanchored records that anchors
 * now want, and then run. */
MDPM_CF pstore_ran pstore_run(compiler *c, worker *w)
{
    pstore_ran r = {0, 0};
    if (c->pstore.dense_in && c->pstore.anc_go && c->pstore.go == STORE_GO_WAIT && c->anc_slack > 0)
        c->pstore.go = STORE_GO_NOW, r.once = 1;
    else if (!c->pstore.built || c->pstore.stale * PROG_STALE > c->pstore.sparse ||
             (c->pstore.dense_in && c->pstore.anc_go))
        pstore_build(c), r.once = 1;
    r.all = pstore_pass(c, w);
    if (c->pstore.go == STORE_GO_NOW)
        c->pstore.go = STORE_GO_DONE;
    return r;
}

/* After an iteration: the workers' samples (anc_sample()) decide whether
 * the dense pairs are anchored from the next iteration on, and the anchors
 * they took or narrowed make the store stale. */
MDPM_CF void pstore_collect(compiler *c, uint64_t *kept, uint64_t *seen)
{
    *kept = *seen = 0;
    for (unsigned t = 0; t < c->threads; t++) {
        *kept += c->w[t].samp_c, *seen += c->w[t].samp_e;
        c->pstore.stale += c->w[t].stale;
        c->w[t].samp_c = c->w[t].samp_e = c->w[t].stale = 0;
    }
}

/* After pstore_collect() (and, for a part, the sums over every part). */
MDPM_CF void pstore_fold(compiler *c, uint64_t kept, uint64_t seen)
{
    if (seen && (double)kept <= PROG_GO * (double)seen)
        c->pstore.anc_go = 1; /* from the next iteration on */
}

/* After a checkpoint restored the anchors: dense pairs that were anchored
 * stay anchored, and the store is rebuilt from the anchors. */
MDPM_CF void pstore_resumed(compiler *c)
{
    for (size_t sp = 0, ns = anc_pairs(c); sp < ns; sp++)
        if (c->pstore.dense && c->pstore.dense[sp] && c->anc.n[sp] != ANC_NONE)
            c->pstore.anc_go = 1;
    c->pstore.built = 0;
}
