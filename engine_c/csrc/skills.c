/* The six skills as motion targets; see skills.h for the shared kick approach. */
#include "skills.h"

#include "geom.h"

#define MM(x) ((q16_t)((x) * 65536))

/* Defaults of the skill slots (Q16), used where the table holds 0. */
static const q16_t SKILL_DEFAULTS[48] = {
    MM(100), MM(4), MM(10), MM(33), MM(15), MM(6), MM(90), MM(25), MM(1200), MM(2000),
    MM(60), MM(900), MM(250), MM(250), MM(0), MM(1500), MM(1500), MM(2), MM(2000), MM(400),
    39322 /* 0.6 */, MM(1500), MM(150), MM(300), MM(300), MM(1500), MM(170), MM(1500),
    MM(1300), MM(60), MM(250), MM(400), MM(20), MM(20), MM(30), MM(800), MM(110), MM(300),
    19661 /* 0.3 */, MM(12), MM(130),
};

void mirosot_skill_params_resolve(const q16_t slots[48], q16_t wheel_limit,
                                  mirosot_skill_params_t *out)
{
    int32_t i;
    for (i = 0; i < 48; i++) {
        q16_t s = slots[i] != 0 ? slots[i] : SKILL_DEFAULTS[i];
        out->v[i] = s < 0 ? 0 : s; /* every skill parameter is a magnitude */
    }
    out->motion.k_rho = out->v[MIROSOT_SKILL_MOTION_K_RHO];
    out->motion.k_alpha = out->v[MIROSOT_SKILL_MOTION_K_ALPHA];
    out->motion.k_heading = out->v[MIROSOT_SKILL_MOTION_K_HEADING];
    out->motion.half_base = out->v[MIROSOT_SKILL_MOTION_HALF_BASE];
    out->motion.arrive = out->v[MIROSOT_SKILL_MOTION_ARRIVE];
    out->motion.wheel_limit = wheel_limit < 0 ? 0 : wheel_limit;
}

static void set_target(mirosot_target_t *t, q16_t x, q16_t y, q16_t speed)
{
    t->x = x;
    t->y = y;
    t->heading = 0;
    t->use_heading = 0;
    t->speed = speed;
    t->avoid = 1;
}

/* p + k * u, saturating */
static q16_t along(q16_t p, q16_t k, q16_t u) { return q16_add(p, q16_mul(k, u)); }

/* The kick approach with the tolerances of the push: `align` mm off the line,
 * `facing` rad of heading error. */
static void kick_within(const mirosot_world_t *w, const mirosot_robot_t *me, q16_t ax, q16_t ay,
                        q16_t kick_speed, q16_t align, q16_t facing, q16_t behind,
                        mirosot_target_t *t)
{
    const q16_t *v = w->sp->v;
    q16_t bx = w->ball->x, by = w->ball->y, ux, uy, rx, ry, proj, lateral, face;
    geom_unit(q16_sub(ax, bx), q16_sub(ay, by), &ux, &uy);
    rx = q16_sub(me->x, bx);
    ry = q16_sub(me->y, by);
    proj = q16_add(q16_mul(rx, ux), q16_mul(ry, uy));
    lateral = q16_sub(q16_mul(rx, uy), q16_mul(ry, ux)); /* along n = (uy, -ux) */
    face = q16_wrap_angle(q16_sub(q16_atan2(uy, ux), me->theta));
    if (face > Q16_HALF_PI) face = (q16_t)(face - Q16_PI); /* either face pushes */
    else if (face < -Q16_HALF_PI) face = (q16_t)(face + Q16_PI);
    if (proj < 0 && q16_abs(lateral) <= align && q16_abs(face) <= facing) {
        /* lined up behind the ball: drive through it; the push target stays
         * kick_through ahead of the ball so the controller does not slow down */
        q16_t through = v[MIROSOT_SKILL_KICK_THROUGH];
        set_target(t, along(bx, through, ux), along(by, through, uy), kick_speed);
        t->avoid = 0; /* pushing the ball: go through whatever contests it */
        return;
    } else if (proj < 0) {
        set_target(t, along(bx, q16_neg(behind), ux), along(by, q16_neg(behind), uy),
                   v[MIROSOT_SKILL_APPROACH_SPEED]);
        t->heading = q16_atan2(uy, ux);
        t->use_heading = 1;
    } else {
        /* in front of the ball: go round it on our own side first */
        q16_t side = lateral < 0 ? q16_neg(behind) : behind;
        q16_t half = q16_neg(behind / 2);
        set_target(t, along(along(bx, side, uy), half, ux), along(along(by, q16_neg(side), ux), half, uy),
                   v[MIROSOT_SKILL_APPROACH_SPEED]);
    }
    mirosot_motion_round_point(me, bx, by, behind, t); /* lining up: do not touch the ball */
}

void mirosot_kick_target(const mirosot_world_t *w, const mirosot_robot_t *me, q16_t ax, q16_t ay,
                         q16_t kick_speed, mirosot_target_t *t)
{
    kick_within(w, me, ax, ay, kick_speed, w->sp->v[MIROSOT_SKILL_KICK_ALIGN],
                w->sp->v[MIROSOT_SKILL_KICK_HEADING], w->sp->v[MIROSOT_SKILL_KICK_BEHIND], t);
}

static void shoot(const mirosot_world_t *w, const mirosot_robot_t *me, mirosot_target_t *t)
{
    /* aim at the most open of the goal centre and two points inside the posts */
    q16_t g = q16_sub(MIROSOT_GOAL_HALF_WIDTH, w->sp->v[MIROSOT_SKILL_SHOOT_POST_MARGIN]);
    q16_t aims[3], best_y = 0, best_ofi = -1;
    int32_t i;
    if (g < 0) g = 0;
    aims[0] = 0;
    aims[1] = q16_neg(g);
    aims[2] = g;
    for (i = 0; i < 3; i++) {
        q16_t o = mirosot_ofi(w->fp, w->frame->theirs, w->ball->x, w->ball->y,
                              MIROSOT_HALF_LENGTH, aims[i]);
        if (o > best_ofi) {
            best_ofi = o;
            best_y = aims[i];
        }
    }
    mirosot_kick_target(w, me, MIROSOT_HALF_LENGTH, best_y, w->sp->v[MIROSOT_SKILL_SHOOT_SPEED], t);
}

static void dribble(const mirosot_world_t *w, const mirosot_robot_t *me, mirosot_target_t *t)
{
    const q16_t *v = w->sp->v;
    q16_t bx = w->ball->x, by = w->ball->y, ax, ay, steer = 0, nearest = Q16_MAX;
    q16_t y_room = q16_sub(MIROSOT_HALF_WIDTH, 6553600 /* 100 mm */);
    int32_t i;
    /* steer away from the nearest opponent that is close and ahead of the ball */
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        const mirosot_robot_t *o = &w->frame->theirs[i];
        q16_t d;
        if (!o->seen || o->x <= bx) continue;
        d = geom_dist(o->x, o->y, bx, by);
        if (d < v[MIROSOT_SKILL_DRIBBLE_AVOID] && d < nearest) {
            nearest = d;
            steer = o->y > by ? q16_neg(v[MIROSOT_SKILL_DRIBBLE_AVOID])
                              : v[MIROSOT_SKILL_DRIBBLE_AVOID];
        }
    }
    ax = q16_clamp(q16_add(bx, v[MIROSOT_SKILL_DRIBBLE_AHEAD]), -MIROSOT_HALF_LENGTH,
                   MIROSOT_HALF_LENGTH);
    ay = q16_clamp(q16_add(by, steer), q16_neg(y_room), y_room);
    mirosot_kick_target(w, me, ax, ay, v[MIROSOT_SKILL_DRIBBLE_SPEED], t);
}

static void pass(const mirosot_world_t *w, int32_t player, const mirosot_robot_t *me,
                 mirosot_target_t *t)
{
    const q16_t *v = w->sp->v;
    q16_t best_ofi = -1, lead = v[MIROSOT_SKILL_PASS_LEAD];
    int32_t i, mate = -1;
    for (i = 1; i < MIROSOT_ROBOTS; i++) {
        const mirosot_robot_t *m = &w->frame->ours[i];
        q16_t o;
        if (i == player || !m->seen) continue;
        o = mirosot_ofi(w->fp, w->frame->theirs, w->ball->x, w->ball->y, m->x, m->y);
        if (o > best_ofi) {
            best_ofi = o;
            mate = i;
        }
    }
    if (mate < 0) { /* nobody to pass to: a shot is the best use of the ball */
        shoot(w, me, t);
        return;
    }
    /* pass_lead ahead of the receiver along its heading (default 0: the frame
     * has no robot velocities, and a standing receiver's heading says nothing of
     * where it goes); a pass must be accurate: half the push tolerances */
    kick_within(w, me, along(w->frame->ours[mate].x, lead, q16_cos(w->frame->ours[mate].theta)),
                along(w->frame->ours[mate].y, lead, q16_sin(w->frame->ours[mate].theta)),
                v[MIROSOT_SKILL_PASS_SPEED], v[MIROSOT_SKILL_KICK_ALIGN] / 2,
                v[MIROSOT_SKILL_KICK_HEADING] / 2, v[MIROSOT_SKILL_KICK_BEHIND], t);
}

static void intercept(const mirosot_world_t *w, const mirosot_robot_t *me, mirosot_target_t *t)
{
    /* first point of the predicted path (rolling friction ball_decel, 20 steps
     * over the horizon) that the robot reaches in time at the intercept speed */
    const q16_t *v = w->sp->v;
    q16_t xlim = q16_sub(MIROSOT_HALF_LENGTH, MIROSOT_ROBOT_HALF);
    q16_t ylim = q16_sub(MIROSOT_HALF_WIDTH, MIROSOT_ROBOT_HALF);
    q16_t speed = v[MIROSOT_SKILL_INTERCEPT_SPEED], step = v[MIROSOT_SKILL_INTERCEPT_HORIZON] / 20;
    q16_t decel = v[MIROSOT_SKILL_BALL_DECEL], ux, uy;
    q16_t s = geom_unit(w->ball->vx, w->ball->vy, &ux, &uy);
    q16_t t_stop = decel > 0 ? q16_div(s, decel) : Q16_MAX;
    q16_t px = w->ball->x, py = w->ball->y;
    int32_t k;
    for (k = 0; k <= 20; k++) {
        q16_t tk = q16_mul(q16_from_int(k), step), te = tk < t_stop ? tk : t_stop;
        /* distance rolled by te: s te - a te^2 / 2 */
        q16_t d = q16_sub(q16_mul(s, te), q16_mul(decel, q16_mul(te, te)) / 2);
        px = q16_clamp(along(w->ball->x, d, ux), q16_neg(xlim), xlim);
        py = q16_clamp(along(w->ball->y, d, uy), q16_neg(ylim), ylim);
        if (geom_dist(me->x, me->y, px, py) <= q16_mul(speed, tk)) break;
    }
    set_target(t, px, py, speed);
}

/* cos / sin of the clear's turns: 0, +-35 and +-70 degrees */
static const q16_t CLEAR_COS[5] = {Q16_ONE, 53684, 53684, 22415, 22415};
static const q16_t CLEAR_SIN[5] = {0, 37590, -37590, 61584, -61584};

static void clear(const mirosot_world_t *w, const mirosot_robot_t *me, q16_t speed,
                  mirosot_target_t *t)
{
    /* away from the home goal centre through the ball (never across the mouth),
     * or that direction turned by +-35 / +-70 degrees while it still goes up the
     * field. Of those at least half as open (OFI) as the most open one, the one
     * whose line-up point behind the ball is nearest the robot: the ball is not
     * cleared into the attacker on the straight line, and the choice does not
     * flip with every move of the attacker (the robot would never get there) */
    q16_t ux, uy, bx = w->ball->x, by = w->ball->y, reach = w->sp->v[MIROSOT_SKILL_CLEAR_REACH];
    q16_t ylim = q16_sub(MIROSOT_HALF_WIDTH, MIROSOT_ROBOT_HALF), best_ofi = -1, ax, ay;
    /* a clear lines up nearer the ball (two thirds of kick_behind, 60 mm): the attacker
     * is close, a quick hit matters more than a long run-up (clear scenario 63 -> 70 %) */
    q16_t behind = (w->sp->v[MIROSOT_SKILL_KICK_BEHIND] / 3) * 2, nearest = Q16_MAX;
    q16_t px[5], py[5], ofi[5];
    int32_t k;
    geom_unit(q16_add(bx, MIROSOT_HALF_LENGTH), by, &ux, &uy);
    ax = along(bx, reach, ux);
    ay = q16_clamp(along(by, reach, uy), q16_neg(ylim), ylim);
    for (k = 0; k < 5; k++) {
        q16_t cx = q16_sub(q16_mul(ux, CLEAR_COS[k]), q16_mul(uy, CLEAR_SIN[k]));
        q16_t cy = q16_add(q16_mul(ux, CLEAR_SIN[k]), q16_mul(uy, CLEAR_COS[k]));
        ofi[k] = -1;
        if (cx < 0) continue;
        px[k] = along(bx, reach, cx);
        py[k] = q16_clamp(along(by, reach, cy), q16_neg(ylim), ylim);
        ofi[k] = mirosot_ofi(w->fp, w->frame->theirs, bx, by, px[k], py[k]);
        if (ofi[k] > best_ofi) best_ofi = ofi[k];
    }
    for (k = 0; k < 5; k++) {
        q16_t cx, cy, d;
        if (ofi[k] < 0 || ofi[k] < best_ofi / 2) continue;
        geom_unit(q16_sub(px[k], bx), q16_sub(py[k], by), &cx, &cy);
        d = geom_dist(me->x, me->y, along(bx, q16_neg(behind), cx), along(by, q16_neg(behind), cy));
        if (d < nearest) {
            nearest = d;
            ax = px[k];
            ay = py[k];
        }
    }
    /* a clear needs no precision, only a quick hit: twice the push tolerances
     * (saturating: a direct caller may resolve any slot value) */
    kick_within(w, me, ax, ay, speed,
                q16_add(w->sp->v[MIROSOT_SKILL_KICK_ALIGN], w->sp->v[MIROSOT_SKILL_KICK_ALIGN]),
                q16_add(w->sp->v[MIROSOT_SKILL_KICK_HEADING], w->sp->v[MIROSOT_SKILL_KICK_HEADING]),
                behind, t);
}

static void mark(const mirosot_world_t *w, int32_t player, mirosot_target_t *t)
{
    /* the free opponent nearest the home goal, else the nearest one, else the ball */
    const q16_t *v = w->sp->v;
    q16_t ox = w->ball->x, oy = w->ball->y, best_free = Q16_MAX, best_any = Q16_MAX;
    q16_t fx = 0, fy = 0, frac = q16_clamp(v[MIROSOT_SKILL_MARK_FRACTION], 0, Q16_ONE);
    int32_t i, j, have_free = 0;
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        const mirosot_robot_t *o = &w->frame->theirs[i];
        q16_t danger;
        int32_t taken = 0;
        if (!o->seen) continue;
        danger = geom_dist(o->x, o->y, -MIROSOT_HALF_LENGTH, 0);
        for (j = 1; j < MIROSOT_ROBOTS; j++) {
            const mirosot_robot_t *m = &w->frame->ours[j];
            if (j != player && m->seen
                && geom_dist(m->x, m->y, o->x, o->y) < v[MIROSOT_SKILL_MARK_TAKEN]) taken = 1;
        }
        if (danger < best_any) {
            best_any = danger;
            ox = o->x;
            oy = o->y;
        }
        if (!taken && danger < best_free) {
            best_free = danger;
            fx = o->x;
            fy = o->y;
            have_free = 1;
        }
    }
    if (have_free) {
        ox = fx;
        oy = fy;
    }
    set_target(t, along(ox, frac, q16_sub(-MIROSOT_HALF_LENGTH, ox)),
               along(oy, frac, q16_neg(oy)), v[MIROSOT_SKILL_MARK_SPEED]);
    t->heading = q16_atan2(q16_neg(oy), q16_sub(-MIROSOT_HALF_LENGTH, ox));
    t->use_heading = 1;
    {
        /* a marker stays out of the penalty area (keep_out, grown by half a robot
         * + 100 mm): a point inside it moves out along the line goal -> opponent
         * to where that line leaves the grown area (front or side edge; beyond
         * the opponent when the opponent is inside), so it still stands on the line */
        q16_t reach = q16_add(MIROSOT_ROBOT_HALF, MM(100));
        q16_t depth = q16_add(MIROSOT_PENALTY_AREA_DEPTH, reach);
        q16_t hw = q16_add(MIROSOT_PENALTY_AREA_HALF_WIDTH, reach);
        q16_t rx = q16_add(ox, MIROSOT_HALF_LENGTH), ry = oy, s = -1;
        if (t->x < q16_add(-MIROSOT_HALF_LENGTH, depth) && q16_abs(t->y) < hw) {
            if (rx > MM(1)) s = q16_div(depth, rx);
            if (q16_abs(ry) > MM(1) && (s < 0 || q16_div(hw, q16_abs(ry)) < s))
                s = q16_div(hw, q16_abs(ry));
            if (s < 0) { /* the opponent on the goal centre: straight out */
                t->x = q16_add(-MIROSOT_HALF_LENGTH, depth);
                t->y = 0;
            } else {
                t->x = q16_add(-MIROSOT_HALF_LENGTH, q16_mul(s, rx));
                t->y = q16_mul(s, ry);
            }
        }
    }
}

void mirosot_skill_target(const mirosot_world_t *w, int32_t player, int32_t action,
                          mirosot_target_t *t)
{
    const mirosot_robot_t *me = &w->frame->ours[player];
    switch (action) {
    case MIROSOT_ACTION_SHOOT: shoot(w, me, t); break;
    case MIROSOT_ACTION_DRIBBLE: dribble(w, me, t); break;
    case MIROSOT_ACTION_PASS: pass(w, player, me, t); break;
    case MIROSOT_ACTION_INTERCEPT: intercept(w, me, t); break;
    case MIROSOT_ACTION_CLEAR: clear(w, me, w->sp->v[MIROSOT_SKILL_CLEAR_SPEED], t); break;
    case MIROSOT_ACTION_MARK: mark(w, player, t); break;
    default: set_target(t, me->x, me->y, 0); break; /* no action: stand still */
    }
}

/* A field player never enters our goal area (the keeper's: a second defender
 * there is a penalty kick), and a marker never enters our penalty area (more
 * than three defenders there is one too; the referee counts a robot whose
 * bounding box touches the area): a target inside the area, enlarged by half
 * a robot and a margin (for its corners, and at the goal area for the
 * braking distance of a robot running at it), moves out onto the front edge. */
static void keep_out_of_area(const mirosot_robot_t *me, mirosot_target_t *t, q16_t depth,
                             q16_t half_width, q16_t margin)
{
    q16_t reach = q16_add(MIROSOT_ROBOT_HALF, margin);
    q16_t edge = q16_add(q16_add(-MIROSOT_HALF_LENGTH, depth), reach);
    q16_t hw = q16_add(half_width, reach);
    /* a robot already in the enlarged area leaves it first, straight up the field */
    if ((t->x < edge && q16_abs(t->y) < hw) || (me->x < edge && q16_abs(me->y) < hw))
        t->x = t->x > edge ? t->x : edge;
}

/* Seen robot whose bounding box (any heading) may touch our penalty area. */
static int32_t near_penalty_area(const mirosot_robot_t *r)
{
    q16_t reach = q16_add(MIROSOT_ROBOT_HALF, MM(20));
    return r->seen
           && r->x < q16_add(q16_add(-MIROSOT_HALF_LENGTH, MIROSOT_PENALTY_AREA_DEPTH), reach)
           && q16_abs(r->y) < q16_add(MIROSOT_PENALTY_AREA_HALF_WIDTH, reach);
}

/* Markers stay out of the penalty area; so does any player not in it while
 * two teammates (the keeper and one more) are, or while another field player
 * outside it is nearer the ball; a player in it with two teammates there
 * leaves unless it is the nearer to the ball. One field player at a time is
 * the aim: the limit is three with the keeper, and robots overshoot. */
static void keep_out(const mirosot_world_t *w, int32_t player, mirosot_target_t *t,
                     int32_t action)
{
    const mirosot_robot_t *me = &w->frame->ours[player];
    int32_t i, inside = 0;
    keep_out_of_area(me, t, MIROSOT_GOAL_AREA_DEPTH, MIROSOT_GOAL_AREA_HALF_WIDTH, MM(100));
    q16_t mine = geom_dist(me->x, me->y, w->ball->x, w->ball->y);
    int32_t nearer_out = 0, nearer_in = 0, me_in = near_penalty_area(me);
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        const mirosot_robot_t *o = &w->frame->ours[i];
        int32_t in = near_penalty_area(o), nearer;
        if (i == player) continue;
        inside += in;
        nearer = i > 0 && o->seen && geom_dist(o->x, o->y, w->ball->x, w->ball->y) < mine;
        if (nearer && in) nearer_in = 1;
        else if (nearer) nearer_out = 1;
    }
    if (action == MIROSOT_ACTION_MARK || (!me_in && (inside >= 2 || nearer_out))
        || (me_in && inside >= 2 && nearer_in))
        keep_out_of_area(me, t, MIROSOT_PENALTY_AREA_DEPTH, MIROSOT_PENALTY_AREA_HALF_WIDTH,
                         MM(100));
}

void mirosot_skill_wheels(const mirosot_world_t *w, int32_t player, int32_t action,
                          q16_t wheels[2])
{
    mirosot_target_t t;
    wheels[0] = 0;
    wheels[1] = 0;
    if (player < 1 || player >= MIROSOT_ROBOTS || !w->frame->ours[player].seen) return;
    mirosot_skill_target(w, player, action, &t);
    keep_out(w, player, &t, action);
    if (t.avoid) {
        mirosot_motion_avoid(w->frame, player, w->sp->v[MIROSOT_SKILL_AVOID_CLEARANCE], &t);
        keep_out(w, player, &t, action); /* the detour too */
    }
    mirosot_motion_drive(&w->sp->motion, &w->frame->ours[player], &t, wheels);
}
