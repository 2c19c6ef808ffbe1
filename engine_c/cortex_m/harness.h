/* The Cortex-M test program's parts: the compiled-in vectors (vectors.S) and
 * the three runs, each writing its results to the sink (one section each). */
#ifndef HARNESS_H
#define HARNESS_H

#include <stdint.h>

#include "probe.h"
#include "sink.h"

extern const uint8_t vec_team0[], vec_team0_end[], vec_team1[], vec_team1_end[];
extern const uint8_t vec_team2[], vec_team2_end[], vec_team3[], vec_team3_end[];
extern const uint8_t vec_frames[], vec_frames_end[];
extern const uint8_t vec_mutations[], vec_mutations_end[];
extern const uint8_t vec_radio[], vec_radio_end[];

/* Team tables by index (vectors.h VEC_TEAM_NAMES), NULL past the last. */
const uint8_t *harness_team(uint32_t team, uint32_t *len);

/* Each run writes one section; cost (may be NULL) gathers the per-call measurements,
 * and per_call (may be NULL) receives each call's ticks and stack words in turn. */
void run_tables(sink_t *s, cost_t *load_cost);
int32_t run_engine(sink_t *s, uint32_t team, cost_t *cost, sink_t *per_call);
void run_radio(sink_t *s, cost_t *cost);

#endif
