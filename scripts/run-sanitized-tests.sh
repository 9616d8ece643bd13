#!/usr/bin/env bash
# The whole suite once more under AddressSanitizer + UndefinedBehaviorSanitizer
# (the asan preset: GCC at -O1 with line tables, build/asan), the fuzz corpora replays
# included. scripts/run-tests.sh runs it after the normal suite; alone it needs
# scripts/install-deps.sh first. Any report fails the test that caused it.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$(pwd)/tests/sanitizers/lsan.supp:print_suppressions=0}
start=$(date +%s)
cmake --preset asan
cmake --build --preset asan -j "$jobs"
built=$(date +%s)
ctest --preset asan -j "$jobs"
echo "sanitized suite: build $((built - start)) s, tests $(($(date +%s) - built)) s"
