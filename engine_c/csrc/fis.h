/* Fuzzy inference (paper Eq 15, 16, 26): 6 inputs x 3 generalised-bell terms
 * S/M/B, 729 rules by product t-norm, pruning, normalisation, zero-order
 * Takagi-Sugeno defuzzification, nearest-action and q-max selection.
 *
 * Rule index: j = t1*243 + t2*81 + t3*27 + t4*9 + t5*3 + t6, t_i in
 * {0 = S, 1 = M, 2 = B} the term of input s_i (s1 most significant).
 * Memberships are Q16, rule strengths Q1.30 (q30_t). */
#ifndef MIROSOT_FIS_H
#define MIROSOT_FIS_H

#include <stdint.h>

#include "fixed.h"
#include "tables.h"

/* cdef-begin */
typedef struct {
    q16_t mu[18];          /* memberships, index input * 3 + term (Q16) */
    q30_t alpha[729];      /* rule strengths after pruning (Q1.30) */
    q30_t alpha_bar[729];  /* normalised strengths, sum ~ Q30_ONE (Q1.30) */
    int64_t sum;           /* sum of alpha, > 0 after fis_fire */
    int32_t winner;        /* rule of the largest membership per input */
    int32_t fallback;      /* 1 when every strength was zero after pruning */
} fis_result_t;

/* Generalised bell 1 / (1 + |(x - c) / a|^(2b)), a > 0 (Q16), b integer 1..4. */
q16_t fis_bell(q16_t x, q16_t a, int32_t b, q16_t c);
/* The 18 memberships of the state s[6], computed once. */
void fis_memberships(const mirosot_tables_t *t, const q16_t *s, q16_t *mu);
/* Raw product strengths of the 729 rules (Q1.30), no pruning. */
void fis_rule_strengths(const q16_t *mu, q30_t *alpha);
/* Rule formed by each input's largest membership (ties -> lower term). */
int32_t fis_winner_rule(const q16_t *mu);
/* Memberships, strengths, pruning below threshold_q16 (a strength below it
 * becomes 0), normalisation. If all strengths are 0 after pruning, the
 * winner rule gets strength Q30_ONE and every other 0 (fallback = 1). */
void fis_fire(const mirosot_tables_t *t, const q16_t *s, q16_t threshold_q16, fis_result_t *r);
/* Eq 15: A = sum_j alpha_j a_j / sum_j alpha_j in Q16, a_j the consequents. */
q16_t fis_defuzzify(const fis_result_t *r, const uint8_t *consequents);
/* Eq 26: the action 1..6 nearest to a_bar_q16 (ties -> lower action). */
int32_t fis_nearest_action(q16_t a_bar_q16);
/* Eq 16: Q = sum_j alpha_bar_j q_j (q one value per rule, Q16). */
q16_t fis_q_value(const fis_result_t *r, const q16_t *q_rule);
/* q-max: argmax_k sum_j alpha_bar_j q[j * 6 + k - 1] over k = 1..6 (ties ->
 * lower action); writes the winning sum (Q16) to *q_out when not NULL. */
int32_t fis_qmax_action(const fis_result_t *r, const q16_t *q_rule_action, q16_t *q_out);
/* One complete inference without pruning: memberships, 729 strengths, Eq 15.
 * Returns A in Q16 (the same system as the benchmark baselines). */
q16_t fis_infer_full(const mirosot_tables_t *t, const q16_t *s);
/* Batch: for n states s[n][6] writes alpha_bar[n][729] (Q1.30, pruned at
 * threshold_q16 as fis_fire) and, when a_bar is not NULL, Eq 15 a_bar[n].
 * Returns 0, or -1 for n < 0 or a NULL pointer. */
int32_t fis_batch(const mirosot_tables_t *t, const q16_t *s, int32_t n, q16_t threshold_q16,
                  q30_t *alpha_bar, q16_t *a_bar);
/* cdef-end */

#endif
