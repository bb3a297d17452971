/* flight_control.c — cascaded attitude and altitude control.
 *
 * Attitude: angle error × ATC_ANG_*_P gives an Euler-rate demand, turned into body
 * rates through the estimate's down vector (so a yaw demand at a tilt lands on the
 * right axes), limited, then one PID per body axis turns the rate error into a
 * normalised torque command. The derivative acts on the measured rate, not the error,
 * so a setpoint step does not kick, and is low-passed at ATC_RAT_FLTD against gyro
 * noise.
 *
 * Altitude: alt_hold uses altitude error × PSC_POSZ_P as a climb demand (limited to
 * PSC_VELZ_MAX), and a PID on the climb rate around MOT_THST_HOVER gives the thrust,
 * divided by the tilt so that leaning does not sink the vehicle. Without alt_hold the
 * setpoint's collective thrust passes through.
 *
 * Integrators hold at zero while disarmed or with the thrust at zero (on the ground),
 * so nothing winds up before take-off. */
#include "flight.h"
#include "flight_math.h"

/* Below this collective the vehicle is taken to be on the ground. */
#define THRUST_LANDED 0.02f

/* The derivative terms' first-order low-pass, d += alpha (dmeas/dt - d), written as
 * d += wc dmeas - alpha d with wc = 2 pi fc and alpha = wc dt (forward Euler, fine for
 * fc dt << 1): no divide by dt. */
typedef struct lowpass {
    float wc, alpha;
} lowpass_t;

static lowpass_t lowpass_for(float cutoff_hz, float dt)
{
    lowpass_t lp;
    lp.wc = FLIGHT_TWO_PI * cutoff_hz;
    lp.alpha = lp.wc * dt;
    if (lp.alpha > 1.0f) { /* a long gap: restart the filter from this sample */
        lp.wc *= 1.0f / lp.alpha;
        lp.alpha = 1.0f;
    }
    if (dt <= 0.0f)
        lp.wc = 0.0f; /* a repeated frame: no derivative to take */
    return lp;
}

static float pid_rate(flight_pid_t *pid, float kp, float ki, float kd, float imax,
                      float demand, float meas, float dt, const lowpass_t *lp,
                      bool hold_integrator)
{
    float err = demand - meas;
    if (hold_integrator)
        pid->integ = 0.0f;
    else
        pid->integ = flight_clampf(pid->integ + ki * err * dt, -imax, imax);
    float out = kp * err + pid->integ;
    if (kd > 0.0f) {
        pid->d_filt += lp->wc * (meas - pid->prev_meas) - lp->alpha * pid->d_filt;
        out -= kd * pid->d_filt;
    }
    pid->prev_meas = meas;
    return out;
}

/* Euler-angle rate demand to body rates, with the DCM's bottom row standing in for the
 * sines and cosines (exact for the roll/yaw terms; cos(pitch) ~ 1 in the others). */
static void euler_to_body_rates(const float e[3], const float down[3], float b[3])
{
    b[0] = e[0] + down[0] * e[2];
    b[1] = down[2] * e[1] + down[1] * e[2];
    b[2] = -down[1] * e[1] + down[2] * e[2];
}

/* Runs when the altitude estimate has advanced (every fourth frame), over its dt. */
static float altitude_hold(flight_ctrl_t *c, const flight_params_t *p,
                           const flight_estimate_t *est, float alt_sp, float dt,
                           bool hold_integrator)
{
    float climb_sp = flight_clampf(p->posz_p * (alt_sp - est->alt_m), -p->velz_max,
                                   p->velz_max);
    float err = climb_sp - est->climb_ms;
    if (hold_integrator)
        c->velz_integ = 0.0f;
    else
        c->velz_integ = flight_clampf(c->velz_integ + p->velz_i * err * dt, -p->velz_imax,
                                      p->velz_imax);
    float t = p->thst_hover + p->velz_p * err + c->velz_integ;
    if (p->velz_d > 0.0f) {
        lowpass_t lp = lowpass_for(p->rate_d_hz, dt);
        c->climb_d_filt += lp.wc * (est->climb_ms - c->prev_climb_ms) -
                           lp.alpha * c->climb_d_filt;
        t -= p->velz_d * c->climb_d_filt;
    }
    c->prev_climb_ms = est->climb_ms;
    /* 1/cos(tilt) ~ 2 - cos(tilt) near level (0.02 % low at 10 deg); floored at 45 deg */
    float c_tilt = flight_maxf(est->down_body[2], 0.7071f);
    return flight_clampf(t * (2.0f - c_tilt), 0.0f, 1.0f);
}

void flight_control(flight_t *f, const flight_estimate_t *est, const flight_setpoint_t *sp,
                    float dt_s, flight_command_t *cmd)
{
    const flight_params_t *p = &f->params;
    flight_ctrl_t *c = &f->ctrl;
    bool disarmed = !f->sup.armed;
    lowpass_t lp = lowpass_for(p->rate_d_hz, dt_s);

    if (!sp->alt_hold)
        c->thrust = flight_clampf(sp->thrust, 0.0f, 1.0f);
    else if (est->alt_dt_s > 0.0f)
        c->thrust = altitude_hold(c, p, est, sp->alt_m, est->alt_dt_s, disarmed);
    cmd->thrust = c->thrust;
    bool hold = disarmed || cmd->thrust < THRUST_LANDED;

    float euler_rate[3], rate_sp[3];
    euler_rate[0] = p->ang_p[0] * (sp->roll_rad - est->roll_rad);
    euler_rate[1] = p->ang_p[1] * (sp->pitch_rad - est->pitch_rad);
    euler_rate[2] = p->ang_p[2] * flight_wrap_pi(sp->yaw_rad - est->yaw_rad);
    euler_to_body_rates(euler_rate, est->down_body, rate_sp);
    rate_sp[0] = flight_clampf(rate_sp[0], -p->rate_rp_max, p->rate_rp_max);
    rate_sp[1] = flight_clampf(rate_sp[1], -p->rate_rp_max, p->rate_rp_max);
    rate_sp[2] = flight_clampf(rate_sp[2], -p->rate_y_max, p->rate_y_max);

    float out[3];
    for (int i = 0; i < 3; i++)
        out[i] = pid_rate(&c->rate[i], p->rate_p[i], p->rate_i[i], p->rate_d[i],
                          p->rate_imax, rate_sp[i], est->rate_rads[i], dt_s, &lp, hold);
    cmd->roll = out[0];
    cmd->pitch = out[1];
    cmd->yaw = out[2];
}
