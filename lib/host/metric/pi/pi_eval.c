/* SPDX-License-Identifier: MIT */
/*
 * pi_eval.c -- the evaluation of a policy: eval_*.
 *
 * BiCGSTAB on (I - gamma M) d = c, matrix-free through the policy's
 * operator (rows_apply() on the threads); the vector operations and dot
 * products run on the calling thread in a fixed order, so the result is the
 * same for every thread count.
 */
#include "metric/pi/pi_int.h"

/* out = policy operator applied to v (JOB_AV or JOB_RES), through F. */
static int eval_apply(pi_c *c, int job, const double *v, double *out)
{
    int rc = jobs_run(c, JOB_SCATTER, v, NULL);
    if (!rc)
        rc = jobs_run(c, job, v, out);
    if (!rc)
        rc = jobs_report(c, 0); /* a product takes seconds on large chains: stay cancellable */
    c->matvecs++;
    return rc;
}

static double eval_dot(const double *a, const double *b, size_t len)
{
    double s = 0;
    for (size_t k = 0; k < len; k++)
        s += a[k] * b[k];
    return s;
}

static double eval_norm(const double *a, size_t len)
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
static int eval_solve(pi_c *c, double *x, double *r, double *rh, double *p, double *v, double *t,
                    size_t len, double tol)
{
    int rc = eval_apply(c, JOB_RES, x, r);
    if (rc)
        return rc;
    memcpy(rh, r, len * sizeof(double));
    memset(p, 0, len * sizeof(double));
    memset(v, 0, len * sizeof(double));
    double rho = 1, alpha = 1, omega = 1, rn = eval_norm(r, len);
    for (int it = 0; it < PI_LIN_MAX && rn > tol; it++) {
        double rho1 = eval_dot(rh, r, len);
        if (rho1 == 0 || !isfinite(rho1))
            break;
        double beta = (rho1 / rho) * (alpha / omega);
        for (size_t k = 0; k < len; k++)
            p[k] = r[k] + beta * (p[k] - omega * v[k]);
        if ((rc = eval_apply(c, JOB_AV, p, v)))
            return rc;
        double hv = eval_dot(rh, v, len);
        if (hv == 0 || !isfinite(hv))
            break;
        alpha = rho1 / hv;
        for (size_t k = 0; k < len; k++)
            r[k] -= alpha * v[k]; /* s */
        if (eval_norm(r, len) <= tol) {
            for (size_t k = 0; k < len; k++)
                x[k] += alpha * p[k];
            break;
        }
        if ((rc = eval_apply(c, JOB_AV, r, t)))
            return rc;
        double tt = eval_dot(t, t, len), ts = eval_dot(t, r, len);
        if (tt == 0 || !isfinite(tt))
            break;
        omega = ts / tt;
        for (size_t k = 0; k < len; k++) {
            x[k] += alpha * p[k] + omega * r[k];
            r[k] -= omega * t[k];
        }
        rn = eval_norm(r, len);
        rho = rho1;
        if (omega == 0)
            break;
    }
    return MDPM_OK;
}
