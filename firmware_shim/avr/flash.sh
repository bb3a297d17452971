#!/usr/bin/env bash
# flash.sh PORT HEX — writes firmware_shim to a real APM 2.6 through its stk500v2
# bootloader (the same way Mission Planner and ArduPilot's Makefiles do), after
# checking that the port exists and that no other program (a ground station, the
# bench itself) holds it, since either would make avrdude fail with a vaguer message.
set -u
port=${1:-}
hex=${2:-}
if [ -z "$port" ]; then
  echo "flash: no port given: make flash PORT=/dev/ttyACM0" >&2; exit 2
fi
if [ ! -e "$port" ]; then
  echo "flash: port $port does not exist (is the APM 2.6 plugged in? see 'ls /dev/ttyACM*')" >&2
  exit 2
fi
if [ ! -c "$port" ]; then
  echo "flash: $port is not a serial device" >&2; exit 2
fi
if [ ! -r "$port" ] || [ ! -w "$port" ]; then
  echo "flash: no permission on $port (add yourself to group 'dialout')" >&2; exit 2
fi
if command -v fuser >/dev/null 2>&1 && fuser -s "$port" 2>/dev/null; then
  echo "flash: $port is busy: in use by PID(s)$(fuser "$port" 2>/dev/null);" \
       "close Mission Planner/QGroundControl or stop 'hilbench serve' first" >&2
  exit 2
fi
if [ ! -f "$hex" ]; then
  echo "flash: $hex not found (run make firmware)" >&2; exit 2
fi
# Opening the port toggles DTR, which resets the board into its bootloader.
exec avrdude -p atmega2560 -c wiring -P "$port" -b 115200 -D -U "flash:w:$hex:i"
