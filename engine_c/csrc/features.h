/* The state variables s1..s6 of each field player (paper Eq 20-25) and the
 * obstruction-free index OFI (Veloso et al. 1998) they use.
 *
 * Posture measure ("best-placed" robot relative to the ball): the cost
 *   P = d_R2B + w * alpha_RB,
 * with d_R2B the robot-ball distance (mm), alpha_RB the angle between the
 * robot's heading and the direction to the ball folded to [0, pi/2] (a cube
 * pushes with either face), and w (mm/rad) a table parameter. Lower is better.
 * The best-placed opponent minimises P over the seen opponents; the
 * "second-best teammate" of a player is the best-placed of the other seen
 * field players (1..4) - for the active player, the team's second best.
 * Ties go to the lower robot index.
 */
#ifndef MIROSOT_FEATURES_H
#define MIROSOT_FEATURES_H

#include <stdint.h>

#include "fixed.h"
#include "frame.h"

/* cdef-begin */
typedef struct {
    q16_t tau1, tau2, tau31, tau32, tau41, tau42, tau5, tau6; /* Eq 20-25 */
    q16_t ofi_kappa;     /* OFI of a free line, and its upper bound */
    q16_t ofi_mindis;    /* mm: opponents farther from the line do not obstruct */
    q16_t ofi_maxden;    /* mm: cap of the along-line distance d_y */
    q16_t rest_speed;    /* mm/s: slower balls are at rest */
    q16_t posture_w;     /* mm/rad: angle weight of the posture measure */
} mirosot_feature_params_t;

typedef struct {
    q16_t x, y;          /* mm */
    q16_t vx, vy;        /* mm/s */
} mirosot_ball_t;

typedef struct {
    int32_t valid;       /* 0 when the player is unseen: s[] are then 0 */
    q16_t s[6];          /* s1..s6 in [0, 1] */
    q16_t ofi_goal;      /* OFI of the shot at the opponent goal centre */
    q16_t ofi_pass;      /* OFI of the best pass (0 without a seen teammate) */
    int32_t pass_mate;   /* robot index of the best pass, -1 when none */
    int32_t best_opponent; /* index of the best-placed opponent, -1 when none seen */
    int32_t best_mate;   /* index of the best-placed other field player, -1 when none */
} mirosot_features_t;
q16_t mirosot_posture_cost(const mirosot_robot_t *r, q16_t bx, q16_t by, q16_t posture_w);
q16_t mirosot_ofi(const mirosot_feature_params_t *p, const mirosot_robot_t theirs[5],
                  q16_t px, q16_t py, q16_t tx, q16_t ty);
/* s1..s6 of robots 1..4 at once: the per-frame terms are computed once */
void mirosot_features_all(const mirosot_feature_params_t *p, const mirosot_frame_t *f,
                          const mirosot_ball_t *ball, mirosot_features_t out[4]);
void mirosot_features_player(const mirosot_feature_params_t *p, const mirosot_frame_t *f,
                             const mirosot_ball_t *ball, int32_t player,
                             mirosot_features_t *out);
/* cdef-end */

#endif
