/*
 * The threads of quadgen._ext: a batch split between a persistent pool of worker threads in
 * whole tiles, the GIL released, Python's signal handlers run now and then while it computes
 * (Ctrl-C stops it), and a pool that survives fork(). The same for every model.
 */
#ifndef QG_POOL_H
#define QG_POOL_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "batch.h"

/* The most threads a batch is split between. */
#define QG_MAX_THREADS 64

/* When the module loads: count the CPUs, register the fork handlers (once in a process) and note
 * Python's main thread. 0 with the exception set when that fails. */
int qg_pool_init(void);

/* How many CPUs this process may run on, read anew (the affinity may have changed). */
void qg_count_cpus(void);

/* How many threads a large batch may use: `limit`, or every CPU when 0 (the default). */
void qg_set_thread_limit(int limit);
size_t qg_thread_count(void);

/* Run `work` over the n points of `batch`, in threads of at least `grain` points each, and merge
 * the first singular point into the batch. The GIL is released when `release`, and the signal
 * handlers run when the caller is Python's main thread (the only one Python runs them in). 0
 * with the exception set when a signal handler raised, or forked while the workers computed
 * (the error names `function`). */
int qg_run_batch(const char *function, qg_work work, qg_batch *batch, size_t n, size_t grain, int release);

/* The same from a thread that is not Python's (XLA's, xla.c): no GIL, no signal handlers. 0 when
 * the process forked while the workers computed (the result is incomplete). */
int qg_run_unwatched(qg_work work, qg_batch *batch, size_t n, size_t grain);

#endif /* QG_POOL_H */
