/* The six skill actions (1 shoot, 2 dribble, 3 pass, 4 intercept, 5 clear,
 * 6 mark): each turns the world into a motion target (motion.h) for one field
 * player. Their parameters live in the table's 48 skill slots
 * (MIROSOT_PARAM_SKILL0 + MIROSOT_SKILL_*); a slot holding 0 takes the
 * documented default below, so a table that leaves them empty still plays.
 *
 * Kicking skills (shoot, dribble, pass, clear) share one approach: with u the
 * unit vector from the ball to the skill's aim point, go to the point
 * "behind" the ball (ball - behind * u, facing u); when the robot is behind
 * the ball (its projection on u is negative), within align of the line and
 * facing along u (either face, within kick_heading), drive through the ball
 * toward the aim point at the kick speed; otherwise it lines up first, at the
 * behind point, turning there. A robot in front of the ball first goes to a
 * point beside the ball, on its own side, so that it does not push the ball
 * backwards; on the way to either point the ball is an obstacle
 * (mirosot_motion_round_point, clearance = behind), so lining up never drags
 * the ball sideways.
 */
#ifndef MIROSOT_SKILLS_H
#define MIROSOT_SKILLS_H

#include <stdint.h>

#include "features.h"
#include "fixed.h"
#include "frame.h"
#include "motion.h"

/* cdef-begin */
#define MIROSOT_ACTION_NONE 0
#define MIROSOT_ACTION_SHOOT 1
#define MIROSOT_ACTION_DRIBBLE 2
#define MIROSOT_ACTION_PASS 3
#define MIROSOT_ACTION_INTERCEPT 4
#define MIROSOT_ACTION_CLEAR 5
#define MIROSOT_ACTION_MARK 6

/* Skill slots: table parameter MIROSOT_PARAM_SKILL0 + index (Q16; 0 = default). */
enum {
    MIROSOT_SKILL_POSTURE_W = 0,          /* mm/rad, posture measure; default 100 */
    MIROSOT_SKILL_MOTION_K_RHO = 1,       /* 1/s; default 4 */
    MIROSOT_SKILL_MOTION_K_ALPHA = 2,     /* 1/s; default 10 */
    MIROSOT_SKILL_MOTION_HALF_BASE = 3,   /* mm; default 33 */
    MIROSOT_SKILL_MOTION_ARRIVE = 4,      /* mm; default 15 */
    MIROSOT_SKILL_MOTION_K_HEADING = 5,   /* 1/s; default 6 */
    MIROSOT_SKILL_KICK_BEHIND = 6,        /* mm behind the ball; default 90 */
    MIROSOT_SKILL_KICK_ALIGN = 7,         /* mm off the line still pushing; default 25 */
    MIROSOT_SKILL_APPROACH_SPEED = 8,     /* mm/s; default 1200 */
    MIROSOT_SKILL_SHOOT_SPEED = 9,        /* mm/s; default 2000 */
    MIROSOT_SKILL_SHOOT_POST_MARGIN = 10, /* mm inside each post for aim points; default 60 */
    MIROSOT_SKILL_DRIBBLE_SPEED = 11,     /* mm/s; default 900 */
    MIROSOT_SKILL_DRIBBLE_AVOID = 12,     /* mm: opponents nearer steer the dribble; default 250 */
    MIROSOT_SKILL_DRIBBLE_AHEAD = 13,     /* mm ahead of the ball to aim; default 250 */
    MIROSOT_SKILL_PASS_LEAD = 14,         /* mm ahead of the receiver along its heading; default 0 */
    MIROSOT_SKILL_PASS_SPEED = 15,        /* mm/s; default 1500 */
    MIROSOT_SKILL_INTERCEPT_SPEED = 16,   /* mm/s, also the assumed robot speed; default 1500 */
    MIROSOT_SKILL_INTERCEPT_HORIZON = 17, /* s; default 2 */
    MIROSOT_SKILL_CLEAR_SPEED = 18,       /* mm/s; default 2000 */
    MIROSOT_SKILL_CLEAR_REACH = 19,       /* mm from the ball to the clear aim point; default 400 */
    MIROSOT_SKILL_MARK_FRACTION = 20,     /* of the way opponent -> home goal; default 0.6 */
    MIROSOT_SKILL_MARK_SPEED = 21,        /* mm/s; default 1500 */
    MIROSOT_SKILL_MARK_TAKEN = 22,        /* mm: an opponent this near another player is marked; default 150 */
    MIROSOT_SKILL_KEEPER_ARC_BACK = 23,   /* mm behind the goal line of the arc centre; default 300 */
    MIROSOT_SKILL_KEEPER_ARC_RADIUS = 24, /* mm; default 300 (= arc_back: on the goal line at the centre) */
    MIROSOT_SKILL_KEEPER_SPEED = 25,      /* mm/s; default 1500 */
    MIROSOT_SKILL_KEEPER_Y_LIMIT = 26,    /* mm, largest |y| the keeper covers; default 170 */
    MIROSOT_SKILL_KEEPER_CLEAR_SPEED = 27, /* mm/s; default 1500 */
    MIROSOT_SKILL_SETPLAY_SPEED = 28,     /* mm/s; default 1300 */
    MIROSOT_SKILL_SETPLAY_KICK_GAP = 29,  /* mm behind the ball of a set-play kicker; default 60 */
    MIROSOT_SKILL_KICK_THROUGH = 30,      /* mm beyond the ball of the push target; default 250 */
    MIROSOT_SKILL_BALL_DECEL = 31,        /* mm/s^2, rolling friction assumed by intercept; default 400 */
    MIROSOT_SKILL_STUCK_FRAMES = 32,      /* frames pushing without moving before recovery; default 20 */
    MIROSOT_SKILL_STUCK_MOVE = 33,        /* mm a robot must move to count as moving; default 20 */
    MIROSOT_SKILL_RECOVER_FRAMES = 34,    /* frames of the recovery manoeuvre; default 30 */
    MIROSOT_SKILL_RECOVER_SPEED = 35,     /* mm/s of the recovery manoeuvre; default 800 */
    MIROSOT_SKILL_AVOID_CLEARANCE = 36,   /* mm kept from other robots on the way; default 110 */
    MIROSOT_SKILL_KEEPER_HOLD_FRAMES = 37, /* frames the keeper may stay at a ball in its area; default 300 */
    MIROSOT_SKILL_KICK_HEADING = 38,      /* rad of heading error still pushing; default 0.3 */
    MIROSOT_SKILL_KEEPER_K_RHO = 39,      /* 1/s, the keeper's distance gain; default 12 */
    MIROSOT_SKILL_KEEPER_CLEAR_MARGIN = 40, /* mm round the goal area where the keeper clears a ball at rest; default 130 */
    MIROSOT_SKILL_USED = 41               /* slots 41..47 are reserved */
};

typedef struct {
    q16_t v[48];               /* resolved slot values (defaults filled in) */
    mirosot_motion_params_t motion;
} mirosot_skill_params_t;

typedef struct {
    const mirosot_frame_t *frame;        /* sanitised frame */
    const mirosot_ball_t *ball;          /* ball estimate */
    const mirosot_feature_params_t *fp;  /* for the OFI of aim points */
    const mirosot_skill_params_t *sp;
} mirosot_world_t;
void mirosot_skill_params_resolve(const q16_t slots[48], q16_t wheel_limit,
                                  mirosot_skill_params_t *out);
void mirosot_skill_target(const mirosot_world_t *w, int32_t player, int32_t action,
                          mirosot_target_t *t);
void mirosot_kick_target(const mirosot_world_t *w, const mirosot_robot_t *me, q16_t ax, q16_t ay,
                         q16_t kick_speed, mirosot_target_t *t);
void mirosot_skill_wheels(const mirosot_world_t *w, int32_t player, int32_t action,
                          q16_t wheels[2]);
/* cdef-end */

#endif
