/* mavlink_crc.c — the X.25 CRC (CRC-16/MCRF4XX) that MAVLink frames end with.
 *
 * Computed a byte at a time without a table: 256 words of table would cost 512 bytes
 * of AVR flash for a link that carries at most ~12 kB/s. The step itself lives in
 * mavlink_crc_step.h so the parser can inline it. */
#include "mavlink.h"
#include "mavlink_crc_step.h"

uint16_t mavlink_crc_accumulate(uint16_t crc, uint8_t byte)
{
    return mavlink_crc_step(crc, byte);
}

uint16_t mavlink_crc_buffer(uint16_t crc, const uint8_t *data, size_t len)
{
    while (len--)
        crc = mavlink_crc_step(crc, *data++);
    return crc;
}
