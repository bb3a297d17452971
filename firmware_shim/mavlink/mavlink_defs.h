/* mavlink_defs.h — the one place where the bench's MAVLink messages are written down.
 *
 * Every fact about a message lives here once, as X-macros: its name, id and CRC_EXTRA
 * in MAVLINK_MESSAGES, its fields in MAVLINK_FIELDS_<name> (base fields) and
 * MAVLINK_EXT_<name> (extension fields). mavlink.h turns these into typed structs and
 * lengths, mavlink_table.c into the flash table that drives framing and (un)packing,
 * mavlink_names.h into field names for host tools, and a unit test recomputes each
 * CRC_EXTRA from the names and types below, so a typo here cannot go unnoticed.
 *
 * Source: common.xml of the mavlink/mavlink repository (cross-checked against
 * node-mavlink's mavlink-mappings). Base fields are listed in WIRE order, which is
 * common.xml's order stably sorted by type size (largest first), because that order
 * is what both the payload layout and CRC_EXTRA follow; extension fields keep their
 * common.xml order and are never reordered. Names are exactly those of common.xml.
 *
 * S(M, type, name) is a scalar field, A(M, type, name, count) an array (M is the
 * message's lower-case name, passed through for offsetof); types are tokens
 * u8 i8 u16 i16 u32 i32 u64 i64 f32 ch (char). The list must stay sorted by id. */
#ifndef MAVLINK_DEFS_H
#define MAVLINK_DEFS_H

/* X(NAME, name, id, crc_extra) */
#define MAVLINK_MESSAGES(X)                                                        \
    X(HEARTBEAT, heartbeat, 0, 50)                                                 \
    X(SYS_STATUS, sys_status, 1, 124)                                              \
    X(SYSTEM_TIME, system_time, 2, 137)                                            \
    X(PARAM_REQUEST_LIST, param_request_list, 21, 159)                             \
    X(PARAM_VALUE, param_value, 22, 220)                                           \
    X(PARAM_SET, param_set, 23, 168)                                               \
    X(ATTITUDE, attitude, 30, 39)                                                  \
    X(LOCAL_POSITION_NED, local_position_ned, 32, 185)                             \
    X(SERVO_OUTPUT_RAW, servo_output_raw, 36, 222)                                 \
    X(MANUAL_CONTROL, manual_control, 69, 243)                                     \
    X(COMMAND_LONG, command_long, 76, 152)                                         \
    X(COMMAND_ACK, command_ack, 77, 143)                                           \
    X(SET_ATTITUDE_TARGET, set_attitude_target, 82, 49)                            \
    X(SET_POSITION_TARGET_LOCAL_NED, set_position_target_local_ned, 84, 143)       \
    X(HIL_ACTUATOR_CONTROLS, hil_actuator_controls, 93, 47)                        \
    X(HIL_SENSOR, hil_sensor, 107, 108)                                            \
    X(TIMESYNC, timesync, 111, 34)                                                 \
    X(HIL_GPS, hil_gps, 113, 124)                                                  \
    X(HIL_STATE_QUATERNION, hil_state_quaternion, 115, 4)                          \
    X(STATUSTEXT, statustext, 253, 83)

/* mavlink_version is uint8_t_mavlink_version in common.xml: a plain uint8_t on the
 * wire (and in CRC_EXTRA); senders put 3 there. */
#define MAVLINK_FIELDS_heartbeat(S, A, M)                                          \
    S(M, u32, custom_mode) S(M, u8, type) S(M, u8, autopilot) S(M, u8, base_mode)  \
    S(M, u8, system_status) S(M, u8, mavlink_version)
#define MAVLINK_EXT_heartbeat(S, A, M)

#define MAVLINK_FIELDS_sys_status(S, A, M)                                         \
    S(M, u32, onboard_control_sensors_present)                                     \
    S(M, u32, onboard_control_sensors_enabled)                                     \
    S(M, u32, onboard_control_sensors_health)                                      \
    S(M, u16, load) S(M, u16, voltage_battery) S(M, i16, current_battery)          \
    S(M, u16, drop_rate_comm) S(M, u16, errors_comm) S(M, u16, errors_count1)      \
    S(M, u16, errors_count2) S(M, u16, errors_count3) S(M, u16, errors_count4)     \
    S(M, i8, battery_remaining)
#define MAVLINK_EXT_sys_status(S, A, M)                                            \
    S(M, u32, onboard_control_sensors_present_extended)                            \
    S(M, u32, onboard_control_sensors_enabled_extended)                            \
    S(M, u32, onboard_control_sensors_health_extended)

#define MAVLINK_FIELDS_system_time(S, A, M)                                        \
    S(M, u64, time_unix_usec) S(M, u32, time_boot_ms)
#define MAVLINK_EXT_system_time(S, A, M)

#define MAVLINK_FIELDS_param_request_list(S, A, M)                                 \
    S(M, u8, target_system) S(M, u8, target_component)
#define MAVLINK_EXT_param_request_list(S, A, M)

/* param_id: 16 chars, NUL-terminated only when shorter than 16. */
#define MAVLINK_FIELDS_param_value(S, A, M)                                        \
    S(M, f32, param_value) S(M, u16, param_count) S(M, u16, param_index)           \
    A(M, ch, param_id, 16) S(M, u8, param_type)
#define MAVLINK_EXT_param_value(S, A, M)

#define MAVLINK_FIELDS_param_set(S, A, M)                                          \
    S(M, f32, param_value) S(M, u8, target_system) S(M, u8, target_component)      \
    A(M, ch, param_id, 16) S(M, u8, param_type)
#define MAVLINK_EXT_param_set(S, A, M)

#define MAVLINK_FIELDS_attitude(S, A, M)                                           \
    S(M, u32, time_boot_ms) S(M, f32, roll) S(M, f32, pitch) S(M, f32, yaw)        \
    S(M, f32, rollspeed) S(M, f32, pitchspeed) S(M, f32, yawspeed)
#define MAVLINK_EXT_attitude(S, A, M)

/* The board's altitude estimate: z = -alt_m, vz = -climb_ms (it estimates no x, y). */
#define MAVLINK_FIELDS_local_position_ned(S, A, M)                                 \
    S(M, u32, time_boot_ms) S(M, f32, x) S(M, f32, y) S(M, f32, z) S(M, f32, vx)   \
    S(M, f32, vy) S(M, f32, vz)
#define MAVLINK_EXT_local_position_ned(S, A, M)

#define MAVLINK_FIELDS_servo_output_raw(S, A, M)                                   \
    S(M, u32, time_usec) S(M, u16, servo1_raw) S(M, u16, servo2_raw)               \
    S(M, u16, servo3_raw) S(M, u16, servo4_raw) S(M, u16, servo5_raw)              \
    S(M, u16, servo6_raw) S(M, u16, servo7_raw) S(M, u16, servo8_raw) S(M, u8, port)
#define MAVLINK_EXT_servo_output_raw(S, A, M)                                      \
    S(M, u16, servo9_raw) S(M, u16, servo10_raw) S(M, u16, servo11_raw)            \
    S(M, u16, servo12_raw) S(M, u16, servo13_raw) S(M, u16, servo14_raw)           \
    S(M, u16, servo15_raw) S(M, u16, servo16_raw)

#define MAVLINK_FIELDS_manual_control(S, A, M)                                     \
    S(M, i16, x) S(M, i16, y) S(M, i16, z) S(M, i16, r) S(M, u16, buttons) S(M, u8, target)
#define MAVLINK_EXT_manual_control(S, A, M)                                        \
    S(M, u16, buttons2) S(M, u8, enabled_extensions) S(M, i16, s) S(M, i16, t)     \
    S(M, i16, aux1) S(M, i16, aux2) S(M, i16, aux3) S(M, i16, aux4) S(M, i16, aux5) \
    S(M, i16, aux6)

#define MAVLINK_FIELDS_command_long(S, A, M)                                       \
    S(M, f32, param1) S(M, f32, param2) S(M, f32, param3) S(M, f32, param4)        \
    S(M, f32, param5) S(M, f32, param6) S(M, f32, param7) S(M, u16, command)       \
    S(M, u8, target_system) S(M, u8, target_component) S(M, u8, confirmation)
#define MAVLINK_EXT_command_long(S, A, M)

#define MAVLINK_FIELDS_command_ack(S, A, M)                                        \
    S(M, u16, command) S(M, u8, result)
#define MAVLINK_EXT_command_ack(S, A, M)                                           \
    S(M, u8, progress) S(M, i32, result_param2) S(M, u8, target_system)            \
    S(M, u8, target_component)

#define MAVLINK_FIELDS_set_attitude_target(S, A, M)                                \
    S(M, u32, time_boot_ms) A(M, f32, q, 4) S(M, f32, body_roll_rate)              \
    S(M, f32, body_pitch_rate) S(M, f32, body_yaw_rate) S(M, f32, thrust)          \
    S(M, u8, target_system) S(M, u8, target_component) S(M, u8, type_mask)
#define MAVLINK_EXT_set_attitude_target(S, A, M)                                   \
    A(M, f32, thrust_body, 3)

#define MAVLINK_FIELDS_set_position_target_local_ned(S, A, M)                      \
    S(M, u32, time_boot_ms) S(M, f32, x) S(M, f32, y) S(M, f32, z) S(M, f32, vx)   \
    S(M, f32, vy) S(M, f32, vz) S(M, f32, afx) S(M, f32, afy) S(M, f32, afz) S(M, f32, yaw) \
    S(M, f32, yaw_rate) S(M, u16, type_mask) S(M, u8, target_system)               \
    S(M, u8, target_component) S(M, u8, coordinate_frame)
#define MAVLINK_EXT_set_position_target_local_ned(S, A, M)

#define MAVLINK_FIELDS_hil_actuator_controls(S, A, M)                              \
    S(M, u64, time_usec) S(M, u64, flags) A(M, f32, controls, 16) S(M, u8, mode)
#define MAVLINK_EXT_hil_actuator_controls(S, A, M)

#define MAVLINK_FIELDS_hil_sensor(S, A, M)                                         \
    S(M, u64, time_usec) S(M, f32, xacc) S(M, f32, yacc) S(M, f32, zacc)           \
    S(M, f32, xgyro) S(M, f32, ygyro) S(M, f32, zgyro) S(M, f32, xmag) S(M, f32, ymag) \
    S(M, f32, zmag) S(M, f32, abs_pressure) S(M, f32, diff_pressure)               \
    S(M, f32, pressure_alt) S(M, f32, temperature) S(M, u32, fields_updated)
#define MAVLINK_EXT_hil_sensor(S, A, M)                                            \
    S(M, u8, id)

#define MAVLINK_FIELDS_timesync(S, A, M)                                           \
    S(M, i64, tc1) S(M, i64, ts1)
#define MAVLINK_EXT_timesync(S, A, M)                                              \
    S(M, u8, target_system) S(M, u8, target_component)

#define MAVLINK_FIELDS_hil_gps(S, A, M)                                            \
    S(M, u64, time_usec) S(M, i32, lat) S(M, i32, lon) S(M, i32, alt) S(M, u16, eph) \
    S(M, u16, epv) S(M, u16, vel) S(M, i16, vn) S(M, i16, ve) S(M, i16, vd) S(M, u16, cog) \
    S(M, u8, fix_type) S(M, u8, satellites_visible)
#define MAVLINK_EXT_hil_gps(S, A, M)                                               \
    S(M, u8, id) S(M, u16, yaw)

#define MAVLINK_FIELDS_hil_state_quaternion(S, A, M)                               \
    S(M, u64, time_usec) A(M, f32, attitude_quaternion, 4) S(M, f32, rollspeed)    \
    S(M, f32, pitchspeed) S(M, f32, yawspeed) S(M, i32, lat) S(M, i32, lon)        \
    S(M, i32, alt) S(M, i16, vx) S(M, i16, vy) S(M, i16, vz) S(M, u16, ind_airspeed) \
    S(M, u16, true_airspeed) S(M, i16, xacc) S(M, i16, yacc) S(M, i16, zacc)
#define MAVLINK_EXT_hil_state_quaternion(S, A, M)

/* text: 50 chars, NUL-terminated only when shorter than 50. */
#define MAVLINK_FIELDS_statustext(S, A, M)                                         \
    S(M, u8, severity) A(M, ch, text, 50)
#define MAVLINK_EXT_statustext(S, A, M)                                            \
    S(M, u16, id) S(M, u8, chunk_seq)

/* Per type token: C type, wire size, common.xml type name (for CRC_EXTRA), kind. */
#define MAVLINK_CTYPE_u8  uint8_t
#define MAVLINK_CTYPE_i8  int8_t
#define MAVLINK_CTYPE_u16 uint16_t
#define MAVLINK_CTYPE_i16 int16_t
#define MAVLINK_CTYPE_u32 uint32_t
#define MAVLINK_CTYPE_i32 int32_t
#define MAVLINK_CTYPE_u64 uint64_t
#define MAVLINK_CTYPE_i64 int64_t
#define MAVLINK_CTYPE_f32 float
#define MAVLINK_CTYPE_ch  char

#define MAVLINK_SIZE_u8  1
#define MAVLINK_SIZE_i8  1
#define MAVLINK_SIZE_u16 2
#define MAVLINK_SIZE_i16 2
#define MAVLINK_SIZE_u32 4
#define MAVLINK_SIZE_i32 4
#define MAVLINK_SIZE_u64 8
#define MAVLINK_SIZE_i64 8
#define MAVLINK_SIZE_f32 4
#define MAVLINK_SIZE_ch  1

#define MAVLINK_XMLTYPE_u8  "uint8_t"
#define MAVLINK_XMLTYPE_i8  "int8_t"
#define MAVLINK_XMLTYPE_u16 "uint16_t"
#define MAVLINK_XMLTYPE_i16 "int16_t"
#define MAVLINK_XMLTYPE_u32 "uint32_t"
#define MAVLINK_XMLTYPE_i32 "int32_t"
#define MAVLINK_XMLTYPE_u64 "uint64_t"
#define MAVLINK_XMLTYPE_i64 "int64_t"
#define MAVLINK_XMLTYPE_f32 "float"
#define MAVLINK_XMLTYPE_ch  "char"

#define MAVLINK_KIND_u8  MAVLINK_TYPE_U8
#define MAVLINK_KIND_i8  MAVLINK_TYPE_I8
#define MAVLINK_KIND_u16 MAVLINK_TYPE_U16
#define MAVLINK_KIND_i16 MAVLINK_TYPE_I16
#define MAVLINK_KIND_u32 MAVLINK_TYPE_U32
#define MAVLINK_KIND_i32 MAVLINK_TYPE_I32
#define MAVLINK_KIND_u64 MAVLINK_TYPE_U64
#define MAVLINK_KIND_i64 MAVLINK_TYPE_I64
#define MAVLINK_KIND_f32 MAVLINK_TYPE_F32
#define MAVLINK_KIND_ch  MAVLINK_TYPE_CHAR

#endif
