/* Host-side quantisation of a float vision frame into the engine's int32 frame words
 * (the rule of engine_c/__init__.py, in C so that a Python step costs one call).
 * Not part of the engine core: it uses doubles. Word layout = mirosot_frame_t:
 * ball seen, x, y; ours 5 x (seen, x, y, theta); theirs 5 x; game state; counter. */
#include <math.h>
#include <stdint.h>

#define COORD_LIMIT_MM 6000.0
static const double PI = 3.141592653589793;     /* Python's math.pi */
static const double TWO_PI = 6.283185307179586; /* 2 * math.pi */

/* floor(|v| * 2^16 + 0.5) with v's sign: round half away from zero (|v| <= 6000 here) */
static int32_t q16(double v)
{
    double m = floor(fabs(v) * 65536.0 + 0.5);
    return (int32_t)(v < 0 ? -m : m);
}

static double clamp_mm(double v)
{
    return v > COORD_LIMIT_MM ? COORD_LIMIT_MM : (v < -COORD_LIMIT_MM ? -COORD_LIMIT_MM : v);
}

/* numpy.remainder(a + pi, 2 pi) - pi: fmod, moved into [0, 2 pi) when negative */
static double wrap(double a)
{
    double r = fmod(a + PI, TWO_PI);
    if (r != 0.0 && r < 0.0) r += TWO_PI;
    return r - PI;
}

static int row_ok(const double *v, int n)
{
    int i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return v[0] != 0.0;
}

static void robots(const double *r, int32_t *w)
{
    int i;
    for (i = 0; i < 5; i++, r += 4, w += 4) {
        int ok = row_ok(r, 4);
        w[0] = ok;
        w[1] = ok ? q16(clamp_mm(r[1])) : 0;
        w[2] = ok ? q16(clamp_mm(r[2])) : 0;
        w[3] = ok ? q16(wrap(r[3])) : 0;
    }
}

void mirosot_host_quantize(const double *ball, const double *ours, const double *theirs,
                           int32_t game_state, uint32_t frame, int32_t *words)
{
    int ok = row_ok(ball, 3);
    words[0] = ok;
    words[1] = ok ? q16(clamp_mm(ball[1])) : 0;
    words[2] = ok ? q16(clamp_mm(ball[2])) : 0;
    robots(ours, words + 3);
    robots(theirs, words + 23);
    words[43] = game_state;
    words[44] = (int32_t)frame; /* the uint32_t counter's bits */
}
