/* test_hil_session.c — the server's side of the MAVLink conversation, over an in-memory
 * link: what the board says is remembered (its messages with severity and run time,
 * its attitude and altitude estimates carried by the answer that follows them,
 * parameters, and when a PARAM_VALUE confirms a PARAM_SET: to a few ULPs, or by its
 * whole value on an integer parameter), and once no_alloc is set (the real-time thread's rule) parsing
 * allocates nothing: counted through jansson's allocator, which is what the session
 * used to allocate board messages and parameters with. */
#include "check.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hil_session.h"

static long json_allocs;

static void *counting_malloc(size_t n)
{
    json_allocs++;
    return malloc(n);
}

static link_t *board_end;
static mavlink_sender_t board_tx = { .version = 1, .sysid = 1, .compid = 1 };

static void board_says(uint32_t msgid, const void *msg)
{
    uint8_t buf[MAVLINK_MAX_FRAME_LEN];
    size_t n = mavlink_encode(&board_tx, msgid, msg, buf);
    CHECK(n > 0 && link_write(board_end, buf, n, 1000) == (ssize_t)n, "board frame %u written",
          (unsigned)msgid);
}

static void text(uint8_t severity, const char *t)
{
    mavlink_statustext_t m = { .severity = severity };
    memcpy(m.text, t, strlen(t) < sizeof m.text ? strlen(t) : sizeof m.text);
    board_says(MAVLINK_MSG_ID_STATUSTEXT, &m);

}

static void param(const char *name, float v)
{
    mavlink_param_value_t m = { .param_value = v, .param_count = 40, .param_type = 9 };
    memcpy(m.param_id, name, strlen(name) < sizeof m.param_id ? strlen(name) : sizeof m.param_id);
    board_says(MAVLINK_MSG_ID_PARAM_VALUE, &m);
}

static void param_at(const char *name, float v, uint16_t index, uint16_t count)
{
    mavlink_param_value_t m = { .param_value = v, .param_count = count, .param_index = index,
                                .param_type = 9 };
    memcpy(m.param_id, name, strlen(name) < sizeof m.param_id ? strlen(name) : sizeof m.param_id);
    board_says(MAVLINK_MSG_ID_PARAM_VALUE, &m);
}

static void param_typed(const char *name, float v, uint8_t type)
{
    mavlink_param_value_t m = { .param_value = v, .param_count = 40, .param_type = type };
    memcpy(m.param_id, name, strlen(name) < sizeof m.param_id ? strlen(name) : sizeof m.param_id);
    board_says(MAVLINK_MSG_ID_PARAM_VALUE, &m);
}

static int pump_all(hil_session_t *s)
{
    int frames = 0, n;
    while ((n = hil_pump(s, 50)) > 0)
        frames += n;
    return n < 0 ? -1 : frames;
}

static void test_no_alloc(hil_session_t *s)
{
    param("ATC_RAT_RLL_P", 0.1f);
    CHECK(pump_all(s) == 1, "set-up PARAM_VALUE parsed");
    CHECK_NEAR(json_number_value(json_object_get(s->params, "ATC_RAT_RLL_P")), 0.1f, 0,
               "set-up: parameter remembered");

    s->no_alloc = true;
    s->clock_t_s = 1.5;
    json_allocs = 0;
    text(2, "failsafe: sensor stream lost, disarmed");
    text(6, "hello");
    param("ATC_RAT_RLL_P", 0.2f);
    param("NEW_ONE", 3.0f);
    mavlink_attitude_t att = { .roll = 0.25f };
    board_says(MAVLINK_MSG_ID_ATTITUDE, &att);
    mavlink_local_position_ned_t pos = { .z = -1.25f, .vz = 0.5f };
    board_says(MAVLINK_MSG_ID_LOCAL_POSITION_NED, &pos);
    mavlink_servo_output_raw_t a = { .time_usec = 42, .servo1_raw = 1234 };
    board_says(MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, &a);
    mavlink_heartbeat_t hb = { .type = 2, .base_mode = 128 | 32, .mavlink_version = 3 };
    board_says(MAVLINK_MSG_ID_HEARTBEAT, &hb);
    CHECK(pump_all(s) == 8, "eight frames parsed");
    CHECK(json_allocs == 0, "no_alloc: parsing allocated nothing (%ld allocations)", json_allocs);

    CHECK(s->n_messages == 2, "two messages kept (%zu)", s->n_messages);
    CHECK(strcmp(s->messages[0].text, "failsafe: sensor stream lost, disarmed") == 0 &&
              s->messages[0].severity == 2 && s->messages[0].t_s == 1.5,
          "message 0: text, severity, run time");
    CHECK(strcmp(s->messages[1].text, "hello") == 0 && s->messages[1].severity == 6,
          "message 1");
    CHECK(s->failsafe && strstr(s->failsafe_text, "failsafe"), "the failsafe text latched");
    CHECK_NEAR(json_number_value(json_object_get(s->params, "ATC_RAT_RLL_P")), 0.2f, 0,
               "no_alloc: a known parameter updated in place");
    CHECK(!json_object_get(s->params, "NEW_ONE"), "no_alloc: an unknown one not added");
    CHECK(s->have_answer && s->last.echo == 42 && s->last.pwm_us[0] == 1234, "the answer");
    CHECK(s->last.have_attitude && s->last.att_roll_rad == 0.25f, "it carries the attitude");
    CHECK(s->last.have_alt && s->last.est_alt_m == 1.25f, "and the altitude (-z)");
    CHECK_NEAR(s->est_climb_ms, -0.5, 1e-6, "climb rate is -vz");
    CHECK(s->armed, "armed from the heartbeat");
    s->no_alloc = false;
}

static void test_overflow(hil_session_t *s)
{
    size_t before = s->n_messages;
    for (int i = 0; i < HIL_MAX_MESSAGES + 5; i++) {
        char t[32];
        snprintf(t, sizeof t, "message %d", i);
        text(6, t);
        if (i % 50 == 49)
            pump_all(s);
    }
    pump_all(s);
    CHECK(s->n_messages == HIL_MAX_MESSAGES, "kept up to %d (%zu)", HIL_MAX_MESSAGES,
          s->n_messages);
    CHECK(s->messages_dropped == before + 5, "the rest counted (%llu)",
          (unsigned long long)s->messages_dropped);
    CHECK(strcmp(s->messages[before].text, "message 0") == 0, "in order");
}

/* A frame cut short (the board reset mid-frame) takes the next frames into its
 * payload; its CRC fails and they are scanned again: hil_pump hands out all of them
 * with nothing after (v1 HIL_SENSOR cut to 21 of 72 bytes, then three HEARTBEATs and
 * silence: only one came out before the drain). */
static void test_cut_then_silence(hil_session_t *s)
{
    mavlink_sender_t other = { .version = 1, .sysid = 255, .compid = 190 };
    mavlink_hil_sensor_t hs = { .time_usec = 123456789, .xacc = 0.25f, .zacc = -9.81f,
                                .abs_pressure = 1013.25f, .temperature = 21.5f,
                                .fields_updated = 0x1fff, .id = 1 };
    uint8_t buf[MAVLINK_MAX_FRAME_LEN];
    size_t n = mavlink_encode_hil_sensor(&other, &hs, buf);
    CHECK(n == 72 && link_write(board_end, buf, 21, 1000) == 21, "a cut HIL_SENSOR written");
    uint64_t before = s->heartbeats;
    for (int k = 0; k < 3; k++) {
        mavlink_heartbeat_t hb = { .custom_mode = (uint32_t)k, .type = 2, .autopilot = 3,
                                   .system_status = 4, .mavlink_version = 3 };
        board_says(MAVLINK_MSG_ID_HEARTBEAT, &hb);
    }
    int frames = pump_all(s);
    CHECK(frames == 3 && s->heartbeats - before == 3,
          "cut frame, 3 HEARTBEATs, silence: %d frames, %llu HEARTBEATs", frames,
          (unsigned long long)(s->heartbeats - before));
}

/* A PARAM_SET's watch counts the answers with the value sent apart from the others
 * (an older answer still on the link), whatever order they come in, in one read. */
static void test_param_watch(hil_session_t *s)
{
    hil_param_watch(s, "COMPASS_DEC", -0.240088f);
    param("COMPASS_DEC", -0.2401f);  /* the list's, from before the PARAM_SET */
    param("COMPASS_DEC", -0.240088f); /* the reply */
    param("ATC_RAT_RLL_P", -0.2401f);
    CHECK(pump_all(s) == 3, "three PARAM_VALUEs parsed");
    CHECK(s->param_watch.matched == 1 && s->param_watch.mismatched == 1,
          "watch: %llu matched, %llu other", (unsigned long long)s->param_watch.matched,
          (unsigned long long)s->param_watch.mismatched);
    CHECK_NEAR(s->param_watch.other, -0.2401f, 0, "watch: the other value kept");
    hil_param_watch(s, NULL, 0);
    param("COMPASS_DEC", 1.0f);
    CHECK(pump_all(s) == 1 && s->param_watch.matched == 0 && s->param_watch.mismatched == 0,
          "no watch: nothing counted");
}

/* Which read-backs confirm a PARAM_SET: a board that rounds confirms, one that holds
 * another value (clamped, refused) does not. */
static void test_param_confirms(void)
{
    const uint8_t real = HIL_MAV_PARAM_TYPE_REAL32, int16 = 4, int32 = 6;
    float tenth = 0.1f;
    CHECK(hil_param_confirms(tenth, tenth, real), "the same float confirms");
    CHECK(hil_param_confirms(tenth, (float)(double)0.1, real),
          "0.1 through a double path confirms");
    CHECK(hil_param_confirms(tenth, (float)strtod("0.1000000015", NULL), real),
          "0.1 from a decimal text a digit off confirms");
    float up = tenth;
    for (int i = 0; i < HIL_PARAM_ULPS; i++)
        up = nextafterf(up, 1.0f);
    CHECK(hil_param_confirms(tenth, up, real), "%d ULPs above confirms", HIL_PARAM_ULPS);
    CHECK(!hil_param_confirms(tenth, nextafterf(up, 1.0f), real), "%d ULPs above does not",
          HIL_PARAM_ULPS + 1);
    CHECK(hil_param_confirms(-0.240088f, nextafterf(-0.240088f, 0.0f), real),
          "negative values, a ULP towards zero");
    CHECK(hil_param_confirms(0.0f, -0.0f, real), "+0 and -0");
    CHECK(hil_param_confirms(0.0f, nextafterf(0.0f, -1.0f), real), "0 and the smallest "
          "negative denormal (a ULP apart across zero)");
    CHECK(!hil_param_confirms(1e-20f, -1e-20f, real), "opposite signs away from zero differ");
    CHECK(!hil_param_confirms(0.2f, 0.1f, real), "a clamped value does not confirm");
    CHECK(!hil_param_confirms(0.2f, 0.2001f, real), "a value 0.05 %% off does not confirm");
    CHECK(!hil_param_confirms(NAN, NAN, real), "NaN never confirms, even NaN");
    CHECK(!hil_param_confirms(0.2f, NAN, real) && !hil_param_confirms(NAN, 0.2f, real),
          "NaN against a number");
    CHECK(!hil_param_confirms(INFINITY, FLT_MAX, real), "infinity is not the largest float");
    CHECK(hil_param_confirms(1100.0f, 1100.0f, int16), "an integer parameter, a whole value");
    CHECK(!hil_param_confirms(1100.4f, 1100.0f, int16),
          "an integer parameter asked 1100.4 holds 1100: not confirmed");
    CHECK(!hil_param_confirms(2.5f, 3.0f, int16) && !hil_param_confirms(2.5f, 2.0f, int16),
          "2.5 on an integer parameter: neither neighbour confirms");
    CHECK(!hil_param_confirms(1101.0f, 1100.0f, int16), "another whole value does not confirm");
    CHECK(hil_param_confirms(16777217.0f, 16777216.0f, int32),
          "an int32 past 2^24 arrives a float rounding away: confirms");
    CHECK(!hil_param_confirms(NAN, 0.0f, int16), "NaN never confirms an integer parameter");
    CHECK(hil_param_confirms(5.0f, 5.0f, 1) && hil_param_confirms(-3.0f, -3.0f, 8),
          "types 1 (UINT8) .. 8 (INT64) are integers");
    CHECK(!hil_param_type_is_integer(real) && !hil_param_type_is_integer(10) &&
              !hil_param_type_is_integer(0),
          "REAL32, REAL64 and 0 are not");
}

/* The watch by the same rule, and the type the board gave each name remembered. */
static void test_param_watch_typed(hil_session_t *s)
{
    hil_param_watch(s, "COMPASS_DEC", 0.1f);
    param_typed("COMPASS_DEC", 0.2f, HIL_MAV_PARAM_TYPE_REAL32);             /* older */
    param_typed("COMPASS_DEC", nextafterf(0.1f, 1.0f), HIL_MAV_PARAM_TYPE_REAL32); /* rounded */
    param_typed("COMPASS_DEC", 0.1f, HIL_MAV_PARAM_TYPE_REAL32);
    CHECK(pump_all(s) == 3, "three PARAM_VALUEs parsed");
    CHECK(s->param_watch.matched == 2 && s->param_watch.mismatched == 1,
          "a rounded reply confirms (%llu matched, %llu other)",
          (unsigned long long)s->param_watch.matched,
          (unsigned long long)s->param_watch.mismatched);
    CHECK(s->param_watch.got == nextafterf(0.1f, 1.0f),
          "the value as the board first confirmed it is kept (%.9g)", (double)s->param_watch.got);
    hil_param_watch(s, "MOT_PWM_MIN", 1150.4f);
    param_typed("MOT_PWM_MIN", 1150.0f, 4 /* INT16 */);
    CHECK(pump_all(s) == 1 && s->param_watch.matched == 0 && s->param_watch.mismatched == 1 &&
              s->param_watch.other == 1150.0f && s->param_watch.other_type == 4,
          "an integer board's 1150 for 1150.4: another value, of an integer type");
    CHECK(hil_param_type(s, "MOT_PWM_MIN") == 4, "its type remembered");
    CHECK(hil_param_type(s, "COMPASS_DEC") == HIL_MAV_PARAM_TYPE_REAL32 &&
              hil_param_type(s, "NOT_SAID") == HIL_MAV_PARAM_TYPE_REAL32,
          "REAL32 as said, and for a name never said");
    hil_param_watch(s, "MOT_PWM_MIN", 1150.0f);
    param_typed("MOT_PWM_MIN", 1150.0f, 4);
    CHECK(pump_all(s) == 1 && s->param_watch.matched == 1, "1150 for 1150 on it confirms");
    hil_param_watch(s, NULL, 0);
}

/* A build text said again during the steps, unasked, is counted with what the board
 * answered after it (all motors off, or flying); in the set-up, or asked for, not. */
static void answer_us(uint32_t echo, uint16_t pwm)
{
    mavlink_servo_output_raw_t a = { .time_usec = echo, .servo1_raw = pwm, .servo2_raw = pwm,
                                     .servo3_raw = pwm, .servo4_raw = pwm };
    board_says(MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, &a);
}

static void test_build_repeats(hil_session_t *s)
{
    s->clock_t_s = NAN;
    text(6, "hilbench-fw 0.1.0+abc");
    text(6, "hilbench-fw 0.1.0+abc"); /* at boot and at the first heartbeat: set-up */
    CHECK(pump_all(s) == 2 && strcmp(s->build_id, "hilbench-fw 0.1.0+abc") == 0 &&
              s->build_repeats == 0,
          "set-up: the build id taken, its repeat no reboot (%llu)",
          (unsigned long long)s->build_repeats);
    s->clock_t_s = 2.5;
    answer_us(1, 1000);
    text(6, "sram free 900 B, baud 115200, rx overruns 7");
    CHECK(pump_all(s) == 2 && s->build_repeats == 0 && s->off_after_repeat == 0,
          "steps: an off answer and other texts, no repeat yet");
    text(4, "PreArm: rebuild the EKF");
    text(6, "hilbench-fwx build 9");
    CHECK(pump_all(s) == 2 && s->build_repeats == 0,
          "steps: texts with \"build\" in them but not of the firmware's first word: none");
    text(6, "hilbench-fw 0.2.0+def");
    answer_us(2, 1000);
    answer_us(3, 1000);
    text(6, "sram free 900 B, baud 115200, rx overruns 2");
    CHECK(pump_all(s) == 4 && s->build_repeats == 1 &&
              strcmp(s->repeat_text, "hilbench-fw 0.2.0+def") == 0 && s->repeat_t_s == 2.5,
          "steps: a build text unasked counted, with its text and time");
    CHECK(strcmp(s->build_id, "hilbench-fw 0.1.0+abc") == 0, "the first build id kept");
    CHECK(s->off_after_repeat == 2 && !s->repeat_flew, "two answers off after it (%llu)",
          (unsigned long long)s->off_after_repeat);
    CHECK(s->board_rx_overruns_repeat == 2 && s->board_rx_overruns_first == 7,
          "the overruns said after it kept apart (%ld, first %ld)", s->board_rx_overruns_repeat,
          s->board_rx_overruns_first);
    answer_us(4, 1300);
    answer_us(5, 1000);
    CHECK(pump_all(s) == 2 && s->repeat_flew && s->off_after_repeat == 2,
          "one answer flying after it: no more counted off");
    text(6, "hilbench-fw 0.1.0+abc");
    CHECK(pump_all(s) == 1 && s->build_repeats == 2 && !s->repeat_flew &&
              s->off_after_repeat == 0 && s->board_rx_overruns_repeat == -1,
          "another repeat starts the count again");
    s->build_asked = true;
    text(6, "hilbench-fw 0.1.0+abc");
    text(6, "sram free 900 B, baud 115200, rx overruns 9");
    CHECK(pump_all(s) == 2 && s->build_repeats == 2 && s->board_rx_overruns_repeat == -1,
          "asked for: no repeat, and its overruns are not a reboot's base");
    s->build_asked = false;
    s->clock_t_s = NAN;
}

/* The list ends at its last index after its first since the request: the tail of an
 * earlier list (no index 0 since) does not end it. */
static void test_list_end(hil_session_t *s)
{
    CHECK(hil_send_param_request_list(s) == 0, "request sent");
    uint64_t ends = s->param_list_ends;
    param_at("A", 1, 2, 3); /* an earlier list's tail */
    CHECK(pump_all(s) == 1 && s->param_list_ends == ends, "a tail alone ends no list");
    param_at("A", 1, 0, 3);
    param_at("B", 1, 1, 3);
    param_at("C", 1, 2, 3);
    CHECK(pump_all(s) == 3 && s->param_list_ends == ends + 1, "0..2 of 3: a list ended");
    param_at("A", 1, 0, 3);
    CHECK(pump_all(s) == 1, "an index 0 parsed before the next request");
    CHECK(hil_send_param_request_list(s) == 0, "request sent again");
    param_at("C", 1, 2, 3); /* index 0 came before the request: not this list's */
    CHECK(pump_all(s) >= 1 && s->param_list_ends == ends + 1, "a request restarts the count");
}

int main(void)
{
    json_set_alloc_funcs(counting_malloc, free);
    link_t *server_end;
    CHECK(link_pipe_pair(0, &server_end, &board_end) == 0, "pipe pair");
    static hil_session_t s;
    hil_session_init(&s, server_end);
    test_no_alloc(&s);
    test_overflow(&s);
    test_param_watch(&s);
    test_param_confirms();
    test_param_watch_typed(&s);
    test_list_end(&s);
    test_build_repeats(&s);
    test_cut_then_silence(&s);
    hil_session_free(&s);
    link_close(server_end);
    link_close(board_end);
    return check_summary();
}
