#!/usr/bin/env python3
"""test_firmware.py - firmware_shim under the virtual board (hilbench-vboard).

Each case starts its own vboard (mostly --fast, where simulated time is a function of
the byte stream), drives it over its pty and checks what comes back and what the
motor pins carry (measured by the vboard from the pin edges). Run one case by name:
tests/firmware/test_firmware.py stream failsafe
"""
import math
import os
import random
import struct
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from vb import BYTE_CYCLES, ELF, PROFILE_ELF, ROOT, VBOARD, Encoder, Results, VBoard, frame_v1  # noqa: E402

R = Results()
T0 = 5_000_000_000  # sensor times above 2^32, so the echo's truncation is exercised
STEP_US = 10_000


def stream(vb, n, t_start, step=STEP_US, **kw):
    """Sends n HIL_SENSOR frames in lockstep; returns their times."""
    times = [t_start + i * step for i in range(n)]
    for t in times:
        vb.send(vb.enc.hil_sensor(t, **kw))
    return times


def near(widths, want, tol=0.5):
    """simavr lands a pin edge between instructions: up to ~5 cycles (0.3 us) late."""
    return all(abs(w - x) <= tol for w, x in zip(widths, want))


def flight_steps(vb):
    """Entries into the profile ELF's flight region, not counting returns from ISRs."""
    n, prev = 0, None
    for e in vb.events:
        if e[0] == 'mark':
            if e[2] == '1' and prev != '3':
                n += 1
            prev = e[2]
    return n


def answers(vb):
    return [d for n, d in vb.take('SERVO_OUTPUT_RAW')]


def servo4(d):
    return [d['servo1_raw'], d['servo2_raw'], d['servo3_raw'], d['servo4_raw']]


def arm_with_stream(vb, t):
    stream(vb, 10, t)
    vb.take()
    vb.send(vb.enc.arm(True))
    acks = vb.take('COMMAND_ACK')
    return acks and acks[0][1]['result'] == 0


def test_boot():
    with VBoard() as vb:
        vb.wait_idle()
        hb = [d for n, d in vb.msgs if n == 'HEARTBEAT']
        idle_cycle = [int(e[1]) for e in vb.events if e[0] == 'idle'][0]
        R.check(hb, 'boot: a HEARTBEAT')
        R.check(idle_cycle < 16_000_000, 'boot: it came within one simulated second '
                '(board idle at %.1f ms)' % (idle_cycle / 16000))
        R.check(hb and hb[0]['base_mode'] & 32, 'boot: HEARTBEAT has MAV_MODE_FLAG_HIL_ENABLED')
        R.check(hb and not hb[0]['base_mode'] & 128, 'boot: disarmed')
        R.check(any(t.startswith('hilbench-fw ') for t in vb.texts()),
                'boot: STATUSTEXT with the build id: %s' % vb.texts()[:1])
        R.check(vb.parser.bad == 0, 'boot: every byte belonged to a good frame')
        R.check(near(vb.pwm_now(), [1000] * 4), 'boot: all four pins carry 1000 us')
        vb.take()
        vb.send(vb.enc.msg('HEARTBEAT', 0, 6, 8, 0, 0, 3))  # a ground station's
        R.check(any(t.startswith('hilbench-fw ') for t in vb.texts()),
                "boot: a server's first HEARTBEAT gets the build id again")
        vb.take()
        vb.send(vb.enc.msg('HEARTBEAT', 0, 6, 8, 0, 0, 3))
        R.check(not vb.texts(), 'boot: but not every one')


def test_stream():
    with VBoard(elf=PROFILE_ELF, marks=True) as vb:
        vb.wait_idle()
        vb.take()
        times = stream(vb, 40, T0)
        got = answers(vb)
        R.check(len(got) == 40, 'stream: one SERVO_OUTPUT_RAW per HIL_SENSOR (%d/40)' % len(got))
        R.check([d['time_usec'] for d in got] == [t & 0xFFFFFFFF for t in times],
                'stream: each echoes the low 32 bits of its frame time')
        R.check(all(servo4(d) == [1000] * 4 for d in got), 'stream: disarmed answers say 1000 us')
        R.check(near(vb.pwm_now(), [1000] * 4), 'stream: disarmed pins measure 1000 us')
        atts = vb.take('ATTITUDE')
        R.check(9 <= len(atts) <= 11, 'stream: ATTITUDE at ~25 Hz of sensor time (%d in 0.4 s)' % len(atts))
        flights = flight_steps(vb)
        vb.send(vb.enc.hil_gps(times[-1]))
        R.check(not vb.take('SERVO_OUTPUT_RAW'), 'stream: HIL_GPS is taken without an answer of its own')
        # the same frame again: the same answer, and no second flight_step
        vb.send(vb.enc.hil_sensor(times[-1], gyro=(0.5, 0.5, 0.5)))
        again = answers(vb)
        flights_after = flight_steps(vb)
        R.check(len(again) == 1 and again[0]['time_usec'] == got[-1]['time_usec']
                and servo4(again[0]) == servo4(got[-1]), 'stream: a repeated frame gets the same answer')
        R.check(flights == 40 and flights_after == flights,
                'stream: flight_step ran once per new frame (%d) and not for the repeat (%d)'
                % (flights, flights_after - flights))


def test_gps():
    """HIL_GPS's vertical speed in the board's altitude estimate: armed, a flat
    barometer and a GPS fix climbing 1 m/s (vd = -100 cm/s) at 10 Hz pull the reported
    climb (LOCAL_POSITION_NED vz = -climb) toward it; the same fixes without a 3D fix
    (fix_type 0) leave it at 0, as does a barometer alone."""
    vz = {}
    for fix in (3, 0):
        with VBoard() as vb:
            vb.wait_idle()
            R.check(arm_with_stream(vb, T0), 'gps: arms (fix %d)' % fix)
            vb.take()
            for i in range(100):  # 1 s of sensor time, the barometer flat
                t = T0 + (10 + i) * STEP_US
                vb.send(vb.enc.hil_sensor(t))
                if i % 10 == 0:  # after its sensor frame, as the server sends it
                    vb.send(vb.enc.hil_gps(t, vd_cms=-100, fix_type=fix))
            pos = [d for m, d in vb.take() if m == 'LOCAL_POSITION_NED']
            vz[fix] = pos[-1]['vz'] if pos else float('nan')
    R.check(vz[3] < -0.1, 'gps: a 3D fix climbing 1 m/s pulls vz negative over a flat barometer '
            '(vz %.3f m/s)' % vz[3])
    R.check(abs(vz[0]) < 0.01, 'gps: without a 3D fix vz stays ~0 (%.4f m/s)' % vz[0])


def test_armed():
    with VBoard() as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'armed: arming with a sensor stream is accepted')
        R.check('armed' in vb.texts(), 'armed: STATUSTEXT "armed"')
        vb.send(vb.enc.attitude_target(0.6))
        mismatch, seen, t = [], [], T0 + 10 * STEP_US
        for i in range(30):
            gyro = (0.3 * ((i % 7) - 3) / 3, -0.2 * ((i % 5) - 2) / 2, 0.1 * ((i % 3) - 1))
            vb.send(vb.enc.hil_sensor(t + i * STEP_US, gyro=gyro))
            got = answers(vb)
            want = servo4(got[-1])
            pins = vb.pwm_now()
            seen.append(want)
            if not near(pins, want, 1.0):
                mismatch.append((want, pins))
        R.check(not mismatch, 'armed: every pin matches SERVO_OUTPUT_RAW within 1 us (%s)' % mismatch[:2])
        R.check(len({tuple(w) for w in seen}) > 10, 'armed: the outputs follow the flight code (%d distinct)'
                % len({tuple(w) for w in seen}))
        R.check(all(1100 <= x <= 1900 for w in seen for x in w), 'armed: outputs within MOT_PWM_MIN..MAX')
        # 490 Hz on every pin: ICR 4081 at clk/8, a rise every 4082 ticks of 0.5 us
        per = vb.periods()
        R.check(all(abs(p - 2041.0) <= 1.0 for p in per),
                'armed: each motor pin\'s period is 2041 us, 490 Hz (%s)' % per)
        # the PWM ceiling clamps every armed output
        vb.send(vb.enc.param_set('MOT_PWM_CEIL', 1500.0))
        vb.send(vb.enc.attitude_target(1.0))
        t = t + 30 * STEP_US
        vb.take('HEARTBEAT')
        stream(vb, 70, t)  # > 1 s of simulated time: a heartbeat or two
        hb = [d for n, d in vb.take('HEARTBEAT')]
        R.check(hb and all(d['base_mode'] & 128 and d['system_status'] == 4 for d in hb),
                'armed: HEARTBEAT says armed and active (%s %s)' % ([(d['base_mode'], d['system_status']) for d in hb], vb.texts()))
        got = [servo4(d) for d in answers(vb)]
        pins = vb.pwm_now()
        R.check(max(max(w) for w in got) <= 1500 and max(pins) <= 1500.5,
                'armed: MOT_PWM_CEIL=1500 clamps answers and pins (max %d, pins %s)'
                % (max(max(w) for w in got), pins))
        # a ceiling lowered while armed caps the pins at once, with no new frame, and
        # the answer to a repeated frame too (not the width mixed before it)
        vb.send(vb.enc.param_set('MOT_PWM_CEIL', 1200.0))
        vb.command('run 50000')
        pins = vb.pwm_now()
        vb.send(vb.enc.hil_sensor(t + 69 * STEP_US))
        again = [servo4(d) for d in answers(vb)]
        R.check(max(pins) <= 1200.5 and again and max(again[-1]) <= 1200,
                'armed: MOT_PWM_CEIL lowered to 1200 caps the pins before the next frame and '
                'a repeat\'s answer (pins %s, repeat %s)' % (pins, again[-1:]))
        vb.send(vb.enc.arm(False))
        stream(vb, 3, t + 80 * STEP_US)
        R.check(near(vb.pwm_now(), [1000] * 4), 'armed: disarming drops the pins to 1000 us')


def pins_follow(vb, t, n, what, gyro_amp=0.3):
    """Streams n frames from sensor time t, checking after each that every pin carries
    what the answer said, within 1 us; returns the answers' widths."""
    mismatch, seen = [], []
    for i in range(n):
        gyro = (gyro_amp * ((i % 7) - 3) / 3, -gyro_amp * ((i % 5) - 2) / 3, 0.1 * ((i % 3) - 1))
        vb.send(vb.enc.hil_sensor(t + i * STEP_US, gyro=gyro))
        want = servo4(answers(vb)[-1])
        pins = vb.pwm_now()
        seen.append(want)
        if not near(pins, want, 1.0):
            mismatch.append((want, pins))
    R.check(not mismatch, '%s: every pin matches SERVO_OUTPUT_RAW within 1 us (%s)' % (what, mismatch[:2]))
    return seen


def test_pwm_ceiling():
    """Widths up to the 2000 us ceiling reach the pins and are measured there: a motor
    test at 1950 and at 2000 us, and armed outputs at full thrust with MOT_PWM_MAX and
    MOT_PWM_CEIL 2000, the pins matching every answer within 1 us."""
    with VBoard() as vb:
        vb.wait_idle()
        stream(vb, 10, T0)
        vb.send(vb.enc.param_set('MOT_PWM_CEIL', 2000.0))
        t = T0 + 10 * STEP_US
        for motor, width in ((1, 1950), (2, 2000)):
            vb.take()
            vb.send(vb.enc.command(209, motor, 1, width, 0.3))
            acks = [d['result'] for n, d in vb.take('COMMAND_ACK')]
            stream(vb, 5, t)
            t += 5 * STEP_US
            pins = vb.pwm_now()
            want = [width if i == motor - 1 else 1000 for i in range(4)]
            R.check(acks == [0] and near(pins, want), 'pwm ceiling: a motor test at %d us is on pin %d (%s, ack %s)'
                    % (width, motor, pins, acks))
            stream(vb, 35, t)  # past the test's 0.3 s
            t += 35 * STEP_US
        vb.send(vb.enc.param_set('MOT_PWM_MAX', 2000.0))
        vb.take()
        vb.send(vb.enc.arm(True))
        vb.send(vb.enc.attitude_target(1.0))
        seen = pins_follow(vb, t, 30, 'pwm ceiling, armed at full thrust')
        top = max(max(w) for w in seen)
        R.check(1990 <= top <= 2000, 'pwm ceiling: the answers reach the 2000 us ceiling (max %d)' % top)
        # no range ends above what the pins carry: 2100 is refused with a STATUSTEXT,
        # and the answers stay at 2000 us, on the pins too
        for name in ('MOT_PWM_MAX', 'MOT_PWM_CEIL'):
            vb.take()
            vb.send(vb.enc.param_set(name, 2100.0))
            echo = [d for n, d in vb.take('PARAM_VALUE')]
            R.check(echo and echo[0]['param_id'] == name and echo[0]['param_value'] == 2000.0
                    and any(x.startswith('bad parameter') and name in x for x in vb.texts()),
                    'pwm ceiling: %s 2100 is refused with a STATUSTEXT, 2000 kept (%s %s)'
                    % (name, [d['param_value'] for d in echo], vb.texts()))
        t += 30 * STEP_US
        seen = pins_follow(vb, t, 20, 'pwm ceiling, after the refused sets')
        pins = vb.pwm_now()
        R.check(max(max(w) for w in seen) <= 2000 and max(pins) <= 2000.5,
                'pwm ceiling: no answer and no pin above 2000 us (max %d, pins %s)' % (max(max(w) for w in seen), pins))


PERIOD_CYCLES = 4082 * 8  # 490 Hz: ICR 4081 + 1 ticks of 8 cycles


def test_ocr_timing():
    """A new width reaches the pins at the next period start (BOTTOM), as the chip's
    OCR double buffer has it: the first pulse carrying it starts within one period of
    the control step that wrote it (the profile ELF marks the hand-off, the vboard's
    --marks reports each OCR register write), and no pulse on any pin is cut or
    stretched (every measured width is one that was written)."""
    with VBoard(elf=PROFILE_ELF, marks=True) as vb:
        vb.wait_idle()
        arm_with_stream(vb, T0)
        vb.send(vb.enc.attitude_target(0.6))
        n0 = len(vb.events)
        t = T0 + 10 * STEP_US
        for i in range(60):  # 7 ms between frames: the writes fall at every phase of the period
            gyro = (0.3 * ((i % 7) - 3) / 3, -0.2 * ((i % 5) - 2) / 2, 0.1 * ((i % 3) - 1))
            vb.send(vb.enc.hil_sensor(t + i * 7000, gyro=gyro))
        # and big steps at any phase: motor tests of 1900 us ending (back to 1000 us) by
        # the board's own clock, mid-period; unbuffered, most of these would stretch
        # the pulse in progress over the whole period
        vb.send(vb.enc.arm(False))
        t += 60 * 7000
        for k in range(12):
            vb.send(vb.enc.command(209, k % 4 + 1, 1, 1900, 0.03 + 0.0037 * k))
            stream(vb, 6, t)
            t += 6 * STEP_US
        ev = vb.events[n0:]
        marks = [(int(e[1]), int(e[2])) for e in ev if e[0] == 'mark']
        # a hand-off mark, not its restore after an interrupt handler (mark 3) returned
        hand = [(c, v - 39) for (c, v), (_, before) in zip(marks[1:], marks) if 40 <= v < 44 and before != 3]
        regs = [(int(e[1]), int(e[2]), (int(e[3]) + 1) / 2) for e in ev if e[0] == 'ocr']
        pulses = [(int(e[1]), int(e[2]), float(e[3])) for e in ev if e[0] == 'pwm']
        late, wrong, from_hand = [], [], []
        for c, ch, w in regs:
            nxt = [(r, pw) for r, pch, pw in pulses if pch == ch and r > c]
            if not nxt or nxt[0][0] - c > PERIOD_CYCLES + 16:
                late.append((c, ch, w, nxt[:1]))
            elif abs(nxt[0][1] - w) > 0.5:
                wrong.append((ch, w, nxt[0][1]))
        for c, ch in hand:
            nxt = [r for r, pch, pw in pulses if pch == ch and r > c]
            if nxt:
                from_hand.append(nxt[0] - c)
        written = {ch: {1000.0} | {w for c, k, w in regs if k == ch} for ch in range(1, 5)}
        glitches = [(r, ch, w) for r, ch, w in pulses if min(abs(w - x) for x in written[ch]) > 0.5]
        R.check(len(regs) > 120 and len(hand) == len(regs),
                'ocr timing: %d OCR writes, each from a control-step hand-off (%d)' % (len(regs), len(hand)))
        R.check(not late and not wrong, 'ocr timing: each write is on its pin within one period, the first '
                'pulse after it carrying it (late %s, wrong %s)' % (late[:2], wrong[:2]))
        R.check(from_hand and max(from_hand) <= PERIOD_CYCLES + 16 * 20,
                'ocr timing: control step to pin at most one period (max %.0f us, period 2041 us)'
                % (max(from_hand) / 16 if from_hand else -1))
        R.check(not glitches, 'ocr timing: no cut or stretched pulse on any pin (%d pulses, %s)'
                % (len(pulses), glitches[:3]))


def flight_step_cycles(events):
    """AVR cycles of each flight_step in the profile ELF's marks: from its entry (mark 1)
    to its end hook (mark 24), less the interrupt handlers (mark 3) inside."""
    out, start, isr, isr_at, prev = [], None, 0, None, None
    for e in events:
        if e[0] != 'mark':
            continue
        c, v = int(e[1]), int(e[2])
        if isr_at is not None:
            isr += c - isr_at
            isr_at = None
        if v == 3:
            isr_at = c
        elif v == 1 and prev != 3:
            start, isr = c, 0
        elif v == 24 and start is not None:
            out.append(c - start - isr)
            start = None
        prev = v
    return out


def test_step_budget():
    """Issue 4's budget of 40,000 AVR cycles a flight_step holds on every frame, the
    first (the estimator's initialisation) and the disarmed ones included, with 5 %
    to spare (38,000): the float routines' cost depends on the values. A GPS fix before
    every frame, so that every run of the altitude filter also takes one (at most one
    a run: the newest)."""
    with VBoard(elf=PROFILE_ELF, marks=True) as vb:
        vb.wait_idle()
        n0 = len(vb.events)
        arm_with_stream(vb, T0)
        vb.send(vb.enc.attitude_target(0.55, q=(0.9996573, 0.0174524, 0.0, 0.0)))
        for i in range(40):  # after the arming stream's last frame: an older one is not flown
            g = 0.05 * ((i % 9) - 4) / 4
            t = T0 + 9 * STEP_US + (1 + i) * 6369
            vb.send(vb.enc.hil_gps(t, vd_cms=10 * ((i % 11) - 5)))
            vb.send(vb.enc.hil_sensor(t, gyro=(g, -g / 2, g / 4), acc=(0.1 * g, -0.1 * g, -9.80665)))
        steps = flight_step_cycles(vb.events[n0:])
        R.check(len(steps) == 50, 'step budget: every frame measured (%d of 50)' % len(steps))
        worst = max(range(len(steps)), key=lambda i: steps[i]) if steps else 0
        R.check(steps and max(steps) <= 38000, 'step budget: every flight_step within 38,000 cycles (first frame %d, '
                'max %d at frame %d)' % (steps[0] if steps else -1, max(steps) if steps else -1, worst + 1))


def all_pins_idle_ms(vb, since_cycle):
    """Milliseconds of simulated time from since_cycle until the last of the four pins
    first carries a 1000 us pulse (an ESC's view of the fall to idle); None unless all
    four do."""
    falls = {}
    for rise, ch, w in vb.pwm_events(since_cycle):
        if abs(w - 1000) <= 0.5 and ch not in falls:
            falls[ch] = rise
    return (max(falls.values()) - since_cycle) / 16000 if len(falls) == 4 else None


def check_failsafe_trip(vb, what, n_sent, got, since_cycle):
    """The failsafe tripped on frames that do not keep it off: every one of the n_sent
    answered (got: their pulse widths), the failsafe said, the pins at 1000 us within
    95..110 ms of the last new frame (since_cycle), and the last answer at idle."""
    delay_ms = all_pins_idle_ms(vb, since_cycle)
    R.check(len(got) == n_sent and any(t.startswith('failsafe') for t in vb.texts()),
            '%s, each answered (%d), trip the failsafe (%s)' % (what, len(got), vb.texts()))
    R.check(delay_ms is not None and 95 <= delay_ms <= 110,
            '%s: the pins fall to 1000 us 100 ms after the last new frame (%s ms)'
            % (what.split(':')[0], None if delay_ms is None else round(delay_ms, 2)))
    R.check(got and got[-1] == [1000] * 4, '%s: and the later answers say so (%s)'
            % (what.split(':')[0], got[-1:]))


def test_failsafe():
    with VBoard() as vb:
        vb.wait_idle()
        arm_with_stream(vb, T0)
        vb.send(vb.enc.attitude_target(0.5))
        stream(vb, 10, T0 + 10 * STEP_US)
        R.check(min(vb.pwm_now()) > 1050, 'failsafe: armed pins above idle before the stream stops')
        last_frame_end = vb.last_busy_cycle() + 72 * BYTE_CYCLES
        vb.take()
        vb.command('run 1200000')
        delay_ms = all_pins_idle_ms(vb, last_frame_end)
        R.check(delay_ms is not None and delay_ms <= 110,
                'failsafe: all pins at 1000 us within 110 ms of the last frame (%s ms)'
                % (None if delay_ms is None else round(delay_ms, 2)))
        R.check(delay_ms is not None and delay_ms >= 95, 'failsafe: and not before the 100 ms timeout')
        R.check(any(t.startswith('failsafe') for t in vb.texts()), 'failsafe: STATUSTEXT says so: %s' % vb.texts())
        hb = [d for n, d in vb.take('HEARTBEAT')]
        R.check(hb and not hb[-1]['base_mode'] & 128, 'failsafe: HEARTBEAT says disarmed')
        stream(vb, 3, T0 + 100 * STEP_US)
        R.check(near(vb.pwm_now(), [1000] * 4), 'failsafe: the stream coming back does not re-arm')


def armed_and_rolling(vb):
    """Arms with a stream, asks for a roll and streams on: (the last frame's time, the
    widths of its answer), the motors then well above 1000 us."""
    vb.wait_idle()
    arm_with_stream(vb, T0)
    vb.send(vb.enc.attitude_target(0.6))
    last = stream(vb, 5, T0 + 10 * STEP_US)[-1]
    return last, servo4(answers(vb)[-1])


def test_repeat_after_disarm():
    """A repeated frame is answered with what the pins carry now, not with the widths
    of the answer it repeats: after a disarm, and after the failsafe."""
    with VBoard() as vb:
        last, before = armed_and_rolling(vb)
        vb.send(vb.enc.arm(False))
        vb.take()
        vb.send(vb.enc.hil_sensor(last))
        got = answers(vb)
        R.check(min(before) > 1000 and got and servo4(got[-1]) == [1000] * 4 and near(vb.pwm_now(), [1000] * 4),
                'repeat: after a disarm the repeat says 1000 us, as the pins (armed %s, repeat %s)'
                % (before, [servo4(d) for d in got]))
    with VBoard() as vb:
        last, before = armed_and_rolling(vb)
        vb.command('run 200000')  # the stream stops: the failsafe fires
        vb.take()
        vb.send(vb.enc.hil_sensor(last))
        got = answers(vb)
        R.check(min(before) > 1000 and got and servo4(got[-1]) == [1000] * 4 and near(vb.pwm_now(), [1000] * 4),
                'repeat: after the failsafe the repeat says 1000 us, as the pins (armed %s, repeat %s)'
                % (before, [servo4(d) for d in got]))


def test_nonfinite():
    """A HIL_SENSOR frame with a NaN or an infinity among its values is answered with the
    outputs as they are, without a flight_step (one NaN in the estimator would stay
    there for good): after a few, the good frames that follow are flown as before. And
    such frames are no live stream: only bad ones trip the failsafe, as silence would."""
    nan, inf = float('nan'), float('inf')
    # finite but beyond any real sensor (gyro 1e6 rad/s, 3e38) broke the estimator for
    # good just the same: NaN attitude, outputs frozen, or the pins at 1900/1100
    bad_frames = [dict(gyro=(nan, 0.0, 0.0)), dict(gyro=(1e6, 0.0, 0.0)), dict(acc=(3e38, 3e38, -9.8)),
                  dict(mag=(3e38, 0.0, 0.42)), dict(alt_m=3e38), dict(pressure_hpa=inf)]
    with VBoard() as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'non-finite: arms')
        vb.send(vb.enc.attitude_target(0.55))
        t = T0 + 10 * STEP_US
        pins_follow(vb, t, 5, 'non-finite, before')
        t += 5 * STEP_US
        before = vb.pwm_now()
        got, pins = [], []
        for i, kw in enumerate(bad_frames):
            vb.send(vb.enc.hil_sensor(t + i * STEP_US, **kw))
            got += answers(vb)
            pins.append(vb.pwm_now())
        t += len(bad_frames) * STEP_US
        R.check([d['time_usec'] for d in got] == [(t - (len(bad_frames) - i) * STEP_US) & 0xFFFFFFFF
                                                  for i in range(len(bad_frames))]
                and all(near(p, servo4(d), 1.0) and near(p, before, 1.0) for p, d in zip(pins, got)),
                'non-finite: each bad frame is answered once with the outputs as they were (%s, pins %s)'
                % ([servo4(d) for d in got[:2]], before))
        said = [x for x in vb.texts() if x.startswith('bad sensor frame')]
        R.check(said == ['bad sensor frame: out of range'],
                'non-finite: a STATUSTEXT says so, once for the six (%s)' % vb.texts())
        vb.take()
        seen = pins_follow(vb, t, 30, 'non-finite, after')
        atts = [d for n, d in vb.take('ATTITUDE')]
        hb = [d for n, d in vb.take('HEARTBEAT')]
        R.check(atts and all(math.isfinite(d[k]) for d in atts for k in ('roll', 'pitch', 'yaw', 'rollspeed')),
                'non-finite: the estimate stays finite afterwards (%s)'
                % [(round(d['roll'], 4), round(d['rollspeed'], 4)) for d in atts[-2:]])
        R.check(len({tuple(w) for w in seen}) > 10 and all(1100 <= x <= 1900 for w in seen for x in w),
                'non-finite: and the outputs follow the flight code again (%d distinct, last %s)'
                % (len({tuple(w) for w in seen}), seen[-1:]))
        R.check(not any(x.startswith('failsafe') or x.startswith('disarmed') for x in vb.texts())
                and all(d['base_mode'] & 128 for d in hb), 'non-finite: still armed (%s)' % vb.texts())
        t = stream(vb, 110, t + 30 * STEP_US)[-1]  # 1.1 s: a heartbeat has gone out since
        vb.take()
        vb.send(vb.enc.hil_sensor(t + STEP_US, gyro=(nan, 0.0, 0.0)))
        R.check(vb.texts() == ['bad sensor frame: out of range'],
                'non-finite: after a heartbeat, the next bad frame is said again (%s)' % vb.texts())
    with VBoard() as vb:
        vb.wait_idle()
        arm_with_stream(vb, T0)
        vb.send(vb.enc.attitude_target(0.5))
        t = stream(vb, 5, T0 + 10 * STEP_US)[-1]
        last_end = vb.last_busy_cycle() + 72 * BYTE_CYCLES
        vb.take()
        for i in range(30):  # new times, every one with a NaN
            vb.send(vb.enc.hil_sensor(t + (i + 1) * STEP_US, **bad_frames[i % len(bad_frames)]))
        got = [servo4(d) for d in answers(vb)]
        delay_ms = all_pins_idle_ms(vb, last_end)
        said = [x for x in vb.texts() if x.startswith('bad sensor frame')]
        R.check(len(said) == 1, 'non-finite failsafe: the bad frames are said once (%s)' % said)
        R.check(len(got) == 30 and any(x.startswith('failsafe') for x in vb.texts()),
                'non-finite failsafe: 30 bad frames, each answered (%d), trip the failsafe (%s)'
                % (len(got), vb.texts()))
        R.check(delay_ms is not None and 95 <= delay_ms <= 110,
                'non-finite failsafe: the pins fall to 1000 us 100 ms after the last good frame (%s ms)'
                % (None if delay_ms is None else round(delay_ms, 2)))


def test_repeat_failsafe():
    """A server that keeps resending one frame is not a live sensor stream: only a
    frame with a new time keeps the failsafe off, so 200 repeats of the last frame
    trip it FS_TIMEOUT_MS after that frame, as silence would."""
    with VBoard() as vb:
        vb.wait_idle()
        arm_with_stream(vb, T0)
        vb.send(vb.enc.attitude_target(0.5))
        last = stream(vb, 5, T0 + 10 * STEP_US)[-1]
        last_end = vb.last_busy_cycle() + 72 * BYTE_CYCLES
        vb.take()
        frame = vb.enc.hil_sensor(last)
        for _ in range(200):
            vb.send(frame)
        got = [servo4(d) for d in answers(vb)]
        check_failsafe_trip(vb, 'repeat failsafe: 200 repeats of one frame', 200, got, last_end)


def set_param(vb, name, value):
    """PARAM_SET; returns (the value now in force, the STATUSTEXTs it caused)."""
    vb.take()
    vb.send(vb.enc.param_set(name, value))
    echo = [d['param_value'] for n, d in vb.take('PARAM_VALUE')]
    return (echo[0] if echo else None), vb.texts()


def test_fs_timeout():
    """FS_TIMEOUT_MS: a timeout the link accepts is one that --fast can keep. In --fast
    every separate host write costs simulated time (its bytes, then the 6 ms budget
    and the 2 ms tail), so a lockstep step that also arms and sends setpoints, a
    parameter, a heartbeat and a GPS frame, each on its own write, spends ~70 ms
    between two sensor frames with no host pause at all: the shortest timeout accepted
    must still never trip then. A longer timeout takes effect: the pins fall when it
    ends, in --fast's own simulated silence and in --realtime."""
    with VBoard() as vb:
        vb.wait_idle()
        stream(vb, 10, T0)
        kept, texts = set_param(vb, 'FS_TIMEOUT_MS', 30.0)
        shortest = kept if kept is not None else 30.0
        R.check(kept == 100.0 and any(x.startswith('bad parameter') and 'FS_TIMEOUT_MS' in x for x in texts),
                'fs timeout: 30 ms is refused, 100 kept (%s %s)' % (kept, texts))
        t = T0 + 10 * STEP_US
        for i in range(20):  # every step: a frame, then five other writes, each on its own
            vb.send(vb.enc.hil_sensor(t + i * STEP_US))
            vb.send(vb.enc.arm(True))
            vb.send(vb.enc.attitude_target(0.5 + 0.01 * (i % 3), q=(0.9990482, 0.0436194, 0.0, 0.0)))
            vb.send(vb.enc.param_set('ATC_RAT_RLL_P', 0.05))
            vb.send(vb.enc.msg('HEARTBEAT', 0, 6, 8, 0, 0, 3))
            vb.send(vb.enc.hil_gps(t + i * STEP_US))
        outs = [servo4(d) for d in answers(vb)]
        R.check(not any(x.startswith('failsafe') or x.startswith('disarmed') for x in vb.texts())
                and outs and min(outs[-1]) > 1000,
                'fs timeout: at FS_TIMEOUT_MS=%g, --fast with five writes between frames never fails safe '
                '(%s %s)' % (shortest, outs[-1:], [x for x in vb.texts() if not x.startswith('bad')][-2:]))
    # a longer timeout takes effect: --fast, the board's own silence (`run`)
    with VBoard() as vb:
        vb.wait_idle()
        stream(vb, 5, T0)
        kept, texts = set_param(vb, 'FS_TIMEOUT_MS', 300.0)
        arm_with_stream(vb, T0 + 5 * STEP_US)
        vb.send(vb.enc.attitude_target(0.5))
        stream(vb, 5, T0 + 15 * STEP_US)
        last_end = vb.last_busy_cycle() + 72 * BYTE_CYCLES
        vb.command('run 1000000')
        delay_ms = all_pins_idle_ms(vb, last_end)
        R.check(kept == 300.0 and delay_ms is not None and 295 <= delay_ms <= 310,
                'fs timeout: FS_TIMEOUT_MS=300 (%s): the pins fall 300 ms after the last frame (%s ms)'
                % (kept, None if delay_ms is None else round(delay_ms, 1)))
    # and in --realtime, on the wall clock
    with VBoard(fast=False) as vb:
        deadline = time.time() + 5
        while not any(m[0] == 'HEARTBEAT' for m in vb.msgs) and time.time() < deadline:
            vb.pump(0.05)
        t = T0
        os.write(vb.fd, vb.enc.param_set('FS_TIMEOUT_MS', 400.0))
        for i in range(30):
            os.write(vb.fd, vb.enc.hil_sensor(t + i * STEP_US))
            if i == 15:
                os.write(vb.fd, vb.enc.arm(True) + vb.enc.attitude_target(0.5))
            time.sleep(0.01)
            vb.pump(0)
        stopped = time.time()
        while time.time() < stopped + 0.25:
            vb.pump(0.05)
        early = [x for x in vb.texts() if x.startswith('failsafe')]
        pins_mid = vb.pwm_now()
        while time.time() < stopped + 3 and not any(x.startswith('failsafe') for x in vb.texts()):
            vb.pump(0.05)
        fired = time.time() - stopped
        R.check('armed' in vb.texts() and not early and min(pins_mid) > 1000,
                '--realtime: FS_TIMEOUT_MS=400 holds the outputs 250 ms after the stream stopped (%s %s)'
                % (pins_mid, vb.texts()[-3:]))
        R.check(any(x.startswith('failsafe') for x in vb.texts()) and near(vb.pwm_now(), [1000] * 4),
                '--realtime: and fails safe after it (%.2f s of wall time)' % fired)


def test_failsafe_gap():
    """Frames keep coming but their own time jumps past FS_TIMEOUT_MS (frames lost on
    the link): the flight code fails safe by itself, and the board says so at once in a
    STATUSTEXT, in the same burst as the first answer at 1000 us, not only at its next
    1 Hz heartbeat."""
    with VBoard() as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'failsafe gap: arms')
        vb.send(vb.enc.attitude_target(0.5))
        stream(vb, 5, T0 + 10 * STEP_US)
        vb.take()
        t = T0 + 15 * STEP_US + 300_000  # 300 ms of sensor time missing
        vb.send(vb.enc.hil_sensor(t))
        msgs = vb.take()
        got = [d for m, d in msgs if m == 'SERVO_OUTPUT_RAW']
        texts = [d['text'] for m, d in msgs if m == 'STATUSTEXT']
        R.check(got and servo4(got[-1]) == [1000] * 4, 'failsafe gap: the answer says 1000 us (%s)'
                % [servo4(d) for d in got])
        R.check(any(x.startswith('failsafe') for x in texts) and not any(m == 'HEARTBEAT' for m, d in msgs),
                'failsafe gap: STATUSTEXT right after that frame, before any heartbeat (%s)' % texts)
        stream(vb, 5, t + STEP_US)
        R.check(not any(x.startswith('failsafe') or x.startswith('disarmed') for x in vb.texts()),
                'failsafe gap: said once (%s)' % vb.texts())
    # The same with the transmit ring full of other texts (a burst of bad PARAM_SETs, each
    # answered with a STATUSTEXT) when it fails safe: the text waits for room, it is
    # not lost.
    with VBoard() as vb:
        vb.wait_idle()
        arm_with_stream(vb, T0)
        stream(vb, 5, T0 + 10 * STEP_US)
        vb.take()
        burst = b''.join(vb.enc.param_set('NO_SUCH_%02d' % i, 1.0) for i in range(16))
        vb.send(burst + vb.enc.hil_sensor(T0 + 15 * STEP_US + 300_000))
        vb.command('run 200000')
        texts = vb.texts()
        dropped = 16 - sum(x.startswith('bad parameter') for x in texts)
        R.check(dropped > 0, 'failsafe gap, ring full: some of the burst\'s texts found no room (%d)' % dropped)
        R.check(any(x.startswith('failsafe') for x in texts),
                'failsafe gap, ring full: the failsafe text still goes out (%s)' % texts[-3:])


def test_arm_refused():
    with VBoard() as vb:
        vb.wait_idle()
        vb.take()
        vb.send(vb.enc.arm(True))
        acks = [d for n, d in vb.take('COMMAND_ACK')]
        R.check(acks and acks[0]['command'] == 400 and acks[0]['result'] == 1,
                'arm refused: COMMAND_ACK TEMPORARILY_REJECTED without a sensor stream (%s)' % acks)
        texts = vb.texts()
        R.check(any(t.startswith('arming refused') for t in texts), 'arm refused: STATUSTEXT: %s' % texts)
        # a stream that stopped is no stream either
        stream(vb, 10, T0)
        vb.command('run 300000')
        vb.take()
        vb.send(vb.enc.arm(True))
        acks = [d for n, d in vb.take('COMMAND_ACK')]
        R.check(acks and acks[0]['result'] == 1, 'arm refused: also after the stream stopped')
        R.check(near(vb.pwm_now(), [1000] * 4), 'arm refused: pins stay at 1000 us')


def test_params():
    with VBoard() as vb:
        vb.wait_idle()
        vb.take()
        vb.send(vb.enc.msg('PARAM_REQUEST_LIST', 1, 1))
        vb.command('run 200000')
        vals = [d for n, d in vb.take('PARAM_VALUE')]
        count = vals[0]['param_count'] if vals else 0
        R.check(count > 10 and sorted(d['param_index'] for d in vals) == list(range(count)),
                'params: the list has every index once (%d of %d)' % (len(vals), count))
        table = {d['param_id']: d['param_value'] for d in vals}
        for name in ('ATC_RAT_RLL_P', 'MOT_PWM_CEIL', 'FS_TIMEOUT_MS'):
            R.check(name in table, 'params: %s is in the list' % name)
        vb.send(vb.enc.param_set('ATC_RAT_RLL_P', 0.05))
        echo = [d for n, d in vb.take('PARAM_VALUE')]
        R.check(echo and echo[0]['param_id'] == 'ATC_RAT_RLL_P' and abs(echo[0]['param_value'] - 0.05) < 1e-7,
                'params: PARAM_SET is answered with the new value')
        vb.send(vb.enc.msg('PARAM_REQUEST_LIST', 1, 1))
        vb.command('run 200000')
        again = {d['param_id']: d['param_value'] for n, d in vb.take('PARAM_VALUE')}
        R.check(abs(again.get('ATC_RAT_RLL_P', 0) - 0.05) < 1e-7 and
                all(again[k] == v for k, v in table.items() if k != 'ATC_RAT_RLL_P'),
                'params: the list shows the change and nothing else changed')
        vb.take()
        vb.send(vb.enc.param_set('MOT_PWM_CEIL', 5000.0))
        echo = [d for n, d in vb.take('PARAM_VALUE')]
        R.check(echo and echo[0]['param_value'] == table['MOT_PWM_CEIL'],
                'params: an out-of-range value is refused, PARAM_VALUE keeps the old one')
        R.check(any(t.startswith('bad parameter') and 'MOT_PWM_CEIL' in t for t in vb.texts()),
                'params: with a STATUSTEXT naming it: %s' % vb.texts())
        vb.take()
        vb.send(vb.enc.param_set('NO_SUCH_PARAM', 1.0))
        R.check(not vb.take('PARAM_VALUE') and any('NO_SUCH_PARAM' in t for t in vb.texts()),
                'params: an unknown name gets a STATUSTEXT and no PARAM_VALUE')
        vb.take()
        vb.send(vb.enc.param_set('FS_TIMEOUT_MS', float('nan')))
        R.check(any('FS_TIMEOUT_MS' in t for t in vb.texts()), 'params: NaN is refused')
        # ARM_MIN_FRAMES counts frames: a fraction (2.5 would silently mean 3) is refused
        # like any bad value, PARAM_VALUE keeping the whole number in force
        kept, texts = set_param(vb, 'ARM_MIN_FRAMES', 3.0)
        R.check(kept == 3.0 and not texts, 'params: ARM_MIN_FRAMES 3 is taken (%s %s)' % (kept, texts))
        for frac in (2.5, 15.75, 3.0000002):
            kept, texts = set_param(vb, 'ARM_MIN_FRAMES', frac)
            R.check(kept == 3.0 and texts == ['bad parameter ARM_MIN_FRAMES not a whole number'],
                    'params: ARM_MIN_FRAMES %r is refused, 3 kept (%s %s)' % (frac, kept, texts))


def test_motor_test():
    with VBoard() as vb:
        vb.wait_idle()
        stream(vb, 10, T0)
        vb.take()
        start_cycle = vb.cycle()
        vb.send(vb.enc.command(209, 2, 1, 1300, 0.5))
        acks = [d for n, d in vb.take('COMMAND_ACK')]
        R.check(acks and acks[0]['command'] == 209 and acks[0]['result'] == 0, 'motor test: accepted (%s)' % acks)
        stream(vb, 80, T0 + 10 * STEP_US)
        ev = [(r, c, w) for r, c, w in vb.pwm_events(start_cycle)]
        on = [r for r, c, w in ev if c == 2 and abs(w - 1300) <= 0.5]
        off = [r for r, c, w in ev if c == 2 and abs(w - 1000) <= 0.5 and on and r > on[0]]
        others = [w for r, c, w in ev if c != 2 and abs(w - 1000) > 0.5]
        dur_ms = (off[0] - on[0]) / 16000 if on and off else None
        R.check(on and not others, 'motor test: output 2 alone went to 1300 us (%s)' % ev[:8])
        R.check(dur_ms is not None and 495 <= dur_ms <= 510, 'motor test: for its 0.5 s (%s ms)'
                % (None if dur_ms is None else round(dur_ms, 1)))
        R.check(near(vb.pwm_now(), [1000] * 4), 'motor test: then every output is back at 1000 us')
        R.check('motor test done' in vb.texts(), 'motor test: STATUSTEXT at the end')
        vb.take()
        vb.send(vb.enc.command(209, 7, 1, 1300, 0.5))
        acks = [d for n, d in vb.take('COMMAND_ACK')]
        R.check(acks and acks[0]['result'] == 2, 'motor test: motor 7 is DENIED')


def motor_cmd(vb, *params):
    """MAV_CMD_DO_MOTOR_TEST (209); returns (ack results, STATUSTEXTs)."""
    vb.take()
    vb.send(vb.enc.command(209, *params))
    return [d['result'] for n, d in vb.take('COMMAND_ACK')], vb.texts()


def test_texts():
    """Every refusal's STATUSTEXT is whole (shorter than the 50-character field, so a
    reader sees it end) and names the real problem: a NaN or far-out motor number is a
    bad motor, not a bad pulse; the limits' consistency rule is in the text."""
    nan = float('nan')
    with VBoard() as vb:
        vb.wait_idle()
        stream(vb, 10, T0)
        cases = [((nan, 1, 1300, 1.0), 2, 'motor test: motor must be 1..4'),
                 ((300.0, 1, 1300, 1.0), 2, 'motor test: motor must be 1..4'),
                 ((-1.0, 1, 1300, 1.0), 2, 'motor test: motor must be 1..4'),
                 ((7, 1, 1300, 1.0), 2, 'motor test: motor must be 1..4'),
                 ((2, 1, 2500, 1.0), 2, 'motor test: pulse outside 1000..MOT_PWM_CEIL'),
                 ((2, 1, nan, 1.0), 2, 'motor test: pulse outside 1000..MOT_PWM_CEIL'),
                 ((2, 1, 1e9, 1.0), 2, 'motor test: pulse outside 1000..MOT_PWM_CEIL')]
        # the throttle type is exactly 0 (percent) or 1 (PWM): (int)NaN was UB and 0.7 PWM
        cases += [((3, t, 30, 0.5), 2, 'motor test: throttle type not 0 or 1')
                  for t in (nan, 0.7, 65536.0, 1e10, -0.5, 2.0)]
        for params, result, text in cases:
            acks, texts = motor_cmd(vb, *params)
            R.check(acks == [result] and texts == [text] and len(text) < 50,
                    'texts: motor test %s: ack %d, %r (%s %s)' % (params, result, text, acks, texts))
        vb.take()
        for name, value, text in (('MOT_PWM_CEIL', 1050.0, 'bad parameter MOT_PWM_CEIL needs CEIL>=MIN<MAX'),
                                  ('MOT_PWM_MAX', 1500.0, None),
                                  ('MOT_PWM_MIN', 1500.0, 'bad parameter MOT_PWM_MIN needs CEIL>=MIN<MAX'),
                                  ('ATC_RATE_RP_MAX', nan, 'bad parameter ATC_RATE_RP_MAX not a finite number'),
                                  ('ATC_RATE_RP_MAX', 99.0, 'bad parameter ATC_RATE_RP_MAX value out of range')):
            kept, texts = set_param(vb, name, value)
            if text is None:  # a good one, for the next
                R.check(kept == value and not texts, 'texts: PARAM_SET %s %s taken' % (name, value))
                continue
            R.check(texts == [text] and len(text) < 50 and kept is not None and kept != value,
                    'texts: PARAM_SET %s %s: %r, kept %s (%s)' % (name, value, text, kept, texts))
        R.check(arm_with_stream(vb, T0 + 10 * STEP_US), 'texts: arms')
        acks, texts = motor_cmd(vb, 2, 1, 1300, 1.0)
        R.check(acks == [1] and texts == ['motor test: armed'], 'texts: armed, the motor test is '
                'TEMPORARILY_REJECTED: %s %s' % (acks, texts))
        vb.take()
        vb.send(vb.enc.command(400, 0.0))
        stream(vb, 2, T0 + 20 * STEP_US)
        R.check('disarmed' in vb.texts() and near(vb.pwm_now(), [1000] * 4),
                'texts: ARM_DISARM 0 disarms (%s)' % vb.texts())
        # only exactly 1 arms and exactly 0 disarms: anything else is DENIED
        for i, v in enumerate((nan, float('inf'), 1e30, 0.5)):
            vb.take()
            vb.send(vb.enc.command(400, v))
            stream(vb, 2, T0 + (22 + 2 * i) * STEP_US)
            acks = [d['result'] for n, d in vb.take('COMMAND_ACK')]
            texts = vb.texts()
            R.check(acks == [2] and texts == ['arming refused: param1 not 0 or 1']
                    and near(vb.pwm_now(), [1000] * 4),
                    'texts: ARM_DISARM param1 %r is DENIED and never arms (%s %s)' % (v, acks, texts))


def test_motor_duration():
    """A motor test longer than 600 s (a server asks for the whole run) is taken, its
    duration clamped to the flight code's 4000 s, not refused as a bad pulse; it runs
    until the disarm that ends it. A NaN or negative duration is 0 s: it ends at once."""
    with VBoard() as vb:
        vb.wait_idle()
        stream(vb, 10, T0)
        t = T0 + 10 * STEP_US
        for secs in (700.0, 1e9):
            acks, texts = motor_cmd(vb, 3, 1, 1400, secs)
            stream(vb, 120, t)  # 1.2 s
            t += 120 * STEP_US
            pins = vb.pwm_now()
            R.check(acks == [0] and not texts and near(pins, [1000, 1000, 1400, 1000]),
                    'motor duration: %g s is accepted and output 3 runs (%s %s %s)' % (secs, acks, texts, pins))
            vb.take()
            vb.send(vb.enc.arm(False))
            stream(vb, 3, t)
            t += 3 * STEP_US
            R.check(near(vb.pwm_now(), [1000] * 4), 'motor duration: a disarm ends it')
        for secs in (float('nan'), -5.0):
            acks, texts = motor_cmd(vb, 3, 1, 1400, secs)
            stream(vb, 3, t)
            t += 3 * STEP_US
            R.check(acks == [0] and near(vb.pwm_now(), [1000] * 4) and 'motor test done' in texts + vb.texts(),
                    'motor duration: %g s is a test of 0 s (%s %s)' % (secs, acks, vb.texts()))


def test_param_target():
    """PARAM_SET for another system is not ours: no change, no answer; for system 0
    (broadcast) or 1 it is taken."""
    with VBoard() as vb:
        vb.wait_idle()
        got = {}
        for target, value in ((2, 0.07), (0, 0.08), (1, 0.09)):
            vb.take()
            vb.send(vb.enc.msg('PARAM_SET', value, target, 1, b'ATC_RAT_RLL_P', 9))
            echo = [d['param_value'] for n, d in vb.take('PARAM_VALUE')]
            got[target] = echo
        table = param_table(vb)
        R.check(got[2] == [] and abs(got[0][0] - 0.08) < 1e-7 and abs(got[1][0] - 0.09) < 1e-7
                and abs(table['ATC_RAT_RLL_P'] - 0.09) < 1e-7,
                'param target: system 2 ignored, 0 and 1 taken (%s, now %s)' % (got, table.get('ATC_RAT_RLL_P')))
        # the list too: for system 2 nothing comes; for 0 and 1 the whole list
        counts = {}
        for target in (2, 0, 1):
            vb.take()
            vb.send(vb.enc.msg('PARAM_REQUEST_LIST', target, 1))
            vb.command('run 200000')
            counts[target] = len(vb.take('PARAM_VALUE'))
        R.check(counts[2] == 0 and counts[0] > 30 and counts[1] == counts[0],
                'param target: the list for system 2 is ignored, 0 and 1 get it all (%s)' % counts)


def lockstep_run(pauses):
    """Arms and streams 40 frames with some setpoints; returns (bytes out, pwm events)."""
    with VBoard() as vb:
        vb.wait_idle()
        arm_with_stream(vb, T0)
        vb.send(vb.enc.attitude_target(0.55, q=(0.9990482, 0.0436194, 0.0, 0.0)))
        for i in range(40):
            if pauses and i in (5, 20):
                time.sleep(0.6)  # the host is busy: 6x the failsafe timeout
            vb.send(vb.enc.hil_sensor(T0 + (10 + i) * STEP_US, gyro=(0.02 * (i % 4), 0.0, 0.0)))
        return vb.rx, vb.pwm_events(), vb.texts(), answers(vb)


def test_fast():
    rx1, pwm1, texts1, ans1 = lockstep_run(pauses=True)
    rx2, pwm2, texts2, ans2 = lockstep_run(pauses=False)
    R.check(not any(t.startswith('failsafe') for t in texts1),
            'fast: long host pauses in a lockstep exchange never trip the failsafe: %s' % texts1)
    R.check(ans1 and all(min(servo4(d)) > 1000 for d in ans1[-40:]), 'fast: and the board stayed armed')
    R.check(rx1 == rx2 and len(rx1) > 1000, 'fast: identical byte streams give identical answers (%d bytes)'
            % len(rx1))
    R.check(pwm1 == pwm2 and len(pwm1) > 20, 'fast: and identical pulse trains on the pins (%d changes)'
            % len(pwm1))


def test_realtime():
    with VBoard(fast=False) as vb:
        start = time.time()
        while time.time() - start < 0.3:
            vb.pump(0.05)
        c0, w0 = vb.cycle(), time.time()
        while time.time() - w0 < 3.0:
            vb.pump(0.05)
        c1, w1 = vb.cycle(), time.time()
        wall = time.time() - start
        sim = c1 / 16e6
        rate = (c1 - c0) / 16e6 / (w1 - w0)
        hb = vb.take('HEARTBEAT')
        # Paced, it never runs ahead of the wall clock (by more than the 1 ms slice and
        # the query's own latency); it may fall behind on a loaded machine, but not by
        # a fifth over 3 s (simavr runs this firmware at several times real time).
        R.check(sim <= wall + 0.05 and 0.8 <= rate <= 1.05, '--realtime: simulated time follows '
                'the wall clock (%.3f simulated s per wall s over %.1f s; %.2f s vs %.2f s in all)'
                % (rate, w1 - w0, sim, wall))
        R.check(int(sim - 0.02) + 1 <= len(hb) <= int(sim) + 1, '--realtime: a heartbeat a simulated second (%d in %.1f s)'
                % (len(hb), sim))
        times = [T0 + i * STEP_US for i in range(20)]
        for t in times:
            os.write(vb.fd, vb.enc.hil_sensor(t))
            time.sleep(0.01)
        end = time.time() + 1.0
        while time.time() < end and len([m for m in vb.msgs if m[0] == 'SERVO_OUTPUT_RAW']) < 20:
            vb.pump(0.05)
        got = answers(vb)
        R.check([d['time_usec'] for d in got] == [t & 0xFFFFFFFF for t in times],
                '--realtime: a 100 Hz stream is answered frame by frame (%d/20)' % len(got))
        # a host writing faster than the link carries (here as fast as the pty takes,
        # ~5x) fills the board's input queue after a second or so: the pacing holds
        flood = bytes([0x55]) * 4096
        marks, end = [], time.time() + 4.0
        while time.time() < end:
            try:
                os.write(vb.fd, flood)
            except BlockingIOError:
                time.sleep(0.002)
            if not marks and time.time() > end - 2.5:
                marks.append((vb.cycle(), time.time()))
            vb.pump(0)
        c2, w2 = vb.cycle(), time.time()
        c1, w1 = marks[0]
        flood_rate = (c2 - c1) / 16e6 / (w2 - w1)
        R.check(flood_rate <= 1.05, '--realtime: a flood at the pty\'s speed does not make the '
                'board run ahead (%.3f simulated s per wall s over %.1f s)' % (flood_rate, w2 - w1))


def test_bad_input():
    rng = random.Random(7)
    with VBoard() as vb:
        vb.wait_idle()
        vb.take()
        t = T0

        def still_answers(what):
            nonlocal t
            vb.take()
            t += STEP_US
            vb.send(vb.enc.hil_sensor(t))
            vb.send(vb.enc.hil_sensor(t + STEP_US))
            t += STEP_US
            got = answers(vb)
            R.check(got and got[-1]['time_usec'] == t & 0xFFFFFFFF, 'bad input: answers after %s' % what)

        vb.send(bytes(rng.randrange(256) for _ in range(3000)))
        still_answers('3000 random bytes')
        frame = bytearray(vb.enc.hil_sensor(t + 1))
        frame[20] ^= 0x55
        vb.send(bytes(frame) * 20)
        still_answers('20 frames with a bad CRC')
        vb.send(b'\xFE\xFF' + bytes(rng.randrange(256) for _ in range(300)))
        vb.send(b'\xFD\xFF\x00\x00\x01\x01\x01\x6b\x00\x00' + bytes(300))
        still_answers('oversized v1 and v2 frames')
        vb.send(b''.join(frame_v1(mid, bytes(40), crc_extra=0) for mid in (5, 99, 150, 200, 254)))
        still_answers('unknown message ids')
        vb.send(frame_v1(107, bytes(10)) + frame_v1(76, bytes(3)))  # too short for their ids
        still_answers('frames too short for their id')
        # a flood: 150 sensor frames back to back, more than the link carries in a second
        flood = b''.join(vb.enc.hil_sensor(t + (i + 1) * STEP_US) for i in range(150))
        t += 150 * STEP_US
        vb.take()
        vb.send(flood)
        # send() returns at the board's next idle, which on a loaded machine can come
        # between two pieces the pty split the flood into: the rest is answered after
        got = answers(vb)
        end = time.time() + 10
        while len(got) < 150 and time.time() < end:
            vb.pump(0.05)
            got += answers(vb)
        want = [(t - 150 * STEP_US + (i + 1) * STEP_US) & 0xFFFFFFFF for i in range(150)]
        R.check([d['time_usec'] for d in got] == want,
                'bad input: a flood of 150 frames is answered, each once and in order (%d answers)' % len(got))
        still_answers('the flood')
        R.check(vb.proc.poll() is None, 'bad input: the vboard and the firmware are still running')


# The answer-delay bound under bad input (AVR cycles, from tests/bench/RESULTS.firmware.md).
# From the last byte of a HIL_SENSOR frame to its answer in the TX ring: decode 3,910 +
# flight_step at most 40,000 (the issue's budget; 36,386 measured) + flight_tick and the
# PWM hand-off 1,532 + encode and queue 5,740 + dispatch 3,510 = 54,692, plus the UART
# ISRs that keep arriving meanwhile (~40 cycles per 1,496-cycle byte time, 2.7 %):
# 56,200. Ahead of the answer in the ring there may be one HEARTBEAT (17 bytes) that
# board_poll queued just before; the answer itself is 29 bytes, on the wire at 1,496
# cycles a byte. Garbage costs the main loop 134 cycles a byte (parse) and never runs
# during flight_step, so it adds nothing to the bound: what the bound tests is exactly
# that garbage does not delay the control step.
ANSWER_WORK_CYCLES = 56_200
FIRST_BYTE_BOUND = ANSWER_WORK_CYCLES + 17 * BYTE_CYCLES          # 81,632 = 5.1 ms
LAST_BYTE_BOUND = FIRST_BYTE_BOUND + 29 * BYTE_CYCLES             # 125,016 = 7.8 ms


def no_magic(rng, n):
    """n random bytes that cannot start a frame (garbage with a false 0xFE or 0xFD
    inside can start a candidate whose header happens to pass, which then takes the
    real frame behind it into its payload: lost link, not a stall, and test_bad_input
    covers it)."""
    return bytes(rng.choice(NON_MAGIC) for _ in range(n))


NON_MAGIC = [b for b in range(256) if b not in (0xFE, 0xFD)]


def unknown_frame(rng, msgid, payload_len, end_in_magic):
    """A frame of an id the parser does not know, its payload free of magic bytes and
    its last CRC byte a magic (0xFE/0xFD) or not, as asked. The parser cannot check an
    unknown id, so it hunts for a magic from the byte after the id on: a last CRC byte
    0xFE/0xFD right before a real frame is a false start that takes the real frame's
    header bytes; refused there, it gives them back to be scanned again
    (mavlink_parse.c), so the real frame behind it must still be answered."""
    while True:
        f = frame_v1(msgid, no_magic(rng, payload_len), crc_extra=0)
        if f[-2] not in (0xFE, 0xFD) and (f[-1] in (0xFE, 0xFD)) == end_in_magic:
            return f


def bad_crc(frame):
    f = bytearray(frame)
    f[-1] ^= 0x5A
    if f[-1] in (0xFE, 0xFD):
        f[-1] ^= 0x01
    return bytes(f)


def rate_run(what, n_frames, period_bytes, garbage):
    """Arms, then sends n_frames HIL_SENSOR frames one every period_bytes byte times of
    the link, the gaps filled by garbage(i, gap_bytes), as one continuous stream over a
    socket link (--fast feeds it byte after byte at the baud rate, so the k-th byte has
    arrived at busy + (k + 1) * BYTE_CYCLES). --tx-events gives the cycle of every byte
    the board sent. Checks every frame's answer against the bound."""
    # --gather-us 20000: the stream is one write; should the kernel hand it over in
    # pieces, a stalled writer still has 20 ms of wall time to finish before the board
    # starts (it costs 20 ms of wall time per send)
    with VBoard(socket_link=True, extra=['--tx-events', '--gather-us', '20000']) as vb:
        vb.wait_idle()
        if not R.check(arm_with_stream(vb, T0), '%s: arms' % what):
            return
        vb.send(vb.enc.attitude_target(0.55, q=(0.9990482, 0.0436194, 0.0, 0.0)))
        vb.take()
        stream, frame_end, t = b'', {}, T0 + 10 * STEP_US
        period_us = round(period_bytes * BYTE_CYCLES / 16)
        for i in range(n_frames):
            frame = vb.enc.hil_sensor(t + i * period_us, gyro=(0.02 * (i % 4), -0.01 * (i % 3), 0.0))
            stream += frame
            frame_end[(t + i * period_us) & 0xFFFFFFFF] = len(stream)
            gap = garbage(i, period_bytes - len(frame))
            assert len(gap) == period_bytes - len(frame)
            stream += gap
        spans_before = len([e for e in vb.events if e[0] == 'busy'])
        vb.send(stream)
        busy = [int(e[1]) for e in vb.events if e[0] == 'busy']
        tx = [int(e[1]) for e in vb.events if e[0] == 'tx']
        R.check(len(busy) == spans_before + 1 and len(tx) == len(vb.rx),
                '%s: the stream (%d bytes, %d frames at %.1f Hz) went in as one busy span, every byte '
                'out timed (%d of %d)' % (what, len(stream), n_frames, 16e6 / (period_bytes * BYTE_CYCLES),
                                          len(tx), len(vb.rx)))
        start = busy[-1]
        first, last, seen = [], [], {}
        for a, b, (name, m) in vb.parser.spans:
            if name == 'SERVO_OUTPUT_RAW' and m['time_usec'] in frame_end and a < len(tx):
                end_cycle = start + frame_end[m['time_usec']] * BYTE_CYCLES
                seen[m['time_usec']] = seen.get(m['time_usec'], 0) + 1
                first.append(tx[a] - end_cycle)
                last.append(tx[b - 1] + BYTE_CYCLES - end_cycle)
        missed = sum(1 for k in frame_end if k not in seen)
        late = sum(1 for d in last if d > LAST_BYTE_BOUND)
        twice = sum(1 for v in seen.values() if v > 1)
        ms = lambda c: c / 16000  # noqa: E731
        R.check(missed + late <= 1 and twice == 0,
                '%s: every frame answered once, within %.2f ms of its last byte (missed %d, late %d, '
                'twice %d of %d)' % (what, ms(LAST_BYTE_BOUND), missed, late, twice, n_frames))
        if first:
            srt = sorted(last)
            R.check(sorted(first)[-2 if len(first) > 1 else -1] <= FIRST_BYTE_BOUND,
                    '%s: answers start within %.2f ms (median %.2f, max %.2f ms); on the wire by median '
                    '%.2f, max %.2f ms' % (what, ms(FIRST_BYTE_BOUND), ms(sorted(first)[len(first) // 2]),
                                           ms(max(first)), ms(srt[len(srt) // 2]), ms(srt[-1])))
        outs = [servo4(d) for n, d in vb.take('SERVO_OUTPUT_RAW')]
        R.check(outs and min(outs[-1]) > 1000 and not any(x.startswith('failsafe') for x in vb.texts()),
                '%s: still armed at the end, no failsafe (%s %s)' % (what, outs[-1:], vb.texts()[-2:]))
        return first, last


def test_bad_input_rate():
    """Issue 4: garbage, bad CRCs, unknown messages and floods never stall the board and
    the control step keeps its rate: a 100 Hz HIL_SENSOR stream with every gap between
    frames filled with bad input (the link saturated), a 50 Hz stream drowned in the
    heaviest garbage for the parser, and the link limit (frames back to back) with none;
    each frame is answered once, within the bound above (ANSWER_WORK_CYCLES)."""
    rng = random.Random(11)
    enc = Encoder()
    unknown_ids = (5, 99, 150, 200, 254)

    def mixed(i, n):  # 35 bytes a gap at 100 Hz: four kinds of bad input in turn
        kind = i % 4
        if kind == 0:
            return no_magic(rng, n)
        if kind == 1:  # two HEARTBEATs with a bad CRC (17 + 17) and one garbage byte
            return bad_crc(enc.msg('HEARTBEAT', 0, 6, 8, 0, 0, 3)) * 2 + no_magic(rng, n - 34)
        if kind == 2:  # a frame of an id the board does not know, good CRC for its extra;
            # every other one ends in a magic, right before the next sensor frame
            return unknown_frame(rng, unknown_ids[i % 5], n - 8, end_in_magic=i % 8 == 2)
        # an oversized v2 header (FD FF: 255 bytes claimed) cut by garbage
        return b'\xFD\xFF\x00\x00\x01\x01\x01\x6b\x00\x00' + no_magic(rng, n - 10)

    def heavy(i, n):  # 142 bytes a gap at 50 Hz
        parts = [bad_crc(enc.hil_sensor(T0 + i)),                     # 72: parsed whole, then refused
                 enc.msg('ATTITUDE', i, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0),  # 36: good, but not for the board
                 b'\xFE' * 12,                                         # false starts back to back
                 bytes(10)]                                            # (flushes the last one)
        body = b''.join(parts)
        return body + no_magic(rng, n - len(body))

    period_100hz = 107  # byte times: 107 * 1496 cycles = 10.0 ms
    rate_run('rate, 100 Hz + bad input filling the link', 200, period_100hz, mixed)
    rate_run('rate, 50 Hz + heavy garbage filling the link', 100, 214, heavy)
    rate_run('rate, frames back to back (the link limit)', 300, 72, lambda i, n: b'')


def test_ram():
    with VBoard() as vb:
        vb.wait_idle()
        arm_with_stream(vb, T0)
        stream(vb, 20, T0 + 10 * STEP_US)
        vb.send(vb.enc.msg('PARAM_REQUEST_LIST', 1, 1))
        vb.send(bytes(random.Random(3).randrange(256) for _ in range(2000)))
        vb.send(vb.enc.param_set('MOT_PWM_CEIL', 9999.0))
        vb.take()
        vb.send(vb.enc.command(520))
        vb.command('run 50000')
        free = int(vb.command('mem?', 'mem')[1])
        own = [t for t in vb.texts() if t.startswith('sram free')]
        own_free = int(own[0].split()[2].rstrip(',')) if own else -1
        print('# SRAM never touched after a workout: %d of 8192 bytes (firmware says %d)' % (free, own_free))
        R.check(free >= 2048, 'ram: at least 2 KB of SRAM never touched (%d B)' % free)
        R.check(own and abs(own_free - free) <= 64, "ram: the firmware's own high-water mark agrees (%s)" % own)
        R.check(any(t.startswith('hilbench-fw ') for t in vb.texts()),
                'ram: MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES repeats the build id')


def crash_run(elf):
    """Runs a firmware that dies under --fast with a side channel; returns (exit code,
    stderr, the exit event's line)."""
    import socket
    ours, theirs = socket.socketpair()
    p = subprocess.Popen([VBOARD, '--fast', '--side-fd', str(theirs.fileno()), elf], pass_fds=[theirs.fileno()],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    theirs.close()
    try:
        _, err = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        _, err = p.communicate()
    ours.settimeout(1.0)
    side = b''
    try:
        while True:
            chunk = ours.recv(65536)
            if not chunk:
                break
            side += chunk
    except socket.timeout:
        pass
    ours.close()
    exits = [line for line in side.decode(errors='replace').splitlines() if line.startswith('exit ')]
    return p.returncode, err, exits[-1] if exits else None


def test_vboard_process():
    """The vboard as a process: --link, --link-fd, SIGTERM, a dead firmware, a bad ELF."""
    import signal
    import subprocess
    import tempfile
    from vb import ELF, ROOT, VBOARD
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-')
    link = os.path.join(tmp, 'board')
    with VBoard(extra=['--link', link]) as vb:
        vb.wait_idle()
        R.check(os.path.realpath(link) == vb.pty_path, 'vboard: --link points at the pty')
        fd = os.open(link, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        os.close(fd)
        vb.proc.send_signal(signal.SIGTERM)
        rc = vb.proc.wait(timeout=5)
        R.check(rc == 0, 'vboard: SIGTERM ends it cleanly (exit %s)' % rc)
        R.check(not os.path.lexists(link), 'vboard: and removes its link')
    # --link-fd: UART0 on a socket the parent passes (the server's way), not a pty
    import socket
    ours, theirs = socket.socketpair()
    proc = subprocess.Popen([VBOARD, '--realtime', '--link-fd', str(theirs.fileno()), ELF],
                            pass_fds=[theirs.fileno()], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    theirs.close()
    first = proc.stdout.readline().strip()
    R.check(first == 'fd %d' % ours.fileno() or first.startswith('fd '),
            'vboard --link-fd: the ready line names the descriptor (%r)' % first)
    ours.settimeout(0.2)
    def heartbeat_in(b):  # a whole v1 HEARTBEAT frame: FE 09 seq sys comp 00, 9 + 2 more
        i = b.find(b'\xfe\x09')
        return i >= 0 and len(b) >= i + 17 and b[i + 5] == 0
    got, deadline = b'', time.monotonic() + 5
    while time.monotonic() < deadline and not heartbeat_in(got):
        try:
            got += ours.recv(4096)
        except socket.timeout:
            pass
    R.check(heartbeat_in(got), 'vboard --link-fd: a HEARTBEAT comes over the socket (%d bytes)' % len(got))
    ours.close()
    try:
        rc = proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        rc = proc.wait()
    err = proc.stderr.read()
    R.check(rc == 0 and 'link write' not in err,
            'vboard --link-fd: the host closing the socket ends it cleanly (exit %s %s)' % (rc, err.strip()[-80:]))
    p = subprocess.run([VBOARD, '--link', link, '--link-fd', '0', ELF], capture_output=True, text=True, timeout=20)
    R.check(p.returncode == 64 and 'give one' in p.stderr, 'vboard: --link with --link-fd is refused')
    p = subprocess.run([VBOARD, '--link-fd', '0', ELF], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=20)
    R.check(p.returncode != 0 and 'not a connected stream socket' in p.stderr,
            'vboard: --link-fd on something that is not a socket is a clear error (%s)' % p.stderr.strip()[-70:])
    for name, phrase in (('firmware_crash.elf', 'firmware stopped (sleep with interrupts off'),
                         ('firmware_crash_write.elf', 'firmware crashed: CORE: *** Invalid write address'),
                         ('firmware_crash_jump.elf', 'firmware crashed: no message from simavr')):
        rc, err, exit_ev = crash_run(os.path.join(ROOT, 'build', 'tests', name))
        R.check(rc == 3 and phrase in err and exit_ev and phrase in exit_ev,
                'vboard: %s ends the vboard, exit 3, the reason on stderr and in the exit event '
                '(exit %s: %r; event %r)' % (name, rc, err.strip()[-90:], (exit_ev or '')[-90:]))
    p = subprocess.run([VBOARD, os.path.join(tmp, 'missing.elf')], capture_output=True, text=True, timeout=20)
    R.check(p.returncode != 0 and 'cannot read firmware' in p.stderr, 'vboard: a missing ELF is a clear error')
    p = subprocess.run([VBOARD, '--bogus', ELF], capture_output=True, text=True, timeout=20)
    R.check(p.returncode == 64 and p.stderr.count('\n') == 1 and "'--bogus'" in p.stderr and '--help' in p.stderr,
            'vboard: a bad option is one line naming it and --help (%s)' % p.stderr.strip())
    p = subprocess.run([VBOARD, '--help'], capture_output=True, text=True, timeout=20)
    R.check(p.returncode == 0 and p.stdout.startswith('usage:') and 'Exit: 0' in p.stdout,
            'vboard: --help prints the usage with the exit codes')
    flash = os.path.join(ROOT, 'firmware_shim', 'avr', 'flash.sh')
    hexfile = os.path.join(ROOT, 'build', 'firmware_shim.hex')
    p = subprocess.run([flash, os.path.join(tmp, 'ttyACM9'), hexfile], capture_output=True, text=True)
    R.check(p.returncode == 2 and 'does not exist' in p.stderr, 'flash: a missing port says so: %s' % p.stderr.strip())
    master, slave = os.openpty()
    p = subprocess.run([flash, os.ttyname(slave), hexfile], capture_output=True, text=True)
    R.check(p.returncode == 2 and 'busy' in p.stderr, 'flash: a port another program holds is busy: %s'
            % p.stderr.strip()[:90])
    os.close(master)
    os.close(slave)
    os.rmdir(tmp)


def run_vboard(args, pass_fds=(), timeout=20):
    """Runs the vboard to completion; returns (exit code, stdout, stderr)."""
    try:
        p = subprocess.run([VBOARD] + args, capture_output=True, text=True, timeout=timeout,
                           pass_fds=pass_fds, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as e:
        return None, e.stdout or '', e.stderr or ''
    return p.returncode, p.stdout, p.stderr


def refused(what, args, phrase, pass_fds=()):
    """A bad argument: exit 64, exactly one line on stderr that says what is wrong,
    nothing on stdout (no pty path: nothing was started)."""
    rc, out, err = run_vboard(args, pass_fds)
    lines = err.splitlines()
    R.check(rc == 64 and len(lines) == 1 and lines[0].startswith('vboard: ') and phrase in lines[0]
            and out == '', 'args: %s is refused (exit %s, %r%s)'
            % (what, rc, err.strip()[:110], ', stdout %r' % out[:40] if out else ''))


def avr_build(tmp, name, source, *flags, mcu='atmega2560'):
    src = os.path.join(tmp, name + '.c')
    with open(src, 'w') as f:
        f.write(source)
    out = os.path.join(tmp, name)
    subprocess.run(['avr-gcc', '-mmcu=' + mcu, '-Os', *flags, src, '-o', out], check=True)
    return out


def test_vboard_args():
    """Every bad argument is one clear line and exit 64 before anything starts; the
    firmware must be an AVR ELF executable with code, for the ATmega2560."""
    import socket
    import tempfile
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-args-')
    try:
        for opt in ('--link-fd', '--side-fd', '--budget-us', '--tx-tail-us', '--gather-us'):
            refused('%s abc' % opt, [opt, 'abc', ELF], '%s wants a whole number' % opt)
        for bad in ('0', '-5', '12x', '999', '20001', '1e4', ' 6000', '99999999999999999999999'):
            refused('--budget-us %r' % bad, ['--fast', '--budget-us', bad, ELF], "--budget-us wants a whole number in 1000..20000, not '%s'" % bad)
        refused('--tx-tail-us 0', ['--fast', '--tx-tail-us', '0', ELF], 'in 1000..20000')
        refused('--gather-us 100001', ['--fast', '--gather-us', '100001', ELF], 'in 0..100000')
        refused('--budget-us without a value', ['--fast', ELF, '--budget-us'], '--budget-us needs a value')
        refused('--link with an empty path', ['--link', '', ELF], '--link needs a value')
        refused('--link followed by another option', ['--link', '--fast', ELF],
                "--link needs a value, not the option '--fast'")
        refused('--side-fd 99 (closed)', ['--side-fd', '99', ELF], '--side-fd 99 is not an open file descriptor')
        refused('--link-fd 99 (closed)', ['--link-fd', '99', ELF], '--link-fd 99 is not an open file descriptor')
        r, w = os.pipe()
        refused('--side-fd on a read-only pipe end', ['--side-fd', str(r), ELF], 'is open read-only', pass_fds=[r])
        refused('--link-fd on a pipe', ['--link-fd', str(w), ELF], 'not a connected stream socket', pass_fds=[w])
        os.close(r)
        os.close(w)
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        listener.bind(os.path.join(tmp, 'sock'))
        listener.listen(1)
        refused('--link-fd on a listening, unconnected socket', ['--link-fd', str(listener.fileno()), ELF],
                'not a connected stream socket', pass_fds=[listener.fileno()])
        listener.close()
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        refused('--link-fd on a datagram socket', ['--link-fd', str(udp.fileno()), ELF],
                'not a connected stream socket', pass_fds=[udp.fileno()])
        udp.close()
        a, b = socket.socketpair()
        refused('--side-fd the same as --link-fd', ['--link-fd', str(b.fileno()), '--side-fd', str(b.fileno()), ELF],
                'both %d' % b.fileno(), pass_fds=[b.fileno()])
        a.close()
        b.close()
        refused('--fast --realtime', ['--fast', '--realtime', ELF], '--fast and --realtime exclude each other')
        refused('--realtime --fast', ['--realtime', '--fast', ELF], '--fast and --realtime exclude each other')
        refused('two ELFs', [ELF, ELF], 'one firmware ELF only')
        refused('no ELF', ['--fast'], 'no firmware ELF given')
        refused('an unknown option', ['--budget', '6000', ELF], "unknown option '--budget'")
        refused('--link in a missing directory', ['--link', os.path.join(tmp, 'no', 'board'), ELF],
                'cannot make --link')
        # the firmware file
        refused('a missing firmware', [os.path.join(tmp, 'missing.elf')], 'cannot read firmware')
        refused('a directory as firmware', [tmp], 'cannot read firmware')
        refused('a text file (/etc/passwd)', ['/etc/passwd'], "'/etc/passwd' is not an AVR ELF firmware: not an ELF file")
        empty = os.path.join(tmp, 'empty.elf')
        open(empty, 'wb').close()
        refused('an empty file', [empty], 'not an AVR ELF firmware: not an ELF file')
        refused('a host ELF (%s)' % sys.executable, [os.path.realpath(sys.executable)],
                'not an AVR ELF firmware: an ELF file, but not 32-bit')
        with open(ELF, 'rb') as f:
            elf = f.read()
        arm = os.path.join(tmp, 'arm.elf')
        with open(arm, 'wb') as f:
            f.write(elf[:18] + struct.pack('<H', 40) + elf[20:])  # e_machine EM_ARM
        refused('a 32-bit ELF for another machine', [arm], 'for machine 40, not EM_AVR (83)')
        cut = os.path.join(tmp, 'cut.elf')
        with open(cut, 'wb') as f:
            f.write(elf[:3000])
        refused('an AVR ELF cut short', [cut], 'not an AVR ELF firmware: an AVR ELF cut short')
        head = os.path.join(tmp, 'head.elf')
        with open(head, 'wb') as f:
            f.write(elf[:30])
        refused('an ELF cut short in its header', [head], 'cut short in its header')
        obj = avr_build(tmp, 'obj.o', 'int f(int x) { return x + 1; }\n', '-c')
        refused('an AVR object file', [obj], 'not a linked executable')
        nocode = os.path.join(tmp, 'nocode.elf')
        subprocess.run(['avr-objcopy', '-R', '.text', '-R', '.data', ELF, nocode], check=True,
                       stderr=subprocess.DEVNULL)
        refused('an AVR ELF without code', [nocode], 'it has no code')
        m328 = avr_build(tmp, 'm328.elf', '#include <avr/avr_mcu_section.h>\n'
                         'AVR_MCU(16000000, "atmega328p");\nint main(void) { for (;;) {} }\n',
                         '-I/usr/include/simavr', mcu='atmega328p')
        refused('an ELF built for the atmega328p', [m328], 'is built for atmega328p')
        # and good values are taken, not silently replaced: a longer budget keeps the
        # board busy longer after one frame (~15 ms at the default 6000 us)
        spans = {}
        for budget in ('6000', '20000'):
            with VBoard(extra=['--budget-us', budget, '--tx-tail-us', '2000', '--gather-us', '0']) as vb:
                vb.wait_idle()
                vb.send(vb.enc.hil_sensor(T0))
                idle = [int(e[1]) for e in vb.events if e[0] == 'idle'][-1]
                spans[budget] = (idle - vb.last_busy_cycle()) / 16000
                R.check(len(answers(vb)) == 1, 'args: --budget-us %s is accepted and the board answers' % budget)
        # 20000: busy for the frame's 72 bytes (6.7 ms) plus the 20 ms budget, to the 1 ms
        # slice; 6000: the answer's bytes and the 2 ms tail after them outlast the budget
        want_ms = 72 * BYTE_CYCLES / 16000 + 20
        R.check(abs(spans['20000'] - want_ms) <= 1.5 and spans['6000'] < want_ms - 5,
                'args: --budget-us 20000 keeps the board busy for the frame + 20 ms (%.1f ms, want %.1f; '
                '%.1f ms at 6000)' % (spans['20000'], want_ms, spans['6000']))
        # side-channel commands are checked too: `run` wants a whole number of microseconds
        with VBoard() as vb:
            vb.wait_idle()
            errors = []
            for bad in ('run abc', 'run -5', 'run 10x'):
                n = len(vb.events)
                vb.side.send(bad.encode() + b'\n')
                deadline = time.time() + 10
                while not any(e and e[0] == 'error' for e in vb.events[n:]) and time.time() < deadline:
                    vb.pump(0.05)
                errors += [' '.join(e) for e in vb.events[n:] if e and e[0] == 'error']
            R.check(len(errors) == 3 and all('run wants microseconds' in e for e in errors),
                    'args: `run` with a bad number is an error event, not `run 0` (%s)' % errors[:1])
            R.check(vb.state == 'idle', 'args: and the board stays idle')
    finally:
        subprocess.run(['rm', '-rf', tmp])


def test_vboard_link():
    """--link PATH replaces only a stale symlink: a file or a directory at PATH is
    someone's, refused (exit 64) and left as it was; at exit the vboard removes PATH
    only while it still points at its own pty."""
    import tempfile
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-link-')
    try:
        path = os.path.join(tmp, 'board')
        with open(path, 'w') as f:
            f.write('precious\n')
        refused('--link on a regular file', ['--link', path, ELF], 'exists and is not a symlink')
        with open(path) as f:
            R.check(f.read() == 'precious\n', 'link: and the file is still there, untouched')
        os.unlink(path)
        os.mkdir(path)
        refused('--link on a directory', ['--link', path, ELF], 'exists and is not a symlink')
        R.check(os.path.isdir(path), 'link: and the directory is still there')
        os.rmdir(path)
        os.symlink(os.path.join(tmp, 'gone'), path)  # stale, from an earlier run
        with VBoard(extra=['--link', path]) as vb:
            vb.wait_idle()
            R.check(os.path.realpath(path) == vb.pty_path, 'link: a stale symlink is replaced by one to the pty')
        R.check(not os.path.lexists(path), 'link: which goes at exit')
        for what in ('another symlink', 'a file'):
            with VBoard(extra=['--link', path]) as vb:
                vb.wait_idle()
                os.unlink(path)  # someone took the path over while it ran
                if what == 'a file':
                    with open(path, 'w') as f:
                        f.write('mine\n')
                else:
                    os.symlink('/dev/null', path)
            R.check(os.path.lexists(path) and (os.path.isfile(path) or os.readlink(path) == '/dev/null'),
                    'link: at exit %s put at the path meanwhile is left alone' % what)
            os.unlink(path)
    finally:
        subprocess.run(['rm', '-rf', tmp])


# Timer 1 on OC1A (CH2, PB5) as the firmware sets it up, 1500 us, for 150 ms; then the
# timer stops and the pin is held low.
PWM_STOP_FW = r"""
#include <avr/io.h>
#include <util/delay.h>
int main(void)
{
    DDRB |= _BV(PB5);
    ICR1 = 4081;
    OCR1A = 2999;
    TCCR1A = _BV(COM1A1) | _BV(WGM11);
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS11);
    for (int i = 0; i < 15; i++)
        _delay_ms(10);
    TCCR1B = 0;
    TCCR1A = 0;
    PORTB &= ~_BV(PB5);
    for (;;) {
    }
}
"""


def side_error(vb, line):
    """Sends a side-channel command; returns its reply or error lines (joined)."""
    n = len(vb.events)
    vb.side.send(line.encode() + b'\n')
    deadline = time.time() + 5
    while not any(e and e[0] in ('error', 'peek') for e in vb.events[n:]) and time.time() < deadline:
        vb.pump(0.05)
    return [' '.join(e) for e in vb.events[n:] if e and e[0] in ('error', 'peek')]


def test_side_channel():
    """`pwm?` is what an ESC sees now: a width while pulses come, 0 once they have stopped
    for two periods. `peek ADDR` answers every address: two bytes inside the data space,
    an error line outside it or for what is not a number."""
    import tempfile
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-side-')
    try:
        elf = avr_build(tmp, 'pwm_stop.elf', PWM_STOP_FW, '-DF_CPU=16000000UL')
        with VBoard(elf=elf) as vb:
            vb.wait_idle()  # the first 100 ms: pulses on CH2
            running = vb.pwm_now()
            vb.command('run 100000')  # to 200 ms: stopped at 150
            stopped = vb.pwm_now()
        R.check(near(running, [0, 1500, 0, 0]), 'side channel: pwm? reads 1500 us on CH2 while it pulses (%s)' % running)
        R.check(stopped == [0, 0, 0, 0], 'side channel: and 0 once the timer stopped (%s)' % stopped)
    finally:
        subprocess.run(['rm', '-rf', tmp])
    with VBoard() as vb:
        vb.wait_idle()
        good = [side_error(vb, 'peek ' + a) for a in ('0x200', '0x21fe', '8190')]
        R.check(all(len(g) == 1 and g[0].startswith('peek 0x') and len(g[0].split()) == 4 for g in good),
                'side channel: peek inside the data space answers two bytes (%s)' % good)
        bad = {a: side_error(vb, 'peek ' + a) for a in ('-1', '0x21ff', '0x2200', '99999', 'abc', '0x200x',
                                                       '99999999999999999999999')}
        R.check(all(len(v) == 1 and v[0].startswith('error peek wants an address 0..0x21fe') for v in bad.values()),
                'side channel: peek outside it or not a number is an error line (%s)' % bad)
        R.check(vb.proc.poll() is None and near(vb.pwm_now(), [1000] * 4), 'side channel: and the board runs on')


FAKE_AVRDUDE = """#!/bin/sh
echo "$@" > "$FAKE_ARGS"
exit "$FAKE_RC"
"""


def test_flash():
    """firmware_shim/avr/flash.sh refuses what is not a serial port it may open, each
    with its own message, before avrdude runs; says which link rate the hex speaks
    (HEX.baud from mk/firmware.mk); and when avrdude fails, its exit code comes back
    with a hint at another program on the port (ModemManager, a ground station; `sudo
    fuser -v` when not root, `fuser -v` as root) and at the bootloader. avrdude itself is a stand-in here (a real one waits 30 s on
    a pty that never answers)."""
    import tempfile
    flash = os.path.join(ROOT, 'firmware_shim', 'avr', 'flash.sh')
    hexfile = os.path.join(ROOT, 'build', 'firmware_shim.hex')
    tmp = tempfile.mkdtemp(prefix='hilbench-flash-')
    try:
        def run(port, hexpath=hexfile, rc=1, prefix=()):
            env = dict(os.environ, PATH=os.path.join(tmp, 'bin') + ':' + os.environ['PATH'],
                       FAKE_ARGS=os.path.join(tmp, 'args'), FAKE_RC=str(rc))
            if os.path.exists(env['FAKE_ARGS']):
                os.unlink(env['FAKE_ARGS'])
            p = subprocess.run(list(prefix) + [flash, port, hexpath], capture_output=True, text=True, env=env,
                               timeout=30)
            ran = os.path.exists(env['FAKE_ARGS'])
            return p.returncode, p.stdout, p.stderr, ran
        os.mkdir(os.path.join(tmp, 'bin'))
        with open(os.path.join(tmp, 'bin', 'avrdude'), 'w') as f:
            f.write(FAKE_AVRDUDE)
        os.chmod(os.path.join(tmp, 'bin', 'avrdude'), 0o755)
        plain = os.path.join(tmp, 'plain')
        open(plain, 'w').close()
        # major 5: this shell's own terminal and the pty multiplexer (a new pty with
        # nothing behind it, which avrdude once waited on for minutes)
        for port in ['/dev/null', plain, '/dev/tty', '/dev/ptmx'] + \
                [p for p in ('/dev/pts/ptmx',) if os.path.exists(p)]:
            rc, out, err, ran = run(port)
            R.check(rc == 2 and 'not a serial device' in err and not ran,
                    'flash: %s is not a serial device (exit %s: %s)' % (port, rc, err.strip()))
        master, slave = os.openpty()
        name = os.ttyname(slave)
        os.close(slave)  # free: nobody holds the slave side
        if os.geteuid() == 0:  # root opens anything: ask as nobody (the pty is root's, 0620)
            rc, out, err, ran = run(name, prefix=('setpriv', '--reuid=65534', '--regid=65534', '--clear-groups'))
        else:
            os.chmod(name, 0)
            rc, out, err, ran = run(name)
            os.chmod(name, 0o620)
        R.check(rc == 2 and 'not permitted' in err and 'dialout' in err and not ran,
                'flash: a port it may not open says not permitted (exit %s: %s)' % (rc, err.strip()))
        hexcopy = os.path.join(tmp, 'fw.hex')
        with open(hexfile) as f, open(hexcopy, 'w') as g:
            g.write(f.read())
        with open(hexcopy + '.baud', 'w') as f:
            f.write('500000\n')
        rc, out, err, ran = run(name, hexcopy, rc=1)
        with open(os.path.join(tmp, 'args')) as f:
            args = f.read().split()
        # the hint is worded for who runs it: root sees every user's programs itself
        hint = ('fuser -v %s' if os.getuid() == 0 else 'sudo fuser -v %s') % name
        R.check(rc == 1 and ran and hint in err and ('sudo' in err) == (os.getuid() != 0)
                and 'ModemManager' in err
                and 'bootloader' in err, 'flash: avrdude failing gives its exit code and the hint (exit %s: %s)'
                % (rc, err.strip()[:160]))
        R.check(args[args.index('-P') + 1] == name and args[args.index('-b') + 1] == '115200' and '-D' in args
                and 'flash:w:%s:i' % hexcopy in args, 'flash: avrdude gets the port, 115200, -D and the hex (%s)'
                % ' '.join(args))
        R.check('fixed 500000 baud' in out, 'flash: it says the hex speaks a fixed 500000 baud (%s)' % out.strip())
        with open(hexcopy + '.baud', 'w') as f:
            f.write('usb-sense\n')
        rc, out, err, ran = run(name, hexcopy, rc=0)
        R.check(rc == 0 and ran and not err and '115200 baud on USB, 57600 on a telemetry radio' in out
                and 'BAUD=N' in out, 'flash: a good flash, no hint; the USB-sense build says so (%s)' % out.strip())
        os.unlink(hexcopy + '.baud')
        rc, out, err, ran = run(name, hexcopy, rc=0)
        R.check(rc == 0 and 'not known' in out, 'flash: no .baud file: the rate is not known (%s)' % out.strip())
        # a port another program holds: named (program, PID, command line), avrdude not run
        holder = os.open(name, os.O_RDWR | os.O_NOCTTY)
        sleeper = subprocess.Popen(['sleep', '60'], stdin=holder)
        os.close(holder)
        try:
            for args in ((name, hexcopy), ('--check-port', name)):
                rc, out, err, ran = run(*args)
                R.check(rc == 2 and not ran and 'is busy: held by sleep (PID %d: sleep 60)' % sleeper.pid in err
                        and 'Close it' in err, 'flash %s: a port held by another program names it (exit %s: %s)'
                        % (args[0], rc, err.strip()[:200]))
        finally:
            sleeper.kill()
            sleeper.wait()
        rc, out, err, ran = run(name, hexcopy, rc=0)
        R.check(rc == 0 and ran and 'busy' not in err, 'flash: once its holder is gone the port is free (exit %s: %s)'
                % (rc, err.strip()[:120]))
        # a PATH with everything but avrdude: the package to install, and make deps, which
        # installs it (scripts/deps.sh lists it)
        farm = os.path.join(tmp, 'no-avrdude')
        os.mkdir(farm)
        for d in os.environ['PATH'].split(':'):
            for exe in (os.listdir(d) if os.path.isdir(d) else ()):
                if exe != 'avrdude' and not os.path.lexists(os.path.join(farm, exe)):
                    os.symlink(os.path.join(d, exe), os.path.join(farm, exe))
        with open(os.path.join(ROOT, 'scripts', 'deps.sh')) as f:
            deps_has_it = ' avrdude' in f.read()
        for args in ((name, hexcopy), ('--check-port', name)):
            p = subprocess.run([flash, *args], capture_output=True, text=True, timeout=30,
                               env=dict(os.environ, PATH=farm))
            R.check(p.returncode == 2 and deps_has_it and "package 'avrdude'" in p.stderr
                    and 'apt-get install avrdude' in p.stderr and "'make deps'" in p.stderr
                    and 'command not found' not in p.stderr,
                    'flash %s: no avrdude on PATH: the Debian package and make deps (exit %s: %s)'
                    % (args[0], p.returncode, p.stderr.strip()[:200]))
        os.close(master)
    finally:
        subprocess.run(['rm', '-rf', tmp])


def baud_of(vb):
    vb.take()
    vb.send(vb.enc.command(520))
    texts = [t for t in vb.texts() if t.startswith('sram free')]
    return int(texts[0].split('baud ')[1].split(',')[0]) if texts else None


# A firmware built with a fixed rate (make firmware BAUD=N) keeps it whatever PA1 says;
# the tests run on the default build unless FW_FIXED_BAUD=N says otherwise (the rate
# seen at boot must not decide it: a firmware that ignored PA1 would pass).
FIXED_BAUD = int(os.environ['FW_FIXED_BAUD']) if os.environ.get('FW_FIXED_BAUD') else None


def test_radio():
    """PA1 high (a telemetry radio instead of USB): 57600 baud, as ArduPilot does,
    unless the build fixed the rate (make firmware BAUD=...)."""
    with VBoard() as vb:
        vb.wait_idle()
        usb = baud_of(vb)
    with VBoard(extra=['--radio']) as vb:
        vb.wait_idle()
        radio = baud_of(vb)
        R.check(usb == (FIXED_BAUD or 115200), 'radio: the board reports 115200 baud on USB (%s)' % usb)
        want = FIXED_BAUD or 57600
        R.check(radio == want, 'radio: PA1 high selects %s baud (USB %s, radio %s)' % (want, usb, radio))
        vb.send(vb.enc.hil_sensor(T0))
        got = answers(vb)
        busy = vb.last_busy_cycle()
        R.check(len(got) == 1, 'radio: and the link still answers')
        idle = [int(e[1]) for e in vb.events if e[0] == 'idle'][-1]
        # 72 bytes in at 57,142 baud take 13.9 ms and 29 out 5.6 ms: a step is busy
        # ~28 ms; at 115200 it is ~15 ms
        R.check(want != 57600 or idle - busy > 16 * 22000, 'radio: bytes are timed at 57600 (%.1f ms busy)'
                % ((idle - busy) / 16000))


def byte_cycles_one_frame(vb, t):
    """Answers one frame; returns (answers, the board's byte time in cycles: the median
    gap between the bytes it sent, from --tx-events)."""
    n0 = len(vb.events)
    vb.send(vb.enc.hil_sensor(t))
    tx = [int(e[1]) for e in vb.events[n0:] if e[0] == 'tx']
    gaps = sorted(b - a for a, b in zip(tx, tx[1:]))
    return len(answers(vb)), gaps[len(gaps) // 2] if gaps else None


def test_usb_switch():
    """The USB-sense pin is watched all along, as ArduCopter's check_usb_mux does:
    pulling the cable (PA1 high, driven by the vboard's `pa1 1`) switches UART0 to
    57600 at runtime, plugging it back (`pa1 0`) to 115200, and the link answers at
    each rate (a build with BAUD= keeps its fixed rate)."""
    with VBoard(extra=['--tx-events']) as vb:
        vb.wait_idle()
        usb = baud_of(vb)
        n, usb_b = byte_cycles_one_frame(vb, T0)
        vb.command('pa1 1', 'pa1')
        vb.command('run 20000')
        radio = baud_of(vb)
        n2, radio_b = byte_cycles_one_frame(vb, T0 + STEP_US)
        vb.command('pa1 0', 'pa1')
        vb.command('run 20000')
        back = baud_of(vb)
        n3, back_b = byte_cycles_one_frame(vb, T0 + 2 * STEP_US)
        fixed = FIXED_BAUD is not None
        R.check((usb, radio, back) == ((FIXED_BAUD,) * 3 if fixed else (115200, 57600, 115200)),
                'usb switch: 115200 on USB, 57600 once PA1 goes high, 115200 again when it goes low (%s %s %s)'
                % (usb, radio, back))
        R.check(n == n2 == n3 == 1, 'usb switch: the link answers at each rate (%d %d %d)' % (n, n2, n3))
        # simavr times a byte as 11 bits: (UBRR + 1) * 8 * 11 cycles, UBRR 16 or 34
        R.check(fixed or (usb_b, radio_b, back_b) == (1496, 3080, 1496),
                'usb switch: the bytes go out at the new rate (%s, %s, %s cycles a byte)' % (usb_b, radio_b, back_b))


def split(w):
    """(left - right, front - rear) of the four outputs, in us: M1 front-right,
    M2 rear-left, M3 front-left, M4 rear-right."""
    return (w[1] + w[2] - w[0] - w[3]) / 2, (w[0] + w[2] - w[1] - w[3]) / 2


def test_attitude_target():
    """The attitude part of SET_ATTITUDE_TARGET: a roll target right side down speeds
    the left motors, left side down the right ones, a nose-up pitch target the front
    ones, and a level target leaves the split alone (COMPASS_DEC 0 so that the heading
    the magnetometer gives is the target's yaw of 0; the sensors stay level, so the
    first answers after the target say which way the controller pushes)."""
    def first_split(roll_deg, pitch_deg, target=1):
        r, p = math.radians(roll_deg) / 2, math.radians(pitch_deg) / 2
        q = (math.cos(r) * math.cos(p), math.sin(r) * math.cos(p), math.cos(r) * math.sin(p), -math.sin(r) * math.sin(p))
        with VBoard() as vb:
            vb.wait_idle()
            stream(vb, 3, T0)
            vb.send(vb.enc.param_set('COMPASS_DEC', 0.0))
            arm_with_stream(vb, T0 + 3 * STEP_US)
            if target != 1:  # the thrust from one for us, the attitude from the other
                vb.send(vb.enc.attitude_target(0.5, mask=0x07 | 0x80))
            vb.send(vb.enc.attitude_target(0.5, q=q, target=target))
            stream(vb, 4, T0 + 13 * STEP_US)
            got = [split(servo4(d)) for d in answers(vb)]
            return [sum(x[k] for x in got[:3]) / 3 for k in (0, 1)]
    level = first_split(0, 0)
    right_down, left_down, nose_up = first_split(10, 0), first_split(-10, 0), first_split(0, 10)
    R.check(abs(level[0]) < 5 and abs(level[1]) < 5, 'attitude target: level, the split stays even '
            '(left-right %.1f, front-rear %.1f us)' % tuple(level))
    R.check(right_down[0] > 50 and abs(right_down[1]) < 10,
            'attitude target: roll +10 deg speeds the left motors (left-right %+.1f us, front-rear %+.1f)'
            % tuple(right_down))
    R.check(left_down[0] < -50 and abs(left_down[0] + right_down[0]) < 5,
            'attitude target: roll -10 deg the right ones, as much (left-right %+.1f us)' % left_down[0])
    R.check(nose_up[1] > 50 and abs(nose_up[0]) < 10,
            'attitude target: pitch +10 deg speeds the front motors (front-rear %+.1f us, left-right %+.1f)'
            % (nose_up[1], nose_up[0]))
    other, everyone = first_split(10, 0, target=7), first_split(10, 0, target=0)
    R.check(abs(other[0]) < 5 and abs(everyone[0] - right_down[0]) < 5,
            'attitude target: one for system 7 is ignored, one for 0 taken (left-right %+.1f, %+.1f us)'
            % (other[0], everyone[0]))


def test_alt_target():
    """SET_POSITION_TARGET_LOCAL_NED turns altitude hold on: a target above asks for more
    thrust than one below, and the collective of SET_ATTITUDE_TARGET no longer passes
    through. With the z bit masked it changes nothing. (The sensors here stand still, so
    only the first frames after the target say which way the controller pushes.)"""
    def outputs(target_z, thrust=0.5, mask=0x0FF8, target=1):
        with VBoard() as vb:
            vb.wait_idle()
            arm_with_stream(vb, T0)
            vb.send(vb.enc.attitude_target(thrust))
            if target_z is not None:
                vb.send(vb.enc.msg('SET_POSITION_TARGET_LOCAL_NED', 0, 0.0, 0.0, target_z, 0.0, 0.0, 0.0,
                                   0.0, 0.0, 0.0, 0.0, 0.0, mask, target, 1, 1))
            stream(vb, 8, T0 + 10 * STEP_US)
            got = answers(vb)
            return sum(sum(servo4(d)) / 4 for d in got[2:8]) / 6
    hold_up, hold_down = outputs(-2.0), outputs(2.0)
    R.check(hold_up > hold_down + 5, 'alt target: 2 m above gives more thrust than 2 m below (%.1f vs %.1f us)'
            % (hold_up, hold_down))
    low, high = outputs(-2.0, thrust=0.1), outputs(-2.0, thrust=0.9)
    R.check(abs(low - high) < 1, 'alt target: under altitude hold the collective does not pass through '
            '(%.1f vs %.1f us)' % (low, high))
    masked, manual = outputs(-2.0, mask=0x0FFF), outputs(None)
    R.check(abs(masked - manual) < 1, 'alt target: with z masked it changes nothing (%.0f vs %.0f us)'
            % (masked, manual))
    other, alone = outputs(-2.0, thrust=0.1, target=7), outputs(None, thrust=0.1)
    R.check(abs(other - low) > 5 and abs(other - alone) < 1,
            'alt target: one for system 7 is ignored (%.1f us: thrust 0.1 as without it, %.1f; '
            'held, %.1f)' % (other, alone, low))


def test_altitude():
    """The board reports its altitude estimate in LOCAL_POSITION_NED (z = -alt, vz =
    -climb, nothing horizontal) at the rate of ATTITUDE, each half a period after an
    ATTITUDE, so that no answer is followed by both."""
    with VBoard() as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'altitude: arms')
        vb.take()
        n = 100  # 1 s of sensor time, the barometer climbing 0.5 m/s from the arming point
        for i in range(n):
            vb.send(vb.enc.hil_sensor(T0 + (10 + i) * STEP_US, alt_m=0.005 * i))
        msgs = vb.take()
        pos = [d for m, d in msgs if m == 'LOCAL_POSITION_NED']
        atts = [d for m, d in msgs if m == 'ATTITUDE']
        R.check(23 <= len(pos) <= 26 and abs(len(pos) - len(atts)) <= 1,
                'altitude: LOCAL_POSITION_NED at ~25 Hz of sensor time, as ATTITUDE (%d and %d in 1 s)'
                % (len(pos), len(atts)))
        R.check(pos and all(d['x'] == 0 and d['y'] == 0 and d['vx'] == 0 and d['vy'] == 0 for d in pos),
                'altitude: no horizontal estimate claimed')
        last = pos[-1] if pos else {'z': 0.0, 'vz': 0.0}
        R.check(-0.55 < last['z'] < -0.25 and -0.8 < last['vz'] < -0.2,
                'altitude: z and vz follow the climb (z %.3f m, vz %.3f m/s; baro 0.495 m, 0.5 m/s)'
                % (last['z'], last['vz']))
        zs = [d['z'] for d in pos]
        R.check(all(b <= a + 0.02 for a, b in zip(zs, zs[1:])), 'altitude: z falls as the board climbs (%s)'
                % [round(z, 3) for z in zs[:6]])
        both, seen = 0, set()
        for m, d in msgs:
            if m == 'SERVO_OUTPUT_RAW':
                both += seen == {'ATTITUDE', 'LOCAL_POSITION_NED'}
                seen = set()
            elif m in ('ATTITUDE', 'LOCAL_POSITION_NED'):
                seen.add(m)
        R.check(both == 0, 'altitude: never ATTITUDE and LOCAL_POSITION_NED after the same answer (%d)' % both)


def test_size():
    """Our own flash budget of 32 KB for .text + .data (the ATmega2560 has 256 KB; see
    tests/bench/RESULTS.firmware.md), and 4 KB of static SRAM."""
    elf = os.path.join(ROOT, 'build', 'firmware_shim.elf')
    out = subprocess.run(['avr-size', elf], capture_output=True, text=True).stdout.split('\n')
    text, data, bss = (int(x) for x in out[1].split()[:3])
    print('# flash %d B (.text %d + .data %d) of 32768, static SRAM %d B' % (text + data, text, data, data + bss))
    R.check(text + data <= 32768, 'size: flash %d B within the 32768 B budget' % (text + data))
    R.check(data + bss <= 4096, 'size: static SRAM %d B within 4096 B' % (data + bss))


def param_table(vb):
    """Every parameter by name, from a PARAM_REQUEST_LIST."""
    vb.take('PARAM_VALUE')
    vb.send(vb.enc.msg('PARAM_REQUEST_LIST', 1, 1))
    vb.command('run 200000')
    return {d['param_id']: d['param_value'] for n, d in vb.take('PARAM_VALUE')}


def biased_acc(roll_deg, pitch_deg, g=9.80665):
    """What an accelerometer mounted roll_deg, pitch_deg off level reads on a level vehicle."""
    r, p = math.radians(roll_deg), math.radians(pitch_deg)
    return (g * math.sin(p), -g * math.cos(p) * math.sin(r), -g * math.cos(p) * math.cos(r))


def calibrate(vb, *params):
    """MAV_CMD_PREFLIGHT_CALIBRATION (241); returns (ack results, STATUSTEXTs)."""
    vb.take()
    vb.send(vb.enc.command(241, *params))
    acks = [d for n, d in vb.take('COMMAND_ACK')]
    return [(d['command'], d['result']) for d in acks], vb.texts()


LEVEL = (0.0, 0.0, 0.0, 0.0, 2.0)  # param5 = 2: the level calibration


def test_level():
    """MAV_CMD_PREFLIGHT_CALIBRATION param5=2 stores the accelerometer's level error in
    AHRS_TRIM_X/Y (ArduPilot's "calibrate level"), after which the estimate reads level."""
    roll_deg, pitch_deg = 2.0, -1.5
    acc = biased_acc(roll_deg, pitch_deg)
    with VBoard() as vb:
        vb.wait_idle()
        before = param_table(vb)
        R.check(before.get('AHRS_TRIM_X') == 0.0 and before.get('AHRS_TRIM_Y') == 0.0,
                'level: the trims start at 0 (%s %s)' % (before.get('AHRS_TRIM_X'), before.get('AHRS_TRIM_Y')))
        stream(vb, 20, T0, acc=acc)
        att = [d for n, d in vb.take('ATTITUDE')]
        R.check(att and abs(math.degrees(att[-1]['roll']) - roll_deg) < 0.1
                and abs(math.degrees(att[-1]['pitch']) - pitch_deg) < 0.1,
                'level: before, the biased accelerometer tilts the estimate (%s)'
                % ([round(math.degrees(att[-1][k]), 2) for k in ('roll', 'pitch')] if att else None))
        acks, texts = calibrate(vb, *LEVEL)  # while the stream is live (reading the list takes 200 ms)
        R.check(acks == [(241, 0)], 'level: COMMAND_ACK ACCEPTED (%s)' % acks)
        said = [t for t in texts if t.startswith('level calibrated: trim x ')]
        words = said[0].split() if said else []
        R.check(len(words) == 8 and words[5] == 'y' and words[7] == 'deg'
                and abs(float(words[4]) - roll_deg) <= 0.02 and abs(float(words[6]) - pitch_deg) <= 0.02,
                'level: STATUSTEXT says the new trims in degrees (%s)' % texts)
        after = param_table(vb)
        tx, ty = after.get('AHRS_TRIM_X', 0.0), after.get('AHRS_TRIM_Y', 0.0)
        R.check(abs(tx - math.radians(roll_deg)) < 3e-4 and abs(ty - math.radians(pitch_deg)) < 3e-4,
                'level: PARAM_VALUE AHRS_TRIM_X/Y are the bias (%.5f %.5f rad, want %.5f %.5f)'
                % (tx, ty, math.radians(roll_deg), math.radians(pitch_deg)))
        R.check(all(after[k] == v for k, v in before.items() if not k.startswith('AHRS_TRIM_')),
                'level: and no other parameter changed')
        stream(vb, 20, T0 + 20 * STEP_US, acc=acc)
        att = [d for n, d in vb.take('ATTITUDE')]
        R.check(att and all(abs(math.degrees(d[k])) < 0.05 for d in att for k in ('roll', 'pitch')),
                'level: afterwards the same frames read level (%s)'
                % [[round(math.degrees(d[k]), 3) for k in ('roll', 'pitch')] for d in att[:3]])
        acks, texts = calibrate(vb, *LEVEL)
        again = param_table(vb)
        R.check(acks == [(241, 0)] and abs(again['AHRS_TRIM_X'] - tx) < 1e-4 and abs(again['AHRS_TRIM_Y'] - ty) < 1e-4,
                'level: calibrating again, still level, keeps the trims (%s %s)'
                % (again['AHRS_TRIM_X'], again['AHRS_TRIM_Y']))
        for params, what in (((1.0,), 'gyro'), ((0.0, 0.0, 1.0), 'barometer'), ((0.0, 0.0, 0.0, 0.0, 1.0), 'full accel'),
                             ((0.0, 0.0, 0.0, 0.0, 2.0, 1.0), 'level with param6')):
            acks, texts = calibrate(vb, *params)
            R.check(acks == [(241, 3)] and any(t.startswith('calibration: level only') for t in texts),
                    'level: %s calibration is UNSUPPORTED with a STATUSTEXT (%s %s)' % (what, acks, texts))
        R.check(arm_with_stream(vb, T0 + 40 * STEP_US), 'level: arms')
        acks, texts = calibrate(vb, *LEVEL)
        R.check(acks == [(241, 1)] and 'level calibration refused: armed' in texts,
                'level: armed, TEMPORARILY_REJECTED (%s %s)' % (acks, texts))
        vb.send(vb.enc.arm(False))
        final = param_table(vb)
        R.check(final['AHRS_TRIM_X'] == again['AHRS_TRIM_X'] and final['AHRS_TRIM_Y'] == again['AHRS_TRIM_Y'],
                'level: refusals leave the trims as they were')


def test_level_refused():
    """No level calibration without a live sensor stream: none yet, or one that stopped."""
    with VBoard() as vb:
        vb.wait_idle()
        acks, texts = calibrate(vb, *LEVEL)
        R.check(acks == [(241, 1)] and 'level calibration refused: no sensor stream' in texts,
                'level refused: before any sensor frame, TEMPORARILY_REJECTED (%s %s)' % (acks, texts))
        stream(vb, 10, T0, acc=biased_acc(3.0, 1.0))
        vb.command('run 300000')  # 300 ms: three times FS_TIMEOUT_MS
        acks, texts = calibrate(vb, *LEVEL)
        R.check(acks == [(241, 1)] and 'level calibration refused: no sensor stream' in texts,
                'level refused: after the stream stopped, too (%s %s)' % (acks, texts))
        table = param_table(vb)
        R.check(table.get('AHRS_TRIM_X') == 0.0 and table.get('AHRS_TRIM_Y') == 0.0,
                'level refused: the trims stay 0')
        stream(vb, 3, T0 + 40 * STEP_US, acc=biased_acc(3.0, 1.0))
        acks, texts = calibrate(vb, *LEVEL)
        R.check(acks == [(241, 0)], 'level refused: and once the stream is back it is accepted (%s)' % acks)


CASES = {'boot': test_boot, 'stream': test_stream, 'gps': test_gps, 'armed': test_armed, 'failsafe': test_failsafe,
         'failsafe_gap': test_failsafe_gap, 'repeat_after_disarm': test_repeat_after_disarm,
         'repeat_failsafe': test_repeat_failsafe, 'nonfinite': test_nonfinite, 'fs_timeout': test_fs_timeout,
         'arm_refused': test_arm_refused, 'pwm_ceiling': test_pwm_ceiling,
         'ocr_timing': test_ocr_timing, 'step_budget': test_step_budget, 'params': test_params, 'motor_test': test_motor_test, 'texts': test_texts,
         'motor_duration': test_motor_duration, 'param_target': test_param_target, 'fast': test_fast,
         'realtime': test_realtime, 'bad_input': test_bad_input, 'bad_input_rate': test_bad_input_rate, 'ram': test_ram,
         'vboard': test_vboard_process, 'args': test_vboard_args,
         'link': test_vboard_link, 'side_channel': test_side_channel, 'flash': test_flash,
         'radio': test_radio, 'usb_switch': test_usb_switch, 'alt_target': test_alt_target,
         'attitude_target': test_attitude_target,
         'level': test_level, 'level_refused': test_level_refused, 'altitude': test_altitude,
         'size': test_size}


# ---- frames back in time (fwmisc) ---------------------------------------------------

def test_back_in_time_failsafe():
    """Only a frame newer than the last keeps the failsafe off: armed, a server that
    alternates two old times (T-10 ms, T, T-10 ms, ...) for 60 frames is no live stream,
    each answered from the outputs as they are, and the pins fall to 1000 us
    FS_TIMEOUT_MS after the last new frame, as silence would."""
    with VBoard() as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'back in time: arms')
        vb.send(vb.enc.attitude_target(0.5))
        last = stream(vb, 5, T0 + 10 * STEP_US)[-1]
        last_end = vb.last_busy_cycle() + 72 * BYTE_CYCLES
        R.check(min(vb.pwm_now()) > 1050, 'back in time: armed pins above idle first')
        vb.take()
        for i in range(60):
            vb.send(vb.enc.hil_sensor(last - STEP_US if i % 2 == 0 else last))
        got = [servo4(d) for d in answers(vb)]
        check_failsafe_trip(vb, 'back in time: 60 alternating old frames', 60, got, last_end)


def test_back_in_time_steps():
    """Armed, a frame older than the last runs no flight_step (the profile ELF's flight
    region is not entered); disarmed, a frame back in time starts a new time base (a
    new run starts its frames at 1 s again, a short one may have ended just after):
    it is flown, and the board arms on the new stream and flies it."""
    with VBoard(elf=PROFILE_ELF, marks=True) as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'back in time, steps: arms')
        last = stream(vb, 5, T0 + 10 * STEP_US)[-1]
        n0 = flight_steps(vb)
        for k in (1, 2, 5):
            vb.send(vb.enc.hil_sensor(last - k * STEP_US))
        n_old = flight_steps(vb) - n0
        stream(vb, 3, last + STEP_US)
        n_new = flight_steps(vb) - n0 - n_old
        R.check((n_old, n_new) == (0, 3), 'back in time, steps: armed, 3 old frames run no flight_step, '
                '3 new ones do (%d, %d)' % (n_old, n_new))
        vb.send(vb.enc.arm(False))
        vb.take()
        n1 = flight_steps(vb)
        stream(vb, 4, T0 + STEP_US)  # just after the start of the last stream
        R.check(flight_steps(vb) - n1 == 4, 'back in time, steps: disarmed, a stream back in time is flown '
                '(%d of 4 frames)' % (flight_steps(vb) - n1))
    for what, t_new in (('1 s, as a new run', 1_000_000), ('50 ms back', T0 + 60 * STEP_US - 50_000)):
        with VBoard() as vb:
            vb.wait_idle()
            arm_with_stream(vb, T0)
            stream(vb, 50, T0 + 10 * STEP_US)
            vb.send(vb.enc.arm(False))
            vb.take()
            R.check(arm_with_stream(vb, t_new), 'back in time, new base (%s): arms on the new stream' % what)
            vb.send(vb.enc.attitude_target(0.6))
            seen = pins_follow(vb, t_new + 10 * STEP_US, 20, 'back in time, new base (%s)' % what)
            R.check(seen and all(1050 < x <= 1900 for w in seen for x in w)
                    and not any(x.startswith('failsafe') for x in vb.texts()),
                    'back in time, new base (%s): flown, no failsafe (%s, %s)' % (what, seen[-1:], vb.texts()))


CASES.update({'back_in_time_failsafe': test_back_in_time_failsafe, 'back_in_time_steps': test_back_in_time_steps})


# ---- review fixes (fw) ---------------------------------------------------------------

def test_repeat_armed():
    """Armed, a repeated frame (the same time_usec, other sensor values) is answered
    with the widths of the answer it repeats, not a flight_step's on its new values,
    and the pins do not move."""
    with VBoard(elf=PROFILE_ELF, marks=True) as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'repeat armed: arms')
        vb.send(vb.enc.attitude_target(0.6))
        last = stream(vb, 5, T0 + 10 * STEP_US, gyro=(0.1, -0.05, 0.02))[-1]
        before = servo4(answers(vb)[-1])
        pins_before = vb.pwm_now()
        flights = flight_steps(vb)
        c0 = vb.cycle()
        # values that a flight_step would answer quite differently
        vb.send(vb.enc.hil_sensor(last, gyro=(2.0, -2.0, 1.0), acc=(3.0, -3.0, -7.0)))
        again = answers(vb)
        pins_after = vb.pwm_now()
        moved = [(ch, w) for r, ch, w in vb.pwm_events(c0) if abs(w - before[ch - 1]) > 0.5]
        R.check(min(before) > 1000 and len(again) == 1 and again[0]['time_usec'] == last & 0xFFFFFFFF
                and servo4(again[0]) == before,
                'repeat armed: the repeat gets the same widths, above 1000 us (%s, repeat %s)'
                % (before, [servo4(d) for d in again]))
        R.check(near(pins_before, before, 0.5) and near(pins_after, before, 0.5) and not moved,
                'repeat armed: and the pins do not change (%s then %s, other widths %s)'
                % (pins_before, pins_after, moved[:3]))
        R.check(flight_steps(vb) == flights, 'repeat armed: no flight_step for it (%d)' % (flight_steps(vb) - flights))
        # the check can fail: the next new frame with those values is flown, and differs
        vb.send(vb.enc.hil_sensor(last + STEP_US, gyro=(2.0, -2.0, 1.0), acc=(3.0, -3.0, -7.0)))
        new = servo4(answers(vb)[-1])
        R.check(new != before, 'repeat armed: a new frame with those values answers otherwise (%s)' % new)


def test_param_list_armed():
    """A PARAM_REQUEST_LIST while armed, or during a motor test, in --fast: the list
    comes out (every index once) alongside the lockstep answers, and the board sees no
    pause in the stream that the server did not make, so the failsafe does not trip,
    nor does the motor test stop (the firmware sends one PARAM_VALUE per answered
    frame then: all at once, 37 of them held the board ~124 ms between two frames)."""
    with VBoard() as vb:
        vb.wait_idle()
        R.check(arm_with_stream(vb, T0), 'param list armed: arms')
        vb.send(vb.enc.attitude_target(0.55))
        t = stream(vb, 5, T0 + 10 * STEP_US)[-1]
        vb.take()
        vb.send(vb.enc.msg('PARAM_REQUEST_LIST', 1, 1))
        stream(vb, 60, t + STEP_US)
        msgs = vb.take()
        vals = [d for m, d in msgs if m == 'PARAM_VALUE']
        outs = [servo4(d) for m, d in msgs if m == 'SERVO_OUTPUT_RAW']
        texts = [d['text'] for m, d in msgs if m == 'STATUSTEXT']
        count = vals[0]['param_count'] if vals else 0
        R.check(count > 30 and sorted(d['param_index'] for d in vals) == list(range(count)),
                'param list armed: the whole list comes, every index once (%d of %d)' % (len(vals), count))
        R.check(len(outs) == 60 and all(min(w) > 1000 for w in outs) and not texts,
                'param list armed: no failsafe, armed all along (%d answers, last %s, %s)'
                % (len(outs), outs[-1:], texts))
    with VBoard() as vb:
        vb.wait_idle()
        t = stream(vb, 10, T0)[-1]
        acks, _ = motor_cmd(vb, 2, 1, 1300, 2.0)
        vb.send(vb.enc.msg('PARAM_REQUEST_LIST', 1, 1))
        stream(vb, 60, t + STEP_US)
        texts = vb.texts()
        vals = vb.take('PARAM_VALUE')
        R.check(acks == [0] and len(vals) > 30 and not texts and near(vb.pwm_now(), [1000, 1300, 1000, 1000]),
                'param list, motor test: the list comes and the test runs on (%d values, %s, pins %s)'
                % (len(vals), texts, vb.pwm_now()))


def running_motor_test(vb, motor, pwm_us, secs):
    """A booted board with a stream, then a motor test by PWM and 3 more frames: (its
    ACK results, the newest frame's time, the pins as the test drives them)."""
    vb.wait_idle()
    t = stream(vb, 10, T0)[-1]
    acks, _ = motor_cmd(vb, motor, 1, pwm_us, secs)
    t = stream(vb, 3, t + STEP_US)[-1]
    return acks, t, vb.pwm_now()


def test_motor_ceiling():
    """MOT_PWM_CEIL lowered during a motor test caps the test pulse at once, on the pins
    too; and a test the stream's loss stopped says so, not "motor test done"."""
    with VBoard() as vb:
        acks, t, running = running_motor_test(vb, 3, 1800, 5.0)
        kept, texts = set_param(vb, 'MOT_PWM_CEIL', 1400.0)
        t = stream(vb, 3, t + STEP_US)[-1]
        got = [servo4(d) for d in answers(vb)]
        capped = vb.pwm_now()
        R.check(acks == [0] and near(running, [1000, 1000, 1800, 1000]) and kept == 1400.0,
                'motor ceiling: a test at 1800 us runs, the ceiling goes to 1400 (%s, %s)' % (running, kept))
        R.check(got and all(w == [1000, 1000, 1400, 1000] for w in got) and near(capped, [1000, 1000, 1400, 1000]),
                'motor ceiling: the test is capped at 1400 us, answers and pins (%s, pins %s)' % (got, capped))
        vb.take()
        vb.command('run 200000')  # the stream stops: the test must end
        texts = vb.texts()
        R.check(near(vb.pwm_now(), [1000] * 4) and texts == ['motor test: no sensor stream'],
                'motor ceiling: a test ended by the stream\'s loss says so (%s)' % texts)


def test_motor_test_replayed_frames():
    """Two old frames resent in turn are no live stream during a motor test either: the
    test stops for the stream's loss FS_TIMEOUT_MS after the newest frame, as with one
    frame repeated, and does not spin on to its duration."""
    with VBoard() as vb:
        acks, t, running = running_motor_test(vb, 2, 1300, 20.0)
        vb.take()
        old = [vb.enc.hil_sensor(t - STEP_US), vb.enc.hil_sensor(t)]
        for i in range(60):  # each its own write: ~0.5 s of the board's clock in all
            vb.send(old[i % 2])
        got = [servo4(d) for d in answers(vb)]  # before any silence: the frames alone
        texts = vb.texts()
        R.check(acks == [0] and near(running, [1000, 1300, 1000, 1000]),
                'motor test, replayed frames: the test runs first (%s)' % running)
        R.check(len(got) == 60 and got[0][1] == 1300 and got[-1] == [1000] * 4 and
                near(vb.pwm_now(), [1000] * 4) and texts == ['motor test: no sensor stream'],
                'motor test, replayed frames: two old frames in turn stop it as the stream\'s loss, '
                'while they still come (%d answers, first %s, last %s, pins %s, %s)'
                % (len(got), got[:1], got[-1:], vb.pwm_now(), texts))


# Floods the side channel: every PORTK write is a `mark` line with --marks, every byte
# sent (TX_BYTES of them, 115200 baud) a `tx` line with --tx-events; the UART keeps
# --fast busy until the last is out, then the board idles (and takes commands).
# CRASH_AFTER: a store past SRAM after that many turns, which simavr calls a crash.
SIDE_FLOOD_FW = r"""
#include <avr/io.h>
#include <stdint.h>
#ifndef TX_BYTES
#define TX_BYTES 0xFFFFFFFFUL
#endif
int main(void)
{
    DDRK = 0xff;
    UBRR0 = 16;
    UCSR0A = _BV(U2X0);
    UCSR0B = _BV(TXEN0);
    uint32_t sent = 0;
    for (uint32_t i = 0;; i++) {
        PORTK = (uint8_t)i;
        if (sent < TX_BYTES && (UCSR0A & _BV(UDRE0))) {
            UDR0 = 0x55;
            sent++;
        }
#ifdef CRASH_AFTER
        if (i == CRASH_AFTER)
            *(volatile uint8_t *)(RAMEND + 0x100) = 0x42;
#endif
    }
}
"""


def unread_side_run(elf, args, end, run_s=0.7):
    """Runs the vboard with a side channel nobody reads; end(proc, side) ends it (or
    not). Returns (exit code or None if it still ran 5 s after, seconds from the end
    to the exit, stderr, bytes that did reach the side channel)."""
    import socket
    ours, theirs = socket.socketpair()
    p = subprocess.Popen([VBOARD, '--side-fd', str(theirs.fileno())] + args + [elf], pass_fds=[theirs.fileno()],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    theirs.close()
    try:
        time.sleep(run_s)  # the flood fills the socket and the vboard's own buffer
        start = time.time()
        end(p, ours)
        try:
            rc = p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            rc = None
        took = time.time() - start
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        err = p.stderr.read()
        p.stderr.close()
    ours.setblocking(False)
    got = 0
    try:
        while True:
            chunk = ours.recv(1 << 20)
            if not chunk:
                break
            got += len(chunk)
    except (BlockingIOError, ConnectionResetError):  # reset: it closed with our `quit` unread
        pass
    ours.close()
    return rc, took, err, got


def test_side_unread():
    """A parent that stops reading the side channel does not keep the vboard alive:
    SIGTERM, `quit` and a firmware crash each end it within about a second (the
    flush at exit is bounded), exit codes as usual, and stderr says how many bytes
    were dropped."""
    import signal
    import tempfile
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-unread-')
    try:
        flood = avr_build(tmp, 'flood.elf', SIDE_FLOOD_FW, '-DF_CPU=16000000UL')
        crash = avr_build(tmp, 'flood_crash.elf', SIDE_FLOOD_FW, '-DF_CPU=16000000UL', '-DCRASH_AFTER=600000UL')
        # 25,000 bytes: 37M cycles busy, ~0.5 s of wall time, 500 KB of tx lines
        tx = avr_build(tmp, 'flood_tx.elf', SIDE_FLOOD_FW, '-DF_CPU=16000000UL', '-DTX_BYTES=25000UL')
        cases = (('SIGTERM, --marks, --fast', flood, ['--fast', '--marks'],
                  lambda p, s: p.send_signal(signal.SIGTERM), 0, 0.7),
                 ('SIGTERM, --marks, --realtime', flood, ['--realtime', '--marks'],
                  lambda p, s: p.send_signal(signal.SIGTERM), 0, 0.7),
                 ('quit, --tx-events', tx, ['--fast', '--tx-events'], lambda p, s: s.send(b'quit\n'), 0, 2.0),
                 ('a crash, --marks', crash, ['--fast', '--marks'], lambda p, s: None, 3, 0.7))
        for what, elf, args, end, want_rc, run_s in cases:
            rc, took, err, got = unread_side_run(elf, args, end, run_s)
            R.check(rc == want_rc and took < 3.0 and 'side channel not read' in err and 'bytes dropped' in err
                    and got > 10000, 'side unread: %s ends it (exit %s after %.1f s, %d bytes read later; %r)'
                    % (what, rc, took, got, err.strip()[-150:]))
            if what.startswith('SIGTERM'):  # and says so last, for a run that lost it
                R.check('stopped by signal 15 (Terminated)' in err.strip().split('\n')[-1],
                        'side unread: %s: its last word is the signal (%r)' % (what, err.strip()[-120:]))
    finally:
        subprocess.run(['rm', '-rf', tmp])


def test_side_full_exit():
    """A full side-channel buffer still ends with the `exit` line (room is kept for it):
    nobody reads while a flood fills the socket and the vboard's 1 MB, lines are dropped
    (and said), then SIGTERM and a reader that takes everything gets the exit line last.
    A reader that hung up is said to be gone, not "not read for 1000 ms"."""
    import signal
    import socket
    import tempfile
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-full-')
    try:
        flood = avr_build(tmp, 'flood.elf', SIDE_FLOOD_FW, '-DF_CPU=16000000UL')
        ours, theirs = socket.socketpair()
        p = subprocess.Popen([VBOARD, '--side-fd', str(theirs.fileno()), '--fast', '--marks', flood],
                             pass_fds=[theirs.fileno()], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
        theirs.close()
        data = b''
        try:
            time.sleep(1.0)  # the flood fills the socket and the 1 MB buffer
            p.send_signal(signal.SIGTERM)
            ours.settimeout(5)
            deadline = time.time() + 10
            while time.time() < deadline:
                chunk = ours.recv(1 << 20)
                if not chunk:
                    break
                data += chunk
            rc = p.wait(timeout=5)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
            err = p.stderr.read()
            p.stderr.close()
            ours.close()
        lines = data.decode(errors='replace').split('\n')
        lines = [l for l in lines if l]
        dropped = any(l.startswith('dropped ') for l in lines)
        R.check(rc == 0 and dropped and lines and lines[-1].startswith('exit '),
                'side full: after a full buffer (lines dropped: %s) the exit line comes last '
                '(exit %s, %d bytes, last %r)' % (dropped, rc, len(data), lines[-1][:80] if lines else None))

        ours, theirs = socket.socketpair()
        p = subprocess.Popen([VBOARD, '--side-fd', str(theirs.fileno()), '--fast', '--marks', flood],
                             pass_fds=[theirs.fileno()], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
        theirs.close()
        try:
            time.sleep(0.7)
            ours.close()  # the reader hangs up with the buffer full
            time.sleep(0.2)
            start = time.time()
            p.send_signal(signal.SIGTERM)
            rc = p.wait(timeout=5)
            took = time.time() - start
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
            err = p.stderr.read()
            p.stderr.close()
        R.check(rc == 0 and 'reader gone' in err and 'not read for' not in err and took < 0.9,
                'side full: a reader that hung up is "gone" at exit, no 1 s wait (exit %s after '
                '%.2f s; %r)' % (rc, took, err.strip()[-150:]))
    finally:
        subprocess.run(['rm', '-rf', tmp])


def test_sighup():
    """SIGHUP (the terminal the vboard ran in closed) is a clean exit as SIGTERM is:
    exit 0 and the --link symlink gone."""
    import signal
    import tempfile
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-hup-')
    try:
        link = os.path.join(tmp, 'board')
        with VBoard(extra=['--link', link]) as vb:
            vb.wait_idle()
            linked = os.path.realpath(link) == vb.pty_path
            vb.proc.send_signal(signal.SIGHUP)
            try:
                rc = vb.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                rc = None
            R.check(linked and rc == 0 and not os.path.lexists(link),
                    'sighup: SIGHUP ends it cleanly (exit %s) and removes its link (%s)' % (rc, os.path.lexists(link)))
    finally:
        subprocess.run(['rm', '-rf', tmp])


def test_other_avr():
    """A firmware for another AVR without a .mmcu section (plain avr-gcc -mmcu=...) is
    refused by its header's architecture, not run as an ATmega2560; one for the 2560
    without .mmcu still runs."""
    import tempfile
    tmp = tempfile.mkdtemp(prefix='hilbench-vboard-mcu-')
    try:
        src = 'int main(void) { for (;;) {} }\n'
        for mcu, arch in (('attiny85', 25), ('atmega328p', 5)):
            elf = avr_build(tmp, mcu + '.elf', src, mcu=mcu)
            refused('an ELF for the %s without .mmcu' % mcu, [elf],
                    'is built for AVR architecture %d (e_flags), not 6 (avr6)' % arch)
        elf = avr_build(tmp, 'm2560.elf', src)
        rc, out, err = run_vboard(['--fast', elf], timeout=1.5)
        out, err = (x.decode() if isinstance(x, bytes) else x for x in (out, err))
        R.check(rc is None and out.startswith('/dev/'), 'other avr: an atmega2560 ELF without .mmcu runs (%s %r)'
                % (rc, err.strip()[-80:]))
    finally:
        subprocess.run(['rm', '-rf', tmp])


CASES.update({'repeat_armed': test_repeat_armed, 'param_list_armed': test_param_list_armed,
              'motor_ceiling': test_motor_ceiling, 'motor_test_replayed': test_motor_test_replayed_frames,
              'side_unread': test_side_unread,
              'side_full_exit': test_side_full_exit, 'sighup': test_sighup,
              'other_avr': test_other_avr})


if __name__ == '__main__':
    names = sys.argv[1:] or list(CASES)
    for name in names:
        start = time.time()
        try:
            CASES[name]()
        except Exception as e:  # a crashed case is a failed case, and the rest still run
            R.check(False, '%s: raised %r' % (name, e))
        print('# %s took %.1f s' % (name, time.time() - start), flush=True)
    sys.exit(R.summary())
