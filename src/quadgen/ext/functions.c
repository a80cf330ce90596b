/*
 * The one entry point of quadgen._ext's functions (functions.h): the arguments taken in one order
 * for every function (count, arrays and dt, batch size, min_regularity, parameters, out=), then
 * the C library, a tile kernel or the rollout kernel, then the model's errors.
 */
#include "functions.h"

#include <math.h>
#include <stdint.h>

#include "arguments.h"
#include "pool.h"

/* A batch of fewer points than this runs holding the GIL: handing the GIL over and taking it
 * back would cost more than the batch. */
#define QG_KEEP_GIL_BELOW 64

/* quadgen.errors, imported when the module loads, so that every backend raises the same types. */
static PyObject *ParamsError, *SingularStateError;

/* Every parameter point admissible, or a ParamsError naming the field, the value and the point. */
static int valid_parameters(const qg_model *model, const qg_argument *p)
{
    const npy_intp count = p->n < 0 ? 1 : p->n;
    for (npy_intp i = 0; i < count; ++i) {
        const double *values = qg_data(p) + i * p->width;
        const int bad = model->invalid_parameter(values);
        if (bad == 0) continue;
        PyObject *value = PyFloat_FromDouble(values[bad - 1]);
        if (p->n < 0) {
            PyErr_Format(ParamsError, "p: %s, got %R", model->parameter_rules[bad - 1], value);
        } else {
            PyErr_Format(ParamsError, "p: %s, got %R (point %zd)", model->parameter_rules[bad - 1], value, (Py_ssize_t)i);
        }
        Py_XDECREF(value);
        return 0;
    }
    return 1;
}

/* Raise SingularStateError(message, point, step, value, states); point and step < 0 are None.
 * `crossed`: the margin changed sign from `previous` to `margin` between two states. */
static void raise_singular(const qg_model *model, const char *function, npy_intp point, npy_intp step, double margin,
                           double min_regularity, int crossed, double previous, PyObject *states)
{
    /* Six significant digits: the backends' cosines may differ in the last bits. */
    char *value_text = PyOS_double_to_string(margin, 'g', 6, 0, NULL);
    char *limit_text = PyOS_double_to_string(min_regularity, 'g', 6, 0, NULL);
    char *before_text = PyOS_double_to_string(previous, 'g', 6, 0, NULL);
    PyObject *value = PyFloat_FromDouble(margin);
    PyObject *where = point < 0 ? PyUnicode_FromString("") : PyUnicode_FromFormat(" point %zd:", (Py_ssize_t)point);
    PyObject *when = step < 0 ? PyUnicode_FromString("") : PyUnicode_FromFormat(" at step %zd", (Py_ssize_t)step);
    /* The description goes in as UTF-8 text: a format string must be ASCII. */
    PyObject *message = crossed
        ? PyUnicode_FromFormat("%s:%U %s changed sign from %s to %s%U, crossing the singularity (%s)", function, where,
                               model->regularity_output, before_text, value_text, when, model->regularity_doc)
        : PyUnicode_FromFormat("%s:%U |%s| = %s is below min_regularity = %s%U (%s)", function, where,
                               model->regularity_output, value_text, limit_text, when, model->regularity_doc);
    PyObject *point_object = point < 0 ? Py_NewRef(Py_None) : PyLong_FromSsize_t(point);
    PyObject *step_object = step < 0 ? Py_NewRef(Py_None) : PyLong_FromSsize_t(step);
    PyObject *error = message == NULL ? NULL : PyObject_CallFunctionObjArgs(
        SingularStateError, message, point_object, step_object, value, states ? states : Py_None, NULL);
    if (error != NULL) {
        PyErr_SetObject(SingularStateError, error);
        Py_DECREF(error);
    }
    PyMem_Free(value_text); PyMem_Free(limit_text); PyMem_Free(before_text);
    Py_XDECREF(value); Py_XDECREF(where); Py_XDECREF(when);
    Py_XDECREF(message); Py_XDECREF(point_object); Py_XDECREF(step_object);
}

/* The SingularStateError of a rollout whose vehicle (-1: the only one) met the singularity at
 * state k of its `path` of states of `width` entries: the first entry of the regularity that the
 * model's rule finds singular there, too near or, since state k - 1, changed sign. The margins
 * are the C library's, as the kernel's to their last bits. */
static void raise_singular_path(const qg_model *model, const char *function, npy_intp vehicle, size_t k,
                                const double *path, size_t width, double min_regularity, PyObject *states)
{
    const int size = model->regularity_size;
    double *margin = PyMem_Calloc(2 * (size_t)size, sizeof(double)), *previous = margin + size;
    if (margin == NULL) {
        PyErr_NoMemory();
        return;
    }
    model->regularity(path + k * width, margin);
    if (k > 0) model->regularity(path + (k - 1) * width, previous);
    int j = 0;
    while (j < size - 1 && !model->singular(margin[j], k > 0 ? &previous[j] : NULL, min_regularity)) ++j;
    const int crossed = !model->singular(margin[j], NULL, min_regularity);  /* singular only by its sign change */
    raise_singular(model, function, vehicle, (npy_intp)k, margin[j], min_regularity, crossed, previous[j], states);
    PyMem_Free(margin);
}

/* A function of the C library, point by point: in[] are its `count` arguments. */
static PyObject *run_library(const qg_function *function, const qg_argument *in, int count, npy_intp n)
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
static PyObject *run_kernel(const qg_model *model, const qg_function *function, const qg_argument *in, npy_intp n,
                            double dt, double min_regularity, PyObject *given)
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
    qg_batch batch = {
        .x = qg_data(&in[0]), .u = qg_data(&in[1]), .p = qg_data(&in[2]),
        .x_stride = qg_stride(&in[0], (size_t)in[0].width), .u_stride = qg_stride(&in[1], (size_t)in[1].width),
        .p_stride = qg_stride(&in[2], (size_t)in[2].width), .dt = dt, .min_regularity = min_regularity,
        .dense = function->dense, .singular = SIZE_MAX,
    };
    for (int r = 0; r < count; ++r) batch.out[function->results[r].slot] = (double *)PyArray_DATA(out[r]);
    if (!qg_run_batch(function->name, function->work, &batch, n < 0 ? 1 : (size_t)n, function->grain,
                      n >= QG_KEEP_GIL_BELOW)) goto done;
    if (batch.singular != SIZE_MAX) {
        raise_singular(model, function->name, in[0].n < 0 ? -1 : (npy_intp)batch.singular, -1, batch.margin,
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

/* The rollout kernel of in[] = (x0, U, p) and dt: the states of every vehicle, each stopped at
 * its first singular state (the error carries them). */
static PyObject *run_rollout(const qg_model *model, const qg_function *function, const qg_argument *in, npy_intp n,
                             double dt, double min_regularity)
{
    const int ndim = PyArray_NDIM(in[1].array);
    const npy_intp steps = PyArray_DIMS(in[1].array)[ndim - 2];
    const Py_ssize_t width = function->results[0].tail[1], tail[] = {steps + 1, width};
    const size_t vehicles = n < 0 ? 1 : (size_t)n;
    PyArrayObject *out = qg_new_output(function->name, n, 2, tail);
    size_t *regular_states = PyMem_Malloc(sizeof(size_t) * (vehicles + 1));
    if (out == NULL || regular_states == NULL) {
        if (regular_states == NULL) PyErr_NoMemory();
        Py_CLEAR(out);
        goto done;
    }
    qg_batch batch = {
        .x = qg_data(&in[0]), .u = qg_data(&in[1]), .p = qg_data(&in[2]),
        .x_stride = qg_stride(&in[0], (size_t)width), .u_stride = qg_stride(&in[1], (size_t)steps * (size_t)in[1].width),
        .p_stride = qg_stride(&in[2], (size_t)in[2].width), .steps = (size_t)steps, .dt = dt,
        .min_regularity = min_regularity, .out = {(double *)PyArray_DATA(out), NULL}, .regular_states = regular_states,
        .singular = SIZE_MAX,
    };
    /* the grain counts states: a thread is given whole tiles of vehicles of at least that many */
    const size_t grain = steps > 0 ? function->grain / (size_t)steps + TILE : function->grain;
    if (!qg_run_batch(function->name, function->work, &batch, vehicles, grain,
                      (size_t)vehicles * (size_t)steps >= QG_KEEP_GIL_BELOW)) {
        Py_CLEAR(out);
        goto done;
    }
    for (size_t i = 0; model->regularity != NULL && i < vehicles; ++i) {
        if (regular_states[i] > (size_t)steps) continue;
        const double *path = (const double *)PyArray_DATA(out) + i * (size_t)(steps + 1) * (size_t)width;
        raise_singular_path(model, function->name, n < 0 ? -1 : (npy_intp)i, regular_states[i], path, (size_t)width,
                            min_regularity, (PyObject *)out);
        Py_CLEAR(out);
        break;
    }
done:
    PyMem_Free(regular_states);
    return (PyObject *)out;
}

PyObject *qg_call(const qg_model *model, const qg_function *function, PyObject *const *args, Py_ssize_t nargs)
{
    const Py_ssize_t inputs = function->input_count;  /* min_regularity and out= follow */
    qg_argument in[QG_MAX_INPUTS];
    int arrays = 0, parameters = -1;
    double dt = 0.0, min_regularity = 0.0;
    npy_intp n;
    PyObject *returned = NULL;
    if (!qg_check_count(function->name, function->signature, nargs, inputs,
                        inputs + function->guarded + function->takes_out)) return NULL;
    for (Py_ssize_t i = 0; i < inputs; ++i) {
        const qg_input *input = &function->inputs[i];
        if (input->kind == QG_DT) {
            if (!qg_take_dt(args[i], &dt)) goto done;
            continue;
        }
        if (input->kind == QG_PARAMETERS) parameters = arrays;
        in[arrays] = (qg_argument){input->name, input->width, NULL, -1};
        if (!qg_take(&in[arrays++], args[i], input->kind == QG_SCHEDULE ? 2 : 1)) goto done;
    }
    if (!qg_batch_size(in, arrays, &n)) goto done;
    if (function->guarded && nargs > inputs && !qg_take_min_regularity(args[inputs], &min_regularity)) goto done;
    if (parameters >= 0 && !valid_parameters(model, &in[parameters])) goto done;
    switch (function->method) {
    case QG_LIBRARY:
        returned = run_library(function, in, arrays, n);
        break;
    case QG_KERNEL: {
        const Py_ssize_t out = inputs + function->guarded;
        returned = run_kernel(model, function, in, n, dt, min_regularity,
                              function->takes_out && nargs > out ? args[out] : NULL);
        break;
    }
    case QG_ROLLOUT:
        returned = run_rollout(model, function, in, n, dt, min_regularity);
        break;
    }
done:
    qg_release(in, arrays);
    return returned;
}

PyDoc_STRVAR(doc_threads, "threads(n=None)\n--\n\nSet how many threads a large batch may use (0: every CPU); returns the number in effect.");

static PyObject *threads(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (!qg_check_count("threads", "(n=None)", nargs, 0, 1)) return NULL;
    qg_count_cpus();
    if (nargs == 1 && args[0] != Py_None) {
        const long n = PyLong_AsLong(args[0]);
        if (n == -1 && PyErr_Occurred()) return NULL;
        if (n < 0 || n > QG_MAX_THREADS) {
            PyErr_Format(PyExc_ValueError, "threads: n must be in [0, %d], got %ld", QG_MAX_THREADS, n);
            return NULL;
        }
        qg_set_thread_limit((int)n);
    }
    return PyLong_FromSize_t(qg_thread_count());
}

static PyMethodDef module_functions[] = {
    {"threads", (PyCFunction)(void (*)(void))threads, METH_FASTCALL, doc_threads},
    {NULL, NULL, 0, NULL},
};

PyObject *qg_module_create(PyModuleDef *definition, const qg_model *model)
{
    if (!qg_import_numpy() || !qg_pool_init()) return NULL;
    PyObject *errors = PyImport_ImportModule("quadgen.errors");
    if (errors == NULL) return NULL;
    ParamsError = PyObject_GetAttrString(errors, "ParamsError");
    SingularStateError = PyObject_GetAttrString(errors, "SingularStateError");
    Py_DECREF(errors);
    if (ParamsError == NULL || SingularStateError == NULL) return NULL;
    PyObject *module = PyModule_Create(definition);
    if (module == NULL) return NULL;
    PyObject *min_regularity = PyFloat_FromDouble(model->min_regularity), *rounding = PyFloat_FromDouble(model->rounding);
    const int added = PyModule_AddFunctions(module, module_functions) == 0
                      && PyModule_AddStringConstant(module, "model", model->name) == 0
                      && PyModule_AddObjectRef(module, "MIN_REGULARITY", min_regularity) == 0
                      && PyModule_AddObjectRef(module, "ROUNDING", rounding) == 0;
    Py_XDECREF(min_regularity);
    Py_XDECREF(rounding);
    if (!added) Py_CLEAR(module);
    return module;
}
