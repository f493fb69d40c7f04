/* SPDX-License-Identifier: MIT */
/* _mdpm_plan.c -- value iteration (solve()) and demonstrations (sampling,
 * reading a demonstration or ground file) for the Python package, through
 * the library's planning (lib/host/plan) and readers, as `mdpm solve`,
 * `mdpm demo` and their readers do. */
#include "_mdpm_int.h"

/* ------------------------------------------------------------------ solve */

typedef struct {
    PyThreadState *ts;
    pyext_poll poll;
} solve_poll;

static int solve_stop(void *ud)
{
    solve_poll *sp = ud;
    return pyext_poll_signals(&sp->poll, &sp->ts);
}

/* solve(model, gamma, tol, max_iter, reward, seed, tie) -> (Q bytes, V bytes,
 * sweeps, optimal-set bytes, drew), by the value iteration of `mdpm solve`
 * (lib/host/plan/plan.c; tools/cmd_xp.c load_truth): reward -1 the model's
 * own r, -2 the model's own unless every r is 0 (then uniform, as `mdpm
 * demo`), else an MDPM__REWARD_* kind drawn with seed; drew says whether a
 * reward was drawn.  The optimal set is mdpm__plan_optimal_set at tie.  Ctrl-C is
 * checked between sweeps. */
PyObject *pymodel_solve(PyObject *Py_UNUSED(mod), PyObject *args)
{
    PyObject *mo;
    double gamma, tol, tie;
    unsigned max_iter;
    int reward;
    unsigned long long seed;
    if (!PyArg_ParseTuple(args, "O!ddIiKd", &pymodel_Type, &mo, &gamma, &tol, &max_iter, &reward,
                          &seed, &tie))
        return NULL;
    const mdpm_model *m = pymodel_get(mo);
    uint32_t n = m->n_states, na = m->n_actions;
    size_t N = (size_t)n * na;
    double *Q = malloc(N * sizeof *Q), *V = calloc(n, sizeof *V), *rp = malloc(N * sizeof *rp),
           *r = malloc(n * sizeof *r);
    uint8_t *opt = malloc(N);
    mdpm__plan_mdp x;
    memset(&x, 0, sizeof x);
    int rc = Q && V && rp && r && opt ? mdpm__plan_mdp_init(&x, n, na, m->P) : MDPM_ERR_NOMEM;
    int has = 0, drew = 0;
    for (size_t p = 0; p < N; p++)
        has |= m->r[p] != 0;
    uint32_t it = 0;
    if (!rc) {
        if (reward == -1 || (reward == -2 && has)) {
            memcpy(rp, m->r, N * sizeof *rp);
        } else {
            uint64_t st = seed;
            mdpm__plan_reward_draw(reward < 0 ? MDPM__REWARD_UNIFORM : reward, n, &st, r);
            mdpm__plan_reward_pairs(n, na, r, rp);
            drew = 1;
        }
        solve_poll sp = {PyEval_SaveThread(), {0}};
        rc = mdpm__plan_solve_cb(&x, rp, gamma, tol, max_iter, V, Q, &it, solve_stop, &sp);
        if (!rc)
            mdpm__plan_optimal_set(n, na, Q, tie, opt);
        PyEval_RestoreThread(sp.ts);
    }
    PyObject *out = NULL;
    if (rc == MDPM_ERR_INTERRUPTED)
        ; /* the signal handler's exception is set */
    else if (rc == MDPM_ERR_LIMIT)
        PyErr_Format(pyext_Error, "value iteration did not reach |V - V*| <= %g in %u sweeps", tol,
                     max_iter);
    else if (rc)
        PyErr_NoMemory();
    else
        out = Py_BuildValue("(NNIy#O)", pyext_doubles(Q, N), pyext_doubles(V, n), it, (const char *)opt,
                            (Py_ssize_t)N, drew ? Py_True : Py_False);
    mdpm__plan_mdp_free(&x);
    free(Q);
    free(V);
    free(rp);
    free(r);
    free(opt);
    return out;
}

/* demo_sample(n, m, count, Q, opt, eta, seed) -> (states, actions) as
 * uint32 bytes: `mdpm demo`'s draw (tools/cmd_xp.c: the label stream is
 * seed ^ 0x5DEECE66D advanced once, then mdpm__plan_demo_sample). */
PyObject *pymodel_demo_sample(PyObject *Py_UNUSED(mod), PyObject *args)
{
    unsigned n, na, k;
    Py_buffer Q, opt;
    double eta;
    unsigned long long seed;
    if (!PyArg_ParseTuple(args, "IIIy*y*dK", &n, &na, &k, &Q, &opt, &eta, &seed))
        return NULL;
    PyObject *out = NULL;
    size_t N = (size_t)n * na;
    uint32_t *st = malloc((k ? k : 1) * sizeof *st), *ac = malloc((k ? k : 1) * sizeof *ac);
    if ((size_t)Q.len != N * sizeof(double) || (size_t)opt.len != N || k > n) {
        PyErr_SetString(PyExc_ValueError, "demo_sample: sizes do not match");
    } else if (!st || !ac) {
        PyErr_NoMemory();
    } else {
        uint64_t s = seed ^ 0x5DEECE66Dull;
        mdpm_rng_next(&s);
        mdpm__plan_demo_sample(n, na, k, Q.buf, opt.buf, eta, &s, st, ac);
        out = Py_BuildValue("(y#y#)", (const char *)st, (Py_ssize_t)(k * sizeof *st), (const char *)ac,
                            (Py_ssize_t)(k * sizeof *ac));
    }
    free(st);
    free(ac);
    PyBuffer_Release(&Q);
    PyBuffer_Release(&opt);
    return out;
}

/* NUL-separated names (the runtime's layout), or NULL for None. */
static char *names_blob(PyObject *seq, uint32_t count, uint32_t *len, int *bad)
{
    char **v;
    *len = 0;
    *bad = 0;
    if (pymodel_names_in(seq, count, "name", &v)) {
        *bad = 1;
        return NULL;
    }
    if (!v)
        return NULL;
    size_t total = 0;
    for (uint32_t i = 0; i < count; i++)
        total += strlen(v[i]) + 1;
    char *b = malloc(total ? total : 1), *p = b;
    for (uint32_t i = 0; b && i < count; i++) {
        size_t k = strlen(v[i]) + 1;
        memcpy(p, v[i], k);
        p += k;
    }
    pymodel_names_free(v);
    if (!b) {
        PyErr_NoMemory();
        *bad = 1;
    }
    *len = (uint32_t)total;
    return b;
}

/* demo_read(path or None, text or None, filename, n, m, state names or None,
 * action names or None) -> (pairs as uint32 bytes, counts as uint32 bytes):
 * a demonstration file read by the library (mdpm_demo_load / _parse, as
 * `mdpm classify` and `mdpm score --demo`) against these counts and names
 * (a metric's or a model's: the view cmd_score.c builds for --demo). */
PyObject *pymodel_demo_read(PyObject *Py_UNUSED(mod), PyObject *args)
{
    PyObject *path_obj, *text_obj, *sn_obj, *an_obj, *path = NULL;
    const char *fname;
    unsigned n, na;
    if (!PyArg_ParseTuple(args, "OOsIIOO", &path_obj, &text_obj, &fname, &n, &na, &sn_obj, &an_obj))
        return NULL;
    mdpm_rt_metric v;
    memset(&v, 0, sizeof v);
    v.n_states = n, v.n_actions = na, v.n_pairs = n * na;
    int bad;
    char *sb = names_blob(sn_obj, n, &v.state_names_len, &bad);
    char *ab = bad ? NULL : names_blob(an_obj, na, &v.action_names_len, &bad);
    v.state_names = sb, v.action_names = ab;
    PyObject *out = NULL;
    mdpm_ctx *ctx = NULL;
    mdpm_rt_demo d = {0};
    if (bad || (path_obj != Py_None && !PyUnicode_FSConverter(path_obj, &path)) || !(ctx = pyext_new_ctx()))
        goto done;
    int rc = mdpm_demo_alloc(ctx, &v, &d), err = 0;
    if (!rc) {
        if (path) {
            errno = 0;
            rc = mdpm_demo_load(ctx, PyBytes_AS_STRING(path), &v, &d);
            err = errno;
        } else {
            Py_buffer t;
            if (PyObject_GetBuffer(text_obj, &t, PyBUF_SIMPLE))
                goto done;
            rc = mdpm_demo_parse(ctx, t.buf, (size_t)t.len, fname, &v, &d);
            PyBuffer_Release(&t);
        }
    }
    if (rc) {
        pyext_raise_rc(ctx, rc, err);
        goto done;
    }
    PyObject *pb = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(d.len * sizeof(uint32_t)));
    PyObject *cb = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(d.len * sizeof(uint32_t)));
    if (pb && cb) {
        uint32_t *pp = (uint32_t *)PyBytes_AS_STRING(pb), *cc = (uint32_t *)PyBytes_AS_STRING(cb);
        for (uint32_t i = 0; i < d.len; i++)
            pp[i] = d.samples[i].pair, cc[i] = d.samples[i].count;
        out = PyTuple_Pack(2, pb, cb);
    }
    Py_XDECREF(pb);
    Py_XDECREF(cb);
done:
    if (ctx) {
        mdpm_demo_release(ctx, &d);
        mdpm_ctx_free(ctx);
    }
    Py_XDECREF(path);
    free(sb);
    free(ab);
    return out;
}

/* ground_read(model, path) -> n*n float64 bytes: a ground-distance file
 * (formats/ground-distance.md) read against the model by mdpm_ground_load,
 * as `mdpm compile --ground FILE` and `mdpm convert --ground FILE`. */
PyObject *pymodel_ground_read(PyObject *Py_UNUSED(mod), PyObject *args)
{
    PyObject *mo;
    PyObject *path;
    if (!PyArg_ParseTuple(args, "O!O&", &pymodel_Type, &mo, PyUnicode_FSConverter, &path))
        return NULL;
    size_t nn = (size_t)pymodel_get(mo)->n_states * pymodel_get(mo)->n_states;
    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(nn * sizeof(double)));
    mdpm_ctx *ctx = out ? pyext_new_ctx() : NULL;
    if (ctx) {
        int rc, err;
        Py_BEGIN_ALLOW_THREADS
        errno = 0;
        rc = mdpm_ground_load(ctx, PyBytes_AS_STRING(path), pymodel_get(mo), (double *)PyBytes_AS_STRING(out));
        err = errno;
        Py_END_ALLOW_THREADS
        if (rc) {
            pyext_raise_rc(ctx, rc, err);
            Py_CLEAR(out);
        }
        mdpm_ctx_free(ctx);
    } else {
        Py_CLEAR(out);
    }
    Py_DECREF(path);
    return out;
}
