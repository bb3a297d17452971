# mk/store.mk — the store's build rules: db/schema.sql embedded into the binary as a
# C string (so hilbench works from any directory), the store's tests and benchmark.

STORE_SCHEMA_INC := $(BUILD)/gen/store_schema.inc

# Each schema line becomes one C string literal line.
$(STORE_SCHEMA_INC): db/schema.sql
	@mkdir -p $(@D)
	sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' -e 's/^/"/' -e 's/$$/\\n"/' $< > $@.tmp
	mv $@.tmp $@

$(BUILD)/host/server/store_schema.o: $(STORE_SCHEMA_INC)

# The store's benchmark (make bench): insert rate and the 900k-row downsample query.
STORE_BENCH := $(BUILD)/bench/bench_store
$(STORE_BENCH): tests/bench/bench_store.c server/store.h $(HOST_LIB)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< $(HOST_LIB) $(HOST_LIBS) -o $@

BENCH_DEPS += $(STORE_BENCH)
BENCH_CMDS += $(STORE_BENCH)
