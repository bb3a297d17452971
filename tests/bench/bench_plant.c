/* bench_plant.c — RK4 steps per second of the x525 plant on one core.
 *
 * The x525 airframe has everything switched on: motor lag, drag, ground contact. The
 * vehicle starts in the air at hover and is held there by a small altitude loop (so
 * the free-flight path is what is measured), with a differential command that
 * alternates every 100 steps so the rotational dynamics do real work. Physics at
 * 1 kHz. Each run is timed with CLOCK_MONOTONIC; the median of the runs is printed.
 *
 * Usage: bench_plant [STEPS_PER_RUN [RUNS]]   (default 5,000,000 x 5) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "airframe.h"
#include "plant.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* One run; returns steps per second and the final altitude through alt_out. */
static double run(const airframe_t *af, long steps, double *alt_out)
{
    plant_t p;
    plant_init(&p, af);
    const double hover = sqrt(af->mass_kg * af->g_ms2 / (4.0 * af->k_thrust));
    const double start[4] = {hover, hover, hover, hover};
    p.s.pos_m[2] = -10.0;
    plant_set_rotors(&p, start);
    const double dt = 0.001;
    double t0 = now_s();
    for (long n = 0; n < steps; n++) {
        double u = hover + 20.0 * (10.0 - plant_alt_m(&p)) - 10.0 * (-p.s.vel_ms[2]);
        double d = ((n / 100) & 1) ? 2.0 : -2.0;
        const double cmd[4] = {u + d, u + d, u - d, u - d};
        plant_step(&p, cmd, dt);
    }
    double wall = now_s() - t0;
    *alt_out = plant_alt_m(&p);
    return (double)steps / wall;
}

int main(int argc, char **argv)
{
    long steps = argc > 1 ? atol(argv[1]) : 5000000L;
    int runs = argc > 2 ? atoi(argv[2]) : 5;
    if (steps <= 0 || runs <= 0 || runs > 101) {
        fprintf(stderr, "usage: bench_plant [STEPS_PER_RUN [RUNS]]\n");
        return 2;
    }
    airframe_t af;
    char err[256];
    if (airframe_load("x525", &af, err, sizeof err) != 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    double rates[101], alt = 0.0;
    for (int i = 0; i < runs; i++) rates[i] = run(&af, steps, &alt);
    qsort(rates, (size_t)runs, sizeof rates[0], cmp_double);
    printf("plant x525 RK4 at 1 kHz (motor lag, drag, ground): median %.3g steps/s over %d runs "
           "of %ld steps (min %.3g, max %.3g; final alt %.3f m)\n",
           rates[runs / 2], runs, steps, rates[0], rates[runs - 1], alt);
    return 0;
}
