/* mav_out.h — everything the firmware sends, as MAVLink v1 frames on UART0.
 *
 * A frame is queued whole or not at all. SERVO_OUTPUT_RAW (the lockstep answer) may
 * use the whole TX ring; everything else must leave room for two answers, so that a
 * parameter dump or a burst of STATUSTEXT can never delay or drop an answer. */
#ifndef MAV_OUT_H
#define MAV_OUT_H

#include <stdbool.h>
#include <stdint.h>

#include "flight/flight.h"
#include "mavlink/mavlink.h"

#define MAV_SYSID 1
#define MAV_COMPID 1 /* MAV_COMP_ID_AUTOPILOT1 */

void mav_out_init(void);
bool mav_send_servo_output_raw(uint32_t time_usec, const uint16_t pwm_us[4]);
bool mav_send_heartbeat(bool armed, bool failsafe);
bool mav_send_attitude(uint32_t time_boot_ms, const float rpy_rad[3], const float rate_rads[3]);
bool mav_send_local_position_ned(uint32_t time_boot_ms, float alt_m, float climb_ms);
bool mav_send_command_ack(uint16_t command, uint8_t result);
bool mav_send_param_value(const flight_t *f, int index); /* name and value from the flight code */
bool mav_send_statustext(uint8_t severity, const char *text);
bool mav_send_statustext_P(uint8_t severity, const char *text_in_flash);
bool mav_can_send(uint8_t frame_len); /* room for a low-priority frame */

#endif
