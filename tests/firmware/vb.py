"""vb.py - drive hilbench-vboard from a test: start it, talk MAVLink v1 on its pty,
read its side channel (PWM widths, busy/idle, marks), and always clean up.

The MAVLink framing here is written independently of firmware_shim/mavlink (struct
formats and CRC_EXTRA values from common.xml), so these tests also cross-check the
codec the firmware runs. Only the messages the tests use are here.
"""
import os
import select
import socket
import struct
import subprocess
import time
import termios
import tty

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
VBOARD = os.path.join(ROOT, 'build', 'hilbench-vboard')
ELF = os.path.join(ROOT, 'build', 'firmware_shim.elf')
PROFILE_ELF = os.path.join(ROOT, 'build', 'firmware_shim_profile.elf')
CYCLES_PER_US = 16
BYTE_CYCLES = 1496  # simavr times a UART byte as 11 bits: (UBRR 16 + 1) * 8 * 11

# id: (name, struct format of the v1 payload in wire order, crc_extra, field names)
MSGS = {
    0: ('HEARTBEAT', '<IBBBBB', 50, 'custom_mode type autopilot base_mode system_status mavlink_version'),
    21: ('PARAM_REQUEST_LIST', '<BB', 159, 'target_system target_component'),
    22: ('PARAM_VALUE', '<fHH16sB', 220, 'param_value param_count param_index param_id param_type'),
    23: ('PARAM_SET', '<fBB16sB', 168, 'param_value target_system target_component param_id param_type'),
    30: ('ATTITUDE', '<Iffffff', 39, 'time_boot_ms roll pitch yaw rollspeed pitchspeed yawspeed'),
    32: ('LOCAL_POSITION_NED', '<Iffffff', 185, 'time_boot_ms x y z vx vy vz'),
    36: ('SERVO_OUTPUT_RAW', '<IHHHHHHHHB', 222,
         'time_usec servo1_raw servo2_raw servo3_raw servo4_raw servo5_raw servo6_raw servo7_raw servo8_raw port'),
    76: ('COMMAND_LONG', '<fffffffHBBB', 152,
         'param1 param2 param3 param4 param5 param6 param7 command target_system target_component confirmation'),
    77: ('COMMAND_ACK', '<HB', 143, 'command result'),
    82: ('SET_ATTITUDE_TARGET', '<I4f4fBBB', 49, None),
    84: ('SET_POSITION_TARGET_LOCAL_NED', '<I11fHBBB', 143, None),
    107: ('HIL_SENSOR', '<Q13fI', 108, None),
    113: ('HIL_GPS', '<QiiiHHHhhhHBB', 124, None),
    253: ('STATUSTEXT', '<B50s', 83, 'severity text'),
}
ID = {v[0]: k for k, v in MSGS.items()}


def crc_x25(data, crc=0xFFFF):
    for b in data:
        tmp = b ^ (crc & 0xFF)
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def frame_v1(msgid, payload, seq=0, sysid=255, compid=190, crc_extra=None):
    if crc_extra is None:
        crc_extra = MSGS[msgid][2]
    head = bytes([0xFE, len(payload), seq & 0xFF, sysid, compid, msgid])
    crc = crc_x25(head[1:] + payload + bytes([crc_extra]))
    return head + payload + struct.pack('<H', crc)


class Encoder:
    def __init__(self):
        self.seq = 0

    def msg(self, name, *fields):
        msgid = ID[name]
        payload = struct.pack(MSGS[msgid][1], *fields)
        f = frame_v1(msgid, payload, self.seq)
        self.seq = (self.seq + 1) & 0xFF
        return f

    def hil_sensor(self, time_usec, acc=(0.0, 0.0, -9.80665), gyro=(0.0, 0.0, 0.0),
                   mag=(0.21, 0.0, 0.42), pressure_hpa=1013.25, alt_m=0.0):
        return self.msg('HIL_SENSOR', time_usec, *acc, *gyro, *mag, pressure_hpa, 0.0,
                        alt_m, 20.0, 0x1FFF)

    def hil_gps(self, time_usec, vd_cms=0, fix_type=3):
        return self.msg('HIL_GPS', time_usec, 473977420, 85455940, 488000, 100, 100, 0,
                        0, 0, vd_cms, 0, fix_type, 10)

    def command(self, command, *params):
        p = list(params) + [0.0] * (7 - len(params))
        return self.msg('COMMAND_LONG', *p, command, 1, 1, 0)

    def arm(self, on=True):
        return self.command(400, 1.0 if on else 0.0)

    def param_set(self, name, value):
        return self.msg('PARAM_SET', value, 1, 1, name.encode(), 9)

    def attitude_target(self, thrust, q=(1.0, 0.0, 0.0, 0.0), mask=0x07, target=1):
        return self.msg('SET_ATTITUDE_TARGET', 0, *q, 0.0, 0.0, 0.0, thrust, target, 1, mask)


class Parser:
    """Splits a byte stream into (name, dict) messages; counts what it could not use."""

    def __init__(self):
        self.buf = b''
        self.bad = 0
        self.start = 0     # offset in the whole stream of self.buf[0]
        self.spans = []    # (first byte, end, (name, dict)) in the whole stream, every message

    def _drop(self, n):
        self.buf = self.buf[n:]
        self.start += n

    def feed(self, data):
        self.buf += data
        out = []
        while True:
            i = self.buf.find(b'\xFE')
            if i < 0:
                self.bad += len(self.buf)
                self._drop(len(self.buf))
                return out
            if i:
                self.bad += i
                self._drop(i)
            if len(self.buf) < 8 or len(self.buf) < 8 + self.buf[1]:
                return out
            n = self.buf[1]
            frame, msgid = self.buf[:8 + n], self.buf[5]
            info = MSGS.get(msgid)
            crc = struct.unpack('<H', frame[6 + n:8 + n])[0]
            if info and crc == crc_x25(frame[1:6 + n] + bytes([info[2]])):
                out.append(decode(msgid, frame[6:6 + n]))
                self.spans.append((self.start, self.start + 8 + n, out[-1]))
                self._drop(8 + n)
            else:
                self.bad += 1
                self._drop(1)


def decode(msgid, payload):
    name, fmt, _, names = MSGS[msgid]
    size = struct.calcsize(fmt)
    vals = struct.unpack(fmt, payload[:size].ljust(size, b'\0'))
    if names:
        d = dict(zip(names.split(), vals))
        for k, v in d.items():
            if isinstance(v, bytes):
                d[k] = v.split(b'\0')[0].decode('ascii', 'replace')
        return name, d
    return name, {'raw': vals}


class VBoard:
    """One hilbench-vboard child. Use as a context manager: it is always stopped."""

    def __init__(self, elf=ELF, fast=True, marks=False, extra=(), socket_link=False):
        """socket_link: UART0 on a socketpair (--link-fd) instead of the pty. A socket
        takes a long stream in one write (a pty about 4 KB), so in --fast the board is
        fed all of it in one busy span, byte after byte at the baud rate."""
        self.side, child = socket.socketpair()
        pass_fds = [child.fileno()]
        link_args, self.link = [], None
        if socket_link:
            self.link, theirs = socket.socketpair()
            pass_fds.append(theirs.fileno())
            link_args = ['--link-fd', str(theirs.fileno())]
        args = [VBOARD, '--fast' if fast else '--realtime', '--side-fd', str(child.fileno()),
                '--die-with-parent'] + link_args + (['--marks'] if marks else []) + list(extra) + [elf]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, pass_fds=pass_fds)
        child.close()
        if socket_link:
            theirs.close()
        self.fast = fast
        self.pty_path = self.proc.stdout.readline().decode().strip()
        if socket_link and self.pty_path.startswith('fd '):
            self.link.setblocking(False)
            self.fd = os.dup(self.link.fileno())
            self.link.close()
        elif self.pty_path.startswith('/dev/'):
            self.fd = os.open(self.pty_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            tty.setraw(self.fd, termios.TCSANOW)  # TCSAFLUSH would drop the boot messages
        else:
            self.close()
            raise RuntimeError('vboard printed no pty path')
        self.side_buf = b''
        self.events = []      # every side-channel line, split
        self.rx = b''         # every byte the firmware sent
        self.parser = Parser()
        self.msgs = []        # every message the firmware sent
        self.idle_count = 0
        self.state = 'busy' if fast else 'realtime'
        self.enc = Encoder()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self.proc.poll() is None:
            try:
                self.side.send(b'quit\n')
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        for closer in (lambda: os.close(self.fd), self.side.close, self.proc.stdout.close):
            try:
                closer()
            except (OSError, AttributeError):
                pass

    # ---- I/O ----
    def pump(self, timeout=0.0):
        """Reads whatever the pty and the side channel have; waits up to timeout."""
        r, _, _ = select.select([self.fd, self.side], [], [], timeout)
        if self.fd in r:
            self._read_pty()
        if self.side in r:
            data = self.side.recv(1 << 20)
            if not data:
                raise RuntimeError('vboard side channel closed: exit %s' % self.proc.poll())
            self.side_buf += data
            *lines, self.side_buf = self.side_buf.split(b'\n')
            for line in lines:
                ev = line.decode().split()
                self.events.append(ev)
                if ev and ev[0] in ('busy', 'idle'):
                    self.state = ev[0]
                    if ev[0] == 'idle':
                        self.idle_count += 1
                if ev and ev[0] == 'exit':
                    self.state = 'exited'
        return bool(r)

    def _read_pty(self):
        while True:
            try:
                data = os.read(self.fd, 65536)
            except BlockingIOError:
                return
            except OSError:
                return
            if not data:
                return
            self.rx += data
            self.msgs += self.parser.feed(data)

    def wait_idle(self, timeout=30.0):
        """--fast: waits until the board has gone idle (all answers are out)."""
        deadline = time.time() + timeout
        while self.state != 'idle':
            if self.state == 'exited' or time.time() > deadline:
                raise RuntimeError('vboard did not go idle (state %s)' % self.state)
            self.pump(0.05)
        self._read_pty()

    def send(self, data):
        """Writes bytes to the board, all of them (the pty takes about 4 KB at a time).
        In --fast, also waits until the board has answered and gone idle again."""
        view = memoryview(data)
        if self.fast:
            self.wait_idle()
        deadline = time.time() + 60
        while view:
            before = self.idle_count
            try:
                n = os.write(self.fd, view)
            except BlockingIOError:
                n = 0
            view = view[n:]
            while self.fast and self.idle_count == before or (not self.fast and view and n == 0):
                if self.state == 'exited' or time.time() > deadline:
                    raise RuntimeError('vboard did not answer')
                self.pump(0.01)
                if not self.fast:
                    break
        self._read_pty()

    def command(self, line, reply=None, timeout=10.0):
        """Sends a side-channel command; returns the first new event named reply."""
        n = len(self.events)
        if line.startswith('run') and self.fast:
            self.wait_idle()
            before = self.idle_count
        self.side.send(line.encode() + b'\n')
        deadline = time.time() + timeout
        if line.startswith('run') and self.fast:
            while self.idle_count == before:
                if time.time() > deadline:
                    raise RuntimeError('run did not finish')
                self.pump(0.05)
            self._read_pty()
            return None
        while reply:
            for ev in self.events[n:]:
                if ev and ev[0] == reply:
                    return ev
            if time.time() > deadline:
                raise RuntimeError('no %s from vboard' % reply)
            self.pump(0.05)
        return None

    # ---- queries ----
    def pwm_now(self):
        ev = self.command('pwm?', 'pwmnow')
        return [float(x) for x in ev[2:6]]

    def periods(self):
        ev = self.command('period?', 'period')
        return [float(x) for x in ev[2:6]]

    def cycle(self):
        return int(self.command('time?', 'time')[1])

    def take(self, name=None):
        """Returns and forgets the messages received so far (of one name, if given)."""
        got = [m for m in self.msgs if name is None or m[0] == name]
        self.msgs = [m for m in self.msgs if not (name is None or m[0] == name)]
        return got

    def texts(self):
        return [d['text'] for n, d in self.msgs if n == 'STATUSTEXT']

    def pwm_events(self, since_cycle=0):
        """[(rise_cycle, channel, width_us)] from the side channel."""
        return [(int(e[1]), int(e[2]), float(e[3])) for e in self.events
                if e and e[0] == 'pwm' and int(e[1]) >= since_cycle]

    def last_busy_cycle(self):
        return [int(e[1]) for e in self.events if e and e[0] == 'busy'][-1]


class Results:
    def __init__(self):
        self.passed = self.failed = 0

    def check(self, cond, what):
        if cond:
            self.passed += 1
            print('ok   ' + what, flush=True)
        else:
            self.failed += 1
            print('FAIL ' + what, flush=True)
        return cond

    def summary(self):
        print('%d passed, %d failed' % (self.passed, self.failed))
        return 1 if self.failed else 0
