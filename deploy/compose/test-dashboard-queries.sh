#!/usr/bin/env bash
# Every query of the Grafana dashboard, run against a real Prometheus scraping
# real servers (host binaries, loopback; no containers, no network):
#   deploy/compose/test-dashboard-queries.sh [BUILD_DIR] [--prometheus PATH]
# Starts two r3pm-server processes and a Prometheus (Debian's `prometheus`
# package, or a binary given by path) scraping them every second, sends
# registrations (one to an unknown part, for the error panels) and a stream,
# then evaluates each panel's PromQL (template variables set to "all",
# $__rate_interval = 1m) and each variable's label_values(), and fails when a
# query is rejected or returns no series. Also runs promtool on the compose
# stack's prometheus.yml. Exit 77 when no Prometheus binary is found.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=build/release
prometheus=$(command -v prometheus || true)
while (($#)); do
  case "$1" in
    --prometheus) prometheus=$2; shift ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    -*) echo "dashboard-queries: unknown option '$1'" >&2; exit 2 ;;
    *) build=$1 ;;
  esac
  shift
done
if [[ -z $prometheus || ! -x $prometheus ]]; then
  echo "dashboard-queries: no prometheus binary: apt-get install prometheus, or without installing it:" >&2
  echo "  apt-get download prometheus && dpkg-deb -x prometheus_*.deb /tmp/prom; pass --prometheus /tmp/prom/usr/bin/prometheus" >&2
  exit 77
fi
promtool=$(dirname "$prometheus")/promtool
server_bin=$build/server/r3pm-server
client_bin=$build/client/r3pm-client
for b in "$server_bin" "$client_bin"; do
  [[ -x $b ]] || { echo "dashboard-queries: $b not found (ninja -C $build r3pm-server r3pm-client)" >&2; exit 2; }
done
work=$(mktemp -d /tmp/r3pm-dash.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
die() { echo "dashboard-queries: FAIL: $*" >&2; exit 1; }
port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

if [[ -x $promtool ]]; then
  "$promtool" check config --syntax-only deploy/compose/prometheus/prometheus.yml || die "promtool rejects prometheus.yml"
fi

targets=()
gports=()
for i in 1 2; do
  g=$(port)
  m=$(port)
  "$server_bin" --address "127.0.0.1:$g" --metrics-address "127.0.0.1:$m" --workers 1 >"$work/server$i.log" 2>&1 &
  pids+=($!)
  gports+=("$g")
  targets+=("127.0.0.1:$m")
done
pport=$(port)
# The compose file's r3pm job, with loopback targets (instance = host:port here).
cat >"$work/prometheus.yml" <<EOF
global: {scrape_interval: 1s, evaluation_interval: 1s}
scrape_configs:
  - job_name: r3pm
    static_configs: [{targets: [${targets[0]}, ${targets[1]}]}]
EOF
"$prometheus" --config.file="$work/prometheus.yml" --storage.tsdb.path="$work/tsdb" \
  --web.listen-address="127.0.0.1:$pport" >"$work/prometheus.log" 2>&1 &
pids+=($!)

for g in "${gports[@]}"; do
  "$client_bin" --server "127.0.0.1:$g" health --wait 60 >/dev/null || die "server on $g not SERVING"
done
scan=models/samples/angle_bracket_scan.ply
target="ipv4:127.0.0.1:${gports[0]},127.0.0.1:${gports[1]}"
traffic() {
  "$client_bin" --server "$target" load --cad angle_bracket "$scan" --requests "$1" --concurrency 2 >/dev/null \
    || die "load failed"
  "$client_bin" --server "127.0.0.1:${gports[0]}" stream --cad flange "$scan" "$scan" >/dev/null || die "stream failed"
  if "$client_bin" --server "127.0.0.1:${gports[1]}" register --cad no_such_part "$scan" >/dev/null 2>&1; then
    die "an unknown cad_id was accepted"
  fi
}
# A series is created by its first request; rate() needs two samples of it, so
# every label set first appears, is scraped a few times, then grows.
traffic 2
sleep 3
traffic 8
sleep 3

/usr/bin/python3 - "deploy/compose/grafana/dashboards/r3pm.json" "$pport" <<'EOF'
import json, sys, time, urllib.parse, urllib.request
path, port = sys.argv[1], sys.argv[2]
base = f"http://127.0.0.1:{port}"
dash = json.load(open(path))

def get(url):
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.load(r)

# Prometheus answers once it has loaded; its targets must be up.
for _ in range(100):
    try:
        if all(t["health"] == "up" for t in get(base + "/api/v1/targets")["data"]["activeTargets"]):
            break
    except OSError:
        pass
    time.sleep(0.2)
subst = {"$instance": ".*", "$method": ".*", "$cad_id": ".*", "$__rate_interval": "1m"}
failures, rows = [], []
def panels(items):
    for p in items:
        yield p
        yield from panels(p.get("panels", []))
for p in panels(dash["panels"]):
    for t in p.get("targets", []):
        expr = t["expr"]
        for k, v in subst.items():
            expr = expr.replace(k, v)
        try:
            d = get(base + "/api/v1/query?" + urllib.parse.urlencode({"query": expr}))
        except urllib.error.HTTPError as e:
            d = json.load(e)
        result = d.get("data", {}).get("result", []) if d.get("status") == "success" else None
        n = -1 if result is None else len(result)
        # NaN everywhere: the query is valid but the panel would be empty.
        values = [r["value"][1] for r in result or []]
        rows.append((f"{p['title']} [{t['refId']}] = {', '.join(v[:8] for v in values[:3])}", n))
        if n <= 0 or all(v == "NaN" for v in values):
            failures.append(f"{p['title']} [{t['refId']}]: {d.get('error', 'no series or only NaN')}: {expr}")
for v in dash["templating"]["list"]:
    q = v["query"]["query"]
    metric, label = q[len("label_values("):-1].split(",")
    d = get(base + f"/api/v1/label/{label.strip()}/values?" + urllib.parse.urlencode({"match[]": metric.strip()}))
    rows.append((f"variable {v['name']}: {', '.join(d['data'])}", len(d["data"])))
    if not d["data"]:
        failures.append(f"variable {v['name']}: no values for {q}")
for name, n in rows:
    print(f"  {n:3d}  {name}")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures))
    sys.exit(1)
print(f"dashboard-queries: PASS: {len(rows)} queries, each returned series with values")
EOF
