/*
 * The generated C library timed from C, without Python: batched f, A + B and one RK4 step over n
 * points (argv[1]), median of 7 repetitions. Prints "work ns-per-state" lines.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "plus.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int by_value(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    const size_t n = argc > 1 ? (size_t)atol(argv[1]) : 100000;
    double *x = malloc(n * 12 * sizeof *x), *u = malloc(n * 4 * sizeof *u), *out = malloc(n * 144 * sizeof *out);
    double *out_b = malloc(n * 48 * sizeof *out_b);
    const double p[8] = {0.027, 9.80665, 0.046, 2.8799e-08, 7.2385e-10, 1.395e-05, 1.436e-05, 2.173e-05};
    if (!x || !u || !out || !out_b) return 1;
    srand(1);
    for (size_t i = 0; i < n * 12; ++i) x[i] = 2.0 * rand() / RAND_MAX - 1.0;
    for (size_t i = 0; i < n; ++i) {
        u[4 * i] = u[4 * i + 1] = u[4 * i + 2] = 1e-6;
        u[4 * i + 3] = 0.265;
    }
    const char *names[] = {"f", "A+B", "step"};
    for (int work = 0; work < 3; ++work) {
        double samples[7];
        for (int r = 0; r < 7; ++r) {
            const double start = now();
            if (work == 0) quadgen_plus_f_batch(n, x, 12, u, 4, p, 0, out);
            if (work == 1) {
                quadgen_plus_A_batch(n, x, 12, u, 4, p, 0, out);
                quadgen_plus_B_batch(n, x, 12, u, 4, p, 0, out_b);
            }
            if (work == 2) quadgen_plus_step_batch(n, x, 12, u, 4, 0.002, p, 0, out);
            samples[r] = (now() - start) / n * 1e9;
        }
        qsort(samples, 7, sizeof samples[0], by_value);
        printf("%s %.2f\n", names[work], samples[3]);
    }
    free(x); free(u); free(out); free(out_b);
    return 0;
}
