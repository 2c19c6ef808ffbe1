/* The robot-side radio decoder on the target: each stream of radio.bin into a
 * fresh radio_robot_t, one 8-word event per byte that ended a frame, per
 * watchdog tick and per stream end (make_vectors.py's radio_results). */
#include "crc32.h"
#include "tables.h"
#include "harness.h"
#include "probe.h"
#include "radio_decoder.h"
#include "vectors.h"

static void event(sink_t *s, uint32_t stream, int32_t at, int32_t kind, int32_t a,
                  const radio_robot_t *r, int32_t last)
{
    sink_word(s, (int32_t)stream);
    sink_word(s, at);
    sink_word(s, kind);
    sink_word(s, a);
    sink_word(s, r->left);
    sink_word(s, r->right);
    sink_word(s, r->timed_out);
    sink_word(s, last);
}

static uint32_t wheels_crc(const radio_packet_t *p)
{
    uint8_t b[2 * RADIO_WHEELS];
    uint32_t i;
    for (i = 0; i < RADIO_WHEELS; i++) {
        uint16_t u = (uint16_t)p->wheels[i];
        b[2 * i] = (uint8_t)u;
        b[2 * i + 1] = (uint8_t)(u >> 8);
    }
    return mirosot_crc32(b, sizeof b);
}

void run_radio(sink_t *s, cost_t *cost)
{
    const uint8_t *p = vec_radio;
    uint32_t n;
    sink_section(s);
    for (n = 0; n < VEC_N_STREAMS && p + 20 <= vec_radio_end; n++) {
        radio_robot_t r;
        uint32_t robot = mirosot_rd_u32le(p), timeout = mirosot_rd_u32le(p + 4);
        uint32_t every = mirosot_rd_u32le(p + 8), tick_ms = mirosot_rd_u32le(p + 12);
        uint32_t len = mirosot_rd_u32le(p + 16), i;
        const uint8_t *data = p + 20;
        int32_t rc = radio_robot_init(&r, (uint8_t)robot, timeout);
        event(s, n, -1, 3, rc, &r, 0);
        for (i = 0; i < len; i++) {
            uint32_t t0, dt, used = 0u;
            const int32_t paint = n < 8u; /* the stack of every byte of the first streams */
            if (paint) probe_stack_paint();
            t0 = probe_ticks_now();
            rc = radio_robot_rx_byte(&r, data[i]);
            dt = probe_ticks_since(t0);
            if (paint) used = probe_stack_used();
            probe_cost_add(cost, dt, used);
            if (rc != RADIO_NONE)
                event(s, n, (int32_t)i, 0, rc, &r, (int32_t)r.dec.last.seq << 8 | r.dec.last.flags);
            if (every != 0u && (i + 1u) % every == 0u) {
                radio_robot_tick(&r, tick_ms);
                event(s, n, (int32_t)i, 1, (int32_t)r.ms_since_valid, &r, 0);
            }
        }
        sink_word(s, (int32_t)n);
        sink_word(s, (int32_t)len);
        sink_word(s, 2);
        sink_word(s, (int32_t)r.dec.packets_ok);
        sink_word(s, (int32_t)r.dec.frames_bad);
        sink_word(s, (int32_t)r.ms_since_valid);
        sink_word(s, (int32_t)wheels_crc(&r.dec.last));
        sink_word(s, r.dec.len);
        p = data + ((len + 3u) & ~3u);
    }
}
