#!/usr/bin/env bash
# Installs the dependencies, builds in Release, starts r3pm-server with the
# bundled model and CAD library, registers the bundled sample scan through
# r3pm-client, prints the result and stops the server.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target r3pm-server r3pm-client r3pm
server/serve-and-register.sh build/release
