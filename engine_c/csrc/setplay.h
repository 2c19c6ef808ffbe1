/* Referee situations: every robot drives to a legal placement for our role
 * (at the set-play speed), then turns to its heading and waits. Robot 1 is
 * the kicker when the situation is ours; robot 0 stays in goal except at our
 * goal kick, where it is the kicker. The placements (docs/engine.md lists
 * them) keep the MiroSot distances: outside the centre circle at the other
 * team's kick-off, in the other half at a penalty, 250 mm from the ball at a
 * free ball, outside the penalty area at a goal kick. Stop is not a set play:
 * the engine writes zero at once.
 */
#ifndef MIROSOT_SETPLAY_H
#define MIROSOT_SETPLAY_H

#include <stdint.h>

#include "fixed.h"
#include "motion.h"
#include "skills.h"

/* cdef-begin */
void mirosot_setplay_target(const mirosot_world_t *w, int32_t game_state, int32_t robot,
                            mirosot_target_t *t);
void mirosot_setplay_wheels(const mirosot_world_t *w, int32_t game_state, int32_t robot,
                            q16_t wheels[2]);
/* cdef-end */

#endif
