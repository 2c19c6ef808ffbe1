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
 *
 * Avoidance (mirosot_motion_avoid): of the other robots that lie ahead on the
 * straight way to the target (projection in (0, rho - clearance)) and within
 * `clearance` of it, the nearest one is passed on the side away from the line:
 * the target becomes the waypoint obstacle -/+ clearance * n + clearance * u
 * (n normal to the way, u along it: one clearance past the obstacle, so the
 * robot never arrives at the waypoint and stops beside the obstacle); an
 * obstacle nearer than `clearance` ahead is passed two clearances wide. Recomputed every frame, this bends the path round the obstacle.
 *
 * Round a point (mirosot_motion_round_point): a point (the ball) on the
 * straight way to the target (projection in (0, rho), within `clearance` of
 * the way) is passed on the far side by the waypoint point -/+ 2 clearance * n
 * + clearance * u: wider than motion_avoid, since the straight way to the
 * waypoint must not graze the point either. A waypoint that the wall clamp
 * leaves within clearance / 2 of the robot is dropped (the robot would stand
 * still at it for ever, a ball in a corner): the robot goes on to the target.
 *
 * Stuck detector (mirosot_stuck_apply): a seen robot whose mean wheel command
 * was at least MIROSOT_STUCK_PUSH mm/s while it stayed within `move` mm of its
 * anchor for `frames` frames is stuck (pinned on a wall, a corner or a robot);
 * it then backs off for `recover_frames` frames, reversing from the way it was
 * pushing on an arc (one wheel at recover_speed, the other at a quarter) so
 * that it turns away from what blocked it.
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
    int32_t avoid;     /* 1: steer round other robots on the way (not when pushing the ball) */
} mirosot_target_t;

/* Stuck detector of one robot (frame-to-frame state in engine_t). */
typedef struct {
    q16_t ax, ay;      /* anchor: where the robot was when it last moved */
    int32_t still;     /* frames pushing (mean command >= MIROSOT_STUCK_PUSH) without moving */
    int32_t recover;   /* frames of recovery left */
    int32_t dir;       /* +1 / -1: the direction it was pushing */
} mirosot_stuck_t;

#define MIROSOT_STUCK_PUSH 150 /* mm/s of mean wheel command that counts as pushing */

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
void mirosot_motion_avoid(const mirosot_frame_t *f, int32_t self, q16_t clearance,
                          mirosot_target_t *t);
void mirosot_motion_round_point(const mirosot_robot_t *me, q16_t px, q16_t py, q16_t clearance,
                                mirosot_target_t *t);
void mirosot_stuck_reset(mirosot_stuck_t *s);
void mirosot_stuck_apply(mirosot_stuck_t *s, const mirosot_robot_t *r, const int32_t prev[2],
                         int32_t frames, q16_t move, int32_t recover_frames, q16_t recover_speed,
                         q16_t wheels[2]);
/* cdef-end */

#endif
