/* mavlink_table.c — the message table: one row of facts per message, in flash.
 *
 * Generated entirely from mavlink_defs.h: per message an array of field descriptors
 * (type, count, struct offset) in wire order, then one row with id, CRC_EXTRA, base
 * and full payload lengths. Framing, packing and unpacking all read these rows and
 * nothing else, so a message is described exactly once. */
#include "mavlink.h"
#include "mavlink_flash.h"

/* offsets and struct sizes are stored in one byte each */
#define MAVLINK_SIZE_CHECK_(NAME, name, id, crc)                                    \
    typedef char mavlink_size_ok_##name[sizeof(mavlink_##name##_t) < 256 ? 1 : -1];
MAVLINK_MESSAGES(MAVLINK_SIZE_CHECK_)

#define FIELD_S_(M, t, n) {MAVLINK_KIND_##t, 1, offsetof(mavlink_##M##_t, n)},
#define FIELD_A_(M, t, n, c) {MAVLINK_KIND_##t, c, offsetof(mavlink_##M##_t, n)},
#define FIELDS_(NAME, name, id, crc)                                                \
    static const mavlink_field_t fields_##name[] MAVLINK_FLASH = {                  \
        MAVLINK_FIELDS_##name(FIELD_S_, FIELD_A_, name)                             \
        MAVLINK_EXT_##name(FIELD_S_, FIELD_A_, name)};
MAVLINK_MESSAGES(FIELDS_)

#define ROW_(NAME, name, id, crc)                                                   \
    {id, crc, MAVLINK_MSG_##NAME##_BASE_LEN, MAVLINK_MSG_##NAME##_FULL_LEN,         \
     sizeof(fields_##name) / sizeof(fields_##name[0]), sizeof(mavlink_##name##_t),  \
     fields_##name},
static const mavlink_msg_info_t msg_table[] MAVLINK_FLASH = {MAVLINK_MESSAGES(ROW_)};

#define MSG_COUNT (sizeof(msg_table) / sizeof(msg_table[0]))

static const uint8_t type_sizes[] MAVLINK_FLASH = {1, 1, 1, 2, 2, 4, 4, 8, 8, 4};

uint8_t mavlink_msg_count(void)
{
    return (uint8_t)MSG_COUNT;
}

bool mavlink_msg_info_at(uint8_t index, mavlink_msg_info_t *info)
{
    if (index >= MSG_COUNT)
        return false;
    MAVLINK_FLASH_COPY(info, &msg_table[index], sizeof(*info));
    return true;
}

/* Binary search on the ids alone (the table is sorted by id, a unit test checks it);
 * the row is copied out of flash once, when found. */
bool mavlink_msg_info(uint32_t msgid, mavlink_msg_info_t *info)
{
    uint8_t lo = 0, hi = (uint8_t)MSG_COUNT;
    while (lo < hi) {
        uint8_t mid = (uint8_t)((lo + hi) / 2);
        uint16_t id = MAVLINK_FLASH_U16(&msg_table[mid].msgid);
        if (id == msgid)
            return mavlink_msg_info_at(mid, info);
        if (id < msgid)
            lo = (uint8_t)(mid + 1);
        else
            hi = mid;
    }
    return false;
}

void mavlink_msg_field(const mavlink_msg_info_t *info, uint8_t i, mavlink_field_t *field)
{
    MAVLINK_FLASH_COPY(field, &info->fields[i], sizeof(*field));
}

uint8_t mavlink_type_size(uint8_t type)
{
    return type < sizeof(type_sizes) ? MAVLINK_FLASH_U8(&type_sizes[type]) : 0;
}
