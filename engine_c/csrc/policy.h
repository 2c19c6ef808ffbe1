/* The action choice of one field player from its state s1..s6.
 *
 * With joint-action q values in the table (n_joint_teammates = m >= 0), each
 * rule j that survives pruning picks the player's action
 *   a_j* = argmax_a1 q_j(a1),  q_j(a1) = sum_{a2..am+1} P2(a2)...P_m+1(a_m+1) q_j(a1, a2, ...)
 * (Eq 12-13, the teammates' actions marginalised with the PNN posteriors).
 * The teammates of the joint action are the other field players in
 * increasing robot index, the first m of them. The product weights
 * W = P2 * P3 * ... are computed once per player (chained q16_mul in teammate
 * order), then each rule's sum is accumulated exactly in int64 and rounded
 * once (half away from zero). Pruning (the table's threshold, fis_fire) bounds
 * the rules considered; when at least a quarter of the weights are exactly 0
 * (peaked posteriors), only the non-zero ones are visited (the same sum: zero
 * terms add nothing).
 * Early exit in mode 0 (exact, the same action as marginalising every fired
 * rule): the fired rules are marginalised strongest first; Eq 15's numerator
 * sum_j alpha_j a_j* then lies in [known + R, known + 6 R] (R the strengths
 * not yet marginalised, each a_j* in 1..6), and Eq 15 + Eq 26 are monotone in
 * it, so once both ends give the same action the remaining rules are skipped.
 * Selection: mode 0, Eq 15 over the per-rule actions and the nearest action
 * (Eq 26); mode 1, q-max: argmax_a sum_j alpha_bar_j q_j(a).
 * Without q values (a compact table) the table's greedy consequents are the
 * per-rule actions; q-max then falls back to mode 0.
 */
#ifndef MIROSOT_POLICY_H
#define MIROSOT_POLICY_H

#include <stdint.h>

#include "fis.h"
#include "fixed.h"
#include "tables.h"

/* cdef-begin */
typedef struct {
    fis_result_t fis;
    q16_t weights[216];              /* 6^m products of teammate posteriors */
    int32_t nz_index[216];           /* indices of the non-zero weights ... */
    q16_t nz_weight[216];            /* ... and their values */
    uint8_t chosen[729];             /* per-rule action a_j* */
    q16_t q_rule_action[4374];       /* 729 x 6 marginal q values (rules marginalised) */
    int32_t order[729];              /* fired rules, strongest first (ties: lower index) */
    int32_t n_fired;                 /* rules with alpha > 0 after pruning */
    int32_t n_evaluated;             /* rules marginalised by the last decide */
} mirosot_policy_scratch_t;
int32_t mirosot_policy_weights(const q16_t *posteriors, int32_t m, q16_t *weights);
void mirosot_policy_rule_q(const mirosot_tables_t *t, int32_t rule, const q16_t *weights,
                           int32_t n_weights, q16_t q_out[6]);
void mirosot_policy_rule_q_sparse(const mirosot_tables_t *t, int32_t rule, const int32_t *index,
                                  const q16_t *weights, int32_t n_nonzero, int32_t n_weights,
                                  q16_t q_out[6]);
int32_t mirosot_policy_decide(const mirosot_tables_t *t, const q16_t s[6],
                              const q16_t *posteriors, mirosot_policy_scratch_t *scratch);
/* cdef-end */

#endif
