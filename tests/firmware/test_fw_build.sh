#!/usr/bin/env bash
# test_fw_build.sh — the firmware's build options, each built into a scratch BUILD
# directory (build/ is left alone: its firmware_shim.elf and flags stamp are checked
# unchanged at the end). A rate USART0 cannot make within 2.5 % at 16 MHz (921600 is
# really 1,000,000; 300 overflows UBRR) stops the build before anything compiles, with
# the list of rates that work; 500000 builds; USB_BAUD and RADIO_BAUD are two rates
# with PA1 still sensed, reported by the board on the virtual board (PA1 low, high,
# and switched at runtime) and by the hex's .baud file through `make flash`, which
# checks the port before it builds anything; the build
# id is -dirty for an untracked new source file or a change to mk/firmware.mk (in a
# scratch clone), not for a change elsewhere; `make` builds what test_firmware.py
# needs, the crash ELFs among it.
TEST_TAG=fwbuild
. "$(dirname "$0")/../lib.sh"

for f in build/hilbench-vboard build/firmware_shim.elf; do
  [ -e "$f" ] || { echo "missing $f (run make)"; echo "0 passed, 1 failed"; exit 1; }
done
# A make of our own: not the caller's jobserver or command-line variables (BAUD=...).
mk() { env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s -j2 BUILD="$T/b" DEPS_STAMP=build/.deps-ok "$@"; }
main_sum=$(sha256sum build/firmware_shim.elf build/avr/flags.stamp 2>/dev/null)

# The flash budget (DESIGN: 32 KB of the chip's 256 KB, the share a firmware of ours
# may take): .text + .data of the default build.
read -r fw_text fw_data _ < <(avr-size build/firmware_shim.elf | awk 'NR == 2 { print $1, $2 }')
check "firmware flash .text + .data = $((fw_text + fw_data)) B <= 32768 B budget" le "$((fw_text + fw_data))" 32768

# refused WHAT PHRASE MAKE-ARGS...: the build fails saying PHRASE, with nothing compiled.
refused() {
  local what=$1 phrase=$2; shift 2
  rm -rf "$T/b"
  mk "$@" "$T/b/firmware_shim.hex" >"$T/out" 2>&1
  local rc=$? objs
  objs=$(find "$T/b" -name '*.o' 2>/dev/null | wc -l)
  check "$what: refused (exit $rc, $objs objects compiled): $(grep -m1 -o 'error: .*' "$T/out" | cut -c1-120)" \
    eval '[ "$rc" -ne 0 ] && [ "$objs" -eq 0 ] && grep -q -- "$phrase" "$T/out"'
}
rates='these are: 600 1200 2400 4800 9600 14400 19200 28800 38400 57600 76800 115200 250000 500000 1000000 2000000'
refused 'BAUD=921600 (+8.5 %)' "USB_BAUD (or BAUD) is not a rate USART0 makes within 2.5 % at 16 MHz; $rates" BAUD=921600
refused 'BAUD=300 (UBRR 6666)' 'not a rate USART0 makes' BAUD=300
refused 'RADIO_BAUD=230400 (-3.5 %)' 'RADIO_BAUD (or BAUD) is not a rate' RADIO_BAUD=230400
refused 'USB_BAUD=460800' 'USB_BAUD (or BAUD) is not a rate' USB_BAUD=460800
refused 'BAUD=fast' 'whole numbers of bits per second' BAUD=fast

rm -rf "$T/b"
mk BAUD=500000 "$T/b/firmware_shim.hex" >"$T/out" 2>&1
check "BAUD=500000 builds ($(tail -n 2 "$T/out" | tr '\n' ' '))" eval '[ -s "$T/b/firmware_shim.elf" ]'
check "BAUD=500000: its hex says a fixed 500000 ($(cat "$T/b/firmware_shim.hex.baud" 2>&1))" \
  eq "$(cat "$T/b/firmware_shim.hex.baud" 2>/dev/null)" 500000
cp "$T/b/firmware_shim.elf" "$T/fixed.elf" 2>/dev/null

# Two rates of our own: the whole firmware, as `make firmware USB_BAUD=... RADIO_BAUD=...`.
mk USB_BAUD=250000 RADIO_BAUD=38400 "$T/b/firmware_shim.hex" >"$T/out" 2>&1
check "USB_BAUD=250000 RADIO_BAUD=38400 builds, and says it rebuilds for them ($(grep -m1 rebuilding "$T/out"))" \
  grep -q 'rebuilding for 250000 baud on USB and 38400 on a radio' "$T/out"
check "the hex's .baud says both ($(cat "$T/b/firmware_shim.hex.baud" 2>&1))" \
  eq "$(cat "$T/b/firmware_shim.hex.baud" 2>/dev/null)" 'usb-sense 250000 38400'

# What the board says and does at each: PA1 low, high (--radio), switched at runtime;
# bytes timed as simavr does, 11 bits of (UBRR + 1) * 8 cycles (UBRR 7 and 51).
python3 - "$T/b/firmware_shim.elf" "$T/fixed.elf" >"$T/py" 2>&1 <<'EOF'
import sys
sys.path.insert(0, 'tests/firmware')
from vb import VBoard

def baud_of(vb):
    vb.take()
    vb.send(vb.enc.command(520))
    vb.command('run 20000')  # --fast may idle between its two texts at these rates
    t = [x for x in vb.texts() if x.startswith('sram free')]
    return int(t[0].split('baud ')[1].split(',')[0]) if t else None

def byte_cycles(vb, t):
    n0 = len(vb.events)
    vb.send(vb.enc.hil_sensor(t))
    tx = [int(e[1]) for e in vb.events[n0:] if e[0] == 'tx']
    gaps = sorted(b - a for a, b in zip(tx, tx[1:]))
    return gaps[len(gaps) // 2] if gaps else None

two, fixed = sys.argv[1], sys.argv[2]
with VBoard(elf=two, extra=['--tx-events']) as vb:
    vb.wait_idle()
    usb, usb_b = baud_of(vb), byte_cycles(vb, 1_000_000)
    vb.command('pa1 1', 'pa1')
    vb.command('run 20000')
    radio, radio_b = baud_of(vb), byte_cycles(vb, 1_010_000)
    vb.command('pa1 0', 'pa1')
    vb.command('run 20000')
    back = baud_of(vb)
    print('switch', usb, radio, back, usb_b, radio_b)
with VBoard(elf=two, extra=['--radio']) as vb:
    vb.wait_idle()
    print('radio-boot', baud_of(vb))
with VBoard(elf=fixed, extra=['--radio']) as vb:
    vb.wait_idle()
    print('fixed-radio', baud_of(vb))
EOF
got=$(grep -m1 '^switch' "$T/py")
check "two rates: 250000 on USB, 38400 once PA1 goes high, 250000 again; bytes at 704 and 4576 cycles ($got$(grep -m1 Error "$T/py"))" \
  eq "$got" 'switch 250000 38400 250000 704 4576'
got=$(grep -m1 '^radio-boot' "$T/py")
check "two rates: booted with PA1 high it says 38400 ($got)" eq "$got" 'radio-boot 38400'
got=$(grep -m1 '^fixed-radio' "$T/py")
check "BAUD=500000: 500000 whatever PA1 says ($got)" eq "$got" 'fixed-radio 500000'

# `make flash` with the same rates flashes that hex without rebuilding, and says both
# (avrdude a stand-in that records its arguments; the port a pty).
mkdir -p "$T/bin"
printf '#!/bin/sh\necho "$@" > "%s"\n' "$T/avrdude.args" >"$T/bin/avrdude"
chmod +x "$T/bin/avrdude"
out=$(python3 -c '
import os, subprocess, sys
m, s = os.openpty()
name = os.ttyname(s)
os.close(s)
r = subprocess.run(sys.argv[1:] + ["PORT=" + name], capture_output=True, text=True)
print(r.returncode, r.stdout.strip(), r.stderr.strip())
' env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL PATH="$T/bin:$PATH" make -s BUILD="$T/b" DEPS_STAMP=build/.deps-ok \
  USB_BAUD=250000 RADIO_BAUD=38400 flash)
check "make flash USB_BAUD=250000 RADIO_BAUD=38400: says both, no rebuild, avrdude given the hex ($out)" \
  eval '[[ $out == "0 flash: "*"speaks 250000 baud on USB, 38400 on a telemetry radio"* ]] && [[ $out != *rebuilding* ]] &&
        grep -q "flash:w:$T/b/firmware_shim.hex:i" "$T/avrdude.args"'

# `make flash` checks the port before it builds: a missing port is said at once, with
# nothing compiled (in an empty scratch build directory).
rm -rf "$T/b2"
out=$(env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL PATH="$T/bin:$PATH" make -s -j2 BUILD="$T/b2" \
      DEPS_STAMP=build/.deps-ok flash PORT="$T/ttyACM9" 2>&1)
rc=$?
objs=$(find "$T/b2" -name '*.o' 2>/dev/null | wc -l)
check "make flash PORT=missing: the port is refused before any build (exit $rc, $objs objects: $(echo "$out" | head -n 1))" \
  eval '[ "$rc" -ne 0 ] && [ "$objs" -eq 0 ] && [[ $out == *"$T/ttyACM9 does not exist"* ]]'

# What test_firmware.py runs is built by a plain `make` (`all`), the crash ELFs too.
all=$(env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s --eval 'fw-all: ; @echo $(ALL_TARGETS)' fw-all)
for f in firmware_shim.elf firmware_shim_profile.elf hilbench-vboard firmware_shim.hex tests/firmware_crash.elf \
         tests/firmware_crash_write.elf tests/firmware_crash_jump.elf; do
  check "make builds build/$f" eval '[[ " $all " == *" build/$f "* ]]'
done

check "build/firmware_shim.elf and its flags stamp untouched" eq "$(sha256sum build/firmware_shim.elf build/avr/flags.stamp 2>/dev/null)" "$main_sum"

# The build id's -dirty, in a clone of this commit (with this tree's mk/firmware.mk
# committed there): clean, then an untracked .c, then a change to mk/firmware.mk, and
# a change elsewhere (README.md) that is not the firmware's.
fw_id() { env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s -C "$T/repo" --eval 'fw-id: ; @echo $(FW_BUILD_ID)' fw-id; }
if git clone -q --shared . "$T/repo" 2>"$T/clone.err" && cp mk/firmware.mk "$T/repo/mk/" &&
   git -C "$T/repo" -c user.name=test -c user.email=test@localhost commit -qm 'the tree under test' \
     --allow-empty -- mk/firmware.mk 2>>"$T/clone.err"; then
  id0=$(fw_id)
  echo '/* new */' >"$T/repo/firmware_shim/avr/new_file.c"
  id1=$(fw_id)
  rm "$T/repo/firmware_shim/avr/new_file.c"
  echo '# changed' >>"$T/repo/mk/firmware.mk"
  id2=$(fw_id)
  git -C "$T/repo" checkout -q -- mk/firmware.mk
  echo 'changed' >>"$T/repo/README.md"
  id3=$(fw_id)
  check "build id: a clean tree has no -dirty ($id0)" eval '[[ $id0 == 0.1.0+* && $id0 != *-dirty ]]'
  check "build id: an untracked new firmware file makes it -dirty ($id1)" eq "$id1" "$id0-dirty"
  check "build id: a change to mk/firmware.mk makes it -dirty ($id2)" eq "$id2" "$id0-dirty"
  check "build id: a change outside the firmware does not ($id3)" eq "$id3" "$id0"
else
  fail "git clone of the worktree: $(cat "$T/clone.err")"
fi
summary
