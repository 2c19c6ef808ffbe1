/* Decimal and hexadecimal output through semihosting (print.h). */
#include "print.h"

#include "semihost.h"

void print_str(const char *s) { sh_puts(s); }

void print_u32(uint32_t v)
{
    char buf[11];
    int i = 10;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u);
    sh_puts(&buf[i]);
}

void print_i32(int32_t v)
{
    if (v < 0) {
        sh_puts("-");
        print_u32(0u - (uint32_t)v);
    } else {
        print_u32((uint32_t)v);
    }
}

void print_hex(uint32_t v)
{
    static const char digits[] = "0123456789abcdef";
    char buf[11];
    int i;
    buf[0] = '0';
    buf[1] = 'x';
    for (i = 0; i < 8; i++) buf[2 + i] = digits[(v >> (28 - 4 * i)) & 0xFu];
    buf[10] = '\0';
    sh_puts(buf);
}
