/* The fixed-point vision frame the engine reads, and the wheel commands it writes.
 *
 * Everything is in the team's own field frame (own goal at -x), positions in
 * mm and angles in radians, both Q16.16 (q16_t). An object that vision did not
 * see has seen == 0 and its other fields are ignored. Game state codes are
 * those of docs/contracts.md; any other value is treated as stop.
 */
#ifndef MIROSOT_FRAME_H
#define MIROSOT_FRAME_H

#include <stdint.h>

#include "fixed.h"

/* cdef-begin */
#define MIROSOT_ROBOTS 5
#define MIROSOT_FIELD_PLAYERS 4

#define MIROSOT_GS_STOP 0
#define MIROSOT_GS_PLAY 1
#define MIROSOT_GS_KICKOFF_US 2
#define MIROSOT_GS_KICKOFF_THEM 3
#define MIROSOT_GS_PENALTY_US 4
#define MIROSOT_GS_PENALTY_THEM 5
#define MIROSOT_GS_FREE_KICK_US 6
#define MIROSOT_GS_FREE_KICK_THEM 7
#define MIROSOT_GS_FREE_BALL_US 8
#define MIROSOT_GS_FREE_BALL_THEM 9
#define MIROSOT_GS_GOAL_KICK_US 10
#define MIROSOT_GS_GOAL_KICK_THEM 11
#define MIROSOT_GS_COUNT 12

/* Coordinates are clamped to +-6000 mm (Q16) on entry: differences stay
 * within +-12000 mm and distances within 17000 mm, far inside Q16's 32767. */
#define MIROSOT_COORD_LIMIT 393216000

typedef struct {
    int32_t seen;  /* 0 = not seen this frame */
    q16_t x;       /* mm, Q16 */
    q16_t y;       /* mm, Q16 */
    q16_t theta;   /* rad, Q16, any value (wrapped by the engine) */
} mirosot_robot_t;

typedef struct {
    int32_t ball_seen;
    q16_t ball_x;
    q16_t ball_y;
    mirosot_robot_t ours[5];   /* 0 is the goalkeeper */
    mirosot_robot_t theirs[5];
    int32_t game_state;        /* docs/contracts.md codes */
    uint32_t frame;            /* vision frame counter; may jump or wrap */
} mirosot_frame_t;

typedef struct {
    int32_t wheel[5][2];       /* [robot][0 = left, 1 = right], mm/s, + = forward */
} mirosot_commands_t;

void mirosot_frame_sanitize(const mirosot_frame_t *in, mirosot_frame_t *out);
/* cdef-end */

#endif
