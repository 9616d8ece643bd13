#!/usr/bin/env bash
# The Node.js client (client/node) against the real server.
#   tests/client/node_client_test.sh SERVER SOURCE_DIR BUILD_DIR [CAD_DIR MODEL]
# SERVER: the r3pm-server binary; SOURCE_DIR: the repository; BUILD_DIR: a folder
# for the client's copy and its node_modules (npm ci runs there, never in the
# source tree); CAD_DIR and MODEL default to SOURCE_DIR/models/cad and
# SOURCE_DIR/models/r3pm-default.r3w.
# Starts two servers on free 127.0.0.1 ports: one that wants a bearer token, and
# one with one worker and an in-flight limit of 1 for the overload back-off; runs
# node_client_test.mjs (node:test) and stops both servers on the way out.
# Exit 77 (skipped) when node or npm is missing, node is older than 18, or npm ci
# cannot reach the registry.
set -euo pipefail

if (($# != 3 && $# != 5)); then
  echo "usage: $0 SERVER SOURCE_DIR BUILD_DIR [CAD_DIR MODEL]" >&2
  exit 2
fi
server=$(realpath "$1")
source_dir=$(realpath "$2")
build_dir=$3
cad_dir=${4:-$source_dir/models/cad}
model=${5:-$source_dir/models/r3pm-default.r3w}

for tool in node npm; do
  if ! command -v "$tool" >/dev/null; then
    echo "node_client_test: SKIP: no '$tool' on PATH (Debian: apt-get install nodejs npm)"
    exit 77
  fi
done
if ! node -e 'process.exit(Number(process.versions.node.split(".")[0]) >= 18 ? 0 : 1)'; then
  echo "node_client_test: SKIP: node $(node --version) is older than 18"
  exit 77
fi
[[ -x $server ]] || { echo "node_client_test: no server binary at $server" >&2; exit 1; }

# The package as it would be installed: its files, with the proto copied beside it.
client=$(mkdir -p "$build_dir/node-client" && realpath "$build_dir/node-client")
package=$source_dir/client/node
cp "$package/package.json" "$package/index.js" "$package/example.js" "$client/"
mkdir -p "$client/proto/r3pm/v1"
cp "$source_dir/proto/r3pm/v1/registration.proto" "$client/proto/r3pm/v1/"
if [[ ! -d $client/node_modules ]] || ! cmp -s "$package/package-lock.json" "$client/package-lock.json"; then
  cp "$package/package-lock.json" "$client/"
  echo "node_client_test: npm ci in $client"
  if ! (cd "$client" && npm ci --no-audit --no-fund --ignore-scripts --prefer-offline \
          --fetch-retries=1 --fetch-retry-mintimeout=2000 --fetch-retry-maxtimeout=5000 --fetch-timeout=30000) >"$client/npm-ci.log" 2>&1; then
    # No registry (an offline machine) is a skip; any other failure is a failure.
    if grep -Eq 'ENOTFOUND|EAI_AGAIN|ECONNREFUSED|ECONNRESET|ETIMEDOUT|ENETUNREACH|EHOSTUNREACH|ERR_SOCKET|socket hang up|network' \
         "$client/npm-ci.log"; then
      tail -n 5 "$client/npm-ci.log"
      rm -rf "$client/node_modules" "$client/package-lock.json"
      echo "node_client_test: SKIP: npm ci cannot reach the registry"
      exit 77
    fi
    cat "$client/npm-ci.log" >&2
    rm -f "$client/package-lock.json"
    echo "node_client_test: npm ci failed" >&2
    exit 1
  fi
fi

# The environment's R3PM_* settings would reach the servers (they read R3PM_ADDRESS,
# R3PM_TLS_CERT, ...): the test sets its own.
while read -r name; do unset "$name"; done < <(compgen -e | grep '^R3PM_' || true)

pids=()
stop_servers() {
  for pid in "${pids[@]}"; do
    kill -TERM "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    # SIGTERM drains for up to the grace (1 s here); then make sure.
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
}
trap stop_servers EXIT

# start_server LOG [NAME=VALUE...] -- ARGS...: starts a server on a free port (the
# kernel picks it: --address 127.0.0.1:0) with those environment variables and
# arguments, and sets started_port from its "listening" line.
start_server() {
  local log=$1
  shift
  local environment=()
  while [[ $1 != -- ]]; do environment+=("$1"); shift; done
  shift
  env ${environment[@]+"${environment[@]}"} "$server" --address 127.0.0.1:0 --metrics-address off \
    --cad-dir "$cad_dir" --model "$model" --shutdown-grace 1 --log-level info \
    --hypothesis-budget-ms 60000 "$@" >"$log" 2>&1 &  # a budget no machine runs out of: results as on any CPU
  local pid=$!
  pids+=("$pid")
  started_port=
  for _ in $(seq 300); do
    started_port=$(grep -ao 'gRPC port [0-9]*' "$log" | grep -o '[0-9]*$' || true)
    [[ -n $started_port ]] && return 0
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  echo "node_client_test: the server did not start listening; its log:" >&2
  cat "$log" >&2
  exit 1
}

token=$(node -e 'console.log(require("node:crypto").randomBytes(32).toString("hex"))')
start_server "$client/server.log" R3PM_AUTH_TOKEN="$token" --
main_port=$started_port
main_pid=${pids[-1]}
start_server "$client/server-overload.log" -- --workers 1 --max-inflight 1
overload_port=$started_port
overload_pid=${pids[-1]}

status=0
R3PM_NODE_CLIENT=$client R3PM_SOURCE_DIR=$source_dir R3PM_TEST_TOKEN=$token \
  R3PM_TEST_ADDRESS=127.0.0.1:$main_port R3PM_TEST_SERVER_PID=$main_pid \
  R3PM_TEST_OVERLOAD_ADDRESS=127.0.0.1:$overload_port R3PM_TEST_OVERLOAD_SERVER_PID=$overload_pid \
  node --test "$source_dir/tests/client/node_client_test.mjs" || status=$?
if ((status != 0)); then
  echo "node_client_test: failed; the servers' logs (last lines):" >&2
  tail -n 20 "$client/server.log" "$client/server-overload.log" >&2
fi
exit "$status"
