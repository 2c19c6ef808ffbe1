/* The smallest robot firmware loop around the radio decoder: bytes from the
 * UART data register, motor set-points out, the watchdog ticked every
 * millisecond. Linked with --gc-sections; `size` minus the baseline is the
 * decoder's flash and RAM. Built, never run. */
#include <stdint.h>

#include "radio_decoder.h"

volatile uint32_t footprint_uart;   /* a UART data register: bit 8 = byte ready */
volatile uint32_t footprint_ms;     /* a millisecond timer flag */
volatile int32_t footprint_motor[2];

int main(void)
{
    radio_robot_t r;
    if (radio_robot_init(&r, 1u, 100u) != 0) return 1;
    for (;;) {
        uint32_t u = footprint_uart;
        if (u & 0x100u) (void)radio_robot_rx_byte(&r, (uint8_t)u);
        if (footprint_ms) {
            footprint_ms = 0u;
            radio_robot_tick(&r, 1u);
        }
        footprint_motor[0] = r.left;
        footprint_motor[1] = r.right;
    }
}
