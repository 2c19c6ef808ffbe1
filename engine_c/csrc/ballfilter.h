/* The ball-velocity estimate the engine keeps from frame to frame.
 *
 * A first-order (exponential) filter on the finite-difference velocity:
 * v <- v + g * ((p - p_last) / (dt * T) - v), with g the table's filter gain,
 * T the frame period and dt the number of frames since the last sighting.
 * Unseen frames keep the last position and velocity; after more than
 * MIROSOT_BALL_MAX_GAP frames without a sighting, or when the frame counter
 * goes backwards, the velocity restarts from zero at the next sighting.
 */
#ifndef MIROSOT_BALLFILTER_H
#define MIROSOT_BALLFILTER_H

#include <stdint.h>

#include "fixed.h"

/* cdef-begin */
#define MIROSOT_BALL_MAX_GAP 10
#define MIROSOT_BALL_SPEED_LIMIT 655360000 /* 10000 mm/s: faster estimates are clamped */

typedef struct {
    int32_t valid;     /* 1 once the ball has been seen since reset */
    q16_t x, y;        /* last seen position, mm */
    q16_t vx, vy;      /* velocity estimate, mm/s */
    uint32_t frame;    /* frame counter of the last sighting */
    int32_t has_velocity; /* 1 when vx, vy come from at least one difference */
} mirosot_ballfilter_t;
void mirosot_ballfilter_reset(mirosot_ballfilter_t *bf);
void mirosot_ballfilter_update(mirosot_ballfilter_t *bf, int32_t seen, q16_t x, q16_t y,
                               uint32_t frame, q16_t gain, q16_t period_s);
/* cdef-end */

#endif
