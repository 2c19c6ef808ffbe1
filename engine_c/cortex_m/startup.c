/* Reset and fault entry of the bare-metal test programs (ARMv7-M vector table):
 * copy .data, zero .bss, enable the FPU where the build uses one (Cortex-M4
 * hard-float ABI; the engine itself has no floating point), call main, and
 * report the exit status through semihosting. A fault prints its name and
 * ends the run with status 3. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t __data_load, __data_start, __data_end, __bss_start, __bss_end, __stack_top;
int main(void);
void reset_handler(void);

static void fault(const char *what)
{
    sh_puts(what);
    sh_exit(3);
}

static void nmi_handler(void) { fault("fault: NMI\n"); }
static void hard_fault_handler(void) { fault("fault: HardFault\n"); }
static void mem_manage_handler(void) { fault("fault: MemManage\n"); }
static void bus_fault_handler(void) { fault("fault: BusFault\n"); }
static void usage_fault_handler(void) { fault("fault: UsageFault\n"); }
static void other_handler(void) { fault("fault: unexpected exception\n"); }

typedef void (*handler_t)(void);

__attribute__((section(".vectors"), used)) static const handler_t vector_table[16] = {
    (handler_t)(uintptr_t)&__stack_top,
    reset_handler,
    nmi_handler,
    hard_fault_handler,
    mem_manage_handler,
    bus_fault_handler,
    usage_fault_handler,
    other_handler, other_handler, other_handler, other_handler,
    other_handler, /* SVCall */
    other_handler, other_handler,
    other_handler, /* PendSV */
    other_handler, /* SysTick: polled, its interrupt stays off */
};

void reset_handler(void)
{
    uint32_t *src = &__data_load;
    uint32_t *dst;
    for (dst = &__data_start; dst < &__data_end;) *dst++ = *src++;
    for (dst = &__bss_start; dst < &__bss_end;) *dst++ = 0u;
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11 */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    sh_exit(main());
}
