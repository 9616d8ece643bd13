#!/usr/bin/env bash
# Release check of the Debian package, end to end with rootful podman:
#   deploy/test-package.sh [--deb PATH] [--build DIR]
# builds r3pm_<version>_amd64.deb with cpack from a build tree (default build/ci,
# configured and built here if needed; --deb: check that file instead), installs
# it into a clean localhost/debian:bookworm-slim container with
# `apt-get install ./r3pm_*.deb` (its Depends come from Debian's mirror), checks
# the layout and the systemd unit, runs the unit's ExecStart with the unit's
# Environment as an unprivileged user (the container has no systemd), registers
# the bundled sample with the packaged r3pm-client and the offline r3pm tool,
# stops the server with SIGTERM (drain, exit 0) and removes the package.
# Prints the times; exits non-zero on the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
deb=""
build=build/ci
while (($#)); do
  case "$1" in
    --deb) deb=$(realpath "$2"); shift ;;
    --build) build=$2; shift ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "test-package: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

P() { "$root/deploy/podman-local.sh" "$@"; }
t0=$(date +%s%N)
log() { printf '[%6.1fs] %s\n' "$(($(date +%s%N) - t0))e-9" "$*"; }
die() { echo "test-package: FAIL: $*" >&2; exit 1; }
work=$(mktemp -d /tmp/r3pm-package-test.XXXXXX)
trap 'rm -rf "$work"' EXIT

if [[ -z $deb ]]; then
  [[ -f $build/CMakeCache.txt ]] || cmake --preset ci >/dev/null
  cmake --build "$build" -j "$(nproc)" --target r3pm-server r3pm-client r3pm >/dev/null
  rm -f "$build"/r3pm_*.deb
  (cd "$build" && cpack -G DEB >"$work/cpack.log" 2>&1) || { cat "$work/cpack.log" >&2; die "cpack failed"; }
  deb=$(ls "$build"/r3pm_*_amd64.deb)
  log "built $(basename "$deb") ($(du -h "$deb" | cut -f1))"
fi
[[ -f $deb ]] || die "no package at '$deb'"
cp "$deb" "$work/"
P --base >/dev/null

# Everything below runs inside the container; a failure prints its line and exits 1.
cat >"$work/check.sh" <<'EOF'
set -eu
fail() { echo "FAIL: $*" >&2; exit 1; }
cd /pkg
apt-get update -qq >/dev/null
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends ./r3pm_*_amd64.deb >/tmp/apt.log 2>&1 ||
  { tail -20 /tmp/apt.log; fail "apt-get install of the package"; }
echo "installed: $(dpkg-query -W -f='${Package} ${Version}' r3pm)"
for f in /usr/bin/r3pm-server /usr/bin/r3pm-client /usr/bin/r3pm /usr/share/r3pm/models/r3pm-default.r3w \
         /usr/share/r3pm/cad/angle_bracket.ply /usr/share/r3pm/samples/angle_bracket_scan.ply \
         /usr/lib/systemd/system/r3pm-server.service; do
  [ -f "$f" ] || fail "missing $f"
done
unit=/usr/lib/systemd/system/r3pm-server.service
exec_start=$(sed -n 's/^ExecStart=//p' "$unit")
environment=$(sed -n 's/^Environment=//p' "$unit")
[ -n "$exec_start" ] && [ -n "$environment" ] || fail "the unit has no ExecStart or Environment"
grep -q '^DynamicUser=yes' "$unit" || fail "the unit does not run as a non-root user"
grep -q '^Restart=on-failure' "$unit" || fail "the unit has no Restart=on-failure"
# The binary finds its model and CAD library from its own location.
r3pm-server --help | grep -q 'default /usr/share/r3pm/models/r3pm-default.r3w' || fail "default model path"
r3pm-server --help | grep -q 'cad-dir TEXT=/usr/share/r3pm/cad' || fail "default CAD path"

# The unit's command with the unit's environment, as nobody, on the ports given.
start=$(date +%s%N)
env $environment R3PM_ADDRESS="127.0.0.1:$GPORT" R3PM_METRICS_ADDRESS="127.0.0.1:$MPORT" \
  setpriv --reuid=nobody --regid=nogroup --clear-groups $exec_start >/tmp/server.log 2>&1 &
server=$!
ok=0
for _ in $(seq 1 150); do
  if r3pm-client --server "127.0.0.1:$GPORT" --timeout 2 health >/dev/null 2>&1; then ok=1; break; fi
  kill -0 "$server" 2>/dev/null || { cat /tmp/server.log; fail "the server exited at start"; }
  sleep 0.2
done
[ $ok = 1 ] || { cat /tmp/server.log; fail "the server is not healthy after 30 s"; }
echo "serving after $(( ($(date +%s%N) - start) / 1000000 )) ms"
user=$(awk '/^Uid:/{print $2}' "/proc/$server/status")
[ "$user" != 0 ] || fail "the server runs as root"
r3pm-client --server "127.0.0.1:$GPORT" --json register --cad angle_bracket \
  /usr/share/r3pm/samples/angle_bracket_scan.ply >/tmp/register.json || fail "register through the server"
fitness=$(grep -o '"fitness": *[0-9.e+-]*' /tmp/register.json | head -1 | sed 's/.*: *//')
awk -v f="$fitness" 'BEGIN { exit !(f >= 0.5) }' || fail "fitness '$fitness' < 0.5: $(cat /tmp/register.json)"
echo "registered the bundled sample through the server: fitness $fitness"
r3pm register --cad /usr/share/r3pm/cad/angle_bracket.ply --scan /usr/share/r3pm/samples/angle_bracket_scan.ply \
  --json >/tmp/cli.json || fail "offline r3pm register"
grep -q '"fitness"' /tmp/cli.json || fail "offline r3pm register printed no fitness"
echo "offline r3pm register: ok"
kill -TERM "$server"
rc=0
wait "$server" || rc=$?
[ $rc = 0 ] || { tail -5 /tmp/server.log; fail "SIGTERM: exit status $rc, expected 0"; }
grep -qi 'drain\|shut' /tmp/server.log || fail "no drain in the log: $(tail -3 /tmp/server.log)"
echo "SIGTERM: drained, exit 0"
apt-get remove -y -qq r3pm >/dev/null 2>&1 || fail "apt-get remove r3pm"
[ ! -e /usr/bin/r3pm-server ] || fail "r3pm-server left behind by remove"
echo "removed"
EOF
free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
log "installing into a clean debian:bookworm-slim container"
P run --rm --network=host -e GPORT="$(free_port)" -e MPORT="$(free_port)" -v "$work:/pkg:ro" \
  localhost/debian:bookworm-slim sh /pkg/check.sh 2>&1 | sed 's/^/    /' || die "the package check inside the container"
log "package check passed"
