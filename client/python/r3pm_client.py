#!/usr/bin/python3
"""A small Python client for the r3pm registration service (API: proto/r3pm/v1).

    import r3pm_client
    client = r3pm_client.Client("localhost:50051")
    result = client.register("flange", r3pm_client.read_points("scan.ply"))

`result` is an r3pm.v1.RegistrationResult message: result.transform.matrix (16 numbers,
row-major, scan -> CAD frame), result.fitness, result.inlier_rmse, ...

Needs Debian's python3-grpcio and python3-protobuf, and the stubs generated from
proto/ (see README.md). Run as a script for a command line:
    r3pm_client.py --server HOST:PORT register --cad ID SCAN [--json]
    r3pm_client.py --server HOST:PORT list | info
"""

import argparse
import array
import struct
import sys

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


class Client:
    def __init__(self, address, timeout=None):
        self._channel = grpc.insecure_channel(address)
        self._stub = pb_grpc.RegistrationStub(self._channel)
        self._timeout = timeout

    def register(self, cad_id, xyz, request_id="", unit=pb.LENGTH_UNIT_UNSPECIFIED, **options):
        """Registers one scan, `xyz` a sequence of (x, y, z). `options`: fields of
        r3pm.v1.RegistrationOptions (iterations, points, tolerance, refine,
        coarse_method, seed)."""
        header = pb.ScanHeader(cad_id=cad_id, request_id=request_id, unit=unit,
                               options=pb.RegistrationOptions(**options))
        return self._stub.Register(scan_chunks(header, xyz), timeout=self._timeout)

    def register_stream(self, scans):
        """Registers (cad_id, xyz) pairs over one stream; yields results in order."""
        def messages():
            for cad_id, xyz in scans:
                yield from scan_chunks(pb.ScanHeader(cad_id=cad_id), xyz)
        return self._stub.RegisterStream(messages(), timeout=self._timeout)

    def list_cad_models(self):
        return self._stub.ListCadModels(pb.ListCadModelsRequest(), timeout=self._timeout)

    def server_info(self):
        return self._stub.GetServerInfo(pb.GetServerInfoRequest(), timeout=self._timeout)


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
    commands = parser.add_subparsers(dest="command", required=True)
    reg = commands.add_parser("register", help="register one scan file")
    reg.add_argument("--cad", required=True)
    reg.add_argument("--seed", type=int, default=0)
    reg.add_argument("--iterations", type=int, default=0)
    reg.add_argument("--points", type=int, default=0)
    reg.add_argument("--request-id", default="")
    reg.add_argument("scan")
    commands.add_parser("list", help="list the CAD models")
    commands.add_parser("info", help="show the server's model and build")
    args = parser.parse_args(argv)

    client = Client(args.server, timeout=args.timeout)
    try:
        if args.command == "register":
            reply = client.register(args.cad, read_points(args.scan), request_id=args.request_id,
                                    seed=args.seed, iterations=args.iterations,
                                    points=args.points)
        elif args.command == "list":
            reply = client.list_cad_models()
        else:
            reply = client.server_info()
    except grpc.RpcError as error:
        print(f"error: {error.code().name}: {error.details()}", file=sys.stderr)
        return 1
    print(_to_json(reply) if args.json else reply)
    return 0


if __name__ == "__main__":
    sys.exit(main())
