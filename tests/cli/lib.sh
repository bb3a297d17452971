# tests/cli/lib.sh — shared by the CLI test scripts: the common test kit (tests/lib.sh)
# with its temp dir named for the CLI tests. Source it; then call ok/fail/check and
# finally `summary`.
TEST_TAG=cli
. "$(dirname "$0")/../lib.sh"
