/* ARM semihosting (the debug-host calls QEMU answers with -semihosting-config
 * enable=on,target=native): the test program's only I/O. Target-side code,
 * outside the engine core. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

#include <stddef.h>
#include <stdint.h>

/* Open a host file ("w" binary when write is 1, else "r" binary); -1 on failure. */
int32_t sh_open(const char *path, int32_t write);
/* Write len bytes; returns 0 when all were written. */
int32_t sh_write(int32_t handle, const void *data, size_t len);
int32_t sh_close(int32_t handle);
/* A NUL-terminated string on the host's stdout. */
void sh_puts(const char *s);
/* End the emulation with this exit status (0 = success). */
void sh_exit(int32_t status) __attribute__((noreturn));

#endif
