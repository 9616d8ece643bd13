#!/usr/bin/env bash
# Installs the dependencies, checks the C++ formatting (scripts/check-format.sh),
# builds everything for x86-64-v3 with warnings as errors, compiles the core for
# two more CPU targets (scripts/check-targets.sh), runs every test with ctest,
# then the whole suite once more under ASan + UBSan
# (scripts/run-sanitized-tests.sh). This is what CI runs (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/check-format.sh
jobs=$(nproc)
cmake --preset ci
cmake --build --preset ci -j "$jobs"
scripts/check-targets.sh
ctest --preset ci -j "$jobs"
scripts/run-sanitized-tests.sh
