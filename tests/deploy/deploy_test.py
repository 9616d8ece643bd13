#!/usr/bin/env python3
"""Offline consistency checks of the deployment files (deploy/), run by ctest.

  deploy_test.py SOURCE_DIR CASE

dashboard   every metric the Grafana dashboard queries is one the server exports
            (server/service_metrics.cpp), with labels it has; every exported
            family is shown; the data source uid is the provisioned one.
prometheus  the compose Prometheus scrapes exactly the compose replicas, on the
            metrics port they listen on.
manifests   Kubernetes manifests agree with each other and with the server:
            selectors, ports, probes, env names, grace periods, kustomization.
schema      deploy/validate.sh (yamllint + kubernetes-models + compose schema);
            exit 77 (skipped) when yamllint, node or the npm packages are missing.
nginx       deploy/nginx/r3pm-grpc.conf balances exactly the compose replicas on
            their gRPC port, listens where the compose nginx service publishes,
            lets a whole scan of the server's default size through, and the
            service mounts it read-only, waits for healthy replicas and has a
            writable tmpfs for its pid; `nginx -t` on a loopback copy when nginx
            is installed.
No network is used.
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

import yaml

SKIP = 77


def fail(message):
    print(f"FAIL: {message}")
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)


def read(src, path):
    with open(os.path.join(src, path), encoding="utf-8") as f:
        return f.read()


def exported_families(src):
    """{name: type} from the prometheus-cpp builders in service_metrics.cpp."""
    code = read(src, "server/service_metrics.cpp")
    found = re.findall(r'Build(Histogram|Counter|Gauge)\(\)\s*\.Name\("([a-z0-9_]+)"\)', code)
    check(found, "no metric families found in server/service_metrics.cpp")
    return {name: kind.lower() for kind, name in found}


def documented_labels(src):
    """{family: {label,...}} from the Metrics table of server/README.md."""
    labels = {}
    in_table = False
    for line in read(src, "server/README.md").splitlines():
        if line.startswith("## "):
            in_table = line.strip() == "## Metrics"
            continue
        m = re.match(r"\|\s*`(r3pm_[a-z0-9_]+)`\s*\|[^|]*\|([^|]*)\|", line)
        if in_table and m:
            # Label names are the backticked words; values after ':' are not.
            labels[m.group(1)] = set(re.findall(r"`([a-z_]+)`", m.group(2).split(":")[0]))
    check(labels, "no Metrics table in server/README.md")
    return labels


def series_family(series, families):
    """The family an exposed series name belongs to (histograms: _bucket/_sum/_count)."""
    if series in families:
        return series
    for suffix in ("_bucket", "_sum", "_count"):
        base = series[: -len(suffix)]
        if series.endswith(suffix) and families.get(base) == "histogram":
            return base
    return None


def dashboard_queries(dashboard):
    """(where, PromQL) of every panel target and templating query."""
    queries = []

    def panels(items):
        for p in items:
            yield p
            yield from panels(p.get("panels", []))

    for p in panels(dashboard.get("panels", [])):
        for t in p.get("targets", []):
            if t.get("expr"):
                queries.append((f"panel '{p.get('title')}' {t.get('refId')}", t["expr"], p, t))
    for v in dashboard.get("templating", {}).get("list", []):
        q = v.get("query")
        q = q.get("query") if isinstance(q, dict) else q
        if q:
            queries.append((f"variable '{v.get('name')}'", q, v, None))
    return queries


def labels_in(expr):
    """Label names an expression groups by or matches on."""
    names = set()
    for group in re.findall(r"\b(?:by|without|on|ignoring)\s*\(([^)]*)\)", expr):
        names.update(n.strip() for n in group.split(",") if n.strip())
    for matchers in re.findall(r"\{([^}]*)\}", expr):
        names.update(re.findall(r"([a-zA-Z_][a-zA-Z0-9_]*)\s*(?:=~|!~|!=|=)", matchers))
    # label_values(metric, label) in template variables
    names.update(re.findall(r"label_values\([^,]+,\s*([a-zA-Z_]+)\s*\)", expr))
    return names


def case_dashboard(src):
    families = exported_families(src)
    labels = documented_labels(src)
    check(set(labels) == set(families),
          f"server/README.md Metrics table {sorted(labels)} != exported families {sorted(families)}")
    path = "deploy/compose/grafana/dashboards/r3pm.json"
    dashboard = json.loads(read(src, path))
    datasources = yaml.safe_load(read(src, "deploy/compose/grafana/provisioning/datasources/prometheus.yaml"))
    uids = {d["uid"] for d in datasources["datasources"]}
    # Labels every Prometheus series has, and histograms' bucket bound.
    common = {"instance", "job"}
    shown = set()
    queries = dashboard_queries(dashboard)
    check(queries, f"{path}: no queries")
    for where, expr, obj, target in queries:
        ds = (target or {}).get("datasource") or obj.get("datasource")
        check(isinstance(ds, dict) and ds.get("uid") in uids,
              f"{where}: data source {ds} is not the provisioned one {sorted(uids)}")
        referenced = set(re.findall(r"\b(r3pm_[a-z0-9_]+)\b", expr))
        used = set()
        for series in referenced:
            family = series_family(series, families)
            check(family, f"{where}: '{series}' is not exported by the server "
                          f"(families: {', '.join(sorted(families))})")
            used.add(family)
        allowed = set(common)
        for family in used:
            allowed |= labels[family]
            if families[family] == "histogram":
                allowed.add("le")
        if not used:
            check(re.search(r'\bup\{job="r3pm"\}', expr), f"{where}: queries no r3pm metric: {expr}")
            continue
        unknown = labels_in(expr) - allowed
        check(not unknown, f"{where}: labels {sorted(unknown)} not on {sorted(used)} (have {sorted(allowed)})")
        check("histogram_quantile" not in expr or "_bucket" in expr,
              f"{where}: histogram_quantile without _bucket series")
        shown |= used
    missing = set(families) - shown
    check(not missing, f"{path}: exported families not shown on any panel: {sorted(missing)}")
    titles = " ".join(p.get("title", "").lower() for p in dashboard["panels"])
    for needed in ("request rate", "error rate", "p50", "p99", "stage", "in-flight", "fitness"):
        check(needed in titles, f"{path}: no panel about '{needed}'")
    print(f"ok: {len(queries)} queries use {len(shown)}/{len(families)} families, all exported")


def load_compose(src):
    return yaml.safe_load(read(src, "deploy/compose/compose.yaml"))


def compose_replicas(compose):
    """Services that run r3pm-server: image r3pm, no other entrypoint."""
    replicas = {}
    for name, svc in compose["services"].items():
        if "r3pm" in str(svc.get("image", "")) and "entrypoint" not in svc:
            replicas[name] = svc
    return replicas


def case_prometheus(src):
    compose = load_compose(src)
    replicas = compose_replicas(compose)
    check(len(replicas) >= 2, f"compose.yaml: expected several r3pm replicas, found {sorted(replicas)}")
    expected = set()
    for name, svc in replicas.items():
        env = svc.get("environment", {})
        address = env.get("R3PM_METRICS_ADDRESS", "")
        check(re.fullmatch(r"0\.0\.0\.0:\d+", address),
              f"compose.yaml: {name} must serve metrics on 0.0.0.0:<port>, has '{address}'")
        expected.add(f"{name}:{address.split(':')[1]}")
    prom = yaml.safe_load(read(src, "deploy/compose/prometheus/prometheus.yml"))
    jobs = {j["job_name"]: j for j in prom["scrape_configs"]}
    check("r3pm" in jobs, "prometheus.yml: no job 'r3pm'")
    targets = set()
    for sc in jobs["r3pm"].get("static_configs", []):
        targets.update(sc.get("targets", []))
    check(targets == expected, f"prometheus.yml targets {sorted(targets)} != compose replicas {sorted(expected)}")
    mounts = " ".join(compose["services"]["prometheus"].get("volumes", []))
    check("./prometheus/prometheus.yml:" in mounts, "compose.yaml: prometheus does not mount prometheus.yml")
    # Grafana finds the dashboard where the provider looks for it.
    provider = yaml.safe_load(read(src, "deploy/compose/grafana/provisioning/dashboards/r3pm.yaml"))
    path = provider["providers"][0]["options"]["path"]
    gmounts = compose["services"]["grafana"].get("volumes", [])
    check(any(v.startswith("./grafana/dashboards:" + path) for v in gmounts),
          f"compose.yaml: grafana does not mount ./grafana/dashboards at {path}")
    print(f"ok: Prometheus scrapes {sorted(targets)}")


def documented_env(src):
    return set(re.findall(r"`(R3PM_[A-Z_]+)`", read(src, "server/README.md")))


def case_manifests(src):
    k8s = os.path.join(src, "deploy/k8s")
    objects = {}
    files = sorted(f for f in os.listdir(k8s) if f.endswith(".yaml"))
    for f in files:
        for doc in yaml.safe_load_all(read(src, f"deploy/k8s/{f}")):
            if doc:
                objects[(doc["kind"], doc["metadata"]["name"] if "metadata" in doc else f)] = doc
    kustomization = yaml.safe_load(read(src, "deploy/k8s/kustomization.yaml"))
    resources = set(kustomization["resources"])
    check(resources == set(files) - {"kustomization.yaml"},
          f"kustomization.yaml resources {sorted(resources)} != manifests {sorted(set(files) - {'kustomization.yaml'})}")
    kinds = {k for k, _ in objects}
    for kind in ("Deployment", "Service", "HorizontalPodAutoscaler", "PodDisruptionBudget", "ConfigMap",
                 "ServiceMonitor"):
        check(kind in kinds, f"deploy/k8s: no {kind}")

    dep = objects[("Deployment", "r3pm")]
    pod = dep["spec"]["template"]
    pod_labels = pod["metadata"]["labels"]
    check(dep["spec"]["selector"]["matchLabels"].items() <= pod_labels.items(), "Deployment selector != pod labels")
    spec = pod["spec"]
    check(spec["securityContext"].get("runAsNonRoot") is True, "pod must set runAsNonRoot")
    (container,) = spec["containers"]
    csec = container["securityContext"]
    check(csec.get("readOnlyRootFilesystem") is True, "container must set readOnlyRootFilesystem")
    check(csec.get("allowPrivilegeEscalation") is False, "container must forbid privilege escalation")
    for key in ("requests", "limits"):
        check({"cpu", "memory"} <= set(container["resources"].get(key, {})), f"container resources.{key}")
    ports = {p["name"]: p["containerPort"] for p in container["ports"]}
    check({"grpc", "metrics"} <= set(ports), f"container ports {ports}")
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        check(probe in container, f"container has no {probe}")
        check(container[probe].get("grpc", {}).get("port") == ports["grpc"],
              f"{probe} is not a gRPC probe on the grpc port {ports['grpc']}")

    config = objects[("ConfigMap", "r3pm-config")]["data"]
    env_names = documented_env(src)
    unknown = set(config) - env_names
    check(not unknown, f"ConfigMap keys not documented in server/README.md: {sorted(unknown)}")
    check(config["R3PM_ADDRESS"].endswith(f":{ports['grpc']}"), "R3PM_ADDRESS port != container grpc port")
    check(config["R3PM_METRICS_ADDRESS"] == f"0.0.0.0:{ports['metrics']}",
          "R3PM_METRICS_ADDRESS must be 0.0.0.0:<metrics port> inside the pod")
    refs = [e["configMapRef"]["name"] for e in container.get("envFrom", []) if "configMapRef" in e]
    check("r3pm-config" in refs, "container does not read the r3pm-config ConfigMap")
    # Drain must end before the kubelet's SIGKILL.
    pre_stop = container.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command", [])
    pause = float(pre_stop[1]) if pre_stop[:1] == ["sleep"] else 0.0
    grace = float(config["R3PM_SHUTDOWN_GRACE"])
    check(spec["terminationGracePeriodSeconds"] > pause + grace,
          f"terminationGracePeriodSeconds {spec['terminationGracePeriodSeconds']} <= preStop {pause} + drain {grace}")
    live = container["livenessProbe"]
    check(live.get("periodSeconds", 10) * live.get("failureThreshold", 3) > grace,
          "liveness probe could kill a draining pod before R3PM_SHUTDOWN_GRACE")

    services = {n: o for (k, n), o in objects.items() if k == "Service"}
    headless = [s for s in services.values() if s["spec"].get("clusterIP") == "None"]
    cluster = [s for s in services.values() if s["spec"].get("clusterIP") != "None"]
    check(headless and cluster, "need a headless and a ClusterIP Service")
    for svc in services.values():
        check(svc["spec"]["selector"].items() <= pod_labels.items(), f"Service {svc['metadata']['name']} selects no pod")
        for p in svc["spec"]["ports"]:
            target = p["targetPort"]
            check(target in ports or target in ports.values(),
                  f"Service {svc['metadata']['name']} targets unknown port {target}")
    hpa = objects[("HorizontalPodAutoscaler", "r3pm")]["spec"]
    check(hpa["scaleTargetRef"]["kind"] == "Deployment" and hpa["scaleTargetRef"]["name"] == "r3pm",
          "HPA does not target the Deployment")
    check(hpa["minReplicas"] <= dep["spec"]["replicas"] <= hpa["maxReplicas"], "replicas outside the HPA's range")
    check(any(m.get("resource", {}).get("name") == "cpu" for m in hpa["metrics"]), "HPA does not scale on CPU")
    pdb = objects[("PodDisruptionBudget", "r3pm")]["spec"]
    check(pdb["selector"]["matchLabels"].items() <= pod_labels.items(), "PDB selects no pod")
    sm = objects[("ServiceMonitor", "r3pm")]["spec"]
    scraped = [s for s in services.values()
               if sm["selector"]["matchLabels"].items() <= s["metadata"]["labels"].items()]
    check(len(scraped) == 1, f"ServiceMonitor must select exactly one Service, selects {len(scraped)}")
    port_names = {p["name"] for p in scraped[0]["spec"]["ports"]}
    for ep in sm["endpoints"]:
        check(ep["port"] in port_names, f"ServiceMonitor port {ep['port']} not on Service {scraped[0]['metadata']['name']}")

    netpol = [o for (k, _), o in objects.items() if k == "NetworkPolicy"]
    for np in netpol:
        check(np["spec"]["podSelector"]["matchLabels"].items() <= pod_labels.items(), "NetworkPolicy selects no pod")
        allowed_ports = {p["port"] for rule in np["spec"]["ingress"] for p in rule.get("ports", [])}
        check(allowed_ports == set(ports.values()),
              f"NetworkPolicy opens {sorted(allowed_ports)}, the container listens on {sorted(ports.values())}")

    compose = load_compose(src)
    for name, svc in compose_replicas(compose).items():
        unknown = set(svc.get("environment", {})) - env_names
        check(not unknown, f"compose.yaml {name}: variables not in server/README.md: {sorted(unknown)}")
    print(f"ok: {len(objects)} Kubernetes objects consistent; compose variables documented")


def case_schema(src):
    script = os.path.join(src, "deploy/validate.sh")
    result = subprocess.run([script], cwd=src, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(result.stdout, end="")
    if result.returncode == SKIP:
        print("skipped: a tool is missing (see above)")
        sys.exit(SKIP)
    check(result.returncode == 0, f"deploy/validate.sh exited {result.returncode}")


def nginx_size(value):
    """Bytes of an nginx size ("64m", "512k", "0" = unlimited -> None)."""
    m = re.fullmatch(r"(\d+)([kKmMgG]?)", value)
    check(m, f"r3pm-grpc.conf: size '{value}' not understood")
    n = int(m.group(1)) * {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30}[m.group(2).lower()]
    return n or None


def nginx_blocks(conf, name):
    """Bodies of the blocks 'name ... { ... }' in conf (braces matched)."""
    bodies = []
    for m in re.finditer(rf"^\s*{name}\b[^{{;]*\{{", conf, flags=re.M):
        depth, i = 1, m.end()
        while depth and i < len(conf):
            depth += {"{": 1, "}": -1}.get(conf[i], 0)
            i += 1
        bodies.append(conf[m.end():i - 1])
    return bodies


def nginx_locations(server):
    """{location: body} of a server block."""
    return dict(re.findall(r"^\s*location\s+([^{]+?)\s*\{([^{}]*)\}", server, flags=re.M))


def case_nginx(src):
    path = "deploy/nginx/r3pm-grpc.conf"
    conf = read(src, path)
    conf_code = "\n".join(line.split("#", 1)[0] for line in conf.splitlines())  # without comments
    upstream = re.search(r"^\s*upstream\s+r3pm\s*\{([^}]*)\}", conf_code, flags=re.M)
    check(upstream, f"{path}: no 'upstream r3pm' block")
    servers = re.findall(r"^\s*server\s+(\S+?)(?:\s[^;]*)?;", upstream.group(1), flags=re.M)
    check(re.search(r"^\s*keepalive\s+\d+;", upstream.group(1), flags=re.M),
          f"{path}: upstream r3pm keeps no connections (keepalive)")
    compose = load_compose(src)
    replicas = compose_replicas(compose)
    expected = set()
    for name, svc in replicas.items():
        address = svc.get("environment", {}).get("R3PM_ADDRESS", "")
        check(re.fullmatch(r"0\.0\.0\.0:\d+", address),
              f"compose.yaml: {name} must serve gRPC on 0.0.0.0:<port>, has '{address}'")
        expected.add(f"{name}:{address.split(':')[1]}")
    check(len(servers) == len(set(servers)), f"{path}: a replica is listed twice: {servers}")
    check(set(servers) == expected, f"{path} upstream {sorted(servers)} != compose replicas {sorted(expected)}")

    grpc_servers = [b for b in nginx_blocks(conf_code, "server")
                    if re.search(r"^\s*listen\s+\S+\s+http2;", b, flags=re.M)]
    check(len(grpc_servers) == 1, f"{path}: expected one server block with 'listen ... http2'")
    locations = nginx_locations(grpc_servers[0])
    passing = {loc: body for loc, body in locations.items() if not loc.startswith("@")}
    check(passing, f"{path}: no locations")
    for loc, body in passing.items():
        check(re.search(r"^\s*grpc_pass\s+grpcs?://r3pm;", body, flags=re.M),
              f"{path}: location {loc} does not grpc_pass to the upstream r3pm")
    # One whole scan of the server's default size must pass the Register location.
    header = read(src, "server/config.h")
    points = int(re.search(r"max_scan_points = ([\d']+);", header).group(1).replace("'", ""))
    register = passing.get("/") or ""
    size = re.search(r"^\s*client_max_body_size\s+(\S+);", register, flags=re.M)
    check(size, f"{path}: location / has no client_max_body_size")
    limit = nginx_size(size.group(1))
    check(limit is None or limit >= points * 12,
          f"{path}: client_max_body_size {size.group(1)} < a scan of {points} points x 12 bytes")
    stream = passing.get("= /r3pm.v1.Registration/RegisterStream") or ""
    size = re.search(r"^\s*client_max_body_size\s+(\S+);", stream, flags=re.M)
    check(size and nginx_size(size.group(1)) is None,
          f"{path}: RegisterStream carries any number of scans: client_max_body_size 0 in its location")
    nxt = re.search(r"^\s*grpc_next_upstream\s+([^;]+);", conf_code, flags=re.M)
    check(nxt and {"error", "timeout"} <= set(nxt.group(1).split()),
          f"{path}: grpc_next_upstream must move a call on 'error timeout'")

    listen = re.search(r"^\s*listen\s+(?:\S+:)?(\d+)\s+http2;", grpc_servers[0], flags=re.M)
    check(listen, f"{path}: no plaintext 'listen PORT http2'")
    svc = compose["services"].get("nginx")
    check(svc, "compose.yaml: no nginx service")
    check(re.search(r"\bnginx\b", str(svc.get("image", ""))), "compose.yaml: nginx service runs no nginx image")
    published = [str(p).rsplit(":", 1)[-1] for p in svc.get("ports", [])]
    check(listen.group(1) in published,
          f"compose.yaml: nginx publishes {published}, the config listens on {listen.group(1)}")
    check("../nginx/r3pm-grpc.conf:/etc/nginx/nginx.conf:ro" in svc.get("volumes", []),
          "compose.yaml: nginx must mount ../nginx/r3pm-grpc.conf at /etc/nginx/nginx.conf read-only")
    check(svc.get("read_only") is True, "compose.yaml: nginx must run with a read-only root")
    pid = re.search(r"^pid\s+(\S+);", conf_code, flags=re.M)
    check(pid and os.path.dirname(pid.group(1)) in svc.get("tmpfs", []),
          f"compose.yaml: nginx's pid directory is not a tmpfs ({svc.get('tmpfs')})")
    deps = svc.get("depends_on", {})
    for name in replicas:
        check(isinstance(deps, dict) and deps.get(name, {}).get("condition") == "service_healthy",
              f"compose.yaml: nginx must wait for {name} to be healthy (it resolves names at start)")

    nginx = shutil.which("nginx") or ("/usr/sbin/nginx" if os.access("/usr/sbin/nginx", os.X_OK) else None)
    if not nginx:
        print("skip nginx -t: nginx is not installed")
    else:
        with tempfile.TemporaryDirectory() as tmp:
            args = [sys.executable, os.path.join(src, "deploy/nginx/loopback-conf.py"), "--prefix", tmp,
                    "--listen", "1", "--status-port", "2"]
            for i in range(len(servers)):
                args += ["--upstream", f"127.0.0.1:{3 + i}"]
            rendered = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            check(rendered.returncode == 0, f"loopback-conf.py: {rendered.stderr.strip()}")
            with open(os.path.join(tmp, "nginx.conf"), "w", encoding="utf-8") as f:
                f.write(rendered.stdout)
            result = subprocess.run([nginx, "-t", "-q", "-p", tmp + "/", "-c", os.path.join(tmp, "nginx.conf"),
                                     "-e", os.path.join(tmp, "error.log")],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            check(result.returncode == 0, f"nginx -t on a loopback copy of {path}: {result.stdout.strip()}")
        print("ok   nginx -t (loopback copy)")
    print(f"ok: nginx balances {sorted(servers)} on :{listen.group(1)}; "
          f"{len(passing)} locations pass to them; compose service consistent")


CASES = {"dashboard": case_dashboard, "prometheus": case_prometheus, "manifests": case_manifests,
         "schema": case_schema, "nginx": case_nginx}

if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[2] not in CASES:
        print(f"usage: {sys.argv[0]} SOURCE_DIR {'|'.join(CASES)}", file=sys.stderr)
        sys.exit(2)
    CASES[sys.argv[2]](sys.argv[1])
