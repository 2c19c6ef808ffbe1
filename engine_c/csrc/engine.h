/* engine_t: everything the engine keeps from frame to frame, owned by the
 * caller (no malloc, no globals), and the whole-team step.
 *
 * mirosot_engine_step, per vision frame: sanitise the frame (frame.h); update
 * the ball-velocity filter; stop (or any unknown code) -> zero wheels at once;
 * play -> every K frames roles, state variables, PNN posteriors and the
 * policy's action per field player (held in between), then the keeper and
 * the six skills; a referee situation -> the set-play placements. Every wheel
 * command is then held within the per-frame acceleration limit (relative to
 * the previous command) and the wheel speed limit.
 */
#ifndef MIROSOT_ENGINE_H
#define MIROSOT_ENGINE_H

#include <stdint.h>

#include "ballfilter.h"
#include "features.h"
#include "fixed.h"
#include "frame.h"
#include "policy.h"
#include "roles.h"
#include "skills.h"
#include "tables.h"

/* cdef-begin */
#define MIROSOT_ENGINE_OK 0
#define MIROSOT_ENGINE_ERR_NULL -1

typedef struct {
    const mirosot_tables_t *tables;
    mirosot_feature_params_t fp;
    mirosot_skill_params_t sp;
    int32_t wheel_limit;          /* mm/s */
    int32_t accel_limit;          /* mm/s per frame */
    int32_t period;               /* K, frames between decisions */
    q16_t hysteresis;             /* mm of posture cost */
    q16_t filter_gain;
    q16_t frame_period;           /* s */
    mirosot_ballfilter_t ball_filter;
    mirosot_roles_t roles;
    int32_t last_state;           /* game state of the previous step */
    int32_t actions[5];           /* held actions, 0 for the keeper / none */
    mirosot_features_t features[4]; /* of robots 1..4 at the last decision */
    q16_t posteriors[4][6];       /* PNN posteriors of robots 1..4 at the last decision */
    int32_t prev_wheel[5][2];     /* the previous commands, for the acceleration limit */
    mirosot_stuck_t stuck[5];     /* stuck detector per robot (motion.h) */
    int32_t keeper_hold;          /* frames the keeper has been at a ball in its area (keeper.h) */
    mirosot_policy_scratch_t scratch;
} engine_t;

int32_t mirosot_engine_init(engine_t *e, const mirosot_tables_t *t);
void mirosot_engine_reset(engine_t *e);
int32_t mirosot_engine_step(engine_t *e, const mirosot_frame_t *frame, mirosot_commands_t *out);
void mirosot_feature_params_from_tables(const mirosot_tables_t *t, mirosot_feature_params_t *fp);
void mirosot_engine_decide(engine_t *e, const mirosot_frame_t *f, const mirosot_ball_t *b);
/* cdef-end */

#endif
