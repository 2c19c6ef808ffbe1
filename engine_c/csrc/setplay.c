/* Referee-situation placements; see setplay.h. */
#include "setplay.h"

#include "frame.h"
#include "geom.h"

#define MM(x) ((q16_t)((x) * 65536))

/* Fixed placements (mm) of robots 1..4 for the situations that do not
 * depend on the ball, or of the robots that are not the kicker. */
static const int16_t FORMATION[MIROSOT_GS_COUNT][4][2] = {
    {{0, 0}, {0, 0}, {0, 0}, {0, 0}},                            /* stop (unused) */
    {{0, 0}, {0, 0}, {0, 0}, {0, 0}},                            /* play (unused) */
    {{0, 0}, {-300, 300}, {-300, -300}, {-600, 0}},              /* kickoff_us */
    {{-330, 0}, {-300, 350}, {-300, -350}, {-600, 0}},           /* kickoff_them */
    {{0, 0}, {-100, 300}, {-100, -300}, {-300, 0}},              /* penalty_us */
    {{100, 300}, {100, -300}, {300, 300}, {300, -300}},          /* penalty_them */
    {{0, 0}, {-300, 300}, {-300, -300}, {-600, 0}},              /* free_kick_us */
    {{0, 0}, {0, 0}, {0, 0}, {-250, 350}},                       /* free_kick_them */
    {{0, 0}, {-500, 300}, {-500, -300}, {-800, 0}},              /* free_ball_us */
    {{0, 0}, {-500, 300}, {-500, -300}, {-800, 0}},              /* free_ball_them */
    {{-400, 300}, {-400, -300}, {0, 300}, {0, -300}},            /* goal_kick_us */
    {{600, 300}, {600, -300}, {0, 0}, {-500, 0}},                /* goal_kick_them */
};

static void place(mirosot_target_t *t, q16_t x, q16_t y, q16_t heading, q16_t speed)
{
    q16_t xlim = q16_sub(MIROSOT_HALF_LENGTH, MIROSOT_ROBOT_HALF);
    q16_t ylim = q16_sub(MIROSOT_HALF_WIDTH, MIROSOT_ROBOT_HALF);
    t->x = q16_clamp(x, q16_neg(xlim), xlim);
    t->y = q16_clamp(y, q16_neg(ylim), ylim);
    t->heading = heading;
    t->use_heading = 1;
    t->speed = speed;
    t->avoid = 1;
}

static void placement(const mirosot_world_t *w, int32_t gs, int32_t robot, mirosot_target_t *t)
{
    const q16_t *v = w->sp->v;
    q16_t speed = v[MIROSOT_SKILL_SETPLAY_SPEED], gap = v[MIROSOT_SKILL_SETPLAY_KICK_GAP];
    q16_t bx = w->ball->x, by = w->ball->y, keeper_x = q16_add(-MIROSOT_HALF_LENGTH, MM(40));
    if (gs < MIROSOT_GS_KICKOFF_US || gs >= MIROSOT_GS_COUNT) gs = MIROSOT_GS_KICKOFF_THEM;
    if (robot == 0) {
        if (gs == MIROSOT_GS_GOAL_KICK_US) /* beside the ball, inside the goal area */
            place(t, q16_add(-MIROSOT_HALF_LENGTH, MM(60)),
                  q16_add(by, w->frame->ours[0].y < by ? MM(-120) : MM(120)), 0, speed);
        else place(t, keeper_x, 0, Q16_HALF_PI, speed);
        return;
    }
    if (robot == 1) { /* the kicker of our situations */
        switch (gs) {
        case MIROSOT_GS_KICKOFF_US: place(t, q16_neg(gap), 0, 0, speed); return;
        case MIROSOT_GS_PENALTY_US:
            place(t, q16_sub(q16_sub(MIROSOT_HALF_LENGTH, MIROSOT_PENALTY_MARK_DISTANCE), gap), 0, 0,
                  speed);
            return;
        case MIROSOT_GS_FREE_KICK_US: {
            q16_t ux, uy;
            geom_unit(q16_sub(MIROSOT_HALF_LENGTH, bx), q16_neg(by), &ux, &uy);
            place(t, q16_sub(bx, q16_mul(gap, ux)), q16_sub(by, q16_mul(gap, uy)),
                  q16_atan2(uy, ux), speed);
            return;
        }
        case MIROSOT_GS_FREE_BALL_US:
        case MIROSOT_GS_FREE_BALL_THEM:
            place(t, q16_sub(bx, MIROSOT_FREE_BALL_DISTANCE), by, 0, speed);
            return;
        default: break;
        }
    }
    if (gs == MIROSOT_GS_FREE_KICK_THEM && robot <= 3) {
        /* a wall between the ball and our goal, 300 mm from the ball */
        q16_t ux, uy, wx, wy, off = robot == 2 ? MM(120) : robot == 3 ? MM(-120) : 0;
        geom_unit(q16_sub(-MIROSOT_HALF_LENGTH, bx), q16_neg(by), &ux, &uy);
        wx = q16_add(bx, q16_mul(MM(300), ux));
        wy = q16_add(by, q16_mul(MM(300), uy));
        place(t, q16_add(wx, q16_mul(off, uy)), q16_sub(wy, q16_mul(off, ux)),
              q16_atan2(q16_neg(uy), q16_neg(ux)), speed);
        return;
    }
    place(t, MM(FORMATION[gs][robot - 1][0]), MM(FORMATION[gs][robot - 1][1]), 0, speed);
}

/* Where the other team kicks, or at a free ball, a drive target nearer the
 * ball than the rule's 250 mm plus a margin (a robot stops within `arrive` of
 * its target, from any side) moves out along the line from the ball. */
static void keep_off_ball(const mirosot_world_t *w, int32_t gs, mirosot_target_t *t)
{
    q16_t keep = q16_add(MIROSOT_FREE_BALL_DISTANCE, MM(40)), ux, uy, d;
    if (gs != MIROSOT_GS_FREE_KICK_THEM && gs != MIROSOT_GS_FREE_BALL_US
        && gs != MIROSOT_GS_FREE_BALL_THEM) return;
    d = geom_unit(q16_sub(t->x, w->ball->x), q16_sub(t->y, w->ball->y), &ux, &uy);
    if (d >= keep) return;
    if (d == 0) { ux = q16_neg(Q16_ONE); uy = 0; } /* on the ball: toward our goal */
    place(t, q16_add(w->ball->x, q16_mul(keep, ux)), q16_add(w->ball->y, q16_mul(keep, uy)),
          t->heading, t->speed);
}

void mirosot_setplay_target(const mirosot_world_t *w, int32_t gs, int32_t robot,
                            mirosot_target_t *t)
{
    if (gs < MIROSOT_GS_KICKOFF_US || gs >= MIROSOT_GS_COUNT) gs = MIROSOT_GS_KICKOFF_THEM;
    placement(w, gs, robot, t);
}

void mirosot_setplay_wheels(const mirosot_world_t *w, int32_t gs, int32_t robot, q16_t wheels[2])
{
    mirosot_target_t t;
    wheels[0] = 0;
    wheels[1] = 0;
    if (robot < 0 || robot >= MIROSOT_ROBOTS || !w->frame->ours[robot].seen) return;
    mirosot_setplay_target(w, gs, robot, &t);
    keep_off_ball(w, gs, &t);
    /* while placing, the ball is an obstacle too */
    mirosot_motion_round_point(&w->frame->ours[robot], w->ball->x, w->ball->y,
                               w->sp->v[MIROSOT_SKILL_AVOID_CLEARANCE], &t);
    if (t.avoid) /* the keeper too: it crosses the field at our goal kick */
        mirosot_motion_avoid(w->frame, robot, w->sp->v[MIROSOT_SKILL_AVOID_CLEARANCE], &t);
    mirosot_motion_drive(&w->sp->motion, &w->frame->ours[robot], &t, wheels);
}
