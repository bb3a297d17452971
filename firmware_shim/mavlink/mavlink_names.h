/* mavlink_names.h — message and field names as common.xml spells them, for host tools.
 *
 * Host-only (tests, the interop helper, the fuzz seed generator): the AVR build never
 * includes it, so the strings cost no flash or SRAM there. Generated from
 * mavlink_defs.h like everything else; index i of a message's names is field i of its
 * table row (wire order, extensions last). */
#ifndef MAVLINK_NAMES_H
#define MAVLINK_NAMES_H

#include <string.h>

#include "mavlink.h"

typedef struct mavlink_field_name {
    const char *name;
    const char *xml_type; /* element type as common.xml writes it, e.g. "uint16_t" */
    uint8_t extension;
} mavlink_field_name_t;

#define MAVLINK_NAME_S_(M, t, n) {#n, MAVLINK_XMLTYPE_##t, 0},
#define MAVLINK_NAME_A_(M, t, n, c) {#n, MAVLINK_XMLTYPE_##t, 0},
#define MAVLINK_NAME_ES_(M, t, n) {#n, MAVLINK_XMLTYPE_##t, 1},
#define MAVLINK_NAME_EA_(M, t, n, c) {#n, MAVLINK_XMLTYPE_##t, 1},
#define MAVLINK_NAMES_(NAME, name, id, crc)                                         \
    static const mavlink_field_name_t mavlink_field_names_##name[] = {              \
        MAVLINK_FIELDS_##name(MAVLINK_NAME_S_, MAVLINK_NAME_A_, name)               \
        MAVLINK_EXT_##name(MAVLINK_NAME_ES_, MAVLINK_NAME_EA_, name)};
MAVLINK_MESSAGES(MAVLINK_NAMES_)

typedef struct mavlink_msg_name {
    uint32_t msgid;
    const char *name;
    const mavlink_field_name_t *fields;
} mavlink_msg_name_t;

#define MAVLINK_MSG_NAME_(NAME, name, id, crc) {id, #NAME, mavlink_field_names_##name},
static const mavlink_msg_name_t mavlink_msg_names[] = {MAVLINK_MESSAGES(MAVLINK_MSG_NAME_)};

static inline const mavlink_msg_name_t *mavlink_msg_name_by_id(uint32_t msgid)
{
    for (size_t i = 0; i < sizeof(mavlink_msg_names) / sizeof(mavlink_msg_names[0]); i++)
        if (mavlink_msg_names[i].msgid == msgid)
            return &mavlink_msg_names[i];
    return NULL;
}

static inline const mavlink_msg_name_t *mavlink_msg_name_by_name(const char *name)
{
    for (size_t i = 0; i < sizeof(mavlink_msg_names) / sizeof(mavlink_msg_names[0]); i++)
        if (strcmp(mavlink_msg_names[i].name, name) == 0)
            return &mavlink_msg_names[i];
    return NULL;
}

#endif
