/* The loader on the target: each team's tables and the damaged copies of
 * mutations.bin, one result word (the return code) each. */
#include <string.h>

#include "harness.h"
#include "mirosot.h"
#include "probe.h"
#include "vectors.h"

static uint8_t damaged[VEC_TEAM_BUFFER_BYTES + 8u];

static int32_t load(const uint8_t *bytes, uint32_t len, cost_t *cost)
{
    mirosot_tables_t t;
    uint32_t t0, dt, used;
    int32_t rc;
    probe_stack_paint();
    t0 = probe_ticks_now();
    rc = mirosot_tables_load(&t, bytes, len);
    dt = probe_ticks_since(t0);
    used = probe_stack_used();
    probe_cost_add(cost, dt, used);
    return rc;
}

void run_tables(sink_t *s, cost_t *load_cost)
{
    uint32_t team, len, m;
    const uint8_t *bytes;
    sink_section(s);
    for (team = 0; (bytes = harness_team(team, &len)) != 0; team++)
        sink_word(s, load(bytes, len, load_cost));
    for (m = 0; m < VEC_N_MUTATIONS; m++) {
        const uint8_t *rec = vec_mutations + 16u * m;
        uint32_t kind = mirosot_rd_u32le(rec + 4), a = mirosot_rd_u32le(rec + 8);
        uint32_t b = mirosot_rd_u32le(rec + 12);
        bytes = harness_team(mirosot_rd_u32le(rec), &len);
        if (bytes == 0 || kind > 2u || (kind != 0u && len > VEC_TEAM_BUFFER_BYTES) ||
            (kind == 0u && a > len) || (kind == 1u && a >= len) || (kind == 2u && b > 8u)) {
            sink_word(s, 1000); /* a malformed vector: never what the x86 loader returns */
            continue;
        }
        if (kind == 0u) {
            sink_word(s, load(bytes, a, 0));
            continue;
        }
        memcpy(damaged, bytes, len);
        if (kind == 1u) {
            damaged[a] ^= (uint8_t)b;
        } else {
            memset(damaged + len, 0, b);
            len += b;
        }
        sink_word(s, load(damaged, len, 0));
    }
}
