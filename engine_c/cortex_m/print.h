/* Text on the host's stdout without printf (newlib's printf would link its
 * floating-point formatting: soft-float calls in the map). */
#ifndef PRINT_H
#define PRINT_H

#include <stdint.h>

void print_str(const char *s);
void print_u32(uint32_t v);
void print_i32(int32_t v);
void print_hex(uint32_t v); /* 0x%08x */

#endif
