/* flight_math.h — the few float helpers the flight stages share.
 *
 * Header-only and static inline so each stage stays one file and the AVR build pays no
 * call overhead. Float only: every literal carries the f suffix, since an unsuffixed
 * constant would promote the arithmetic to double on the host and round differently
 * from the AVR, where double is float. */
#ifndef FLIGHT_MATH_H
#define FLIGHT_MATH_H

#include <math.h>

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
static inline float flight_absf(float a) { return a < 0.0f ? -a : a; }

/* atan on [-1, 1], a minimax polynomial: |error| < 1.1e-5 rad. */
static inline float flight_atan_unit(float z)
{
    float z2 = z * z;
    return z * (0.9998660f + z2 * (-0.3302995f + z2 * (0.1801410f +
                z2 * (-0.0851330f + z2 * 0.0208351f))));
}

/* atan2 by octant reduction and the polynomial: one divide and six multiplies where
 * avr-libc's atan2 takes about 3,000 cycles. |error| < 1.1e-5 rad. */
static inline float flight_atan2f(float y, float x)
{
    float ax = flight_absf(x), ay = flight_absf(y);
    if (ax == 0.0f && ay == 0.0f)
        return 0.0f;
    float a;
    if (ay <= ax)
        a = flight_atan_unit(ay / ax);
    else
        a = 0.5f * FLIGHT_PI - flight_atan_unit(ax / ay);
    if (x < 0.0f)
        a = FLIGHT_PI - a;
    return y < 0.0f ? -a : a;
}

/* asin: Taylor series to x^7 for |x| <= 0.5 (30 deg; |error| < 7e-5 rad), the libm
 * call beyond, where a vehicle rarely is. */
static inline float flight_asinf(float x)
{
    if (x > 0.5f || x < -0.5f)
        return asinf(flight_clampf(x, -1.0f, 1.0f));
    float x2 = x * x;
    return x * (1.0f + x2 * (0.16666667f + x2 * (0.075f + x2 * 0.04464286f)));
}

#endif
