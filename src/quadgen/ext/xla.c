/*
 * The tile kernels called by XLA (xla.h): a typed FFI call's buffers taken as a batch of the
 * kernel's points, run in the extension's threads (the same split, so the same bits, as from
 * Python). Nothing here looks at a value, as nothing in a traced JAX function can: parameters,
 * finiteness and the singularity are the caller's to check (quadgen.load("jax") does).
 */
#include "xla.h"

#ifdef QG_XLA_FFI

#include <stdio.h>
#include <stdlib.h>

#include "pool.h"

static XLA_FFI_Error *failure(const XLA_FFI_CallFrame *frame, XLA_FFI_Error_Code code, const char *message)
{
    XLA_FFI_Error_Create_Args args = {
        .struct_size = XLA_FFI_Error_Create_Args_STRUCT_SIZE, .extension_start = NULL, .message = message, .errc = code,
    };
    return frame->api->XLA_FFI_Error_Create(&args);
}

/* XLA asks a handler, before it calls it, which version of the FFI it was compiled against. */
static XLA_FFI_Error *metadata(const XLA_FFI_CallFrame *frame)
{
    XLA_FFI_Metadata_Extension *extension = (XLA_FFI_Metadata_Extension *)frame->extension_start;
    if (extension->extension_base.struct_size < XLA_FFI_Metadata_Extension_STRUCT_SIZE
        || extension->metadata->struct_size < XLA_FFI_Metadata_STRUCT_SIZE) {
        return failure(frame, XLA_FFI_Error_Code_INVALID_ARGUMENT, "quadgen: XLA's FFI metadata is older than its header");
    }
    extension->metadata->api_version = (XLA_FFI_Api_Version){
        .struct_size = XLA_FFI_Api_Version_STRUCT_SIZE, .extension_start = NULL,
        .major_version = XLA_FFI_API_MAJOR, .minor_version = XLA_FFI_API_MINOR,
    };
    extension->metadata->traits = 0;
    return NULL;
}

/* Buffer i of `list` if it is of type `dtype` and rank `rank`; NULL otherwise. */
static const XLA_FFI_Buffer *buffer(void **list, const XLA_FFI_ArgType *types, int64_t i, XLA_FFI_DataType dtype,
                                    int64_t rank)
{
    const XLA_FFI_Buffer *b = list[i];
    return types[i] == XLA_FFI_ArgType_BUFFER && b->dtype == dtype && b->rank == rank ? b : NULL;
}

/* What a call is given, taken from its buffers by the descriptor's inputs: each point argument a
 * (n or 1, width) float64 array (1: the same for every point, read with stride 0), a schedule a
 * (n or 1, steps × width) one, dt a float64 scalar and a number of steps an int64 scalar. */
typedef struct {
    const double *data[QG_MAX_INPUTS];
    size_t stride[QG_MAX_INPUTS];
    double dt;
    int64_t steps;  /* -1 until a schedule or a number of steps gives it */
} taken;

static int take_inputs(const qg_function *function, const XLA_FFI_CallFrame *frame, int64_t n, taken *in,
                       char *message, size_t size)
{
    in->steps = -1;
    for (int i = 0; i < function->input_count; ++i) {
        const qg_input *input = &function->inputs[i];
        const XLA_FFI_Buffer *b;
        int64_t width = input->width;
        in->data[i] = NULL;
        in->stride[i] = 0;
        if (input->kind == QG_DT || input->kind == QG_STEPS) {
            const int dt = input->kind == QG_DT;
            b = buffer(frame->args.args, frame->args.types, i, dt ? XLA_FFI_DataType_F64 : XLA_FFI_DataType_S64, 0);
            if (b == NULL) {
                snprintf(message, size, "quadgen %s: %s is not a%s scalar", function->name, input->name,
                         dt ? " float64" : "n int64");
                return 0;
            }
            if (dt) in->dt = *(const double *)b->data;
            else in->steps = *(const int64_t *)b->data;
            continue;
        }
        b = buffer(frame->args.args, frame->args.types, i, XLA_FFI_DataType_F64, 2);
        if (b != NULL && input->kind == QG_SCHEDULE) {  /* as many steps as the others give, if they give any */
            const int64_t steps = b->dims[1] / width;
            width = in->steps < 0 || steps == in->steps ? steps * width : -1;
            if (in->steps < 0) in->steps = steps;
        }
        if (b == NULL || b->dims[1] != width || (b->dims[0] != n && b->dims[0] != 1)) {
            snprintf(message, size, "quadgen %s: %s is not (%lld or 1, %s%lld) float64", function->name, input->name,
                     (long long)n, input->kind == QG_SCHEDULE ? "steps × " : "", (long long)input->width);
            return 0;
        }
        in->data[i] = b->data;
        in->stride[i] = b->dims[0] == 1 ? 0 : (size_t)width;
    }
    return 1;
}

/* The number of steps of a call: its first schedule's (a rollout's inputs, a closed loop's
 * reference), 0 for none; take_inputs checks the buffers. */
static int64_t steps_of(const qg_function *function, const XLA_FFI_CallFrame *frame)
{
    for (int i = 0; i < function->input_count; ++i) {
        const XLA_FFI_Buffer *b = buffer(frame->args.args, frame->args.types, i, XLA_FFI_DataType_F64, 2);
        if (function->inputs[i].kind == QG_SCHEDULE && b != NULL) return b->dims[1] / function->inputs[i].width;
    }
    return 0;
}

/* Result r: (n, size) of `dtype`, n the first result's rows; its data, or NULL. */
static void *take_result(const qg_function *function, const XLA_FFI_CallFrame *frame, int r, int64_t *n, int64_t size,
                         XLA_FFI_DataType dtype, char *message, size_t message_size)
{
    const XLA_FFI_Buffer *out = buffer(frame->rets.rets, (const XLA_FFI_ArgType *)frame->rets.types, r, dtype, 2);
    if (out == NULL || out->dims[1] != size || (*n >= 0 && out->dims[0] != *n)) {
        snprintf(message, message_size, "quadgen %s: result %d is not (n, %lld) of its type", function->name, r,
                 (long long)size);
        return NULL;
    }
    *n = out->dims[0];
    return out->data;
}

/* The closed loop's kernel (functions.c: qg_run_closed_loop): the states, the inputs applied and
 * the saturation flags of every vehicle, none stopped (min_regularity 0, as nothing traced can
 * raise); x_ref unused, as the reference of every step is given. 1 to run, 0 for no vehicle, -1
 * with the message for a malformed call. */
static int closed_loop(const qg_function *function, const XLA_FFI_CallFrame *frame, qg_batch *batch,
                       qg_control *control, taken *in, int64_t *n, char *message, size_t size)
{
    const int64_t steps = steps_of(function, frame);
    double *states = take_result(function, frame, 0, n, (steps + 1) * function->inputs[0].width, XLA_FFI_DataType_F64,
                                 message, size);
    double *inputs = states == NULL ? NULL : take_result(function, frame, 1, n, steps * function->inputs[3].width,
                                                         XLA_FFI_DataType_F64, message, size);
    unsigned char *saturated = inputs == NULL ? NULL : take_result(function, frame, 2, n, steps, XLA_FFI_DataType_PRED,
                                                                   message, size);
    if (saturated == NULL || !take_inputs(function, frame, *n, in, message, size)) return -1;
    *control = (qg_control){
        .K = in->data[1], .x_ref = in->data[2], .u_ref = in->data[3], .bias = in->data[4], .limits = in->data[5],
        .mixer_p = in->data[7], .reference = in->data[10], .feedforward = in->data[11], .settle_band = NULL,
        .K_stride = in->stride[1], .x_ref_stride = in->stride[2], .u_ref_stride = in->stride[3],
        .bias_stride = in->stride[4], .limits_stride = in->stride[5], .mixer_p_stride = in->stride[7],
        .reference_stride = in->stride[10], .feedforward_stride = in->stride[11], .settle_band_stride = 0,
        .u = inputs, .saturated = saturated, .metrics = NULL,
    };
    batch->x = in->data[0], batch->x_stride = in->stride[0];
    batch->p = in->data[6], batch->p_stride = in->stride[6];
    batch->steps = (size_t)steps;
    batch->dt = in->dt;
    batch->out[0] = states;
    batch->control = control;
    return *n > 0;
}

XLA_FFI_Error *qg_xla_call(const qg_function *function, XLA_FFI_CallFrame *frame)
{
    if (frame->extension_start != NULL && frame->extension_start->type == XLA_FFI_Extension_Metadata) {
        return metadata(frame);
    }
    if (frame->stage != XLA_FFI_ExecutionStage_EXECUTE) return NULL;
    char message[200];
    const int loop = function->method == QG_CLOSED_LOOP, count = loop ? 3 : function->result_count;
    if (frame->args.size != function->input_count || frame->rets.size != count) {
        snprintf(message, sizeof message, "quadgen %s: called with %lld arguments and %lld results, not %d and %d",
                 function->name, (long long)frame->args.size, (long long)frame->rets.size, function->input_count, count);
        return failure(frame, XLA_FFI_Error_Code_INVALID_ARGUMENT, message);
    }
    qg_batch batch = {
        .steps = 0, .dt = 0.0, .min_regularity = 0.0, .out = {NULL, NULL}, .regular_states = NULL,
        .dense = function->dense, .singular = SIZE_MAX, .margin = 0.0, .look = NULL, .watch = NULL, .control = NULL,
    };
    taken in;
    qg_control control;
    int64_t n = -1;
    int run;
    if (loop) {
        run = closed_loop(function, frame, &batch, &control, &in, &n, message, sizeof message);
    } else {
        const int64_t steps = steps_of(function, frame);  /* a rollout's: its states are steps + 1 a vehicle */
        run = 1;
        for (int r = 0; run > 0 && r < function->result_count; ++r) {
            const qg_result *result = &function->results[r];
            const int64_t size = result->rank == 1 ? result->tail[0]
                                 : (result->tail[0] == 0 ? steps + 1 : result->tail[0]) * result->tail[1];
            batch.out[result->slot] = take_result(function, frame, r, &n, size, XLA_FFI_DataType_F64, message,
                                                  sizeof message);
            if (batch.out[result->slot] == NULL) run = -1;
        }
        if (run > 0 && !take_inputs(function, frame, n, &in, message, sizeof message)) run = -1;
        /* the kernels' order: (x, u[, dt], p), dt not among them */
        const double *points[3] = {NULL, NULL, NULL};
        size_t strides[3] = {0, 0, 0};
        for (int i = 0, k = 0; run > 0 && i < function->input_count && k < 3; ++i) {
            if (function->inputs[i].kind == QG_DT) continue;
            points[k] = in.data[i];
            strides[k++] = in.stride[i];
        }
        batch.x = points[0], batch.u = points[1], batch.p = points[2];
        batch.x_stride = strides[0], batch.u_stride = strides[1], batch.p_stride = strides[2];
        batch.dt = in.dt;
        batch.steps = function->method == QG_ROLLOUT ? (size_t)steps : 0;
        if (run > 0) run = n > 0;
    }
    if (run < 0) return failure(frame, XLA_FFI_Error_Code_INVALID_ARGUMENT, message);
    if (run == 0) return NULL;
    /* where a rollout or closed loop notes each vehicle's first singular state (none: min_regularity 0) */
    size_t *regular_states = NULL;
    if (loop || function->method == QG_ROLLOUT) {
        regular_states = malloc(sizeof(size_t) * ((size_t)n + 1));
        if (regular_states == NULL) return failure(frame, XLA_FFI_Error_Code_RESOURCE_EXHAUSTED, "quadgen: out of memory");
        batch.regular_states = regular_states;
    }
    /* the grain counts states: a thread is given whole tiles of vehicles of at least that many */
    const size_t grain = batch.steps > 0 ? function->grain / batch.steps + TILE : function->grain;
    const int done = qg_run_unwatched(function->work, &batch, (size_t)n, grain);
    free(regular_states);
    if (!done) {
        snprintf(message, sizeof message, "quadgen %s: the process forked during this call; the child lacks the "
                 "threads that computed part of it", function->name);
        return failure(frame, XLA_FFI_Error_Code_ABORTED, message);
    }
    return NULL;
}

#endif /* QG_XLA_FFI */
