/* The smallest firmware that plays: load the tables, init, step on the frame
 * the vision link left in RAM, hand the commands to the radio. Linked with
 * --gc-sections against the engine only, so `size` of this program minus the
 * baseline (startup.c and an empty main) is the engine's own flash and RAM;
 * the table blob (footprint_table) is its own symbol, measured apart. Built,
 * never run. */
#include <stdint.h>

#include "mirosot.h"

extern const uint8_t footprint_table[];
extern const uint32_t footprint_table_len;

static mirosot_tables_t tables;
static engine_t engine;
volatile mirosot_frame_t footprint_frame;  /* where vision writes */
volatile mirosot_commands_t footprint_out; /* where the radio reads */

int main(void)
{
    mirosot_frame_t f;
    mirosot_commands_t cmd;
    uint32_t i;
    if (mirosot_tables_load(&tables, footprint_table, footprint_table_len) != MIROSOT_TABLES_OK)
        return 1;
    if (mirosot_engine_init(&engine, &tables) != MIROSOT_ENGINE_OK) return 1;
    for (;;) {
        const volatile int32_t *src = (const volatile int32_t *)&footprint_frame;
        int32_t *dst = (int32_t *)&f;
        volatile int32_t *out = (volatile int32_t *)&footprint_out;
        for (i = 0; i < sizeof f / 4u; i++) dst[i] = src[i];
        (void)mirosot_engine_step(&engine, &f, &cmd);
        for (i = 0; i < sizeof cmd / 4u; i++) out[i] = ((const int32_t *)&cmd)[i];
    }
}
