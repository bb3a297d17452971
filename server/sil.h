/* sil.h — board `none`: the portable flight code (firmware_shim/flight) compiled for
 * the host and called directly, software in the loop. Converts between the run's
 * double-precision world and the flight code's float structs, and owns its gains. */
#ifndef HILBENCH_SIL_H
#define HILBENCH_SIL_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "experiment.h"
#include "sample.h"
#include "sensors.h"

typedef struct sil sil_t;

/* Is name a flight gain (the flight code's parameter table, case-insensitive: --set
 * ATC_RAT_RLL_P=0.05), and value within its range? 0, or -1 with a reason; *known
 * says whether the name is a gain at all. */
int sil_param_check(const char *name, double value, int *known, char *err, size_t errlen);

/* Is the gain a count that takes whole numbers only (ARM_MIN_FRAMES)? */
bool sil_param_integer(const char *name);
/* The float as the shortest decimal that reads back as it (0.1f is 0.1): how a bound
 * is shown, so that the number shown is accepted. */
double sil_float_shortest(float v);

/* A flight gain's default (case-insensitive name), NaN when there is no such gain. */
double sil_param_default(const char *name);
/* The lowest rate at which the frames sil_arm streams give the flight code the
 * arm_min_frames frames (ARM_MIN_FRAMES) it wants in its 100 ms window to arm: a step
 * of at most 100 ms / (ceil(arm_min_frames) - 1), 40 Hz for the default 5. At this
 * rate or above, sil_rate_can_arm, and the arming check passes. */
bool sil_rate_can_arm(double rate_hz, double arm_min_frames);
double sil_min_arm_rate_hz(double arm_min_frames);

/* The flight code with its default gains, COMPASS_DEC from the sensors' earth field,
 * then overrides ({name: value}), then MOT_THST_HOVER from the airframe unless
 * overridden. NULL with a reason if an override is refused. The HIL runner can use
 * the same call to get the gains to push to a board (sil_gains_json). */
sil_t *sil_new(const json_t *overrides, const airframe_t *af,
               const sensors_config_t *sensors_cfg, char *err, size_t errlen);
/* Before the run: stream frames of the plant as it starts (frozen) for a few steps,
 * as a board gets them before arming, then arm. The altitude reference is the
 * plant's altitude at arming; sil_step translates setpoints and estimates to the
 * world's altitude. 0, or -1 with the flight code's reason. */
int sil_arm(sil_t *s, sensors_t *sensors, const plant_t *plant, double step_dt_s,
            char *err, size_t errlen);
/* The gains as used: {name: value}. Caller owns the reference. */
json_t *sil_gains_json(const sil_t *s);
/* One flight_step: pulse widths out by quad X output (ArduCopter order, not the
 * airframe's: run_command_outputs maps them), the estimate into the sample's est_*. */
void sil_step(sil_t *s, const sensor_frame_t *frame, const exp_setpoint_t *sp,
              double pwm_us[AIRFRAME_MOTORS], sample_t *row);
void sil_free(sil_t *s);

#endif
