/* SPDX-License-Identifier: MIT */
/*
 * libxp.c -- the metrics, the kernel classifier, baselines and GIRL for
 * the experiment harness (xp.h); solving and demonstrations are the
 * library's (lib/host/plan/plan.c).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/internal.h" /* mdpm__kernel() */
#include "xp.h"

/* ---------------------------------------------------------------- metrics */

int xp_dist_alloc(xp_dist *d, uint32_t n, uint32_t m)
{
    d->n = n;
    d->m = m;
    d->N = n * m;
    d->D = malloc((size_t)d->N * d->N * sizeof *d->D);
    return d->D ? MDPM_OK : MDPM_ERR_NOMEM;
}

void xp_dist_free(xp_dist *d)
{
    free(d->D);
    d->D = NULL;
}

void xp_dist_zero_one(xp_dist *d)
{
    size_t N = d->N;
    for (size_t i = 0; i < N; i++)
        for (size_t j = 0; j < N; j++)
            d->D[i * N + j] = i != j;
}

void xp_steps(const xp_mdp *x, uint32_t *steps)
{
    uint32_t n = x->n, m = x->m;
    uint32_t *queue = malloc((size_t)n * sizeof *queue);
    uint8_t *adj = calloc((size_t)n * n, 1);
    if (!queue || !adj) {
        free(queue);
        free(adj);
        return;
    }
    for (uint32_t s = 0; s < n; s++)
        for (uint32_t a = 0; a < m; a++) {
            size_t p = (size_t)s * m + a;
            for (uint32_t k = x->row[p]; k < x->row[p + 1]; k++)
                adj[(size_t)s * n + x->col[k]] = 1;
        }
    for (uint32_t s = 0; s < n; s++) {
        uint32_t *st = steps + (size_t)s * n, head = 0, tail = 0;
        for (uint32_t y = 0; y < n; y++)
            st[y] = UINT32_MAX;
        st[s] = 0;
        queue[tail++] = s;
        while (head < tail) {
            uint32_t u = queue[head++];
            for (uint32_t v = 0; v < n; v++)
                if (adj[(size_t)u * n + v] && st[v] == UINT32_MAX) {
                    st[v] = st[u] + 1;
                    queue[tail++] = v;
                }
        }
    }
    free(queue);
    free(adj);
}

int xp_dist_transition(xp_dist *d, const xp_mdp *x)
{
    uint32_t n = x->n, m = x->m, N = n * m;
    uint32_t *steps = malloc((size_t)n * n * sizeof *steps);
    if (!steps)
        return MDPM_ERR_NOMEM;
    xp_steps(x, steps);
    for (uint32_t i = 0; i < N; i++) {
        for (uint32_t y = 0; y < n; y++) {
            uint32_t best = UINT32_MAX;
            for (uint32_t k = x->row[i]; k < x->row[i + 1]; k++) {
                uint32_t st = steps[(size_t)x->col[k] * n + y];
                if (st < best)
                    best = st;
            }
            double v = best == UINT32_MAX ? (double)n + 1 : 1.0 + best;
            for (uint32_t b = 0; b < m; b++)
                d->D[(size_t)i * N + (size_t)y * m + b] = v;
        }
        d->D[(size_t)i * N + i] = 0;
    }
    free(steps);
    return MDPM_OK;
}

void xp_dist_mdp(xp_dist *d, const mdpm_metric *mt)
{
    size_t N = d->N;
    for (size_t i = 0; i < N; i++) {
        d->D[i * N + i] = 0;
        for (size_t j = i + 1; j < N; j++)
            d->D[i * N + j] = d->D[j * N + i] = mdpm_metric_pair(mt, (uint32_t)i, (uint32_t)j);
    }
}

int xp_ground_steps(const xp_mdp *x, double *g)
{
    uint32_t n = x->n;
    uint32_t *steps = malloc((size_t)n * n * sizeof *steps);
    if (!steps)
        return MDPM_ERR_NOMEM;
    xp_steps(x, steps);
    uint32_t mx = 0;
    for (size_t i = 0; i < (size_t)n * n; i++)
        if (steps[i] != UINT32_MAX && steps[i] > mx)
            mx = steps[i];
    if (!mx)
        mx = 1;
    for (uint32_t a = 0; a < n; a++)
        for (uint32_t b = 0; b < n; b++) {
            uint32_t s1 = steps[(size_t)a * n + b], s2 = steps[(size_t)b * n + a];
            uint32_t s = s1 < s2 ? s1 : s2;
            g[(size_t)a * n + b] = a == b ? 0 : s == UINT32_MAX ? 1 : (double)s / mx;
        }
    free(steps);
    return MDPM_OK;
}

/* ------------------------------------------------------------- classifier */

static const double sigma_tail[XP_SIGMA_GRID_LEN - MDPM_SIGMA_GRID_LEN] = {20, 50, 100};

double xp_sigma_at(int i)
{
    return i < MDPM_SIGMA_GRID_LEN ? mdpm_sigma_grid[i] : sigma_tail[i - MDPM_SIGMA_GRID_LEN];
}

uint32_t xp_classify(const xp_dist *d, const xp_sample *s, uint32_t len, double sigma,
                     double alpha, uint32_t x, long skip, double *nhat)
{
    uint32_t m = d->m, N = d->N, best = 0;
    double bv = -INFINITY;
    for (uint32_t a = 0; a < m; a++) {
        const double *row = d->D + ((size_t)x * m + a) * N;
        double v = 0;
        for (uint32_t j = 0; j < len; j++) {
            double c = (double)s[j].count - ((long)j == skip ? 1.0 : 0.0);
            if (c > 0)
                v += mdpm__kernel(row[s[j].pair], sigma) * c;
        }
        v += alpha;
        if (nhat)
            nhat[a] = v;
        if (v > bv) {
            bv = v;
            best = a;
        }
    }
    return best;
}

void xp_classify_all(const xp_dist *d, const xp_sample *s, uint32_t len, double sigma,
                     double alpha, uint32_t *pred, double *pi)
{
    uint32_t m = d->m;
    double *nh = malloc((size_t)m * sizeof *nh);
    if (!nh)
        return;
    for (uint32_t x = 0; x < d->n; x++) {
        pred[x] = xp_classify(d, s, len, sigma, alpha, x, -1, nh);
        if (pi) {
            double z = 0;
            for (uint32_t a = 0; a < m; a++)
                z += nh[a];
            for (uint32_t a = 0; a < m; a++)
                pi[(size_t)x * m + a] = z > 0 ? nh[a] / z : 1.0 / m;
        }
    }
    free(nh);
}

double xp_loo_loglik(const xp_dist *d, const xp_sample *s, uint32_t len, double sigma,
                     double alpha)
{
    uint32_t m = d->m;
    double *nh = malloc((size_t)m * sizeof *nh), ll = 0;
    if (!nh)
        return -INFINITY;
    for (uint32_t j = 0; j < len; j++) {
        uint32_t x = s[j].pair / m, a = s[j].pair % m;
        xp_classify(d, s, len, sigma, alpha, x, (long)j, nh);
        double z = 0;
        for (uint32_t b = 0; b < m; b++)
            z += nh[b];
        double p = z > 0 ? nh[a] / z : 1.0 / m;
        ll += s[j].count * log(p > 0 ? p : 1e-300);
    }
    free(nh);
    return ll;
}

double xp_sigma_loo(const xp_dist *d, const xp_sample *s, uint32_t len, double alpha)
{
    double best = -INFINITY, bs = xp_sigma_at(XP_SIGMA_GRID_LEN - 1);
    for (int i = 0; i < XP_SIGMA_GRID_LEN; i++) {
        double ll = xp_loo_loglik(d, s, len, xp_sigma_at(i), alpha);
        if (ll >= best) {
            best = ll;
            bs = xp_sigma_at(i);
        }
    }
    return bs;
}

void xp_accuracy(uint32_t n, uint32_t m, const uint32_t *pred, const uint8_t *opt,
                 const uint8_t *seen, double *all, double *unseen)
{
    uint32_t ok = 0, oku = 0, nu = 0;
    for (uint32_t x = 0; x < n; x++) {
        int c = opt[(size_t)x * m + pred[x]] != 0;
        ok += c;
        if (!seen || !seen[x]) {
            nu++;
            oku += c;
        }
    }
    *all = n ? (double)ok / n : NAN;
    *unseen = nu ? (double)oku / nu : NAN;
}

double xp_sigma_oracle(const xp_dist *d, const xp_sample *s, uint32_t len, double alpha,
                       const uint8_t *opt, const uint8_t *seen, double *all, double *unseen)
{
    uint32_t *pred = malloc((size_t)d->n * sizeof *pred);
    double bs = xp_sigma_at(XP_SIGMA_GRID_LEN - 1), ba = -1, bu = NAN;
    if (!pred)
        return bs;
    for (int i = 0; i < XP_SIGMA_GRID_LEN; i++) {
        double a, u;
        xp_classify_all(d, s, len, xp_sigma_at(i), alpha, pred, NULL);
        xp_accuracy(d->n, d->m, pred, opt, seen, &a, &u);
        if (a >= ba) {
            ba = a;
            bu = u;
            bs = xp_sigma_at(i);
        }
    }
    free(pred);
    *all = ba;
    *unseen = bu;
    return bs;
}

/* -------------------------------------------------------------- baselines */

void xp_baseline_random_policy(uint32_t n, uint32_t m, const uint8_t *opt, const uint8_t *seen,
                               double *all, double *unseen)
{
    double sa = 0, su = 0;
    uint32_t nu = 0;
    for (uint32_t x = 0; x < n; x++) {
        uint32_t k = 0;
        for (uint32_t a = 0; a < m; a++)
            k += opt[(size_t)x * m + a];
        sa += (double)k / m;
        if (!seen || !seen[x]) {
            su += (double)k / m;
            nu++;
        }
    }
    *all = n ? sa / n : NAN;
    *unseen = nu ? su / nu : NAN;
}

/* ------------------------------------------------------------------ GIRL */

void xp_girl_opts_default(xp_girl_opts *o)
{
    o->gamma = XP_SOLVE_GAMMA;
    o->eta = 1;
    o->iters = 100;
    o->step = 1;
    o->natural = 0;
}

/* Solve A y = b in place (A: n*n row-major, destroyed), partial pivoting. */
static int gauss(uint32_t n, double *A, double *b)
{
    for (uint32_t c = 0; c < n; c++) {
        uint32_t piv = c;
        for (uint32_t r = c + 1; r < n; r++)
            if (fabs(A[(size_t)r * n + c]) > fabs(A[(size_t)piv * n + c]))
                piv = r;
        if (A[(size_t)piv * n + c] == 0)
            return MDPM_ERR_INVAL;
        if (piv != c) {
            for (uint32_t k = 0; k < n; k++) {
                double t = A[(size_t)c * n + k];
                A[(size_t)c * n + k] = A[(size_t)piv * n + k];
                A[(size_t)piv * n + k] = t;
            }
            double t = b[c];
            b[c] = b[piv];
            b[piv] = t;
        }
        for (uint32_t r = c + 1; r < n; r++) {
            double f = A[(size_t)r * n + c] / A[(size_t)c * n + c];
            if (f == 0)
                continue;
            for (uint32_t k = c; k < n; k++)
                A[(size_t)r * n + k] -= f * A[(size_t)c * n + k];
            b[r] -= f * b[c];
        }
    }
    for (uint32_t c = n; c-- > 0;) {
        double v = b[c];
        for (uint32_t k = c + 1; k < n; k++)
            v -= A[(size_t)c * n + k] * b[k];
        b[c] = v / A[(size_t)c * n + c];
    }
    return MDPM_OK;
}

int xp_girl_objective(const xp_mdp *x, const xp_girl_opts *o, const xp_sample *s, uint32_t len,
                      const double *r, double *V, double *E, double *grad)
{
    uint32_t n = x->n, m = x->m;
    size_t N = (size_t)n * m;
    double *rp = malloc(N * sizeof *rp), *Q = malloc(N * sizeof *Q), *emp = calloc(N, sizeof *emp);
    double *pi = malloc(N * sizeof *pi), *w = calloc(N, sizeof *w);
    uint8_t *inD = calloc(n, 1);
    int rc = MDPM_ERR_NOMEM;
    double *A = NULL, *z = NULL;
    if (!rp || !Q || !emp || !pi || !w || !inD)
        goto out;
    xp_reward_pairs(n, m, r, rp);
    rc = xp_solve(x, rp, o->gamma, 1e-11, 100000, V, Q, NULL);
    if (rc)
        goto out;
    /* empirical policy at the demonstrated states */
    for (uint32_t j = 0; j < len; j++) {
        emp[s[j].pair] += s[j].count;
        inD[s[j].pair / m] = 1;
    }
    uint32_t nd = 0;
    for (uint32_t st = 0; st < n; st++) {
        if (!inD[st])
            continue;
        nd++;
        double t = 0;
        for (uint32_t a = 0; a < m; a++)
            t += emp[(size_t)st * m + a];
        for (uint32_t a = 0; a < m; a++)
            emp[(size_t)st * m + a] /= t;
    }
    double e = 0;
    for (uint32_t st = 0; st < n; st++) {
        const double *q = Q + (size_t)st * m;
        double best = q[xp_greedy(m, q)], zs = 0;
        for (uint32_t a = 0; a < m; a++)
            zs += (pi[(size_t)st * m + a] = exp(o->eta * (q[a] - best)));
        for (uint32_t a = 0; a < m; a++)
            pi[(size_t)st * m + a] /= zs;
        if (!inD[st])
            continue;
        double dot = 0;
        for (uint32_t a = 0; a < m; a++) {
            double d = pi[(size_t)st * m + a] - emp[(size_t)st * m + a];
            e += d * d;
            dot += d * pi[(size_t)st * m + a];
        }
        /* w(x,b) = dE/dQ(x,b) = 2/|X_D| eta pi(x,b) (err(x,b) - sum_a err(x,a) pi(x,a)) */
        for (uint32_t b = 0; b < m; b++) {
            size_t p = (size_t)st * m + b;
            w[p] = 2.0 / nd * o->eta * pi[p] * ((pi[p] - emp[p]) - dot);
        }
    }
    *E = nd ? e / nd : 0;
    if (grad) {
        A = malloc((size_t)n * n * sizeof *A);
        z = calloc(n, sizeof *z);
        if (!A || !z) {
            rc = MDPM_ERR_NOMEM;
            goto out;
        }
        /* dE/dr = sum_{x,b} w(x,b) (e_x + gamma P(x,b,.) G), G = (I - gamma P_pi)^-1:
         * grad = u + gamma G^T z with z = sum w(x,b) P(x,b,.). */
        for (uint32_t st = 0; st < n; st++)
            for (uint32_t b = 0; b < m; b++) {
                size_t p = (size_t)st * m + b;
                if (w[p] == 0)
                    continue;
                for (uint32_t k = x->row[p]; k < x->row[p + 1]; k++)
                    z[x->col[k]] += w[p] * x->pr[k];
            }
        /* G^T z = y solves (I - gamma P_pi)^T y = z */
        memset(A, 0, (size_t)n * n * sizeof *A);
        for (uint32_t st = 0; st < n; st++) {
            uint32_t b = xp_greedy(m, Q + (size_t)st * m);
            size_t p = (size_t)st * m + b;
            A[(size_t)st * n + st] += 1;
            for (uint32_t k = x->row[p]; k < x->row[p + 1]; k++)
                A[(size_t)x->col[k] * n + st] -= o->gamma * x->pr[k]; /* transposed */
        }
        rc = gauss(n, A, z);
        if (rc)
            goto out;
        for (uint32_t st = 0; st < n; st++) {
            double u = 0;
            for (uint32_t b = 0; b < m; b++)
                u += w[(size_t)st * m + b];
            grad[st] = u + o->gamma * z[st];
        }
    }
    rc = MDPM_OK;
out:
    free(rp);
    free(Q);
    free(emp);
    free(pi);
    free(w);
    free(inD);
    free(A);
    free(z);
    return rc;
}

int xp_girl_fit(const xp_mdp *x, const xp_girl_opts *o, const xp_sample *s, uint32_t len,
                double *r, uint32_t *pred, double *E0, double *E1)
{
    uint32_t n = x->n, m = x->m;
    double *g = malloc((size_t)n * sizeof *g), *rt = malloc((size_t)n * sizeof *rt);
    double *V = calloc(n, sizeof *V), *Vt = malloc((size_t)n * sizeof *Vt);
    double *Q = malloc((size_t)n * m * sizeof *Q), *rp = malloc((size_t)n * m * sizeof *rp);
    int rc = MDPM_ERR_NOMEM;
    if (!g || !rt || !V || !Vt || !Q || !rp)
        goto out;
    memset(r, 0, (size_t)n * sizeof *r);
    double E, step = o->step;
    rc = xp_girl_objective(x, o, s, len, r, V, &E, g);
    if (rc)
        goto out;
    if (E0)
        *E0 = E;
    for (uint32_t it = 0; it < o->iters; it++) {
        double gg = 0;
        for (uint32_t k = 0; k < n; k++)
            gg += g[k] * g[k];
        if (gg == 0)
            break;
        /* "natural" variant: normalise the step by the gradient norm so that
         * a step moves r by `step` regardless of the objective's scale */
        double scale = o->natural ? 1 / sqrt(gg) : 1;
        int accepted = 0;
        for (int bt = 0; bt < 30; bt++) {
            for (uint32_t k = 0; k < n; k++)
                rt[k] = r[k] - step * scale * g[k];
            memcpy(Vt, V, (size_t)n * sizeof *V);
            double Et;
            rc = xp_girl_objective(x, o, s, len, rt, Vt, &Et, NULL);
            if (rc)
                goto out;
            if (Et <= E - 1e-4 * step * scale * gg) {
                memcpy(r, rt, (size_t)n * sizeof *r);
                memcpy(V, Vt, (size_t)n * sizeof *V);
                E = Et;
                accepted = 1;
                step *= 2;
                break;
            }
            step *= 0.5;
        }
        if (!accepted)
            break;
        rc = xp_girl_objective(x, o, s, len, r, V, &E, g);
        if (rc)
            goto out;
    }
    if (E1)
        *E1 = E;
    xp_reward_pairs(n, m, r, rp);
    rc = xp_solve(x, rp, o->gamma, 1e-11, 100000, V, Q, NULL);
    if (rc)
        goto out;
    for (uint32_t st = 0; st < n; st++)
        pred[st] = xp_greedy(m, Q + (size_t)st * m);
out:
    free(g);
    free(rt);
    free(V);
    free(Vt);
    free(Q);
    free(rp);
    return rc;
}
