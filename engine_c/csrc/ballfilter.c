/* Ball velocity filter (see ballfilter.h for the model). */
#include "ballfilter.h"

void mirosot_ballfilter_reset(mirosot_ballfilter_t *bf)
{
    bf->valid = 0;
    bf->x = 0;
    bf->y = 0;
    bf->vx = 0;
    bf->vy = 0;
    bf->frame = 0;
    bf->has_velocity = 0;
}

static q16_t clamp_speed(q16_t v)
{
    return q16_clamp(v, -MIROSOT_BALL_SPEED_LIMIT, MIROSOT_BALL_SPEED_LIMIT);
}

/* One filter step toward the measured velocity: v + g * (m - v). */
static q16_t filter_step(q16_t v, q16_t measured, q16_t gain)
{
    return clamp_speed(q16_add(v, q16_mul(gain, q16_sub(clamp_speed(measured), v))));
}

void mirosot_ballfilter_update(mirosot_ballfilter_t *bf, int32_t seen, q16_t x, q16_t y,
                               uint32_t frame, q16_t gain, q16_t period_s)
{
    uint32_t gap = frame - bf->frame; /* unsigned: a backward jump becomes huge */
    if (!seen) {
        if (bf->valid && gap > MIROSOT_BALL_MAX_GAP) {
            bf->vx = 0; /* too long unseen: the old velocity no longer says anything */
            bf->vy = 0;
            bf->has_velocity = 0;
        }
        return;
    }
    gain = q16_clamp(gain, 0, Q16_ONE);
    if (bf->valid && gap >= 1 && gap <= MIROSOT_BALL_MAX_GAP && period_s > 0) {
        q16_t dt = q16_mul(q16_from_int((int32_t)gap), period_s);
        q16_t mx = q16_div(q16_sub(x, bf->x), dt);
        q16_t my = q16_div(q16_sub(y, bf->y), dt);
        if (bf->has_velocity) {
            bf->vx = filter_step(bf->vx, mx, gain);
            bf->vy = filter_step(bf->vy, my, gain);
        } else {
            bf->vx = clamp_speed(mx); /* the first difference seeds the filter */
            bf->vy = clamp_speed(my);
            bf->has_velocity = 1;
        }
    } else if (!bf->valid || gap != 0) {
        bf->vx = 0; /* first sighting, long gap or counter jump: restart */
        bf->vy = 0;
        bf->has_velocity = 0;
    }
    /* gap == 0 (the same frame again) only refreshes the position */
    bf->valid = 1;
    bf->x = x;
    bf->y = y;
    bf->frame = frame;
}
