/* flight_math.h — the few float helpers the flight stages share.
 *
 * Header-only and static inline so each stage stays one file and the AVR build pays no
 * call overhead. Float only: every literal carries the f suffix, since an unsuffixed
 * constant would promote the arithmetic to double on the host and round differently
 * from the AVR, where double is float. */
#ifndef FLIGHT_MATH_H
#define FLIGHT_MATH_H

#define FLIGHT_G_MS2 9.80665f
#define FLIGHT_PI 3.14159265f
#define FLIGHT_TWO_PI 6.28318531f

static inline float flight_clampf(float v, float lo, float hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* Into [-pi, pi]; inputs are differences of two wrapped angles, so one turn suffices. */
static inline float flight_wrap_pi(float a)
{
    if (a > FLIGHT_PI)
        a -= FLIGHT_TWO_PI;
    else if (a < -FLIGHT_PI)
        a += FLIGHT_TWO_PI;
    return a;
}

static inline float flight_maxf(float a, float b) { return a > b ? a : b; }
static inline float flight_minf(float a, float b) { return a < b ? a : b; }

#endif
