/* Plane geometry shared by features, skills, keeper and set plays, in Q16 mm.
 *
 * Also the engine's own copy of the field dimensions it needs (sim/field.py is
 * the source; tests/test_engine_features.py checks that the two agree).
 */
#ifndef MIROSOT_GEOM_H
#define MIROSOT_GEOM_H

#include "fixed.h"

/* cdef-begin */
#define MIROSOT_HALF_LENGTH 72089600     /* 1100 mm: goal lines at x = +-1100 */
#define MIROSOT_HALF_WIDTH 58982400      /* 900 mm: side walls at y = +-900 */
#define MIROSOT_GOAL_HALF_WIDTH 13107200 /* 200 mm */
#define MIROSOT_GOAL_AREA_DEPTH 9830400  /* 150 mm */
#define MIROSOT_GOAL_AREA_HALF_WIDTH 16384000 /* 250 mm */
#define MIROSOT_PENALTY_AREA_DEPTH 22937600   /* 350 mm */
#define MIROSOT_PENALTY_AREA_HALF_WIDTH 26214400 /* 400 mm */
#define MIROSOT_CENTRE_CIRCLE_RADIUS 16384000 /* 250 mm */
#define MIROSOT_PENALTY_MARK_DISTANCE 24576000 /* 375 mm from the goal line */
#define MIROSOT_FREE_BALL_MARK_X 36044800 /* 550 mm */
#define MIROSOT_FREE_BALL_MARK_Y 39321600 /* 600 mm */
#define MIROSOT_FREE_BALL_DISTANCE 16384000 /* 250 mm */
#define MIROSOT_ROBOT_HALF 2457600       /* 37.5 mm */
#define MIROSOT_BALL_RADIUS 1399194      /* 21.35 mm */

/* Guarded ratios are capped here: exp(-tau * 64) is 0 in Q16 for any tau >= 0.19. */
#define MIROSOT_RATIO_MAX 4194304        /* 64.0 */
#define MIROSOT_EPS_MM 65536             /* 1 mm: below this a length counts as zero */
#define MIROSOT_EPS_RAD 655              /* 0.01 rad: below this an angle counts as zero */
q16_t geom_dist(q16_t ax, q16_t ay, q16_t bx, q16_t by);
q16_t geom_ratio(q16_t num, q16_t den, q16_t eps);
q16_t geom_fold_angle(q16_t a);
q16_t geom_unit(q16_t dx, q16_t dy, q16_t *ux, q16_t *uy);
/* cdef-end */

#endif
