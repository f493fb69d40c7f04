/* SPDX-License-Identifier: MIT */
/*
 * learn.c -- host-side learning helpers around the runtime: reading
 * demonstration files (formats/demo.md), choosing the kernel bandwidth by
 * leave-one-out likelihood, and the query strategies the paper compares.
 */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/scan.h"

const double mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN] = {1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1,
                                                     0.2,  0.5,  1,    2,    5,    10};

int mdpm_demo_alloc(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d)
{
    mdpm_rt_sample *s = mdpm__alloc(ctx, mdpm__mul(m->n_pairs, sizeof *s));
    if (!s || !mdpm__mul(m->n_pairs, sizeof *s)) {
        mdpm__free(ctx, s, 1);
        mdpm__diag(ctx, "", 0, 0, "out of memory for a demonstration of %u pairs", m->n_pairs);
        return MDPM_ERR_NOMEM;
    }
    mdpm_rt_demo_init(d, s, m->n_pairs);
    return MDPM_OK;
}

void mdpm_demo_release(mdpm_ctx *ctx, mdpm_rt_demo *d)
{
    if (d->samples)
        mdpm__free(ctx, d->samples, (size_t)d->capacity * sizeof *d->samples);
    d->samples = NULL;
    d->capacity = d->len = d->total = 0;
}

/* Name lookup: the names of one list, sorted, for binary search (a linear
 * walk per token would make a demonstration O(lines * n^2): the runtime
 * finds name k by walking k names). */
typedef struct name_index {
    const char **names; /* sorted */
    uint32_t *index;    /* original position of names[k] */
    uint32_t count;
    size_t bytes;
} name_index;

static int by_name(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

static int index_build(mdpm_ctx *ctx, name_index *ix, const char *names, uint32_t len, uint32_t count)
{
    memset(ix, 0, sizeof *ix);
    if (!names)
        return MDPM_OK;
    ix->bytes = (size_t)count * (sizeof(char *) + sizeof(uint32_t) + sizeof(char *));
    const char **tmp = mdpm__alloc(ctx, ix->bytes);
    if (!tmp)
        return MDPM_ERR_NOMEM;
    ix->names = tmp;
    ix->index = (uint32_t *)(void *)(tmp + 2 * (size_t)count);
    const char **pairs = tmp + count; /* scratch: name pointers in file order */
    uint32_t k = 0, start = 0;
    for (uint32_t i = 0; i < len && k < count; i++)
        if (names[i] == 0) {
            pairs[k++] = names + start;
            start = i + 1;
        }
    /* sort pointers; recover positions by pointer order in the original list */
    memcpy(ix->names, pairs, (size_t)count * sizeof *pairs);
    qsort(ix->names, count, sizeof *ix->names, by_name);
    for (uint32_t j = 0; j < count; j++) {
        /* names are back to back in file order, so a pointer's rank in
         * `pairs` is its index; find it by binary search on addresses */
        uint32_t lo = 0, hi = count;
        while (lo + 1 < hi) {
            uint32_t mid = (lo + hi) / 2;
            if (pairs[mid] <= ix->names[j])
                lo = mid;
            else
                hi = mid;
        }
        ix->index[j] = lo;
    }
    ix->count = count;
    return MDPM_OK;
}

static void index_free(mdpm_ctx *ctx, name_index *ix)
{
    if (ix->names)
        mdpm__free(ctx, (void *)ix->names, ix->bytes);
    ix->names = NULL;
}

/* State or action by name (when the file has names) or 0-based index:
 * the index, -1 unknown, -2 out of range. */
static long lookup(const char *tok, size_t len, uint32_t count, const name_index *ix)
{
    if (len && isdigit((unsigned char)tok[0])) {
        unsigned long long v = 0;
        for (size_t i = 0; i < len; i++) {
            if (!isdigit((unsigned char)tok[i]))
                return -1;
            v = v * 10 + (unsigned)(tok[i] - '0');
            if (v > 0xFFFFFFFFull)
                return -2;
        }
        return v < count ? (long)v : -2;
    }
    uint32_t lo = 0, hi = ix->count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        const char *s = ix->names[mid];
        int c = strncmp(s, tok, len);
        if (c == 0 && s[len] != 0)
            c = 1; /* s is longer: it sorts after tok */
        if (c == 0)
            return (long)ix->index[mid];
        if (c < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    return -1;
}

/* "; did you mean 'x'?" from a metric file's name list, in file order. */
static const char *suggest(const char *names, uint32_t len, uint32_t count, const char *tok,
                           size_t tlen, char buf[MDPM__SHOW + 24])
{
    mdpm__near nr;
    mdpm__near_init(&nr, tok, tlen);
    for (uint32_t i = 0, k = 0; i < len && k < count; k++) {
        const char *z = memchr(names + i, 0, len - i);
        size_t l = z ? (size_t)(z - (names + i)) : len - i;
        mdpm__near_try(&nr, names + i, l);
        i += (uint32_t)l + 1;
    }
    return mdpm__near_text(&nr, buf);
}

int mdpm_demo_parse(mdpm_ctx *ctx, const char *text, size_t len, const char *filename,
                    const mdpm_rt_metric *m, mdpm_rt_demo *d)
{
    unsigned line = 1;
    size_t pos = 0;
    int rc = MDPM_OK;
    char nb[MDPM__SHOW + 24];
    mdpm__diag_clear(ctx);
    if ((rc = mdpm__not_metric(ctx, text, len, filename, "a demonstration")))
        return rc;
    name_index sx, ax;
    if (index_build(ctx, &sx, m->state_names, m->state_names_len, m->n_states) ||
        index_build(ctx, &ax, m->action_names, m->action_names_len, m->n_actions)) {
        index_free(ctx, &sx);
        mdpm__diag(ctx, filename, 0, 0, "out of memory indexing the metric file's names");
        return MDPM_ERR_NOMEM;
    }
    while (pos < len) {
        size_t eol = pos;
        while (eol < len && text[eol] != '\n')
            eol++;
        const char *tok[3];
        size_t tlen[3];
        unsigned tcol[3];
        int nt = 0;
        for (size_t i = pos; i < eol;) {
            unsigned char c = (unsigned char)text[i];
            if (c == '#')
                break;
            if (c == ' ' || c == '\t' || c == '\r') {
                i++;
                continue;
            }
            size_t j = i;
            while (j < eol && text[j] != ' ' && text[j] != '\t' && text[j] != '\r' && text[j] != '#')
                j++;
            /* Control bytes (NUL included) and invalid UTF-8 never reach a
             * lookup or a message unescaped. */
            if ((rc = mdpm__name_text(ctx, filename, line, (unsigned)(i - pos + 1), text + i, j - i)))
                goto out;
            if (nt == 2) {
                mdpm__diag(ctx, filename, line, (unsigned)(i - pos + 1),
                           "expected 'state action', found a third field");
                { rc = MDPM_ERR_PARSE; goto out; }
            }
            tok[nt] = text + i;
            tlen[nt] = j - i;
            tcol[nt] = (unsigned)(i - pos + 1);
            nt++;
            i = j;
        }
        if (nt == 1) {
            mdpm__diag(ctx, filename, line, (unsigned)(eol - pos + 1), "expected an action after the state");
            { rc = MDPM_ERR_PARSE; goto out; }
        }
        if (nt == 2) {
            long s = lookup(tok[0], tlen[0], m->n_states, &sx);
            long a = lookup(tok[1], tlen[1], m->n_actions, &ax);
            if (s < 0) {
                if (s == -2)
                    mdpm__diag(ctx, filename, line, tcol[0], "state index '%.*s' out of range (0..%u)",
                               (int)(tlen[0] > 64 ? 64 : tlen[0]), tok[0], m->n_states - 1);
                else
                    mdpm__diag(ctx, filename, line, tcol[0], "unknown state '%.*s'%s",
                               (int)(tlen[0] > 64 ? 64 : tlen[0]), tok[0],
                               m->state_names ? suggest(m->state_names, m->state_names_len, m->n_states,
                                                        tok[0], tlen[0], nb)
                                              : " (the metric file has no names: use indices)");
                { rc = MDPM_ERR_PARSE; goto out; }
            }
            if (a < 0) {
                if (a == -2)
                    mdpm__diag(ctx, filename, line, tcol[1], "action index '%.*s' out of range (0..%u)",
                               (int)(tlen[1] > 64 ? 64 : tlen[1]), tok[1], m->n_actions - 1);
                else
                    mdpm__diag(ctx, filename, line, tcol[1], "unknown action '%.*s'%s",
                               (int)(tlen[1] > 64 ? 64 : tlen[1]), tok[1],
                               m->action_names ? suggest(m->action_names, m->action_names_len,
                                                         m->n_actions, tok[1], tlen[1], nb)
                                               : " (the metric file has no names: use indices)");
                { rc = MDPM_ERR_PARSE; goto out; }
            }
            int arc = mdpm_rt_demo_add(d, m, (uint32_t)s, (uint32_t)a);
            if (arc) {
                mdpm__diag(ctx, filename, line, tcol[0], "demonstration too large: %s", mdpm_strerror(arc));
                { rc = MDPM_ERR_LIMIT; goto out; }
            }
        }
        pos = eol + 1;
        line++;
    }
out:
    index_free(ctx, &sx);
    index_free(ctx, &ax);
    return rc;
}

typedef struct load_args {
    const mdpm_rt_metric *m;
    mdpm_rt_demo *d;
} load_args;

static int parse_loaded(mdpm_ctx *ctx, const char *text, size_t len, const char *file, void *arg)
{
    load_args *la = arg;
    return mdpm_demo_parse(ctx, text, len, file, la->m, la->d);
}

int mdpm_demo_load(mdpm_ctx *ctx, const char *path, const mdpm_rt_metric *m, mdpm_rt_demo *d)
{
    load_args la = {m, d};
    return mdpm__load_text(ctx, path, parse_loaded, &la);
}

/* ---------------------------------------------------------- bandwidth */

int mdpm_loo_loglik(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double sigma,
                    double alpha, double *ll)
{
    size_t bytes = (size_t)m->n_actions * 2 * sizeof(mdpm_real);
    mdpm_real *nhat = mdpm__alloc(ctx, bytes), *pi = nhat ? nhat + m->n_actions : NULL;
    if (!nhat)
        return MDPM_ERR_NOMEM;
    double sum = 0;
    int rc = MDPM_OK;
    /* Leave out one occurrence at a time; all occurrences of one pair are
     * alike, so each pair contributes count * log pi_{-1}. */
    uint32_t len = d->len;
    mdpm_rt_sample *copy = mdpm__alloc(ctx, (size_t)(len ? len : 1) * sizeof *copy);
    if (!copy) {
        mdpm__free(ctx, nhat, bytes);
        return MDPM_ERR_NOMEM;
    }
    memcpy(copy, d->samples, (size_t)len * sizeof *copy);
    for (uint32_t k = 0; k < len && rc == MDPM_OK; k++) {
        uint32_t x = copy[k].pair / m->n_actions, a = copy[k].pair % m->n_actions;
        mdpm_rt_demo_remove(d, m, x, a);
        int r = mdpm_rt_classify(m, d, (mdpm_real)sigma, (mdpm_real)alpha, x, nhat, pi);
        mdpm_rt_demo_add(d, m, x, a);
        if (r < 0) {
            rc = r;
            break;
        }
        sum += copy[k].count * log(pi[a] > 0 ? (double)pi[a] : 1e-300);
    }
    /* remove/add may reorder samples; restore the caller's order */
    memcpy(d->samples, copy, (size_t)len * sizeof *copy);
    mdpm__free(ctx, copy, (size_t)(len ? len : 1) * sizeof *copy);
    mdpm__free(ctx, nhat, bytes);
    *ll = sum;
    return rc;
}

/* Spacing of the demonstrated states: twice the mean, over the distinct
 * demonstrated states, of the d* distance to the nearest other one (0 with
 * fewer than two).  O(k^2) look-ups for k distinct states. */
static int demo_spacing(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, double *out)
{
    size_t bytes = (size_t)(d->len ? d->len : 1) * sizeof(uint32_t);
    uint32_t *st = mdpm__alloc(ctx, bytes), k = 0;
    if (!st)
        return MDPM_ERR_NOMEM;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t x = d->samples[i].pair / m->n_actions, j = 0;
        while (j < k && st[j] != x)
            j++;
        if (j == k)
            st[k++] = x;
    }
    double sum = 0;
    for (uint32_t i = 0; i < k; i++) {
        double nn = INFINITY;
        for (uint32_t j = 0; j < k; j++) {
            double v = j == i ? INFINITY : (double)mdpm_rt_state_dist(m, st[i], st[j]);
            if (v < nn)
                nn = v;
        }
        sum += nn;
    }
    *out = k >= 2 ? 2 * sum / k : 0;
    mdpm__free(ctx, st, bytes);
    return MDPM_OK;
}

/* Does every demonstrated state with a strict majority label come out of
 * the classifier at `sigma` with that label among its top actions (not
 * outvoted)?  *keeps is 1 or 0.  O(k |A| len) kernels for k distinct states. */
static int keeps_labels(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, double sigma,
                        double alpha, int *keeps)
{
    uint32_t na = m->n_actions;
    size_t bytes = 2 * (size_t)na * sizeof(mdpm_real) + (size_t)na * sizeof(uint32_t);
    mdpm_real *nhat = mdpm__alloc(ctx, bytes), *pi = nhat ? nhat + na : NULL;
    if (!nhat)
        return MDPM_ERR_NOMEM;
    uint32_t *cnt = (uint32_t *)(void *)(pi + na);
    int rc = MDPM_OK;
    uint32_t states = 0, kept = 0;
    for (uint32_t i = 0; i < d->len && rc == MDPM_OK; i++) {
        uint32_t x = d->samples[i].pair / na, best = 0, j = 0;
        while (j < i && d->samples[j].pair / na != x)
            j++;
        if (j < i)
            continue; /* this state was checked at its first sample */
        memset(cnt, 0, na * sizeof *cnt);
        for (j = i; j < d->len; j++)
            if (d->samples[j].pair / na == x)
                cnt[d->samples[j].pair % na] += d->samples[j].count;
        int strict = 1;
        for (uint32_t a = 1; a < na; a++)
            if (cnt[a] > cnt[best])
                best = a, strict = 1;
            else if (cnt[a] == cnt[best])
                strict = 0;
        if (!strict)
            continue;
        int r = mdpm_rt_classify(m, d, (mdpm_real)sigma, (mdpm_real)alpha, x, nhat, pi);
        if (r < 0)
            rc = r;
        else
            /* among the top: a tie with an action the metric cannot tell
             * apart (D = 0 at this state) stays a tie at every sigma */
            kept += pi[best] >= pi[r] + (mdpm_real)(-MDPM_RT_TIE_TOL);
        states++;
    }
    *keeps = kept == states;
    mdpm__free(ctx, nhat, bytes);
    return rc;
}

int mdpm_sigma_choose(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double alpha,
                      mdpm_sigma_choice *c)
{
    double best = -INFINITY, bs = mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN - 1];
    if (!(alpha > 0)) {
        mdpm__diag(ctx, "", 0, 0, "--sigma auto needs alpha > 0 (the likelihood is -inf otherwise)");
        return MDPM_ERR_INVAL;
    }
    for (int i = 0; i < MDPM_SIGMA_GRID_LEN; i++) {
        double ll;
        int rc = mdpm_loo_loglik(ctx, m, d, mdpm_sigma_grid[i], alpha, &ll);
        if (rc)
            return rc;
        /* >= : among equal likelihoods prefer the larger, smoother sigma */
        if (ll >= best) {
            best = ll;
            bs = mdpm_sigma_grid[i];
        }
    }
    c->loo_sigma = bs;
    c->loo_ll = best;
    int rc = demo_spacing(ctx, m, d, &c->floor);
    if (rc)
        return rc;
    /* With few samples the likelihood is maximised by a sigma so small that
     * each label covers only its own pair (every left-out sample is far from
     * the rest, so any sigma explains it equally badly, and the smallest
     * wins by a rounding hair).  The floor keeps every demonstrated label
     * reaching at least its typical neighbour.  When most states are
     * demonstrated the opposite risk dominates: the spacing is small, but
     * neighbours still outvote a state's own label.  Then sigma is halved
     * (from the larger of the two, down to the grid's smallest value) until
     * every demonstrated state with a strict majority label keeps it. */
    uint32_t k = 0;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t j = 0;
        while (j < i && d->samples[j].pair / m->n_actions != d->samples[i].pair / m->n_actions)
            j++;
        k += j == i;
    }
    int dense = 2 * (uint64_t)k >= m->n_states;
    c->halved = 0;
    c->sigma = bs;
    for (double f = c->floor > bs ? c->floor : bs; f > mdpm_sigma_grid[0]; f /= 2, c->halved++) {
        int keeps = 1;
        if (dense && (rc = keeps_labels(ctx, m, d, f, alpha, &keeps)))
            return rc;
        if (keeps) {
            c->sigma = f;
            break;
        }
    }
    c->floored = c->sigma != bs;
    return MDPM_OK;
}

int mdpm_sigma_auto(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double alpha,
                    double *sigma, double *best_ll)
{
    mdpm_sigma_choice c;
    int rc = mdpm_sigma_choose(ctx, m, d, alpha, &c);
    if (rc)
        return rc;
    *sigma = c.sigma;
    if (best_ll)
        *best_ll = c.loo_ll;
    return MDPM_OK;
}

/* ---------------------------------------------------------- strategies */

static uint64_t splitmix(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double unif(uint64_t *s) { return (double)(splitmix(s) >> 11) / 9007199254740992.0; }

/* indexed by enum mdpm_query_strategy */
static const char *const strategy_names[] = {"variance", "random", "biased", "permutation", "eer", "runtime"};

int mdpm_query_strategy_parse(const char *s)
{
    for (int i = 0; i < (int)(sizeof strategy_names / sizeof strategy_names[0]); i++)
        if (!strcmp(s, strategy_names[i]))
            return i;
    return -1;
}

const char *mdpm_query_strategy_name(int strategy)
{
    int n = (int)(sizeof strategy_names / sizeof strategy_names[0]);
    return strategy >= 0 && strategy < n ? strategy_names[strategy] : NULL;
}

/* Which states a strategy may ask about: not demonstrated, and not a state
 * whose actions are all equivalent under the metric (D((x,a),(x,b)) = 0
 * for every a, b: an absorbing goal teaches nothing).  When no such state
 * is left, every informative state; when none is informative, all. */
static void eligible(const mdpm_rt_metric *m, const mdpm_rt_demo *d, uint8_t *ok)
{
    uint32_t n = m->n_states, na = m->n_actions, left = 0, informative = 0;
    for (uint32_t x = 0; x < n; x++) {
        ok[x] = 0;
        for (uint32_t a = 1; a < na && !ok[x]; a++)
            for (uint32_t b = 0; b < a && !ok[x]; b++)
                ok[x] = mdpm_rt_pair_dist(m, x * na + a, x * na + b) > 0;
        informative += ok[x];
    }
    for (uint32_t k = 0; k < d->len; k++) {
        uint32_t x = d->samples[k].pair / na;
        if (ok[x] == 1)
            ok[x] = 2; /* informative but demonstrated */
    }
    for (uint32_t x = 0; x < n; x++)
        left += ok[x] == 1;
    for (uint32_t x = 0; x < n; x++)
        ok[x] = left ? ok[x] == 1 : informative ? ok[x] != 0 : 1;
}

/* The learner's kernel in double, as the eer update adds it: for the
 * paper's member exactly the expression the query always used. */
static double kernel(const mdpm_rt_metric *m, const mdpm_rt_learner *l, uint32_t i, uint32_t j)
{
    if (l->member == MDPM_MEMBER_PAIRS)
        return exp(-(double)mdpm_rt_pair_dist(m, i, j) / (double)l->sigma);
    uint32_t na = m->n_actions;
    return i % na == j % na ? exp(-(double)mdpm_rt_hops(m, i / na, j / na) / (double)l->sigma) : 0;
}

/* One-step expected error reduction: the model's expected number of
 * misclassified states, sum_y (1 - max_b pi(y,b)), now minus its
 * expectation after the answer at x, the answer drawn from the model's own
 * posterior pi(x,.).  An answer (x,a) adds exp(-D((y,b),(x,a))/sigma) to
 * every nhat(y,b), so the update is exact without reclassifying.  Cost
 * O((n m)^2) kernels per call; n m values of scratch. */
/* The pseudo-count of the eer error model for the default learner's
 * kernels (docs/runtime.md), chosen on bench_learn's grid and clusters
 * among 0, 0.1, 0.3, 1, 3, 10, 30. */
#define EER_BETA 3.0

static int eer_scores(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d,
                      const mdpm_rt_learner *l, const uint8_t *ok, double *score)
{
    uint32_t n = m->n_states, na = m->n_actions;
    size_t N = (size_t)n * na, bytes = (N + 2 * (size_t)n + na) * sizeof(double) +
                                       2 * (size_t)na * sizeof(mdpm_real);
    double *nh = mdpm__alloc(ctx, bytes);
    if (!nh)
        return MDPM_ERR_NOMEM;
    double *tot = nh + N, *err = tot + n, *k = err + n;
    mdpm_real *rn = (mdpm_real *)(void *)(k + na), *rp = rn + na;
    double base = 0;
    /* The default learner's kernels are certain wherever one label
     * reaches, however faintly (a hops kernel of e^-5 against a prior of
     * 1e-3): their own posterior calls every state reached by one label
     * correct, and the query would not explore.  The error model adds
     * EER_BETA pseudo-counts per action (a unit of evidence is one
     * demonstrated sample), so states reached by little kernel mass stay
     * uncertain.  The paper's rule (uniform prior) keeps its own model. */
    double beta = l->member == MDPM_MEMBER_HOPS || l->prior == MDPM_PRIOR_LABELS ? EER_BETA : 0;
    for (uint32_t y = 0; y < n; y++) {
        int rc = mdpm_rt_classify_with(m, d, l, y, rn, rp);
        if (rc < 0) {
            mdpm__free(ctx, nh, bytes);
            return rc;
        }
        double t = 0, top = 0;
        for (uint32_t b = 0; b < na; b++) {
            nh[(size_t)y * na + b] = rn[b] + beta;
            t += rn[b] + beta;
            top = rn[b] + beta > top ? rn[b] + beta : top;
        }
        tot[y] = t;
        err[y] = t > 0 ? 1 - top / t : 1 - 1.0 / na;
        base += err[y];
    }
    for (uint32_t x = 0; x < n; x++) {
        score[x] = -INFINITY;
        if (!ok[x])
            continue;
        double expect = 0;
        for (uint32_t a = 0; a < na; a++) {
            size_t j = (size_t)x * na + a;
            double p = tot[x] > 0 ? nh[j] / tot[x] : 1.0 / na;
            if (!(p > 0))
                continue;
            double e = 0;
            for (uint32_t y = 0; y < n; y++) {
                double t = tot[y], top = 0;
                for (uint32_t b = 0; b < na; b++) {
                    k[b] = nh[(size_t)y * na + b] + kernel(m, l, y * na + b, (uint32_t)j);
                    t += k[b] - nh[(size_t)y * na + b];
                    top = k[b] > top ? k[b] : top;
                }
                e += t > 0 ? 1 - top / t : 1 - 1.0 / na;
            }
            expect += p * e;
        }
        score[x] = base - expect;
    }
    mdpm__free(ctx, nh, bytes);
    return MDPM_OK;
}

int mdpm_query_top(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
                   double sigma, double alpha, uint64_t seed, uint32_t k, uint32_t *states,
                   double *scores)
{
    mdpm_rt_learner l = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, (mdpm_real)sigma, (mdpm_real)alpha};
    if (!(sigma > 0 && sigma < INFINITY) && strategy != MDPM_QUERY_RANDOM &&
        strategy != MDPM_QUERY_PERMUTATION)
        return MDPM_ERR_INVAL;
    return mdpm_query_top_with(ctx, m, d, strategy, &l, seed, k, states, scores);
}

int mdpm_query_top_with(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
                        const mdpm_rt_learner *l, uint64_t seed, uint32_t k, uint32_t *states,
                        double *scores)
{
    uint32_t n = m->n_states;
    double sigma = (double)l->sigma;
    if (strategy < MDPM_QUERY_VARIANCE || strategy > MDPM_QUERY_RUNTIME)
        return MDPM_ERR_INVAL;
    if (strategy == MDPM_QUERY_RUNTIME) {
        /* exactly what firmware asks: mdpm_rt_query over every state */
        void *work = mdpm__alloc(ctx, mdpm_rt_workspace(m));
        if (!work)
            return MDPM_ERR_NOMEM;
        int rc = mdpm_rt_query_with(m, d, l, work);
        if (rc >= 0 && k > 0) {
            states[0] = (uint32_t)rc;
            if (scores) {
                int r = mdpm_rt_classify_with(m, d, l, (uint32_t)rc, work, NULL);
                scores[0] = r < 0 ? NAN : (double)mdpm_rt_variance(work, m->n_actions);
            }
        }
        mdpm__free(ctx, work, mdpm_rt_workspace(m));
        return rc < 0 ? rc : k > 0;
    }
    if ((strategy == MDPM_QUERY_EER || strategy == MDPM_QUERY_VARIANCE || strategy == MDPM_QUERY_RUNTIME ||
         strategy == MDPM_QUERY_BIASED) && !(sigma > 0 && sigma < INFINITY))
        return MDPM_ERR_INVAL;
    size_t bytes = (size_t)n * (2 * sizeof(double) + 1) + mdpm_rt_workspace(m) + sizeof(double);
    double *w = mdpm__alloc(ctx, bytes);
    if (!w)
        return MDPM_ERR_NOMEM;
    double *draw = w + n;
    void *work = draw + n;
    uint8_t *ok = (uint8_t *)work + mdpm_rt_workspace(m) + sizeof(double);
    eligible(m, d, ok);
    int rc = MDPM_OK, sampled = strategy == MDPM_QUERY_RANDOM || strategy == MDPM_QUERY_BIASED;
    uint64_t rs = seed;
    if (strategy == MDPM_QUERY_EER) {
        rc = eer_scores(ctx, m, d, l, ok, w);
    } else if (strategy == MDPM_QUERY_PERMUTATION) {
        /* Fisher-Yates on the state list; the score is n minus the position,
         * so the first eligible state of the permutation wins.  The
         * permutation depends on the seed only: successive queries with one
         * seed walk one fixed order. */
        uint32_t *perm = (uint32_t *)(void *)draw;
        for (uint32_t i = 0; i < n; i++)
            perm[i] = i;
        for (uint32_t i = n; i > 1; i--) {
            uint32_t j = (uint32_t)(unif(&rs) * i), t = perm[i - 1];
            perm[i - 1] = perm[j];
            perm[j] = t;
        }
        for (uint32_t i = 0; i < n; i++)
            w[perm[i]] = ok[perm[i]] ? (double)(n - i) : -INFINITY;
    } else {
        for (uint32_t x = 0; x < n && rc == MDPM_OK; x++) {
            w[x] = -INFINITY;
            if (!ok[x])
                continue;
            if (strategy == MDPM_QUERY_RANDOM) {
                w[x] = 1;
            } else if (strategy == MDPM_QUERY_BIASED) {
                /* weight 1 / sum_y exp(-d*(x,y)/sigma): few near neighbours first */
                double dens = 0;
                for (uint32_t y = 0; y < n; y++)
                    dens += exp(-(double)mdpm_rt_state_dist(m, x, y) / sigma);
                w[x] = 1 / dens;
            } else {
                mdpm_real *nhat = work;
                int r = mdpm_rt_classify_with(m, d, l, x, nhat, NULL);
                if (r < 0)
                    rc = r;
                else
                    w[x] = (double)mdpm_rt_variance(nhat, m->n_actions);
            }
        }
    }
    uint32_t got = 0;
    while (rc == MDPM_OK && got < k) {
        long pick = -1;
        if (sampled) {
            /* random, biased: draw in proportion to the weight, without
             * replacement for --top */
            double total = 0, acc = 0;
            for (uint32_t x = 0; x < n; x++)
                total += w[x] > 0 ? w[x] : 0;
            if (!(total > 0))
                break;
            double u = unif(&rs) * total;
            for (uint32_t x = 0; x < n; x++) {
                if (!(w[x] > 0))
                    continue;
                acc += w[x];
                pick = x;
                if (u < acc)
                    break;
            }
        } else {
            for (uint32_t x = 0; x < n; x++)
                if (w[x] > -INFINITY && (pick < 0 || w[x] > w[pick]))
                    pick = x;
        }
        if (pick < 0)
            break;
        states[got] = (uint32_t)pick;
        if (scores)
            scores[got] = w[pick];
        got++;
        w[pick] = -INFINITY;
    }
    mdpm__free(ctx, w, bytes);
    return rc < 0 ? rc : (int)got;
}

int mdpm_query(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
               double sigma, double alpha, uint64_t seed, uint32_t *state)
{
    int rc = mdpm_query_top(ctx, m, d, strategy, sigma, alpha, seed, 1, state, NULL);
    return rc < 0 ? rc : rc == 1 ? MDPM_OK : MDPM_ERR_INVAL;
}

int mdpm_decision(const mdpm_rt_metric *m, uint32_t x, const mdpm_real *pi)
{
    uint32_t na = m->n_actions, first = na;
    mdpm_real top = 0;
    for (uint32_t a = 0; a < na; a++)
        top = pi[a] > top ? pi[a] : top;
    top += (mdpm_real)(-MDPM_RT_TIE_TOL); /* as mdpm_rt_top_count() */
    for (uint32_t a = 0; a < na; a++) {
        if (!(pi[a] >= top))
            continue;
        if (first == na)
            first = a;
        else if (mdpm_rt_pair_dist(m, x * na + first, x * na + a) > 0)
            return -1; /* two top actions that differ: a real tie */
    }
    return (int)first;
}

/* Leave-one-out of the demonstration under one learner: every occurrence
 * left out in turn and its own label's probability summed. */
static int loo_label_mass(const mdpm_rt_metric *m, mdpm_rt_demo *d, const mdpm_rt_learner *l,
                          mdpm_real *nhat, double *out)
{
    uint32_t na = m->n_actions;
    double sum = 0;
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t p = d->samples[i].pair, c = d->samples[i].count, x = p / na, a = p % na;
        int rc = mdpm_rt_demo_remove(d, m, x, a);
        if (!rc) {
            rc = mdpm_rt_classify_with(m, d, l, x, nhat, nhat + na);
            int back = mdpm_rt_demo_add(d, m, x, a);
            if (!rc && back)
                rc = back;
        }
        if (rc < 0)
            return rc;
        sum += (double)c * (double)nhat[na + a];
        /* remove/add keeps the samples' set, not their order: find the pair again */
        for (uint32_t j = 0; j < d->len; j++)
            if (d->samples[j].pair == p && j != i) {
                mdpm_rt_sample t = d->samples[i];
                d->samples[i] = d->samples[j];
                d->samples[j] = t;
                break;
            }
    }
    *out = sum;
    return MDPM_OK;
}

static size_t mdpm_rt_goals_workspace_n(uint32_t n) { return (size_t)n * sizeof(mdpm_real); }

/* The goal member against the kernel just chosen, on the demonstration's
 * leave-one-out (mdpm_rt_goals_prefer); at least two states needed. */
static int goals_pick(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, mdpm_learner_why *why)
{
    int rc = mdpm_rt_goals_open(m, &why->g);
    if (rc == MDPM_ERR_NO_LEARNER)
        return MDPM_OK;
    if (rc)
        return rc;
    why->has_goals = 1;
    if (why->states < 2)
        return MDPM_OK;
    uint32_t na = m->n_actions;
    size_t wb = mdpm_rt_goals_workspace(m);
    mdpm_real *w = mdpm__alloc(ctx, wb), *work = mdpm__alloc(ctx, 2 * (size_t)na * sizeof *work);
    rc = !w || !work ? MDPM_ERR_NOMEM : mdpm_rt_goals_fit(&why->g, d, w);
    if (!rc)
        rc = mdpm_rt_goals_prefer(m, &why->g, d, &why->l, w, work);
    mdpm__free(ctx, work, 2 * (size_t)na * sizeof *work);
    if (rc == 1) {
        why->goals = 1;
        why->goal_w = w;
        return MDPM_OK;
    }
    mdpm__free(ctx, w, wb);
    return rc;
}

int mdpm_learner_pick(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, mdpm_learner_why *why)
{
    memset(why, 0, sizeof *why);
    mdpm_learner f;
    int rc = mdpm_learner_read(m, &f);
    if (rc)
        return rc;
    uint32_t na = m->n_actions;
    for (uint32_t i = 0; i < d->len; i++) { /* as mdpm_rt_learner_of counts them */
        uint32_t x = d->samples[i].pair / na, seen = 0;
        for (uint32_t j = 0; j < i && !seen; j++)
            seen = d->samples[j].pair / na == x;
        why->states += !seen;
    }
    const mdpm_learner_row *w = mdpm_learner_row_for(&f, why->states);
    why->file_member = w->member;
    why->undecided = w->undecided;
    why->sigma_hops = w->sigma_hops;
    why->sigma_pairs = w->sigma_pairs;
    why->score_hops = f.score_hops;
    why->score_pairs = f.score_pairs;
    why->score_se = f.score_se;
    why->l.member = w->member;
    why->l.prior = f.prior;
    why->l.sigma = (mdpm_real)(w->member == MDPM_MEMBER_HOPS ? w->sigma_hops : w->sigma_pairs);
    why->l.alpha = (mdpm_real)f.alpha;
    if (!why->undecided || why->states < 2)
        return goals_pick(ctx, m, d, why);
    /* the simulation could not tell the members apart: the demonstration's
     * own leave-one-out decides, the file's member on a tie */
    mdpm_real *nhat = mdpm__alloc(ctx, 2 * (size_t)na * sizeof *nhat);
    if (!nhat)
        return MDPM_ERR_NOMEM;
    mdpm_rt_learner lh = why->l, lp = why->l;
    lh.member = MDPM_MEMBER_HOPS;
    lh.sigma = (mdpm_real)w->sigma_hops;
    lp.member = MDPM_MEMBER_PAIRS;
    lp.sigma = (mdpm_real)w->sigma_pairs;
    rc = loo_label_mass(m, d, &lh, nhat, &why->loo_hops);
    if (!rc)
        rc = loo_label_mass(m, d, &lp, nhat, &why->loo_pairs);
    mdpm__free(ctx, nhat, 2 * (size_t)na * sizeof *nhat);
    if (rc)
        return rc;
    why->challenged = 1;
    if (why->loo_hops > why->loo_pairs)
        why->l = lh;
    else if (why->loo_pairs > why->loo_hops)
        why->l = lp;
    return goals_pick(ctx, m, d, why);
}

void mdpm_learner_why_free(mdpm_ctx *ctx, mdpm_learner_why *why)
{
    if (why->goal_w)
        mdpm__free(ctx, why->goal_w, mdpm_rt_goals_workspace_n(why->g.n_states));
    why->goal_w = NULL;
    why->goals = 0;
}

int mdpm_learner_classify(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why,
                          uint32_t x, mdpm_real *nhat, mdpm_real *pi)
{
    if (!why->goals)
        return mdpm_rt_classify_with(m, d, &why->l, x, nhat, pi);
    int rc = mdpm_rt_goals_classify(&why->g, why->goal_w, x, pi);
    for (uint32_t a = 0; rc >= 0 && a < m->n_actions; a++)
        nhat[a] = pi[a];
    return rc;
}

int mdpm_learner_decision(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why,
                          uint32_t x, const mdpm_real *pi, mdpm_real *scratch)
{
    uint32_t na = m->n_actions;
    if (why->goals) {
        /* tied actions are optimal for every likely goal: the kernel, then
         * the lowest index, picks one */
        if (mdpm_rt_classify_with(m, d, &why->l, x, scratch, scratch + na) < 0)
            return -1;
        mdpm_real top = 0;
        for (uint32_t a = 0; a < na; a++)
            top = pi[a] > top ? pi[a] : top;
        top += (mdpm_real)(-MDPM_RT_TIE_TOL);
        int pick = -1;
        for (uint32_t a = 0; a < na; a++)
            if (pi[a] >= top && (pick < 0 || scratch[na + a] > scratch[na + (uint32_t)pick]))
                pick = (int)a;
        return pick;
    }
    int dec = mdpm_decision(m, x, pi);
    if (dec >= 0 || why->l.member != MDPM_MEMBER_HOPS || !(why->sigma_pairs > 0))
        return dec;
    /* a tie of the hops kernel (equidistant samples with different labels):
     * the pairs kernel, which knows where each action leads, breaks it among
     * the tied actions */
    mdpm_rt_learner lp = why->l;
    lp.member = MDPM_MEMBER_PAIRS;
    lp.sigma = (mdpm_real)why->sigma_pairs;
    if (mdpm_rt_classify_with(m, d, &lp, x, scratch, scratch + na) < 0)
        return -1;
    mdpm_real top = 0, best = -1;
    for (uint32_t a = 0; a < na; a++)
        top = pi[a] > top ? pi[a] : top;
    top += (mdpm_real)(-MDPM_RT_TIE_TOL);
    int pick = -1, tie = 0;
    for (uint32_t a = 0; a < na; a++) {
        if (!(pi[a] >= top))
            continue;
        mdpm_real v = scratch[na + a];
        if (pick < 0 || v > best + (mdpm_real)MDPM_RT_TIE_TOL) {
            pick = (int)a, best = v, tie = 0;
        } else if (!(v < best + (mdpm_real)(-MDPM_RT_TIE_TOL))) {
            /* tied again: still a decision when one action in effect */
            tie |= mdpm_rt_pair_dist(m, x * na + (uint32_t)pick, x * na + a) > 0;
        }
    }
    return tie ? -1 : pick;
}

int mdpm_query_top_goals(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why, uint32_t k,
                         uint32_t *states, double *scores)
{
    if (!why->goals || k == 0 || !scores)
        return MDPM_ERR_INVAL;
    uint32_t n = m->n_states, na = m->n_actions, got = 0;
    mdpm_real pi[MDPM_GOALS_QUERY_ACTIONS];
    if (na > MDPM_GOALS_QUERY_ACTIONS)
        return MDPM_ERR_LIMIT;
    /* every state's expected error 1 - max_a pi, the largest first (the
     * lower index on ties); demonstrated states only after all others, as
     * every strategy */
    for (uint32_t pass = 0; pass < 2; pass++) {
        uint32_t base = got;
        for (uint32_t x = 0; x < n; x++) {
            uint32_t shown = 0;
            for (uint32_t i = 0; i < d->len && !shown; i++)
                shown = d->samples[i].pair / na == x;
            if (shown != pass)
                continue;
            double e = (double)mdpm_rt_goals_error(m, &why->g, why->goal_w, x, pi);
            if (e < 0)
                return MDPM_ERR_RANGE;
            if (got == k && (k - 1 < base || !(e > scores[k - 1])))
                continue;
            uint32_t at = got < k ? got : k - 1;
            for (; at > base && scores[at - 1] < e; at--) {
                states[at] = states[at - 1];
                scores[at] = scores[at - 1];
            }
            states[at] = x;
            scores[at] = e;
            got += got < k;
        }
    }
    return (int)got;
}
