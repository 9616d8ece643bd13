#!/usr/bin/env python3
"""A copy of r3pm-grpc.conf for replicas on this host (tests, one machine).

  loopback-conf.py --prefix DIR --listen PORT --status-port PORT \
                   --upstream HOST:PORT [--upstream ...] [--conf FILE] > nginx.conf

Everything in the production file is kept except what names the deployment:
the upstream servers (the r3pm-N lines become the given addresses, same
parameters), the two listen ports (127.0.0.1 here), and the paths nginx writes
(pid, access log, temporary directories), which go under DIR. Run it with
  nginx -p DIR -c DIR/nginx.conf -e DIR/error.log
It exits 1 when the production file no longer has a line it replaces.
"""
import argparse
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def render(text, prefix, listen, status_port, upstreams):
    def sub(pattern, repl, count=1):
        nonlocal text
        text, n = re.subn(pattern, repl, text, flags=re.M)
        if n != count:
            sys.exit(f"loopback-conf: expected {count} match(es) of {pattern!r}, found {n}")

    servers = re.findall(r"^(\s*)server r3pm-\d+:\d+( [^;]*)?;\n", text, flags=re.M)
    if not servers:
        sys.exit("loopback-conf: no 'server r3pm-N:PORT' lines in the upstream block")
    indent, params = servers[0]
    block = "".join(f"{indent}server {u}{params};\n" for u in upstreams)
    first = [True]

    def server_line(_match):  # the first r3pm-N line becomes the block, the others go
        keep, first[0] = first[0], False
        return block if keep else ""

    text = re.sub(r"^\s*server r3pm-\d+:\d+( [^;]*)?;\n", server_line, text, flags=re.M)
    sub(r"^(\s*)listen 50050 http2;", rf"\1listen 127.0.0.1:{listen} http2;")
    sub(r"^(\s*)listen 127\.0\.0\.1:8081;", rf"\1listen 127.0.0.1:{status_port};")
    sub(r"^pid [^;]+;", f"pid {prefix}/nginx.pid;")
    sub(r"^error_log [^;]+;", f"error_log {prefix}/error.log warn;")
    sub(r"^(\s*)access_log /dev/stdout r3pm_grpc;", rf"\1access_log {prefix}/access.log r3pm_grpc;")
    temp = "".join(f"    {d}_temp_path {prefix}/{d}_temp;\n" for d in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"))
    sub(r"^http \{\n", "http {\n" + temp)
    return text


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--conf", default=os.path.join(HERE, "r3pm-grpc.conf"))
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--listen", type=int, required=True)
    ap.add_argument("--status-port", type=int, required=True)
    ap.add_argument("--upstream", action="append", required=True)
    a = ap.parse_args()
    with open(a.conf, encoding="utf-8") as f:
        text = f.read()
    sys.stdout.write(render(text, os.path.abspath(a.prefix), a.listen, a.status_port, a.upstream))


if __name__ == "__main__":
    main()
