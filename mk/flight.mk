# flight.mk — the portable flight code's own rules.
#
# The host build of firmware_shim/flight/*.c is the top-level Makefile's (into
# libhilbench.a). Here: the same sources compiled for the ATmega2560 with the flags the
# firmware uses plus -Wdouble-promotion, so a double that sneaks into shared code breaks
# `make test` here, before it breaks the firmware build.

FLIGHT_SRCS     := $(wildcard firmware_shim/flight/*.c)
FLIGHT_AVR_OBJS := $(FLIGHT_SRCS:firmware_shim/flight/%.c=$(BUILD)/avr-check/flight/%.o)
FLIGHT_AVR_CFLAGS := -mmcu=atmega2560 -Os -std=c99 -Wall -Wextra -Werror \
                     -Wdouble-promotion -Ifirmware_shim/flight

$(BUILD)/avr-check/flight/%.o: firmware_shim/flight/%.c $(wildcard firmware_shim/flight/*.h)
	@mkdir -p $(@D)
	avr-gcc $(FLIGHT_AVR_CFLAGS) -c $< -o $@

.PHONY: flight-avr-check
flight-avr-check: $(FLIGHT_AVR_OBJS)

# And on the host with the float warnings the shared flags leave out.
FLIGHT_HOSTCHK_OBJS := $(FLIGHT_SRCS:firmware_shim/flight/%.c=$(BUILD)/host-check/flight/%.o)
$(BUILD)/host-check/flight/%.o: firmware_shim/flight/%.c $(wildcard firmware_shim/flight/*.h)
	@mkdir -p $(@D)
	$(HOST_CC) $(SHARED_CFLAGS) -Wdouble-promotion -Wfloat-conversion -Wconversion -Wshadow \
	    -c $< -o $@

flight-avr-check: $(FLIGHT_HOSTCHK_OBJS)

TEST_DEPS += $(FLIGHT_AVR_OBJS) $(FLIGHT_HOSTCHK_OBJS)

# The cycle bench: the flight code on a simulated ATmega2560 (simavr), cycles per stage
# and per flight_step against the 40,000-cycle budget. It doubles as a test: it runs
# arming, flight, the motor test and the failsafe on the AVR build, which is where a
# miscompilation shows (see firmware_shim/flight/flight_internal.h).
FLIGHT_BENCH_ELF := $(BUILD)/bench/flight_cycles.elf
FLIGHT_BENCH_BIN := $(BUILD)/bench/flight_cycles

$(FLIGHT_BENCH_ELF): tests/bench/flight_cycles_avr.c $(FLIGHT_SRCS) $(wildcard firmware_shim/flight/*.h)
	@mkdir -p $(@D)
	avr-gcc -mmcu=atmega2560 -Os -std=c99 -Wall -Wextra -Werror -Wdouble-promotion \
	    -Ifirmware_shim -include avr/io.h '-DFLIGHT_STAGE_HOOK(n)=(GPIOR0 = (n))' \
	    tests/bench/flight_cycles_avr.c $(FLIGHT_SRCS) -lm -o $@

$(FLIGHT_BENCH_BIN): tests/bench/flight_cycles.c | $(DEPS_STAMP)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $$(pkg-config --cflags simavr) $< \
	    $$(pkg-config --libs simavr) -lelf -o $@

.PHONY: flight-cycles
flight-cycles: $(FLIGHT_BENCH_ELF) $(FLIGHT_BENCH_BIN)
	$(FLIGHT_BENCH_BIN) $(FLIGHT_BENCH_ELF)

TEST_DEPS  += $(FLIGHT_BENCH_ELF) $(FLIGHT_BENCH_BIN)
TEST_CMDS  += $(FLIGHT_BENCH_BIN)
BENCH_DEPS += $(FLIGHT_BENCH_ELF) $(FLIGHT_BENCH_BIN)
BENCH_CMDS += $(FLIGHT_BENCH_BIN)
