/*
 * One batch of quadgen._ext's work: what the entry point (functions.c) hands a kernel's run
 * (runs.h, over generated/extension/<model>.kernels.h) and the thread pool (pool.c) splits between
 * threads. The same for every model: a run reads the widths of x, u and p from the model's macros.
 */
#ifndef QG_BATCH_H
#define QG_BATCH_H

#include <stddef.h>

/* Points per tile: a kernel computes TILE points at a time, and a batch is split between threads
 * in whole tiles, so that each point is computed the same whatever the split. */
#define TILE 8

/* A closed loop's controller u = u_ref - K (x - x_ref) (K row-major, inputs by states), its
 * per-step reference (NULL: x_ref) and feedforward (NULL: u_ref), the parameters its mixer inverts
 * W with, the vehicles' input bias and rotor-speed limits (sigma_min, sigma_max) and the metrics'
 * settling band, each one per vehicle or, with stride 0, shared; and what it keeps, each left NULL
 * when not wanted. */
typedef struct {
    const double *K, *x_ref, *u_ref, *bias, *limits, *reference, *feedforward, *mixer_p, *settle_band;
    size_t K_stride, x_ref_stride, u_ref_stride, bias_stride, limits_stride, reference_stride, feedforward_stride,
        mixer_p_stride, settle_band_stride;
    double *u;                 /* out: (vehicle, step, input), the inputs applied */
    unsigned char *saturated;  /* out: (vehicle, step), whether a rotor was at a limit (with u) */
    double *metrics;           /* out: (vehicle, QG_METRICS), a flight's metrics */
} qg_control;

/* A flight's metrics, in order: the largest position error (m) and attitude error (rad), the final
 * position error, the settling time and the time some rotor was saturated (s). */
#define QG_METRICS 5

/* One batch, split between threads by points (vehicles for a rollout). */
typedef struct {
    const double *x, *u, *p;
    size_t x_stride, u_stride, p_stride, steps;
    double dt, min_regularity;
    double *out[2];        /* the results; a kernel of two functions skips one left NULL */
    size_t *regular_states;
    int dense;             /* A, B: write dense matrices, or the nonzeros alone */
    size_t singular;       /* out: the first point too near the singularity, or SIZE_MAX */
    double margin;         /* out: its regularity */
    int (*look)(void *);   /* of a watched batch (watch not NULL): nonzero when it must stop */
    void *watch;           /* look's argument */
    const qg_control *control;  /* a closed loop's; NULL otherwise */
} qg_batch;

/* A kernel's work: the points (vehicles, for a rollout) [begin, end) of a batch. */
typedef void (*qg_work)(qg_batch *batch, size_t begin, size_t end);

#endif /* QG_BATCH_H */
