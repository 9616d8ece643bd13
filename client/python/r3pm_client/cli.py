"""The command line: python3 -m r3pm_client --server HOST:PORT register|identify|list|info ..."""

import argparse
import json
import math
import os
import sys
from typing import Any, Dict, List, Optional

import grpc
from google.protobuf import json_format

from ._pb import pb
from .client import Client, _read_file
from .points import read_points
from .results import identification, inspection, verdict

DESCRIPTION = "Python client of the r3pm registration service (API: proto/r3pm/v1)"


def _to_json(message: Any) -> str:
    return str(json_format.MessageToJson(message, preserving_proto_field_name=True,
                                     including_default_value_fields=True, indent=None))


def _dumps(value: Any) -> str:
    """JSON of a dict of the results module; NaN or infinity (not JSON) as null,
    as the r3pm CLI writes them."""
    def finite(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: finite(x) for k, x in v.items()}
        if isinstance(v, list):
            return [finite(x) for x in v]
        return v
    return json.dumps(finite(value), allow_nan=False)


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
    reg.add_argument("--inspect", action="store_true",
                     help="also measure the aligned scan against the CAD surface (default bands)")
    reg.add_argument("scan")
    ident = commands.add_parser("identify", help="find which CAD model a scan file shows")
    ident.add_argument("--candidates", default="",
                       help="comma-separated CAD ids to choose from (default: every model)")
    ident.add_argument("--shortlist", type=int, default=0,
                       help="candidates registered in full after pruning (default: the server's)")
    ident.add_argument("--identification-budget-ms", type=float, default=0,
                       help="time for the whole identification (default: the server's)")
    ident.add_argument("--seed", type=int, default=0)
    ident.add_argument("--request-id", default="")
    ident.add_argument("scan")
    listing = commands.add_parser("list", help="list the CAD models")
    info = commands.add_parser("info", help="show the server's model and build")
    for command in (reg, ident, listing, info):
        # --json after the command too; SUPPRESS keeps one given before it.
        command.add_argument("--json", action="store_true", default=argparse.SUPPRESS,
                             help="print JSON")
    return parser


def _split_ids(text: str) -> List[str]:
    """--candidates: "a,b" is ["a", "b"], "" none (every model). "a," keeps its
    empty id, which the server refuses, rather than quietly meaning "a"."""
    return text.split(",") if text else []


def _send_scan(client: Client, args: argparse.Namespace) -> Any:
    """register or identify the scan file; OSError or ValueError for a bad file."""
    points = read_points(args.scan)
    if args.command == "identify":
        return client.identify(points, candidates=_split_ids(args.candidates),
                               request_id=args.request_id, shortlist=args.shortlist,
                               budget_ms=args.identification_budget_ms, seed=args.seed)
    options: Dict[str, Any] = {}
    if args.budget_ms is not None:
        options["hypotheses"] = pb.HypothesisOptions(budget_ms=args.budget_ms)
    if args.inspect:
        options["inspection"] = pb.InspectionOptions()
    return client.register(args.cad, points, request_id=args.request_id, seed=args.seed,
                           iterations=args.iterations, points=args.points, **options)


def _print_identification(reply: Any) -> None:
    found = identification(reply)
    lines = [f"part         {found['cad_id'] or 'unknown (no candidate aligned)'}"]
    for c in found["candidates"]:
        line = f"  {c['cad_id']:<24} {c['stage']:<16}"
        if c["score"] is not None:
            line += f" score {c['score']:.3f}  {c['verdict']}"
        if c.get("failure"):
            line += f" {c['failure']}"
        lines.append(line)
    t = found["times_ms"]
    lines.append(f"times_ms     prune {t['prune']:.1f}, register {t['register']:.1f}, "
                 f"total {t['total']:.1f}")
    print("\n".join(lines))


def _print_inspection(reply: Any) -> None:
    i = inspection(reply)
    d = i["deviation"]
    print(f"deviation: mean {d['mean']:.4g}, std {d['std']:.4g}, min {d['min']:.4g}, "
          f"max {d['max']:.4g} (to the CAD {i['reference']})")
    for band in i["bands"]:
        print(f"within ±{band['limit']:<8g} {100 * band['share']:.2f} %")
    print(f"out of ±{i['tolerance']:g}: {i['out_of_tolerance_points']} of {i['inspected_points']} "
          f"points; coverage {100 * i['coverage']:.1f} % of the CAD surface")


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
        if args.command in ("register", "identify"):
            try:
                reply = _send_scan(client, args)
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
    if args.command == "identify":
        if args.json:
            # As `r3pm identify --json`, with what only the server knows.
            print(_dumps({"scan": args.scan, "request_id": reply.request_id,
                          "model_version": reply.model_version, **identification(reply)}))
        else:
            _print_identification(reply)
    elif args.json:
        text = _to_json(reply)
        if args.command == "register" and args.inspect:
            # The inspection as the CLI's JSON gives it, not as proto3 JSON.
            out = json.loads(text)
            out["inspection"] = inspection(reply)
            text = _dumps(out)
        print(text)
    else:
        print(reply)
        if args.command == "register":
            v = verdict(reply)
            print(f"verdict: {v['status']} (score {v['score']:.3f}, margin {v['margin']:.3f})")
            if args.inspect:
                _print_inspection(reply)
    return 0
