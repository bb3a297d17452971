# tests/cli/lib.sh — shared by the CLI test scripts: the common test kit (tests/lib.sh)
# with its temp dir named for the CLI tests. Source it; then call ok/fail/check and
# finally `summary`.
TEST_TAG=cli
. "$(dirname "$0")/../lib.sh"

# wait_serving PID OUT: true once `hilbench serve` (PID) has printed its http://
# address to OUT; false when it exits first or has not after 5 s.
wait_serving() {
  for _ in $(seq 1 50); do
    grep -q "http://" "$2" && return 0
    kill -0 "$1" 2>/dev/null || return 1
    sleep 0.1
  done
  grep -q "http://" "$2"
}

# mount_small_disk DIR WHAT: a 3 MiB tmpfs at DIR (made), 0; without the right to mount,
# says that WHAT is not tested and returns 1 (the caller then ends with its summary).
mount_small_disk() {
  mkdir -p "$1"
  mount -t tmpfs -o size=3m tmpfs "$1" 2>"$T/mount.err" && return 0
  echo "cannot mount a 3 MiB tmpfs ($(cat "$T/mount.err")): $2 is not tested"
  return 1
}
