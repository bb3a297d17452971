/* plant.h — the quadcopter plant: 6-DOF rigid body, rotors, ground.
 *
 * The paper's forces and torques with the DESIGN.md errata fixed, attitude as a
 * quaternion, fixed-step RK4. Motor speeds are part of the state (first-order lag
 * toward the command, clamped to the airframe's limits); with no lag (`paper`) the
 * rotors are at their command. All in double: this is host code, not shared. */
#ifndef HILBENCH_PLANT_H
#define HILBENCH_PLANT_H

#include "airframe.h"

typedef struct plant_state {
    double pos_m[3];      /* NED */
    double vel_ms[3];     /* NED */
    double q[4];          /* body-to-world rotation, w x y z */
    double omega_rads[3]; /* body rates FRD: p q r */
    double rotor_rads[AIRFRAME_MOTORS];
} plant_state_t;

typedef struct plant {
    const airframe_t *af;
    plant_state_t s;
    double t_s;
    double specific_force_frd[3]; /* what an accelerometer feels, after the last step */
} plant_t;

/* At rest at the origin (on the ground when the airframe has one), rotors stopped. */
void plant_init(plant_t *p, const airframe_t *af);

/* One RK4 step of dt_s holding the rotor commands (rad/s, airframe numbering). */
void plant_step(plant_t *p, const double cmd_rads[AIRFRAME_MOTORS], double dt_s);

/* ZYX Euler angles for reporting. */
void plant_euler(const plant_t *p, double *roll_rad, double *pitch_rad, double *yaw_rad);

/* The ESC's PWM-to-speed curve: below esc_min_us the rotor stops. */
double airframe_pwm_to_rads(const airframe_t *af, double pwm_us);

#endif
