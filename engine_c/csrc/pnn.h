/* Probabilistic neural network action prediction (paper Eq 4-10).
 *
 * Joint-state layout (MIROSOT_PNN_DIM = 24 components, Q16 in [0, 1]):
 * the 6 state variables s1..s6 of the player whose action is predicted,
 * then those of the other three field players in increasing robot index.
 * Inputs and samples are clamped to [0, Q16_ONE] and NOT normalised to unit
 * length (docs/fixed-point.md says why). Class K (0-based) is action K + 1. */
#ifndef MIROSOT_PNN_H
#define MIROSOT_PNN_H

#include <stdint.h>

#include "fixed.h"
#include "tables.h"

/* cdef-begin */
/* Builds the joint state for agent (0..3) from s_all[4][6]. */
void pnn_joint_state(const q16_t *s_all, int32_t agent, q16_t *joint);
/* Eq 4: exp(-||s - w||^2 / (2 sigma^2)) over dim components, Q16. */
q16_t pnn_pattern(const q16_t *s, const q16_t *w, int32_t dim, q16_t sigma);
/* Eq 5 and 7: class densities f_K = (1/n_K) sum_j g_j (Q16; 0 when n_K = 0). */
void pnn_class_densities(const mirosot_tables_t *t, const q16_t *joint, q16_t *f);
/* Eq 9: priors h_K = v_K / v (Q16); all 0 when v = 0. */
void pnn_priors(const mirosot_tables_t *t, q16_t *h);
/* Eq 8: normalised posteriors P_K proportional to h_K l_K f_K (Q16, sum
 * ~ Q16_ONE). When every product is 0: the priors, or uniform if v = 0. */
void pnn_posteriors(const mirosot_tables_t *t, const q16_t *joint, q16_t *post);
/* Predicted action 1..6: argmax of the posteriors, ties -> lower action. */
int32_t pnn_predict(const q16_t *post);
/* cdef-end */

#endif
