#!/usr/bin/env python3
"""bench_firmware.py - what firmware_shim costs on the ATmega2560, measured in simavr.

Cycle counts are exact: the profile ELF (HIL_PROFILE) writes a region number to PORTK
at every boundary (firmware_shim/avr/profile.h, and the flight code's stage hooks), the
vboard (--marks) reports each write with its cycle, and this script adds up the time
between them. Interrupt handlers mark themselves (region 3) and are counted apart.

  1. flash and data+bss of build/firmware_shim.elf (avr-size)
  2. flight_step per sensor frame over every frame from the first (the estimator's
     initialisation) and its stages on armed frames; over the 40,000-cycle budget (or
     flash or SRAM over theirs) the script exits 1
  3. parse/decode/encode per HIL_SENSOR frame, and the CPU share of the link work
     (UART ISRs + MAVLink) at the 157 Hz link limit
  4. OCR register write to the first pulse that carries it, on the pins (the vboard
     models the chip's OCR double buffer: firmware_shim/vboard/ocr_buffer.h)
  5. how much faster than real time the vboard runs in --fast lockstep
"""
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), 'firmware'))
from vb import ELF, PROFILE_ELF, VBoard  # noqa: E402

F_CPU = 16_000_000
T0 = 1_000_000
LINK_HZ = 157
NAMES = {0: 'idle', 2: 'dispatch', 3: 'isr', 4: 'poll', 5: 'parse', 6: 'decode', 7: 'encode',
         20: 'estimator', 21: 'controller', 22: 'mixer', 23: 'supervisor', 24: 'tick'}


def sizes():
    out = subprocess.run(['avr-size', '-A', ELF], capture_output=True, text=True, check=True).stdout
    sec = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith('.') and parts[1].isdigit():
            sec[parts[0]] = int(parts[1])
    flash = sec.get('.text', 0) + sec.get('.data', 0)
    ram = sec.get('.data', 0) + sec.get('.bss', 0)
    return flash, ram


def per_frame_regions(events):
    """Splits the mark stream at each flight_step entry; sums cycles per region. The
    last frame runs to the end of the stream (its flight stages are whole; its link
    and idle time are not, so link figures leave it out)."""
    frames, acc = [], None
    prev_cycle, region = None, 0
    for e in events:
        if e[0] != 'mark':
            continue
        cycle, value = int(e[1]), int(e[2])
        if prev_cycle is not None and acc is not None:
            acc[region] = acc.get(region, 0) + cycle - prev_cycle
        if value == 1 and region != 3:
            if acc is not None:
                frames.append(acc)
            acc = {}
        region, prev_cycle = value, cycle
    if acc is not None:
        frames.append(acc)
    return frames


def fold(regions):
    """Region numbers to names; the flight entry (1) and PWM write marks join their stage."""
    out = {}
    for r, c in regions.items():
        name = NAMES.get(r, 'tick' if r >= 40 or r == 1 else 'r%d' % r)
        if r == 1:
            name = 'estimator'
        out[name] = out.get(name, 0) + c
    return out


def bench_cycles():
    """Every frame from the first: 12 disarmed (the first initialises the estimator),
    then arming and 200 armed frames with a 1 degree roll target."""
    with VBoard(elf=PROFILE_ELF, marks=True) as vb:
        vb.wait_idle()
        enc = vb.enc
        dt = 1_000_000 // LINK_HZ
        t = T0
        n_boot = len(vb.events)
        for _ in range(12):
            vb.send(enc.hil_sensor(t))
            t += dt
        vb.send(enc.arm(True))
        vb.send(enc.attitude_target(0.55, q=(0.9996573, 0.0174524, 0.0, 0.0)))
        n0 = len(vb.events)
        for i in range(200):
            g = 0.05 * ((i % 9) - 4) / 4
            vb.send(enc.hil_sensor(t, gyro=(g, -g / 2, g / 4), acc=(0.1 * g, -0.1 * g, -9.80665)))
            t += dt
        pwm_marks = [(int(e[1]), int(e[2]) - 1) for e in vb.events[n0:] if e[0] == 'ocr']
        pwm_ev = vb.pwm_events(int(vb.events[n0][1]) if vb.events[n0][0] != 'mark' else 0)
        every = [fold(f) for f in per_frame_regions(vb.events[n_boot:])]
        armed = [fold(f) for f in per_frame_regions(vb.events[n0:])][1:-1]
        answers = len([m for m in vb.msgs if m[0] == 'SERVO_OUTPUT_RAW'])
    return every, armed, pwm_marks, pwm_ev, answers


def ocr_delays(pwm_marks, pwm_ev):
    """For each OCR register write (the vboard's `ocr` events, at the cycle the firmware
    committed the 16-bit value), cycles until the rising edge of the first pulse that
    carries it. A write overtaken by the next one on the same channel before any pulse
    changed never reached the pin and is left out."""
    delays = []
    for ch in range(4):
        writes = [c for c, k in pwm_marks if k == ch]
        rises = [r for r, c, w in pwm_ev if c == ch + 1]
        for k, c in enumerate(writes):
            nxt = writes[k + 1] if k + 1 < len(writes) else float('inf')
            after = [r for r in rises if c < r <= nxt]
            if after:
                delays.append(after[0] - c)
    return delays


def cpu_seconds(pid):
    """user + system CPU time of a process, from /proc (clock ticks of 1/100 s)."""
    with open('/proc/%d/stat' % pid) as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def bench_fast_speed(n=300):
    """Lockstep at 100 Hz sensor time. Wall time depends on how busy the machine is;
    the vboard's own CPU time says how fast it runs on a core of its own."""
    with VBoard(elf=ELF) as vb:
        vb.wait_idle()
        c0, cpu0 = vb.cycle(), cpu_seconds(vb.proc.pid)
        start = time.time()
        for i in range(n):
            vb.send(vb.enc.hil_sensor(T0 + i * 10_000))
        wall = time.time() - start
        sim = (vb.cycle() - c0) / F_CPU
        cpu = cpu_seconds(vb.proc.pid) - cpu0
        t0, cpu0 = time.time(), cpu_seconds(vb.proc.pid)
        vb.command('run 2000000')
        raw_wall, raw_cpu = time.time() - t0, cpu_seconds(vb.proc.pid) - cpu0
    return sim, wall, cpu, n, raw_wall, raw_cpu


def med(xs):
    return statistics.median(xs) if xs else float('nan')


def main():
    flash, ram = sizes()
    print('flash (.text + .data)   %6d B  of 32768 budget  %s' % (flash, 'ok' if flash <= 32768 else 'OVER'))
    print('SRAM  (.data + .bss)    %6d B  of  4096 budget  %s' % (ram, 'ok' if ram <= 4096 else 'OVER'))

    every, frames, pwm_marks, pwm_ev, answers = bench_cycles()
    stages = ['estimator', 'controller', 'mixer', 'supervisor']
    over = flash > 32768 or ram > 4096
    step_all = [sum(f.get(s, 0) for s in stages) for f in every]
    worst = max(range(len(step_all)), key=lambda i: step_all[i])
    print('\nflight_step over every frame, the first included (%d: 12 disarmed, 200 armed), AVR cycles:'
          % len(step_all))
    print('  %-22s %7.0f / %7d   (the max at frame %d)   budget 40000: %s'
          % ('flight_step total', med(step_all), step_all[worst], worst + 1,
             'ok' if step_all[worst] <= 40000 else 'OVER'))
    print('  %-22s %7d   (%s)' % ('first frame', step_all[0],
                                  ', '.join('%s %d' % (s, every[0].get(s, 0)) for s in stages)))
    over = over or step_all[worst] > 40000
    step = [sum(f.get(s, 0) for s in stages) for f in frames]
    print('\nflight_step, armed, %d frames at %d Hz sensor time (AVR cycles, median / max):' % (len(frames), LINK_HZ))
    for s in stages + ['tick']:
        xs = [f.get(s, 0) for f in frames]
        print('  %-22s %7.0f / %7d' % (s + (' (dt + AHRS + alt)' if s == 'estimator' else ''), med(xs), max(xs)))
    print('  %-22s %7.0f / %7d' % ('flight_step total', med(step), max(step)))
    print('  = %.2f ms median, %.2f ms max at 16 MHz' % (med(step) / 16000, max(step) / 16000))

    link = ['parse', 'decode', 'encode', 'dispatch', 'isr']
    print('\nlink work per answered HIL_SENSOR frame (cycles, median):')
    for s in link:
        print('  %-22s %7.0f' % (s, med([f.get(s, 0) for f in frames])))
    per_frame = med([sum(f.get(s, 0) for s in link) for f in frames])
    print('  %-22s %7.0f   -> at %d Hz: %.1f %% of the CPU' % ('UART + MAVLink', per_frame, LINK_HZ,
                                                              100.0 * per_frame * LINK_HZ / F_CPU))
    total = med([sum(f.get(s, 0) for s in link + stages + ['tick']) for f in frames])
    print('  %-22s %7.0f   -> at %d Hz: %.1f %% of the CPU (the rest is the idle loop)'
          % ('everything per frame', total, LINK_HZ, 100.0 * total * LINK_HZ / F_CPU))

    d = ocr_delays(pwm_marks, pwm_ev)
    if d:
        print('\nOCR register write -> rising edge of the pulse carrying it: median %.0f us, min %.0f, max %.0f us'
              ' (%d writes; period 2041 us)' % (med(d) / 16, min(d) / 16, max(d) / 16, len(d)))
    sim, wall, cpu, n, raw_wall, raw_cpu = bench_fast_speed()
    print('\n--fast lockstep: %d frames, %.2f s simulated in %.2f s wall: %.1fx real time, %.0f frames/s'
          % (n, sim, wall, sim / wall, n / wall))
    print('  vboard CPU time %.2f s: %.1fx real time per CPU second (load average %.1f)'
          % (cpu, sim / max(cpu, 0.01), os.getloadavg()[0]))
    print('--fast run 2 s, idle firmware: %.1fx real time wall, %.1fx per CPU second'
          % (2.0 / raw_wall, 2.0 / max(raw_cpu, 0.01)))
    print('answers in the cycle run: %d' % answers)
    if over:
        print('OVER BUDGET (flash, SRAM or flight_step cycles): failing')
    return 1 if over else 0


if __name__ == '__main__':
    sys.exit(main())
