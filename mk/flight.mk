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

TEST_DEPS += $(FLIGHT_AVR_OBJS)
