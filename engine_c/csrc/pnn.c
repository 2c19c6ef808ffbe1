/* PNN action prediction (pnn.h). Golden model: engine_c/golden/pnn.py. */
#include "pnn.h"

#define SIGMA_CAP (1 << 26) /* sigma <= 1024.0 keeps 2 sigma^2 (Q32) < 2^54 */
#define NORM_BITS 46        /* posteriors: products scaled below 2^46 before * 2^16 */

void pnn_joint_state(const q16_t *s_all, int32_t agent, q16_t *joint)
{
    const int32_t self = agent < 0 ? 0 : (agent >= MIROSOT_N_AGENTS ? MIROSOT_N_AGENTS - 1 : agent);
    int32_t out = 0;
    for (int i = 0; i < MIROSOT_N_INPUTS; i++) {
        joint[out++] = s_all[self * MIROSOT_N_INPUTS + i];
    }
    for (int32_t p = 0; p < MIROSOT_N_AGENTS; p++) {
        if (p == self) {
            continue;
        }
        for (int i = 0; i < MIROSOT_N_INPUTS; i++) {
            joint[out++] = s_all[p * MIROSOT_N_INPUTS + i];
        }
    }
}

static int64_t unit(q16_t v) { return q16_clamp(v, 0, Q16_ONE); }

q16_t pnn_pattern(const q16_t *s, const q16_t *w, int32_t dim, q16_t sigma)
{
    const int32_t n = dim < 0 ? 0 : (dim > MIROSOT_PNN_DIM ? MIROSOT_PNN_DIM : dim);
    int64_t d2 = 0; /* squared distance, Q32, < 24 * 2^32 */
    for (int32_t i = 0; i < n; i++) {
        const int64_t d = unit(s[i]) - unit(w[i]);
        d2 += d * d;
    }
    const int64_t sig = sigma < 1 ? 1 : (sigma > SIGMA_CAP ? SIGMA_CAP : sigma);
    const int64_t den = 2 * sig * sig;                 /* 2 sigma^2, Q32 */
    const int64_t x = (d2 * Q16_ONE + den / 2) / den; /* Q16, half up (non-negative) */
    return q16_exp_neg(q16_sat(x));                    /* Eq 4 */
}

void pnn_class_densities(const mirosot_tables_t *t, const q16_t *joint, q16_t *f)
{
    const q16_t sigma = t->params[MIROSOT_PARAM_PNN_SIGMA];
    q16_t w[MIROSOT_PNN_DIM];
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        const int32_t n = (int32_t)t->pnn_n[k];
        if (n == 0) {
            f[k] = 0;
            continue;
        }
        int64_t sum = 0;
        for (int32_t j = 0; j < n; j++) {
            for (int i = 0; i < MIROSOT_PNN_DIM; i++) {
                w[i] = mirosot_tables_sample(t, k, j, i);
            }
            sum += pnn_pattern(joint, w, MIROSOT_PNN_DIM, sigma); /* Eq 5 */
        }
        f[k] = (q16_t)((sum + n / 2) / n); /* Eq 7: the 1/n_K mean, half up */
    }
}

void pnn_priors(const mirosot_tables_t *t, q16_t *h)
{
    int64_t v = 0;
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        v += t->pnn_class_count[k];
    }
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        h[k] = v == 0 ? 0 : (q16_t)(((int64_t)t->pnn_class_count[k] * Q16_ONE + v / 2) / v); /* Eq 9 */
    }
}

void pnn_posteriors(const mirosot_tables_t *t, const q16_t *joint, q16_t *post)
{
    q16_t h[MIROSOT_N_ACTIONS];
    q16_t f[MIROSOT_N_ACTIONS];
    int64_t p[MIROSOT_N_ACTIONS];
    pnn_priors(t, h);
    pnn_class_densities(t, joint, f);
    int64_t total = 0;
    int64_t h_total = 0;
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        const int64_t loss = q16_clamp(t->pnn_loss[k], 0, MIROSOT_PNN_LOSS_MAX);
        p[k] = (int64_t)h[k] * loss * f[k]; /* Eq 8 numerator, Q48 < 2^58 */
        total += p[k];
        h_total += h[k];
    }
    if (total == 0) {
        /* No evidence: fall back to the priors, or uniform without counts. */
        for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
            post[k] = h_total == 0 ? (Q16_ONE + 3) / 6 : h[k];
        }
        return;
    }
    int shift = 0;
    while ((total >> shift) >= (INT64_C(1) << NORM_BITS)) {
        shift++;
    }
    int64_t scaled_total = 0;
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        p[k] >>= shift; /* non-negative: a floor */
        scaled_total += p[k];
    }
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        post[k] = (q16_t)((p[k] * Q16_ONE + scaled_total / 2) / scaled_total); /* Eq 8 normalised */
    }
}

int32_t pnn_predict(const q16_t *post)
{
    int32_t best = 0;
    for (int k = 1; k < MIROSOT_N_ACTIONS; k++) {
        if (post[k] > post[best]) {
            best = k;
        }
    }
    return best + 1;
}
