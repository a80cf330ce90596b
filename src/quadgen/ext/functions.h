/*
 * What a function of quadgen._ext is, the same for every model: the generated module.c describes
 * its model (parameter rules, singularity) in a qg_model and each function (arguments, results,
 * how it is computed) in a qg_function, and each Python function is the one entry point, qg_call
 * (entry_point.h), with its descriptor.
 *
 * Every function takes NumPy arrays (or anything NumPy converts to float64 without loss), one
 * point (w,) or a batch (N, w), broadcasts single points against batches, returns a new array
 * (or fills the caller's out=), and releases the GIL while a batch computes. A long batch called
 * from the main thread still runs Python's signal handlers now and then (Ctrl-C stops it); the
 * thread pool survives fork().
 */
#ifndef QG_FUNCTIONS_H
#define QG_FUNCTIONS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "batch.h"

/* How an argument is given. */
typedef enum {
    QG_POINTS,      /* points: (w,) or (N, w) */
    QG_PARAMETERS,  /* points of p, (w,) or (N, w), each checked against the model's parameter rules */
    QG_SCHEDULE,    /* a rollout's inputs: (T, w) or (N, T, w) */
    QG_DT,          /* a finite real number */
    QG_STEPS,       /* a number of steps: an int >= 0 */
} qg_kind;

typedef struct {
    const char *name;
    qg_kind kind;
    Py_ssize_t width;  /* of a point (0 for dt) */
} qg_input;

/* One result: which of its kernel's functions it is (the batch's out[slot]) and its shape at one
 * point. A rollout's is (T + 1, tail[1]), T from its schedule. */
typedef struct {
    int slot, rank;
    Py_ssize_t tail[2];
} qg_result;

/* How a function is computed. */
typedef enum {
    QG_LIBRARY,  /* by the C library, point by point, in the caller's thread */
    QG_KERNEL,   /* by a tile kernel of (x, u[, dt], p), in threads */
    QG_ROLLOUT,  /* by the rollout kernel of (x0, U, dt, p), in threads */
    QG_CLOSED_LOOP,  /* by the closed-loop kernel (functions.c: qg_run_closed_loop), in threads */
    QG_FLIGHT_METRICS,  /* the same, keeping each flight's metrics alone */
} qg_method;

/* A C library function's batched form: in[i] and stride[i] are its i-th argument's. */
typedef void (*qg_library)(size_t n, const double *const in[], const size_t stride[], double *out);

#define QG_MAX_INPUTS 12

typedef struct {
    const char *name;
    const char *signature;  /* as a TypeError quotes it: "(x, u, p, min_regularity=0, out=None)" */
    qg_method method;
    int input_count;
    int optional;           /* how many of the last inputs may be left out or None (the closed loop's reference) */
    qg_input inputs[QG_MAX_INPUTS];
    int guarded;            /* takes min_regularity after its inputs (0 when absent): nearer the
                               singularity, a SingularStateError */
    int takes_out;          /* takes out= after min_regularity */
    int result_count;       /* 2: a tuple of the two */
    qg_result results[2];
    qg_library library;     /* QG_LIBRARY */
    qg_work work;           /* QG_KERNEL, QG_ROLLOUT */
    size_t grain;           /* the fewest points a thread is given (a rollout: states of all steps) */
    int dense;              /* QG_KERNEL: dense matrices, or their nonzeros alone */
} qg_function;

typedef struct {
    const char *name;
    int (*invalid_parameter)(const double *p);  /* 0, or 1 + the index of the first inadmissible */
    const char *const *parameter_rules;          /* what each parameter admits, as ParamsError says it */
    /* The singularity, NULL when the model has none: regularity(x) has regularity_size entries,
     * and `singular` is the model's rule for each (generated/c: MODEL_singular). */
    void (*regularity)(const double *x, double *margin);
    int regularity_size;
    int (*singular)(double margin, double min_regularity, int stepped, double previous);
    const char *regularity_output, *regularity_doc;
    double min_regularity, rounding;             /* the model's, the module's MIN_REGULARITY and ROUNDING */
} qg_model;

/* A function's XLA FFI handler (xla.h), by the function's name. */
typedef void (*qg_xla_function)(void);
typedef struct {
    const char *name;
    qg_xla_function handler;  /* an XLA_FFI_Handler, cast */
} qg_xla_handler;

/* The module of `definition` (its functions calling qg_call) with threads(), the model's name
 * and constants, and XLA_HANDLERS: {name: capsule} of `handlers` (a table that ends with a NULL
 * name). What PyInit__ext returns. */
PyObject *qg_module_create(PyModuleDef *definition, const qg_model *model, const qg_xla_handler *handlers);

#endif /* QG_FUNCTIONS_H */
