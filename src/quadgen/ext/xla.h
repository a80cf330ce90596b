/*
 * The tile kernels as XLA FFI handlers (XLA's typed custom calls), which the jax backend calls on
 * CPU in place of XLA's own code for the same function (src/quadgen/jax_kernels.py). Compiled
 * with the handlers when the build finds jaxlib's FFI header (setup.py defines QG_XLA_FFI), and
 * without (an empty table) otherwise. The same for every model: the generated module.c names
 * its handlers with QG_XLA_HANDLER and lists them with QG_XLA_ENTRY.
 */
#ifndef QG_XLA_H
#define QG_XLA_H

#include "functions.h"

#ifdef QG_XLA_FFI
#include "xla/ffi/api/c_api.h"

/* A kernel's, a rollout's or a closed loop's call from XLA: its inputs in the descriptor's order
 * (xla.c: take_inputs), its results (n, size), a closed loop's the states, the inputs applied and
 * the saturation flags (bool). */
XLA_FFI_Error *qg_xla_call(const qg_function *function, XLA_FFI_CallFrame *frame);

#define QG_XLA_HANDLER(name)                                            \
    static XLA_FFI_Error *xla_##name(XLA_FFI_CallFrame *frame)          \
    {                                                                   \
        return qg_xla_call(&function_##name, frame);                    \
    }
#define QG_XLA_ENTRY(name) {#name, (qg_xla_function)xla_##name},
#else
#define QG_XLA_HANDLER(name)
#define QG_XLA_ENTRY(name)
#endif

#endif /* QG_XLA_H */
