/* airframe.h — a quadcopter's physical description, loaded from a JSON file.
 *
 * Airframes live in airframes/NAME.json (`paper`, `x525`); a name containing '/' or
 * ending in .json is read as a path. Every number in a file carries its source
 * ({"value": 1.3983, "source": "paper, Table 1"}); the loader keeps only the value.
 * Motors are numbered as the airframe numbers them (DESIGN.md), each with its position
 * in the body frame (FRD, metres) and its spin seen from above. */
#ifndef HILBENCH_AIRFRAME_H
#define HILBENCH_AIRFRAME_H

#include <stdbool.h>
#include <stddef.h>

#define AIRFRAME_MOTORS 4

typedef struct airframe_motor {
    char position[24];  /* "front-right", "rear-left", ... for labels */
    double x_m, y_m;    /* body frame FRD: x forward, y right */
    int spin;           /* +1 CCW seen from above, -1 CW */
} airframe_motor_t;

typedef struct airframe {
    char name[64];
    double mass_kg;
    double g_ms2;
    double ixx_kgm2, iyy_kgm2, izz_kgm2;
    double k_thrust;        /* N per (rad/s)^2 */
    double k_yaw;           /* N*m per (rad/s)^2 (paper: L*k; real: c_q) */
    double motor_tau_s;     /* first-order lag; 0 = none */
    double rotor_min_rads, rotor_max_rads; /* speed limits; 0/inf on `paper` */
    double esc_min_us, esc_max_us;         /* ESC range: min_us -> idle, max_us -> max */
    double esc_idle_rads;   /* speed at esc_min_us (spinning at idle when armed) */
    double drag_lin_nsm;    /* linear body drag, N per m/s */
    double drag_rot_nms;    /* rotational drag, N*m per rad/s */
    bool ground;            /* ground contact at alt_m = 0 */
    airframe_motor_t motor[AIRFRAME_MOTORS];
} airframe_t;

/* Load by name (airframes/NAME.json, searched under the given dir or the built-in
 * default) or by path. Returns 0, or -1 with a one-line reason in err. */
int airframe_load(const char *name_or_path, airframe_t *af, char *err, size_t errlen);

/* The airframe as loaded, as a JSON text (for provenance and `airframe show`);
 * caller frees. */
char *airframe_to_json(const airframe_t *af);

/* Names of the built-in airframes, NULL-terminated. */
extern const char *const airframe_builtin_names[];

#endif
