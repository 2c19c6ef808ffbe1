/* CRC-32/ISO-HDLC (the zlib/PNG CRC): reflected polynomial 0xEDB88320,
 * init 0xFFFFFFFF, final xor 0xFFFFFFFF; check value of "123456789" is
 * 0xCBF43926. Used for the table checksum. */
#ifndef MIROSOT_CRC32_H
#define MIROSOT_CRC32_H

#include <stddef.h>
#include <stdint.h>

/* cdef-begin */
#define MIROSOT_CRC32_CHECK 3421780262 /* 0xCBF43926 */
/* Continue a CRC: start with crc = 0; returns the CRC of everything fed so far. */
uint32_t mirosot_crc32_update(uint32_t crc, const uint8_t *data, size_t len);
uint32_t mirosot_crc32(const uint8_t *data, size_t len);
/* cdef-end */

#endif
