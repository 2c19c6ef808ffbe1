/* Fixed-point pose controller: a target (point, optional heading, speed) to
 * left/right wheel velocities.
 *
 * Far from the point (rho > arrive): alpha = bearing to the point minus the
 * heading; when |alpha| > pi/2 the robot drives backwards (alpha turned by
 * pi), since a differential-drive cube goes either way. Linear speed
 * v = min(speed, k_rho * rho) * cos(alpha), angular speed w = k_alpha * alpha.
 * At the point: v = 0 and, when a heading is asked, w = k_heading * e with e
 * the heading error folded to [-pi/2, pi/2] (either face). Wheels:
 * vL = v - w * b, vR = v + w * b (b = half the wheel base), then both scaled
 * by the same factor so that neither exceeds the wheel limit. The per-frame
 * acceleration limit is applied by mirosot_motion_limit on integer mm/s.
 */
#ifndef MIROSOT_MOTION_H
#define MIROSOT_MOTION_H

#include <stdint.h>

#include "fixed.h"
#include "frame.h"

/* cdef-begin */
typedef struct {
    q16_t x, y;        /* mm */
    q16_t heading;     /* rad, used when use_heading */
    int32_t use_heading;
    q16_t speed;       /* mm/s, >= 0 */
} mirosot_target_t;

typedef struct {
    q16_t k_rho;       /* 1/s */
    q16_t k_alpha;     /* 1/s */
    q16_t k_heading;   /* 1/s */
    q16_t half_base;   /* mm */
    q16_t arrive;      /* mm */
    q16_t wheel_limit; /* mm/s */
} mirosot_motion_params_t;
void mirosot_motion_drive(const mirosot_motion_params_t *p, const mirosot_robot_t *r,
                          const mirosot_target_t *t, q16_t wheels[2]);
int32_t mirosot_motion_limit(q16_t wheel, int32_t previous, int32_t limit, int32_t accel);
/* cdef-end */

#endif
