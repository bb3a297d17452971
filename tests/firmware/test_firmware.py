#!/usr/bin/env python3
"""test_firmware.py - firmware_shim under the virtual board (hilbench-vboard).

Each case starts its own vboard (mostly --fast, where simulated time is a function of
the byte stream), drives it over its pty and checks what comes back and what the
motor pins carry (measured by the vboard from the pin edges). Run one case by name:
tests/firmware/test_firmware.py stream failsafe
"""
import os
import random
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from vb import BYTE_CYCLES, CYCLES_PER_US, PROFILE_ELF, Encoder, Results, VBoard  # noqa: E402

R = Results()
T0 = 5_000_000_000  # sensor times above 2^32, so the echo's truncation is exercised
STEP_US = 10_000


def stream(vb, n, t_start, step=STEP_US, **kw):
    """Sends n HIL_SENSOR frames in lockstep; returns their times."""
    times = [t_start + i * step for i in range(n)]
    for t in times:
        vb.send(vb.enc.hil_sensor(t, **kw))
    return times


def near(widths, want, tol=0.25):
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
        # the same frame again: the same answer, and no second flight_step
        vb.send(vb.enc.hil_sensor(times[-1], gyro=(0.5, 0.5, 0.5)))
        again = answers(vb)
        flights_after = flight_steps(vb)
        R.check(len(again) == 1 and again[0]['time_usec'] == got[-1]['time_usec']
                and servo4(again[0]) == servo4(got[-1]), 'stream: a repeated frame gets the same answer')
        R.check(flights == 40 and flights_after == flights,
                'stream: flight_step ran once per new frame (%d) and not for the repeat (%d)'
                % (flights, flights_after - flights))


CASES = {'boot': test_boot, 'stream': test_stream}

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
