/* Plane geometry helpers; every division is guarded here once. */
#include "geom.h"

q16_t geom_dist(q16_t ax, q16_t ay, q16_t bx, q16_t by)
{
    return q16_hypot(q16_sub(bx, ax), q16_sub(by, ay));
}

/* num / den for num, den >= 0, in [0, MIROSOT_RATIO_MAX]. A denominator below
 * eps counts as zero: the ratio is 1 when the numerator is zero too (equal
 * quantities) and the cap otherwise. */
q16_t geom_ratio(q16_t num, q16_t den, q16_t eps)
{
    q16_t r;
    if (num < 0) num = 0;
    if (den < eps) return num < eps ? Q16_ONE : MIROSOT_RATIO_MAX;
    r = q16_div(num, den);
    return r > MIROSOT_RATIO_MAX ? MIROSOT_RATIO_MAX : r;
}

/* |a| reduced to [0, pi/2]: a cube robot pushes with its front or its back, so
 * facing away from a target is as good as facing it. */
q16_t geom_fold_angle(q16_t a)
{
    q16_t m = q16_abs(q16_wrap_angle(a));
    return m > Q16_HALF_PI ? (q16_t)(Q16_PI - m) : m;
}

/* Unit vector of (dx, dy) and its length; a zero vector gives (1, 0), length 0. */
q16_t geom_unit(q16_t dx, q16_t dy, q16_t *ux, q16_t *uy)
{
    q16_t len = q16_hypot(dx, dy);
    if (len < MIROSOT_EPS_MM) {
        *ux = Q16_ONE;
        *uy = 0;
        return 0;
    }
    *ux = q16_div(dx, len);
    *uy = q16_div(dy, len);
    return len;
}
