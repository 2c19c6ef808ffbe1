/* The goalkeeper (robot 0, not learned).
 *
 * It stands on an arc in front of its goal: the circle of radius R around a
 * centre c mm behind the middle of the goal line (skill slots KEEPER_ARC_*),
 * at the point toward (goal line, y*), where y* is the ball's predicted
 * crossing of the goal line when the ball moves toward the home goal, and the
 * ball's y otherwise, clamped to +-KEEPER_Y_LIMIT. It faces along the goal
 * line (heading pi/2) to move sideways. A ball at rest inside the goal area
 * is cleared: pushed away from the goal centre through the ball (the kick
 * approach of skills.h).
 *
 * Holding (the rules: the keeper may not hold the ball longer than 10 s):
 * mirosot_keeper_hold_update counts the frames the seen keeper has stood
 * within MIROSOT_KEEPER_HOLD_REACH (centre to centre; beyond it the gap
 * between square and ball is over the referee's 20 mm) of a ball inside its
 * goal area. From KEEPER_HOLD_FRAMES on (default 300 = 5 s at 60 fps, half
 * the limit) the engine drives the keeper with mirosot_keeper_release_wheels:
 * sideways along the goal line, on its own side of the ball, to
 * MIROSOT_KEEPER_RELEASE_DISTANCE from the ball's y, which takes it out of
 * reach and so resets the count.
 */
#ifndef MIROSOT_KEEPER_H
#define MIROSOT_KEEPER_H

#include "fixed.h"
#include "motion.h"
#include "skills.h"

/* cdef-begin */
void mirosot_keeper_target(const mirosot_world_t *w, mirosot_target_t *t);
void mirosot_keeper_wheels(const mirosot_world_t *w, q16_t wheels[2]);
#define MIROSOT_KEEPER_HOLD_REACH 6553600        /* 100 mm */
#define MIROSOT_KEEPER_RELEASE_DISTANCE 11796480 /* 180 mm */
int32_t mirosot_keeper_hold_update(int32_t hold, const mirosot_world_t *w);
void mirosot_keeper_release_wheels(const mirosot_world_t *w, q16_t wheels[2]);
/* cdef-end */

#endif
