#!/usr/bin/env bash
# The install layout and the Debian package from a build tree, no container:
#   install_test.sh BUILD_DIR SOURCE_DIR [SANITIZED]
# `cmake --install --component runtime` into a scratch prefix, moved elsewhere
# after installing: the binaries find their model and CAD library from their own
# location (no path of the sources or the build inside them), the offline tool
# registers the bundled sample by CAD id, the unit names the server. Then cpack
# builds the .deb: its name, Depends and contents. The container install of that
# package is the release check deploy/test-package.sh.
set -euo pipefail
build=$(realpath "$1")
source=$(realpath "$2")
sanitized=${3:-}  # non-empty: ASan/UBSan binaries name their sources in reports, by design
work=$(mktemp -d /tmp/r3pm-install-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail() { echo "install_test: FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$work/first" --component runtime >/dev/null
mv "$work/first" "$work/moved"
prefix=$work/moved
for f in bin/r3pm-server bin/r3pm-client bin/r3pm share/r3pm/models/r3pm-default.r3w share/r3pm/cad/angle_bracket.ply \
         share/r3pm/samples/angle_bracket_scan.ply lib/systemd/system/r3pm-server.service; do
  [[ -f $prefix/$f ]] || fail "the install lacks $f"
done
[[ ! -e $prefix/bin/r3pm-bench && ! -e $prefix/bin/r3pm-train ]] || fail "the runtime component has the tools"
for b in r3pm-server r3pm-client r3pm; do
  if [[ -z $sanitized ]] && grep -q -F -e "$source/" -e "$build/" "$prefix/bin/$b"; then
    fail "bin/$b holds a path of the sources or build"
  fi
done
help=$("$prefix/bin/r3pm-server" --help)
grep -q -F "default $prefix/share/r3pm/models/r3pm-default.r3w" <<<"$help" ||
  fail "r3pm-server's default model is not in the install: $(grep -A1 -- --model <<<"$help")"
grep -q -F "cad-dir TEXT=$prefix/share/r3pm/cad" <<<"$help" || fail "r3pm-server's CAD folder"
out=$(cd "$work" && "$prefix/bin/r3pm" register --cad angle_bracket --scan "$prefix/share/r3pm/samples/angle_bracket_scan.ply" --json)
grep -q -F "\"cad\": \"$prefix/share/r3pm/cad/angle_bracket.ply\"" <<<"$out" || fail "CAD id not resolved in the install"
grep -q '"status": "aligned"' <<<"$out" || fail "the bundled sample is not aligned: $out"
grep -q '^ExecStart=r3pm-server$' "$prefix/lib/systemd/system/r3pm-server.service" || fail "the unit's ExecStart"
# The variables still win over the bundled defaults.
R3PM_MODEL=$work/none.r3w "$prefix/bin/r3pm" info >/dev/null 2>"$work/err" && fail "R3PM_MODEL ignored"
grep -q "none.r3w" "$work/err" || fail "R3PM_MODEL: $(cat "$work/err")"
echo "install: relocatable, finds its data, registers the sample"

(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" >cpack.log 2>&1) || { cat "$work/cpack.log"; fail "cpack"; }
version=$(sed -n 's/^project(r3pm VERSION \([0-9.]*\).*/\1/p' "$source/CMakeLists.txt")
deb=$work/r3pm_${version}_amd64.deb
[[ -f $deb ]] || fail "no $(basename "$deb"): $(ls "$work")"
depends=$(dpkg-deb -f "$deb" Depends)
for lib in libgrpc++ libprotobuf libpcl-common libspdlog libprometheus-cpp-pull libssl3 libembree3 libcairo2; do
  grep -q "$lib" <<<"$depends" || fail "Depends lacks $lib: $depends"
done
contents=$(dpkg-deb -c "$deb")
for f in ./usr/bin/r3pm-server ./usr/share/r3pm/models/r3pm-default.r3w ./usr/lib/systemd/system/r3pm-server.service; do
  grep -q -F " $f" <<<"$contents" || fail "the package lacks $f"
done
echo "package: $(basename "$deb"), $(wc -l <<<"$contents") entries, Depends: $depends"
