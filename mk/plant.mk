# mk/plant.mk — the plant area: airframes embedded in the binary, the plant benchmark.
#
# server/airframe.c assembles airframes/*.json into its object (.incbin), so the
# object must be rebuilt when a file changes; make's -MMD does not see .incbin.

$(BUILD)/host/server/airframe.o: $(wildcard airframes/*.json)

PLANT_BENCH := $(BUILD)/bench/bench_plant

$(PLANT_BENCH): tests/bench/bench_plant.c $(HOST_LIB)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< $(HOST_LIB) $(HOST_LIBS) -o $@

BENCH_DEPS += $(PLANT_BENCH)
BENCH_CMDS += $(PLANT_BENCH) tests/bench/bench_octave.sh
