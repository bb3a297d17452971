/* sil.h — board `none`: the portable flight code (firmware_shim/flight) compiled for
 * the host and called directly, software in the loop. Converts between the run's
 * double-precision world and the flight code's float structs, and owns its gains. */
#ifndef HILBENCH_SIL_H
#define HILBENCH_SIL_H

#include <jansson.h>
#include <stddef.h>

#include "experiment.h"
#include "sample.h"
#include "sensors.h"

typedef struct sil sil_t;

/* Is name a flight gain, and value acceptable for it? 0, or -1 with a reason
 * (err says "unknown" with errno-free text when the name is not a gain: *known = 0). */
int sil_param_check(const char *name, double value, int *known, char *err, size_t errlen);

/* The flight code with its default gains, then overrides ({name: value}), armed. */
sil_t *sil_new(const json_t *overrides, char *err, size_t errlen);
/* The gains as used: {name: value}. Caller owns the reference. */
json_t *sil_gains_json(const sil_t *s);
/* One flight_step: motor pulse widths out, the estimate into the sample's est_*. */
void sil_step(sil_t *s, const sensor_frame_t *frame, const exp_setpoint_t *sp,
              double pwm_us[AIRFRAME_MOTORS], sample_t *row);
void sil_free(sil_t *s);

#endif
