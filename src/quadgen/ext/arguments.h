/*
 * Taking the arguments of quadgen._ext's functions, the same for every model: arrays of points
 * (anything NumPy converts to float64 without loss; one point (w,) or a batch (N, w)), their
 * common batch size, the real numbers dt and min_regularity, and the caller's out= arrays, with
 * the errors that name the argument (tests/test_fuzz.py compares them with the NumPy backend's).
 */
#ifndef QG_ARGUMENTS_H
#define QG_ARGUMENTS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
/* One NumPy C API table for the module's files, held by arguments.c. */
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#define PY_ARRAY_UNIQUE_SYMBOL qg_numpy_api
#ifndef QG_NUMPY_API_HERE
#define NO_IMPORT_ARRAY
#endif
#include <numpy/arrayobject.h>

/* One array argument: its name, the width of a point, and, once taken, its array and batch size
 * (-1 for a single point). */
typedef struct {
    const char *name;
    npy_intp width;
    PyArrayObject *array;
    npy_intp n;
} qg_argument;

/* Fill NumPy's C API table, once when the module loads; 0 with the exception set on failure. */
int qg_import_numpy(void);

/* Take `object` as a->array, C-contiguous float64 of shape (w,) or (N, w) (`leading` = 1) or
 * (T, w) or (N, T, w) (`leading` = 2); 0 with an error naming the argument. */
int qg_take(qg_argument *a, PyObject *object, int leading);
/* The common batch size *n of `count` taken arguments (-1: every one a single point). */
int qg_batch_size(const qg_argument *in, int count, npy_intp *n);
void qg_release(qg_argument *in, int count);

static inline const double *qg_data(const qg_argument *a) { return (const double *)PyArray_DATA(a->array); }
/* The stride between points of a taken argument, `size`, or 0 for a single point (broadcast). */
static inline size_t qg_stride(const qg_argument *a, size_t size) { return a->n < 0 ? 0 : size; }

int qg_check_count(const char *function, const char *signature, Py_ssize_t nargs, Py_ssize_t low, Py_ssize_t high);
int qg_take_dt(PyObject *object, double *dt);
int qg_take_min_regularity(PyObject *object, double *min_regularity);

/* A result of shape (n, *tail), or tail alone when n < 0: a new array, or for qg_take_out the
 * caller's `given` (NULL or None: a new one) when it is exactly that. */
PyArrayObject *qg_new_output(const char *function, npy_intp n, int rank, const Py_ssize_t *tail);
PyArrayObject *qg_take_out(const char *function, PyObject *given, npy_intp n, int rank, const Py_ssize_t *tail);
/* The caller's out= for result r of `count` (a tuple of them when count is 2), in *item. */
int qg_out_item(PyObject *given, int count, int r, PyObject **item);
int qg_overlap(PyArrayObject *a, PyArrayObject *b);
int qg_out_needs_a_copy(PyArrayObject *out, const qg_argument *in, int count, npy_intp n);
void qg_copy_results(PyArrayObject **out, PyArrayObject **callers, int count);

#endif /* QG_ARGUMENTS_H */
