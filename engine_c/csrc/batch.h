/* Batch entry points for the trainer: B independent worlds per call, all
 * arrays caller-owned, row-major, int32 Q16 unless said otherwise:
 *   ball[B][3]       seen (0/1, plain int), x, y (mm)
 *   ball_v[B][2]     the ball velocity (mm/s) - the trainer knows it, so no filter
 *   ours[B][5][4], theirs[B][5][4]   seen (0/1, plain int), x, y (mm), theta (rad)
 * The worlds are stateless: an unseen ball is taken at the centre, at rest.
 * Every function returns 0, or -1 for n < 0 or a NULL required pointer.
 */
#ifndef MIROSOT_BATCH_H
#define MIROSOT_BATCH_H

#include <stdint.h>

#include "engine.h"
#include "fixed.h"

/* cdef-begin */
/* s[B][4][6]: s1..s6 of robots 1..4 (0 for an unseen robot). */
int32_t mirosot_batch_features(const engine_t *e, int32_t n, const int32_t *ball,
                               const int32_t *ball_v, const int32_t *ours, const int32_t *theirs,
                               q16_t *s);
/* alpha_bar[B * 4][729] (Q1.30) of states s[B * 4][6], pruned at the table threshold. */
int32_t mirosot_batch_rule_strengths(const engine_t *e, int32_t n, const q16_t *s,
                                     q30_t *alpha_bar);
/* wheels[B][5][2] (int mm/s) from actions[B][5] (robot 0 ignored: the keeper),
 * game_state[B] (NULL = play; stop -> 0, a referee situation -> its placement),
 * prev[B][5][2] (NULL = no acceleration limit; may equal wheels). */
int32_t mirosot_batch_skill_commands(const engine_t *e, int32_t n, const int32_t *ball,
                                     const int32_t *ball_v, const int32_t *ours,
                                     const int32_t *theirs, const int32_t *actions,
                                     const int32_t *game_state, const int32_t *prev,
                                     int32_t *wheels);
/* The same with the single-step engine's stuck detector (motion.h) when stuck is not
 * NULL: stuck[B][5][5] is its caller-owned state per robot (anchor x, y in Q16 mm,
 * still, recover, dir; all zeros = a fresh detector), read and updated in place, so
 * a rollout keeps it from call to call like engine_t.stuck. It counts the pushing
 * from prev (NULL: no push, never stuck), as the step counts its previous command;
 * a stop frame leaves it unchanged. */
int32_t mirosot_batch_skill_commands_stuck(const engine_t *e, int32_t n, const int32_t *ball,
                                           const int32_t *ball_v, const int32_t *ours,
                                           const int32_t *theirs, const int32_t *actions,
                                           const int32_t *game_state, const int32_t *prev,
                                           int32_t *stuck, int32_t *wheels);
/* cdef-end */

#endif
