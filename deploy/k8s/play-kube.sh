#!/usr/bin/env bash
# Runs deploy/k8s/deployment.yaml (with configmap.yaml) locally with
# `podman kube play`, as far as podman supports it, and checks the result:
#   deploy/k8s/play-kube.sh [--image localhost/r3pm:test]
# Host networking only on these machines, so the copy that is played has no
# `ports:` entries and its ConfigMap moves gRPC and metrics to free loopback
# ports, and it plays one replica. Checks: the pod starts from the local image, runs as the non-root
# user with a read-only root filesystem and the memory limit, answers health
# and a registration, drains and exits 0 on stop; `podman kube down` removes it.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
image=localhost/r3pm:test
while (($#)); do
  case "$1" in
    --image) image=$2; shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "play-kube: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
# Without systemd podman cannot add health-check timers and says so; dropped.
P() { "$root/deploy/podman-local.sh" "$@" 2> >(grep -v 'unable to get systemd connection' >&2); }
die() { echo "play-kube: FAIL: $*" >&2; exit 1; }
P image exists "$image" || die "no image $image: run deploy/test-container.sh first"
work=$(mktemp -d /tmp/r3pm-play-kube.XXXXXX)
played=0
cleanup() {
  ((played)) && P kube down "$work/deployment.yaml" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
gport=$(port)
mport=$(port)

/usr/bin/python3 - deploy/k8s "$work" "$image" "$gport" "$mport" <<'EOF'
import sys, yaml
src, out, image, gport, mport = sys.argv[1:]
dep = yaml.safe_load(open(f"{src}/deployment.yaml"))
cm = yaml.safe_load(open(f"{src}/configmap.yaml"))
# podman plays every replica, and on the host network they would all bind the
# same port: one is enough to check the pod spec.
dep["spec"]["replicas"] = 1
c = dep["spec"]["template"]["spec"]["containers"][0]
c["image"] = image
c.pop("ports", None)  # host networking has no port mappings
# Probes refer to the pod's port; here the server listens on the free port.
for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
    if "grpc" in c.get(probe, {}):
        c[probe]["grpc"]["port"] = int(gport)
cm["data"]["R3PM_ADDRESS"] = f"127.0.0.1:{gport}"
cm["data"]["R3PM_METRICS_ADDRESS"] = f"127.0.0.1:{mport}"
yaml.safe_dump(dep, open(f"{out}/deployment.yaml", "w"), sort_keys=False)
yaml.safe_dump(cm, open(f"{out}/configmap.yaml", "w"), sort_keys=False)
EOF

echo "play-kube: podman kube play (gRPC 127.0.0.1:$gport, metrics 127.0.0.1:$mport)"
P kube play --network host --configmap "$work/configmap.yaml" "$work/deployment.yaml" >"$work/play.log" 2>&1 \
  || { cat "$work/play.log" >&2; die "podman kube play failed"; }
played=1
sed 's/^/  /' "$work/play.log"
ctr=$(P ps --filter label=io.kubernetes.pod.name --format '{{.Names}}' | grep -- '-r3pm-server$' | head -1 || true)
[[ -n $ctr ]] || ctr=$(P ps --format '{{.Names}}' | grep r3pm-server | head -1 || true)
[[ -n $ctr ]] || die "no r3pm-server container running after kube play"
echo "play-kube: container $ctr"

ok=0
for ((i = 0; i < 120; i++)); do
  if P exec "$ctr" r3pm-client --server "127.0.0.1:$gport" --timeout 2 health >/dev/null 2>&1; then ok=1; break; fi
  sleep 0.5
done
((ok)) || { P logs "$ctr" 2>&1 | tail -20 >&2; die "server not SERVING after 60 s"; }
echo "play-kube: health SERVING"
P exec "$ctr" r3pm-client --server "127.0.0.1:$gport" register --cad angle_bracket \
  /opt/r3pm/models/samples/angle_bracket_scan.ply --json >"$work/register.json" || die "register failed"
echo "play-kube: registered, fitness $(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["fitness"])' "$work/register.json")"

uid=$(P exec "$ctr" awk '/^Uid:/{print $2}' /proc/1/status)
ro=$(P inspect --format '{{.HostConfig.ReadonlyRootfs}}' "$ctr")
mem=$(P inspect --format '{{.HostConfig.Memory}}' "$ctr")
cpus=$(P inspect --format '{{.HostConfig.NanoCpus}} {{.HostConfig.CpuQuota}}/{{.HostConfig.CpuPeriod}}' "$ctr")
health=$(P inspect --format '{{json .Config.Healthcheck}}' "$ctr")
echo "play-kube: uid $uid, read-only root $ro, memory limit $mem bytes, cpu $cpus"
# podman turns exec/http/tcp liveness probes into health checks; gRPC probes it
# ignores (podman 4.3), so "null" is expected here: health is checked above.
echo "play-kube: health check podman made from the probes: $health"
[[ $uid == 10001 ]] || die "runs as uid $uid, expected 10001"
[[ $ro == true ]] || die "root filesystem is not read-only"
[[ $mem == $((1024 * 1024 * 1024)) ]] || die "memory limit $mem, expected 1Gi"
if P exec "$ctr" sh -c 'touch /opt/r3pm/x' 2>/dev/null; then die "could write to the root filesystem"; fi

# Stop as the kubelet would (SIGTERM, then the grace period) before removing it.
P stop -t 30 "$ctr" >/dev/null
code=$(P inspect --format '{{.State.ExitCode}}' "$ctr")
P logs "$ctr" 2>&1 | grep -q 'shutting down: draining' || die "no drain line in the log after stop"
[[ $code == 0 ]] || die "exit code after stop: $code"
echo "play-kube: stopped: drained, exit code 0"
P kube down "$work/deployment.yaml" >/dev/null
played=0
echo "play-kube: PASS"
