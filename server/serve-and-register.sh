#!/usr/bin/env bash
# The service end to end: starts r3pm-server with the bundled defaults (model and
# CAD library), waits until it reports SERVING, registers the bundled sample scan
# through r3pm-client, prints the result and stops the server with SIGTERM.
#   server/serve-and-register.sh [BUILD_DIR]      (default build/release)
# Environment: R3PM_SAMPLE_SCAN, R3PM_SAMPLE_CAD, R3PM_DEMO_PORT, R3PM_DEMO_METRICS_PORT.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
scan=${R3PM_SAMPLE_SCAN:-models/samples/angle_bracket_scan.ply}
cad=${R3PM_SAMPLE_CAD:-angle_bracket}
address=127.0.0.1:${R3PM_DEMO_PORT:-50051}
metrics=127.0.0.1:${R3PM_DEMO_METRICS_PORT:-9464}

"$build/server/r3pm-server" --address "$address" --metrics-address "$metrics" --log-level warn &
server_pid=$!
stop_server() {
  kill -TERM "$server_pid" 2>/dev/null || true
  wait "$server_pid"
}
trap stop_server EXIT

"$build/client/r3pm-client" --server "$address" health --wait 120 >/dev/null
"$build/client/r3pm-client" --server "$address" register --cad "$cad" "$scan"
