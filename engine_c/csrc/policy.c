/* Per-rule action choice with teammates marginalised (Eq 12-13) and the
 * team-level selection (Eq 15 + 26, or q-max); see policy.h. */
#include "policy.h"

#include <string.h>

/* Little-endian int32 read, as mirosot_rd_i32le but inlined in the hot loop; on a
 * little-endian host a memcpy (one load) gives the same value. */
static int32_t rd_i32(const uint8_t *p)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    int32_t v;
    memcpy(&v, p, sizeof v);
    return v;
#else
    uint32_t u = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16)
                 | ((uint32_t)p[3] << 24);
    return u > 0x7FFFFFFFu ? -(int32_t)(~u) - 1 : (int32_t)u; /* two's complement without UB */
#endif
}

/* int64 Q32 -> Q16, half away from zero, saturating */
static q16_t round_q32(int64_t acc)
{
    const int64_t half = INT64_C(1) << 15;
    return q16_sat(acc >= 0 ? (acc + half) >> 16 : -((-acc + half) >> 16));
}

/* W over the 6^m teammate joint actions, teammate 1 most significant
 * (the order of docs/tables.md). posteriors holds m rows of 6. */
int32_t mirosot_policy_weights(const q16_t *posteriors, int32_t m, q16_t *weights)
{
    int32_t n = 1, i, k, a;
    weights[0] = Q16_ONE;
    if (m < 0) m = 0;
    if (m > MIROSOT_MAX_JOINT_TEAMMATES) m = MIROSOT_MAX_JOINT_TEAMMATES;
    for (i = 0; i < m; i++) {
        /* expand in place from the back so each old entry is read before it is overwritten */
        for (k = n - 1; k >= 0; k--) {
            q16_t wk = weights[k];
            for (a = MIROSOT_N_ACTIONS - 1; a >= 0; a--)
                weights[k * MIROSOT_N_ACTIONS + a] = q16_mul(wk, posteriors[i * MIROSOT_N_ACTIONS + a]);
        }
        n *= MIROSOT_N_ACTIONS;
    }
    return n;
}

/* The six Eq 13 sums of one rule over the listed weights: acc[a1 - 1] = sum_i w[i] q(rule,
 * (a1 - 1) * 6^m + k_i), k_i = index[i] (index NULL: k_i = i). Each weight is loaded once
 * for the six actions (one multiply per q value, the scalar limit); |W| <= 1, |q| < 2^31,
 * 216 terms: every partial sum < 2^55, exact, so the order of the additions does not
 * change the totals. */
static void rule_sums(const mirosot_tables_t *t, int32_t rule, const int32_t *index,
                      const q16_t *weights, int32_t count, int32_t n_weights, q16_t q_out[6])
{
    const uint8_t *base = t->bytes + t->q_offset + 4u * (uint32_t)rule * (uint32_t)t->n_joint;
    const size_t stride = 4u * (size_t)n_weights; /* bytes from one a1 row to the next */
    int64_t acc0 = 0, acc1 = 0, acc2 = 0, acc3 = 0, acc4 = 0, acc5 = 0;
    int32_t i;
    for (i = 0; i < count; i++) {
        const int64_t w = weights[i];
        const uint8_t *p = base + 4u * (uint32_t)(index != NULL ? index[i] : i);
        acc0 += w * rd_i32(p);
        acc1 += w * rd_i32(p + stride);
        acc2 += w * rd_i32(p + 2 * stride);
        acc3 += w * rd_i32(p + 3 * stride);
        acc4 += w * rd_i32(p + 4 * stride);
        acc5 += w * rd_i32(p + 5 * stride);
    }
    q_out[0] = round_q32(acc0);
    q_out[1] = round_q32(acc1);
    q_out[2] = round_q32(acc2);
    q_out[3] = round_q32(acc3);
    q_out[4] = round_q32(acc4);
    q_out[5] = round_q32(acc5);
}

/* One action row of Eq 13 over contiguous weights, in unsigned arithmetic: with w >= 0,
 * w * q = w * (q + 2^31) - 2^31 * w, and the sum of w * (q + 2^31) (each < 2^49) is exact
 * in uint64; the signed total is then exact too (|total| < 2^55). A size_t index: with
 * -fwrapv (Python's CFLAGS) an int32 one made the addresses not provably linear. */
static inline int64_t row_sum_n(const uint8_t *row, const uint32_t *w, size_t n, uint64_t w_sum)
{
    uint64_t acc = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, row + 4u * i, sizeof u);
        acc += (uint64_t)w[i] * (u ^ 0x80000000u);
    }
    return (int64_t)(acc - (w_sum << 31));
}

/* The row sum for the counts m >= 2 gives as constants, which gcc -O2 vectorises on x86
 * (SSE2 pmuludq; its cheap cost model takes loops of a known count), scalar on a
 * Cortex-M and under -mgeneral-regs-only. */
static int64_t row_sum(const uint8_t *row, const uint32_t *w, int32_t n, uint64_t w_sum)
{
    if (n == 216) return row_sum_n(row, w, 216u, w_sum); /* m = 3 */
    if (n == 36) return row_sum_n(row, w, 36u, w_sum);   /* m = 2 */
    return row_sum_n(row, w, n > 0 ? (size_t)n : 0u, w_sum);
}

/* The sum of the weights when every one is >= 0 (products of posteriors always are),
 * else -1: then only the signed sums of rule_sums apply. */
static int64_t weight_sum(const q16_t *weights, int32_t n_weights)
{
    int64_t sum = 0;
    int32_t i;
    for (i = 0; i < n_weights; i++) {
        if (weights[i] < 0) return -1;
        sum += weights[i];
    }
    return sum;
}

/* Eq 13 over all the weights, given w_sum = weight_sum(weights, n_weights) */
static void rule_q_dense(const mirosot_tables_t *t, int32_t rule, const q16_t *weights,
                         int32_t n_weights, int64_t w_sum, q16_t q_out[6])
{
    const uint8_t *base = t->bytes + t->q_offset + 4u * (uint32_t)rule * (uint32_t)t->n_joint;
    const uint32_t *w = (const uint32_t *)(const void *)weights; /* the same bits, all >= 0 */
    int32_t a;
    if (w_sum < 0 || n_weights < 36) { /* m < 2: six short sums in one loop cost less */
        rule_sums(t, rule, NULL, weights, n_weights, n_weights, q_out);
        return;
    }
    for (a = 0; a < MIROSOT_N_ACTIONS; a++)
        q_out[a] = round_q32(row_sum(base + 4u * (uint32_t)(a * n_weights), w, n_weights,
                                     (uint64_t)w_sum));
}

/* Eq 13 for one rule: q_out[a1 - 1] = sum_k W[k] q(rule, (a1 - 1) * 6^m + k) */
void mirosot_policy_rule_q(const mirosot_tables_t *t, int32_t rule, const q16_t *weights,
                           int32_t n_weights, q16_t q_out[6])
{
    rule_q_dense(t, rule, weights, n_weights, weight_sum(weights, n_weights), q_out);
}

/* Eq 13 over the non-zero weights only: the same exact sum as mirosot_policy_rule_q */
void mirosot_policy_rule_q_sparse(const mirosot_tables_t *t, int32_t rule, const int32_t *index,
                                  const q16_t *weights, int32_t n_nonzero, int32_t n_weights,
                                  q16_t q_out[6])
{
    rule_sums(t, rule, index, weights, n_nonzero, n_weights, q_out);
}

static int32_t argmax6(const q16_t *q)
{
    int32_t best = 0, a;
    for (a = 1; a < MIROSOT_N_ACTIONS; a++)
        if (q[a] > q[best]) best = a; /* ties stay with the lower action */
    return best + 1;
}

/* true when rule a comes before rule b: stronger first, ties by lower index */
static int before(const q30_t *alpha, int32_t a, int32_t b)
{
    return alpha[a] > alpha[b] || (alpha[a] == alpha[b] && a < b);
}

/* A heap of the fired rules with the strongest on top (before() ties: lower index), kept
 * in idx[0..n) back to front: heap node h lives at idx[n - 1 - h]. Popping moves the top
 * to idx[n - size], so the k-th pop lands at idx[k - 1] and idx[0..k) is the k strongest
 * in order - only as many rules are ordered as the early exit marginalises. */
static int32_t *node(int32_t *idx, int32_t n, int32_t h) { return &idx[n - 1 - h]; }

static void sift_down(const q30_t *alpha, int32_t *idx, int32_t n, int32_t root, int32_t size)
{
    int32_t child;
    while ((child = 2 * root + 1) < size) {
        if (child + 1 < size && before(alpha, *node(idx, n, child + 1), *node(idx, n, child)))
            child++;
        if (!before(alpha, *node(idx, n, child), *node(idx, n, root))) return;
        const int32_t tmp = *node(idx, n, root);
        *node(idx, n, root) = *node(idx, n, child);
        *node(idx, n, child) = tmp;
        root = child;
    }
}

static void heap_build(const q30_t *alpha, int32_t *idx, int32_t n)
{
    int32_t h;
    for (h = n / 2 - 1; h >= 0; h--) sift_down(alpha, idx, n, h, n);
}

/* Pop the strongest of the size rules left into idx[n - size]; returns it. */
static int32_t heap_pop(const q30_t *alpha, int32_t *idx, int32_t n, int32_t size)
{
    const int32_t top = *node(idx, n, 0);
    *node(idx, n, 0) = *node(idx, n, size - 1);
    *node(idx, n, size - 1) = top; /* = idx[n - size] */
    sift_down(alpha, idx, n, 0, size - 1);
    return top;
}

/* Eq 15 (as fis_defuzzify, from raw strengths) then Eq 26, for a numerator num */
static int32_t action_of_numerator(int64_t num, int64_t sum)
{
    return fis_nearest_action((q16_t)((num * Q16_ONE + sum / 2) / sum)); /* num <= 6 sum < 2^43 */
}

static void rule_q(const mirosot_tables_t *t, mirosot_policy_scratch_t *sc, int32_t j, int32_t nz,
                   int32_t n, int64_t w_sum)
{
    q16_t *q = &sc->q_rule_action[j * MIROSOT_N_ACTIONS];
    if (4 * nz <= 3 * n)
        mirosot_policy_rule_q_sparse(t, j, sc->nz_index, sc->nz_weight, nz, n, q);
    else
        rule_q_dense(t, j, sc->weights, n, w_sum, q);
    sc->chosen[j] = (uint8_t)argmax6(q);
    sc->n_evaluated++;
}

int32_t mirosot_policy_decide(const mirosot_tables_t *t, const q16_t s[6],
                              const q16_t *posteriors, mirosot_policy_scratch_t *sc)
{
    int32_t qmax = t->params[MIROSOT_PARAM_SELECTION_MODE] != 0, j, n, nz = 0, k, i;
    int64_t rest = 0, known = 0, w_sum;
    fis_fire(t, s, t->params[MIROSOT_PARAM_RULE_PRUNE], &sc->fis);
    n = mirosot_policy_weights(posteriors, t->n_joint_teammates, sc->weights);
    w_sum = weight_sum(sc->weights, n); /* once for every rule of this decision */
    sc->n_fired = 0;
    sc->n_evaluated = 0;
    if (!mirosot_tables_has_q(t) || n * MIROSOT_N_ACTIONS != t->n_joint) {
        /* compact table: the greedy consequents, Eq 15 + Eq 26 */
        return fis_nearest_action(fis_defuzzify(&sc->fis, t->consequents));
    }
    for (k = 0; k < n; k++) {
        if (sc->weights[k] != 0) {
            sc->nz_index[nz] = k;
            sc->nz_weight[nz] = sc->weights[k];
            nz++;
        }
    }
    for (j = 0; j < MIROSOT_N_RULES; j++) {
        sc->chosen[j] = t->consequents[j]; /* not marginalised: never weighed */
        if (sc->fis.alpha[j] != 0) {
            sc->order[sc->n_fired++] = j;
            rest += sc->fis.alpha[j];
        }
    }
    if (qmax || sc->fis.sum <= 0) {
        for (i = 0; i < sc->n_fired; i++) rule_q(t, sc, sc->order[i], nz, n, w_sum);
        if (qmax) return fis_qmax_action(&sc->fis, sc->q_rule_action, 0);
        return fis_nearest_action(fis_defuzzify(&sc->fis, sc->chosen)); /* Eq 15, Eq 26 */
    }
    heap_build(sc->fis.alpha, sc->order, sc->n_fired);
    for (i = 0; i < sc->n_fired; i++) {
        /* the rules left move Eq 15's numerator within [known + rest, known + 6 rest] */
        const int32_t lo = action_of_numerator(known + rest, sc->fis.sum);
        if (lo == action_of_numerator(known + MIROSOT_N_ACTIONS * rest, sc->fis.sum)) return lo;
        j = heap_pop(sc->fis.alpha, sc->order, sc->n_fired, sc->n_fired - i); /* = order[i] */
        rule_q(t, sc, j, nz, n, w_sum);
        known += (int64_t)sc->fis.alpha[j] * sc->chosen[j];
        rest -= sc->fis.alpha[j];
    }
    return action_of_numerator(known, sc->fis.sum); /* Eq 15, Eq 26 over every fired rule */
}
