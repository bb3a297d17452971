/* bench_mavlink_avr_cycles_main.c — codec workloads on the ATmega2560, marked for timing.
 *
 * Runs on simavr under bench_mavlink_avr_cycles: before and after each workload it
 * writes a marker to GPIOR0, where the host reads the exact cycle counter. Workloads
 * (REPS times each): encode a v1 HIL_SENSOR; parse (byte by byte) and decode one;
 * encode a v1 SERVO_OUTPUT_RAW; parse and decode one. Ends with cli; sleep. */
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <string.h>

#include "mavlink/mavlink.h"

#define REPS 100

static mavlink_parser_t parser;
static uint8_t frame_buf[MAVLINK_MAX_FRAME_LEN];
static uint8_t rx_frame[MAVLINK_MAX_FRAME_LEN];
static mavlink_hil_sensor_t sensor;
static mavlink_servo_output_raw_t servo;
volatile uint8_t sink;

static void mark(uint8_t m)
{
    GPIOR0 = m;
}

static uint8_t parse_all(const uint8_t *bytes, uint8_t n)
{
    uint8_t got = 0;
    for (uint8_t i = 0; i < n; i++) {
        const mavlink_frame_t *f = mavlink_parse_byte(&parser, bytes[i]);
        if (f && (mavlink_decode_hil_sensor(f, &sensor) || mavlink_decode_servo_output_raw(f, &servo)))
            got++;
    }
    return got;
}

int main(void)
{
    mavlink_sender_t tx = {1, 1, 1, 0};
    mavlink_parser_init(&parser);
    sensor.time_usec = 123456;
    sensor.zacc = -9.80665f;
    sensor.abs_pressure = 1013.25f;
    sensor.fields_updated = 0x1FFF;
    servo.time_usec = 123456;
    servo.servo1_raw = servo.servo2_raw = servo.servo3_raw = servo.servo4_raw = 1100;

    mark(1);
    for (uint8_t r = 0; r < REPS; r++)
        sink = (uint8_t)mavlink_encode_hil_sensor(&tx, &sensor, frame_buf);
    mark(2);
    uint8_t n = (uint8_t)mavlink_encode_hil_sensor(&tx, &sensor, rx_frame);
    mark(3);
    for (uint8_t r = 0; r < REPS; r++)
        sink = parse_all(rx_frame, n);
    mark(4);
    for (uint8_t r = 0; r < REPS; r++)
        sink = (uint8_t)mavlink_encode_servo_output_raw(&tx, &servo, frame_buf);
    mark(5);
    n = (uint8_t)mavlink_encode_servo_output_raw(&tx, &servo, rx_frame);
    mark(6);
    for (uint8_t r = 0; r < REPS; r++)
        sink = parse_all(rx_frame, n);
    mark(7);
    cli();
    sleep_mode();
    for (;;) {
    }
}
