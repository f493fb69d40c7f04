/* SPDX-License-Identifier: MIT */
/*
 * pomdp.c -- the observation part of Cassandra's format, read when the
 * caller asks for a POMDP's underlying MDP (mdpm_parse_opts.
 * ignore_observations; formats/cassandra-mdp.md, "POMDP files").
 *
 * O: lines are read and checked (every row given, rows summing to 1) but
 * only used to fold observation-dependent rewards into the MDP the way
 * pomdp-solve computes its immediate rewards:
 *   R(a, s, t) = sum_o O(a, t, o) R(a, s, t, o)
 * where R(a, s, t, o) is the value of the LAST R: line that matches the
 * quadruple (wildcards included).  Lines whose observation is '*' are
 * stored straight into the model's R table (with the statement number of
 * the line, r_seq); lines that name an observation are kept as records
 * and applied at the end, newest first, to the cells and observations
 * that no later line has set.  This needs one bit per (cell, observation)
 * instead of a dense table of doubles.
 */
#include <math.h>
#include <string.h>

#include "model/model_int.h"

typedef mdpm__tok tok;
typedef mdpm__parser parser;
#define SHOW MDPM__SHOW

/* pomdp-solve keeps its reward matrices sparse: an entry of an `R: a : s`
 * matrix within this of 0 is not stored, so it does not override an
 * earlier line (rows and single values do). */
#define SPARSE_ZERO 1e-10

int mdpm__obs_alloc(parser *ps, const tok *at)
{
    uint32_t n = ps->n, na = ps->na, no = ps->no;
    size_t rows = (size_t)na * n;
    double need = 8.0 * (double)rows * no + 4.0 * (double)rows * n + 9.0 * (double)rows;
    if (need > mdpm__table_limit())
        return mdpm__fail(ps, MDPM_ERR_LIMIT, at,
                          "%u observations with %u states and %u actions need %.3g GiB for the "
                          "observation tables; the limit is 4 GiB",
                          (unsigned)no, (unsigned)n, (unsigned)na, need / 1073741824.0);
    ps->O = mdpm__arena_array(&ps->tmp, rows * no, sizeof(double));
    ps->r_seq = mdpm__arena_array(&ps->tmp, rows * n, sizeof(uint32_t));
    ps->o_touched = mdpm__arena_alloc(&ps->tmp, rows);
    ps->o_line = mdpm__arena_array(&ps->tmp, rows, sizeof(unsigned));
    ps->o_col = mdpm__arena_array(&ps->tmp, rows, sizeof(unsigned));
    if (!ps->O || !ps->r_seq || !ps->o_touched || !ps->o_line || !ps->o_col)
        return mdpm__fail(ps, MDPM_ERR_NOMEM, at,
                          "out of memory allocating the observation tables (%.3g MiB)",
                          need / 1048576.0);
    return 0;
}

/* O(a, t, o) = v over wildcards (-1); remembers the O token per row. */
static void set_O(parser *ps, long a, long t, long o, double v, const tok *kw)
{
    uint32_t n = ps->n, na = ps->na, no = ps->no;
    uint32_t a0 = a < 0 ? 0 : (uint32_t)a, a1 = a < 0 ? na : (uint32_t)a + 1;
    uint32_t t0 = t < 0 ? 0 : (uint32_t)t, t1 = t < 0 ? n : (uint32_t)t + 1;
    uint32_t o0 = o < 0 ? 0 : (uint32_t)o, o1 = o < 0 ? no : (uint32_t)o + 1;
    for (uint32_t aa = a0; aa < a1; aa++)
        for (uint32_t tt = t0; tt < t1; tt++) {
            size_t row = (size_t)aa * n + tt;
            for (uint32_t oo = o0; oo < o1; oo++)
                ps->O[row * no + oo] = v;
            ps->o_touched[row] = 1;
            ps->o_line[row] = kw->line;
            ps->o_col[row] = kw->col;
        }
}

/* The k-th number of an `expected N ...` run, checked for being a number. */
static int next_value(parser *ps, int prob, size_t k, size_t count, const char *desc, double *v)
{
    char fb[SHOW + 8];
    tok *t = &ps->t;
    if (!mdpm__is_num(t) && !mdpm__nonfinite_word(t->s, t->len))
        return PERR(ps, t, "expected %zu %s for %s, found %zu before %s", count,
                    prob ? "probabilities" : "values", desc, k, mdpm__found(t, fb));
    return mdpm__parse_value(ps, prob, "", v);
}

int mdpm__parse_O(parser *ps)
{
    tok kw = ps->t, ta, tt;
    const tok *parts[2] = {&ta, &tt};
    char desc[128], fb[SHOW + 8];
    long a, t, o;
    double v;
    int rc;

    mdpm__adv(ps);
    if ((rc = mdpm__expect_colon(ps, "'O'")))
        return rc;
    if (!ps->O)
        return PERR(ps, &kw, "'O:' before the '%s' line (the preamble must come first)",
                    !ps->n ? "states:" : !ps->na ? "actions:" : "observations:");
    ps->body = 1;
    uint32_t n = ps->n, no = ps->no;
    ta = ps->t;
    if ((rc = mdpm__parse_ref(ps, 1, "'O:'", &a)))
        return rc;
    if (!mdpm__tok_is(&ps->t, ":")) { /* O: a  followed by a matrix (end state x observation) */
        mdpm__describe(desc, sizeof desc, "matrix of O:", parts, 1);
        if (mdpm__tok_is(&ps->t, "uniform")) {
            set_O(ps, a, -1, -1, 1.0 / (double)no, &kw);
            mdpm__adv(ps);
            return 0;
        }
        if (mdpm__tok_is(&ps->t, "identity") || mdpm__tok_is(&ps->t, "reset"))
            return PERR(ps, &ps->t, "%s is not a form of O: (only 'uniform' or probabilities)",
                        mdpm__found(&ps->t, fb));
        for (size_t k = 0; k < (size_t)n * no; k++) {
            if ((rc = next_value(ps, 1, k, (size_t)n * no, desc, &v)))
                return rc;
            set_O(ps, a, (long)(k / no), (long)(k % no), v, &kw);
        }
        return 0;
    }
    mdpm__adv(ps);
    tt = ps->t;
    if ((rc = mdpm__parse_ref(ps, 0, "'O: a :'", &t)))
        return rc;
    if (!mdpm__tok_is(&ps->t, ":")) { /* O: a : t  followed by a row */
        mdpm__describe(desc, sizeof desc, "row of O:", parts, 2);
        if (mdpm__tok_is(&ps->t, "uniform")) {
            set_O(ps, a, t, -1, 1.0 / (double)no, &kw);
            mdpm__adv(ps);
            return 0;
        }
        if (mdpm__tok_is(&ps->t, "reset"))
            return PERR(ps, &ps->t, "'reset' is a form of T: rows only");
        for (size_t k = 0; k < no; k++) {
            if ((rc = next_value(ps, 1, k, no, desc, &v)))
                return rc;
            set_O(ps, a, t, (long)k, v, &kw);
        }
        return 0;
    }
    mdpm__adv(ps);
    if ((rc = mdpm__parse_ref(ps, 2, "'O: a : t :'", &o)))
        return rc;
    mdpm__describe(desc, sizeof desc, "a probability for O:", parts, 2);
    if ((rc = mdpm__parse_value(ps, 1, desc, &v)))
        return rc;
    set_O(ps, a, t, o, v, &kw);
    return 0;
}

static int add_record(parser *ps, long a, long s, long t, long o, double v, const tok *kw)
{
    if (ps->n_rec == ps->cap_rec) {
        size_t cap = ps->cap_rec ? 2 * ps->cap_rec : 256;
        mdpm__obs_reward *r = mdpm__arena_array(&ps->tmp, cap, sizeof *r);
        if (!r)
            return mdpm__fail(ps, MDPM_ERR_NOMEM, kw,
                              "out of memory storing observation-dependent rewards");
        if (ps->n_rec)
            memcpy(r, ps->rec, ps->n_rec * sizeof *r);
        ps->rec = r; /* the old block stays in the arena until the parse ends */
        ps->cap_rec = cap;
    }
    mdpm__obs_reward *r = &ps->rec[ps->n_rec++];
    r->a = (int32_t)a;
    r->s = (int32_t)s;
    r->t = (int32_t)t;
    r->o = (int32_t)o;
    r->seq = ps->seq;
    r->v = v;
    return 0;
}

int mdpm__parse_R_obs(parser *ps, long a, long s, long t, const tok *kw, const char *desc)
{
    uint32_t n = ps->n, no = ps->no;
    long o;
    double v;
    int rc;
    if (t == -2) { /* R: a : s  then end state x observation */
        for (size_t k = 0; k < (size_t)n * no; k++) {
            if ((rc = next_value(ps, 0, k, (size_t)n * no, desc, &v)))
                return rc;
            if (!(fabs(v) < SPARSE_ZERO) &&
                (rc = add_record(ps, a, s, (long)(k / no), (long)(k % no), v, kw)))
                return rc;
        }
        return 0;
    }
    if (!mdpm__tok_is(&ps->t, ":")) { /* R: a : s : t  then one value per observation */
        for (size_t k = 0; k < no; k++) {
            if ((rc = next_value(ps, 0, k, no, desc, &v)) ||
                (rc = add_record(ps, a, s, t, (long)k, v, kw)))
                return rc;
        }
        return 0;
    }
    mdpm__adv(ps);
    if ((rc = mdpm__parse_ref(ps, 2, "'R: a : s : t :'", &o)) ||
        (rc = mdpm__parse_value(ps, 0, desc, &v)))
        return rc;
    if (o < 0) { /* every observation: an ordinary MDP reward */
        mdpm__set_R(ps, a, s, t, v);
        return 0;
    }
    return add_record(ps, a, s, t, o, v, kw);
}

int mdpm__obs_finish(parser *ps)
{
    mdpm_model *m = ps->m;
    uint32_t n = ps->n, na = ps->na, no = ps->no;
    const tok *eof = &ps->t;
    char b1[SHOW + 8], b2[SHOW + 8];
    for (uint32_t a = 0; a < na; a++)
        for (uint32_t t = 0; t < n; t++)
            if (!ps->o_touched[(size_t)a * n + t])
                return PERR(ps, eof, "missing row: no O: line gives action %s and end state %s",
                            mdpm__label(ps, 1, a, b1), mdpm__label(ps, 0, t, b2));
    /* Row sums are checked, not renormalized: pomdp-solve weighs rewards
     * with the probabilities as written. */
    double *osum = mdpm__arena_array(&ps->tmp, (size_t)na * n, sizeof(double));
    if (!osum)
        return mdpm__fail(ps, MDPM_ERR_NOMEM, eof, "out of memory");
    for (uint32_t a = 0; a < na; a++)
        for (uint32_t t = 0; t < n; t++) {
            size_t row = (size_t)a * n + t;
            double sum = mdpm__row_sum(ps->O + row * no, no);
            if (!(fabs(sum - 1.0) <= ps->tol)) {
                tok at = {0};
                at.line = ps->o_line[row];
                at.col = ps->o_col[row];
                return PERR(ps, &at,
                            "probabilities of O: %s : %s sum to %.9g (must be 1 within %g)",
                            mdpm__label(ps, 1, a, b1), mdpm__label(ps, 0, t, b2), sum, ps->tol);
            }
            osum[row] = sum;
        }

    size_t cells = (size_t)n * na * n;
    double *delta = NULL;
    if (ps->n_rec) {
        /* delta[c] = sum over the observations o that a record sets last of
         * O(a, t, o) (R(a, s, t, o) - base); R[c] still holds the base. */
        size_t bits = cells <= SIZE_MAX / no ? cells * no : 0;
        unsigned char *done = bits ? mdpm__arena_alloc(&ps->tmp, bits / 8 + 1) : NULL;
        delta = mdpm__arena_array(&ps->tmp, cells, sizeof(double));
        if (!done || !delta)
            return mdpm__fail(ps, MDPM_ERR_NOMEM, eof,
                              "out of memory folding observation-dependent rewards");
        for (size_t i = ps->n_rec; i-- > 0;) {
            const mdpm__obs_reward *r = &ps->rec[i];
            uint32_t a0 = r->a < 0 ? 0 : (uint32_t)r->a, a1 = r->a < 0 ? na : (uint32_t)r->a + 1;
            uint32_t s0 = r->s < 0 ? 0 : (uint32_t)r->s, s1 = r->s < 0 ? n : (uint32_t)r->s + 1;
            uint32_t t0 = r->t < 0 ? 0 : (uint32_t)r->t, t1 = r->t < 0 ? n : (uint32_t)r->t + 1;
            for (uint32_t a = a0; a < a1; a++)
                for (uint32_t s = s0; s < s1; s++)
                    for (uint32_t t = t0; t < t1; t++) {
                        size_t c = ((size_t)s * na + a) * n + t, bit = c * no + (uint32_t)r->o;
                        if (r->seq <= ps->r_seq[c] || (done[bit >> 3] >> (bit & 7) & 1))
                            continue;
                        done[bit >> 3] |= (unsigned char)(1u << (bit & 7));
                        delta[c] += ps->O[((size_t)a * n + t) * no + (uint32_t)r->o] *
                                    (r->v - m->R[c]);
                    }
        }
    }
    for (size_t c = 0; c < cells; c++) {
        size_t a = c / n % na, t = c % n;
        double v = m->R[c] * osum[a * n + t] + (delta ? delta[c] : 0.0);
        if (!isfinite(v))
            return PERR(ps, eof, "observation-weighted rewards overflow (rewards too large)");
        m->R[c] = v + 0.0;
    }
    return 0;
}
