/* Benchmark loops (not part of the engine core: this file has a clock and floating
 * point). Each timed call is measured alone with CLOCK_MONOTONIC; the cost of reading
 * the clock (measured by bench_clock_overhead_ns) is reported beside the results. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <time.h>

#include "mirosot.h"
#include "fis.h"

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

double bench_clock_overhead_ns(int reps)
{
    int64_t t0 = now_ns(), t1 = t0;
    int i;
    for (i = 0; i < reps; i++) t1 = now_ns();
    return reps > 0 ? (double)(t1 - t0) / reps : 0.0;
}

void bench_noop(void) {}

/* Whole-team steps over n_frames frames, repeated reps times from a reset engine;
 * out_ns[reps * n_frames] receives each step's time. Returns 0, or the error code. */
int bench_step(const mirosot_tables_t *t, engine_t *e, const mirosot_frame_t *frames,
               int n_frames, int reps, int64_t *out_ns)
{
    mirosot_commands_t cmd;
    int r, i, rc = mirosot_engine_init(e, t);
    if (rc != 0) return rc;
    for (r = 0; r < reps; r++) {
        mirosot_engine_reset(e);
        for (i = 0; i < n_frames; i++) {
            int64_t t0 = now_ns();
            mirosot_engine_step(e, &frames[i], &cmd);
            out_ns[(int64_t)r * n_frames + i] = now_ns() - t0;
        }
    }
    return 0;
}

/* One complete 729-rule inference (fis_infer_full, no pruning) per timed sample of
 * `inner` calls; out_ns[samples] holds the per-inference time of each sample. */
int32_t bench_fis(const mirosot_tables_t *t, const q16_t *s, int n_states, int samples,
                  int inner, int64_t *out_ns)
{
    int k, j;
    int32_t sink = 0;
    for (k = 0; k < samples; k++) {
        int64_t t0 = now_ns();
        for (j = 0; j < inner; j++) sink += fis_infer_full(t, s + 6 * ((k * inner + j) % n_states));
        out_ns[k] = (now_ns() - t0) / (inner > 0 ? inner : 1);
    }
    return sink; /* keeps the calls from being optimised away */
}

/* The naive double-precision baseline: the same bell/product/Sugeno system. */
double naive_fis_double(const double *s, const double *a, const double *b, const double *c,
                        const double *cons)
{
    double mu[18], num = 0.0, den = 0.0;
    int i, j;
    for (i = 0; i < 18; i++) {
        double u = fabs((s[i / 3] - c[i]) / a[i]);
        mu[i] = 1.0 / (1.0 + pow(u, 2.0 * b[i]));
    }
    for (j = 0; j < 729; j++) {
        int r = j, k;
        double w = 1.0;
        for (k = 5; k >= 0; k--) {
            w *= mu[k * 3 + r % 3];
            r /= 3;
        }
        num += w * cons[j];
        den += w;
    }
    return den > 0.0 ? num / den : 0.0;
}

int bench_naive(const double *s, int n_states, const double *a, const double *b, const double *c,
                const double *cons, int samples, int inner, int64_t *out_ns, double *sink)
{
    int k, j;
    double acc = 0.0;
    for (k = 0; k < samples; k++) {
        int64_t t0 = now_ns();
        for (j = 0; j < inner; j++)
            acc += naive_fis_double(s + 6 * ((k * inner + j) % n_states), a, b, c, cons);
        out_ns[k] = (now_ns() - t0) / (inner > 0 ? inner : 1);
    }
    *sink = acc;
    return 0;
}
