"""The command line: python3 -m r3pm_client --server HOST:PORT register|list|info ..."""

import argparse
import os
import sys
from typing import Any, Dict, List, Optional

import grpc
from google.protobuf import json_format

from ._pb import pb
from .client import Client, _read_file
from .points import read_points
from .results import verdict

DESCRIPTION = "Python client of the r3pm registration service (API: proto/r3pm/v1)"


def _to_json(message: Any) -> str:
    return str(json_format.MessageToJson(message, preserving_proto_field_name=True,
                                     including_default_value_fields=True, indent=None))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python3 -m r3pm_client", description=DESCRIPTION)
    parser.add_argument("--server", default="localhost:50051")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--timeout", type=float, default=None, help="deadline in seconds")
    parser.add_argument("--tls", action="store_true", help="connect with TLS")
    parser.add_argument("--tls-ca", help="PEM CA certificates that verify the server")
    parser.add_argument("--tls-cert", help="PEM client certificate (mutual TLS)")
    parser.add_argument("--tls-key", help="PEM private key of --tls-cert")
    parser.add_argument("--tls-server-name", help="name the server certificate must carry")
    parser.add_argument("--token-file", help="file holding the bearer token (or set R3PM_TOKEN)")
    commands = parser.add_subparsers(dest="command", required=True)
    reg = commands.add_parser("register", help="register one scan file")
    reg.add_argument("--cad", required=True)
    reg.add_argument("--seed", type=int, default=0)
    reg.add_argument("--iterations", type=int, default=0)
    reg.add_argument("--points", type=int, default=0)
    reg.add_argument("--request-id", default="")
    reg.add_argument("--budget-ms", type=float, default=None, help="time for probing pose hypotheses")
    reg.add_argument("scan")
    listing = commands.add_parser("list", help="list the CAD models")
    info = commands.add_parser("info", help="show the server's model and build")
    for command in (reg, listing, info):
        # --json after the command too; SUPPRESS keeps one given before it.
        command.add_argument("--json", action="store_true", default=argparse.SUPPRESS,
                             help="print JSON")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the command line; returns the exit code: 0 on success, 1 when a call
    failed (`error: <STATUS>: <message>` on stderr), 2 for a bad argument, an
    unreadable scan, TLS or token file."""
    args = _parser().parse_args(argv)
    try:
        token = os.environ.get("R3PM_TOKEN")
        if args.token_file:
            if token:
                raise ValueError("the bearer token is given twice, by --token-file and by "
                                 "R3PM_TOKEN; give one")
            token = _read_file(args.token_file, "token file").decode("ascii")
        client = Client(args.server, timeout=args.timeout, tls=args.tls, tls_ca=args.tls_ca,
                        tls_cert=args.tls_cert, tls_key=args.tls_key,
                        tls_server_name=args.tls_server_name, token=token)
    except (ValueError, UnicodeDecodeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    try:
        if args.command == "register":
            options: Dict[str, Any] = {}
            if args.budget_ms is not None:
                options["hypotheses"] = pb.HypothesisOptions(budget_ms=args.budget_ms)
            try:
                points = read_points(args.scan)
                reply = client.register(args.cad, points, request_id=args.request_id,
                                        seed=args.seed, iterations=args.iterations,
                                        points=args.points, **options)
            except OSError as error:
                print(f"error: cannot read the scan '{args.scan}': {error.strerror}", file=sys.stderr)
                return 2
            except ValueError as error:
                print(f"error: the scan '{args.scan}': {error}", file=sys.stderr)
                return 2
        elif args.command == "list":
            reply = client.list_cad_models()
        else:
            reply = client.server_info()
    except grpc.RpcError as error:
        print(f"error: {error.code().name}: {error.details()}", file=sys.stderr)
        return 1
    finally:
        client.close()
    if args.json:
        print(_to_json(reply))
    else:
        print(reply)
        if args.command == "register":
            v = verdict(reply)
            print(f"verdict: {v['status']} (score {v['score']:.3f}, margin {v['margin']:.3f})")
    return 0
