/*
 * The one entry point of quadgen._ext's functions, qg_call: the arguments taken in one order for
 * every function (their count, the arrays and dt, the batch size, min_regularity, the parameters,
 * out=), then the C library, a tile kernel or the rollout kernel. It is always inlined into each
 * function's py_NAME in the generated module.c, beside its constant descriptor, so that each is
 * compiled with its descriptor folded in (the loop over its inputs unrolled, its own method's
 * branch alone): as fast as a function written for it. What is rare or long (the errors, a
 * rollout) is out of line in functions.c.
 */
#ifndef QG_ENTRY_POINT_H
#define QG_ENTRY_POINT_H

#include "functions.h"

#include <stdint.h>

#include "arguments.h"
#include "pool.h"

#define QG_ALWAYS_INLINE static inline __attribute__((always_inline))

/* A batch of fewer points than this runs holding the GIL: handing the GIL over and taking it
 * back would cost more than the batch. */
#define QG_KEEP_GIL_BELOW 64

/* Out of line, in functions.c: the ParamsError for parameter `bad` (from 1) of point i of p;
 * the SingularStateError of a point (-1: a single point) or a state (step -1: none); a rollout. */
int qg_parameters_error(const qg_model *model, const qg_argument *p, npy_intp i, int bad);
void qg_raise_singular(const qg_model *model, const char *function, npy_intp point, npy_intp step, double margin,
                       double min_regularity, int crossed, double previous, PyObject *states);
PyObject *qg_run_rollout(const qg_model *model, const qg_function *function, const qg_argument *in, npy_intp n,
                         double dt, double min_regularity);
PyObject *qg_run_closed_loop(const qg_function *function, const qg_argument *in, npy_intp n, double dt, size_t steps,
                             double min_regularity);

/* Every parameter point admissible, or a ParamsError naming the field, the value and the point. */
QG_ALWAYS_INLINE int qg_valid_parameters(const qg_model *model, const qg_argument *p)
{
    const npy_intp count = p->n < 0 ? 1 : p->n;
    for (npy_intp i = 0; i < count; ++i) {
        const int bad = model->invalid_parameter(qg_data(p) + i * p->width);
        if (bad != 0) return qg_parameters_error(model, p, i, bad);
    }
    return 1;
}

/* A function of the C library, point by point: in[] are its `count` arguments. */
QG_ALWAYS_INLINE PyObject *qg_run_library(const qg_function *function, const qg_argument *in, int count, npy_intp n)
{
    const double *data[QG_MAX_INPUTS];
    size_t stride[QG_MAX_INPUTS];
    for (int i = 0; i < count; ++i) {
        data[i] = qg_data(&in[i]);
        stride[i] = qg_stride(&in[i], (size_t)in[i].width);
    }
    PyArrayObject *out = qg_new_output(function->name, n, function->results[0].rank, function->results[0].tail);
    if (out == NULL) return NULL;
    PyThreadState *state = n >= QG_KEEP_GIL_BELOW ? PyEval_SaveThread() : NULL;
    function->library(n < 0 ? 1 : (size_t)n, data, stride, (double *)PyArray_DATA(out));
    if (state != NULL) PyEval_RestoreThread(state);
    return (PyObject *)out;
}

/* A tile kernel of in[] = (x, u, p) (and dt), in threads, into new arrays or the caller's `given`
 * out= (NULL when absent). */
QG_ALWAYS_INLINE PyObject *qg_run_kernel(const qg_model *model, const qg_function *function, const qg_argument *in,
                                         npy_intp n, double dt, double min_regularity, PyObject *given)
{
    const int count = function->result_count, into_callers = given != NULL && given != Py_None;
    PyArrayObject *out[2] = {NULL, NULL}, *callers[2] = {NULL, NULL};
    PyObject *returned = NULL;
    int outs_overlap;
    for (int r = 0; r < count; ++r) {
        PyObject *item;
        if (!qg_out_item(given, count, r, &item)) goto done;
        out[r] = qg_take_out(function->name, item, n, function->results[r].rank, function->results[r].tail);
        if (out[r] == NULL) goto done;
    }
    /* two results in one array: computed apart, then copied in order, as if each were assigned */
    outs_overlap = count == 2 && into_callers && qg_overlap(out[0], out[1]);
    for (int r = 0; r < count; ++r) {
        if (into_callers && (outs_overlap || qg_out_needs_a_copy(out[r], in, 3, n))) {
            callers[r] = out[r];
            out[r] = qg_new_output(function->name, n, function->results[r].rank, function->results[r].tail);
            if (out[r] == NULL) goto done;
        }
    }
    /* every field given: a batch zeroed first costs a block store a point's f notices */
    qg_batch batch = {
        .x = qg_data(&in[0]), .u = qg_data(&in[1]), .p = qg_data(&in[2]),
        .x_stride = qg_stride(&in[0], (size_t)in[0].width), .u_stride = qg_stride(&in[1], (size_t)in[1].width),
        .p_stride = qg_stride(&in[2], (size_t)in[2].width), .steps = 0, .dt = dt, .min_regularity = min_regularity,
        .out = {NULL, NULL}, .regular_states = NULL, .dense = function->dense, .singular = SIZE_MAX, .margin = 0.0,
        .look = NULL, .watch = NULL, .control = NULL,
    };
    for (int r = 0; r < count; ++r) batch.out[function->results[r].slot] = (double *)PyArray_DATA(out[r]);
    if (!qg_run_batch(function->name, function->work, &batch, n < 0 ? 1 : (size_t)n, function->grain,
                      n >= QG_KEEP_GIL_BELOW)) goto done;
    if (batch.singular != SIZE_MAX) {
        qg_raise_singular(model, function->name, in[0].n < 0 ? -1 : (npy_intp)batch.singular, -1, batch.margin,
                          min_regularity, 0, 0.0, NULL);
        goto done;
    }
    qg_copy_results(out, callers, count);
    returned = count == 1 ? (PyObject *)out[0] : PyTuple_Pack(2, (PyObject *)out[0], (PyObject *)out[1]);
    if (count == 1) out[0] = NULL;
done:
    for (int r = 0; r < 2; ++r) {
        Py_XDECREF(out[r]);
        Py_XDECREF(callers[r]);
    }
    return returned;
}

/* Call `function` of `model` with Python's arguments (METH_FASTCALL). */
QG_ALWAYS_INLINE PyObject *qg_call(const qg_model *model, const qg_function *function, PyObject *const *args,
                                   Py_ssize_t nargs)
{
    const Py_ssize_t inputs = function->input_count;  /* min_regularity and out= follow */
    qg_argument in[QG_MAX_INPUTS];
    int arrays = 0, parameters[QG_MAX_INPUTS], parameter_count = 0;
    double dt = 0.0, min_regularity = 0.0;
    size_t steps = 0;
    npy_intp n;
    PyObject *returned = NULL;
    if (!qg_check_count(function->name, function->signature, nargs, inputs - function->optional,
                        inputs + function->guarded + function->takes_out)) return NULL;
    /* unrolled, so that each input's kind is a constant of its function's own copy */
#pragma GCC unroll 12 /* QG_MAX_INPUTS: a pragma takes no macro */
    for (Py_ssize_t i = 0; i < inputs; ++i) {
        const qg_input *input = &function->inputs[i];
        if (input->kind == QG_DT) {
            if (!qg_take_dt(args[i], &dt)) goto done;
            continue;
        }
        if (input->kind == QG_STEPS) {
            if (!qg_take_steps(args[i], &steps)) goto done;
            continue;
        }
        if (input->kind == QG_PARAMETERS) parameters[parameter_count++] = arrays;
        in[arrays] = (qg_argument){input->name, input->width, NULL, -1};
        if (i >= inputs - function->optional && (i >= nargs || args[i] == Py_None)) {  /* left out: no array */
            ++arrays;
            continue;
        }
        if (!qg_take(&in[arrays++], args[i], input->kind == QG_SCHEDULE ? 2 : 1)) goto done;
    }
    if (!qg_batch_size(in, arrays, &n)) goto done;
    if (function->guarded && nargs > inputs && !qg_take_min_regularity(args[inputs], &min_regularity)) goto done;
    for (int i = 0; i < parameter_count; ++i) {
        if (in[parameters[i]].array != NULL && !qg_valid_parameters(model, &in[parameters[i]])) goto done;
    }
    switch (function->method) {
    case QG_LIBRARY:
        returned = qg_run_library(function, in, arrays, n);
        break;
    case QG_KERNEL: {
        const Py_ssize_t out = inputs + function->guarded;
        returned = qg_run_kernel(model, function, in, n, dt, min_regularity,
                                 function->takes_out && nargs > out ? args[out] : NULL);
        break;
    }
    case QG_ROLLOUT:
        returned = qg_run_rollout(model, function, in, n, dt, min_regularity);
        break;
    case QG_CLOSED_LOOP:
    case QG_FLIGHT_METRICS:
        returned = qg_run_closed_loop(function, in, n, dt, steps, min_regularity);
        break;
    }
done:
    qg_release(in, arrays);
    return returned;
}

#endif /* QG_ENTRY_POINT_H */
