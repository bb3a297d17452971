/* airframe.h — a quadcopter's physical description, loaded from a JSON file.
 *
 * The built-in airframes (`paper`, `x525`) are the files airframes/NAME.json, embedded
 * in the binary at build time so they load from any working directory; a name that
 * contains '/' or ends in ".json" is read as a path instead. Every number in a file
 * carries its source ({"value": 1.3983, "source": "paper, Table 1"}); the loader keeps
 * the value and the source, so `airframe_to_json` can show where each number came from.
 * Motors are numbered as the airframe numbers them (DESIGN.md), each with its position
 * in the body frame (FRD, metres), a label, and its spin seen from above. */
#ifndef HILBENCH_AIRFRAME_H
#define HILBENCH_AIRFRAME_H

#include <stdbool.h>
#include <stddef.h>

#define AIRFRAME_MOTORS 4
#define AIRFRAME_SOURCE_LEN 240

typedef struct airframe_motor {
    char position[24];  /* "front-right", "rear-left", ... for labels */
    double x_m, y_m;    /* body frame FRD: x forward, y right */
    int spin;           /* +1 CCW seen from above, -1 CW */
    char source[AIRFRAME_SOURCE_LEN]; /* where x_m, y_m come from */
} airframe_motor_t;

/* The scalar fields in file order; the X-macro drives the loader, the range checks
 * and airframe_to_json, so a field is declared once. X(name, min, max). */
#define AIRFRAME_SCALARS(X)                                                         \
    X(mass_kg, 1e-3, 1e3)                                                           \
    X(g_ms2, 1e-3, 100.0)                                                           \
    X(ixx_kgm2, 1e-7, 1e3) X(iyy_kgm2, 1e-7, 1e3) X(izz_kgm2, 1e-7, 1e3)            \
    X(k_thrust, 1e-12, 1.0)   /* N per (rad/s)^2 */                                 \
    X(k_yaw, 0.0, 1.0)        /* N*m per (rad/s)^2 (paper: L*k; real: c_q) */       \
    X(motor_tau_s, 0.0, 10.0) /* first-order lag; 0 = none (rotor at command) */    \
    X(rotor_min_rads, 0.0, 1e7) /* a nonzero command is raised to at least this */  \
    X(rotor_max_rads, 1e-3, 1e7) /* commands are clamped to this */                 \
    X(esc_min_us, 500.0, 2500.0) /* below: motor stopped; at: esc_idle_rads */     \
    X(esc_max_us, 500.0, 2500.0) /* at and above: esc_max_rads */                  \
    X(esc_idle_rads, 0.0, 1e7)                                                      \
    X(esc_max_rads, 1e-3, 1e7)                                                      \
    X(drag_lin_nsm, 0.0, 1e3)  /* linear drag, N per m/s, on the velocity */        \
    X(drag_rot_nms, 0.0, 1e3)  /* rotational drag, N*m per rad/s, on each rate */

enum {
#define AIRFRAME_IDX_(name, lo, hi) AIRFRAME_F_##name,
    AIRFRAME_SCALARS(AIRFRAME_IDX_)
#undef AIRFRAME_IDX_
    AIRFRAME_F_ground,
    AIRFRAME_NFIELDS
};

typedef struct airframe {
    char name[64];
    char description[256];
#define AIRFRAME_FIELD_(name, lo, hi) double name;
    AIRFRAME_SCALARS(AIRFRAME_FIELD_)
#undef AIRFRAME_FIELD_
    bool ground;            /* ground contact at alt_m = 0 */
    airframe_motor_t motor[AIRFRAME_MOTORS];
    char source[AIRFRAME_NFIELDS][AIRFRAME_SOURCE_LEN]; /* per field, by AIRFRAME_F_* */
} airframe_t;

/* Load a built-in airframe by name, or a file by path. Returns 0, or -1 with one line
 * (no newline) naming the file and the problem in err; af is then unspecified. */
int airframe_load(const char *name_or_path, airframe_t *af, char *err, size_t errlen);

/* Parse an airframe from JSON text; `origin` names it in error messages. */
int airframe_parse(const char *json_text, const char *origin, airframe_t *af, char *err,
                   size_t errlen);

/* The airframe as loaded (values and sources, the same shape as the file), as JSON
 * text for provenance and `airframe show`; caller frees with free(). NULL only when
 * out of memory. */
char *airframe_to_json(const airframe_t *af);

/* Names of the built-in airframes, NULL-terminated. */
extern const char *const airframe_builtin_names[];

/* The ESC's PWM-to-speed curve (rad/s): below esc_min_us (or NaN) the rotor stops; from
 * esc_min_us to esc_max_us the speed rises linearly from esc_idle_rads to esc_max_rads;
 * above esc_max_us it stays at esc_max_rads. */
double airframe_pwm_to_rads(const airframe_t *af, double pwm_us);

/* The rotor speed (rad/s) at which four rotors carry the weight: sqrt(m g / (4 k)). */
double airframe_hover_rads(const airframe_t *af);

/* The inverse of airframe_pwm_to_rads on [esc_min_us, esc_max_us] (for open-loop
 * scenarios that know a speed). */
double airframe_rads_to_pwm(const airframe_t *af, double rads);

/* The flight code's outputs (and a board's PWM channels) are ArduCopter quad X: output
 * 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW. The airframe
 * numbers its motors its own way; motor_of_output[o] (0-based) is the airframe motor
 * that output o drives: the one in output o's quadrant (signs of x_m and y_m) with
 * its spin. Returns 0, or -1 with one line saying why the airframe is not such a quad
 * X (a motor on an axis, as in a plus frame; two in one quadrant; a spin that does
 * not match). */
int airframe_quadx_map(const airframe_t *af, int motor_of_output[AIRFRAME_MOTORS], char *err,
                       size_t errlen);

#endif
