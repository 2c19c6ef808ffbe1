/* The result sink (sink.h). */
#include "sink.h"

#include "crc32.h"
#include "semihost.h"

static void flush(sink_t *s)
{
    if (s->handle >= 0 && s->fill > 0u && sh_write(s->handle, s->buf, s->fill) != 0) s->failed = 1;
    s->fill = 0u;
}

int32_t sink_open(sink_t *s, const char *path)
{
    s->handle = path != 0 ? sh_open(path, 1) : -1;
    s->failed = 0;
    s->fill = 0u;
    sink_section(s);
    return (path != 0 && s->handle < 0) ? -1 : 0;
}

void sink_section(sink_t *s)
{
    s->crc = 0u;
    s->words = 0u;
}

void sink_word(sink_t *s, int32_t v)
{
    uint32_t u = (uint32_t)v;
    uint8_t b[4];
    uint32_t i;
    for (i = 0; i < 4u; i++) b[i] = (uint8_t)(u >> (8u * i));
    s->crc = mirosot_crc32_update(s->crc, b, 4u);
    s->words++;
    if (s->fill + 4u > sizeof s->buf) flush(s);
    for (i = 0; i < 4u; i++) s->buf[s->fill++] = b[i];
}

void sink_words(sink_t *s, const int32_t *v, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) sink_word(s, v[i]);
}

int32_t sink_close(sink_t *s)
{
    flush(s);
    if (s->handle >= 0 && sh_close(s->handle) != 0) s->failed = 1;
    s->handle = -1;
    return s->failed ? -1 : 0;
}
