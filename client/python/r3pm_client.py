#!/usr/bin/python3
"""A small Python client for the r3pm registration service (API: proto/r3pm/v1).

    import r3pm_client
    client = r3pm_client.Client("localhost:50051")
    result = client.register("flange", r3pm_client.read_points("scan.ply"))

`result` is an r3pm.v1.RegistrationResult message: result.transform.matrix (16 numbers,
row-major, scan -> CAD frame), result.fitness, result.inlier_rmse, ...; and whether to
trust it: r3pm_client.verdict(result) -> {"status": "aligned"|"ambiguous"|"rejected",
"score": .., "margin": ..}.

Needs Debian's python3-grpcio and python3-protobuf, and the stubs generated from
proto/ (see README.md). Run as a script for a command line:
    r3pm_client.py --server HOST:PORT register --cad ID SCAN [--json]
    r3pm_client.py --server HOST:PORT list | info
TLS and the bearer token: --tls-ca CA.pem [--tls-cert C.pem --tls-key K.pem]
[--tls-server-name NAME] [--token-file FILE] (or R3PM_TOKEN), as for r3pm-client.
"""

import argparse
import array
import os
import struct
import sys
import time

import grpc
from google.protobuf import json_format

from r3pm.v1 import registration_pb2 as pb
from r3pm.v1 import registration_pb2_grpc as pb_grpc

CHUNK_POINTS = 65536  # points per message: 768 KiB, far below the server's message limit


def _pack(points):
    """Packed little-endian float32 xyz of a sequence of (x, y, z)."""
    flat = array.array("f", (float(c) for p in points for c in p[:3]))
    if sys.byteorder != "little":
        flat.byteswap()
    return flat.tobytes()


def scan_chunks(header, points, chunk_points=CHUNK_POINTS):
    """The messages of one scan: the header with the first points, then the rest;
    end_of_scan on the last."""
    points = list(points)
    begin = 0
    while True:
        end = min(len(points), begin + chunk_points)
        chunk = pb.ScanChunk(points_xyz=_pack(points[begin:end]), end_of_scan=end == len(points))
        if begin == 0:
            chunk.header.CopyFrom(header)
        yield chunk
        begin = end
        if begin >= len(points):
            return


def _read_file(path, what):
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as error:
        raise ValueError(f"cannot read the {what} '{path}': {error.strerror}") from None


_VERDICTS = {pb.VERDICT_STATUS_ALIGNED: "aligned", pb.VERDICT_STATUS_AMBIGUOUS: "ambiguous",
             pb.VERDICT_STATUS_REJECTED: "rejected"}


def verdict(result):
    """The verdict of a RegistrationResult as the CLI's JSON gives it; status
    "unknown" when the server sent none (an older server)."""
    v = result.verdict
    return {"status": _VERDICTS.get(v.status, "unknown"), "score": v.score, "margin": v.margin}


def retry_pushback_s(error):
    """The pause in seconds a RESOURCE_EXHAUSTED answer asks for (its
    grpc-retry-pushback-ms trailer), or None."""
    if not hasattr(error, "code") or error.code() != grpc.StatusCode.RESOURCE_EXHAUSTED:
        return None
    for key, value in error.trailing_metadata() or ():
        if key == "grpc-retry-pushback-ms" and value.isdigit():
            return int(value) / 1000.0
    return None


class Client:
    def __init__(self, address, timeout=None, tls=False, tls_ca=None, tls_cert=None,
                 tls_key=None, tls_server_name=None, token=None):
        """`address`: host:port. TLS when `tls` or any tls_* argument is given: the
        server's certificate is verified against the PEM file `tls_ca` (gRPC's default
        roots when None) and must name the host, or `tls_server_name`; `tls_cert` and
        `tls_key` (PEM files) are the client certificate for mutual TLS. `token`: the
        bearer token sent with every call as "authorization: Bearer <token>"."""
        if bool(tls_cert) != bool(tls_key):
            raise ValueError("tls_cert and tls_key go together (mutual TLS)")
        if tls or tls_ca or tls_cert or tls_server_name:
            credentials = grpc.ssl_channel_credentials(
                root_certificates=_read_file(tls_ca, "CA file") if tls_ca else None,
                private_key=_read_file(tls_key, "client key") if tls_key else None,
                certificate_chain=_read_file(tls_cert, "client certificate") if tls_cert else None)
            options = [("grpc.ssl_target_name_override", tls_server_name)] if tls_server_name else []
            self._channel = grpc.secure_channel(address, credentials, options)
        else:
            self._channel = grpc.insecure_channel(address)
        # Per-call metadata rather than call credentials: it works over plaintext
        # too (behind a service mesh), where gRPC refuses call credentials.
        self._metadata = None
        if token is not None:
            token = token.strip()
            if not token:
                raise ValueError("the bearer token is empty")
            self._metadata = (("authorization", "Bearer " + token),)
        self._stub = pb_grpc.RegistrationStub(self._channel)
        self._timeout = timeout

    def register(self, cad_id, xyz, request_id="", unit=pb.LENGTH_UNIT_UNSPECIFIED, overload_retries=3,
                 **options):
        """Registers one scan, `xyz` a sequence of (x, y, z). `options`: fields of
        r3pm.v1.RegistrationOptions (iterations, points, tolerance, refine,
        coarse_method, seed, hypotheses=pb.HypothesisOptions(budget_ms=..),
        sensor_position=pb.Vector3(..)). A server at its in-flight limit answers
        RESOURCE_EXHAUSTED with a retry pushback; the call is then sent again after
        that pause, up to `overload_retries` times."""
        header = pb.ScanHeader(cad_id=cad_id, request_id=request_id, unit=unit,
                               options=pb.RegistrationOptions(**options))
        for attempt in range(overload_retries + 1):
            try:
                return self._stub.Register(scan_chunks(header, xyz), timeout=self._timeout,
                                           metadata=self._metadata)
            except grpc.RpcError as error:
                pause = retry_pushback_s(error)
                if attempt == overload_retries or pause is None:
                    raise
                time.sleep(pause)

    def register_stream(self, scans):
        """Registers (cad_id, xyz) pairs over one stream; yields results in order."""
        def messages():
            for cad_id, xyz in scans:
                yield from scan_chunks(pb.ScanHeader(cad_id=cad_id), xyz)
        return self._stub.RegisterStream(messages(), timeout=self._timeout, metadata=self._metadata)

    def list_cad_models(self):
        return self._stub.ListCadModels(pb.ListCadModelsRequest(), timeout=self._timeout, metadata=self._metadata)

    def server_info(self):
        return self._stub.GetServerInfo(pb.GetServerInfoRequest(), timeout=self._timeout, metadata=self._metadata)


_PLY_TYPES = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
              "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I",
              "uint32": "I", "float": "f", "float32": "f", "double": "d", "float64": "d"}


def read_points(path):
    """x, y, z of a PLY (ascii or binary little-endian vertex element, no list
    properties before the vertices) or of an .xyz/.txt file ("x y z ..." per line)."""
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(b"ply"):
        rows = (line.replace(b",", b" ").split() for line in data.splitlines())
        return [tuple(float(v) for v in row[:3]) for row in rows if row and row[0][:1] != b"#"]
    end = data.index(b"end_header") + len(b"end_header")
    end = data.index(b"\n", end) + 1
    header = data[:end].decode("ascii").splitlines()
    encoding, count, props, in_vertex = "ascii", 0, [], False
    for line in header:
        words = line.split()
        if words[:1] == ["format"]:
            encoding = words[1]
        elif words[:1] == ["element"]:
            in_vertex = words[1] == "vertex"
            if in_vertex:
                count = int(words[2])
        elif words[:1] == ["property"] and in_vertex:
            if words[1] == "list":
                raise ValueError(f"{path}: list property in the vertex element is not supported")
            props.append((words[2], _PLY_TYPES[words[1]]))
    names = [name for name, _ in props]
    ix, iy, iz = names.index("x"), names.index("y"), names.index("z")
    if encoding == "ascii":
        lines = data[end:].splitlines()[:count]
        rows = [line.split() for line in lines]
        return [(float(r[ix]), float(r[iy]), float(r[iz])) for r in rows]
    if encoding != "binary_little_endian":
        raise ValueError(f"{path}: PLY format {encoding} is not supported")
    record = struct.Struct("<" + "".join(t for _, t in props))
    return [(v[ix], v[iy], v[iz]) for v in
            (record.unpack_from(data, end + i * record.size) for i in range(count))]


def _to_json(message):
    return json_format.MessageToJson(message, preserving_proto_field_name=True,
                                     including_default_value_fields=True, indent=None)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    commands.add_parser("list", help="list the CAD models")
    commands.add_parser("info", help="show the server's model and build")
    args = parser.parse_args(argv)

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
            options = {}
            if args.budget_ms is not None:
                options["hypotheses"] = pb.HypothesisOptions(budget_ms=args.budget_ms)
            reply = client.register(args.cad, read_points(args.scan), request_id=args.request_id,
                                    seed=args.seed, iterations=args.iterations,
                                    points=args.points, **options)
        elif args.command == "list":
            reply = client.list_cad_models()
        else:
            reply = client.server_info()
    except grpc.RpcError as error:
        print(f"error: {error.code().name}: {error.details()}", file=sys.stderr)
        return 1
    if args.json:
        print(_to_json(reply))
    else:
        print(reply)
        if args.command == "register":
            v = verdict(reply)
            print(f"verdict: {v['status']} (score {v['score']:.3f}, margin {v['margin']:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
