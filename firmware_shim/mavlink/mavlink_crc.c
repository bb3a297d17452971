/* mavlink_crc.c — the X.25 CRC (CRC-16/MCRF4XX) that MAVLink frames end with.
 *
 * Computed a byte at a time without a table: 256 words of table would cost 512 bytes
 * of AVR flash for a link that carries at most ~12 kB/s. On the AVR, avr-libc's
 * inline-assembly version of the same CRC is used (about 4x fewer cycles). */
#include "mavlink.h"

#ifdef __AVR__
#include <util/crc16.h>
#endif

uint16_t mavlink_crc_accumulate(uint16_t crc, uint8_t byte)
{
#ifdef __AVR__
    /* avr-libc's hand-written CRC-CCITT (reflected 0x8408) is this very CRC */
    return _crc_ccitt_update(crc, byte);
#else
    uint8_t tmp = (uint8_t)(byte ^ (uint8_t)(crc & 0xFF));
    tmp = (uint8_t)(tmp ^ (uint8_t)(tmp << 4));
    return (uint16_t)((crc >> 8) ^ ((uint16_t)tmp << 8) ^ ((uint16_t)tmp << 3) ^ (tmp >> 4));
#endif
}

uint16_t mavlink_crc_buffer(uint16_t crc, const uint8_t *data, size_t len)
{
    while (len--)
        crc = mavlink_crc_accumulate(crc, *data++);
    return crc;
}
