#!/usr/bin/env bash
# Installs every Debian 12 package that building, testing and running R3PM needs.
# Idempotent and non-interactive; the single source of the package list (README,
# .ci/run and the Dockerfile call it).
#   scripts/install-deps.sh               everything: build, tests, trainer (libtorch)
#   scripts/install-deps.sh --no-trainer  without libtorch and Open3D (server images)
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev libpcl-dev libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev zlib1g-dev
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto
  prometheus-cpp-dev
  libembree-dev libcairo2-dev  # inspection: distances to the CAD mesh; the report picture
  libssl-dev openssl
  libgtest-dev libgmock-dev libbenchmark-dev yamllint clang-format-14
  python3 python3-grpcio python3-grpc-tools python3-protobuf
  python3-numpy python3-venv python3-pip python3-setuptools python3-wheel  # the Python client as a package
)
# libtorch is only for r3pm-train; a real BLAS makes it ~30x faster (TOOLCHAIN.md).
# matplotlib draws the benchmark plots; Open3D is r3pm-bench's baselines. Server
# images need none of them.
if [[ "${1:-}" != "--no-trainer" ]]; then
  packages+=(libtorch-dev libopenblas0-openmp python3-matplotlib libopen3d-dev)
fi
# Node.js (18 on Debian 12) runs the Node client's test and deploy/'s schema
# checks; server images need neither. Only where no node is on PATH: another
# install (e.g. NodeSource's, which has its own npm) conflicts with Debian's npm.
if [[ "${1:-}" != "--no-trainer" ]] && ! command -v node >/dev/null; then
  packages+=(nodejs npm)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
