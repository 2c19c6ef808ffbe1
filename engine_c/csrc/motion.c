/* Pose controller and wheel limits; see motion.h. */
#include "motion.h"

#include "geom.h"

static q16_t min_q16(q16_t a, q16_t b) { return a < b ? a : b; }

void mirosot_motion_drive(const mirosot_motion_params_t *p, const mirosot_robot_t *r,
                          const mirosot_target_t *t, q16_t wheels[2])
{
    q16_t dx = q16_sub(t->x, r->x), dy = q16_sub(t->y, r->y);
    q16_t rho = q16_hypot(dx, dy), v = 0, w = 0, left, right, m;
    if (rho > p->arrive) {
        q16_t alpha = q16_wrap_angle(q16_sub(q16_atan2(dy, dx), r->theta));
        int32_t backwards = q16_abs(alpha) > Q16_HALF_PI;
        if (backwards) alpha = q16_wrap_angle(q16_add(alpha, Q16_PI));
        v = q16_mul(min_q16(t->speed, q16_mul(p->k_rho, rho)), q16_cos(alpha));
        if (backwards) v = q16_neg(v);
        w = q16_mul(p->k_alpha, alpha);
    } else if (t->use_heading) {
        q16_t e = q16_wrap_angle(q16_sub(t->heading, r->theta));
        if (e > Q16_HALF_PI) e = (q16_t)(e - Q16_PI); /* either face will do */
        else if (e < -Q16_HALF_PI) e = (q16_t)(e + Q16_PI);
        w = q16_mul(p->k_heading, e);
    }
    left = q16_sub(v, q16_mul(w, p->half_base));
    right = q16_add(v, q16_mul(w, p->half_base));
    m = q16_abs(left) > q16_abs(right) ? q16_abs(left) : q16_abs(right);
    if (m > p->wheel_limit) { /* same factor on both wheels keeps the curvature */
        q16_t k = q16_div(p->wheel_limit, m);
        left = q16_mul(left, k);
        right = q16_mul(right, k);
    }
    wheels[0] = q16_clamp(left, q16_neg(p->wheel_limit), p->wheel_limit);
    wheels[1] = q16_clamp(right, q16_neg(p->wheel_limit), p->wheel_limit);
}

/* Round to mm/s, then keep within previous +- accel and within +-limit. */
int32_t mirosot_motion_limit(q16_t wheel, int32_t previous, int32_t limit, int32_t accel)
{
    int64_t v = q16_round_to_int(wheel), lo = (int64_t)previous - accel,
            hi = (int64_t)previous + accel;
    if (v < lo) v = lo;
    if (v > hi) v = hi;
    if (v > limit) v = limit;
    if (v < -(int64_t)limit) v = -(int64_t)limit;
    return (int32_t)v;
}

void mirosot_motion_avoid(const mirosot_frame_t *f, int32_t self, q16_t clearance,
                          mirosot_target_t *t)
{
    const mirosot_robot_t *me = &f->ours[self];
    q16_t ux, uy, rho = geom_unit(q16_sub(t->x, me->x), q16_sub(t->y, me->y), &ux, &uy);
    q16_t best = Q16_MAX, wx = 0, wy = 0, xlim, ylim;
    int32_t i, found = 0;
    if (rho <= clearance) return;
    for (i = 0; i < 2 * MIROSOT_ROBOTS; i++) {
        const mirosot_robot_t *o = i < MIROSOT_ROBOTS ? &f->ours[i] : &f->theirs[i - MIROSOT_ROBOTS];
        q16_t rx, ry, proj, lat, side;
        if (i == self || !o->seen) continue;
        rx = q16_sub(o->x, me->x);
        ry = q16_sub(o->y, me->y);
        proj = q16_add(q16_mul(rx, ux), q16_mul(ry, uy));
        lat = q16_sub(q16_mul(rx, uy), q16_mul(ry, ux)); /* along n = (uy, -ux) */
        if (proj <= 0 || proj >= q16_sub(rho, clearance) || q16_abs(lat) >= clearance
            || proj >= best) continue;
        best = proj;
        side = lat >= 0 ? q16_neg(clearance) : clearance; /* pass on the far side */
        if (proj < clearance) side = q16_add(side, side); /* already close: swing wider, no grazing */
        /* beside the obstacle and one clearance past it, so the robot never
         * arrives at the waypoint (and stops) before the obstacle is behind it */
        wx = q16_add(q16_add(o->x, q16_mul(side, uy)), q16_mul(clearance, ux));
        wy = q16_add(q16_sub(o->y, q16_mul(side, ux)), q16_mul(clearance, uy));
        found = 1;
    }
    if (!found) return;
    xlim = q16_sub(MIROSOT_HALF_LENGTH, MIROSOT_ROBOT_HALF);
    ylim = q16_sub(MIROSOT_HALF_WIDTH, MIROSOT_ROBOT_HALF);
    t->x = q16_clamp(wx, q16_neg(xlim), xlim);
    t->y = q16_clamp(wy, q16_neg(ylim), ylim);
    t->use_heading = 0;
}

void mirosot_motion_round_point(const mirosot_robot_t *me, q16_t px, q16_t py, q16_t clearance,
                                mirosot_target_t *t)
{
    q16_t ux, uy, rho = geom_unit(q16_sub(t->x, me->x), q16_sub(t->y, me->y), &ux, &uy);
    q16_t rx = q16_sub(px, me->x), ry = q16_sub(py, me->y), proj, lat, side, wx, wy;
    q16_t xlim = q16_sub(MIROSOT_HALF_LENGTH, MIROSOT_ROBOT_HALF);
    q16_t ylim = q16_sub(MIROSOT_HALF_WIDTH, MIROSOT_ROBOT_HALF);
    if (rho <= clearance) return;
    proj = q16_add(q16_mul(rx, ux), q16_mul(ry, uy));
    lat = q16_sub(q16_mul(rx, uy), q16_mul(ry, ux));
    if (proj <= 0 || proj >= rho || q16_abs(lat) >= clearance) return;
    side = q16_add(clearance, clearance); /* saturating: any clearance a caller passes */
    if (lat >= 0) side = q16_neg(side);
    wx = q16_clamp(q16_add(q16_add(px, q16_mul(side, uy)), q16_mul(clearance, ux)),
                   q16_neg(xlim), xlim);
    wy = q16_clamp(q16_add(q16_sub(py, q16_mul(side, ux)), q16_mul(clearance, uy)),
                   q16_neg(ylim), ylim);
    /* a waypoint the wall clamp left at the robot would hold it still for
     * ever (a ball in a corner): go on to the target instead */
    if (geom_dist(wx, wy, me->x, me->y) <= clearance / 2) return;
    t->x = wx;
    t->y = wy;
    t->use_heading = 0;
}

void mirosot_stuck_reset(mirosot_stuck_t *s)
{
    s->ax = 0;
    s->ay = 0;
    s->still = 0;
    s->recover = 0;
    s->dir = 1;
}

void mirosot_stuck_apply(mirosot_stuck_t *s, const mirosot_robot_t *r, const int32_t prev[2],
                         int32_t frames, q16_t move, int32_t recover_frames, q16_t recover_speed,
                         q16_t wheels[2])
{
    int64_t push = ((int64_t)prev[0] + prev[1]) / 2;
    if (!r->seen) return; /* no evidence this frame: keep the state */
    if (s->recover == 0) {
        if (geom_dist(r->x, r->y, s->ax, s->ay) > move) {
            s->ax = r->x;
            s->ay = r->y;
            s->still = 0;
        } else if (push >= MIROSOT_STUCK_PUSH || push <= -MIROSOT_STUCK_PUSH) {
            s->still++;
        } else {
            s->still = 0;
        }
        if (s->still < frames) return;
        s->still = 0;
        s->recover = recover_frames;
        s->dir = push > 0 ? 1 : -1;
    }
    if (s->recover > 0) {
        q16_t back = s->dir > 0 ? q16_neg(recover_speed) : recover_speed;
        s->recover--;
        s->ax = r->x;
        s->ay = r->y;
        wheels[0] = back;
        wheels[1] = back / 4;
    }
}
