/* board_param.c — PARAM_SET over the flight code's parameter table.
 *
 * As the parameter protocol asks, a PARAM_SET is answered with PARAM_VALUE carrying
 * the value now in force: the new one, or the unchanged old one when the set was
 * refused, together with a STATUSTEXT that names the parameter and the reason. The
 * list request is answered from board_poll, a frame at a time, as the link has room. */
#include "board_internal.h"

#include <avr/pgmspace.h>
#include <string.h>

#include "mav_consts.h"
#include "mav_out.h"

void board_on_param_set(board_t *b, const mavlink_frame_t *frame)
{
    mavlink_param_set_t m;
    if (!mavlink_decode_param_set(frame, &m))
        return;
    if (!board_for_us(m.target_system))
        return; /* for another vehicle */
    char name[FLIGHT_PARAM_NAME_LEN + 1];
    memcpy(name, m.param_id, FLIGHT_PARAM_NAME_LEN);
    name[FLIGHT_PARAM_NAME_LEN] = '\0';
    int index = flight_param_find(name);
    if (index < 0) {
        board_text(MAV_SEVERITY_WARNING, PSTR("bad parameter: unknown "), name);
        return;
    }
    flight_param_result_t r = flight_param_set(&b->flight, index, m.param_value);
    if (r != FLIGHT_PARAM_OK) {
        /* "NAME reason": board_text cuts it to the 50 characters a STATUSTEXT has */
        char text[FLIGHT_PARAM_NAME_LEN + 1 + 24];
        size_t n = strlen(name);
        memcpy(text, name, n);
        text[n] = ' ';
        strncpy(text + n + 1, flight_param_result_str(r), sizeof text - n - 2);
        text[sizeof text - 1] = '\0';
        board_text(MAV_SEVERITY_WARNING, PSTR("bad parameter "), text);
    }
    mav_send_param_value(&b->flight, index);
}
