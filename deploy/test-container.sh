#!/usr/bin/env bash
# Release check of the container image, end to end with rootful podman:
#   deploy/test-container.sh [--no-build] [--worktree] [--image NAME] [--memory 1g] [--keep]
# builds the image (Dockerfile) from the committed tree (git HEAD; --worktree:
# the working tree, uncommitted edits included), runs it as Kubernetes would (memory/CPU/pid
# limits, read-only root, no capabilities, no init: r3pm-server is PID 1),
# waits for the image's own HEALTHCHECK, registers the bundled sample and runs a
# short bounded load with the r3pm-client inside the image (the host needs no
# build), scrapes /metrics for every family the server exports, checks that the
# model and CAD library can be replaced by a volume + environment, stops it with
# `podman stop` and checks the drain log and exit code 0. Prints the times;
# exits non-zero on the first failure.
#
# Podman settings and storage: deploy/podman-local.sh (R3PM_PODMAN_STORE); the
# store is kept so that the next run builds from cache. Host networking only:
# the servers bind free loopback ports chosen here and passed by environment.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

image=localhost/r3pm:test
memory=1g
build=1
keep=0
worktree=0
while (($#)); do
  case "$1" in
    --no-build) build=0 ;;
    --worktree) worktree=1 ;;
    --image) image=$2; shift ;;
    --memory) memory=$2; shift ;;
    --keep) keep=1 ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "test-container: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

# Without systemd podman cannot add health-check timers and says so on every
# run/stop; the check is run explicitly here, so that message is dropped.
P() { "$root/deploy/podman-local.sh" "$@" 2> >(grep -v 'unable to get systemd connection' >&2); }
work=$(mktemp -d /tmp/r3pm-container-test.XXXXXX)
containers=()
log() { printf '[%6.1fs] %s\n' "$(($(date +%s%N) - t0))e-9" "$*"; }
die() {
  echo "test-container: FAIL: $*" >&2
  for c in "${containers[@]}"; do
    echo "--- last log lines of $c" >&2
    P logs --tail 20 "$c" >&2 2>&1 || true
  done
  exit 1
}
cleanup() {
  for c in "${containers[@]}"; do P rm -f -t 0 "$c" >/dev/null 2>&1 || true; done
  ((keep)) || rm -rf "$work"
}
trap cleanup EXIT
free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
json_get() { /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); print($1)"; }
seconds_since() { /usr/bin/python3 -c "print(f'{($(date +%s%N) - $1) / 1e9:.1f}')"; }
declare -A times

t0=$(date +%s%N)
P --base >/dev/null

if ((build)); then
  # The committed tree by default: what a release would ship, without whatever
  # is half-edited in the working tree. COPY layers are cached by content, so
  # building from a fresh export still reuses the cache.
  if ((worktree)); then
    context=$root
    revision="$(git rev-parse --short HEAD)+worktree"
  else
    context=$work/context
    mkdir -p "$context"
    git archive HEAD | tar -x -C "$context"
    # One fixed mtime: podman's COPY cache key includes file times, and git
    # archive stamps every file with the commit time (a full rebuild per commit).
    find "$context" -exec touch -h -d @946684800 {} +
    revision=$(git rev-parse --short HEAD)
  fi
  log "building $image from $revision (log: $work/build.log)"
  start=$(date +%s%N)
  # nice: the build shares the machine's cores with everything else running here.
  nice -n 10 "$root/deploy/podman-local.sh" build --network=host --format docker -t "$image" \
    --label "org.opencontainers.image.revision=$revision" "$context" \
    >"$work/build.log" 2>&1 || { tail -30 "$work/build.log" >&2; die "image build failed"; }
  # podman build can exit 0 when interrupted; only a tagged image counts.
  grep -q "^Successfully tagged $image" "$work/build.log" || { tail -30 "$work/build.log" >&2; die "image build did not finish"; }
  times[build]=$(seconds_since "$start")
  log "built in ${times[build]} s ($(grep -c -- '--> Using cache' "$work/build.log" || true) cached steps)"
fi
P image exists "$image" || die "no image $image (build it or drop --no-build)"
size=$(P image inspect --format '{{.Size}}' "$image")
user=$(P image inspect --format '{{.Config.User}}' "$image")
health_cmd=$(P image inspect --format '{{json .Config.Healthcheck}}' "$image")
log "image $image: $((size / 1000000)) MB, user $user"
[[ "$user" != "" && "$user" != 0* && "$user" != root* ]] || die "image runs as root ('$user')"
[[ "$health_cmd" == *r3pm-client* ]] || die "image has no HEALTHCHECK with r3pm-client (built without --format docker?)"

# Limits and hardening as in deploy/k8s/deployment.yaml; no --init, so the
# server's own SIGTERM handling as PID 1 is what is tested. The HEALTHCHECK is
# run by `podman healthcheck run` below: no timer (podman's timers need systemd).
run_server() {  # NAME GRPC_PORT METRICS_PORT [podman run args...]
  local name=$1 gport=$2 mport=$3
  shift 3
  P run -d --name "$name" --network=host --memory "$memory" --memory-swap "$memory" --cpus 2 \
    --pids-limit 256 --read-only --read-only-tmpfs=false --cap-drop ALL \
    --security-opt no-new-privileges --stop-timeout 30 --health-interval disable \
    -e R3PM_ADDRESS="127.0.0.1:$gport" -e R3PM_METRICS_ADDRESS="127.0.0.1:$mport" -e R3PM_WORKERS=2 \
    "$@" "$image" >/dev/null
}
wait_healthy() {  # NAME: runs the image's HEALTHCHECK until it passes
  local name=$1 i
  for ((i = 0; i < 120; i++)); do
    [[ $(P inspect --format '{{.State.Running}}' "$name") == true ]] || die "$name exited while starting"
    if P healthcheck run "$name" >/dev/null 2>&1; then return 0; fi
    sleep 0.5
  done
  die "$name not healthy after 60 s"
}

gport=$(free_port)
mport=$(free_port)
[[ $gport != "$mport" ]] || mport=$(free_port)
name=r3pm-test-$$
log "starting $name: gRPC 127.0.0.1:$gport, metrics 127.0.0.1:$mport, memory $memory"
start=$(date +%s%N)
run_server "$name" "$gport" "$mport"
containers+=("$name")
wait_healthy "$name"
times[healthy]=$(seconds_since "$start")
log "healthy (image HEALTHCHECK) after ${times[healthy]} s"
uid=$(P exec "$name" awk '/^Uid:/{print $2}' /proc/1/status)
[[ $uid != 0 ]] || die "server runs as root inside the container"

cli() { P exec "$name" r3pm-client --server "127.0.0.1:$gport" "$@"; }
scan=/opt/r3pm/models/samples/angle_bracket_scan.ply
start=$(date +%s%N)
cli register --cad angle_bracket "$scan" --json >"$work/register.json" || die "register failed"
times[register]=$(seconds_since "$start")
fitness=$(json_get 'd["fitness"]' <"$work/register.json")
/usr/bin/python3 -c "import sys; sys.exit(0 if $fitness >= 0.5 else 1)" || die "fitness $fitness < 0.5"
log "registered the bundled sample: fitness $fitness (${times[register]} s with the client's start)"

start=$(date +%s%N)
cli load --cad angle_bracket "$scan" --requests 20 --concurrency 2 --json >"$work/load.json" || die "load failed"
times[load]=$(seconds_since "$start")
read -r sent ok failed rps p50 p99 < <(json_get \
  '" ".join(str(x) for x in (d["requests"], d["succeeded"], d["failed"], round(d["throughput_rps"], 2), round(d["latency_ms"]["p50"], 1), round(d["latency_ms"]["p99"], 1)))' \
  <"$work/load.json")
log "load: $sent sent, $ok succeeded, $failed failed, $rps req/s, p50 $p50 ms, p99 $p99 ms"
[[ $sent == 20 && $ok == 20 && $failed == 0 ]] || die "load: expected 20/20 succeeded: $(cat "$work/load.json")"

curl -sf --max-time 10 "http://127.0.0.1:$mport/metrics" >"$work/metrics.txt" || die "cannot scrape /metrics"
# Builder and .Name(...) may be on different lines: match over the whole file.
families=$(/usr/bin/python3 -c 'import re, sys
print(" ".join(re.findall(r"Build(?:Histogram|Counter|Gauge)\(\)\s*\.Name\(\"([a-z0-9_]+)\"\)", open(sys.argv[1]).read())))' \
  "${context:-$root}/server/service_metrics.cpp")
(($(wc -w <<<"$families") >= 8)) || die "expected 8 metric families in server/service_metrics.cpp, found '$families'"
for f in $families; do
  grep -q "^# TYPE $f " "$work/metrics.txt" || die "/metrics lacks $f"
done
registered=$(awk '/^r3pm_requests_total\{/ && /code="OK"/ && /method="Register"/ {s += $2} END {print s + 0}' "$work/metrics.txt")
((registered >= 21)) || die "r3pm_requests_total{code=OK,method=Register} = $registered, expected >= 21"
log "/metrics: all $(wc -w <<<"$families") families present; $registered OK Register calls counted"
mem=$(P stats --no-stream --format '{{.MemUsage}}' "$name" 2>/dev/null || echo "n/a")
log "memory after the load: $mem"

# Own model and parts: a read-only volume and the two variables.
mkdir -p "$work/parts"
cp models/cad/flange.ply models/cad/shaft.ply "$work/parts/"
chmod -R a+rX "$work"
g2=$(free_port)
m2=$(free_port)
name2=r3pm-test-volume-$$
run_server "$name2" "$g2" "$m2" -v "$work/parts:/srv/parts:ro" -v "$root/models/r3pm-default.r3w:/srv/model.r3w:ro" \
  -e R3PM_CAD_DIR=/srv/parts -e R3PM_MODEL=/srv/model.r3w
containers+=("$name2")
wait_healthy "$name2"
listed=$(P exec "$name2" r3pm-client --server "127.0.0.1:$g2" list | grep -oE '\b(angle_bracket|base_plate|flange|pendulum|round_peg|separator|shaft|square_peg)\b' | sort -u | tr '\n' ' ')
[[ "$listed" == "flange shaft " ]] || die "volume CAD library: listed '$listed', expected 'flange shaft'"
P logs "$name2" 2>&1 | grep -q '/srv/model.r3w' || die "the server did not log loading /srv/model.r3w"
P stop -t 30 "$name2" >/dev/null
log "volume + R3PM_CAD_DIR/R3PM_MODEL: serves exactly flange, shaft from /srv/parts"

start=$(date +%s%N)
P stop -t 30 "$name" >/dev/null
times[stop]=$(seconds_since "$start")
code=$(P inspect --format '{{.State.ExitCode}}' "$name")
P logs "$name" >"$work/server.log" 2>&1
[[ $code == 0 ]] || die "exit code after podman stop: $code, expected 0"
grep -q 'received SIGTERM' "$work/server.log" || die "no 'received SIGTERM' in the log"
grep -q 'shutting down: draining in-flight requests' "$work/server.log" || die "no drain line in the log"
grep -q '"shut down"\|shut down"' "$work/server.log" || die "no 'shut down' line in the log"
log "podman stop: exit code 0 after ${times[stop]} s, log: received SIGTERM, draining, shut down"

total=$(seconds_since "$t0")
echo
echo "test-container: PASS in $total s (image $((size / 1000000)) MB)"
built=skipped
[[ -z ${times[build]:-} ]] || built="${times[build]} s"
printf '  %-9s %s\n' build "$built" healthy "${times[healthy]} s" \
  register "${times[register]} s" load "${times[load]} s" stop "${times[stop]} s"
