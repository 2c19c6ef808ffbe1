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
