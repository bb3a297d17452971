/* plant.c — the 6-DOF quadcopter plant, integrated with fixed-step RK4.
 *
 * State: NED position and velocity, body-to-world quaternion, FRD body rates, rotor
 * speeds. Forces and torques are the paper's with the DESIGN.md errata fixed: thrust
 * k*w^2 per rotor along body -z (erratum 2: k kept, -g not -mg), roll and pitch torques
 * from each rotor's position (eqs. 9, 10 for the paper's layout), yaw torque
 * spin*k_yaw*w^2 (erratum 3: the second form of eq. 11, so CCW rotors yaw the nose
 * right), the gyroscopic term of Euler's equation with the sign of eqs. 12/17
 * (erratum 4a), and attitude from quaternion kinematics, so neither eq. 19's typo nor
 * the Euler singularity at +-90 deg arises (erratum 4). Real airframes add a
 * first-order motor lag, linear and rotational drag, and ground contact.
 *
 * The derivative is the hot loop (four calls per step): no trigonometry, no division,
 * no branches beyond the held flag; only the rotation's third column is needed there.
 * Ground contact is decided once per step, outside RK4: a vehicle at z >= 0 whose
 * thrust does not exceed its weight is held (only its rotors evolve), and a step that
 * ends below ground is put back on it at rest, level, keeping its heading. */
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

enum { S_POS = 0, S_VEL = 3, S_Q = 6, S_W = 10, S_ROT = 13, S_N = 17 };

_Static_assert(sizeof(plant_state_t) == S_N * sizeof(double), "plant_state_t is 17 doubles");

static void state_to_vec(const plant_state_t *s, double x[S_N])
{
    memcpy(x + S_POS, s->pos_m, sizeof s->pos_m);
    memcpy(x + S_VEL, s->vel_ms, sizeof s->vel_ms);
    memcpy(x + S_Q, s->q, sizeof s->q);
    memcpy(x + S_W, s->omega_rads, sizeof s->omega_rads);
    memcpy(x + S_ROT, s->rotor_rads, sizeof s->rotor_rads);
}

static void vec_to_state(const double x[S_N], plant_state_t *s)
{
    memcpy(s->pos_m, x + S_POS, sizeof s->pos_m);
    memcpy(s->vel_ms, x + S_VEL, sizeof s->vel_ms);
    memcpy(s->q, x + S_Q, sizeof s->q);
    memcpy(s->omega_rads, x + S_W, sizeof s->omega_rads);
    memcpy(s->rotor_rads, x + S_ROT, sizeof s->rotor_rads);
}

static inline double sum_w2(const double *coef, const double w2[4])
{
    return coef[0] * w2[0] + coef[1] * w2[1] + coef[2] * w2[2] + coef[3] * w2[3];
}

static inline void deriv(const plant_coef_t *c, const double *x, const double *cmd, int held,
                         double *dx)
{
    const double *w = x + S_ROT;
    for (int i = 0; i < AIRFRAME_MOTORS; i++) dx[S_ROT + i] = (cmd[i] - w[i]) * c->inv_tau;
    if (held) {
        for (int i = 0; i < S_ROT; i++) dx[i] = 0.0;
        return;
    }
    const double w2[4] = {w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3]};
    const double a_thrust = c->k * (w2[0] + w2[1] + w2[2] + w2[3]) * c->inv_m;
    const double tau_x = sum_w2(c->tx, w2);
    const double tau_y = sum_w2(c->ty, w2);
    const double tau_z = sum_w2(c->tz, w2);
    const double qw = x[S_Q], qx = x[S_Q + 1], qy = x[S_Q + 2], qz = x[S_Q + 3];
    const double p = x[S_W], q = x[S_W + 1], r = x[S_W + 2];
    const double *v = x + S_VEL;

    dx[S_POS] = v[0];
    dx[S_POS + 1] = v[1];
    dx[S_POS + 2] = v[2];
    /* thrust (0, 0, -T) in the body is -T times the rotation's third column */
    dx[S_VEL] = -a_thrust * 2.0 * (qx * qz + qw * qy) - c->drag_lin_per_m * v[0];
    dx[S_VEL + 1] = -a_thrust * 2.0 * (qy * qz - qw * qx) - c->drag_lin_per_m * v[1];
    dx[S_VEL + 2] = c->g - a_thrust * (1.0 - 2.0 * (qx * qx + qy * qy)) - c->drag_lin_per_m * v[2];
    /* q' = q (x) (0, omega) / 2 */
    dx[S_Q] = 0.5 * (-qx * p - qy * q - qz * r);
    dx[S_Q + 1] = 0.5 * (qw * p + qy * r - qz * q);
    dx[S_Q + 2] = 0.5 * (qw * q - qx * r + qz * p);
    dx[S_Q + 3] = 0.5 * (qw * r + qx * q - qy * p);
    /* I w' = tau - w x (I w) - drag */
    dx[S_W] = (tau_x + (c->iy - c->iz) * q * r - c->drag_rot * p) * c->inv_ix;
    dx[S_W + 1] = (tau_y + (c->iz - c->ix) * p * r - c->drag_rot * q) * c->inv_iy;
    dx[S_W + 2] = (tau_z + (c->ix - c->iy) * p * q - c->drag_rot * r) * c->inv_iz;
}

static void rk4(const plant_coef_t *c, double x[S_N], const double *cmd, int held, double h)
{
    double k1[S_N], k2[S_N], k3[S_N], k4[S_N], y[S_N];
    const double hh = 0.5 * h;
    deriv(c, x, cmd, held, k1);
    for (int i = 0; i < S_N; i++) y[i] = x[i] + hh * k1[i];
    deriv(c, y, cmd, held, k2);
    for (int i = 0; i < S_N; i++) y[i] = x[i] + hh * k2[i];
    deriv(c, y, cmd, held, k3);
    for (int i = 0; i < S_N; i++) y[i] = x[i] + h * k3[i];
    deriv(c, y, cmd, held, k4);
    const double h6 = h / 6.0;
    for (int i = 0; i < S_N; i++) x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

static void coef_init(plant_coef_t *c, const airframe_t *af)
{
    memset(c, 0, sizeof *c);
    c->k = af->k_thrust;
    c->inv_m = 1.0 / af->mass_kg;
    c->g = af->g_ms2;
    c->inv_tau = af->motor_tau_s > 0.0 ? 1.0 / af->motor_tau_s : 0.0;
    c->drag_lin_per_m = af->drag_lin_nsm / af->mass_kg;
    c->drag_rot = af->drag_rot_nms;
    c->ix = af->ixx_kgm2;
    c->iy = af->iyy_kgm2;
    c->iz = af->izz_kgm2;
    c->inv_ix = 1.0 / c->ix;
    c->inv_iy = 1.0 / c->iy;
    c->inv_iz = 1.0 / c->iz;
    for (int i = 0; i < AIRFRAME_MOTORS; i++) {
        /* r x (0, 0, -T) = (-y T, x T, 0) */
        c->tx[i] = -af->motor[i].y_m * af->k_thrust;
        c->ty[i] = af->motor[i].x_m * af->k_thrust;
        c->tz[i] = (double)af->motor[i].spin * af->k_yaw;
    }
}

void plant_rotation(const plant_t *p, double r[3][3])
{
    const double w = p->s.q[0], x = p->s.q[1], y = p->s.q[2], z = p->s.q[3];
    r[0][0] = 1.0 - 2.0 * (y * y + z * z);
    r[0][1] = 2.0 * (x * y - w * z);
    r[0][2] = 2.0 * (x * z + w * y);
    r[1][0] = 2.0 * (x * y + w * z);
    r[1][1] = 1.0 - 2.0 * (x * x + z * z);
    r[1][2] = 2.0 * (y * z - w * x);
    r[2][0] = 2.0 * (x * z - w * y);
    r[2][1] = 2.0 * (y * z + w * x);
    r[2][2] = 1.0 - 2.0 * (x * x + y * y);
}

/* Held on the ground this step: in contact, not climbing, thrust no more than weight. */
static int held_on_ground(const plant_t *p)
{
    const plant_state_t *s = &p->s;
    if (!p->af->ground || s->pos_m[2] < 0.0 || s->vel_ms[2] < 0.0) return 0;
    const double *w = s->rotor_rads;
    const double thrust_up = p->c.k * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3]) *
                             (1.0 - 2.0 * (s->q[1] * s->q[1] + s->q[2] * s->q[2]));
    return thrust_up <= p->af->mass_kg * p->c.g;
}

/* Specific force, FRD: (thrust + drag)/m in flight; the ground's reaction when held. */
static void update_specific_force(plant_t *p)
{
    double r[3][3];
    plant_rotation(p, r);
    double *f = p->specific_force_frd;
    if (p->on_ground) {
        for (int i = 0; i < 3; i++) f[i] = -p->c.g * r[2][i];
        return;
    }
    const double *w = p->s.rotor_rads;
    const double a_thrust =
        p->c.k * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3]) * p->c.inv_m;
    const double *v = p->s.vel_ms;
    for (int i = 0; i < 3; i++)
        f[i] = -p->c.drag_lin_per_m * (r[0][i] * v[0] + r[1][i] * v[1] + r[2][i] * v[2]);
    f[2] -= a_thrust;
}

void plant_init(plant_t *p, const airframe_t *af)
{
    memset(p, 0, sizeof *p);
    p->af = af;
    p->s.q[0] = 1.0;
    p->renormalize = true;
    coef_init(&p->c, af);
    plant_refresh(p);
}

void plant_refresh(plant_t *p)
{
    p->on_ground = held_on_ground(p);
    update_specific_force(p);
}

static double limit_cmd(const airframe_t *af, double c)
{
    if (!(c > 0.0)) return 0.0;
    if (c < af->rotor_min_rads) c = af->rotor_min_rads;
    if (c > af->rotor_max_rads) c = af->rotor_max_rads;
    return c;
}

void plant_set_rotors(plant_t *p, const double rads[AIRFRAME_MOTORS])
{
    for (int i = 0; i < AIRFRAME_MOTORS; i++) {
        p->cmd_rads[i] = limit_cmd(p->af, rads[i]);
        p->s.rotor_rads[i] = p->cmd_rads[i];
    }
    plant_refresh(p);
}

void plant_set_euler(plant_t *p, double roll_rad, double pitch_rad, double yaw_rad)
{
    const double cr = cos(0.5 * roll_rad), sr = sin(0.5 * roll_rad);
    const double cp = cos(0.5 * pitch_rad), sp = sin(0.5 * pitch_rad);
    const double cy = cos(0.5 * yaw_rad), sy = sin(0.5 * yaw_rad);
    p->s.q[0] = cr * cp * cy + sr * sp * sy;
    p->s.q[1] = sr * cp * cy - cr * sp * sy;
    p->s.q[2] = cr * sp * cy + sr * cp * sy;
    p->s.q[3] = cr * cp * sy - sr * sp * cy;
    plant_refresh(p);
}

void plant_euler(const plant_t *p, double *roll_rad, double *pitch_rad, double *yaw_rad)
{
    const double w = p->s.q[0], x = p->s.q[1], y = p->s.q[2], z = p->s.q[3];
    double sp = 2.0 * (w * y - z * x);
    if (sp > 1.0) sp = 1.0;
    if (sp < -1.0) sp = -1.0;
    if (roll_rad) *roll_rad = atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
    if (pitch_rad) *pitch_rad = asin(sp);
    if (yaw_rad) *yaw_rad = atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

/* A step that ended below ground: back on it, at rest, level, same heading. */
static void land(plant_t *p)
{
    double yaw;
    plant_euler(p, NULL, NULL, &yaw);
    p->s.pos_m[2] = 0.0;
    memset(p->s.vel_ms, 0, sizeof p->s.vel_ms);
    memset(p->s.omega_rads, 0, sizeof p->s.omega_rads);
    p->s.q[0] = cos(0.5 * yaw);
    p->s.q[1] = 0.0;
    p->s.q[2] = 0.0;
    p->s.q[3] = sin(0.5 * yaw);
}

void plant_step(plant_t *p, const double cmd_rads[AIRFRAME_MOTORS], double dt_s)
{
    if (!(dt_s > 0.0)) return;
    for (int i = 0; i < AIRFRAME_MOTORS; i++) {
        p->cmd_rads[i] = limit_cmd(p->af, cmd_rads[i]);
        if (p->c.inv_tau == 0.0) p->s.rotor_rads[i] = p->cmd_rads[i];
    }
    const int held = held_on_ground(p);
    if (held) {
        memset(p->s.vel_ms, 0, sizeof p->s.vel_ms);
        memset(p->s.omega_rads, 0, sizeof p->s.omega_rads);
    }
    double x[S_N];
    state_to_vec(&p->s, x);
    rk4(&p->c, x, p->cmd_rads, held, dt_s);
    vec_to_state(x, &p->s);

    double *w = p->s.rotor_rads;
    for (int i = 0; i < AIRFRAME_MOTORS; i++) {
        if (w[i] < 0.0) w[i] = 0.0;
        if (w[i] > p->af->rotor_max_rads) w[i] = p->af->rotor_max_rads;
    }
    if (p->renormalize) {
        double *q = p->s.q;
        const double n = 1.0 / sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        q[0] *= n, q[1] *= n, q[2] *= n, q[3] *= n;
    }
    p->on_ground = held;
    if (p->af->ground && p->s.pos_m[2] > 0.0) {
        land(p);
        p->on_ground = true;
    }
    p->t_s += dt_s;
    p->steps++;
    update_specific_force(p);
}

int plant_substeps(double rate_hz)
{
    int n = (int)ceil(1000.0 / rate_hz - 1e-9);
    return n < 1 ? 1 : n;
}

double plant_physics_dt_s(double rate_hz)
{
    return 1.0 / rate_hz / plant_substeps(rate_hz);
}

static int too_stiff(char *err, size_t errlen, const char *what, double dt_s, const char *fix)
{
    snprintf(err, errlen, "%s is too stiff for RK4 at the physics step of %g s (decay rate "
                          "x step must be at most %g): %s",
             what, dt_s, PLANT_RK4_MAX_RATE_DT, fix);
    return -1;
}

int plant_check_step(const airframe_t *af, double dt_s, char *err, size_t errlen)
{
    char what[200], fix[100];
    double bound = PLANT_RK4_MAX_RATE_DT / dt_s;
    if (af->motor_tau_s > 0 && 1.0 / af->motor_tau_s > bound) {
        snprintf(what, sizeof what, "airframe %s: motor_tau_s = %g s", af->name, af->motor_tau_s);
        snprintf(fix, sizeof fix, "use motor_tau_s >= %g s, or 0 for no lag",
                 dt_s / PLANT_RK4_MAX_RATE_DT);
        return too_stiff(err, errlen, what, dt_s, fix);
    }
    double i_min = fmin(af->ixx_kgm2, fmin(af->iyy_kgm2, af->izz_kgm2));
    if (af->drag_rot_nms / i_min > bound) {
        snprintf(what, sizeof what, "airframe %s: drag_rot_nms = %g N m s over inertia %g kg m^2",
                 af->name, af->drag_rot_nms, i_min);
        snprintf(fix, sizeof fix, "use drag_rot_nms <= %g N m s", bound * i_min);
        return too_stiff(err, errlen, what, dt_s, fix);
    }
    if (af->drag_lin_nsm / af->mass_kg > bound) {
        snprintf(what, sizeof what, "airframe %s: drag_lin_nsm = %g N s/m over mass %g kg",
                 af->name, af->drag_lin_nsm, af->mass_kg);
        snprintf(fix, sizeof fix, "use drag_lin_nsm <= %g N s/m", bound * af->mass_kg);
        return too_stiff(err, errlen, what, dt_s, fix);
    }
    return 0;
}

static double norm3(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

int plant_check_state(const plant_t *p, double dt_s, char *why, size_t len)
{
    const double *x = (const double *)&p->s;
    for (int i = 0; i < S_N; i++) {
        if (!isfinite(x[i])) {
            snprintf(why, len, "the plant diverged at t = %g s: its state is not finite", p->t_s);
            return -1;
        }
    }
    const struct { const char *what, *unit; double value, max; } lim[] = {
        {"distance", "m", norm3(p->s.pos_m), PLANT_MAX_POS_M},
        {"speed", "m/s", norm3(p->s.vel_ms), PLANT_MAX_VEL_MS},
        {"turn per physics step", "rad", norm3(p->s.omega_rads) * dt_s, PLANT_MAX_TURN_RAD},
    };
    for (size_t i = 0; i < sizeof lim / sizeof lim[0]; i++) {
        if (lim[i].value > lim[i].max) {
            snprintf(why, len, "the plant diverged at t = %g s: %s %g %s, more than %g "
                               "(not a flight any more)",
                     p->t_s, lim[i].what, lim[i].value, lim[i].unit, lim[i].max);
            return -1;
        }
    }
    return 0;
}
