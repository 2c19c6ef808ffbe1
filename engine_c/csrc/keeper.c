/* Goalkeeper; see keeper.h. */
#include "keeper.h"

#include "geom.h"

static int32_t ball_in_goal_area(q16_t bx, q16_t by)
{
    return bx <= q16_add(-MIROSOT_HALF_LENGTH, MIROSOT_GOAL_AREA_DEPTH)
           && q16_abs(by) <= MIROSOT_GOAL_AREA_HALF_WIDTH;
}

void mirosot_keeper_target(const mirosot_world_t *w, mirosot_target_t *t)
{
    const q16_t *v = w->sp->v;
    const mirosot_ball_t *b = w->ball;
    q16_t speed = q16_hypot(b->vx, b->vy), y_star = b->y, cx, ux, uy, r;
    q16_t ylim = v[MIROSOT_SKILL_KEEPER_Y_LIMIT];
    q16_t margin = v[MIROSOT_SKILL_KEEPER_CLEAR_MARGIN];
    /* a ball at rest in the goal area, or just outside it, where the field
     * players may not go (skills.c keep_out: the goal area grown by half a robot
     * and 100 mm): the keeper clears it before an attacker gets there */
    if (b->x <= q16_add(q16_add(-MIROSOT_HALF_LENGTH, MIROSOT_GOAL_AREA_DEPTH), margin)
        && q16_abs(b->y) <= q16_add(MIROSOT_GOAL_AREA_HALF_WIDTH, margin)
        && speed < w->fp->rest_speed) {
        q16_t ax, ay;
        geom_unit(q16_add(b->x, MIROSOT_HALF_LENGTH), b->y, &ux, &uy);
        ax = q16_add(b->x, q16_mul(v[MIROSOT_SKILL_CLEAR_REACH], ux));
        ay = q16_add(b->y, q16_mul(v[MIROSOT_SKILL_CLEAR_REACH], uy));
        mirosot_kick_target(w, &w->frame->ours[0], ax, ay, v[MIROSOT_SKILL_KEEPER_CLEAR_SPEED], t);
        return;
    }
    if (b->vx < 0 && speed >= w->fp->rest_speed) {
        /* crossing of x = -L along the ball's path: y + vy * (-L - x) / vx */
        q16_t time = q16_div(q16_sub(-MIROSOT_HALF_LENGTH, b->x), b->vx);
        y_star = q16_add(b->y, q16_mul(b->vy, time));
    }
    y_star = q16_clamp(y_star, q16_neg(ylim), ylim);
    cx = q16_sub(-MIROSOT_HALF_LENGTH, v[MIROSOT_SKILL_KEEPER_ARC_BACK]);
    geom_unit(v[MIROSOT_SKILL_KEEPER_ARC_BACK], y_star, &ux, &uy);
    r = v[MIROSOT_SKILL_KEEPER_ARC_RADIUS];
    t->x = q16_add(cx, q16_mul(r, ux));
    t->y = q16_mul(r, uy);
    t->heading = Q16_HALF_PI;
    t->use_heading = 1;
    t->speed = v[MIROSOT_SKILL_KEEPER_SPEED];
    t->avoid = 0; /* the keeper holds its arc */
}

void mirosot_keeper_wheels(const mirosot_world_t *w, q16_t wheels[2])
{
    mirosot_target_t t;
    mirosot_motion_params_t m = w->sp->motion;
    wheels[0] = 0;
    wheels[1] = 0;
    if (!w->frame->ours[0].seen) return;
    mirosot_keeper_target(w, &t);
    /* the keeper's own distance gain: it moves a few cm at a time, where the field
     * players' k_rho would creep (4/s: 50 mm off, 200 mm/s) and a shot gets past */
    m.k_rho = w->sp->v[MIROSOT_SKILL_KEEPER_K_RHO];
    mirosot_motion_drive(&m, &w->frame->ours[0], &t, wheels);
}

int32_t mirosot_keeper_hold_update(int32_t hold, const mirosot_world_t *w)
{
    const mirosot_robot_t *k = &w->frame->ours[0];
    if (!k->seen) return hold; /* no evidence this frame: keep the count */
    if (!ball_in_goal_area(w->ball->x, w->ball->y)
        || geom_dist(k->x, k->y, w->ball->x, w->ball->y) > MIROSOT_KEEPER_HOLD_REACH)
        return 0;
    return hold < INT32_MAX ? hold + 1 : hold;
}

void mirosot_keeper_release_wheels(const mirosot_world_t *w, q16_t wheels[2])
{
    const mirosot_robot_t *k = &w->frame->ours[0];
    mirosot_target_t t;
    q16_t side = k->y >= w->ball->y ? MIROSOT_KEEPER_RELEASE_DISTANCE
                                    : q16_neg(MIROSOT_KEEPER_RELEASE_DISTANCE);
    wheels[0] = 0;
    wheels[1] = 0;
    if (!k->seen) return;
    /* sideways along the goal line, on its own side of the ball: backing away
     * would run into the goal, forward would push the ball */
    t.x = q16_clamp(k->x, q16_add(-MIROSOT_HALF_LENGTH, MIROSOT_ROBOT_HALF), 0);
    t.y = q16_add(w->ball->y, side);
    t.heading = Q16_HALF_PI;
    t.use_heading = 0;
    t.speed = w->sp->v[MIROSOT_SKILL_KEEPER_SPEED];
    t.avoid = 0;
    mirosot_motion_drive(&w->sp->motion, k, &t, wheels);
}
