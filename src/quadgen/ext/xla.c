/*
 * The tile kernels called by XLA (xla.h): a typed FFI call's buffers taken as a batch of the
 * kernel's points, run in the extension's threads (the same split, so the same bits, as from
 * Python). Nothing here looks at a value, as nothing in a traced JAX function can: parameters,
 * finiteness and the singularity are the caller's to check (quadgen.load("jax") does).
 */
#include "xla.h"

#ifdef QG_XLA_FFI

#include <stdio.h>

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

/* Buffer i of `list` as a (rows, width) float64 array (a scalar for width 0); NULL otherwise. */
static const XLA_FFI_Buffer *matrix(void **list, const XLA_FFI_ArgType *types, int64_t i, int64_t width)
{
    const XLA_FFI_Buffer *buffer = list[i];
    if (types[i] != XLA_FFI_ArgType_BUFFER || buffer->dtype != XLA_FFI_DataType_F64) return NULL;
    if (width == 0) return buffer->rank == 0 ? buffer : NULL;
    return buffer->rank == 2 && buffer->dims[1] == width ? buffer : NULL;
}

XLA_FFI_Error *qg_xla_call(const qg_function *function, XLA_FFI_CallFrame *frame)
{
    if (frame->extension_start != NULL && frame->extension_start->type == XLA_FFI_Extension_Metadata) {
        return metadata(frame);
    }
    if (frame->stage != XLA_FFI_ExecutionStage_EXECUTE) return NULL;
    char message[160];
    const int count = function->result_count;
    if (frame->args.size != function->input_count || frame->rets.size != count) {
        snprintf(message, sizeof message, "quadgen %s: called with %lld arguments and %lld results, not %d and %d",
                 function->name, (long long)frame->args.size, (long long)frame->rets.size, function->input_count, count);
        return failure(frame, XLA_FFI_Error_Code_INVALID_ARGUMENT, message);
    }
    /* every result has a row per point, and every input one row per point or one for all */
    qg_batch batch = {
        .steps = 0, .dt = 0.0, .min_regularity = 0.0, .out = {NULL, NULL}, .regular_states = NULL,
        .dense = function->dense, .singular = SIZE_MAX, .margin = 0.0, .look = NULL, .watch = NULL, .control = NULL,
    };
    int64_t n = -1;
    for (int r = 0; r < count; ++r) {
        const qg_result *result = &function->results[r];
        const int64_t size = result->rank == 1 ? result->tail[0] : result->tail[0] * result->tail[1];
        const XLA_FFI_Buffer *out = matrix(frame->rets.rets, (const XLA_FFI_ArgType *)frame->rets.types, r, size);
        if (out == NULL || (n >= 0 && out->dims[0] != n)) {
            snprintf(message, sizeof message, "quadgen %s: result %d is not (n, %lld) float64", function->name, r,
                     (long long)size);
            return failure(frame, XLA_FFI_Error_Code_INVALID_ARGUMENT, message);
        }
        n = out->dims[0];
        batch.out[result->slot] = out->data;
    }
    const double *points[3] = {NULL, NULL, NULL};
    size_t strides[3] = {0, 0, 0};
    for (int i = 0, k = 0; i < function->input_count; ++i) {
        const qg_input *input = &function->inputs[i];
        const XLA_FFI_Buffer *in = matrix(frame->args.args, frame->args.types, i, input->width);
        if (in == NULL || (input->width > 0 && in->dims[0] != n && in->dims[0] != 1) || k > 2) {
            snprintf(message, sizeof message, "quadgen %s: %s is not (%lld or 1, %lld) float64", function->name,
                     input->name, (long long)n, (long long)input->width);
            return failure(frame, XLA_FFI_Error_Code_INVALID_ARGUMENT, message);
        }
        if (input->kind == QG_DT) {
            batch.dt = *(const double *)in->data;
            continue;
        }
        points[k] = in->data;
        strides[k++] = in->dims[0] == 1 ? 0 : (size_t)input->width;
    }
    batch.x = points[0], batch.u = points[1], batch.p = points[2];
    batch.x_stride = strides[0], batch.u_stride = strides[1], batch.p_stride = strides[2];
    if (n > 0 && !qg_run_unwatched(function->work, &batch, (size_t)n, function->grain)) {
        snprintf(message, sizeof message, "quadgen %s: the process forked during this call; the child lacks the "
                 "threads that computed part of it", function->name);
        return failure(frame, XLA_FFI_Error_Code_ABORTED, message);
    }
    return NULL;
}

#endif /* QG_XLA_FFI */
