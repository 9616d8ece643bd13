#!/usr/bin/env bash
# Fails when a C++ source differs from what clang-format 14 (.clang-format) makes of
# it, and lists the files; `scripts/check-format.sh --fix` rewrites them in place.
# Pinned to version 14, Debian 12's: other versions break lines differently.
set -euo pipefail
cd "$(dirname "$0")/.."
tool=$(command -v clang-format-14 || true)
[[ -n $tool ]] || { echo "check-format: clang-format-14 is not installed (scripts/install-deps.sh)" >&2; exit 2; }
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files -- '*.cpp' '*.h')
else
  mapfile -t files < <(find core server client bench train tests -name '*.cpp' -o -name '*.h' | sort)
fi
if [[ "${1:-}" == "--fix" ]]; then
  "$tool" -i "${files[@]}"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  "$tool" --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if ((${#bad[@]})); then
  echo "check-format: ${#bad[@]} of ${#files[@]} files are not formatted (scripts/check-format.sh --fix):" >&2
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
echo "check-format: ${#files[@]} files formatted"
