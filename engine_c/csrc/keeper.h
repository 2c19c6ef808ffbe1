/* The goalkeeper (robot 0, not learned).
 *
 * It stands on an arc in front of its goal: the circle of radius R around a
 * centre c mm behind the middle of the goal line (skill slots KEEPER_ARC_*),
 * at the point toward (goal line, y*), where y* is the ball's predicted
 * crossing of the goal line when the ball moves toward the home goal, and the
 * ball's y otherwise, clamped to +-KEEPER_Y_LIMIT. It faces along the goal
 * line (heading pi/2) to move sideways. A ball at rest inside the goal area
 * is cleared: pushed away from the goal centre through the ball (the kick
 * approach of skills.h). Holding the ball (the 10 s rule) is issue 4.
 */
#ifndef MIROSOT_KEEPER_H
#define MIROSOT_KEEPER_H

#include "fixed.h"
#include "motion.h"
#include "skills.h"

/* cdef-begin */
void mirosot_keeper_target(const mirosot_world_t *w, mirosot_target_t *t);
void mirosot_keeper_wheels(const mirosot_world_t *w, q16_t wheels[2]);
/* cdef-end */

#endif
