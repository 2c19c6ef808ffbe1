/* A stand-in table blob for footprint.c (the real tables are measured by their
 * byte counts: docs/tables.md); 4 bytes so that the symbol exists. */
#include <stdint.h>

const uint8_t footprint_table[4] = {0u, 0u, 0u, 0u};
const uint32_t footprint_table_len = 4u;
