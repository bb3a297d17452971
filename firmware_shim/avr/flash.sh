#!/usr/bin/env bash
# flash.sh PORT HEX — writes firmware_shim to a real APM 2.6 through its stk500v2
# bootloader (the same way Mission Planner and ArduPilot's Makefiles do), after
# checking that the port exists, is a serial device we may open and that none of our
# own programs (a ground station, the bench itself) holds it, since each would make
# avrdude fail with a vaguer message: the message names the programs that hold it.
# /proc shows only the caller's processes without root, so when avrdude fails anyway
# the hint names the other causes. A missing avrdude is said with its package.
#
# It says which link rate the firmware in HEX speaks (HEX.baud, written by
# mk/firmware.mk next to the hex): `make flash` rebuilds for the rates it is given
# (BAUD, USB_BAUD, RADIO_BAUD), so a `make firmware BAUD=500000` is flashed as such
# only by `make flash BAUD=500000`.
#
# The kernel's console is refused as the bench refuses it (HILBENCH_ALLOW_CONSOLE=1
# lets a user who freed it go ahead).
#
# flash.sh --check-port PORT runs only the port's checks (and avrdude's): `make flash`
# runs it before it builds anything, so a missing or busy port is said at once.
set -u
check_only=
if [ "${1:-}" = --check-port ]; then
  check_only=1; shift
fi
port=${1:-}
hex=${2:-}
if [ -z "$port" ]; then
  echo "flash: no port given: make flash PORT=/dev/ttyACM0" >&2; exit 2
fi
if [ ! -e "$port" ]; then
  echo "flash: port $port does not exist (is the APM 2.6 plugged in? see 'ls /dev/ttyACM*')" >&2
  exit 2
fi
# A character device, and a tty: every tty driver (ttyACM, ttyUSB, ttyS) is in
# /sys/class/tty; pseudo-terminals (/dev/pts/N) are not, and are ttys too.
real=$(readlink -f -- "$port")
# Major 5 is no port: /dev/tty (this shell's own terminal), /dev/console, and the pty
# multiplexer (/dev/ptmx, /dev/pts/ptmx: a new pty with nothing behind it, which
# avrdude waited on for minutes), as server/link_serial.c refuses them.
major=$(stat -L -c '%t' -- "$real" 2>/dev/null)
if [ ! -c "$real" ] || { [ ! -e "/sys/class/tty/${real##*/}" ] && [[ $real != /dev/pts/* ]]; } ||
   { [ "$major" = 5 ] && [ "$real" != /dev/console ]; }; then
  echo "flash: $port is not a serial device (the APM 2.6 is /dev/ttyACM0 or similar)" >&2; exit 2
fi
# The kernel's console is no board (its log shares the line; avrdude would garble it):
# the bench's own rule (server/link_serial.c link_port_is_console): a name the active
# list gives (HILBENCH_TEST_CONSOLES: a file in that format, for tests), by name after
# symlinks or by the device number sysfs gives it, and /dev/console (5:1) always.
is_console() {
  local real=$1 rdev tok list=${HILBENCH_TEST_CONSOLES:-/sys/class/tty/console/active}
  rdev=$(stat -L -c '%t %T' -- "$real" 2>/dev/null) || return 1
  rdev=$(printf '%d:%d' "0x${rdev% *}" "0x${rdev#* }")
  [ "$rdev" = 5:1 ] && return 0
  read -r -a toks <"$list" 2>/dev/null || return 1
  for tok in "${toks[@]}"; do
    [ "$tok" = "${real##*/}" ] && return 0
    [[ $tok != *.* ]] && [ "$(cat "/sys/class/tty/$tok/dev" 2>/dev/null)" = "$rdev" ] && return 0
  done
  return 1
}
if is_console "$real" && [ "${HILBENCH_ALLOW_CONSOLE:-}" != 1 ]; then
  echo "flash: $port is the kernel's console (its log shares the line): connect the board" \
       "to another port, or set HILBENCH_ALLOW_CONSOLE=1 if you freed it" >&2
  exit 2
fi
if [ ! -r "$port" ] || [ ! -w "$port" ]; then
  echo "flash: $port: not permitted to open it (add yourself to group 'dialout' and log in again)" >&2
  exit 2
fi
# Who holds the port, as "NAME (PID N: COMMAND LINE)", one a line: each process with
# it open among those /proc lets us see (all of them as root, else the caller's own,
# as fuser and lsof see them too), this script excepted.
holders() {
  local real=$1 fd pid seen=" " args
  while IFS= read -r fd; do
    pid=${fd#/proc/}; pid=${pid%%/*}
    [[ $seen == *" $pid "* || $pid == "$$" || $pid == "$BASHPID" ]] && continue
    seen+="$pid "
    args=$(tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null | cut -c1-60)
    echo "$(cat "/proc/$pid/comm" 2>/dev/null || echo '?') (PID $pid: ${args% })"
  done < <(find /proc/[0-9]*/fd -maxdepth 1 -lname "$real" 2>/dev/null)
}
held_by=$(holders "$real")
if [ -n "$held_by" ]; then
  echo "flash: $port is busy: held by $(echo "$held_by" | paste -sd ';' - | sed 's/;/; /g')." \
       "Close it (a ground station such as Mission Planner or QGroundControl, a serial" \
       "terminal, 'hilbench serve' or a run) and flash again" >&2
  exit 2
fi
# Said before anything is built: `make flash` checks the port (and this) first.
if ! command -v avrdude >/dev/null 2>&1; then
  echo "flash: avrdude is not installed (it writes the hex to the board): install" \
       "Debian's package 'avrdude' (sudo apt-get install avrdude), or run 'make deps'," \
       "which installs it with the bench's other packages" >&2
  exit 2
fi
[ -z "$check_only" ] || exit 0
if [ ! -f "$hex" ]; then
  echo "flash: $hex not found (run make firmware)" >&2; exit 2
fi
# HEX.baud: N (one fixed rate), `usb-sense USB RADIO`, or `usb-sense` alone (written
# before the two rates were build options: ArduPilot's).
read -r baud usb radio _ 2>/dev/null <"$hex.baud" || baud=${baud:-unknown}
case $baud in
  usb-sense) echo "flash: $hex speaks ${usb:-115200} baud on USB, ${radio:-57600} on a telemetry radio" \
                  "(for a fixed rate: make flash PORT=$port BAUD=N; or USB_BAUD=N RADIO_BAUD=N)" ;;
  ''|unknown) echo "flash: $hex: its link rate is not known (no $hex.baud; build it with make firmware)" ;;
  *) echo "flash: $hex speaks a fixed $baud baud (built with BAUD=$baud)" ;;
esac
# Opening the port toggles DTR, which resets the board into its bootloader.
avrdude -p atmega2560 -c wiring -P "$port" -b 115200 -D -U "flash:w:$hex:i"
rc=$?
if [ "$rc" -ne 0 ]; then
  # (another user's process on the port is seen by root only)
  if [ "$(id -u)" -eq 0 ]; then check="check 'fuser -v $port'"
  else check="check 'sudo fuser -v $port' (without root, other users' programs are not seen)"
  fi
  echo "flash: avrdude failed (exit $rc). Another program may hold $port (ModemManager," \
       "a ground station): $check." \
       "Or the board is not in its bootloader: unplug and replug the USB cable, then flash again." >&2
fi
exit "$rc"
