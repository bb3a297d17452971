#!/usr/bin/env python3
"""serial_boot_probe.py — stands in for a serial board that has just been reset.

Holds the master side of a pseudo-terminal, starts the command given (with {PTY}
replaced by the slave's path, as the serial: board), and records when bytes arrive
from it. --close-at S closes the pty S seconds in, as a board unplugged. With
--heartbeat-at S it sends one MAVLink v1 HEARTBEAT (as firmware_shim's
first) S seconds after the start. Prints one line of JSON: the times (s after the
start) of the first byte and of the heartbeat, the bytes received, and the command's
exit status and output."""
import argparse
import json
import os
import pty
import select
import subprocess
import sys
import time
import tty


def x25(data, crc=0xFFFF):
    for b in data:
        t = b ^ (crc & 0xFF)
        t = (t ^ (t << 4)) & 0xFF
        crc = ((crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4)) & 0xFFFF
    return crc


def heartbeat_v1(seq):
    # custom_mode 0, type 2 (quadrotor), autopilot 0, base_mode 0x20 (HIL), state 3, v3
    payload = bytes([0, 0, 0, 0, 2, 0, 0x20, 3, 3])
    head = bytes([len(payload), seq, 1, 1, 0])
    crc = x25(head + payload + bytes([50]))  # HEARTBEAT's CRC_EXTRA
    return bytes([0xFE]) + head + payload + bytes([crc & 0xFF, crc >> 8])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--heartbeat-at", type=float, default=None)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--close-at", type=float, default=None,
                    help="close the pty (the board unplugged) this long after the start")
    ap.add_argument("cmd", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    master, slave = pty.openpty()
    tty.setraw(master)
    path = os.ttyname(slave)
    args = a.cmd[1:] if a.cmd[:1] == ["--"] else a.cmd
    cmd = [c.replace("{PTY}", path) for c in args]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    first_byte = hb_sent = None
    first_bytes = ""
    received = 0
    closed = False
    while time.monotonic() - t0 < a.seconds and proc.poll() is None:
        now = time.monotonic() - t0
        if a.close_at is not None and not closed and now >= a.close_at:
            os.close(master)
            os.close(slave)
            closed = True
        if closed:
            time.sleep(0.02)
            continue
        if a.heartbeat_at is not None and hb_sent is None and now >= a.heartbeat_at:
            os.write(master, heartbeat_v1(0))
            hb_sent = now
        r, _, _ = select.select([master], [], [], 0.02)
        if r:
            try:
                data = os.read(master, 4096)
            except OSError:
                break
            if data and first_byte is None:
                first_byte = time.monotonic() - t0
                first_bytes = data[:24].hex()
            received += len(data)
    if proc.poll() is None:
        proc.terminate()
    out, _ = proc.communicate(timeout=10)
    print(json.dumps({"first_byte_s": first_byte, "heartbeat_s": hb_sent,
                      "bytes": received, "first_bytes": first_bytes, "status": proc.returncode,
                      "output": out.decode(errors="replace")}))
    if not closed:
        os.close(master)
        os.close(slave)
    return 0


if __name__ == "__main__":
    sys.exit(main())
