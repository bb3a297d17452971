# mk/s8-live.mk — the live view keeps its peaks: the ring's and the stream's min/max
# thinning checked end to end (a run of the server and a run of another process).
TEST_DEPS += $(BUILD)/hilbench
TEST_CMDS += tests/web/live_peaks.mjs

.PHONY: test-live-peaks
test-live-peaks: $(BUILD)/hilbench
	tests/run-tests tests/web/live_peaks.mjs
