#!/usr/bin/env bash
# Installs the dependencies, builds in Release and registers the bundled sample
# scan to its bundled CAD part with the offline CLI, printing the result.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target r3pm
build/release/core/cli/r3pm register --cad models/cad/flange.ply --scan models/samples/flange_scan.ply
