/* board_calibrate.c — MAV_CMD_PREFLIGHT_CALIBRATION, mapped as ArduPilot maps it.
 *
 * Of the command's sensors (param1 gyro, param2 compass, param3 barometer, param4
 * radio, param5 accelerometer, param6/7 the rest) only param5 = 2, the level
 * calibration ("calibrate level"), means something here: the gyro bias is learnt at
 * rest and the barometer zeroed at arming without being asked, and a HIL board has
 * no compass, radio or ESCs of its own to calibrate. Every other combination is
 * UNSUPPORTED. The level calibration reads the accelerometer's level error off the
 * estimate the sensor frames have built, so it wants the vehicle disarmed and a live
 * stream (a frame within FS_TIMEOUT_MS, the failsafe's own test), else
 * TEMPORARILY_REJECTED. The new AHRS_TRIM_X/Y are said in a STATUSTEXT and are in the
 * parameter list from then on. */
#include "board_internal.h"

#include <avr/pgmspace.h>
#include <stddef.h>

#include "clock.h"
#include "mav_consts.h"
#include "mav_out.h"

#define DEG_PER_RAD 57.29578f
#define LEVEL_PARAM_INDEX 4 /* param5 */

/* param1..param7 are read as one array (checked at compile time, as in board_sensor.c). */
#define SAME_LAYOUT(name, cond) typedef char name[(cond) ? 1 : -1]
SAME_LAYOUT(cmd_params, offsetof(mavlink_command_long_t, param7) - offsetof(mavlink_command_long_t, param1) == 6 * sizeof(float));
SAME_LAYOUT(trims, offsetof(flight_params_t, trim_y) - offsetof(flight_params_t, trim_x) == sizeof(float));

static bool level_only(const mavlink_command_long_t *c)
{
    const float *p = &c->param1;
    for (uint8_t i = 0; i < 7; i++)
        if (p[i] != (i == LEVEL_PARAM_INDEX ? 2.0f : 0.0f))
            return false;
    return true;
}

/* The failsafe's test, by the MCU clock, on the supervisor's stamps: flight.h has no
 * query for it, and board_on_hil_sensor ticks after every frame, so none is pending. */
static bool stream_live(const flight_t *f)
{
    uint32_t age_us = clock_us() - f->sup.last_rx_us;
    return f->sup.have_rx && (float)age_us <= f->params.fs_timeout_ms * 1000.0f;
}

/* " -1.50": v to two decimals, without printf (see board_append_num). */
static void append_centi(char *text, float v)
{
    long c = (long)(v * 100.0f + (v < 0.0f ? -0.5f : 0.5f));
    board_append_P(text, c < 0 ? PSTR(" -") : PSTR(" "));
    unsigned long u = (unsigned long)(c < 0 ? -c : c);
    board_append_num(text, u / 100u);
    board_append_P(text, u % 100u < 10u ? PSTR(".0") : PSTR("."));
    board_append_num(text, u % 100u);
}

void board_on_preflight_calibration(board_t *b, const mavlink_command_long_t *c)
{
    if (!level_only(c)) {
        mav_send_command_ack(c->command, MAV_RESULT_UNSUPPORTED);
        board_text(MAV_SEVERITY_WARNING, PSTR("calibration: level only (param5=2)"), NULL);
        return;
    }
    flight_result_t r = stream_live(&b->flight) ? flight_calibrate_level(&b->flight) : FLIGHT_ERR_NO_SENSORS;
    mav_send_command_ack(c->command, r == FLIGHT_OK ? MAV_RESULT_ACCEPTED : MAV_RESULT_TEMPORARILY_REJECTED);
    if (r != FLIGHT_OK) {
        board_text(MAV_SEVERITY_WARNING, PSTR("level calibration refused: "), flight_result_str(r));
        return;
    }
    char text[51] = "";
    board_append_P(text, PSTR("level calibrated: trim"));
    const float *trim_rad = &b->flight.params.trim_x; /* then trim_y */
    for (uint8_t i = 0; i < 2; i++) {
        board_append_P(text, i ? PSTR(" y") : PSTR(" x"));
        append_centi(text, trim_rad[i] * DEG_PER_RAD);
    }
    board_append_P(text, PSTR(" deg"));
    mav_send_statustext(MAV_SEVERITY_INFO, text);
}
