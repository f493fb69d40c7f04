/* SPDX-License-Identifier: MIT */
/*
 * states.c -- the states store (formats/mdpm-metric.md, "States store"):
 * validate its sections once, then derive any D entry on demand,
 *
 *   D((x,a),(y,b)) = c_r|r(x,a) - r(y,b)| + c_g d0(x,y) + gamma K_{d*}(P(x,a), P(y,b)),
 *
 * with an exact transportation simplex on the two rows' supports.
 *
 * A separate object on purpose: metric.c reaches it only through the
 * function pointer mdpm_rt_open_states() installs, so firmware that reads
 * pairs-store files links none of this.
 *
 * The solver works in integers: probabilities are integer masses summing
 * exactly to S = 2^(8 w_mass) - 1 in every row, and costs are d* codes
 * (u8/u16 files: the stored code itself; f32 files: round(d* x code_mul)).
 * Flows, potentials and reduced costs are then exact, so Bland's rule
 * cannot cycle and every target, float or double, takes the same pivots.
 * (2 x 2 problems need no closed form of their own: the start plan and
 * at most one pivot.)
 * Only the final scaling (k_coef * sum of flow x cost) is floating point.
 */
#include "mdpm/mdpm_format.h"
#include "mdpm/mdpm_rt.h"
#include "rt_internal.h"

#define UNSET 0xFFFFFFFFu
/* Keep one copy of a helper that has two callers (flash, docs/targets.md). */
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif
/* The pricing loop and Vogel's row scan are most of the solver's time:
 * GCC's -O2 code for them is fewer instructions for a few bytes
 * (docs/targets.md). */
#if defined(__GNUC__) && !defined(__clang__)
#define HOT __attribute__((optimize("O2")))
#else
#define HOT
#endif
/* Bland's rule after more than this many degenerate pivots in a row
 * (tests/test_states_bland.c builds the solver with 0: Bland throughout). */
#ifndef BLAND_AFTER
#define BLAND_AFTER(nn) (nn)
#endif
#define FIXED_BYTES 128u /* the descriptor's share of MDPM_RT_STATES_WORKSPACE */

/* Little-endian unsigned of w = 1..4 bytes: one loop serves every width
 * (one byte, the common case for indices and masses, read at once). */
static uint32_t ldw(const uint8_t *p, uint32_t w)
{
    uint32_t v = 0;
    if (w == 1)
        return *p;
    while (w--)
        v = v << 8 | p[w];
    return v;
}

static uint32_t ld32(const uint8_t *p) { return ldw(p, 4); }

static float bits_to_float(uint32_t u)
{
    union {
        uint32_t u;
        float f;
    } c;
    c.u = u;
    return c.f;
}

/* An f64 by its high word: sign clear, exponent not all ones. */
static int f64_hi_ok(uint32_t hi) { return (hi >> 31) == 0 && ((hi >> 20) & 0x7FFu) != 0x7FFu; }
static int width_ok(uint32_t w) { return w == 1 || w == 2 || w == 4; }

typedef struct st_desc {
    const uint8_t *ground, *reward, *rows, *succ, *mass;
    mdpm_real k_coef, code_mul, g_coef, r_coef;
    uint32_t k_max, g_bits, g_lb, g_mask, w_o, w_i, w_m, w_r;
} st_desc;

/* sizeof(st_desc) <= FIXED_BYTES, or this array has negative size. */
typedef char st_desc_fits[sizeof(st_desc) <= FIXED_BYTES ? 1 : -1];

/* Ground code number k: b >= 8 bits byte-aligned, else packed LSB first
 * (lb = log2 b, so a code never straddles a byte). */
static NOINLINE uint32_t ground_code(const uint8_t *g, uint32_t b, uint32_t lb, uint32_t mask, uint32_t k)
{
    if (b >= 8)
        return ldw(g + k * (b / 8u), b / 8u);
    return (uint32_t)(g[k >> (3u - lb)] >> ((k << lb) & 7u)) & mask;
}

/* The solver's integer cost for d* code number k: the stored code itself
 * (u16/u8 files), round(d* x code_mul) (f32 files). */
static int32_t code_at(const mdpm_rt_metric *m, const st_desc *s, uint32_t k)
{
    const uint8_t *b = m->state_values;
    if (m->precision == MDPM_PREC_F32)
        return (int32_t)((mdpm_real)bits_to_float(ld32(b + 4u * k)) * s->code_mul + (mdpm_real)0.5);
    return (int32_t)(m->precision == MDPM_PREC_U16 ? ldw(b + 2u * k, 2) : b[k]);
}

/* d*(u, v) for u < v is code number tri_off(u) + v (mod 2^32). */
static uint32_t tri_off(uint32_t n, uint32_t u)
{
    /* u (2n - u - 1) / 2 <= n (n - 1) / 2 < 2^32, halving the even factor
     * first: 32-bit arithmetic throughout */
    uint32_t h = 2u * n - u - 1u;
    return (u & 1u ? u * (h >> 1) : (u >> 1) * h) - u - 1u;
}

/* The entering cell of a pivot, as i * k2 + j, or UNSET when the basis is
 * optimal: the most negative reduced cost cm - u_i - v_j (tested as
 * cm - v_j < best + u_i), the first in row-major order on a tie; under
 * Bland's rule the first negative one. */
HOT static NOINLINE uint32_t price(const int32_t *cm, const int32_t *pot, uint32_t k1, uint32_t k2, uint32_t bland)
{
    const int32_t *v = pot + k1, *ve = v + k2, *c = cm, *at = cm;
    int32_t best = 0;
    for (uint32_t i = 0; i < k1; i++) {
        int32_t ui = pot[i], lim = best + ui;
        /* post-increment pointers, the end test on one of them: 7
         * instructions a cell on Cortex-M (at is one past the cell) */
        for (const int32_t *vj = v; vj != ve;) {
            int32_t t = *c++ - *vj++;
            if (t < lim) {
                lim = t;
                best = t - ui;
                at = c;
                if (bland)
                    break;
            }
        }
        if (bland && at != cm)
            break;
    }
    return at != cm ? (uint32_t)(at - cm) - 1u : UNSET;
}

/* Vogel's difference of an open row: the columns of its cheapest and
 * second cheapest open cells in *a1 and *a2, their cost difference in *d
 * (large when one column is open: that row goes first). */
HOT static NOINLINE void vogel_row(const int32_t *row, const uint32_t *oc, uint32_t cols, uint32_t *d, uint32_t *a1,
                               uint32_t *a2)
{
    int32_t b1 = 0x3FFFFFFF, b2 = 0x3FFFFFFF;
    uint32_t j1 = 0, j2 = 0;
    for (uint32_t t = 0; t < cols; t++) {
        uint32_t j = oc[t];
        int32_t c = row[j];
        if (c < b2) {
            if (c < b1) {
                b2 = b1;
                j2 = j1;
                b1 = c;
                j1 = j;
            } else {
                b2 = c;
                j2 = j;
            }
        }
    }
    *d = (uint32_t)(b2 - b1);
    *a1 = j1;
    *a2 = j2;
}

/* Row u's cost codes against the columns' states vs (increasing), whose
 * code offsets are vo: those below u take code vo[j] + u, u itself 0,
 * those above uo + v.  A function of its own, u8 codes read in line: the
 * loops keep everything in registers. */
static NOINLINE void cost_row(const mdpm_rt_metric *m, const st_desc *s, int32_t *row, const uint32_t *vs,
                              const uint32_t *vo, uint32_t k2, uint32_t u, uint32_t uo)
{
    const uint8_t *b = m->state_values;
    uint32_t j = 0;
    if (m->precision == MDPM_PREC_U8) {
        for (; j < k2 && vs[j] < u; j++)
            row[j] = b[vo[j] + u];
    } else {
        for (; j < k2 && vs[j] < u; j++)
            row[j] = code_at(m, s, vo[j] + u);
    }
    if (j < k2 && vs[j] == u)
        row[j++] = 0;
    if (m->precision == MDPM_PREC_U8) {
        for (; j < k2; j++)
            row[j] = b[uo + vs[j]];
    } else {
        for (; j < k2; j++)
            row[j] = code_at(m, s, uo + vs[j]);
    }
}

/*
 * The optimal transport between rows p and q as sum(flow x cost code): the
 * transportation simplex.  Nodes are the k1 rows (0..k1-1) and the k2
 * columns (k1..k1+k2-1); a basis is a spanning tree, kept as every node's
 * parent and the flow and cost of its edge to the parent (the root has
 * none).
 *
 * Start, Vogel's rule on the rows: the open row whose two cheapest open
 * cells differ most (the first listed on a tie) takes as much as it can in
 * its cheapest one, and exactly one line of that cell closes (the row when
 * it is exhausted and another row is open, else the column); the line
 * that closes becomes a child of the other, the last line open the root.
 * On the 200 x 8 model of docs/targets.md: 5.6 pivots a problem, against
 * 9.2 from the row-minimum rule in row order (7.7 with the rows taken once
 * by their first difference) and 20.8 from the north-west corner; Vogel's
 * full rule (columns' differences too) takes 4.7 but costs more than the
 * pivots it saves.
 * Pivots: the entering cell is the one with the most negative reduced cost
 * (Dantzig); after k1 + k2 degenerate pivots in a row, Bland's rule until
 * flow moves again (the first such cell in row-major order enters; among
 * the cells that could leave, the first in that order leaves), which
 * cannot cycle.  The cycle is the tree path between the entering cell's
 * row and column, both ends walked up to their common ancestor by depth;
 * the path from the end below the leaving edge up to it is re-hung below
 * the other end.  The nodes are kept in a topological order (parents
 * first), so that the leaving edge's subtree, the only nodes whose
 * potentials and depths change, is found in one pass and set again alone.
 * One side a single point (point masses included): the start is the only
 * plan, and pricing finds nothing to improve.
 */
static uint64_t transport(const mdpm_rt_metric *m, const st_desc *s, uint32_t p, uint32_t q)
{
    uint32_t K2 = 2u * s->k_max, *ws = (uint32_t *)((uint8_t *)m->states + FIXED_BYTES);
    uint32_t *par = ws, *fl = ws + K2, *dep = ws + 2 * K2, *ord = ws + 3 * K2, *rem = ws + 4 * K2;
    uint32_t *mk = rem, *tmp = ws + 7 * K2, *stk = ord;
    int32_t *ec = (int32_t *)(ws + 5 * K2), *pot = (int32_t *)(ws + 6 * K2);
    int32_t *cm = (int32_t *)(ws + 8 * K2); /* k1 x k2 cost codes */
    uint32_t wo = s->w_o, wi = s->w_i, wm = s->w_m, n = m->n_states, i, j, x;
    uint32_t a0 = ldw(s->rows + p * wo, wo), k1 = ldw(s->rows + (p + 1) * wo, wo) - a0;
    uint32_t b0 = ldw(s->rows + q * wo, wo), k2 = ldw(s->rows + (q + 1) * wo, wo) - b0, nn = k1 + k2;
    /* Cost codes: the columns' states in stk, their code offsets in dep. */
    for (j = 0; j < k2; j++) {
        uint32_t v = ldw(s->succ + (b0 + j) * wi, wi);
        stk[j] = v;
        dep[j] = tri_off(n, v);
        rem[k1 + j] = ldw(s->mass + (b0 + j) * wm, wm);
    }
    for (i = 0; i < k1; i++) {
        uint32_t u = ldw(s->succ + (a0 + i) * wi, wi);
        rem[i] = ldw(s->mass + (a0 + i) * wm, wm);
        cost_row(m, s, cm + i * k2, stk, dep, k2, u, tri_off(n, u));
    }

    /* Start: Vogel's rule on the rows.  The open rows are listed in pot
     * with their differences in dep, the open columns in tmp (a closed
     * line gives its place to the last), with their places in ec; an open
     * row keeps the columns of its cheapest and second cheapest open cells
     * in par and fl (par, fl and ec are free until the line closes).  The
     * open row of the largest difference (the first listed on a tie) takes
     * as much as it can in its cheapest cell, and exactly one line of that
     * cell closes (the row when it is exhausted and another row is open,
     * else the column), a child of the other; rows that had a closed
     * column among their two look again. */
    uint32_t rows = k1, cols = k2, root = 0, *oc = tmp, *orow = (uint32_t *)pot, r, t;
    for (j = 0; j < k2; j++)
        oc[j] = j, ec[k1 + j] = (int32_t)j;
    for (i = 0; i < k1; i++) {
        orow[i] = i;
        vogel_row(cm + i * k2, oc, k2, dep + i, par + i, fl + i);
    }
    for (uint32_t step = 1; step < nn; step++) {
        uint32_t rt = 0, ct, d = dep[0];
        for (t = 1; t < rows; t++)
            if (dep[t] > d) {
                d = dep[t];
                rt = t;
            }
        r = orow[rt];
        ct = (uint32_t)ec[k1 + par[r]];
        int32_t best = cm[r * k2 + oc[ct]];
        uint32_t c = k1 + oc[ct], f = rem[r] < rem[c] ? rem[r] : rem[c], out = c, keep = r;
        rem[r] -= f;
        rem[c] -= f;
        if ((rem[r] == 0 && rows > 1) || cols == 1) {
            out = r;
            keep = c;
            orow[rt] = orow[--rows];
            dep[rt] = dep[rows];
        } else {
            oc[ct] = oc[--cols];
            ec[k1 + oc[ct]] = (int32_t)ct;
            for (t = 0; t < rows; t++) {
                i = orow[t];
                if (par[i] == c - k1 || fl[i] == c - k1)
                    vogel_row(cm + i * k2, oc, cols, dep + t, par + i, fl + i);
            }
        }
        par[out] = keep;
        fl[out] = f;
        ec[out] = best;
        ord[nn - step] = out;
        root = keep;
    }
    par[root] = UNSET;
    /* A line closes below one still open: the reverse closing order is a
     * topological one (parents first), in which one pass sets potentials
     * and depths. */
    ord[0] = root;
    pot[root] = 0;
    dep[root] = 0;
    mk[root] = 0;
    for (x = 1; x < nn; x++) {
        uint32_t y = ord[x], py = par[y];
        pot[y] = ec[y] - pot[py];
        dep[y] = dep[py] + 1;
        mk[y] = 0;
    }

    /* Terminates: a pivot that moves flow lowers the (integer) cost, so
     * there are finitely many; a run of degenerate ones turns into Bland's
     * rule, under which no basis repeats, so every run ends. */
    for (uint32_t degenerate = 0, st = 0;;) {
        /* Entering cell: the most negative reduced cost, or under Bland's
         * rule the first negative one (cost - v_j < best + u_i, in
         * row-major order). */
        uint32_t c;
        r = price(cm, pot, k1, k2, degenerate > BLAND_AFTER(nn));
        if (r == UNSET)
            break;
        c = k1 + r % k2;
        r /= k2;
        /* The cycle: the first edge from either end gives up flow, then
         * they alternate.  Pass 0 finds the step and the leaving edge
         * (below node w, on the side of r or of c), pass 1 moves the flow. */
        uint32_t theta = UNSET, w = 0, lidx = UNSET, side = 0;
        for (int pass = 0; pass < 2; pass++) {
            uint32_t y = r, z = c, ty = 0, tz = 0;
            while (y != z) {
                uint32_t e, minus, sd = dep[y] < dep[z];
                if (!sd) {
                    e = y;
                    minus = !(ty++ & 1u);
                    y = par[y];
                } else {
                    e = z;
                    minus = !(tz++ & 1u);
                    z = par[z];
                }
                if (pass) {
                    fl[e] = minus ? fl[e] - theta : fl[e] + theta;
                } else if (minus) {
                    uint32_t pe = par[e], idx = e < k1 ? e * k2 + pe - k1 : pe * k2 + e - k1;
                    if (fl[e] < theta || (fl[e] == theta && idx < lidx)) {
                        theta = fl[e];
                        w = e;
                        lidx = idx;
                        side = sd;
                    }
                }
            }
        }
        degenerate = theta ? 0 : degenerate + 1;
        /* w's subtree T (stamp st in mk) leaves ord in order, the rest
         * closes up: a node after w is in T when its parent is. */
        st += 2;
        for (x = 0; ord[x] != w; x++)
            ;
        uint32_t o = x, nt = 0;
        for (mk[w] = st, tmp[nt++] = w; ++x < nn;) {
            uint32_t y = ord[x];
            if (mk[par[y]] == st) {
                mk[y] = st;
                tmp[nt++] = y;
            } else {
                ord[o++] = y;
            }
        }
        /* Re-hang: from the entering end on w's side up to w, each node
         * becomes the child of the one before it (the first of the other
         * end), taking that edge's flow and cost; T then follows in ord,
         * this path first (stamp st + 1), and gets its potentials and
         * depths anew. */
        uint32_t y = side ? c : r, z = side ? r : c, f = theta;
        int32_t cost = cm[r * k2 + (c - k1)];
        for (;;) {
            uint32_t py = par[y], fy = fl[y];
            int32_t cy = ec[y];
            par[y] = z;
            fl[y] = f;
            ec[y] = cost;
            pot[y] = cost - pot[z];
            dep[y] = dep[z] + 1;
            mk[y] = st + 1;
            ord[o++] = y;
            if (y == w)
                break;
            z = y;
            y = py;
            f = fy;
            cost = cy;
        }
        for (x = 0; x < nt; x++) {
            y = tmp[x];
            if (mk[y] == st) {
                pot[y] = ec[y] - pot[par[y]];
                dep[y] = dep[par[y]] + 1;
                ord[o++] = y;
            }
        }
    }
    uint64_t total = 0;
    for (x = 0; x < nn; x++)
        if (x != root)
            total += (uint64_t)fl[x] * (uint32_t)ec[x];
    return total;
}

static mdpm_real states_pair_dist(const mdpm_rt_metric *m, uint32_t i, uint32_t j)
{
    const st_desc *s = m->states;
    if (i == j)
        return 0;
    uint32_t na = m->n_actions, x = i / na, y = j / na;
    mdpm_real d = 0;
    if (x != y) {
        uint32_t g = 1;
        if (s->g_bits)
            g = ground_code(s->ground, s->g_bits, s->g_lb, s->g_mask,
                            x < y ? mdpm_tri_index(m->n_states, x, y) : mdpm_tri_index(m->n_states, y, x));
        d = s->g_coef * (mdpm_real)g;
    }
    if (s->w_r) {
        uint32_t ri = ldw(s->reward + i * s->w_r, s->w_r), rj = ldw(s->reward + j * s->w_r, s->w_r);
        d += s->r_coef * (mdpm_real)(ri > rj ? ri - rj : rj - ri);
    }
    if (s->k_coef > 0) {
        uint64_t t = transport(m, s, i, j);
        d += s->k_coef * ((mdpm_real)(uint32_t)(t >> 32) * (mdpm_real)4294967296.0 + (mdpm_real)(uint32_t)t);
    }
    return d;
}

uint32_t mdpm_rt_max_support(const mdpm_rt_metric *m)
{
    return m->states ? ((const st_desc *)m->states)->k_max : 0;
}

/* *d = *s byte by byte: a structure assignment becomes a memcpy call, and
 * the runtime links no C library. */
static NOINLINE void view_copy(mdpm_rt_metric *d, const mdpm_rt_metric *s)
{
    volatile unsigned char *o = (volatile unsigned char *)d;
    const unsigned char *i = (const unsigned char *)s;
    for (size_t k = 0; k < sizeof *d; k++)
        o[k] = i[k];
}

int mdpm_rt_open_states(mdpm_rt_metric *m, const void *buf, size_t len, void *work, size_t work_len)
{
    mdpm_rt_metric v;
    int rc = mdpm__rt_open(&v, buf, len, 1);
    if (rc)
        return rc;
    if (!(v.flags & MDPM_FLAG_STATES)) {
        view_copy(m, &v);
        return MDPM_OK;
    }
    const uint8_t *p = v.base;
    uint32_t size = v.size, hdr = ld32(p + MDPM_OFF_HEADER_BYTES), n = v.n_states, N = v.n_pairs;
    if (hdr < MDPM_HEADER_BYTES_STATES)
        return MDPM_ERR_HEADER;

    /* The whole directory (metric.c checked entries 0-3 but not against
     * the others); the overlap test covers all ten. */
    uint32_t off[MDPM_SECTION_COUNT_STATES], sl[MDPM_SECTION_COUNT_STATES];
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT_STATES; i++) {
        const uint8_t *e = p + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        off[i] = ld32(e + MDPM_SEC_OFFSET);
        sl[i] = ld32(e + MDPM_SEC_LENGTH);
        if (i < MDPM_SECTION_COUNT)
            continue;
        if (ld32(e + MDPM_SEC_KIND) != i + 1u || ld32(e + MDPM_SEC_RESERVED) != 0)
            return MDPM_ERR_HEADER;
        if (sl[i] == 0) {
            if (off[i] != 0)
                return MDPM_ERR_OFFSET;
            continue;
        }
        if (off[i] % MDPM_ALIGN)
            return MDPM_ERR_ALIGN;
        if (off[i] < hdr || off[i] > size || sl[i] > size - off[i])
            return MDPM_ERR_OFFSET;
    }
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT_STATES; i++)
        for (uint32_t j = i + 1; j < MDPM_SECTION_COUNT_STATES; j++)
            if (sl[i] && sl[j] && off[i] < off[j] + sl[j] && off[j] < off[i] + sl[i])
                return MDPM_ERR_OVERLAP;

    /* Store parameters. */
    if (sl[4] != MDPM_PARAMS_BYTES)
        return MDPM_ERR_SIZE;
    const uint8_t *q = p + off[4];
    uint32_t K = ld32(q + MDPM_PAR_MAX_SUPPORT), T = ld32(q + MDPM_PAR_SUCCESSORS);
    uint32_t gmax = ld32(q + MDPM_PAR_GROUND_MAX), wo = q[MDPM_PAR_W_ROWS], wi = q[MDPM_PAR_W_INDEX];
    uint32_t wm = q[MDPM_PAR_W_MASS], wr = q[MDPM_PAR_W_REWARD], gb = q[MDPM_PAR_GROUND_BITS];
    uint32_t cmb = ld32(q + MDPM_PAR_CODE_MUL), f32p = v.precision == MDPM_PREC_F32;
    if ((ldw(q + MDPM_PAR_RESERVED1, 3) | ld32(q + MDPM_PAR_RESERVED2)) || !width_ok(wo) ||
        !width_ok(wi) || !width_ok(wm) || (wr && !width_ok(wr)) || gb > 32 || (gb & (gb - 1u)))
        return MDPM_ERR_HEADER;
    if (K == 0 || K > n || T < N || (uint64_t)T > (uint64_t)N * K)
        return MDPM_ERR_HEADER;
    if (gb == 0 ? gmax != 1 : gmax == 0 || (gb < 32 && gmax >> gb))
        return MDPM_ERR_HEADER;
    /* The f32 coefficients non-negative and below 2^61, code_mul finite
     * (step 14 bounds it) (as bits: a
     * non-negative float orders as its bits, and a set sign bit or an inf or
     * NaN compares above): the flow-cost sum is below 2^64 and every code
     * below 2^32, so each term of a derived D stays below 2^125 and D is
     * finite in binary32. */
    for (uint32_t o = MDPM_PAR_K_COEF; o <= MDPM_PAR_R_COEF; o += 4)
        if (ld32(q + o) >= (o == MDPM_PAR_CODE_MUL ? 0x7F800000u : 0x5E000000u))
            return MDPM_ERR_HEADER;
    if (!f64_hi_ok(ld32(q + MDPM_PAR_PROB_TV + 4)) || !f64_hi_ok(ld32(q + MDPM_PAR_D_ERROR + 4)))
        return MDPM_ERR_HEADER;
    if (f32p ? cmb == 0 : cmb != 0)
        return MDPM_ERR_HEADER;

    /* Section lengths. */
    uint32_t ntri = (uint32_t)((uint64_t)n * (n - 1u) / 2u); /* metric.c: fits */
    if (sl[5] != ((uint64_t)ntri * gb + 7u) / 8u || sl[6] != (uint64_t)N * wr ||
        sl[7] != ((uint64_t)N + 1u) * wo || sl[8] != (uint64_t)T * wi || sl[9] != (uint64_t)T * wm)
        return MDPM_ERR_SIZE;
    const uint8_t *ground = p + off[5], *rows = p + off[7], *succ = p + off[8], *mass = p + off[9];

    /* Costs must keep |potentials| and reduced costs inside int32: a tree
     * path has fewer than 2K cells, so (4K + 2) * max cost < 2^31. */
    uint32_t lim = 0x7FFFFFFFu / (4u * K + 2u);
    if (!f32p && (v.precision == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX) > lim)
        return MDPM_ERR_LIMIT;
    if (f32p) {
        mdpm_real cm = bits_to_float(cmb), l = (mdpm_real)lim;
        for (uint32_t k = 0; k < ntri; k++)
            if (!((mdpm_real)bits_to_float(ld32(v.state_values + 4u * k)) * cm <= l))
                return MDPM_ERR_VALUE;
    }

    /* Ground codes <= ground_max (d0 <= 1). */
    uint32_t lb = gb == 1 ? 0 : gb == 2 ? 1 : 2, mask = gb >= 32 ? UNSET : (1u << gb) - 1u;
    for (uint32_t k = 0; gb && k < ntri; k++)
        if (ground_code(ground, gb, lb, mask, k) > gmax)
            return MDPM_ERR_VALUE;

    /* Rows: starts from 0 to T, 1..K successors each, indices < n and
     * strictly increasing, masses >= 1 summing to exactly S. */
    uint64_t S = wm == 4 ? 0xFFFFFFFFu : (1u << (8u * wm)) - 1u;
    uint32_t start = ldw(rows, wo);
    if (start != 0)
        return MDPM_ERR_ROWS;
    for (uint32_t r = 0; r < N; r++) {
        uint32_t end = ldw(rows + (r + 1u) * wo, wo), prev = 0;
        uint64_t sum = 0;
        if (end <= start || end - start > K || end > T)
            return MDPM_ERR_ROWS;
        for (uint32_t t = start; t < end; t++) {
            uint32_t x = ldw(succ + t * wi, wi), w = ldw(mass + t * wm, wm);
            if (x >= n || (t > start && x <= prev))
                return MDPM_ERR_SUCCESSOR;
            prev = x;
            if (w == 0)
                return MDPM_ERR_MASS;
            sum += w;
        }
        if (sum != S)
            return MDPM_ERR_MASS;
        start = end;
    }
    if (start != T)
        return MDPM_ERR_ROWS;

    if (!work || work_len < MDPM_RT_STATES_WORKSPACE(K))
        return MDPM_ERR_NOMEM;
    if ((uintptr_t)work % sizeof(void *) || (uintptr_t)work % sizeof(mdpm_real))
        return MDPM_ERR_INVAL;
    st_desc *s = work;
    s->ground = ground;
    s->reward = p + off[6];
    s->rows = rows;
    s->succ = succ;
    s->mass = mass;
    s->k_coef = bits_to_float(ld32(q + MDPM_PAR_K_COEF));
    s->code_mul = bits_to_float(cmb);
    s->g_coef = bits_to_float(ld32(q + MDPM_PAR_G_COEF));
    s->r_coef = bits_to_float(ld32(q + MDPM_PAR_R_COEF));
    s->k_max = K;
    s->g_bits = gb;
    s->g_lb = lb;
    s->g_mask = mask;
    s->w_o = wo;
    s->w_i = wi;
    s->w_m = wm;
    s->w_r = wr;
    v.states = s;
    v.pair_fn = states_pair_dist;
    view_copy(m, &v);
    return MDPM_OK;
}
