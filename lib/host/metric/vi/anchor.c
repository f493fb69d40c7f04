/* SPDX-License-Identifier: MIT */
/*
 * anchor.c -- one iteration's rows of state pairs on the fast path, from
 * bounds and per-state-pair anchors: anc_*.
 *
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
 * settles, anc_narrow() applies the same rule to the candidates alone
 * with a smaller slack (the argument is there).  anc_row() runs a row of
 * state pairs; anc_full() is the full evaluation, anc_eval_closed()
 * and anc_eval_general() the anchored one.
 */
#include "metric/vi/vi_int.h"

/* State pairs with an anchor slot (one spare: never zero-sized); none with
 * one action (the only entry is always solved), more than 64, or closed
 * forms too many for 32-bit offsets (anc_ok). */
MDPM_CF size_t anc_pairs(const compiler *c)
{
    return c->fast && c->anc.ok && c->na >= 2 && c->na <= 64 ? c->nsp + 1 : 0;
}


/* delta of entry (a, b) of state pair (x, y): exact (returns 1 in *exact)
 * or an interval from the LP's last exact value and the drift since. */
static int anc_entry_bounds(compiler *c, worker *w, uint32_t x, uint32_t y, uint32_t a, uint32_t b,
                        double base, double *lo, double *hi, uint8_t *exact)
{
    uint32_t na = c->na, i = x * na + a, j = y * na + b, k = c->iter;
    size_t t = lp_at(c, i, j);
    if (c->cr != 0)
        base += c->cr * fabs(c->m->r[i] - c->m->r[j]);
    if (c->term.lpclass[t] != LP_TRANSPORT || c->gamma == 0) {
        *exact = 1;
        w->skipped++;
        *lo = *hi = base + c->gamma * term_closed_value(c, t, i, j, c->d);
        return MDPM_OK;
    }
    if (c->term.kiter[t] != 0) {
        double kl = c->term.klast[t], drift = c->cum[k - 1] - c->cum[c->term.kiter[t] - 1];
        drift += 1e-12 * (drift + kl) + 1e-15; /* rounding of the sums */
        *lo = base + c->gamma * dmax(0.0, kl - drift);
        *hi = base + c->gamma * (kl + drift);
        *exact = 0;
        return MDPM_OK;
    }
    *exact = 1;
    if (term_delta(c, w, i, j, t, c->d, lo))
        return w->rc;
    *hi = *lo;
    return MDPM_OK;
}

/* One line's part in a state pair's max-min: its minimum, solving entries
 * lazily (the smallest lower bound first) only while the line could still
 * raise *best, which it then raises.  The line's entries are ix[0..k), as
 * indices into lo/hi/ex; each is entry a*na + b = code[ix]. */
static int anc_line_max_min(compiler *c, worker *w, uint32_t x, uint32_t y, const uint32_t *ix, uint32_t k,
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
        if (term_delta(c, w, i, j, lp_at(c, i, j), c->d, &lo[pick]))
            return w->rc;
        hi[pick] = lo[pick];
        ex[pick] = 1;
    }
    *best = dmax(*best, cur);
    return MDPM_OK;
}

/* anc_ks of state pair sp: where each kind's candidates start (they are in
 * order of kind); entry AK_TP + 1 is the count. */
static void anc_kind_starts(compiler *c, size_t sp)
{
    uint8_t *ks = c->anc.ks + sp * 8;
    const uint8_t *kind = c->anc.k + sp * c->anc.cap;
    uint32_t ne = c->anc.n[sp], q = 0;
    for (unsigned k = 0; k <= AK_TP; k++) {
        ks[k] = (uint8_t)q;
        while (q < ne && kind[q] == k)
            q++;
    }
    ks[AK_TP + 1] = (uint8_t)q;
}

/* Line masks over positions: bit q becomes bit pos[q]. */
static void anc_remap_lines(uint32_t *lines, uint32_t nl, const uint8_t *pos)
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
static void anc_insert_line(uint32_t *lines, double *key, uint32_t *nl, uint32_t mask, double k)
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
 * cf_idx/cf_w, or the LP index), so that evaluating it is term_closed_value()
 * without looking anything up; per pair whether every candidate has a
 * closed form. */
MDPM_CF void anc_compile(compiler *c, size_t sp, uint32_t x, uint32_t y)
{
    uint32_t na = c->na, all = 1, ne = c->anc.n[sp];
    uint16_t *cand = c->anc.e + sp * c->anc.cap;
    uint8_t kinds[ANC_CAP], rank[ANC_CAP];
    uint32_t args[ANC_CAP];
    for (uint32_t q = 0; q < ne; q++) {
        uint32_t i = x * na + (cand[q] >> 8), j = y * na + (cand[q] & 0xFF);
        size_t t = lp_at(c, i, j);
        uint8_t cls = c->gamma == 0 ? (uint8_t)LP_ZERO : c->term.lpclass[t], k;
        uint64_t arg = t, nc = 0; /* < 2^32: anc_ok */
        if (cls == LP_CLOSED || cls == LP_CLOSED2)
            nc = offs_at(&c->term.cf_off, t + 1) - offs_at(&c->term.cf_off, t);
        switch (cls) {
        case LP_ZERO:
            k = AK_ZERO;
            break;
        case LP_POINTS:
            k = AK_POINT, arg = (uint64_t)c->dist[i].idx[0] * c->n + c->dist[j].idx[0];
            break;
        case LP_CLOSED2:
            k = AK_2X2, arg = offs_at(&c->term.cf_off, t);
            break;
        case LP_CLOSED:
            k = nc == 1 ? AK_C1 : nc == 2 ? AK_C2 : AK_CN;
            if (nc <= 2)
                arg = offs_at(&c->term.cf_off, t);
            break;
        default:
            k = AK_TP;
        }
        kinds[q] = k, args[q] = (uint32_t)arg;
        all &= k != AK_TP;
    }
    /* in order of kind (stably), the masks remapped: anc_eval_closed()
     * evaluates each kind in a loop of its own */
    uint16_t c0[ANC_CAP];
    memcpy(c0, cand, ne * sizeof *cand);
    uint32_t r = 0;
    for (unsigned k = 0; k <= AK_TP; k++)
        for (uint32_t q = 0; q < ne; q++)
            if (kinds[q] == k) {
                rank[q] = (uint8_t)r;
                cand[r] = c0[q];
                c->anc.k[sp * c->anc.cap + r] = (uint8_t)k;
                c->anc.arg[sp * c->anc.cap + r] = args[q];
                r++;
            }
    anc_remap_lines(c->anc.l + sp * c->anc.lines, c->anc.nl[sp], rank);
    c->anc.cf[sp] = all ? ANC_CF_CLOSED : ANC_CF_OPEN;
    anc_kind_starts(c, sp);
}


/* anc_narrow()'s rule on lines (bit masks over positions whose deltas
 * lie in lo..hi) for slack H2: the kept lines into out, highest lower bound
 * first, their count returned; the union of their masks in *kept and the
 * largest line minimum of lo in *Bout. */
MDPM_CF uint32_t anc_narrow_lines(const uint32_t *lines, uint32_t nl, const double *lo, const double *hi,
                                  double H2, uint32_t *out, uint32_t *kept, double *Bout)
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
        double lim = anc_line_lim(umin[l], H2);
        if (lim <= B)
            continue;
        uint32_t mask = 0;
        for (uint32_t old = lines[l]; old; old &= old - 1) {
            unsigned q = low_bit(old);
            if (lo[q] < lim)
                mask |= UINT32_C(1) << q;
        }
        *kept |= mask;
        anc_insert_line(out, okey, &nl2, mask, key[l]);
    }
    *Bout = B;
    return nl2;
}

/*
 * Narrow the anchor of state pair sp from its own candidates, evaluated now
 * (lo/hi per candidate), to slack H2 <= H - moved (H: its slack, moved: how
 * far the deltas have moved since it was taken).  This is anc_try()'s
 * rule applied to the candidates alone, and it is enough: an entry left out
 * of the anchor had lo >= u_L + 2H then, so now it is above u_L + 2H -
 * 2 moved >= u_L + 2 H2 for the line's present least upper bound u_L; a
 * line left out had u_L + 2H <= B then, so now u_L + 2 H2 <= B.  The
 * anchor's candidates shrink as d converges without evaluating the pair in
 * full again (on the clusters, from about 11 candidates per pair to 4).
 */
static void anc_narrow(compiler *c, size_t sp, const double *lo, const double *hi, double H2)
{
    uint32_t ne = c->anc.n[sp], nl = c->anc.nl[sp], ne2 = 0, all = 1;
    uint16_t *cand = c->anc.e + sp * c->anc.cap;
    uint32_t *lines = c->anc.l + sp * c->anc.lines;
    uint32_t *arg = c->anc.arg + sp * c->anc.cap;
    uint8_t *kind = c->anc.k + sp * c->anc.cap, pos[ANC_CAP];
    uint32_t out[ANC_LINES], kept;
    double B;
    /* the kept lines (masks over the old positions) and candidates */
    uint32_t nl2 = anc_narrow_lines(lines, nl, lo, hi, H2, out, &kept, &B);
    /* candidates keep their order (anc_compile() sorted them by kind), so
     * they compact in place */
    memset(pos, 0xFF, sizeof pos);
    for (uint32_t q = 0; q < ne; q++)
        if (kept >> q & 1) {
            pos[q] = (uint8_t)ne2;
            cand[ne2] = cand[q], arg[ne2] = arg[q], kind[ne2] = kind[q];
            all &= kind[q] != AK_TP;
            ne2++;
        }
    anc_remap_lines(out, nl2, pos);
    memcpy(lines, out, nl2 * sizeof *lines);
    c->anc.n[sp] = (uint8_t)ne2;
    c->anc.nl[sp] = (uint8_t)nl2;
    c->anc.cum[sp] = c->cum[c->iter - 1];
    c->anc.h[sp] = H2;
    c->anc.cf[sp] = all ? ANC_CF_CLOSED : ANC_CF_OPEN;
    anc_kind_starts(c, sp);
}

/* max over the lines (bit masks over the candidates) of their minimum. */
static inline double anc_lines_max_min(const uint32_t *lines, uint32_t nl, const double *lo)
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
 * closed form, without rewards (c_r = 0; else anc_eval_general()): the
 * max-min directly, each kind of candidate in a loop of its own (the
 * arithmetic of term_closed_value(), to the bit).  lo gets the candidates'
 * deltas.  (Cutting a line short once it cannot raise the maximum evaluated
 * 13 of 15.5 candidates on the clusters and cost more than it saved: its
 * lines are short.) */
static inline double anc_eval_closed(const compiler *c, const akern *K, size_t sp, uint32_t nl, double base,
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
        lo[q] = base + g * term_closed2(ci + arg[q], cw + arg[q], d);
    for (; q < ks[AK_CN + 1]; q++)
        lo[q] = base + g * term_closed_value(c, (size_t)arg[q], 0, 0, d);
    return anc_lines_max_min(lines, nl, lo);
}

/* The anchored evaluation of state pair sp with transport LPs among the
 * candidates: intervals, and the lines' minima solved lazily. */
static int anc_eval_general(compiler *c, worker *w, uint32_t x, uint32_t y, size_t sp, double base,
                            double *lo, double *hi, double *out)
{
    uint32_t na = c->na, ne = c->anc.n[sp], nl = c->anc.nl[sp];
    const uint16_t *cand = c->anc.e + sp * c->anc.cap;
    const uint32_t *lines = c->anc.l + sp * c->anc.lines;
    uint8_t ex[ANC_CAP];
    double best = -INFINITY;
    for (uint32_t q = 0; q < ne; q++)
        if (anc_entry_bounds(c, w, x, y, cand[q] >> 8, cand[q] & 0xFF, base, &lo[q], &hi[q], &ex[q]))
            return w->rc;
    uint32_t code[ANC_CAP], ix[ANC_CAP];
    for (uint32_t q = 0; q < ne; q++)
        code[q] = (cand[q] >> 8) * na + (cand[q] & 0xFF);
    for (uint32_t l = 0; l < nl; l++) {
        uint32_t k = 0;
        for (uint32_t mask = lines[l]; mask; mask &= mask - 1)
            ix[k++] = low_bit(mask);
        if (anc_line_max_min(c, w, x, y, ix, k, code, lo, hi, ex, &best))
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
 * least lo and hi; 0 if they do not fit.  pos (mx*my) gets each entry's
 * position among the candidates, 0xFF for none. */
static int anc_try(compiler *c, uint8_t *pos, size_t sp, uint32_t mx, uint32_t my, const uint32_t *code,
                   const double *lo, const double *lmin, const double *umin, double B, double H)
{
    uint32_t na = c->na, ne = 0, nl = 0;
    memset(pos, 0xFF, (size_t)mx * my);
    uint16_t *cand = c->anc.e + sp * c->anc.cap;
    uint32_t *lines = c->anc.l + sp * c->anc.lines;
    double key[ANC_LINES];
    for (int dir = 0; dir < 2; dir++)
        for (uint32_t l = 0, nlines = dir ? my : mx; l < nlines; l++) {
            double u = umin[dir * mx + l];
            double lim = anc_line_lim(u, H);
            if (lim <= B)
                continue; /* cannot be the maximum */
            if (nl == c->anc.lines)
                return 0;
            uint32_t mask = 0;
            for (uint32_t t = 0, len = dir ? mx : my; t < len; t++) {
                uint32_t e = dir ? t * my + l : l * my + t;
                if (!(lo[e] < lim))
                    continue;
                if (pos[e] == 0xFF) {
                    if (ne == c->anc.cap)
                        return 0;
                    pos[e] = (uint8_t)ne;
                    cand[ne++] = (uint16_t)((code[e] / na) << 8 | (code[e] % na));
                }
                mask |= UINT32_C(1) << pos[e];
            }
            anc_insert_line(lines, key, &nl, mask, lmin[dir * mx + l]);
        }
    c->anc.n[sp] = (uint8_t)ne;
    c->anc.nl[sp] = (uint8_t)nl;
    c->anc.cum[sp] = c->cum[c->iter - 1];
    c->anc.h[sp] = H;
    return 1;
}

/* anc_take()'s tries, from the line minima of lo and of hi and their largest
 * B: the iteration's slack or, when the candidates do not fit, ANC_SHRINK
 * times less, up to ANC_TRIES times; 1 if anchored, with each entry's
 * position among the candidates in pos (anc_try()). */
MDPM_CF int anc_lines(compiler *c, uint8_t *pos, size_t sp, uint32_t mx, uint32_t my, const uint32_t *code,
                      const double *lo, const double *lmin, const double *umin, double B)
{
    double H = c->anc_slack;
    for (int tries = 0; tries < ANC_TRIES; tries++, H /= ANC_SHRINK)
        if (anc_try(c, pos, sp, mx, my, code, lo, lmin, umin, B, H)) {
            c->anc.cf[sp] = ANC_CF_RAW; /* compiled when first used */
            return 1;
        }
    c->anc.n[sp] = ANC_NONE;
    return 0;
}

/* Anchor state pair sp (triangle index) from a full evaluation's
 * lo/hi (as for anc_try()): anc_lines(). */
static void anc_take(compiler *c, worker *w, size_t sp, uint32_t mx, uint32_t my, const uint32_t *code,
                     const double *lo, const double *hi)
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
    anc_lines(c, w->mark, sp, mx, my, code, lo, lmin, umin, B);
}

/* Every delta of state pair (x, y) over the distinct actions ax, ay when
 * all of them are closed forms and there are no rewards, as anc_entry_bounds()
 * would compute them (to the bit), into lo (entry s*my + t, code[e] = a*na
 * + b); 0 as soon as one is a transport LP. */
static int anc_full_closed(const compiler *c, uint32_t x, uint32_t y, uint32_t mx, uint32_t my, const uint32_t *ax,
                       const uint32_t *ay, double base, double *lo, uint32_t *code)
{
    uint32_t na = c->na;
    const double *d = c->d, g = c->gamma;
    for (uint32_t s = 0; s < mx; s++) {
        uint32_t i = x * na + ax[s];
        size_t row = lp_at(c, i, i + 1) - i - 1; /* LP (i, j) is row + j, j > i (mod 2^64) */
        for (uint32_t t = 0; t < my; t++) {
            uint32_t j = y * na + ay[t], e = s * my + t;
            size_t k = row + j;
            if (c->term.lpclass[k] == LP_TRANSPORT && g != 0)
                return 0;
            code[e] = ax[s] * na + ay[t];
            lo[e] = base + g * term_closed_value(c, k, i, j, d);
        }
    }
    return 1;
}

/* max over rows and columns of their minimum: the Hausdorff distance of a
 * state pair from all its deltas lo (mx rows of my). */
static inline double anc_max_min(const double *lo, uint32_t mx, uint32_t my)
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
 * an anchor taken now would keep: anc_try()'s rule with this iteration's
 * slack, on every PROG_SAMPLE-th pair, into w->samp_c of w->samp_e. */
MDPM_CF void anc_sample(const compiler *c, worker *w, size_t sp, const double *lo, uint32_t mx, uint32_t my)
{
    double H = c->anc_slack, lmin[2 * 64], B = -INFINITY;
    if (!(H > 0) || (sp + c->sp0) % PROG_SAMPLE != 0) /* the same pairs in every part */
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
        double lim1 = anc_line_lim(u1, H), lim2 = anc_line_lim(u2, H);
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
static int anc_full(compiler *c, worker *w, uint32_t x, uint32_t y, size_t sp, double *out)
{
    uint32_t na = c->na;
    const uint32_t *ax = c->term.ua + (size_t)x * na, *ay = c->term.ua + (size_t)y * na;
    uint32_t mx = c->term.nu[x], my = c->term.nu[y];
    double *lo = w->lo, *hi = w->hi, base = c->cg * c->d0[(size_t)x * c->n + y];
    uint32_t *code = w->code;
    double best = -INFINITY;
    if (c->cr == 0 && anc_full_closed(c, x, y, mx, my, ax, ay, base, lo, code)) {
        /* every entry a closed form: the max-min directly */
        best = anc_max_min(lo, mx, my);
        w->skipped += mx * my;
        w->bounded += na * na - mx * my;
        *out = best;
        if (c->pstore.dense && c->pstore.dense[sp] && !c->pstore.anc_go) {
            anc_sample(c, w, sp, lo, mx, my);
            return MDPM_OK; /* not anchored yet: pstore_build() */
        }
        if (c->anc.n && c->anc_slack > 0)
            anc_take(c, w, sp, mx, my, code, lo, lo);
        return MDPM_OK;
    }
    for (uint32_t s = 0; s < mx; s++)
        for (uint32_t t = 0; t < my; t++) {
            uint32_t e = s * my + t;
            code[e] = ax[s] * na + ay[t];
            if (anc_entry_bounds(c, w, x, y, ax[s], ay[t], base, &lo[e], &hi[e], &w->exact[e]))
                return w->rc;
        }
    /* lines: rows (dir 0: entries (s, t) for t) then columns (dir 1) */
    for (int dir = 0; dir < 2; dir++)
        for (uint32_t l = 0, nlines = dir ? my : mx; l < nlines; l++) {
            uint32_t len = dir ? mx : my;
            for (uint32_t t = 0; t < len; t++)
                w->line[t] = dir ? t * my + l : l * my + t;
            if (anc_line_max_min(c, w, x, y, w->line, len, code, lo, hi, w->exact, &best))
                return w->rc;
        }
    uint32_t nsolved = 0;
    for (uint32_t e = 0; e < mx * my; e++)
        nsolved += w->exact[e];
    w->bounded += na * na - nsolved;
    *out = best;
    if (c->anc.n && c->anc_slack > 0)
        anc_take(c, w, sp, mx, my, code, lo, hi);
    return MDPM_OK;
}

/* One iteration's row x of state pairs (x, y > x), bounded: from the
 * pair's anchor while it holds, else in full (and anchored afresh).  The
 * pairs with pstore_done[sp] == this iteration were evaluated by the
 * program store (pstore_run()) and are skipped; pstore_done NULL: none. */
MDPM_CF int anc_row(compiler *c, worker *w, uint32_t x, const uint32_t *pstore_done)
{
    uint32_t n = c->n, na = c->na;
    if (x + 1 >= n)
        return MDPM_OK;
    size_t sp = sp_at(c, x, x + 1);
    const double *drow = c->d + (size_t)x * n, *d0row = c->d0 + (size_t)x * n;
    double *dnrow = c->dn + (size_t)x * n, lo[ANC_CAP], hi[ANC_CAP], change = w->change;
    double cumk = c->cum[c->iter - 1], g = c->gamma, slack = c->anc_slack, narrow_at = ANC_NARROW * slack;
    uint64_t anchored = 0, closed = 0, closed_terms = 0;
    akern K = {c->d, c->term.cf_w, c->term.cf_idx, c->anc.l, c->anc.arg, c->anc.ks, g, c->anc.cap, c->anc.lines};
    const uint8_t *an = c->anc.n, *acf = c->anc.cf, *anl = c->anc.nl;
    const double *acum = c->anc.cum, *ah = c->anc.h, cg = c->cg;
    int plain = c->cr == 0; /* anc_eval_closed() applies */
    const uint32_t *done = pstore_done, it = c->iter;
    for (uint32_t y = x + 1; y < n; y++, sp++) {
        double h = 0;
        if (done && done[sp] == it)
            continue; /* evaluated by the store */
        unsigned ne = an ? an[sp] : ANC_NONE;
        if (ne != ANC_NONE) {
            double moved = g * (cumk - acum[sp]), H = ah[sp];
            moved += 1e-12 * (moved + 1) + 1e-15; /* rounding of the sums */
            if (moved <= H) {
                const double *hv = hi; /* upper bounds, for anc_narrow() */
                unsigned cf = acf[sp];
                if (cf == ANC_CF_RAW) {
                    anc_compile(c, sp, x, y);
                    cf = acf[sp];
                }
                double base = cg * d0row[y];
                if (cf == ANC_CF_CLOSED && plain) {
                    h = anc_eval_closed(c, &K, sp, anl[sp], base, lo);
                    hv = lo;
                    closed++;
                    closed_terms += ne;
                } else if (anc_eval_general(c, w, x, y, sp, base, lo, hi, &h)) {
                    return w->rc;
                }
                anchored++;
                /* the slack it was taken with is far more than is left to move */
                if (slack > 0 && narrow_at <= H) {
                    double H2 = dmin(slack, H - moved);
                    if (H2 > 0) {
                        anc_narrow(c, sp, lo, hv, H2);
                        w->stale++;
                    }
                }
                goto store;
            }
        }
        if (anc_full(c, w, x, y, sp, &h))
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

/* The anchors' arrays (fast path; none when anc_pairs() is 0):
 * MDPM_ERR_NOMEM, or MDPM_ERR_INTERRUPTED when c->rep cancels. */
MDPM_CF int anc_plan(compiler *c, mdpm_arena *arena)
{
    uint32_t maxu = 1;
    size_t ntri = (size_t)c->N * (c->N - 1) / 2; /* all LPs: every part alike */
    for (uint32_t x = 0; x < c->n; x++)
        if (c->term.nu[x] > maxu)
            maxu = c->term.nu[x];
    c->anc.cap = maxu * maxu < ANC_CAP ? maxu * maxu : ANC_CAP;
    c->anc.lines = 2 * maxu < ANC_LINES ? 2 * maxu : ANC_LINES;
    /* a closed form takes at most max(5, longest distribution) slots */
    c->anc.ok = (uint64_t)ntri * (c->maxlen > 5 ? c->maxlen : 5) <= UINT32_MAX;
    size_t ns = anc_pairs(c);
    if (ns == 0)
        return MDPM_OK;
    /* 171 bytes per state pair at 4 actions: 450 MB for a 48x48 grid, which
     * take seconds to fault in (mdpm__setup_array() reports meanwhile) */
    int rc = MDPM_OK;
    c->anc.cum = mdpm__setup_array(c->rep, arena, ns, sizeof(double), &rc);
    c->anc.h = mdpm__setup_array(c->rep, arena, ns, sizeof(double), &rc);
    c->anc.n = mdpm__setup_array(c->rep, arena, ns, 1, &rc);
    c->anc.nl = mdpm__setup_array(c->rep, arena, ns, 1, &rc);
    c->anc.e = mdpm__setup_array(c->rep, arena, ns * c->anc.cap, sizeof(uint16_t), &rc);
    c->anc.l = mdpm__setup_array(c->rep, arena, ns * c->anc.lines, sizeof(uint32_t), &rc);
    c->anc.arg = mdpm__setup_array(c->rep, arena, ns * c->anc.cap, sizeof(uint32_t), &rc);
    c->anc.k = mdpm__setup_array(c->rep, arena, ns * c->anc.cap, 1, &rc);
    c->anc.cf = mdpm__setup_array(c->rep, arena, ns, 1, &rc);
    c->anc.ks = mdpm__setup_array(c->rep, arena, ns * 8, 1, &rc);
    if (rc)
        return rc;
    for (size_t t = 0; t < ns; t++)
        c->anc.n[t] = ANC_NONE;
    return MDPM_OK;
}

/* After a checkpoint restored the anchors: what is not in the file (the
 * compiled candidates) is compiled again when first used. */
MDPM_CF void anc_resumed(compiler *c)
{
    for (size_t sp = 0, ns = anc_pairs(c); sp < ns; sp++)
        c->anc.cf[sp] = ANC_CF_RAW;
}
