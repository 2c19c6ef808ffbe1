/* State variables s1..s6 (Eq 20-25) and the OFI; see features.h. */
#include "features.h"

#include "geom.h"

/* Angle between heading theta and the direction from (x, y) to (bx, by), folded. */
static q16_t facing_angle(const mirosot_robot_t *r, q16_t bx, q16_t by)
{
    q16_t bearing = q16_atan2(q16_sub(by, r->y), q16_sub(bx, r->x));
    return geom_fold_angle(q16_sub(bearing, r->theta));
}

q16_t mirosot_posture_cost(const mirosot_robot_t *r, q16_t bx, q16_t by, q16_t posture_w)
{
    q16_t d = geom_dist(r->x, r->y, bx, by);
    return q16_add(d, q16_mul(posture_w, facing_angle(r, bx, by)));
}

/* Veloso et al.'s five steps, per opponent, keeping the smallest index:
 * (1) OFI = kappa; (2) d_x = distance of the opponent from the line ball ->
 * target, d_y = distance from the ball to the foot of the perpendicular;
 * (3) d_y = min(d_y, maxdenominator); (4) if d_x <= mindis, OFI = d_x / d_y;
 * (5) return OFI. Opponents behind the ball or beyond the target do not
 * obstruct; d_y is floored at 1 mm and every OFI capped at kappa. */
q16_t mirosot_ofi(const mirosot_feature_params_t *p, const mirosot_robot_t theirs[5],
                  q16_t px, q16_t py, q16_t tx, q16_t ty)
{
    q16_t ux, uy, len, ofi = p->ofi_kappa;
    int i;
    len = geom_unit(q16_sub(tx, px), q16_sub(ty, py), &ux, &uy);
    if (len == 0) return ofi; /* target at the ball: nothing in between */
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        q16_t rx, ry, dy, dx, o;
        if (!theirs[i].seen) continue;
        rx = q16_sub(theirs[i].x, px);
        ry = q16_sub(theirs[i].y, py);
        dy = q16_add(q16_mul(rx, ux), q16_mul(ry, uy));
        if (dy <= 0 || dy >= len) continue;
        dx = q16_abs(q16_sub(q16_mul(rx, uy), q16_mul(ry, ux)));
        if (dx > p->ofi_mindis) continue;
        if (dy > p->ofi_maxden) dy = p->ofi_maxden;
        if (dy < MIROSOT_EPS_MM) dy = MIROSOT_EPS_MM;
        o = q16_div(dx, dy);
        if (o < ofi) ofi = o;
    }
    return ofi;
}

/* exp(-tau * ratio) with tau, ratio >= 0 */
static q16_t exp_ratio(q16_t tau, q16_t ratio)
{
    return q16_exp_neg(q16_mul(tau, ratio));
}

/* Eq 22 / 23 shape: (exp(-t_d d/d_o) + exp(-t_a a/a_o)) / 2 against a rival at distance d_o
 * and facing angle a_o from the ball, or 1 without a rival */
static q16_t relation(q16_t tau_d, q16_t tau_a, q16_t d, q16_t a, int32_t has_rival, q16_t d_o,
                      q16_t a_o)
{
    q16_t e1, e2;
    if (!has_rival) return Q16_ONE; /* no rival seen: the ratios are 0 */
    e1 = exp_ratio(tau_d, geom_ratio(d, d_o, MIROSOT_EPS_MM));
    e2 = exp_ratio(tau_a, geom_ratio(a, a_o, MIROSOT_EPS_RAD));
    return (q16_t)(((int64_t)e1 + (int64_t)e2 + 1) >> 1); /* halve, rounding half up */
}

/* What every player's state shares, computed once per frame: the ball terms, each
 * robot's distance and facing angle to the ball (hence its posture cost), the best
 * opponent, the shot's OFI and the OFI of a pass to each field player. */
typedef struct {
    q16_t s1, s2;
    q16_t d_ours[MIROSOT_ROBOTS], a_ours[MIROSOT_ROBOTS], cost_ours[MIROSOT_ROBOTS];
    q16_t d_opp, a_opp;
    int32_t best_opponent;
    q16_t ofi_goal, ofi_to[MIROSOT_ROBOTS];
} shared_t;

static void shared_terms(const mirosot_feature_params_t *p, const mirosot_frame_t *f,
                         const mirosot_ball_t *ball, shared_t *sh)
{
    q16_t bx = ball->x, by = ball->y, speed, theta_bv, best_cost = Q16_MAX;
    int32_t i;
    /* Eq 20: s1 = exp(-tau1 d_B2HG / d_B2OG) */
    sh->s1 = exp_ratio(p->tau1,
                       geom_ratio(geom_dist(bx, by, -MIROSOT_HALF_LENGTH, 0),
                                  geom_dist(bx, by, MIROSOT_HALF_LENGTH, 0), MIROSOT_EPS_MM));
    /* Eq 21: s2 = tau2 |theta_Bv| / pi; a ball at rest moves neither way: theta_Bv = pi/2 */
    speed = q16_hypot(ball->vx, ball->vy);
    if (speed < p->rest_speed || speed < MIROSOT_EPS_MM) {
        theta_bv = Q16_HALF_PI;
    } else {
        q16_t to_goal = q16_atan2(q16_neg(by), q16_sub(MIROSOT_HALF_LENGTH, bx));
        theta_bv = q16_abs(q16_wrap_angle(q16_sub(q16_atan2(ball->vy, ball->vx), to_goal)));
    }
    sh->s2 = q16_clamp(q16_div(q16_mul(p->tau2, theta_bv), Q16_PI), 0, Q16_ONE);
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        const mirosot_robot_t *r = &f->ours[i];
        sh->d_ours[i] = r->seen ? geom_dist(r->x, r->y, bx, by) : 0;
        sh->a_ours[i] = r->seen ? facing_angle(r, bx, by) : 0;
        sh->cost_ours[i] = q16_add(sh->d_ours[i], q16_mul(p->posture_w, sh->a_ours[i]));
        sh->ofi_to[i] = (i >= 1 && r->seen) ? mirosot_ofi(p, f->theirs, bx, by, r->x, r->y) : 0;
    }
    sh->best_opponent = -1;
    sh->d_opp = 0;
    sh->a_opp = 0;
    for (i = 0; i < MIROSOT_ROBOTS; i++) { /* the best-placed opponent (ties: lower index) */
        const mirosot_robot_t *o = &f->theirs[i];
        q16_t d, a, c;
        if (!o->seen) continue;
        d = geom_dist(o->x, o->y, bx, by);
        a = facing_angle(o, bx, by);
        c = q16_add(d, q16_mul(p->posture_w, a));
        if (sh->best_opponent < 0 || c < best_cost) {
            sh->best_opponent = i;
            best_cost = c;
            sh->d_opp = d;
            sh->a_opp = a;
        }
    }
    sh->ofi_goal = mirosot_ofi(p, f->theirs, bx, by, MIROSOT_HALF_LENGTH, 0);
}

static void player_terms(const mirosot_feature_params_t *p, const mirosot_frame_t *f,
                         const shared_t *sh, int32_t player, mirosot_features_t *out)
{
    const mirosot_robot_t *me;
    q16_t d_rb, a_rb, best_cost = Q16_MAX;
    int32_t i, k;
    for (k = 0; k < 6; k++) out->s[k] = 0;
    out->valid = 0;
    out->ofi_goal = 0;
    out->ofi_pass = 0;
    out->pass_mate = -1;
    out->best_opponent = -1;
    out->best_mate = -1;
    if (player < 1 || player >= MIROSOT_ROBOTS || !f->ours[player].seen) return;
    me = &f->ours[player];
    out->valid = 1;
    out->s[0] = sh->s1;
    out->s[1] = sh->s2;
    d_rb = sh->d_ours[player];
    a_rb = sh->a_ours[player];

    /* Eq 22: competition with the best-placed opponent */
    out->best_opponent = sh->best_opponent;
    out->s[2] = relation(p->tau31, p->tau32, d_rb, a_rb, sh->best_opponent >= 0, sh->d_opp,
                         sh->a_opp);

    /* Eq 23: cooperation with the best-placed other field player */
    for (i = 1; i < MIROSOT_ROBOTS; i++) {
        if (i == player || !f->ours[i].seen) continue;
        if (out->best_mate < 0 || sh->cost_ours[i] < best_cost) {
            out->best_mate = i;
            best_cost = sh->cost_ours[i];
        }
    }
    out->s[3] = out->best_mate >= 0
                    ? relation(p->tau41, p->tau42, d_rb, a_rb, 1, sh->d_ours[out->best_mate],
                               sh->a_ours[out->best_mate])
                    : Q16_ONE;

    /* Eq 24: s5 = exp(-tau5 d_R2HG / d_R2OG) */
    out->s[4] = exp_ratio(p->tau5,
                          geom_ratio(geom_dist(me->x, me->y, -MIROSOT_HALF_LENGTH, 0),
                                     geom_dist(me->x, me->y, MIROSOT_HALF_LENGTH, 0),
                                     MIROSOT_EPS_MM));

    /* Eq 25: s6 = exp(-tau6 OFI_R / OFI_G), shot at the goal centre vs the best pass */
    out->ofi_goal = sh->ofi_goal;
    for (i = 1; i < MIROSOT_ROBOTS; i++) {
        if (i == player || !f->ours[i].seen) continue;
        if (out->pass_mate < 0 || sh->ofi_to[i] > out->ofi_pass) {
            out->pass_mate = i;
            out->ofi_pass = sh->ofi_to[i];
        }
    }
    out->s[5] = exp_ratio(p->tau6, geom_ratio(out->ofi_pass, out->ofi_goal, 1));
}

void mirosot_features_all(const mirosot_feature_params_t *p, const mirosot_frame_t *f,
                          const mirosot_ball_t *ball, mirosot_features_t out[4])
{
    shared_t sh;
    int32_t i;
    shared_terms(p, f, ball, &sh);
    for (i = 0; i < MIROSOT_FIELD_PLAYERS; i++) player_terms(p, f, &sh, i + 1, &out[i]);
}

void mirosot_features_player(const mirosot_feature_params_t *p, const mirosot_frame_t *f,
                             const mirosot_ball_t *ball, int32_t player,
                             mirosot_features_t *out)
{
    shared_t sh;
    shared_terms(p, f, ball, &sh);
    player_terms(p, f, &sh, player, out);
}
