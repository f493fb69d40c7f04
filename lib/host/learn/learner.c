/* SPDX-License-Identifier: MIT */
/*
 * learner.c -- the compiler's choice of the default learner (docs/runtime.md,
 * "The default learner"): goal tasks simulated on the model, every
 * candidate kernel scored (run_tasks()), the member and bandwidths picked
 * (pick_rows()), the goal table (goal_table()).  The file section it
 * becomes is learner_file.c's.
 *
 * Why simulate: which kernel generalizes a demonstration is a property of
 * the model (do action labels mean the same thing in neighbouring states,
 * or only where they lead?), and the handful of demonstrated samples is
 * far too few to decide it by leave-one-out.  The model is known, so the
 * compiler draws goal tasks on it, solves them, draws demonstrations of
 * several sizes and measures each candidate on the states they leave out.
 * No reward of the model is read: the tasks' rewards are drawn.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/internal.h"
#include "mdpm/mdpm_format.h"

static const double hops_sigmas[] = {0.3, 1.0, 3.0};  /* in hops */
static const double pairs_sigmas[] = {0.2, 1.0, 3.0}; /* times the median d* */
static const double row_fracs[] = {0.05, 0.1, 0.2, 0.4, 0.7};
#define N_SIG 3
#define N_CAND (2 * N_SIG)
#define TASKS 24
#define EVAL_MAX 256
#define ALPHA 1e-3
#define TIE 1e-7
#define GOAL_EPS 0.1 /* the goal member's demonstrator error rate */

void mdpm_learner_opts_default(mdpm_learner_opts *o)
{
    o->tasks = TASKS;
    o->seed = 1;
    o->eval_max = EVAL_MAX;
}

/* Hop counts in the undirected support graph, the strict upper triangle. */
static int hops_compute(mdpm_ctx *ctx, const mdpm_model *md, uint32_t *tri, uint32_t *hmax)
{
    uint32_t n = md->n_states, na = md->n_actions;
    size_t N = (size_t)n * na, ne = 0;
    for (size_t p = 0; p < N; p++)
        for (uint32_t y = 0; y < n; y++)
            ne += md->P[p * n + y] > 0 && y != p / na;
    size_t *start = mdpm__alloc(ctx, mdpm__mul(n + 1u, sizeof *start));
    uint32_t *adj = mdpm__alloc(ctx, mdpm__mul(2 * ne + 1, sizeof *adj));
    uint32_t *dist = mdpm__alloc(ctx, mdpm__mul(n, sizeof *dist));
    uint32_t *queue = mdpm__alloc(ctx, mdpm__mul(n, sizeof *queue));
    int rc = MDPM_OK;
    if (!start || !adj || !dist || !queue) {
        rc = MDPM_ERR_NOMEM;
        goto out;
    }
    memset(start, 0, (n + 1u) * sizeof *start);
    for (size_t p = 0; p < N; p++)
        for (uint32_t y = 0, x = (uint32_t)(p / na); y < n; y++)
            if (md->P[p * n + y] > 0 && y != x) {
                start[x + 1]++;
                start[y + 1]++;
            }
    for (uint32_t x = 0; x < n; x++)
        start[x + 1] += start[x];
    {
        size_t *fill = mdpm__alloc(ctx, mdpm__mul(n, sizeof *fill));
        if (!fill) {
            rc = MDPM_ERR_NOMEM;
            goto out;
        }
        memcpy(fill, start, n * sizeof *fill);
        for (size_t p = 0; p < N; p++)
            for (uint32_t y = 0, x = (uint32_t)(p / na); y < n; y++)
                if (md->P[p * n + y] > 0 && y != x) {
                    adj[fill[x]++] = y;
                    adj[fill[y]++] = x;
                }
        mdpm__free(ctx, fill, n * sizeof *fill);
    }
    uint32_t far = 0, unreach = 0;
    for (uint32_t s = 0; s < n; s++) {
        for (uint32_t y = 0; y < n; y++)
            dist[y] = UINT32_MAX;
        uint32_t head = 0, tail = 0;
        dist[s] = 0;
        queue[tail++] = s;
        while (head < tail) {
            uint32_t u = queue[head++];
            for (size_t e = start[u]; e < start[u + 1]; e++)
                if (dist[adj[e]] == UINT32_MAX) {
                    dist[adj[e]] = dist[u] + 1;
                    queue[tail++] = adj[e];
                }
        }
        for (uint32_t y = s + 1; y < n; y++) {
            uint32_t v = dist[y];
            if (v == UINT32_MAX)
                unreach = 1;
            else if (v > far)
                far = v;
            tri[mdpm_tri_index(n, s, y)] = v;
        }
    }
    *hmax = far + unreach ? far + unreach : 1;
    for (size_t k = 0; n > 1 && k < (size_t)n * (n - 1) / 2; k++)
        if (tri[k] == UINT32_MAX)
            tri[k] = *hmax;
out:
    mdpm__free(ctx, start, (n + 1u) * sizeof *start);
    mdpm__free(ctx, adj, (2 * ne + 1) * sizeof *adj);
    mdpm__free(ctx, dist, n * sizeof *dist);
    mdpm__free(ctx, queue, n * sizeof *queue);
    return rc;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Median of the positive d* values, from at most 65536 of them taken at a
 * fixed stride (deterministic); 1 when there are none. */
static double dstar_median(mdpm_ctx *ctx, const mdpm_metric *mt)
{
    size_t T = (size_t)mt->n_states * (mt->n_states - 1) / 2, stride = T / 65536 + 1, k = 0;
    double *v = mdpm__alloc(ctx, mdpm__mul(T / stride + 1, sizeof *v)), med = 1;
    if (!v)
        return 1;
    for (size_t i = 0; i < T; i += stride)
        if (mt->d[i] > 0)
            v[k++] = mt->d[i];
    if (k) {
        qsort(v, k, sizeof *v, cmp_double);
        med = v[k / 2];
    }
    mdpm__free(ctx, v, (T / stride + 1) * sizeof *v);
    return med;
}

typedef struct sim {
    const mdpm_model *md;
    const mdpm_metric *mt;
    const uint32_t *hops;
    uint32_t n, na;
    double gamma, scale;
    /* P's rows, sparse */
    uint32_t *rs, *succ;
    double *prob;
    double *V, *Q;
    unsigned char *opt;
} sim;

/* Value iteration for the task "reach g": g absorbing for the task with a
 * reward of 1 per step there, 0 elsewhere (absorb = 1, the simulation's),
 * or "reward 1 in g" under the model's own dynamics (absorb = 0, the goal
 * table's); fills the optimal sets. */
static void solve_goal(sim *s, uint32_t g, int absorb)
{
    uint32_t n = s->n, na = s->na;
    for (uint32_t x = 0; x < n; x++)
        s->V[x] = 0;
    for (uint32_t it = 0; it < 100000; it++) {
        double ch = 0;
        for (uint32_t x = 0; x < n; x++) {
            double best = -HUGE_VAL;
            for (uint32_t a = 0; a < na; a++) {
                size_t p = (size_t)x * na + a;
                double q = 0;
                if (x == g && absorb) /* a self-loop for the task */
                    q = s->V[g];
                else
                    for (uint32_t e = s->rs[p]; e < s->rs[p + 1]; e++)
                        q += s->prob[e] * s->V[s->succ[e]];
                q = (x == g) + s->gamma * q;
                s->Q[p] = q;
                if (q > best)
                    best = q;
            }
            double d = fabs(best - s->V[x]);
            if (d > ch)
                ch = d;
            s->V[x] = best; /* Gauss-Seidel: converges at least as fast */
        }
        if (ch < 1e-11)
            break;
    }
    for (uint32_t x = 0; x < n; x++) {
        double best = -HUGE_VAL;
        for (uint32_t a = 0; a < na; a++)
            if (s->Q[(size_t)x * na + a] > best)
                best = s->Q[(size_t)x * na + a];
        for (uint32_t a = 0; a < na; a++)
            s->opt[(size_t)x * na + a] = s->Q[(size_t)x * na + a] >= best - TIE * (fabs(best) > 1 ? fabs(best) : 1);
    }
}

static uint32_t hop_of(const sim *s, uint32_t x, uint32_t y)
{
    if (x == y)
        return 0;
    return x < y ? s->hops[mdpm_tri_index(s->n, x, y)] : s->hops[mdpm_tri_index(s->n, y, x)];
}

/* Score every candidate at one eval state: adds 1 to hit[c] when the
 * candidate's unique argmax is optimal there.  nh is N_CAND * na scratch. */
static void eval_state(const sim *s, uint32_t x, const uint32_t *dx, const uint32_t *db, uint32_t k,
                       const double *prior, double *nh, double *hit)
{
    uint32_t na = s->na;
    for (uint32_t c = 0; c < N_CAND; c++)
        for (uint32_t a = 0; a < na; a++)
            nh[c * na + a] = prior[a];
    for (uint32_t i = 0; i < k; i++) {
        double h = hop_of(s, x, dx[i]);
        for (uint32_t c = 0; c < N_SIG; c++)
            nh[c * na + db[i]] += mdpm__kernel(h, hops_sigmas[c]);
        uint32_t j = dx[i] * na + db[i];
        for (uint32_t a = 0; a < na; a++) {
            double D = mdpm_metric_pair(s->mt, x * na + a, j) / s->scale;
            for (uint32_t c = 0; c < N_SIG; c++)
                nh[(N_SIG + c) * na + a] += mdpm__kernel(D, pairs_sigmas[c]);
        }
    }
    for (uint32_t c = 0; c < N_CAND; c++) {
        const double *v = nh + c * na;
        uint32_t best = 0, first = na, tie = 0;
        for (uint32_t a = 1; a < na; a++)
            if (v[a] > v[best])
                best = a;
        /* mdpm_decision()'s rule: top actions that are one action in effect
         * at x (D = 0) are a decision, the lowest of them */
        for (uint32_t a = 0; a < na && !tie; a++) {
            if (!(v[a] >= v[best] - 1e-12 * v[best]))
                continue;
            if (first == na)
                first = a;
            else
                tie = mdpm_metric_pair(s->mt, x * na + first, x * na + a) > 0;
        }
        if (tie && c < N_SIG) {
            /* mdpm_learner_decision()'s: the pairs kernel (middle bandwidth)
             * breaks a hops tie among the tied actions */
            const double *w2 = nh + (N_SIG + 1) * na;
            uint32_t pick = na, again = 0;
            for (uint32_t a = 0; a < na; a++) {
                if (!(v[a] >= v[best] - 1e-12 * v[best]))
                    continue;
                if (pick == na || w2[a] > w2[pick] * (1 + 1e-12))
                    pick = a, again = 0;
                else if (!(w2[a] < w2[pick] * (1 - 1e-12)))
                    again = 1;
            }
            if (!again)
                tie = 0, first = pick;
        }
        if (!tie && s->opt[(size_t)x * na + first])
            hit[c] += 1;
    }
}

/* The simulated tasks: each a goal, demonstrations of each size drawn from
 * its optimal actions, every candidate kernel scored on the states left
 * (ty->acc, ty->per, ty->seen_t, ty->evals). */
typedef struct tally {
    uint32_t ks[5], R;        /* demonstration sizes */
    double acc[5][N_CAND];    /* hits per size and candidate, then rates */
    double evals[5];
    double *per;              /* per task, size and candidate: the hit rate */
    unsigned char *seen_t;    /* per task and size: scored */
} tally;

typedef struct scratch {
    uint32_t *perm, *dx, *db, *optl;
    double *prior, *nh;
} scratch;

static void run_tasks(sim *s, const mdpm_learner_opts *o, const uint32_t *live, uint32_t L, scratch *w,
                      tally *ty)
{
    uint32_t n = s->n, na = s->na, R = ty->R;
    const uint32_t *ks = ty->ks;
    uint32_t *perm = w->perm, *dx = w->dx, *db = w->db, *optl = w->optl;
    double *prior = w->prior, *nh = w->nh, *evals = ty->evals, *per = ty->per;
    unsigned char *seen_t = ty->seen_t;
    double (*acc)[N_CAND] = ty->acc;
    uint64_t rng = o->seed;
    /* absorbing states: where the model's episodes end, the natural goals */
    uint32_t nab = n - L;
    for (uint32_t t = 0; t < o->tasks && R; t++) {
        /* half the tasks end in one of the model's absorbing states (when
         * it has any), the others in a uniformly drawn state made absorbing
         * for the task */
        uint32_t g = nab && mdpm_rng_uniform(&rng) < 0.5 ? live[L + mdpm_rng_below(&rng, nab)]
                                                         : mdpm_rng_below(&rng, n);
        solve_goal(s, g, 1);
        /* the live states other than the goal: demonstrated or scored */
        uint32_t Lg = 0;
        for (uint32_t i = 0; i < L; i++)
            if (live[i] != g)
                perm[Lg++] = live[i];
        for (uint32_t r = 0; r < R; r++) {
            uint32_t k = ks[r] < Lg ? ks[r] : Lg - 1;
            if (!Lg || !k)
                continue;
            for (uint32_t i = 0; i < Lg; i++) { /* full shuffle: demo first, eval after */
                uint32_t j = i + mdpm_rng_below(&rng, Lg - i), tmp = perm[i];
                perm[i] = perm[j];
                perm[j] = tmp;
            }
            for (uint32_t a = 0; a < na; a++)
                prior[a] = 0;
            for (uint32_t i = 0; i < k; i++) {
                uint32_t x = perm[i], c = 0;
                for (uint32_t a = 0; a < na; a++)
                    if (s->opt[(size_t)x * na + a])
                        optl[c++] = a;
                dx[i] = x;
                db[i] = optl[mdpm_rng_below(&rng, c)];
                prior[db[i]] += 1;
            }
            for (uint32_t a = 0; a < na; a++) /* MDPM_PRIOR_LABELS */
                prior[a] = ALPHA * na * (prior[a] + 1.0 / na) / (k + 1.0);
            uint32_t ev = Lg - k < o->eval_max ? Lg - k : o->eval_max;
            double hit[N_CAND] = {0};
            for (uint32_t i = 0; i < ev; i++)
                eval_state(s, perm[k + i], dx, db, k, prior, nh, hit);
            for (uint32_t c = 0; c < N_CAND; c++) {
                acc[r][c] += hit[c];
                per[((size_t)t * 5 + r) * N_CAND + c] = hit[c] / ev;
            }
            evals[r] += ev;
            seen_t[(size_t)t * 5 + r] = 1;
        }
    }
}

/* The member (hops or pairs) and each size's bandwidths from the tally,
 * into out's rows. */
static void pick_rows(const sim *s, const mdpm_learner_opts *o, tally *ty, mdpm_learner *out)
{
    uint32_t n = s->n, R = ty->R;
    const uint32_t *ks = ty->ks;
    const double *evals = ty->evals, *per = ty->per;
    const unsigned char *seen_t = ty->seen_t;
    double (*acc)[N_CAND] = ty->acc;
    /* the family by its best bandwidths pooled over every size: the member
     * is a property of the model, and pooling keeps one noisy size from
     * deciding it; then each size's bandwidth within the family */
    double fam[2] = {0, 0};
    for (uint32_t r = 0; r < R; r++)
        for (uint32_t f = 0; f < 2; f++) {
            double b = 0;
            for (uint32_t c = 0; c < N_SIG; c++) {
                acc[r][f * N_SIG + c] = evals[r] > 0 ? acc[r][f * N_SIG + c] / evals[r] : 0;
                if (acc[r][f * N_SIG + c] > b)
                    b = acc[r][f * N_SIG + c];
            }
            fam[f] += b / R;
        }
    uint32_t member = fam[0] > fam[1] ? MDPM_MEMBER_HOPS : MDPM_MEMBER_PAIRS;
    out->score_hops = fam[0];
    out->score_pairs = fam[1];
    /* each row's best bandwidth per member, then the standard error of the
     * members' difference over the tasks (paired: the same demonstrations) */
    uint32_t bh[5] = {0}, bp[5] = {0};
    for (uint32_t r = 0; r < R; r++) {
        bh[r] = 1, bp[r] = N_SIG + 1; /* ties: the middle bandwidth */
        for (uint32_t c = 0; c < N_SIG; c++) {
            if (acc[r][c] > acc[r][bh[r]])
                bh[r] = c;
            if (acc[r][N_SIG + c] > acc[r][bp[r]])
                bp[r] = N_SIG + c;
        }
    }
    double dsum = 0, dsq = 0;
    uint32_t nt = 0;
    for (uint32_t t = 0; t < o->tasks && R; t++) {
        double d = 0;
        uint32_t c = 0;
        for (uint32_t r = 0; r < R; r++)
            if (seen_t[(size_t)t * 5 + r]) {
                const double *pt = per + ((size_t)t * 5 + r) * N_CAND;
                d += pt[bh[r]] - pt[bp[r]];
                c++;
            }
        if (c) {
            d /= c;
            dsum += d, dsq += d * d, nt++;
        }
    }
    double se = 0;
    if (nt > 1) {
        double mean = dsum / nt, var = (dsq - nt * mean * mean) / (nt - 1);
        se = var > 0 ? sqrt(var / nt) : 0;
    }
    out->score_se = se > 1 ? 1 : se;
    int undecided = fabs(fam[0] - fam[1]) < 2 * se;
    out->tasks = R ? o->tasks : 0;
    out->prior = MDPM_PRIOR_LABELS;
    out->alpha = ALPHA;
    out->n_states = n;
    out->rows = R ? R : 1;
    for (uint32_t r = 0; r < R; r++) {
        mdpm_learner_row *w = &out->row[r];
        w->member = member;
        w->undecided = undecided;
        w->sigma_hops = hops_sigmas[bh[r]];
        /* the stored pairs bandwidth: the better of 1 and 3 times the median
         * d*.  0.2 takes part in the member's score, but on the tuning worlds'
         * real tasks (rand30, lake4, taxi3) it was never the best bandwidth
         * at any size, 0.3-28 points below the better of these two, while
         * the simulation favours it on random MDPs (docs/results.md) */
        uint32_t bq = acc[r][2 * N_SIG - 1] > acc[r][N_SIG + 1] ? 2 * N_SIG - 1 : N_SIG + 1;
        w->sigma_pairs = pairs_sigmas[bq - N_SIG] * s->scale;
        w->score_hops = acc[r][bh[r]];
        w->score_pairs = acc[r][bp[r]];
        w->k_max = r + 1 < R ? (uint32_t)floor(sqrt((double)ks[r] * ks[r + 1])) : UINT32_MAX;
    }
    if (!R) { /* fewer than two live states: nothing to learn from a simulation */
        out->row[0].member = MDPM_MEMBER_PAIRS;
        out->row[0].sigma_hops = 1;
        out->row[0].sigma_pairs = s->scale;
        out->row[0].k_max = UINT32_MAX;
    }
}

/* The goal table: every state's "reward 1 there" task, solved once here
 * so that a demonstration only has to say which (docs/runtime.md). */
static int goal_table(mdpm_ctx *ctx, sim *s, mdpm_learner *out)
{
    uint32_t n = s->n, na = s->na;
    size_t N = (size_t)n * na;
    {
        size_t gb = ((size_t)n * n * na + 7) / 8;
        uint8_t *gt = mdpm__alloc(ctx, gb);
        if (!gt) {
            return MDPM_ERR_NOMEM;
        }
        memset(gt, 0, gb);
        for (uint32_t g = 0; g < n; g++) {
            solve_goal(s, g, 0);
            for (size_t i = 0; i < N; i++)
                if (s->opt[i]) {
                    size_t b = (size_t)g * N + i;
                    gt[b >> 3] |= (uint8_t)(1u << (b & 7));
                }
        }
        out->goals = gt;
        out->has_goals = 1;
        out->goal_bytes = gb;
        out->goal_eps = GOAL_EPS;
    }
    return MDPM_OK;
}

int mdpm_learner_choose(mdpm_ctx *ctx, const mdpm_model *md, const mdpm_metric *mt,
                        const mdpm_learner_opts *o, mdpm_learner *out)
{
    mdpm_learner_opts def;
    if (!o) {
        mdpm_learner_opts_default(&def);
        o = &def;
    }
    memset(out, 0, sizeof *out);
    uint32_t n = md->n_states, na = md->n_actions;
    if (!mt->D || n != mt->n_states || na != mt->n_actions || o->tasks == 0 || o->eval_max == 0) {
        mdpm__diag(ctx, NULL, 0, 0, "learner: the metric does not match the model (or no tasks)");
        return MDPM_ERR_INVAL;
    }
    size_t T = (size_t)n * (n - 1) / 2, N = (size_t)n * na;
    sim s = {md, mt, NULL, n, na, 0, 1, NULL, NULL, NULL, NULL, NULL, NULL};
    s.gamma = mt->gamma < 0.5 ? 0.5 : mt->gamma > 0.95 ? 0.95 : mt->gamma;
    size_t nnz = 0;
    for (size_t i = 0; i < N * n; i++)
        nnz += md->P[i] > 0;
    uint32_t *hops = mdpm__alloc(ctx, mdpm__mul(T + 1, sizeof *hops));
    uint32_t *live = mdpm__alloc(ctx, mdpm__mul(n, sizeof *live)), *perm = mdpm__alloc(ctx, mdpm__mul(n, sizeof *perm));
    uint32_t *dx = mdpm__alloc(ctx, mdpm__mul(n, sizeof *dx)), *db = mdpm__alloc(ctx, mdpm__mul(n, sizeof *db));
    uint32_t *optl = mdpm__alloc(ctx, mdpm__mul(na, sizeof *optl));
    s.rs = mdpm__alloc(ctx, mdpm__mul(N + 1, sizeof *s.rs));
    s.succ = mdpm__alloc(ctx, mdpm__mul(nnz + 1, sizeof *s.succ));
    s.prob = mdpm__alloc(ctx, mdpm__mul(nnz + 1, sizeof *s.prob));
    s.V = mdpm__alloc(ctx, mdpm__mul(n, sizeof *s.V));
    s.Q = mdpm__alloc(ctx, mdpm__mul(N, sizeof *s.Q));
    s.opt = mdpm__alloc(ctx, N ? N : 1);
    double *nh = mdpm__alloc(ctx, mdpm__mul((size_t)N_CAND * na, sizeof *nh));
    double *prior = mdpm__alloc(ctx, mdpm__mul(na, sizeof *prior));
    size_t nper = (size_t)(o->tasks ? o->tasks : 1) * 5;
    double *per = mdpm__alloc(ctx, mdpm__mul(nper * N_CAND, sizeof *per));
    unsigned char *seen_t = mdpm__alloc(ctx, nper);
    int rc = MDPM_OK;
    if (!hops || !live || !perm || !dx || !db || !optl || !s.rs || !s.succ || !s.prob || !s.V || !s.Q ||
        !s.opt || !nh || !prior || !per || !seen_t) {
        rc = MDPM_ERR_NOMEM;
        goto out;
    }
    memset(seen_t, 0, nper); /* a row a task skips (too few states) has no score */
    memset(per, 0, nper * N_CAND * sizeof *per);
    if ((rc = hops_compute(ctx, md, hops, &out->hop_max)))
        goto out;
    s.hops = hops;
    s.scale = dstar_median(ctx, mt);
    {
        size_t e = 0;
        for (size_t p = 0; p < N; p++) {
            s.rs[p] = (uint32_t)e;
            for (uint32_t y = 0; y < n; y++)
                if (md->P[p * n + y] > 0) {
                    s.succ[e] = y;
                    s.prob[e++] = md->P[p * n + y];
                }
        }
        s.rs[N] = (uint32_t)e;
    }
    /* live states first (some action leaves with positive probability),
     * then the absorbing ones: live[L..n) */
    uint32_t L = 0, A = n;
    for (uint32_t x = 0; x < n; x++) {
        int absorbing = 1;
        for (uint32_t a = 0; a < na && absorbing; a++)
            absorbing = md->P[((size_t)x * na + a) * n + x] == 1.0;
        if (!absorbing)
            live[L++] = x;
        else
            live[--A] = x;
    }
    /* demonstration sizes */
    tally ty = {{0}, 0, {{0}}, {0}, per, seen_t};
    scratch w = {perm, dx, db, optl, prior, nh};
    uint32_t *ks = ty.ks, R = 0;
    for (uint32_t r = 0; r < 5 && L >= 2; r++) {
        double v = row_fracs[r] * L;
        uint32_t k = v < 1 ? 1 : (uint32_t)(v + 0.5);
        if (k > L - 1)
            k = L - 1;
        if (!R || k > ks[R - 1])
            ks[R++] = k;
    }
    ty.R = R;
    memset(&ty.acc, 0, sizeof ty.acc);
    run_tasks(&s, o, live, L, &w, &ty);
    pick_rows(&s, o, &ty, out);
    if (R && n <= MDPM_GOALS_MAX_STATES && (rc = goal_table(ctx, &s, out)))
        goto out;
    out->hops = hops;
    hops = NULL;
out:
    mdpm__free(ctx, hops, (T + 1) * sizeof *hops);
    mdpm__free(ctx, live, n * sizeof *live);
    mdpm__free(ctx, perm, n * sizeof *perm);
    mdpm__free(ctx, dx, n * sizeof *dx);
    mdpm__free(ctx, db, n * sizeof *db);
    mdpm__free(ctx, optl, na * sizeof *optl);
    mdpm__free(ctx, s.rs, (N + 1) * sizeof *s.rs);
    mdpm__free(ctx, s.succ, (nnz + 1) * sizeof *s.succ);
    mdpm__free(ctx, s.prob, (nnz + 1) * sizeof *s.prob);
    mdpm__free(ctx, s.V, n * sizeof *s.V);
    mdpm__free(ctx, s.Q, N * sizeof *s.Q);
    mdpm__free(ctx, s.opt, N ? N : 1);
    mdpm__free(ctx, nh, (size_t)N_CAND * na * sizeof *nh);
    mdpm__free(ctx, prior, na * sizeof *prior);
    mdpm__free(ctx, per, nper * N_CAND * sizeof *per);
    mdpm__free(ctx, seen_t, nper);
    if (rc == MDPM_ERR_NOMEM)
        mdpm__diag(ctx, NULL, 0, 0, "learner: out of memory");
    return rc;
}

void mdpm_learner_free(mdpm_ctx *ctx, mdpm_learner *l)
{
    if (l->hops) {
        size_t T = (size_t)l->n_states * (l->n_states - 1) / 2;
        mdpm__free(ctx, l->hops, (T + 1) * sizeof *l->hops);
    }
    l->hops = NULL;
    if (l->goals)
        mdpm__free(ctx, l->goals, l->goal_bytes);
    l->goals = NULL;
}
