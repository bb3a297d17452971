# mk/exp.mk — experiments and the command line: version stamp, stand-in stubs for
# other areas' entry points, CLI tests and the sim benchmark.

# The version compiled into provenance and --version: git describe, or a fallback.
HILBENCH_VERSION := $(shell git describe --tags --always --dirty 2>/dev/null || echo 0.1.0-unknown)
EXP_VERSION_STAMP := $(BUILD)/.version-$(subst /,_,$(HILBENCH_VERSION))
$(BUILD)/host/server/version.o: HOST_CFLAGS += -DHILBENCH_VERSION='"$(HILBENCH_VERSION)"'
$(BUILD)/host/server/version.o: $(EXP_VERSION_STAMP)
$(EXP_VERSION_STAMP):
	@mkdir -p $(@D) && rm -f $(BUILD)/.version-* && touch $@

# A stub stands in for an entry point another area implements (hil_execute and
# hil_board_spec_check: the HIL runner; board_check_main: the same; serve_main: the
# web daemon). As soon as any other server/*.c defines the function, the stub leaves
# the build, so merging the real file needs no edit here.
EXP_LPAREN := (
exp_defines = $(shell grep -lE '^int[[:space:]]+$(1)[[:space:]]*[$(EXP_LPAREN)]' $(filter-out $(2),$(SERVER_SRCS)) /dev/null 2>/dev/null)
EXP_SUPERSEDED := \
  $(if $(call exp_defines,hil_execute,server/hil_stub.c),server/hil_stub.c) \
  $(if $(call exp_defines,board_check_main,server/board_check_stub.c),server/board_check_stub.c) \
  $(if $(call exp_defines,serve_main,server/serve_stub.c),server/serve_stub.c)
SERVER_SRCS := $(filter-out $(EXP_SUPERSEDED),$(SERVER_SRCS))
SERVER_OBJS := $(SERVER_SRCS:%.c=$(BUILD)/host/%.o)

# CLI tests: scripts that run build/hilbench.
EXP_CLI_TESTS := $(sort $(wildcard tests/cli/test_*.sh))
TEST_DEPS += $(BUILD)/hilbench
TEST_CMDS += $(EXP_CLI_TESTS)

BENCH_DEPS += $(BUILD)/hilbench
BENCH_CMDS += tests/bench/bench_sim.sh
