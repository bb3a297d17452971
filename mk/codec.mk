# codec.mk — the MAVLink codec's own targets: interop with node-mavlink, the libFuzzer
# target, the corrupted-stream test, the codec benchmarks and the AVR size probe.
# The codec sources (firmware_shim/mavlink/*.c) are built into libhilbench.a by the
# top-level Makefile; its unit tests (tests/unit/test_mavlink*.c) are found by name.
