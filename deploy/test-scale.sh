#!/usr/bin/env bash
# Horizontal scale and faults, measured with host binaries on loopback:
#   deploy/test-scale.sh [BUILD_DIR] [--requests N] [--concurrency C] [--rounds R] [--json FILE]
#                        [--nginx [--latency-requests L]]
# BUILD_DIR (default build/release) holds server/r3pm-server and client/r3pm-client.
#
# 1. throughput: 1 and then 3 r3pm-server processes (--workers 1 each), the
#    client's closed-loop load (`r3pm-client load`, round_robin over an ipv4:
#    target) at fixed concurrency C for N requests, R rounds alternating 1 and 3
#    (the medians count: other jobs on a shared machine make single runs noisy);
#    speedup 3 vs 1, the ideal on this machine (min(3, cores)), server CPU per request.
# 2. kill -9 one of 3 replicas once a third of the requests are done, with the
#    client's retry policy (--retries 3, UNAVAILABLE) and without it.
# 3. SIGTERM one of 3 under load (rolling update): its in-flight requests finish,
#    it exits 0, new requests go to the other two; with and without retries.
# Prints a table; exits 1 when a run with retries lost a request, a drained
# replica did not exit 0 or a server could not start.
# --nginx runs these instead, with an nginx of its own (NGINX=path, default
# nginx on PATH) from deploy/nginx/r3pm-grpc.conf, loopback ports substituted
# (deploy/nginx/loopback-conf.py), in front of 3 replicas:
# 4. share: one pick_first client connection (N requests, concurrency C) through
#    nginx, and the same client straight to the 3 addresses; each replica's
#    part from its r3pm_requests_total{method="Register"} before and after.
# 5. added latency: concurrency 1, L requests (default 40), straight to one
#    replica and through an nginx whose upstream is only that replica,
#    alternating, R rounds; p50/p99 medians and their difference, for the
#    usual registration and a light one (--coarse none --refine none).
# 6. kill -9 and SIGTERM of one of 3 under load through nginx, with and
#    without --retries 3; calls nginx moved itself, from its access log.
# Exits 1 when a replica's part through nginx is off an even third by more than
# 10 % of it, a run with retries lost a request or a drained replica did not exit 0.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/release
requests=60
concurrency=6
rounds=3
json_out=""
nginx=0
latency_requests=40
while (($#)); do
  case "$1" in
    --requests) requests=$2; shift ;;
    --concurrency) concurrency=$2; shift ;;
    --rounds) rounds=$2; shift ;;
    --json) json_out=$2; shift ;;
    --nginx) nginx=1 ;;
    --latency-requests) latency_requests=$2; shift ;;
    -h|--help) sed -n '2,31p' "$0"; exit 0 ;;
    -*) echo "test-scale: unknown option '$1'" >&2; exit 2 ;;
    *) build=$1 ;;
  esac
  shift
done
server_bin=$build/server/r3pm-server
client_bin=$build/client/r3pm-client
for b in "$server_bin" "$client_bin"; do
  [[ -x $b ]] || { echo "test-scale: $b not found: build it (ninja -C $build r3pm-server r3pm-client)" >&2; exit 2; }
done
nginx_bin=${NGINX:-$(command -v nginx || echo /usr/sbin/nginx)}
if ((nginx)) && [[ ! -x $nginx_bin ]]; then
  echo "test-scale: --nginx needs nginx (apt-get install nginx-light, or NGINX=/path/to/nginx)" >&2
  exit 2
fi
scan=models/samples/angle_bracket_scan.ply
work=$(mktemp -d /tmp/r3pm-scale.XXXXXX)
results=$work/results.jsonl
declare -a pids=() gports=() mports=() nginx_pids=()

t0=$(date +%s%N)
log() { printf '[%6.1fs] %s\n' "$(($(date +%s%N) - t0))e-9" "$*"; }
die() { echo "test-scale: FAIL: $*" >&2; exit 1; }
stop_servers() {
  local pid
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  pids=() gports=() mports=()
}
stop_nginx() {  # graceful stop (QUIT) of every nginx this script started
  local pid
  for pid in "${nginx_pids[@]}"; do kill -QUIT "$pid" 2>/dev/null || true; done
  for pid in "${nginx_pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  nginx_pids=()
}
trap 'stop_nginx; stop_servers; rm -rf "$work"' EXIT
free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
cpu_s() {  # CPU seconds (user + system) a process has used so far
  awk -v hz="$(getconf CLK_TCK)" '{sub(/^.*\) /, ""); print ($12 + $13) / hz}' "/proc/$1/stat"
}
proc_stat() {  # busy and total jiffies of the whole machine
  awk '/^cpu / {t = 0; for (i = 2; i <= NF; i++) t += $i; print t - $5 - $6, t}' /proc/stat
}
metric_sum() {  # METRICS_PORT AWK_FILTER: sum of matching r3pm_requests_total / gauge samples
  curl -sf --max-time 2 "http://127.0.0.1:$1/metrics" | awk "$2 {s += \$NF} END {print s + 0}"
}
completed_total() {
  local n=0 i v
  for i in "${!mports[@]}"; do
    v=$(metric_sum "${mports[$i]}" '/^r3pm_requests_total\{/' 2>/dev/null || echo 0)
    n=$((n + ${v%.*}))
  done
  echo "$n"
}

start_servers() {  # COUNT: start and wait until every one is SERVING
  local count=$1 i
  for ((i = 0; i < count; i++)); do
    local g m
    g=$(free_port)
    m=$(free_port)
    # --max-inflight well above C: the test measures capacity, not admission control.
    "$server_bin" --address "127.0.0.1:$g" --metrics-address "127.0.0.1:$m" --workers 1 \
      --max-inflight 64 --shutdown-grace 20 --log-format json >"$work/server-$run-$i.log" 2>&1 &
    pids+=($!)
    gports+=("$g")
    mports+=("$m")
  done
  for ((i = 0; i < count; i++)); do
    "$client_bin" --server "127.0.0.1:${gports[$i]}" health --wait 60 >/dev/null \
      || die "server $i did not become SERVING (log: $(tail -3 "$work/server-$run-$i.log"))"
  done
}
target() {
  local t="" g
  for g in "${gports[@]}"; do t+="${t:+,}127.0.0.1:$g"; done
  echo "ipv4:$t"
}
run_load() {  # OUT RETRIES REQUESTS [SERVER LB [LOAD_OPTION...]]: closed-loop load
  # Default: round_robin over every running server; concurrency C unless
  # load_concurrency is set. Exit 1 only means some calls failed (they are
  # counted in the JSON); no JSON at all is a failure of the client itself.
  local out=$1 retries=$2 n=$3 server=${4:-$(target)} lb=${5:-round_robin}
  shift $(($# < 5 ? $# : 5))
  /usr/bin/time -f "%U %S" -o "$out.time" "$client_bin" --server "$server" --lb "$lb" --retries "$retries" \
    load --cad angle_bracket "$scan" --requests "$n" --concurrency "${load_concurrency:-$concurrency}" \
    --timeout 60 --json "$@" >"$out" || true
  /usr/bin/python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$out" 2>/dev/null \
    || die "r3pm-client load gave no report ($out)"
}
record() {  # NAME LOAD_JSON [key=value...]: one result line
  local name=$1 file=$2
  shift 2
  /usr/bin/python3 - "$name" "$file" "$@" >>"$results" <<'EOF'
import json, sys
name, path, *extra = sys.argv[1:]
d = json.load(open(path))
r = {"run": name, "sent": d["requests"], "succeeded": d["succeeded"], "failed": d["failed"],
     "errors": d["errors"], "throughput_rps": round(d["throughput_rps"], 3),
     "p50_ms": d["latency_ms"]["p50"], "p99_ms": d["latency_ms"]["p99"], "mean_ms": d["latency_ms"]["mean"],
     "duration_s": round(d["duration_s"], 2)}
for kv in extra:
    k, v = kv.split("=", 1)
    try:
        v = json.loads(v)
    except ValueError:
        pass
    r[k] = v
print(json.dumps(r))
EOF
}

# ---- nginx (--nginx) ----
start_nginx() {  # NAME LISTEN_PORT UPSTREAM_PORT...: an nginx of this script's own, in $work/nginx-NAME
  local name=$1 port=$2 p i
  shift 2
  local dir=$work/nginx-$name status
  local -a ups=()
  mkdir -p "$dir"
  status=$(free_port)
  for p in "$@"; do ups+=(--upstream "127.0.0.1:$p"); done
  /usr/bin/python3 deploy/nginx/loopback-conf.py --prefix "$dir" --listen "$port" --status-port "$status" \
    "${ups[@]}" >"$dir/nginx.conf"
  "$nginx_bin" -p "$dir/" -c "$dir/nginx.conf" -e "$dir/error.log" -g 'daemon off;' >"$dir/stdout.log" 2>&1 &
  nginx_pids+=($!)
  for ((i = 0; i < 50; i++)); do
    curl -sf --max-time 1 "http://127.0.0.1:$status/healthz" >/dev/null && return 0
    kill -0 "${nginx_pids[-1]}" 2>/dev/null || break
    sleep 0.1
  done
  die "nginx $name did not start ($(tail -3 "$dir/error.log" "$dir/stdout.log" 2>/dev/null))"
}
nginx_log_summary() {  # ACCESS_LOG: JSON of what nginx did with the Register calls
  /usr/bin/python3 - "$1" <<'EOF'
import collections, json, sys
calls = moved = own = 0
by_replica = collections.Counter()
for line in open(sys.argv[1]):
    d = json.loads(line)
    if d["method"] != "/r3pm.v1.Registration/Register":
        continue
    calls += 1
    tried = [a.strip() for a in d["upstream_addr"].split(",") if a.strip()]
    moved += len(tried) > 1  # nginx took the call to another replica itself
    # nginx's own UNAVAILABLE: no replica took the call, or the replica died with it
    own += d["status"] == 204 and d["grpc_status"] == "14"
    if d["status"] == 200 and tried:
        by_replica[tried[-1]] += 1
print(json.dumps({"calls": calls, "moved_by_nginx": moved, "nginx_unavailable": own,
                  "answered_by": dict(sorted(by_replica.items()))}))
EOF
}
replica_counts() {  # Register calls each running replica has finished so far
  local m
  local -a n=()
  for m in "${mports[@]}"; do n+=("$(metric_sum "$m" '/^r3pm_requests_total\{.*method="Register"/')"); done
  echo "${n[@]}"
}
share_run() {  # NAME OUT SERVER: N requests from one pick_first client; each replica's part
  local before after
  before=$(replica_counts)
  run_load "$2" 0 "$requests" "$3" pick_first
  after=$(replica_counts)
  record "$1" "$2" replicas=3 share=1 served="$(awk -v a="$before" -v b="$after" 'BEGIN {
    n = split(a, x, " "); split(b, y, " "); s = "["
    for (i = 1; i <= n; i++) s = s (i > 1 ? "," : "") (y[i] - x[i])
    print s "]" }')"
  log "$(tail -1 "$results")"
}

# ---- faults: one of 3 replicas killed or drained under load (2., 3. and 6.) ----
fault_run() {  # NAME RETRIES SIGNAL [nginx]: straight to the replicas, or through an nginx
  local name=$1 retries=$2 signal=$3 via=${4:-direct}
  run=$(echo "$name" | tr -c 'a-z0-9' '-')
  start_servers 3
  local -a via_args=()
  if [[ $via == nginx ]]; then
    local nport
    nport=$(free_port)
    start_nginx "$run" "$nport" "${gports[@]}"
    via_args=("127.0.0.1:$nport" pick_first)  # one client connection, nginx balances
  fi
  run_load "$work/$run.json" "$retries" "$requests" "${via_args[@]}" &
  local load_pid=$! i
  # Act once a third of the requests have finished, so that work is in flight everywhere.
  for ((i = 0; i < 600; i++)); do
    (($(completed_total) >= requests / 3)) && break
    kill -0 "$load_pid" 2>/dev/null || break
    sleep 0.1
  done
  local victim=1
  local inflight others_before t_sig
  # ... and the victim has a request of its own in progress (up to 5 s more).
  for ((i = 0; i < 50; i++)); do
    inflight=$(metric_sum "${mports[$victim]}" '/^r3pm_inflight_requests/')
    ((${inflight%.*} >= 1)) && break
    sleep 0.1
  done
  others_before=$(($(metric_sum "${mports[0]}" '/^r3pm_requests_total\{/') + $(metric_sum "${mports[2]}" '/^r3pm_requests_total\{/')))
  t_sig=$(date +%s.%N)
  kill "-$signal" "${pids[$victim]}"
  local code=0
  { wait "${pids[$victim]}"; } 2>/dev/null || code=$?  # quiet: bash reports "Killed" otherwise
  local exit_s
  exit_s=$(awk -v a="$t_sig" -v b="$(date +%s.%N)" 'BEGIN {printf "%.2f", b - a}')
  wait "$load_pid" || die "$name: the load client failed"  # run_load itself checks the report
  local others_after
  others_after=$(($(metric_sum "${mports[0]}" '/^r3pm_requests_total\{/') + $(metric_sum "${mports[2]}" '/^r3pm_requests_total\{/')))
  # The victim's own request log: what finished after the signal, and how.
  local after
  after=$(/usr/bin/python3 - "$work/server-$run-$victim.log" <<'EOF'
import json, sys, collections
sig_ts, done = None, collections.Counter()
for line in open(sys.argv[1]):
    try:
        d = json.loads(line)
    except ValueError:
        continue
    if d.get("msg") == "received SIGTERM":
        sig_ts = d["ts"]
    elif sig_ts is not None and d.get("logger") == "request":
        done[d["status"]] += 1
print(json.dumps(dict(done)))
EOF
)
  local -a nginx_fields=()
  if [[ $via == nginx ]]; then
    stop_nginx
    nginx_fields=(via='"nginx"' nginx="$(nginx_log_summary "$work/nginx-$run/access.log")")
  fi
  record "$name" "$work/$run.json" replicas=3 retries="$retries" signal="\"$signal\"" \
    victim_inflight_at_signal="${inflight%.*}" victim_exit_code="$code" victim_exit_s="$exit_s" \
    victim_finished_after_signal="$after" others_served_after_signal=$((others_after - others_before)) \
    "${nginx_fields[@]}"
  log "$(tail -1 "$results")"
  unset 'pids[1]'
  stop_servers
}

cores=$(nproc)
loadavg=$(cut -d' ' -f1-3 /proc/loadavg)
log "build $build, $cores cores, load average $loadavg, N=$requests requests, C=$concurrency"

if ((nginx)); then
  log "nginx: $("$nginx_bin" -v 2>&1 | sed 's/^nginx version: //'), config deploy/nginx/r3pm-grpc.conf"
  # ---- 4. each replica's part of one client connection ----
  run=nginx-share
  start_servers 3
  run_load "$work/warm-share.json" 0 6  # first requests per process build caches
  nginx3=$(free_port)
  nginx1=$(free_port)
  start_nginx three "$nginx3" "${gports[@]}"
  start_nginx one "$nginx1" "${gports[0]}"
  share_run "share: pick_first through nginx" "$work/share-nginx.json" "127.0.0.1:$nginx3"
  share_run "share: pick_first, 3 addresses" "$work/share-direct.json" "$(target)"

  # ---- 5. latency nginx adds: concurrency 1 on replica 0, the others idle ----
  load_concurrency=1 run_load "$work/warm-one.json" 0 4 "127.0.0.1:$nginx1" pick_first
  for ((round = 1; round <= rounds; round++)); do
    # Alternate the order, so that a drift of the machine's load meets both.
    order=(direct nginx)
    ((round % 2)) || order=(nginx direct)
    for kind in full light; do
      opts=()
      [[ $kind == light ]] && opts=(--coarse none --refine none)
      for via in "${order[@]}"; do
        server=127.0.0.1:${gports[0]}
        [[ $via == nginx ]] && server=127.0.0.1:$nginx1
        out=$work/latency-$kind-$via-$round.json
        load_concurrency=1 run_load "$out" 0 "$latency_requests" "$server" pick_first "${opts[@]}"
        record "latency $kind, $via (round $round)" "$out" latency="\"$kind\"" via="\"$via\"" round="$round"
        log "$(tail -1 "$results")"
      done
    done
  done
  stop_nginx
  stop_servers

  # ---- 6. faults on 3 replicas behind nginx ----
  fault_run "nginx: kill -9 one of 3, retries 3" 3 KILL nginx
  fault_run "nginx: kill -9 one of 3, no retries" 0 KILL nginx
  fault_run "nginx: SIGTERM one of 3, retries 3" 3 TERM nginx
  fault_run "nginx: SIGTERM one of 3, no retries" 0 TERM nginx

  # ---- summary ----
  /usr/bin/python3 - "$results" "$cores" "$loadavg" "$requests" "$concurrency" "$latency_requests" \
    "$rounds" "${json_out:-}" <<'EOF'
import json, statistics, sys
path, cores, loadavg, n, c, lat_n, rounds, out = sys.argv[1:]
rows = [json.loads(l) for l in open(path)]
bad = []
print()
print(f"R3PM behind nginx: {n} requests per run, concurrency {c}, {cores} cores, load average at start {loadavg}")
print(f"{'run':36} {'sent':>5} {'ok':>5} {'fail':>5} {'req/s':>7} {'p50 ms':>8} {'p99 ms':>8}  notes")
share = {}
for r in rows:
    if "latency" in r:
        continue
    notes = []
    if r.get("share"):
        total = sum(r["served"]) or 1
        parts = [s / total for s in r["served"]]
        share[r["run"]] = {"served": r["served"], "part": [round(p, 4) for p in parts]}
        notes.append("replicas served " + " / ".join(map(str, r["served"])) + " ("
                     + " / ".join(f"{p:.0%}" for p in parts) + ")")
        if "nginx" in r["run"] and any(abs(p - 1 / 3) > 0.1 / 3 for p in parts):
            bad.append(f"{r['run']}: a replica's part is off an even third by more than 10 % of it")
        if r["failed"]:
            bad.append(f"{r['run']}: {r['failed']} failed")
    if r["errors"]:
        notes.append("errors " + ",".join(f"{k}:{v}" for k, v in r["errors"].items()))
    if "signal" in r:
        notes.append(f"victim: {r['victim_inflight_at_signal']} in flight, exit {r['victim_exit_code']} "
                     f"after {r['victim_exit_s']} s")
        if r["signal"] == "TERM":
            notes.append(f"finished after SIGTERM {r['victim_finished_after_signal'] or '{}'}")
        notes.append(f"others served {r['others_served_after_signal']} after")
        g = r.get("nginx", {})
        notes.append(f"nginx moved {g.get('moved_by_nginx', 0)} to another replica itself, "
                     f"answered {g.get('nginx_unavailable', 0)} with its own UNAVAILABLE")
        if r["retries"] == 3 and r["failed"]:
            bad.append(f"{r['run']}: {r['failed']} lost with retries")
        if r["signal"] == "TERM" and r["victim_exit_code"] != 0:
            bad.append(f"{r['run']}: drained replica exit code {r['victim_exit_code']}")
    print(f"{r['run']:36} {r['sent']:5} {r['succeeded']:5} {r['failed']:5} {r['throughput_rps']:7.2f} "
          f"{r['p50_ms']:8.0f} {r['p99_ms']:8.0f}  {'; '.join(notes)}")

print()
print(f"latency nginx adds: concurrency 1, {lat_n} requests per run, medians of {rounds} alternating rounds, "
      "straight to one replica vs through nginx to an upstream of only that replica; "
      "light: --coarse none --refine none")
print(f"{'registration':28} {'p50 ms':>8} {'p99 ms':>8} {'mean ms':>8}   p50 per round")
latency = {}
for kind, label in (("full", "usual"), ("light", "light")):
    m = {}
    for via in ("direct", "nginx"):
        rs = [r for r in rows if r.get("latency") == kind and r["via"] == via]
        bad += [f"{r['run']}: {r['failed']} failed" for r in rs if r["failed"]]
        m[via] = {k: round(statistics.median(r[k] for r in rs), 3) for k in ("p50_ms", "p99_ms", "mean_ms")}
        m[via]["p50_per_round"] = [round(r["p50_ms"], 2) for r in rs]
        print(f"{label + ', ' + via:28} {m[via]['p50_ms']:8.2f} {m[via]['p99_ms']:8.2f} {m[via]['mean_ms']:8.2f}   "
              + " ".join(f"{v:.2f}" for v in m[via]["p50_per_round"]))
    d = {k: round(m["nginx"][k] - m["direct"][k], 3) for k in ("p50_ms", "p99_ms", "mean_ms")}
    m["added_by_nginx_ms"] = d
    print(f"{label + ', added by nginx':28} {d['p50_ms']:+8.2f} {d['p99_ms']:+8.2f} {d['mean_ms']:+8.2f}")
    latency[kind] = m
summary = {"cores": int(cores), "loadavg_at_start": loadavg, "requests": int(n), "concurrency": int(c),
           "latency_requests": int(lat_n), "rounds": int(rounds), "share": share, "latency": latency, "runs": rows}
if out:
    json.dump(summary, open(out, "w"), indent=2)
    print(f"JSON: {out}")
if bad:
    print("FAIL: " + "; ".join(bad))
    sys.exit(1)
print("PASS: nginx spread one client connection evenly (each replica within 10 % of a third); "
      "no request lost with retries; the drained replica exited 0")
EOF
  exit 0
fi

# ---- 1. throughput, 1 vs 3 replicas ----
for ((round = 1; round <= rounds; round++)); do
for n in 1 3; do
  run=scale$n-$round
  start_servers "$n"
  run_load "$work/warm$n.json" 0 $((2 * n))  # first requests per process build caches
  declare -a before=()
  for pid in "${pids[@]}"; do before+=("$(cpu_s "$pid")"); done
  read -r busy0 total0 < <(proc_stat)
  run_load "$work/load$n.json" 0 "$requests"
  read -r busy1 total1 < <(proc_stat)
  cpu=0
  for i in "${!pids[@]}"; do cpu=$(awk -v a="$cpu" -v b="$(cpu_s "${pids[$i]}")" -v c="${before[$i]}" 'BEGIN {print a + b - c}'); done
  read -r cu cs < <(tail -1 "$work/load$n.json.time")
  client_cpu=$(awk -v a="$cu" -v b="$cs" 'BEGIN {print a + b}')
  # Cores the rest of the machine (other jobs) kept busy meanwhile: all busy
  # time minus the servers' and the client's own.
  others=$(awk -v b=$((busy1 - busy0)) -v t=$((total1 - total0)) -v n="$cores" -v s="$cpu" -v c="$client_cpu" \
    -v hz="$(getconf CLK_TCK)" 'BEGIN {w = t / n / hz; printf "%.2f", (b / hz - s - c) / w}')
  record "throughput, $n replica$([[ $n == 1 ]] || echo s) (round $round)" "$work/load$n.json" replicas="$n" \
    round="$round" server_cpu_s="$cpu" client_cpu_s="$client_cpu" other_jobs_cores="$others"
  log "$(tail -1 "$results")"
  stop_servers
done
done

# ---- 2./3. faults on 3 replicas ----
fault_run "kill -9 one of 3, retries 3" 3 KILL
fault_run "kill -9 one of 3, no retries" 0 KILL
fault_run "SIGTERM one of 3, retries 3" 3 TERM
fault_run "SIGTERM one of 3, no retries" 0 TERM

# ---- summary ----
/usr/bin/python3 - "$results" "$cores" "$loadavg" "$requests" "$concurrency" "${json_out:-}" <<'EOF'
import json, statistics, sys
path, cores, loadavg, n, c, out = sys.argv[1:]
rows = [json.loads(l) for l in open(path)]
cores = int(cores)
rps = {k: [r["throughput_rps"] for r in rows if r.get("round") and r["replicas"] == k] for k in (1, 3)}
med = {k: statistics.median(v) for k, v in rps.items()}
cpu = {k: statistics.median(r["server_cpu_s"] / r["succeeded"] * 1000 for r in rows
                            if r.get("round") and r["replicas"] == k and r["succeeded"]) for k in (1, 3)}
speedup = med[3] / med[1] if med[1] else 0
ideal = min(3, cores)
others = {k: statistics.median(r["other_jobs_cores"] for r in rows if r.get("round") and r["replicas"] == k)
          for k in (1, 3)}
got = {k: statistics.median(r["server_cpu_s"] / r["duration_s"] for r in rows if r.get("round") and r["replicas"] == k)
       for k in (1, 3)}
print()
print(f"R3PM scale test: {n} requests per run, concurrency {c}, {cores} cores, load average at start {loadavg}")
print(f"{'run':32} {'sent':>5} {'ok':>5} {'fail':>5} {'req/s':>7} {'p50 ms':>8} {'p99 ms':>8}  notes")
for r in rows:
    notes = []
    if "server_cpu_s" in r and r["succeeded"]:
        notes.append(f"server CPU {r['server_cpu_s'] / r['succeeded'] * 1000:.0f} ms/request, "
                     f"{r['server_cpu_s'] / r['duration_s']:.2f} cores; other jobs {r['other_jobs_cores']:.2f} cores")
    if r["errors"]:
        notes.append("errors " + ",".join(f"{k}:{v}" for k, v in r["errors"].items()))
    if "signal" in r:
        notes.append(f"victim: {r['victim_inflight_at_signal']} in flight, exit {r['victim_exit_code']} "
                     f"after {r['victim_exit_s']} s")
        if r["signal"] == "TERM":
            notes.append(f"finished after SIGTERM {r['victim_finished_after_signal'] or '{}'}")
        notes.append(f"others served {r['others_served_after_signal']} after")
    print(f"{r['run']:32} {r['sent']:5} {r['succeeded']:5} {r['failed']:5} {r['throughput_rps']:7.2f} "
          f"{r['p50_ms']:8.0f} {r['p99_ms']:8.0f}  {'; '.join(notes)}")
print()
print(f"throughput, median of {len(rps[1])} rounds: 1 replica {med[1]:.2f} req/s "
      f"({min(rps[1]):.2f}..{max(rps[1]):.2f}), 3 replicas {med[3]:.2f} req/s ({min(rps[3]):.2f}..{max(rps[3]):.2f}); "
      f"server CPU {cpu[1]:.0f} vs {cpu[3]:.0f} ms/request")
# Per core: requests per second of server CPU. Equal for 1 and 3 replicas means
# spreading the load costs nothing per request; throughput is then bound by the
# cores the servers get (other jobs kept about this many busy meanwhile).
print(f"per-core efficiency: {1000 / cpu[1]:.1f} vs {1000 / cpu[3]:.1f} req/s per busy server core "
      f"({cpu[1] / cpu[3]:.0%}); the servers got {got[1]:.2f} / {got[3]:.2f} cores, "
      f"other jobs kept {others[1]:.2f} / {others[3]:.2f} of {cores} cores busy")
print(f"speedup 3 vs 1 replicas: {speedup:.2f}x; ideal on {cores} cores: {ideal}x "
      f"(3 single-worker servers cannot use more cores than exist); scaling efficiency {speedup / ideal:.0%}; "
      f"per replica {speedup / 3:.0%}")
summary = {"cores": cores, "loadavg_at_start": loadavg, "requests": int(n), "concurrency": int(c),
           "throughput_median_rps": {"1": med[1], "3": med[3]},
           "server_cpu_ms_per_request_median": {"1": round(cpu[1], 1), "3": round(cpu[3], 1)},
           "per_core_efficiency_3_vs_1": round(cpu[1] / cpu[3], 3),
           "other_jobs_cores_median": {"1": others[1], "3": others[3]},
           "server_cores_median": {"1": round(got[1], 3), "3": round(got[3], 3)},
           "speedup_3_vs_1": round(speedup, 3), "ideal_speedup_here": ideal,
           "scaling_efficiency": round(speedup / ideal, 3), "runs": rows}
if out:
    json.dump(summary, open(out, "w"), indent=2)
    print(f"JSON: {out}")
bad = [r["run"] for r in rows if (r.get("retries") == 3 or "signal" not in r) and r["failed"]]
bad += [r["run"] + " (drained replica exit code)" for r in rows if r.get("signal") == "TERM" and r["victim_exit_code"] != 0]
if bad:
    print("FAIL: " + "; ".join(bad))
    sys.exit(1)
print("PASS: no request lost with retries; the drained replica exited 0")
EOF
