/* Fixed-point primitives of the engine: Q15.16 (q16_t) and Q1.30 (q30_t).
 *
 * Every function names its format. Rounding is "half away from zero" unless
 * the function says otherwise; every result saturates to the int32 range
 * instead of wrapping. Error bounds against float are in docs/fixed-point.md
 * and are asserted by tests/test_engine_fixed.py.
 */
#ifndef MIROSOT_FIXED_H
#define MIROSOT_FIXED_H

#include <stdint.h>

#define Q16_MIN INT32_MIN

/* cdef-begin */
typedef int32_t q16_t; /* Q15.16: value = raw / 65536 */
typedef int32_t q30_t; /* Q1.30: value = raw / 2^30, used for rule strengths in [0, 1] */

#define Q16_ONE 65536
#define Q16_HALF 32768
#define Q16_MAX 2147483647
#define Q30_ONE 1073741824
#define Q16_PI 205887      /* round(pi * 2^16) */
#define Q16_HALF_PI 102944 /* round(pi / 2 * 2^16) */
#define Q16_TWO_PI 411774  /* exactly 2 * Q16_PI, so that (-Q16_PI, Q16_PI] holds 2*Q16_PI codes */
#define Q16_EXP_NEG_ZERO_FROM 772243 /* q16_exp_neg(x) == 0 exactly for x >= this (11.78) */

q16_t q16_sat(int64_t x);                     /* clamp to [INT32_MIN, INT32_MAX] */
q16_t q16_add(q16_t a, q16_t b);              /* saturating a + b */
q16_t q16_sub(q16_t a, q16_t b);              /* saturating a - b */
q16_t q16_neg(q16_t a);                       /* -a; -INT32_MIN -> INT32_MAX */
q16_t q16_abs(q16_t a);                       /* |a|; |INT32_MIN| -> INT32_MAX */
q16_t q16_clamp(q16_t x, q16_t lo, q16_t hi); /* lo <= hi expected; returns lo when x < lo */
q16_t q16_from_int(int32_t n);                /* n << 16, saturating */
int32_t q16_round_to_int(q16_t a);            /* nearest integer, half away from zero */
q16_t q16_mul(q16_t a, q16_t b);              /* a * b, half away from zero, saturating */
q16_t q16_div(q16_t a, q16_t b);              /* a / b; b == 0 -> sign(a) * max; 0/0 -> 0 */
q16_t q16_recip(q16_t a);                     /* 1 / a, as q16_div(Q16_ONE, a) */
q16_t q16_exp_neg(q16_t x);                   /* exp(-x); x <= 0 -> Q16_ONE */
uint64_t u64_isqrt(uint64_t x);               /* floor(sqrt(x)), exact */
q16_t q16_sqrt(q16_t x);                      /* sqrt(x) rounded to nearest; x <= 0 -> 0 */
q16_t q16_hypot(q16_t dx, q16_t dy);          /* sqrt(dx^2 + dy^2), nearest, saturating */
q16_t q16_atan2(q16_t y, q16_t x);            /* in (-Q16_PI, Q16_PI]; atan2(0, 0) = 0 */
q16_t q16_wrap_angle(q16_t a);                /* to (-Q16_PI, Q16_PI] modulo Q16_TWO_PI */
q16_t q16_sin(q16_t a);                       /* sin(a), any a (wrapped first) */
q16_t q16_cos(q16_t a);                       /* cos(a), any a (wrapped first) */
q30_t q30_mul_q16(q30_t a, q16_t b);          /* Q30 * Q16 -> Q30, half away from zero, saturating */
/* cdef-end */

/* The arithmetic of the hottest primitives, written once here as static inline
 * functions: every file of the engine calls them inline through the macros below
 * (a call across files cost more than the addition it made), and fixed.c gives
 * each its external definition (for cffi and other programs) by calling the same
 * inline function. Not on a Cortex-M: there a call is cheap and inlining every call
 * site grew the engine's flash from 24 to 38 KB (-O2), which a small instruction
 * cache in front of slow flash pays for. */
static inline q16_t mirosot_inline_sat(int64_t x)
{
    return x > INT32_MAX ? INT32_MAX : (x < INT32_MIN ? INT32_MIN : (q16_t)x);
}

/* v / 2^s rounded half away from zero; |v| < 2^62 in every use. */
static inline int64_t mirosot_inline_rshift_round(int64_t v, int s)
{
    const int64_t half = INT64_C(1) << (s - 1);
    return v >= 0 ? (v + half) >> s : -((-v + half) >> s);
}

static inline q16_t mirosot_inline_add(q16_t a, q16_t b) { return mirosot_inline_sat((int64_t)a + b); }
static inline q16_t mirosot_inline_sub(q16_t a, q16_t b) { return mirosot_inline_sat((int64_t)a - b); }
static inline q16_t mirosot_inline_neg(q16_t a) { return mirosot_inline_sat(-(int64_t)a); }
static inline q16_t mirosot_inline_abs(q16_t a) { return a < 0 ? mirosot_inline_neg(a) : a; }

static inline q16_t mirosot_inline_clamp(q16_t x, q16_t lo, q16_t hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static inline q16_t mirosot_inline_mul(q16_t a, q16_t b)
{
    return mirosot_inline_sat(mirosot_inline_rshift_round((int64_t)a * b, 16));
}

#if !defined(MIROSOT_FIXED_C) && !(defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M')
#define q16_sat(x) mirosot_inline_sat(x)
#define q16_add(a, b) mirosot_inline_add((a), (b))
#define q16_sub(a, b) mirosot_inline_sub((a), (b))
#define q16_neg(a) mirosot_inline_neg(a)
#define q16_abs(a) mirosot_inline_abs(a)
#define q16_clamp(x, lo, hi) mirosot_inline_clamp((x), (lo), (hi))
#define q16_mul(a, b) mirosot_inline_mul((a), (b))
#endif

#endif
