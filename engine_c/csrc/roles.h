/* Roles and decision cadence.
 *
 * Robot 0 is always the keeper. The active player is the field player (1..4)
 * with the lowest posture cost to the ball (features.h); it changes only when
 * the current one is unseen or another's cost is lower by more than the
 * table's hysteresis (mm). The other field players are helpers. Roles and
 * actions are decided every K frames (the table's decision period) and held
 * in between; a decision is also due at the first play frame after reset or
 * after a referee situation, and when the frame counter goes backwards or
 * jumps by more than K.
 */
#ifndef MIROSOT_ROLES_H
#define MIROSOT_ROLES_H

#include <stdint.h>

#include "features.h"
#include "fixed.h"
#include "frame.h"

/* cdef-begin */
#define MIROSOT_ROLE_KEEPER 0
#define MIROSOT_ROLE_ACTIVE 1
#define MIROSOT_ROLE_HELPER 2

typedef struct {
    int32_t active;          /* robot index of the active player, 0 when none */
    int32_t decided;         /* 1 once a decision was taken since reset / last set play */
    uint32_t last_decision;  /* frame counter of that decision */
} mirosot_roles_t;
void mirosot_roles_reset(mirosot_roles_t *r);
int32_t mirosot_decision_due(const mirosot_roles_t *r, uint32_t frame, int32_t period);
void mirosot_roles_update(mirosot_roles_t *r, const mirosot_frame_t *f, const mirosot_ball_t *ball,
                          q16_t posture_w, q16_t hysteresis);
int32_t mirosot_role_of(const mirosot_roles_t *r, int32_t robot);
/* cdef-end */

#endif
