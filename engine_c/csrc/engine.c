/* The whole-team step; see engine.h. */
#include "engine.h"

#include "keeper.h"
#include "pnn.h"
#include "setplay.h"

void mirosot_feature_params_from_tables(const mirosot_tables_t *t, mirosot_feature_params_t *fp)
{
    const q16_t *p = t->params;
    fp->tau1 = p[MIROSOT_PARAM_TAU1];
    fp->tau2 = p[MIROSOT_PARAM_TAU2];
    fp->tau31 = p[MIROSOT_PARAM_TAU31];
    fp->tau32 = p[MIROSOT_PARAM_TAU32];
    fp->tau41 = p[MIROSOT_PARAM_TAU41];
    fp->tau42 = p[MIROSOT_PARAM_TAU42];
    fp->tau5 = p[MIROSOT_PARAM_TAU5];
    fp->tau6 = p[MIROSOT_PARAM_TAU6];
    fp->ofi_kappa = p[MIROSOT_PARAM_OFI_KAPPA];
    fp->ofi_mindis = p[MIROSOT_PARAM_OFI_MINDIS];
    fp->ofi_maxden = p[MIROSOT_PARAM_OFI_MAXDEN];
    fp->rest_speed = p[MIROSOT_PARAM_BALL_REST_SPEED];
    fp->posture_w = 0; /* filled from the skill slots by the caller */
}

int32_t mirosot_engine_init(engine_t *e, const mirosot_tables_t *t)
{
    const q16_t *p;
    if (e == 0 || t == 0 || t->bytes == 0) return MIROSOT_ENGINE_ERR_NULL;
    p = t->params;
    e->tables = t;
    e->wheel_limit = q16_round_to_int(p[MIROSOT_PARAM_WHEEL_SPEED_LIMIT]);
    e->accel_limit = q16_round_to_int(p[MIROSOT_PARAM_WHEEL_ACCEL_LIMIT]);
    if (e->wheel_limit < 0) e->wheel_limit = 0;
    if (e->accel_limit < 0) e->accel_limit = 0;
    e->period = q16_round_to_int(p[MIROSOT_PARAM_DECISION_PERIOD]);
    if (e->period < 1) e->period = 1;
    e->hysteresis = p[MIROSOT_PARAM_ROLE_HYSTERESIS];
    e->filter_gain = p[MIROSOT_PARAM_BALL_FILTER_GAIN];
    e->frame_period = p[MIROSOT_PARAM_FRAME_PERIOD];
    mirosot_skill_params_resolve(&p[MIROSOT_PARAM_SKILL0], q16_from_int(e->wheel_limit), &e->sp);
    mirosot_feature_params_from_tables(t, &e->fp);
    e->fp.posture_w = e->sp.v[MIROSOT_SKILL_POSTURE_W];
    mirosot_engine_reset(e);
    return MIROSOT_ENGINE_OK;
}

void mirosot_engine_reset(engine_t *e)
{
    int32_t i, k;
    mirosot_ballfilter_reset(&e->ball_filter);
    mirosot_roles_reset(&e->roles);
    e->last_state = MIROSOT_GS_STOP;
    e->keeper_hold = 0;
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        e->actions[i] = 0;
        e->prev_wheel[i][0] = 0;
        e->prev_wheel[i][1] = 0;
        mirosot_stuck_reset(&e->stuck[i]);
    }
    for (i = 0; i < MIROSOT_FIELD_PLAYERS; i++) {
        mirosot_features_t *f = &e->features[i];
        f->valid = 0;
        for (k = 0; k < 6; k++) {
            f->s[k] = 0;
            e->posteriors[i][k] = 0;
        }
        f->ofi_goal = 0;
        f->ofi_pass = 0;
        f->pass_mate = -1;
        f->best_opponent = -1;
        f->best_mate = -1;
    }
}

/* Roles, state variables, PNN posteriors and one action per field player. */
void mirosot_engine_decide(engine_t *e, const mirosot_frame_t *f, const mirosot_ball_t *b)
{
    const mirosot_tables_t *t = e->tables;
    q16_t s_all[MIROSOT_FIELD_PLAYERS * 6];
    q16_t post[MIROSOT_MAX_JOINT_TEAMMATES * 6];
    int32_t i, k, m = t->n_joint_teammates;
    int32_t need_pnn = mirosot_tables_has_q(t) && m > 0;
    mirosot_roles_update(&e->roles, f, b, e->fp.posture_w, e->hysteresis);
    mirosot_features_all(&e->fp, f, b, e->features);
    for (i = 0; i < MIROSOT_FIELD_PLAYERS; i++)
        for (k = 0; k < 6; k++) s_all[i * 6 + k] = e->features[i].s[k];
    if (need_pnn) { /* all four players' joint states in one pass over the samples */
        pnn_posteriors_team(t, s_all, &e->posteriors[0][0]);
    } else {
        for (i = 0; i < MIROSOT_FIELD_PLAYERS; i++)
            for (k = 0; k < 6; k++) e->posteriors[i][k] = 0;
    }
    for (i = 0; i < MIROSOT_FIELD_PLAYERS; i++) {
        int32_t n = 0, j;
        if (!e->features[i].valid) {
            e->actions[i + 1] = 0;
            continue;
        }
        /* the joint-action teammates: the other field players, increasing index */
        for (j = 0; j < MIROSOT_FIELD_PLAYERS && n < MIROSOT_MAX_JOINT_TEAMMATES; j++) {
            if (j == i) continue;
            for (k = 0; k < 6; k++) post[n * 6 + k] = e->posteriors[j][k];
            n++;
        }
        e->actions[i + 1] = mirosot_policy_decide(t, e->features[i].s, post, &e->scratch);
    }
    e->actions[0] = 0;
}

int32_t mirosot_engine_step(engine_t *e, const mirosot_frame_t *frame, mirosot_commands_t *out)
{
    mirosot_frame_t f;
    mirosot_ball_t b;
    mirosot_world_t w;
    q16_t wheels[MIROSOT_ROBOTS][2];
    int32_t i, gs;
    if (e == 0 || frame == 0 || out == 0 || e->tables == 0) return MIROSOT_ENGINE_ERR_NULL;
    mirosot_frame_sanitize(frame, &f);
    gs = f.game_state;
    mirosot_ballfilter_update(&e->ball_filter, f.ball_seen, f.ball_x, f.ball_y, f.frame,
                              e->filter_gain, e->frame_period);
    b.x = e->ball_filter.x; /* never seen since reset: the centre, at rest */
    b.y = e->ball_filter.y;
    b.vx = e->ball_filter.vx;
    b.vy = e->ball_filter.vy;
    if (gs != MIROSOT_GS_PLAY) {
        e->roles.decided = 0; /* play resumes with a fresh decision */
        for (i = 0; i < MIROSOT_ROBOTS; i++) e->actions[i] = 0;
    }
    if (gs == MIROSOT_GS_STOP) {
        for (i = 0; i < MIROSOT_ROBOTS; i++) {
            out->wheel[i][0] = out->wheel[i][1] = 0;
            e->prev_wheel[i][0] = e->prev_wheel[i][1] = 0;
        }
        e->last_state = gs;
        return MIROSOT_ENGINE_OK;
    }
    w.frame = &f;
    w.ball = &b;
    w.fp = &e->fp;
    w.sp = &e->sp;
    if (gs == MIROSOT_GS_PLAY) {
        if (mirosot_decision_due(&e->roles, f.frame, e->period)) mirosot_engine_decide(e, &f, &b);
        e->keeper_hold = mirosot_keeper_hold_update(e->keeper_hold, &w);
        if (e->keeper_hold >= q16_round_to_int(e->sp.v[MIROSOT_SKILL_KEEPER_HOLD_FRAMES]))
            mirosot_keeper_release_wheels(&w, wheels[0]); /* the 10 s holding rule */
        else
            mirosot_keeper_wheels(&w, wheels[0]);
        for (i = 1; i < MIROSOT_ROBOTS; i++) mirosot_skill_wheels(&w, i, e->actions[i], wheels[i]);
    } else {
        e->keeper_hold = 0; /* the referee restarts the holding clock too */
        for (i = 0; i < MIROSOT_ROBOTS; i++) mirosot_setplay_wheels(&w, gs, i, wheels[i]);
    }
    for (i = 0; i < MIROSOT_ROBOTS; i++) { /* stuck detector: may override with a recovery */
        const q16_t *v = e->sp.v;
        mirosot_stuck_apply(&e->stuck[i], &f.ours[i], e->prev_wheel[i],
                            q16_round_to_int(v[MIROSOT_SKILL_STUCK_FRAMES]), v[MIROSOT_SKILL_STUCK_MOVE],
                            q16_round_to_int(v[MIROSOT_SKILL_RECOVER_FRAMES]),
                            v[MIROSOT_SKILL_RECOVER_SPEED], wheels[i]);
    }
    for (i = 0; i < MIROSOT_ROBOTS; i++) {
        int32_t k;
        for (k = 0; k < 2; k++) {
            int32_t v = mirosot_motion_limit(wheels[i][k], e->prev_wheel[i][k], e->wheel_limit,
                                             e->accel_limit);
            out->wheel[i][k] = v;
            e->prev_wheel[i][k] = v;
        }
    }
    e->last_state = gs;
    return MIROSOT_ENGINE_OK;
}
