# tests/sanitize/env.sh — sourced by the sanitizer runs: where the instrumented
# binaries are, the sanitizer options, and the normal build's virtual board and
# firmware (they are separate programs and need no instrumenting).
SAN_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
export HILBENCH_VBOARD=${HILBENCH_VBOARD:-$SAN_ROOT/build/hilbench-vboard}
export HILBENCH_FIRMWARE_ELF=${HILBENCH_FIRMWARE_ELF:-$SAN_ROOT/build/firmware_shim.elf}
SAN_LOGS=${SAN_LOGS:-$(mktemp -d "${TMPDIR:-/tmp}/hilbench-san.XXXXXX")}
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=0:halt_on_error=1:log_path=$SAN_LOGS/asan"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$SAN_LOGS/ubsan"
export TSAN_OPTIONS="halt_on_error=0:second_deadlock_stack=1:history_size=4:log_path=$SAN_LOGS/tsan:suppressions=$SAN_ROOT/tests/sanitize/tsan.supp"
