/* sensors.h — synthetic sensors from the plant's truth.
 *
 * Accelerometer (specific force, FRD, m/s^2), gyro (rad/s), magnetometer (gauss, the
 * earth field at home, default San Juan PR), barometer (standard atmosphere, hPa) and
 * GPS, each with noise and a bias from a seeded generator. With noise off every value
 * equals the truth exactly. The values are what goes into HIL_SENSOR / HIL_GPS. */
#ifndef HILBENCH_SENSORS_H
#define HILBENCH_SENSORS_H

#include <stdbool.h>
#include <stdint.h>

#include "plant.h"

typedef struct sensor_frame {
    uint64_t time_us;
    double acc_ms2[3], gyro_rads[3], mag_ga[3];
    double abs_pressure_hpa, pressure_alt_m, temperature_c;
    /* GPS */
    double lat_deg, lon_deg, gps_alt_m, vel_ned_ms[3];
} sensor_frame_t;

typedef struct sensors_config {
    bool noise;
    uint64_t seed;
    double home_lat_deg, home_lon_deg, home_alt_m; /* default: Polytechnic University of Puerto Rico, San Juan */
} sensors_config_t;

typedef struct sensors sensors_t; /* opaque: generator and bias state */

void sensors_default_config(sensors_config_t *cfg);
sensors_t *sensors_new(const sensors_config_t *cfg);
void sensors_free(sensors_t *s);
void sensors_synth(sensors_t *s, const plant_t *p, sensor_frame_t *out);

#endif
