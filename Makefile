# hilbench — top-level build.
#
# This file holds what every area shares: compiler flags, the host library of server
# and shared objects, unit tests discovered by name, and the test/bench runners. Each
# area adds its own targets in mk/<area>.mk (firmware, codec interop, fuzz, web, ...),
# appending to ALL_TARGETS, TEST_CMDS and BENCH_CMDS, so areas do not edit one file.
#
# `make` builds, `make test` runs every test, `make run` starts the bench, `make bench`
# prints the benchmark figures. Missing packages are installed first (scripts/deps.sh).

BUILD      := build
DEPS_STAMP := $(BUILD)/.deps-ok
HOST_CC    ?= cc
PORT       ?= /dev/ttyACM0
LISTEN     ?= 127.0.0.1:8080
DB         ?= var/hilbench.db

WARN        := -Wall -Wextra -Werror
# -ffp-contract=off: the host build of shared code must round like the AVR build.
COMMON_FLAGS := -O2 -g $(WARN) -ffp-contract=off -I. -Iserver -Ifirmware_shim
HOST_CFLAGS   := -std=c11 -D_GNU_SOURCE $(COMMON_FLAGS)
SHARED_CFLAGS := -std=c99 -pedantic $(COMMON_FLAGS)
HOST_LIBS     := -lsqlite3 -lserialport -lmicrohttpd -ljansson -lpthread -lm

SERVER_SRCS := $(filter-out server/main.c,$(wildcard server/*.c))
SHARED_SRCS := $(wildcard firmware_shim/flight/*.c firmware_shim/mavlink/*.c)
SERVER_OBJS := $(SERVER_SRCS:%.c=$(BUILD)/host/%.o)
SHARED_OBJS := $(SHARED_SRCS:%.c=$(BUILD)/host/%.o)
HOST_LIB    := $(BUILD)/libhilbench.a

UNIT_SRCS := $(wildcard tests/unit/test_*.c)
UNIT_BINS := $(UNIT_SRCS:tests/unit/%.c=$(BUILD)/tests/%)

ALL_TARGETS := $(BUILD)/hilbench
TEST_DEPS   := $(UNIT_BINS)
TEST_CMDS   := $(UNIT_BINS)
BENCH_DEPS  :=
BENCH_CMDS  :=

.PHONY: all deps test bench run fuzz flash firmware clean
all: # real prerequisites are added below, after the area fragments

-include mk/*.mk

all: $(ALL_TARGETS)

# Whatever an area builds needs the packages first, even under make -j.
$(ALL_TARGETS) $(TEST_DEPS) $(BENCH_DEPS): | $(DEPS_STAMP)

deps: | $(BUILD)
	scripts/deps.sh
	@touch $(DEPS_STAMP)

# The stamp is redone when what it vouches for may have gone: a package installed or
# removed since (dpkg's status file changes), or node_modules deleted or older than
# the lock file. deps.sh itself only checks when all is there.
NPM_STAMP := node_modules/.package-lock.json
$(DEPS_STAMP): scripts/deps.sh package-lock.json $(wildcard /var/lib/dpkg/status) $(NPM_STAMP)
	@mkdir -p $(@D)
	scripts/deps.sh
	@touch $@

$(NPM_STAMP): package-lock.json
	scripts/deps.sh

$(BUILD):
	@mkdir -p $@

$(BUILD)/host/server/%.o: server/%.c | $(DEPS_STAMP)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) -MMD -MP -c $< -o $@

$(BUILD)/host/firmware_shim/%.o: firmware_shim/%.c | $(DEPS_STAMP)
	@mkdir -p $(@D)
	$(HOST_CC) $(SHARED_CFLAGS) -MMD -MP -c $< -o $@

$(HOST_LIB): $(SERVER_OBJS) $(SHARED_OBJS)
	@mkdir -p $(@D)
	rm -f $@ && ar rcs $@ $^

$(BUILD)/hilbench: $(BUILD)/host/server/main.o $(HOST_LIB)
	$(HOST_CC) $(HOST_CFLAGS) $^ $(HOST_LIBS) -o $@

$(BUILD)/tests/%: tests/unit/%.c tests/check.h $(HOST_LIB)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) -Itests -MMD -MP -MF $@.d $< $(HOST_LIB) $(HOST_LIBS) -o $@

test: all $(TEST_DEPS)
	tests/run-tests $(TEST_CMDS)

bench: all $(BENCH_DEPS)
	tests/run-bench $(BENCH_CMDS)

run: all
	@mkdir -p $(dir $(DB))
	$(BUILD)/hilbench serve --listen $(LISTEN) --db $(DB) --board virtual

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD)/host $(BUILD)/tests -name '*.d' 2>/dev/null)
