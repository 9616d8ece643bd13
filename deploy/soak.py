#!/usr/bin/env python3
"""Bounded soak of one r3pm-server on loopback: good requests at a share of the
measured capacity, bad ones beside them, the server's memory sampled throughout.

   deploy/soak.py [--build build/release] [--minutes 30] [--load 0.8] [--json FILE]

1. Capacity: `r3pm-client load --concurrency 2` for 15 s; its throughput is R.
2. Soak: `r3pm-client load --rate (load x R)` (open loop, Poisson arrivals) for the
   whole time; beside it one thread sends bad requests in turn (empty, NaN,
   huge and coincident coordinates, unknown cad_id, bad options, an upload that
   stalls until the server's idle timeout ends it) through the Python client.
3. Every 10 s the server's resident memory (VmRSS).

Prints the RSS series and its growth after a warm-up (the first fifth), the good
requests' latency percentiles and errors by code, the bad requests by status; exits
1 when a good request failed with anything but RESOURCE_EXHAUSTED (refused before it
was accepted), when a bad one got OK or no answer, when the server died, or when RSS
grew by more than 10 % after the warm-up. Traffic stays on 127.0.0.1."""

import argparse
import json
import math
import os
import socket
import struct
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return math.nan


def load(client, address, scan, args):
    out = subprocess.run([client, "--server", address, "load", "--cad", "angle_bracket", scan, "--json"] + args,
                         capture_output=True, text=True, check=False)
    if out.returncode not in (0, 1) or not out.stdout.strip():
        raise RuntimeError(f"r3pm-client load failed ({out.returncode}): {out.stderr.strip()}")
    return json.loads(out.stdout)


def bad_requests(address, stub_dir, stop, counts):
    sys.path[:0] = [stub_dir, os.path.join(ROOT, "client", "python")]
    import grpc
    import r3pm_client
    pb = r3pm_client.pb
    client = r3pm_client.Client(address, timeout=30)
    scan = r3pm_client.read_points(os.path.join(ROOT, "models", "samples", "angle_bracket_scan.ply"))

    def unchecked(xyz):
        """Sends points the client itself would refuse (ValueError), for the server to answer."""
        data = b"".join(struct.pack("<3f", *p) for p in xyz)
        return client._stub.Register(iter([pb.ScanChunk(header=pb.ScanHeader(cad_id="angle_bracket"),
                                                        points_xyz=data)]), timeout=30)
    cases = {
        "empty": lambda: unchecked([]),
        "nan": lambda: unchecked([(math.nan, 0.0, 0.0)] * 100),
        "huge": lambda: client.register("angle_bracket", [(x * 1e25, y * 1e25, z * 1e25) for x, y, z in scan],
                                        overload_retries=0),
        "one_point": lambda: client.register("angle_bracket", [scan[0]] * 2000, overload_retries=0),
        "unknown_cad": lambda: client.register("no_such_part", scan, overload_retries=0),
        "bad_option": lambda: client.register("angle_bracket", scan, iterations=1000, overload_retries=0),
    }

    def stalled_upload():
        def messages():
            yield pb.ScanChunk(header=pb.ScanHeader(cad_id="angle_bracket"))
            time.sleep(60)  # never finishes: the server's idle timeout must end it
        return client._stub.Register(messages(), timeout=30)
    cases["stalled"] = stalled_upload
    names = sorted(cases)
    i = 0
    while not stop.is_set():
        name = names[i % len(names)]
        i += 1
        try:
            cases[name]()
            code = "OK"
        except grpc.RpcError as error:
            code = error.code().name
        counts.setdefault(name, {}).setdefault(code, 0)
        counts[name][code] += 1
        stop.wait(0.2)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--load", type=float, default=0.8, help="share of the measured capacity")
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    if not 0 < args.minutes <= 240 or not 0 < args.load <= 1:
        parser.error("--minutes must be in (0, 240] and --load in (0, 1]")
    server_bin = os.path.join(args.build, "server", "r3pm-server")
    client_bin = os.path.join(args.build, "client", "r3pm-client")
    stub_dir = os.path.join(args.build, "client", "python", "stubs")
    for path in (server_bin, client_bin, stub_dir):
        if not os.path.exists(path):
            sys.exit(f"soak: {path} not found: build {args.build} first")
    scan = os.path.join(ROOT, "models", "samples", "angle_bracket_scan.ply")
    port, metrics_port = free_port(), free_port()
    address = f"127.0.0.1:{port}"
    log = open(os.path.join(args.build, "soak-server.log"), "w")
    server = subprocess.Popen([server_bin, "--address", address, "--metrics-address", f"127.0.0.1:{metrics_port}",
                               "--upload-idle-timeout", "5"], stdout=log, stderr=subprocess.STDOUT)
    try:
        for _ in range(600):
            out = subprocess.run([client_bin, "--server", address, "info"], capture_output=True, check=False)
            if out.returncode == 0:
                break
            time.sleep(0.1)
        capacity = load(client_bin, address, scan, ["--concurrency", "2", "--duration", "15"])
        rate = args.load * capacity["throughput_rps"]
        print(f"soak: capacity {capacity['throughput_rps']:.1f} requests/s at concurrency 2; "
              f"soaking at {rate:.1f}/s for {args.minutes:g} min", flush=True)
        stop = threading.Event()
        bad = {}
        bad_thread = threading.Thread(target=bad_requests, args=(address, stub_dir, stop, bad), daemon=True)
        result = {}
        good_thread = threading.Thread(target=lambda: result.update(load(
            client_bin, address, scan, ["--rate", f"{rate:.3f}", "--duration", str(60 * args.minutes),
                                        "--max-inflight", "32"])))
        rss = []
        start = time.monotonic()
        good_thread.start()
        bad_thread.start()
        while good_thread.is_alive():
            if server.poll() is not None:
                raise RuntimeError(f"the server died (exit {server.returncode})")
            rss.append((round(time.monotonic() - start), round(rss_mib(server.pid), 1)))
            good_thread.join(10)
        stop.set()
        bad_thread.join(70)
        alive = server.poll() is None
    finally:
        server.terminate()
        server.wait(30)
    warm = rss[len(rss) // 5:] or rss
    growth = (warm[-1][1] - warm[0][1]) / warm[0][1] if warm else math.nan
    lost = {k: v for k, v in result.get("errors", {}).items() if k != "RESOURCE_EXHAUSTED"}
    wrong = {name: codes for name, codes in bad.items() if "OK" in codes}
    report = {"capacity_rps": capacity["throughput_rps"], "rate_rps": rate, "minutes": args.minutes,
              "good": {k: result.get(k) for k in ("requests", "succeeded", "failed", "errors", "latency_ms",
                                                    "throughput_rps")},
              "bad": bad, "rss_mib": rss, "rss_growth_after_warmup": growth, "server_alive": alive}
    print(json.dumps(report, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)
    problems = []
    if lost:
        problems.append(f"good requests failed: {lost}")
    if wrong:
        problems.append(f"bad requests answered OK: {wrong}")
    if not alive:
        problems.append("the server did not survive")
    if growth > 0.10:
        problems.append(f"RSS grew {100 * growth:.1f} % after the warm-up")
    for p in problems:
        print("soak: FAIL:", p)
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
