/* plant.h — the quadcopter plant: 6-DOF rigid body, rotors, ground.
 *
 * The paper's forces and torques with the DESIGN.md errata fixed, attitude as a
 * quaternion, fixed-step RK4. World frame NED, body frame FRD, SI units. Motor speeds
 * are part of the state (first-order lag toward the command, which is clamped to the
 * airframe's limits); with no lag (`paper`) the rotors are at their command. With
 * ground contact the vehicle rests at z = 0 (alt 0), never goes below it, and lifts
 * off once the thrust exceeds its weight. All in double: host code, not shared.
 *
 * Typical use:
 *     plant_t p;  plant_init(&p, &af);
 *     for (...) { plant_step(&p, cmd_rads, 0.001); plant_euler(&p, &r, &pi, &y); }
 */
#ifndef HILBENCH_PLANT_H
#define HILBENCH_PLANT_H

#include <stdbool.h>
#include <stdint.h>

#include "airframe.h"

#define PLANT_RPM_PER_RADS (60.0 / (2.0 * 3.14159265358979323846))
#define PLANT_RADS_PER_RPM ((2.0 * 3.14159265358979323846) / 60.0)

typedef struct plant_state {
    double pos_m[3];      /* NED; alt_m = -pos_m[2] */
    double vel_ms[3];     /* NED */
    double q[4];          /* body-to-world rotation, w x y z, unit norm */
    double omega_rads[3]; /* body rates FRD: p q r */
    double rotor_rads[AIRFRAME_MOTORS];
} plant_state_t;

/* Coefficients derived from the airframe by plant_init (per-motor torque arms etc.). */
typedef struct plant_coef {
    double k, inv_m, g, inv_tau, drag_lin_per_m, drag_rot;
    double ix, iy, iz, inv_ix, inv_iy, inv_iz;
    double tx[AIRFRAME_MOTORS], ty[AIRFRAME_MOTORS], tz[AIRFRAME_MOTORS];
} plant_coef_t;

typedef struct plant {
    const airframe_t *af;   /* read at plant_init; call plant_init again if it changes */
    plant_state_t s;
    double t_s;
    uint64_t steps;
    double specific_force_frd[3]; /* what an accelerometer feels, m/s^2, at the state
                                     after the last step (or set_rotors / init) */
    double cmd_rads[AIRFRAME_MOTORS]; /* last command, after the limits */
    bool on_ground;         /* resting on the ground after the last step */
    bool renormalize;       /* normalise q after each step (default true) */
    plant_coef_t c;
} plant_t;

/* At rest at the origin, level, facing north (on the ground when the airframe has
 * one), rotors stopped. */
void plant_init(plant_t *p, const airframe_t *af);

/* Put the rotors at these speeds now (rad/s, airframe numbering), as the last command
 * too: `paper` starts with its motors already at their commanded speed. */
void plant_set_rotors(plant_t *p, const double rads[AIRFRAME_MOTORS]);

/* After writing p->s directly (a start in the air, a given velocity): recompute the
 * ground contact and the specific force from the state. plant_set_rotors and
 * plant_set_euler do this themselves. */
void plant_refresh(plant_t *p);

/* Set the attitude from ZYX Euler angles (rates unchanged). */
void plant_set_euler(plant_t *p, double roll_rad, double pitch_rad, double yaw_rad);

/* One RK4 step of dt_s holding the rotor commands (rad/s, airframe numbering). A
 * command that is NaN or <= 0 stops the rotor. dt_s <= 0 or NaN does nothing. */
void plant_step(plant_t *p, const double cmd_rads[AIRFRAME_MOTORS], double dt_s);

/* Physics substeps per control step at rate_hz (DESIGN.md: ceil(1000 / rate), at
 * least 1), and so the physics step: 1 / (rate_hz * substeps), at most 1 ms. */
int plant_substeps(double rate_hz);
double plant_physics_dt_s(double rate_hz);

/* Can fixed-step RK4 at dt_s integrate this airframe? Its linear decays (the motor
 * lag 1/motor_tau_s, rotational drag over the smallest inertia, linear drag over the
 * mass) must each satisfy rate * dt_s <= PLANT_RK4_MAX_RATE_DT (RK4 is stable on a
 * decay up to 2.785; the margin keeps it well damped). 0, or -1 with one line naming
 * the field, its value and the bound at this step. */
#define PLANT_RK4_MAX_RATE_DT 2.5
int plant_check_step(const airframe_t *af, double dt_s, char *err, size_t errlen);

/* Is the state still a flight? Every value finite, within PLANT_MAX_POS_M and
 * PLANT_MAX_VEL_MS, and the body turning less than PLANT_MAX_TURN_RAD per physics
 * step of dt_s (beyond that the quaternion's RK4 no longer resolves the rotation).
 * 0, or -1 with one line saying what diverged, at what value. */
#define PLANT_MAX_POS_M 1e9
#define PLANT_MAX_VEL_MS 1e6
#define PLANT_MAX_TURN_RAD 1.0
int plant_check_state(const plant_t *p, double dt_s, char *why, size_t len);

/* ZYX Euler angles for reporting (roll, pitch in [-pi/2, pi/2], yaw in (-pi, pi]). */
void plant_euler(const plant_t *p, double *roll_rad, double *pitch_rad, double *yaw_rad);

/* Body-to-world rotation matrix from the attitude quaternion, row-major. */
void plant_rotation(const plant_t *p, double r[3][3]);

static inline double plant_alt_m(const plant_t *p) { return -p->s.pos_m[2]; }

/* airframe_pwm_to_rads() (the ESC curve) is declared in airframe.h. */

#endif
