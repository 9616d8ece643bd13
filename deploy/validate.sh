#!/usr/bin/env bash
# Offline checks of the deployment files, no cluster or network needed:
#   deploy/validate.sh [all|k8s|compose] [--install]
# - yamllint (deploy/.yamllint) on the YAML files;
# - schema: Kubernetes objects through the npm package kubernetes-models (and
#   @kubernetes-models/prometheus-operator for the ServiceMonitor), the compose
#   file through the Compose Specification JSON schema (deploy/tools/validate.mjs);
# - promtool check config on the Prometheus file when promtool is installed.
# --install first runs `npm ci` in deploy/tools (needs the npm registry once).
# Exit 0 when all pass, 1 on a finding, 77 when a tool is missing (ctest: skipped).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
what=all
install=0
for arg in "$@"; do
  case "$arg" in
    all|k8s|compose) what=$arg ;;
    --install) install=1 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "validate: unknown argument '$arg' (all|k8s|compose, --install)" >&2; exit 2 ;;
  esac
done

k8s_files=("$here"/k8s/*.yaml)
compose_files=("$here/compose/compose.yaml")
other_yaml=("$here/compose/prometheus/prometheus.yml"
            "$here"/compose/grafana/provisioning/*/*.yaml)
case "$what" in
  k8s) lint=("${k8s_files[@]}"); schema=("${k8s_files[@]}") ;;
  compose) lint=("${compose_files[@]}" "${other_yaml[@]}"); schema=("${compose_files[@]}") ;;
  all) lint=("${k8s_files[@]}" "${compose_files[@]}" "${other_yaml[@]}")
       schema=("${k8s_files[@]}" "${compose_files[@]}") ;;
esac

missing() { echo "validate: $1" >&2; exit 77; }
command -v yamllint >/dev/null || missing "yamllint is not installed (apt-get install yamllint)"
command -v node >/dev/null || missing "node is not installed (apt-get install nodejs npm)"
if ((install)); then
  (cd "$here/tools" && npm ci --no-audit --no-fund --loglevel=error)
fi
[[ -d "$here/tools/node_modules/kubernetes-models" ]] \
  || missing "schema packages missing: run deploy/validate.sh --install (or: cd deploy/tools && npm ci)"

echo "== yamllint (${#lint[@]} files)"
yamllint -c "$here/.yamllint" -f parsable "${lint[@]}"
echo "ok   yamllint"

echo "== schema"
node "$here/tools/validate.mjs" "${schema[@]}"

if [[ "$what" != k8s ]]; then
  if command -v promtool >/dev/null; then
    echo "== promtool"
    promtool check config --syntax-only "$here/compose/prometheus/prometheus.yml"
  else
    echo "skip promtool: not installed (apt-get install prometheus)"
  fi
fi
echo "validate: all checks passed ($what)"
