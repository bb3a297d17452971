/* mavlink_crc_step.h — one step of the X.25 CRC, inline, for the codec's hot loops.
 *
 * The parser runs this once per received byte; as an inline function it costs no
 * call on the AVR, where avr-libc's hand-written CRC-CCITT (reflected 0x8408, the
 * very CRC MAVLink uses) does the work. mavlink_crc.c wraps it as the public API.
 * Internal to the codec. */
#ifndef MAVLINK_CRC_STEP_H
#define MAVLINK_CRC_STEP_H

#include <stdint.h>

#ifdef __AVR__
#include <util/crc16.h>
#endif

static inline uint16_t mavlink_crc_step(uint16_t crc, uint8_t byte)
{
#ifdef __AVR__
    return _crc_ccitt_update(crc, byte);
#else
    uint8_t tmp = (uint8_t)(byte ^ (uint8_t)(crc & 0xFF));
    tmp = (uint8_t)(tmp ^ (uint8_t)(tmp << 4));
    return (uint16_t)((crc >> 8) ^ ((uint16_t)tmp << 8) ^ ((uint16_t)tmp << 3) ^ (tmp >> 4));
#endif
}

#endif
