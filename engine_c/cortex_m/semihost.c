/* ARM semihosting through BKPT 0xAB (Thumb), the operation in r0 and the
 * argument block in r1, the result in r0 (ARM "Semihosting for AArch32 and
 * AArch64", version 2.0). */
#include "semihost.h"

#define SYS_OPEN 0x01
#define SYS_CLOSE 0x02
#define SYS_WRITE0 0x04
#define SYS_WRITE 0x05
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026

static int32_t call(int32_t op, const void *arg)
{
    register int32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static size_t length(const char *s)
{
    size_t n = 0;
    while (s[n] != '\0') n++;
    return n;
}

int32_t sh_open(const char *path, int32_t write)
{
    uint32_t block[3];
    block[0] = (uint32_t)(uintptr_t)path;
    block[1] = write ? 5u : 1u; /* "wb" : "rb" */
    block[2] = (uint32_t)length(path);
    return call(SYS_OPEN, block);
}

int32_t sh_write(int32_t handle, const void *data, size_t len)
{
    uint32_t block[3];
    block[0] = (uint32_t)handle;
    block[1] = (uint32_t)(uintptr_t)data;
    block[2] = (uint32_t)len;
    return call(SYS_WRITE, block);
}

int32_t sh_close(int32_t handle)
{
    uint32_t block[1];
    block[0] = (uint32_t)handle;
    return call(SYS_CLOSE, block);
}

void sh_puts(const char *s) { (void)call(SYS_WRITE0, s); }

void sh_exit(int32_t status)
{
    uint32_t block[2];
    block[0] = ADP_STOPPED_APPLICATION_EXIT;
    block[1] = (uint32_t)status;
    (void)call(SYS_EXIT_EXTENDED, block);
    for (;;) {
    }
}
