# codec.mk — the MAVLink codec's own targets: interop with node-mavlink, the libFuzzer
# target, the corrupted-stream test, the codec benchmarks and the AVR size probe.
# The codec sources (firmware_shim/mavlink/*.c) are built into libhilbench.a by the
# top-level Makefile; its unit tests (tests/unit/test_mavlink*.c) are found by name.
#
#   make fuzz [FUZZ_TIME=600]   long libFuzzer run
#   make test [FUZZ_BRIEF_S=20] the brief run make test does (tests/fuzz/run-fuzz.sh)

CODEC_SRCS    := $(wildcard firmware_shim/mavlink/*.c)
CODEC_HDRS    := $(wildcard firmware_shim/mavlink/*.h)
FUZZ_CC       ?= clang
FUZZ_TIME     ?= 600
FUZZ_BRIEF_S  ?= 20
AVR_CC        ?= avr-gcc
AVR_CODEC_FLAGS := -mmcu=atmega2560 -Os -std=c99 -pedantic $(WARN) -Ifirmware_shim \
                   -ffunction-sections -fdata-sections -Wl,--gc-sections

# JSON-lines front end of the codec for the node-mavlink interop test.
$(BUILD)/mavlink-interop: tests/interop/mavlink_interop.c $(HOST_LIB) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< $(HOST_LIB) -ljansson -lm -o $@

# libFuzzer target: the codec sources rebuilt with the fuzzer and sanitizers.
$(BUILD)/fuzz/fuzz_mavlink: tests/fuzz/fuzz_mavlink.c tests/fuzz/fuzz_checks.h $(CODEC_SRCS) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(FUZZ_CC) -std=c11 -g -O1 $(WARN) -ffp-contract=off -Ifirmware_shim \
	  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
	  $< $(CODEC_SRCS) -o $@

# Seed corpus: valid frames of every message, v1 and v2, written by a small program.
$(BUILD)/fuzz/make_corpus: tests/fuzz/make_corpus.c $(HOST_LIB) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< $(HOST_LIB) -lm -o $@

$(BUILD)/fuzz/seed/.stamp: $(BUILD)/fuzz/make_corpus
	rm -rf $(@D) && mkdir -p $(@D)
	$(BUILD)/fuzz/make_corpus $(@D)
	@touch $@

# Codec benchmark (host): parser throughput and encode time.
$(BUILD)/bench/bench_mavlink: tests/bench/bench_mavlink.c $(HOST_LIB) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< $(HOST_LIB) -lm -o $@

# AVR size probe: a minimal main that packs and parses every message, and the same
# main without the codec, so avr-size shows what the codec adds.
$(BUILD)/avr/codec_probe.elf: tests/bench/bench_mavlink_avr_main.c $(CODEC_SRCS) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(AVR_CC) $(AVR_CODEC_FLAGS) -DWITH_CODEC=1 $< $(CODEC_SRCS) -o $@

$(BUILD)/avr/codec_probe_base.elf: tests/bench/bench_mavlink_avr_main.c
	@mkdir -p $(@D)
	$(AVR_CC) $(AVR_CODEC_FLAGS) -DWITH_CODEC=0 $< -o $@

TEST_DEPS  += $(BUILD)/mavlink-interop $(BUILD)/fuzz/fuzz_mavlink $(BUILD)/fuzz/seed/.stamp
TEST_CMDS  += tests/interop/mavlink_interop.test.js tests/fuzz/run-fuzz.sh
test: export FUZZ_BRIEF_S := $(FUZZ_BRIEF_S)
BENCH_DEPS += $(BUILD)/bench/bench_mavlink $(BUILD)/avr/codec_probe.elf \
              $(BUILD)/avr/codec_probe_base.elf
BENCH_CMDS += $(BUILD)/bench/bench_mavlink tests/bench/bench_mavlink_avr.sh

fuzz: $(BUILD)/fuzz/fuzz_mavlink $(BUILD)/fuzz/seed/.stamp
	FUZZ_TIME=$(FUZZ_TIME) tests/fuzz/run-fuzz.sh

# The unit-test pattern rule does not track headers; the codec's tests depend on them.
$(filter $(BUILD)/tests/test_mavlink%,$(UNIT_BINS)): $(CODEC_HDRS)
$(BUILD)/tests/test_mavlink_regressions: tests/fuzz/fuzz_checks.h

# Exact AVR cycle counts of encode and parse+decode, on simavr.
$(BUILD)/avr/codec_cycles.elf: tests/bench/bench_mavlink_avr_cycles_main.c $(CODEC_SRCS) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(AVR_CC) $(AVR_CODEC_FLAGS) $< $(CODEC_SRCS) -o $@

$(BUILD)/bench/bench_mavlink_avr_cycles: tests/bench/bench_mavlink_avr_cycles.c
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $$(pkg-config --cflags simavr) $< \
	  $$(pkg-config --libs simavr) -lelf -o $@

BENCH_DEPS += $(BUILD)/avr/codec_cycles.elf $(BUILD)/bench/bench_mavlink_avr_cycles
BENCH_CMDS += $(BUILD)/bench/bench_mavlink_avr_cycles

# The AVR build of the codec against the host build: one workload, run on simavr and
# on the host, byte streams compared.
$(BUILD)/avr/codec_vectors.elf: tests/interop/avr_codec_main.c tests/interop/avr_codec_vectors.h \
                                $(CODEC_SRCS) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(AVR_CC) $(AVR_CODEC_FLAGS) $< $(CODEC_SRCS) -o $@

$(BUILD)/avr-codec-check: tests/interop/avr_codec_check.c tests/interop/avr_codec_vectors.h \
                          $(HOST_LIB) $(CODEC_HDRS)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) -Itests $$(pkg-config --cflags simavr) $< $(HOST_LIB) \
	  $$(pkg-config --libs simavr) -lelf -lm -o $@

TEST_DEPS += $(BUILD)/avr/codec_vectors.elf $(BUILD)/avr-codec-check \
             $(BUILD)/avr/codec_probe.elf $(BUILD)/avr/codec_probe_base.elf
TEST_CMDS += $(BUILD)/avr-codec-check tests/bench/bench_mavlink_avr.sh
