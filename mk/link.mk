# mk/link.mk — the link area: transports (server/link*.c) and the HIL runner.
# Unit tests tests/unit/test_link*.c are discovered by the top-level Makefile; this
# fragment adds the header they share as a prerequisite.

$(filter $(BUILD)/tests/test_link%,$(UNIT_BINS)): tests/unit/test_link_stream.h

# The MAVLink peer the HIL tests put behind tcp: (the host flight code + our codec).
$(BUILD)/tests/hil_peer: tests/integration/hil_peer.c $(HOST_LIB)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< $(HOST_LIB) $(HOST_LIBS) -o $@

# HIL integration tests: scripts that run build/hilbench against the test peer (tcp:)
# and, when it is built, the virtual board.
LINK_HIL_TESTS := $(sort $(wildcard tests/integration/test_hil_*.sh))
TEST_DEPS += $(BUILD)/hilbench $(BUILD)/tests/hil_peer
TEST_CMDS += $(LINK_HIL_TESTS)

# The machine's own real-time floor (the stepping thread's wake-up, bare), then the
# HIL benchmarks on the virtual board (BENCH_HIL_SECONDS=10 for a quick look).
$(BUILD)/bench/bench_timer: tests/bench/bench_timer.c | $(DEPS_STAMP)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< -lpthread -o $@

BENCH_DEPS += $(BUILD)/bench/bench_timer $(BUILD)/hilbench $(BUILD)/hilbench-vboard $(BUILD)/firmware_shim.elf \
              $(BUILD)/tests/hil_peer
BENCH_CMDS += $(BUILD)/bench/bench_timer tests/bench/bench_hil.sh tests/integration/bench_pty_vboard.sh \
              tests/integration/bench_tcp_link.sh
