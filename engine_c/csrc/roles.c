/* Roles with hysteresis and the decision cadence; see roles.h. */
#include "roles.h"

void mirosot_roles_reset(mirosot_roles_t *r)
{
    r->active = 0;
    r->decided = 0;
    r->last_decision = 0;
}

int32_t mirosot_decision_due(const mirosot_roles_t *r, uint32_t frame, int32_t period)
{
    uint32_t since = frame - r->last_decision; /* unsigned: a backward jump is huge */
    if (period < 1) period = 1;
    if (!r->decided) return 1;
    return since >= (uint32_t)period ? 1 : 0;
}

void mirosot_roles_update(mirosot_roles_t *r, const mirosot_frame_t *f, const mirosot_ball_t *ball,
                          q16_t posture_w, q16_t hysteresis)
{
    int32_t i, best = 0;
    q16_t cost[MIROSOT_ROBOTS], best_cost = Q16_MAX;
    for (i = 1; i < MIROSOT_ROBOTS; i++) {
        cost[i] = Q16_MAX;
        if (!f->ours[i].seen) continue;
        cost[i] = mirosot_posture_cost(&f->ours[i], ball->x, ball->y, posture_w);
        if (best == 0 || cost[i] < best_cost) {
            best = i;
            best_cost = cost[i];
        }
    }
    if (r->active < 1 || r->active >= MIROSOT_ROBOTS || !f->ours[r->active].seen) {
        r->active = best;
    } else if (best != 0 && best != r->active
               && (int64_t)best_cost + (int64_t)hysteresis < (int64_t)cost[r->active]) {
        r->active = best; /* hysteresis: switch only for a clear improvement */
    }
    r->decided = 1;
    r->last_decision = f->frame;
}

int32_t mirosot_role_of(const mirosot_roles_t *r, int32_t robot)
{
    if (robot == 0) return MIROSOT_ROLE_KEEPER;
    return robot == r->active ? MIROSOT_ROLE_ACTIVE : MIROSOT_ROLE_HELPER;
}
