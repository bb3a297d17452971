/* mavlink_crc.c — the X.25 CRC (CRC-16/MCRF4XX) that MAVLink frames end with.
 *
 * Computed a byte at a time without a table: 256 words of table would cost 512 bytes
 * of AVR flash for a link that carries at most ~12 kB/s. */
#include "mavlink.h"

uint16_t mavlink_crc_accumulate(uint16_t crc, uint8_t byte)
{
    uint8_t tmp = (uint8_t)(byte ^ (uint8_t)(crc & 0xFF));
    tmp = (uint8_t)(tmp ^ (uint8_t)(tmp << 4));
    return (uint16_t)((crc >> 8) ^ ((uint16_t)tmp << 8) ^ ((uint16_t)tmp << 3) ^ (tmp >> 4));
}

uint16_t mavlink_crc_buffer(uint16_t crc, const uint8_t *data, size_t len)
{
    while (len--)
        crc = mavlink_crc_accumulate(crc, *data++);
    return crc;
}
