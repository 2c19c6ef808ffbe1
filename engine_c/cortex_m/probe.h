/* Measurements on the target: the stack high-water mark of a call (paint the
 * free stack, call, find the deepest word changed) and its instruction count
 * (SysTick on the core clock; under QEMU -icount shift=0 the virtual clock
 * advances 1 ns per executed instruction, and the MPS2 core clock is 25 MHz,
 * so one SysTick tick is 40 instructions). */
#ifndef PROBE_H
#define PROBE_H

#include <stdint.h>

#define PROBE_INSNS_PER_TICK 40u

/* The costs of a run of calls. */
typedef struct {
    uint32_t calls;
    uint32_t max_stack;      /* bytes below the caller */
    uint32_t max_ticks;      /* SysTick ticks of the longest call */
    uint64_t total_ticks;
} cost_t;

/* Count one call of ticks SysTick ticks and stack bytes; c may be NULL. */
void probe_cost_add(cost_t *c, uint32_t ticks, uint32_t stack);

/* Paint the free stack below the caller's frame. */
void probe_stack_paint(void);
/* Bytes of stack used below the caller's stack pointer since the last paint
 * (a call from the same function as the paint measures that call's depth). */
uint32_t probe_stack_used(void);

/* Start SysTick free-running from 0xFFFFFF on the core clock. */
void probe_ticks_start(void);
/* The current SysTick count (counts down, 24 bits). */
uint32_t probe_ticks_now(void);
/* Ticks elapsed from an earlier probe_ticks_now (one wrap at most). */
uint32_t probe_ticks_since(uint32_t then);

#endif
