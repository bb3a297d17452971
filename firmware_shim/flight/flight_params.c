/* flight_params.c — the parameter table: every tunable number by name, with range.
 *
 * One table (FLIGHT_PARAM_TABLE below) gives each field of flight_params_t its MAVLink
 * name (≤ 16 characters), default, min and max; everything else here derives from it:
 * defaults, lookup by name or index, range-checked get and set. The board's PARAM_SET /
 * PARAM_VALUE, the server's --set and each run's provenance all go through it, so a
 * gain has one name everywhere. Defaults are tuned on the x525 plant
 * (tests/unit/test_flight_closed_loop.c). On the AVR the table lives in flash: at ~30
 * bytes an entry it would otherwise take a fifth of the 4 KB data budget. */
#include "flight.h"
#include "flight_internal.h"

#include <float.h>
#include <stddef.h>
#include <string.h>

#ifdef __AVR__
#include <avr/pgmspace.h>
#define FLIGHT_ROM PROGMEM
#define rom_memcpy memcpy_P
#define rom_strncmp strncmp_P
#else
#define FLIGHT_ROM
#define rom_memcpy memcpy
#define rom_strncmp strncmp
#endif

typedef struct param_entry {
    char name[FLIGHT_PARAM_NAME_LEN + 1];
    uint8_t offset; /* into flight_params_t, bytes */
    float def, min, max;
} param_entry_t;

#define P(name, field, def, min, max) \
    { name, (uint8_t)offsetof(flight_params_t, field), def, min, max }

static const param_entry_t param_table[] FLIGHT_ROM = {
    /* attitude angle loops: angle error -> body rate demand */
    P("ATC_ANG_RLL_P", ang_p[0], 6.0f, 0.0f, 20.0f),
    P("ATC_ANG_PIT_P", ang_p[1], 6.0f, 0.0f, 20.0f),
    P("ATC_ANG_YAW_P", ang_p[2], 4.0f, 0.0f, 20.0f),
    /* body-rate PIDs: rate error -> normalised torque command */
    P("ATC_RAT_RLL_P", rate_p[0], 0.05f, 0.0f, 1.0f),
    P("ATC_RAT_RLL_I", rate_i[0], 0.05f, 0.0f, 2.0f),
    P("ATC_RAT_RLL_D", rate_d[0], 0.001f, 0.0f, 0.1f),
    P("ATC_RAT_PIT_P", rate_p[1], 0.05f, 0.0f, 1.0f),
    P("ATC_RAT_PIT_I", rate_i[1], 0.05f, 0.0f, 2.0f),
    P("ATC_RAT_PIT_D", rate_d[1], 0.001f, 0.0f, 0.1f),
    P("ATC_RAT_YAW_P", rate_p[2], 0.5f, 0.0f, 2.0f),
    P("ATC_RAT_YAW_I", rate_i[2], 0.1f, 0.0f, 2.0f),
    P("ATC_RAT_YAW_D", rate_d[2], 0.0f, 0.0f, 0.1f),
    P("ATC_RAT_IMAX", rate_imax, 0.1f, 0.0f, 0.5f),
    P("ATC_RAT_FLTD", rate_d_hz, 20.0f, 1.0f, 100.0f),
    P("ATC_RATE_RP_MAX", rate_rp_max, 3.5f, 0.1f, 10.0f),
    P("ATC_RATE_Y_MAX", rate_y_max, 1.5f, 0.1f, 10.0f),
    /* altitude hold: altitude -> climb rate -> thrust */
    P("PSC_POSZ_P", posz_p, 1.5f, 0.0f, 10.0f),
    P("PSC_VELZ_P", velz_p, 0.2f, 0.0f, 2.0f),
    P("PSC_VELZ_I", velz_i, 0.1f, 0.0f, 2.0f),
    P("PSC_VELZ_D", velz_d, 0.0f, 0.0f, 1.0f),
    P("PSC_VELZ_IMAX", velz_imax, 0.2f, 0.0f, 0.5f),
    P("PSC_VELZ_MAX", velz_max, 1.5f, 0.1f, 5.0f),
    /* outputs; the hover thrust is the x525's: (491 - 105) / (785 - 105) rad/s, its
     * hover speed on its linear ESC curve (airframes/x525.json) */
    P("MOT_THST_HOVER", thst_hover, 0.57f, 0.05f, 0.9f),
    /* the pulse ranges end at 2000 us, the usual ESC maximum: the board's 490 Hz
     * outputs could carry up to 2040 us, but no answer may report a width its pins do
     * not carry (firmware_shim/avr/board_sensor.c) */
    P("MOT_PWM_MIN", pwm_min, 1100.0f, 1000.0f, 1500.0f),
    P("MOT_PWM_MAX", pwm_max, 1900.0f, 1500.0f, 2000.0f),
    P("MOT_PWM_CEIL", pwm_ceil, 1900.0f, 1000.0f, 2000.0f),
    /* supervision */
    /* no shorter than 100 ms: on the virtual board in --fast every separate write of
     * the server costs simulated time (firmware_shim/vboard/options.c), and a lockstep
     * step that sends a few commands besides its sensor frame must not fail safe */
    P("FS_TIMEOUT_MS", fs_timeout_ms, 100.0f, 100.0f, 5000.0f),
    P("ARM_MIN_FRAMES", arm_min_frames, 5.0f, 1.0f, (float)FLIGHT_RX_HISTORY),
    /* estimator */
    P("AHRS_KP", ahrs_kp, 0.05f, 0.0f, 20.0f),
    P("AHRS_KI", ahrs_ki, 0.0006f, 0.0f, 5.0f),
    P("AHRS_KP_GND", ahrs_kp_gnd, 2.0f, 0.0f, 20.0f),
    P("AHRS_GCAL_S", ahrs_gcal_s, 10.0f, 0.0f, 600.0f),
    P("AHRS_MAG_KP", ahrs_mag_kp, 1.0f, 0.0f, 10.0f),
    /* the default home's (San Juan, PR; WMM-2025 as server/sensors.c has it): atan2 of
     * the field's east and north components, -0.06474 and 0.26445 G */
    P("COMPASS_DEC", compass_dec, -0.2401f, -3.14159265f, 3.14159265f),
    P("AHRS_TRIM_X", trim_x, 0.0f, -0.1745f, 0.1745f),
    P("AHRS_TRIM_Y", trim_y, 0.0f, -0.1745f, 0.1745f),
    P("INAV_TC_Z", inav_tc_z, 1.0f, 0.2f, 20.0f),
};

#define PARAM_COUNT ((int)(sizeof param_table / sizeof param_table[0]))

static float *field_of(flight_params_t *p, uint8_t offset)
{
    return (float *)(void *)((char *)p + offset);
}

static bool entry_at(int index, param_entry_t *e)
{
    if (index < 0 || index >= PARAM_COUNT)
        return false;
    rom_memcpy(e, &param_table[index], sizeof *e);
    return true;
}

int flight_param_count(void)
{
    return PARAM_COUNT;
}

void flight_params_default(flight_params_t *p)
{
    param_entry_t e;
    memset(p, 0, sizeof *p);
    for (int i = 0; entry_at(i, &e); i++)
        *field_of(p, e.offset) = e.def;
}

int flight_param_find(const char *name)
{
    if (!name)
        return -1;
    for (int i = 0; i < PARAM_COUNT; i++)
        if (rom_strncmp(name, param_table[i].name, FLIGHT_PARAM_NAME_LEN) == 0)
            return i;
    return -1;
}

bool flight_param_info(int index, flight_param_info_t *info)
{
    param_entry_t e;
    if (!entry_at(index, &e))
        return false;
    memcpy(info->name, e.name, sizeof info->name);
    info->def = e.def;
    info->min = e.min;
    info->max = e.max;
    return true;
}

flight_param_result_t flight_param_get(const flight_t *f, int index, float *value)
{
    param_entry_t e;
    if (!entry_at(index, &e))
        return FLIGHT_PARAM_UNKNOWN;
    *value = *field_of((flight_params_t *)(void *)&f->params, e.offset);
    return FLIGHT_PARAM_OK;
}

/* The output limits must keep an armed range: idle below full, the ceiling at or above
 * idle. Checked on the would-be set so a rejected value changes nothing. */
static bool limits_consistent(const flight_params_t *p)
{
    return p->pwm_min < p->pwm_max && p->pwm_ceil >= p->pwm_min;
}

flight_param_result_t flight_param_set(flight_t *f, int index, float value)
{
    param_entry_t e;
    if (!entry_at(index, &e))
        return FLIGHT_PARAM_UNKNOWN;
    if (value != value || value > FLT_MAX || value < -FLT_MAX)
        return FLIGHT_PARAM_NOT_FINITE;
    if (value < e.min || value > e.max)
        return FLIGHT_PARAM_OUT_OF_RANGE;
    /* a count of frames: 2.5 would silently mean 3 (frames_in_window >= it) */
    if (e.offset == offsetof(flight_params_t, arm_min_frames) &&
        value != (float)(uint8_t)value)
        return FLIGHT_PARAM_NOT_WHOLE;
    flight_params_t trial = f->params;
    *field_of(&trial, e.offset) = value;
    if (!limits_consistent(&trial))
        return FLIGHT_PARAM_INCONSISTENT;
    flight_run_deferred(f); /* the first frame's control, on the gains it had (flight.c) */
    f->params = trial;
    return FLIGHT_PARAM_OK;
}

flight_param_result_t flight_param_get_by_name(const flight_t *f, const char *name,
                                               float *value)
{
    return flight_param_get(f, flight_param_find(name), value);
}

flight_param_result_t flight_param_set_by_name(flight_t *f, const char *name, float value)
{
    return flight_param_set(f, flight_param_find(name), value);
}

const char *flight_param_result_str(flight_param_result_t r)
{
    switch (r) {
    case FLIGHT_PARAM_OK: return "ok";
    case FLIGHT_PARAM_UNKNOWN: return "unknown parameter";
    /* the board says "bad parameter NAME reason" in a 50-character STATUSTEXT: a
     * reason fits beside the longest name (15) */
    case FLIGHT_PARAM_NOT_FINITE: return "not a finite number";
    case FLIGHT_PARAM_OUT_OF_RANGE: return "value out of range";
    case FLIGHT_PARAM_INCONSISTENT:
        return "needs CEIL>=MIN<MAX"; /* only of MOT_PWM_MIN/MAX/CEIL (12) */
    case FLIGHT_PARAM_NOT_WHOLE: return "not a whole number";
    }
    return "?";
}
