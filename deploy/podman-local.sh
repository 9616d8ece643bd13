#!/usr/bin/env bash
# Rootful podman with the settings these build machines need (see the project's
# container notes): runc instead of crun, ulimits the sandbox allows, host
# networking only, settings and storage in one folder outside the system ones.
#
#   deploy/podman-local.sh ARGS...     podman ARGS... with those settings
#   deploy/podman-local.sh --base      create localhost/debian:bookworm{,-slim} with
#                                      debootstrap unless they exist (no registry here)
#   deploy/podman-local.sh --clean     remove the storage folder (images, cache)
#
# R3PM_PODMAN_STORE picks the folder (default /var/tmp/r3pm-podman). It is kept
# between runs on purpose: it holds the base image and the build cache.
set -euo pipefail

STORE=${R3PM_PODMAN_STORE:-/var/tmp/r3pm-podman}

die() { echo "podman-local: $*" >&2; exit 1; }

for tool in podman runc; do
  command -v "$tool" >/dev/null || die "$tool is not installed (apt-get install podman buildah runc debootstrap fuse-overlayfs uidmap)"
done
[[ $(id -u) -eq 0 ]] || die "needs root: rootless podman does not work on these machines"

if [[ "${1:-}" == "--clean" ]]; then
  # Containers may still hold mounts under the store; unmount through podman first.
  if [[ -d "$STORE/storage" ]]; then
    "$0" system reset --force >/dev/null 2>&1 || true
  fi
  rm -rf "$STORE"
  echo "podman-local: removed $STORE"
  exit 0
fi

mkdir -p "$STORE/storage" "$STORE/runroot" "$STORE/tmp"
conf="$STORE/containers.conf"
if [[ ! -f "$conf" ]]; then
  # crun refuses to start on these hosts ("cgroups in hybrid mode"); podman asks
  # for more open files/processes than the sandbox grants; a bridge network would
  # add iptables chains and turn on IP forwarding on the machine.
  cat >"$conf" <<'EOF'
[containers]
default_ulimits = ["nofile=20000:20000", "nproc=32768:32768"]
netns = "host"
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
EOF
fi
export CONTAINERS_CONF="$conf"
podman_() { podman --root "$STORE/storage" --runroot "$STORE/runroot" --tmpdir "$STORE/tmp" "$@"; }

if [[ "${1:-}" == "--base" ]]; then
  if podman_ image exists localhost/debian:bookworm-slim && podman_ image exists localhost/debian:bookworm; then
    echo "podman-local: base images present"
    exit 0
  fi
  command -v debootstrap >/dev/null || die "debootstrap is not installed"
  # The mirror comes from this machine's apt configuration, never from a file of the project.
  mirror=$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
  [[ -n "$mirror" ]] || mirror=$(awk '/^deb /{print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)
  [[ -n "$mirror" ]] || die "no Debian mirror found in /etc/apt"
  rootfs="$STORE/rootfs"
  rm -rf "$rootfs"
  echo "podman-local: debootstrap bookworm (minbase) into $rootfs"
  debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$STORE/debootstrap.log" 2>&1 \
    || die "debootstrap failed, see $STORE/debootstrap.log"
  rm -rf "$rootfs/var/cache/apt/archives/"*.deb "$rootfs/var/lib/apt/lists/"*
  tar -C "$rootfs" -c . | podman_ import --change 'CMD ["/bin/bash"]' - localhost/debian:bookworm-slim >/dev/null
  # One minbase image serves as both: the builder installs what it needs on top.
  podman_ tag localhost/debian:bookworm-slim localhost/debian:bookworm
  rm -rf "$rootfs"
  echo "podman-local: created localhost/debian:bookworm-slim and localhost/debian:bookworm"
  exit 0
fi

exec podman --root "$STORE/storage" --runroot "$STORE/runroot" --tmpdir "$STORE/tmp" "$@"
