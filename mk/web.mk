# mk/web.mk — the web area: the page's vendored uPlot, the API and browser tests, the
# HTTP benchmark.
#
# The page loads uPlot from /vendor/, which the daemon serves from build/web-vendor/
# (a copy of node_modules/uplot/dist made here), so the page works with no internet.

WEB_VENDOR       := $(BUILD)/web-vendor
WEB_VENDOR_FILES := $(WEB_VENDOR)/uPlot.esm.js $(WEB_VENDOR)/uPlot.min.css

node_modules/uplot/dist/uPlot.esm.js node_modules/uplot/dist/uPlot.min.css: | $(DEPS_STAMP)
	@test -f $@ || { echo "missing $@: run scripts/deps.sh (npm ci)"; exit 1; }

$(WEB_VENDOR)/%: node_modules/uplot/dist/%
	@mkdir -p $(@D)
	cp $< $@

ALL_TARGETS += $(WEB_VENDOR_FILES)

# API tests start their own server (loopback, temporary store); the browser test
# drives Debian's chromium through playwright-core.
TEST_DEPS += $(BUILD)/hilbench $(WEB_VENDOR_FILES)
TEST_CMDS += tests/api/run.sh tests/web/run.sh tests/web/live_peaks.mjs

BENCH_DEPS += $(BUILD)/hilbench $(WEB_VENDOR_FILES)
BENCH_CMDS += tests/bench/bench_http.sh

.PHONY: test-api test-web test-web-late test-live-peaks
test-api: $(BUILD)/hilbench $(WEB_VENDOR_FILES) $(BUILD)/tests/hil_peer $(BUILD)/hilbench-vboard $(BUILD)/firmware_shim.elf
	tests/run-tests tests/api/run.sh
test-web: $(BUILD)/hilbench $(WEB_VENDOR_FILES) $(BUILD)/tests/hil_peer $(BUILD)/hilbench-vboard $(BUILD)/firmware_shim.elf
	tests/run-tests tests/web/run.sh
# A live view opened 100 s into a run (slow: not part of make test).
test-web-late: $(BUILD)/hilbench $(WEB_VENDOR_FILES)
	tests/run-tests tests/web/late_live.mjs
# The live view keeps its peaks (the ring's and the stream's min/max thinning, end to end).
test-live-peaks: $(BUILD)/hilbench
	tests/run-tests tests/web/live_peaks.mjs
