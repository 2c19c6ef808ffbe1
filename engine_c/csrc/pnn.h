/* Probabilistic neural network action prediction (paper Eq 4-10).
 *
 * Joint-state layout (MIROSOT_PNN_DIM = 24 components, Q16 in [0, 1]):
 * the 6 state variables s1..s6 of the player whose action is predicted,
 * then those of the other three field players in increasing robot index.
 * Inputs and samples are clamped to [0, Q16_ONE] and NOT normalised to unit
 * length (docs/fixed-point.md says why). Class K (0-based) is action K + 1.
 *
 * Precision (docs/fixed-point.md, "PNN"): the pattern layer is computed
 * relative to the nearest stored sample of a contributing class (h_K l_K > 0):
 * g_j = exp(-(d2_j - d2_min) / (2 sigma^2)). The common factor
 * exp(-d2_min / (2 sigma^2)) cancels in the Eq 8 normalisation, so the
 * posteriors are those of Eq 8, and the nearest sample is exactly 1 instead
 * of underflowing. Pattern values and densities are Q30; the Eq 8 products
 * v_K l_K f_K (< 2^80) are exact in 128 bits (two uint64 words). */
#ifndef MIROSOT_PNN_H
#define MIROSOT_PNN_H

#include <stdint.h>

#include "fixed.h"
#include "tables.h"

/* cdef-begin */
/* Builds the joint state for agent (0..3) from s_all[4][6]. */
void pnn_joint_state(const q16_t *s_all, int32_t agent, q16_t *joint);
/* Eq 4's ||s - w||^2 of unit-clamped Q16 vectors of dim (0..24) components, exact Q32. */
int64_t pnn_sq_distance(const q16_t *s, const q16_t *w, int32_t dim);
/* exp(-x) for x in Q24 (x <= 0 -> Q30_ONE), Q30; 0 from x >= 22. */
q30_t pnn_exp_neg_q30(int64_t x_q24);
/* Eq 4 relative to the nearest sample: exp(-(d2 - d2_min) / (2 sigma^2)), Q30
 * (d2, d2_min Q32, d2 >= d2_min expected; d2 < d2_min gives 1). */
q30_t pnn_pattern(int64_t d2, int64_t d2_min, q16_t sigma);
/* Eq 5 and 7: class densities f_K = (1/n_K) sum_j g_j, Q30, with g relative to
 * the nearest sample of a contributing class (0 for an empty or
 * non-contributing class). Returns 1 when some class contributes, else 0. */
int32_t pnn_class_densities(const mirosot_tables_t *t, const q16_t *joint, q30_t *f);
/* Eq 9: priors h_K = v_K / v (Q16); all 0 when v = 0. */
void pnn_priors(const mirosot_tables_t *t, q16_t *h);
/* Eq 8: normalised posteriors P_K proportional to v_K l_K f_K (Q16, sum
 * ~ Q16_ONE). When no class contributes: the priors, or uniform if v = 0. */
void pnn_posteriors(const mirosot_tables_t *t, const q16_t *joint, q16_t *post);
/* The four agents' posteriors at once: post[a * 6 + k] is pnn_posteriors of
 * pnn_joint_state(s_all, a), bit for bit, from ONE pass over the samples (the
 * joint states differ only in the order of the players' blocks, so each stored
 * row is read once and its 4 x 4 block distances give all four d2). */
void pnn_posteriors_team(const mirosot_tables_t *t, const q16_t *s_all, q16_t *post);
/* Predicted action 1..6: argmax of the posteriors, ties -> lower action. */
int32_t pnn_predict(const q16_t *post);
/* cdef-end */

#endif
