# mk/sanitize.mk — the server under AddressSanitizer+UBSan and ThreadSanitizer, behind
# `make sanitize` (not part of `make test`: the instrumented builds and runs take
# several minutes). Each variant is the normal build with another compiler command, in
# its own build dir, so the default flags and objects are untouched. The store's
# schema include is the normal build's (store_schema.c names build/gen/ directly).
#
#   make sanitize             both builds, then for each: the API test, the CLI and
#                             HIL integration tests, and tests/sanitize/stress.sh
#   make sanitize STRESS_S=60 a longer stress
#   make build-asan/hilbench build-tsan/hilbench   the builds alone

SAN_ASAN_CC := $(HOST_CC) -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
SAN_TSAN_CC := $(HOST_CC) -fsanitize=thread -fno-omit-frame-pointer
STRESS_S    ?= 30

.PHONY: sanitize sanitize-builds
# Recursive make: a sanitizer build is this Makefile with BUILD and HOST_CC set.
ifeq ($(BUILD),build)
build-asan/hilbench: $(BUILD)/gen/store_schema.inc FORCE_SAN
	$(MAKE) BUILD=build-asan HOST_CC="$(SAN_ASAN_CC)" build-asan/hilbench
build-tsan/hilbench: $(BUILD)/gen/store_schema.inc FORCE_SAN
	$(MAKE) BUILD=build-tsan HOST_CC="$(SAN_TSAN_CC)" build-tsan/hilbench
.PHONY: FORCE_SAN
FORCE_SAN:

sanitize-builds: build-asan/hilbench build-tsan/hilbench

sanitize: all $(BUILD)/tests/hil_peer sanitize-builds
	STRESS_S=$(STRESS_S) tests/sanitize/run.sh build-asan/hilbench build-tsan/hilbench
endif
