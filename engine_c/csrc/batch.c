/* Batch entry points; see batch.h. */
#include "batch.h"

#include "fis.h"
#include "keeper.h"
#include "setplay.h"

/* One world of the batch as a sanitised frame and a ball estimate. */
static void load_world(int32_t i, const int32_t *ball, const int32_t *ball_v, const int32_t *ours,
                       const int32_t *theirs, int32_t game_state, mirosot_frame_t *f,
                       mirosot_ball_t *b)
{
    mirosot_frame_t raw;
    const int32_t *bw = ball + 3 * (int64_t)i, *o = ours + 20 * (int64_t)i,
                  *th = theirs + 20 * (int64_t)i;
    int32_t r;
    raw.ball_seen = bw[0];
    raw.ball_x = bw[1];
    raw.ball_y = bw[2];
    for (r = 0; r < MIROSOT_ROBOTS; r++) {
        raw.ours[r].seen = o[4 * r];
        raw.ours[r].x = o[4 * r + 1];
        raw.ours[r].y = o[4 * r + 2];
        raw.ours[r].theta = o[4 * r + 3];
        raw.theirs[r].seen = th[4 * r];
        raw.theirs[r].x = th[4 * r + 1];
        raw.theirs[r].y = th[4 * r + 2];
        raw.theirs[r].theta = th[4 * r + 3];
    }
    raw.game_state = game_state;
    raw.frame = 0;
    mirosot_frame_sanitize(&raw, f);
    b->x = f->ball_x; /* 0 when unseen */
    b->y = f->ball_y;
    b->vx = f->ball_seen ? q16_clamp(ball_v[2 * (int64_t)i], -MIROSOT_BALL_SPEED_LIMIT,
                                     MIROSOT_BALL_SPEED_LIMIT) : 0;
    b->vy = f->ball_seen ? q16_clamp(ball_v[2 * (int64_t)i + 1], -MIROSOT_BALL_SPEED_LIMIT,
                                     MIROSOT_BALL_SPEED_LIMIT) : 0;
}

int32_t mirosot_batch_features(const engine_t *e, int32_t n, const int32_t *ball,
                               const int32_t *ball_v, const int32_t *ours, const int32_t *theirs,
                               q16_t *s)
{
    int32_t i, p, k;
    if (e == 0 || n < 0 || ball == 0 || ball_v == 0 || ours == 0 || theirs == 0 || s == 0)
        return -1;
    for (i = 0; i < n; i++) {
        mirosot_frame_t f;
        mirosot_ball_t b;
        mirosot_features_t feat[MIROSOT_FIELD_PLAYERS];
        load_world(i, ball, ball_v, ours, theirs, MIROSOT_GS_PLAY, &f, &b);
        mirosot_features_all(&e->fp, &f, &b, feat);
        for (p = 0; p < MIROSOT_FIELD_PLAYERS; p++)
            for (k = 0; k < 6; k++) s[((int64_t)i * 4 + p) * 6 + k] = feat[p].s[k];
    }
    return 0;
}

int32_t mirosot_batch_rule_strengths(const engine_t *e, int32_t n, const q16_t *s,
                                     q30_t *alpha_bar)
{
    if (e == 0 || e->tables == 0 || n < 0 || s == 0 || alpha_bar == 0) return -1;
    return fis_batch(e->tables, s, n, e->tables->params[MIROSOT_PARAM_RULE_PRUNE], alpha_bar, 0);
}

/* The stuck state of one robot in the caller's array: ax, ay, still, recover, dir. */
static void stuck_load(const int32_t *row, mirosot_stuck_t *s)
{
    s->ax = row[0];
    s->ay = row[1];
    s->still = row[2];
    s->recover = row[3];
    s->dir = row[4];
}

static void stuck_store(const mirosot_stuck_t *s, int32_t *row)
{
    row[0] = s->ax;
    row[1] = s->ay;
    row[2] = s->still;
    row[3] = s->recover;
    row[4] = s->dir;
}

int32_t mirosot_batch_skill_commands(const engine_t *e, int32_t n, const int32_t *ball,
                                     const int32_t *ball_v, const int32_t *ours,
                                     const int32_t *theirs, const int32_t *actions,
                                     const int32_t *game_state, const int32_t *prev,
                                     int32_t *wheels)
{
    return mirosot_batch_skill_commands_stuck(e, n, ball, ball_v, ours, theirs, actions,
                                              game_state, prev, 0, wheels);
}

int32_t mirosot_batch_skill_commands_stuck(const engine_t *e, int32_t n, const int32_t *ball,
                                           const int32_t *ball_v, const int32_t *ours,
                                           const int32_t *theirs, const int32_t *actions,
                                           const int32_t *game_state, const int32_t *prev,
                                           int32_t *stuck, int32_t *wheels)
{
    static const int32_t no_push[2] = {0, 0};
    int32_t i, r, k;
    if (e == 0 || n < 0 || ball == 0 || ball_v == 0 || ours == 0 || theirs == 0 || actions == 0
        || wheels == 0)
        return -1;
    for (i = 0; i < n; i++) {
        mirosot_frame_t f;
        mirosot_ball_t b;
        mirosot_world_t w;
        q16_t q[MIROSOT_ROBOTS][2];
        load_world(i, ball, ball_v, ours, theirs, game_state ? game_state[i] : MIROSOT_GS_PLAY,
                   &f, &b);
        w.frame = &f;
        w.ball = &b;
        w.fp = &e->fp;
        w.sp = &e->sp;
        for (r = 0; r < MIROSOT_ROBOTS; r++) {
            q[r][0] = 0;
            q[r][1] = 0;
            if (f.game_state == MIROSOT_GS_STOP) continue;
            if (f.game_state != MIROSOT_GS_PLAY) mirosot_setplay_wheels(&w, f.game_state, r, q[r]);
            else if (r == 0) mirosot_keeper_wheels(&w, q[0]);
            else mirosot_skill_wheels(&w, r, actions[(int64_t)i * 5 + r], q[r]);
        }
        /* the single-step engine's stuck detector, its state in the caller's array
         * (play and set plays; stop leaves it as it is, as the step does) */
        for (r = 0; stuck && f.game_state != MIROSOT_GS_STOP && r < MIROSOT_ROBOTS; r++) {
            const q16_t *v = e->sp.v;
            int32_t *row = stuck + ((int64_t)i * 5 + r) * 5;
            mirosot_stuck_t st;
            stuck_load(row, &st);
            mirosot_stuck_apply(&st, &f.ours[r], prev ? prev + ((int64_t)i * 5 + r) * 2 : no_push,
                                q16_round_to_int(v[MIROSOT_SKILL_STUCK_FRAMES]),
                                v[MIROSOT_SKILL_STUCK_MOVE],
                                q16_round_to_int(v[MIROSOT_SKILL_RECOVER_FRAMES]),
                                v[MIROSOT_SKILL_RECOVER_SPEED], q[r]);
            stuck_store(&st, row);
        }
        for (r = 0; r < MIROSOT_ROBOTS; r++) {
            for (k = 0; k < 2; k++) {
                int64_t idx = ((int64_t)i * 5 + r) * 2 + k;
                int32_t before = prev ? prev[idx] : 0;
                int32_t accel = prev ? e->accel_limit : e->wheel_limit; /* from 0: any command */
                int32_t v = mirosot_motion_limit(q[r][k], before, e->wheel_limit, accel);
                if (f.game_state == MIROSOT_GS_STOP) v = 0; /* stop: zero at once */
                wheels[idx] = v;
            }
        }
    }
    return 0;
}
