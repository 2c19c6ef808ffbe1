/* Where the test program's results go: every result is a 32-bit word, fed into
 * the CRC-32 of its section (compared on the target with the x86 engine's) and
 * written little-endian to a host file through semihosting (compared word by
 * word on the host, which names the first difference). */
#ifndef SINK_H
#define SINK_H

#include <stdint.h>

typedef struct {
    int32_t handle;      /* host file, -1 when none */
    int32_t failed;      /* a write failed */
    uint32_t crc;        /* CRC-32 of the current section's words */
    uint32_t words;      /* words in the current section */
    uint32_t fill;
    uint8_t buf[2048];
} sink_t;

/* path NULL: CRCs only. Returns 0, or -1 when the file could not be opened. */
int32_t sink_open(sink_t *s, const char *path);
void sink_section(sink_t *s);
void sink_word(sink_t *s, int32_t v);
void sink_words(sink_t *s, const int32_t *v, uint32_t n);
/* Flush and close; returns 0 when every write succeeded. */
int32_t sink_close(sink_t *s);

#endif
