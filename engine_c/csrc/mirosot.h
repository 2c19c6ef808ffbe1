/* The single public header of the MiroSot engine for C programs.
 *
 * Link with libmirosot.a (make -C engine_c). Add the header directory with
 * -iquote, not -I: csrc/features.h would shadow the C library's <features.h>.
 * The caller owns every byte:
 *   mirosot_tables_t t;  engine_t e;  (static or on the stack; engine_t is ~25 kB)
 *   mirosot_tables_load(&t, bytes, len);   keep `bytes` alive while t is used
 *   mirosot_engine_init(&e, &t);
 *   per vision frame: mirosot_engine_step(&e, &frame, &commands);
 * Units: mm, rad (Q16.16, q16_t) in; mm/s (int32) out. docs/engine.md has the pipeline.
 */
#ifndef MIROSOT_H
#define MIROSOT_H

#include "fixed.h"
#include "tables.h"
#include "frame.h"
#include "engine.h"
#include "batch.h"

#endif
