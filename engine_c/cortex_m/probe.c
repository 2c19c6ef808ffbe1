/* Stack painting and the SysTick instruction counter (probe.h). */
#include "probe.h"

#define PAINT 0xC5A5C5A5u
#define MARGIN 32u /* bytes below the painting point left unpainted (this leaf's own use) */

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

extern uint32_t __stack_bottom;

static uint32_t paint_sp;  /* stack pointer when painting (the caller's, less this leaf's frame) */
static uint32_t paint_top; /* address the paint reached up to (exclusive) */

static uint32_t stack_pointer(void)
{
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

__attribute__((noinline)) void probe_stack_paint(void)
{
    volatile uint32_t *p = &__stack_bottom;
    paint_sp = stack_pointer();
    paint_top = (paint_sp - MARGIN) & ~3u;
    while ((uint32_t)(uintptr_t)p < paint_top) *p++ = PAINT;
}

uint32_t probe_stack_used(void)
{
    const volatile uint32_t *p = &__stack_bottom;
    while ((uint32_t)(uintptr_t)p < paint_top && *p == PAINT) p++;
    if ((uint32_t)(uintptr_t)p >= paint_top) return MARGIN; /* at most the unpainted margin */
    return paint_sp - (uint32_t)(uintptr_t)p;
}

void probe_ticks_start(void)
{
    SYST_CSR = 0u;
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;      /* any write clears the count; it reloads on the next tick */
    SYST_CSR = 5u;      /* ENABLE | CLKSOURCE = core clock, no interrupt */
}

uint32_t probe_ticks_now(void) { return SYST_CVR & 0x00FFFFFFu; }

uint32_t probe_ticks_since(uint32_t then) { return (then - probe_ticks_now()) & 0x00FFFFFFu; }

void probe_cost_add(cost_t *c, uint32_t ticks, uint32_t stack)
{
    if (c == 0) return;
    if (stack > c->max_stack) c->max_stack = stack;
    if (ticks > c->max_ticks) c->max_ticks = ticks;
    c->total_ticks += ticks;
    c->calls++;
}
