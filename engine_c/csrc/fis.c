/* Fuzzy inference (fis.h). Golden model: engine_c/golden/fis.py. */
#include "fis.h"

#define BELL_U_CAP (INT64_C(1) << 24) /* |x - c| / a capped at 256.0: mu is then <= 1 LSB anyway */
#define BELL_P_CAP (INT64_C(1) << 38) /* power capped at 2^22: mu rounds to 0 beyond it */

q16_t fis_bell(q16_t x, q16_t a, int32_t b, q16_t c)
{
    if (a <= 0 || b < 1) {
        return 0; /* the loader refuses such tables; a safe value all the same */
    }
    int64_t d = (int64_t)x - c;
    if (d < 0) {
        d = -d;
    }
    int64_t u = (d * Q16_ONE + a / 2) / a; /* |x - c| / a in Q16, half up (non-negative) */
    if (u > BELL_U_CAP) {
        u = BELL_U_CAP;
    }
    int64_t p = u; /* u^(2b) in Q16, by 2b - 1 multiplications rounded half up */
    for (int32_t k = 1; k < 2 * b; k++) {
        p = (p * u + Q16_HALF) >> 16;
        if (p > BELL_P_CAP) {
            p = BELL_P_CAP;
        }
    }
    const int64_t den = Q16_ONE + p;
    return (q16_t)(((INT64_C(1) << 32) + den / 2) / den); /* 1 / (1 + p), half up */
}

void fis_memberships(const mirosot_tables_t *t, const q16_t *s, q16_t *mu)
{
    for (int i = 0; i < MIROSOT_N_INPUTS; i++) {
        for (int k = 0; k < MIROSOT_N_TERMS; k++) {
            const int m = i * MIROSOT_N_TERMS + k;
            mu[m] = fis_bell(s[i], t->mf_a[m], t->mf_b[m], t->mf_c[m]);
        }
    }
}

/* Product of three memberships (Q16) in Q1.30: Q48 rounded half up to Q30. */
static int64_t triple_q30(q16_t m1, q16_t m2, q16_t m3)
{
    return ((int64_t)m1 * m2 * m3 + (INT64_C(1) << 17)) >> 18;
}

void fis_rule_strengths(const q16_t *mu, q30_t *alpha)
{
    int64_t left[27];
    int64_t right[27];
    for (int t1 = 0; t1 < 3; t1++) {
        for (int t2 = 0; t2 < 3; t2++) {
            for (int t3 = 0; t3 < 3; t3++) {
                const int j = t1 * 9 + t2 * 3 + t3;
                left[j] = triple_q30(mu[t1], mu[3 + t2], mu[6 + t3]);
                right[j] = triple_q30(mu[9 + t1], mu[12 + t2], mu[15 + t3]);
            }
        }
    }
    for (int l = 0; l < 27; l++) {
        for (int r = 0; r < 27; r++) {
            alpha[l * 27 + r] = (q30_t)((left[l] * right[r] + (INT64_C(1) << 29)) >> 30);
        }
    }
}

int32_t fis_winner_rule(const q16_t *mu)
{
    int32_t rule = 0;
    for (int i = 0; i < MIROSOT_N_INPUTS; i++) {
        int32_t best = 0;
        for (int k = 1; k < MIROSOT_N_TERMS; k++) {
            if (mu[i * 3 + k] > mu[i * 3 + best]) {
                best = k;
            }
        }
        rule = rule * 3 + best;
    }
    return rule;
}

void fis_fire(const mirosot_tables_t *t, const q16_t *s, q16_t threshold_q16, fis_result_t *r)
{
    fis_memberships(t, s, r->mu);
    fis_rule_strengths(r->mu, r->alpha);
    r->winner = fis_winner_rule(r->mu);
    const int64_t threshold = (int64_t)threshold_q16 * (1 << 14); /* Q16 -> Q30 */
    int64_t sum = 0;
    for (int j = 0; j < MIROSOT_N_RULES; j++) {
        if (r->alpha[j] < threshold) {
            r->alpha[j] = 0; /* pruned */
        }
        sum += r->alpha[j];
    }
    if (sum == 0) {
        /* Every rule pruned or underflowed: the winner rule alone decides. */
        for (int j = 0; j < MIROSOT_N_RULES; j++) {
            r->alpha[j] = 0;
            r->alpha_bar[j] = 0;
        }
        r->alpha[r->winner] = Q30_ONE;
        r->alpha_bar[r->winner] = Q30_ONE;
        r->sum = Q30_ONE;
        r->fallback = 1;
        return;
    }
    r->sum = sum;
    r->fallback = 0;
    /* alpha_bar = alpha / sum via one reciprocal: floor(2^62 / sum), then
     * (alpha * inv) / 2^32 rounded half up; alpha <= sum keeps it < 2^63. */
    const uint64_t inv = (UINT64_C(1) << 62) / (uint64_t)sum;
    for (int j = 0; j < MIROSOT_N_RULES; j++) {
        r->alpha_bar[j] = (q30_t)(((uint64_t)r->alpha[j] * inv + (UINT64_C(1) << 31)) >> 32);
    }
}

/* Eq 15 from raw strengths: sum_j alpha_j a_j / sum_j alpha_j, half up. */
static q16_t weighted_action(const q30_t *alpha, int64_t sum, const uint8_t *consequents)
{
    int64_t num = 0;
    for (int j = 0; j < MIROSOT_N_RULES; j++) {
        num += (int64_t)alpha[j] * consequents[j];
    }
    return (q16_t)((num * Q16_ONE + sum / 2) / sum); /* num <= 6 sum < 2^43 */
}

q16_t fis_defuzzify(const fis_result_t *r, const uint8_t *consequents)
{
    if (r->sum <= 0) {
        return q16_from_int(consequents[r->winner]);
    }
    return weighted_action(r->alpha, r->sum, consequents); /* Eq 15 */
}

int32_t fis_nearest_action(q16_t a_bar_q16)
{
    const q16_t a = q16_clamp(a_bar_q16, Q16_ONE, 6 * Q16_ONE);
    int32_t k = a >> 16; /* a >= Q16_ONE > 0 */
    if ((a & 0xFFFF) > Q16_HALF) {
        k += 1; /* Eq 26: nearest; an exact tie goes to the lower action */
    }
    return k > MIROSOT_N_ACTIONS ? MIROSOT_N_ACTIONS : k;
}

/* sum / 2^30 rounded half away from zero, saturated (Q46 -> Q16). */
static q16_t q46_to_q16(int64_t v)
{
    const int64_t half = INT64_C(1) << 29;
    return q16_sat(v >= 0 ? (v + half) >> 30 : -((-v + half) >> 30));
}

q16_t fis_q_value(const fis_result_t *r, const q16_t *q_rule)
{
    int64_t acc = 0;
    for (int j = 0; j < MIROSOT_N_RULES; j++) {
        acc += (int64_t)r->alpha_bar[j] * q_rule[j]; /* Eq 16; sum alpha_bar ~ 1 keeps |acc| < 2^62 */
    }
    return q46_to_q16(acc);
}

int32_t fis_qmax_action(const fis_result_t *r, const q16_t *q_rule_action, q16_t *q_out)
{
    int64_t acc[MIROSOT_N_ACTIONS] = {0};
    for (int j = 0; j < MIROSOT_N_RULES; j++) {
        const int64_t w = r->alpha_bar[j];
        if (w == 0) {
            continue;
        }
        for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
            acc[k] += w * q_rule_action[j * MIROSOT_N_ACTIONS + k];
        }
    }
    int32_t best = 0;
    for (int k = 1; k < MIROSOT_N_ACTIONS; k++) {
        if (acc[k] > acc[best]) {
            best = k; /* strictly greater: ties stay with the lower action */
        }
    }
    if (q_out != NULL) {
        *q_out = q46_to_q16(acc[best]);
    }
    return best + 1;
}

q16_t fis_infer_full(const mirosot_tables_t *t, const q16_t *s)
{
    q16_t mu[MIROSOT_N_MF];
    q30_t alpha[MIROSOT_N_RULES];
    fis_memberships(t, s, mu);
    fis_rule_strengths(mu, alpha);
    int64_t sum = 0;
    for (int j = 0; j < MIROSOT_N_RULES; j++) {
        sum += alpha[j];
    }
    if (sum == 0) {
        return q16_from_int(t->consequents[fis_winner_rule(mu)]);
    }
    return weighted_action(alpha, sum, t->consequents); /* Eq 15 */
}

int32_t fis_batch(const mirosot_tables_t *t, const q16_t *s, int32_t n, q16_t threshold_q16,
                  q30_t *alpha_bar, q16_t *a_bar)
{
    if (n < 0 || t == NULL || (n > 0 && (s == NULL || alpha_bar == NULL))) {
        return -1;
    }
    fis_result_t r;
    for (int32_t i = 0; i < n; i++) {
        fis_fire(t, s + (int64_t)i * MIROSOT_N_INPUTS, threshold_q16, &r);
        q30_t *out = alpha_bar + (int64_t)i * MIROSOT_N_RULES;
        for (int j = 0; j < MIROSOT_N_RULES; j++) {
            out[j] = r.alpha_bar[j];
        }
        if (a_bar != NULL) {
            a_bar[i] = fis_defuzzify(&r, t->consequents);
        }
    }
    return 0;
}
