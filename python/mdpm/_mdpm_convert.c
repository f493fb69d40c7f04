/* SPDX-License-Identifier: MIT */
/* _mdpm_convert.c -- MetricFile.convert: a metric file re-encoded in the
 * other store, as `mdpm convert` does (tools/cmd_convert.c). */
#include "_mdpm_metric_obj.h"

/* convert(store, precision or 0 for the file's, model or None, ground matrix
 * or None) -> bytes: `mdpm convert` (tools/cmd_convert.c): the metric as
 * this file stores it, re-encoded in the other store.  The states store
 * needs the model the file was compiled from (counts and hash checked) and,
 * for a user ground distance, that matrix.  Deriving D from a states store
 * checks Ctrl-C between rows. */
PyObject *pymetric_convert(MetricObject *self, PyObject *args)
{
    int store, precision;
    PyObject *model_obj, *gm_obj;
    if (!PyArg_ParseTuple(args, "iiOO", &store, &precision, &model_obj, &gm_obj) || closed(self))
        return NULL;
    const mdpm_rt_metric *v = &self->v;
    const mdpm_model *model = NULL;
    if (model_obj != Py_None) {
        if (!PyObject_TypeCheck(model_obj, &pymodel_Type))
            return PyErr_Format(PyExc_TypeError, "convert: model must be a _mdpm.Model");
        model = pymodel_get(model_obj);
    }
    uint32_t n = v->n_states, na = v->n_actions, N = v->n_pairs;
    if (store == MDPM_STORE_STATES) {
        if (!model)
            return PyErr_Format(PyExc_ValueError, "the states store needs the model the metric was compiled from");
        if (model->n_states != n || model->n_actions != na ||
            model->source_hash != mdpm_rt_param_bits(v, MDPM_OFF_MODEL_HASH))
            return PyErr_Format(pyext_Error, "the model is not the one the metric was compiled from (%s)",
                                model->n_states != n || model->n_actions != na ? "counts differ" : "hash differs");
        if (v->ground_kind == MDPM_GROUND_FILE && gm_obj == Py_None)
            return PyErr_Format(PyExc_ValueError,
                                "the metric has a user ground distance: give it (ground=) for the states store");
    }
    Py_buffer gm = {0};
    if (store == MDPM_STORE_STATES && v->ground_kind == MDPM_GROUND_FILE) {
        if (PyObject_GetBuffer(gm_obj, &gm, PyBUF_SIMPLE))
            return NULL;
        if ((size_t)gm.len != (size_t)n * n * sizeof(double)) {
            PyBuffer_Release(&gm);
            return PyErr_Format(PyExc_ValueError, "convert: the ground matrix is not (n, n)");
        }
    }
    size_t ns = (size_t)n * (n - 1) / 2, np = store == MDPM_STORE_PAIRS ? (size_t)N * (N - 1) / 2 : 0;
    double *d = malloc((ns ? ns : 1) * sizeof *d), *D = malloc((np ? np : 1) * sizeof *D);
    char **sn = calloc(n, sizeof *sn), **an = calloc(na, sizeof *an);
    mdpm_ctx *ctx = pyext_new_ctx();
    uint8_t *buf = NULL;
    size_t len = 0;
    PyObject *out = NULL;
    int rc = d && D && sn && an && ctx ? 0 : MDPM_ERR_NOMEM;
    if (!rc) {
        mdpm_metric mt;
        mdpm_metric_of_view(v, d, D, &mt); /* the file's parameters; d and D filled below */
        mdpm_model names;
        memset(&names, 0, sizeof names);
        names.n_states = n;
        names.n_actions = na;
        if (v->state_names) {
            for (uint32_t x = 0; x < n; x++)
                sn[x] = (char *)mdpm_rt_state_name(v, x);
            for (uint32_t b = 0; b < na; b++)
                an[b] = (char *)mdpm_rt_action_name(v, b);
            names.state_names = sn;
            names.action_names = an;
        }
        mdpm_encode_opts eo;
        mdpm_encode_opts_default(&eo);
        eo.precision = precision ? precision : (int)v->precision;
        eo.store = store;
        eo.names = v->state_names ? &names : NULL;
        if (store == MDPM_STORE_STATES) {
            eo.model = model;
            eo.ground_matrix = gm.obj ? gm.buf : NULL;
        }
        pyext_poll pl = {0};
        Py_BEGIN_ALLOW_THREADS
        view_acquire(self);
        for (uint32_t x = 0, k = 0; x < n; x++)
            for (uint32_t y = x + 1; y < n; y++)
                d[k++] = (double)mdpm_rt_state_dist(v, x, y);
        for (uint32_t i = 0, k = 0; k < np; i++) {
            if (pyext_poll_signals(&pl, &_save)) {
                rc = MDPM_ERR_INTERRUPTED;
                break;
            }
            for (uint32_t j = i + 1; j < N; j++)
                D[k++] = (double)mdpm_rt_pair_dist(v, i, j);
        }
        view_release(self);
        if (!rc)
            rc = mdpm_metric_encode_opts(ctx, &mt, &eo, &buf, &len);
        Py_END_ALLOW_THREADS
        if (!rc)
            out = PyBytes_FromStringAndSize((const char *)buf, (Py_ssize_t)len);
    }
    if (rc && rc != MDPM_ERR_INTERRUPTED)
        pyext_raise_rc(ctx, rc, 0);
    if (buf)
        mdpm_buffer_free(ctx, buf, len);
    if (ctx)
        mdpm_ctx_free(ctx);
    free(d);
    free(D);
    free(sn);
    free(an);
    if (gm.obj)
        PyBuffer_Release(&gm);
    return out;
}

