/* The engine on the target: one team's tables, every frame of frames.bin from
 * reset, and after each step the record of make_vectors.py's record_step
 * (commands, actions, roles, features, posteriors, ball filter, stuck
 * detectors, the last inference's sums: 131 words). */
#include "harness.h"
#include "mirosot.h"
#include "probe.h"
#include "vectors.h"

static mirosot_tables_t tables; /* the caller owns every byte: here, static RAM */
static engine_t engine;

static void record_step(sink_t *s, const engine_t *e, const mirosot_commands_t *cmd, int32_t rc)
{
    int32_t i, k;
    const fis_result_t *fis = &e->scratch.fis;
    sink_word(s, rc);
    for (i = 0; i < 5; i++) sink_words(s, cmd->wheel[i], 2u);
    sink_words(s, e->actions, 5u);
    sink_word(s, e->roles.active);
    sink_word(s, e->roles.decided);
    sink_word(s, (int32_t)e->roles.last_decision);
    sink_word(s, e->keeper_hold);
    sink_word(s, e->last_state);
    for (i = 0; i < 4; i++) {
        const mirosot_features_t *f = &e->features[i];
        sink_word(s, f->valid);
        sink_words(s, f->s, 6u);
        sink_word(s, f->ofi_goal);
        sink_word(s, f->ofi_pass);
        sink_word(s, f->pass_mate);
        sink_word(s, f->best_opponent);
        sink_word(s, f->best_mate);
    }
    for (i = 0; i < 4; i++) sink_words(s, e->posteriors[i], 6u);
    sink_word(s, e->ball_filter.valid);
    sink_word(s, e->ball_filter.x);
    sink_word(s, e->ball_filter.y);
    sink_word(s, e->ball_filter.vx);
    sink_word(s, e->ball_filter.vy);
    sink_word(s, (int32_t)e->ball_filter.frame);
    sink_word(s, e->ball_filter.has_velocity);
    for (k = 0; k < 5; k++) {
        const mirosot_stuck_t *st = &e->stuck[k];
        sink_word(s, st->ax);
        sink_word(s, st->ay);
        sink_word(s, st->still);
        sink_word(s, st->recover);
        sink_word(s, st->dir);
    }
    sink_word(s, (int32_t)(uint32_t)((uint64_t)fis->sum & 0xFFFFFFFFu));
    sink_word(s, (int32_t)(uint32_t)((uint64_t)fis->sum >> 32));
    sink_word(s, fis->winner);
    sink_word(s, fis->fallback);
    sink_word(s, e->scratch.n_fired);
    sink_word(s, e->scratch.n_evaluated);
}

int32_t run_engine(sink_t *s, uint32_t team, cost_t *cost, sink_t *per_call)
{
    const mirosot_frame_t *frames = (const mirosot_frame_t *)(const void *)vec_frames;
    mirosot_commands_t cmd;
    uint32_t len, n;
    const uint8_t *bytes = harness_team(team, &len);
    int32_t rc;
    sink_section(s);
    if (bytes == 0) return -1;
    rc = mirosot_tables_load(&tables, bytes, len);
    if (rc != MIROSOT_TABLES_OK) return rc;
    if (mirosot_engine_init(&engine, &tables) != MIROSOT_ENGINE_OK) return -100;
    for (n = 0; n < VEC_N_FRAMES; n++) {
        uint32_t t0, dt, used;
        probe_stack_paint();
        t0 = probe_ticks_now();
        rc = mirosot_engine_step(&engine, &frames[n], &cmd);
        dt = probe_ticks_since(t0);
        used = probe_stack_used();
        probe_cost_add(cost, dt, used);
        if (per_call != 0) {
            sink_word(per_call, (int32_t)dt);
            sink_word(per_call, (int32_t)used);
        }
        record_step(s, &engine, &cmd, rc);
    }
    return 0;
}
