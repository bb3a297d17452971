/* api_gains.c — GET /api/gains: the flight code's tunable gains, for the page's Start
 * form.
 *
 * Names, defaults and ranges come from the flight code's own parameter table
 * (firmware_shim/flight/flight_params.c, through flight_param_info), the same table
 * that checks a run's gains: a gain added there is listed here with no change. The
 * table has no units or words, so those are kept here, by name (from the comments of
 * flight_params_t in flight.h); a gain missing from this list is still listed, with
 * no unit. Two defaults are not the table's on a run: MOT_THST_HOVER is worked out
 * from the airframe and COMPASS_DEC from the simulated field, unless a run sets them;
 * their entries say so ("default_from"). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "flight/flight.h"
#include "hil.h"
#include "sil.h"

static const struct gain_words {
    const char *name, *unit, *description;
} g_words[] = {
    {"ATC_ANG_RLL_P", "1/s", "roll angle error to roll rate demand"},
    {"ATC_ANG_PIT_P", "1/s", "pitch angle error to pitch rate demand"},
    {"ATC_ANG_YAW_P", "1/s", "yaw angle error to yaw rate demand"},
    {"ATC_RAT_RLL_P", "per rad/s", "roll rate PID: proportional"},
    {"ATC_RAT_RLL_I", "per rad", "roll rate PID: integral"},
    {"ATC_RAT_RLL_D", "per rad/s²", "roll rate PID: derivative"},
    {"ATC_RAT_PIT_P", "per rad/s", "pitch rate PID: proportional"},
    {"ATC_RAT_PIT_I", "per rad", "pitch rate PID: integral"},
    {"ATC_RAT_PIT_D", "per rad/s²", "pitch rate PID: derivative"},
    {"ATC_RAT_YAW_P", "per rad/s", "yaw rate PID: proportional"},
    {"ATC_RAT_YAW_I", "per rad", "yaw rate PID: integral"},
    {"ATC_RAT_YAW_D", "per rad/s²", "yaw rate PID: derivative"},
    {"ATC_RAT_IMAX", "", "rate PIDs: limit of the integral term (command units)"},
    {"ATC_RAT_FLTD", "Hz", "rate PIDs: derivative low-pass cut-off"},
    {"ATC_RATE_RP_MAX", "rad/s", "roll and pitch rate demand limit"},
    {"ATC_RATE_Y_MAX", "rad/s", "yaw rate demand limit"},
    {"PSC_POSZ_P", "1/s", "altitude error to climb rate demand"},
    {"PSC_VELZ_P", "per m/s", "climb rate PID: proportional"},
    {"PSC_VELZ_I", "per m", "climb rate PID: integral"},
    {"PSC_VELZ_D", "per m/s²", "climb rate PID: derivative"},
    {"PSC_VELZ_IMAX", "", "climb rate PID: limit of the integral term (thrust units)"},
    {"PSC_VELZ_MAX", "m/s", "climb rate demand limit"},
    {"MOT_THST_HOVER", "", "thrust (0 to 1) that hovers"},
    {"MOT_PWM_MIN", "µs", "ESC pulse at thrust 0 (armed idle)"},
    {"MOT_PWM_MAX", "µs", "ESC pulse at thrust 1"},
    {"MOT_PWM_CEIL", "µs", "no armed output above this pulse (bench limit)"},
    {"FS_TIMEOUT_MS", "ms", "no sensor frame for this long: failsafe"},
    {"ARM_MIN_FRAMES", "frames", "sensor frames needed in the last 100 ms to arm"},
    {"AHRS_KP", "1/s", "attitude estimate: accelerometer correction in flight"},
    {"AHRS_KI", "1/s²", "attitude estimate: gyro bias learning in flight"},
    {"AHRS_KP_GND", "1/s", "attitude estimate: accelerometer correction disarmed"},
    {"AHRS_GCAL_S", "s", "gyro bias calibration at rest, up to this long (0 = off)"},
    {"AHRS_MAG_KP", "1/s", "attitude estimate: magnetometer (yaw) correction"},
    {"COMPASS_DEC", "rad", "magnetic declination (east positive)"},
    {"AHRS_TRIM_X", "rad", "accelerometer level trim, roll"},
    {"AHRS_TRIM_Y", "rad", "accelerometer level trim, pitch"},
    {"INAV_TC_Z", "s", "altitude estimate: baro/accelerometer time constant"},
};

static const struct gain_words *words_for(const char *name)
{
    for (size_t i = 0; i < sizeof g_words / sizeof g_words[0]; i++)
        if (!strcmp(g_words[i].name, name))
            return &g_words[i];
    return NULL;
}

/* The group a gain belongs to, from its name's prefix (the page's sub-headings). */
static const char *group_for(const char *name)
{
    static const struct { const char *prefix, *group; } groups[] = {
        {"ATC_ANG_", "attitude"}, {"ATC_RAT", "body rate"}, {"PSC_", "altitude"},
        {"MOT_", "motors"}, {"FS_", "supervision"}, {"ARM_", "supervision"},
        {"AHRS_", "estimator"}, {"COMPASS_", "estimator"}, {"INAV_", "estimator"},
    };
    for (size_t i = 0; i < sizeof groups / sizeof groups[0]; i++)
        if (!strncmp(name, groups[i].prefix, strlen(groups[i].prefix)))
            return groups[i].group;
    return "other";
}

json_t *api_gains_json(void)
{
    json_t *a = json_array();
    for (int i = 0; i < flight_param_count(); i++) {
        flight_param_info_t info;
        if (!flight_param_info(i, &info))
            continue;
        const struct gain_words *w = words_for(info.name);
        json_t *g = json_pack("{s:s,s:f,s:f,s:f,s:s,s:s,s:s}", "key", info.name, "default",
                              sil_float_shortest(info.def), "min", sil_float_shortest(info.min), "max",
                              sil_float_shortest(info.max), "unit", w ? w->unit : "", "description",
                              w ? w->description : "", "group", group_for(info.name));
        json_object_set_new(g, "integer", json_boolean(sil_param_integer(info.name)));
        if (!strcmp(info.name, "ARM_MIN_FRAMES"))
            json_object_set_new(g, "max_on_board", json_integer(HIL_ARM_MAX_FRAMES));
        if (!strcmp(info.name, "MOT_THST_HOVER"))
            json_object_set_new(g, "default_from", json_string("airframe"));
        else if (!strcmp(info.name, "COMPASS_DEC"))
            json_object_set_new(g, "default_from", json_string("sensors"));
        json_array_append_new(a, g);
    }
    return a;
}
