/* mavlink_flash.h — where the codec's constant tables live, and how they are read.
 *
 * On the AVR the message table would otherwise be copied into the 8 KB of SRAM at
 * start-up, so it is kept in flash (PROGMEM) and read with pgm_read_*; on the host
 * the same macros are plain reads. Internal to the codec. */
#ifndef MAVLINK_FLASH_H
#define MAVLINK_FLASH_H

#include <stdint.h>
#include <string.h>

#ifdef __AVR__
#include <avr/pgmspace.h>
#define MAVLINK_FLASH PROGMEM
#define MAVLINK_FLASH_U8(p) pgm_read_byte(p)
#define MAVLINK_FLASH_U16(p) pgm_read_word(p)
#define MAVLINK_FLASH_COPY(dst, src, n) memcpy_P((dst), (src), (n))
#else
#define MAVLINK_FLASH
#define MAVLINK_FLASH_U8(p) (*(const uint8_t *)(p))
#define MAVLINK_FLASH_U16(p) (*(const uint16_t *)(p))
#define MAVLINK_FLASH_COPY(dst, src, n) memcpy((dst), (src), (n))
#endif

#endif
