/* Input sanitising: the rest of the engine may assume a frame within range. */
#include "frame.h"

/* Clamp a coordinate to +-MIROSOT_COORD_LIMIT so that every difference of two
 * coordinates and every distance fits Q16 with room to spare. */
static q16_t clamp_coord(q16_t v)
{
    if (v > MIROSOT_COORD_LIMIT) return MIROSOT_COORD_LIMIT;
    if (v < -MIROSOT_COORD_LIMIT) return -MIROSOT_COORD_LIMIT;
    return v;
}

static void sanitize_robot(const mirosot_robot_t *in, mirosot_robot_t *out)
{
    out->seen = in->seen != 0 ? 1 : 0;
    out->x = out->seen ? clamp_coord(in->x) : 0;
    out->y = out->seen ? clamp_coord(in->y) : 0;
    out->theta = out->seen ? q16_wrap_angle(in->theta) : 0;
}

void mirosot_frame_sanitize(const mirosot_frame_t *in, mirosot_frame_t *out)
{
    int i;
    out->ball_seen = in->ball_seen != 0 ? 1 : 0;
    out->ball_x = out->ball_seen ? clamp_coord(in->ball_x) : 0;
    out->ball_y = out->ball_seen ? clamp_coord(in->ball_y) : 0;
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        sanitize_robot(&in->ours[i], &out->ours[i]);
        sanitize_robot(&in->theirs[i], &out->theirs[i]);
    }
    /* docs/contracts.md: any unknown code is stop */
    out->game_state = (in->game_state >= 0 && in->game_state < MIROSOT_GS_COUNT)
                          ? in->game_state : MIROSOT_GS_STOP;
    out->frame = in->frame;
}
