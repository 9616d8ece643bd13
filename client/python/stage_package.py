#!/usr/bin/python3
"""Lays out the installable tree of the Python client: the package's sources and
the gRPC stubs generated from proto/ (never committed).

   stage_package.py DEST [--proto-dir DIR]

DEST then holds pyproject.toml, setup.py, README.md and r3pm_client/ with
r3pm_client/_proto/registration_pb2.py and registration_pb2_grpc.py, whose import
of `r3pm.v1.registration_pb2` is rewritten to `from . import registration_pb2`.
`pip install --no-deps --no-build-isolation DEST` installs it; `pip wheel --no-deps
--no-build-isolation -w DIST DEST` makes the wheel. Needs Debian's
python3-grpc-tools: run it with /usr/bin/python3. The CMake build calls it;
setup.py calls generate_stubs() when the package is built from client/python
itself."""

import argparse
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import List, Optional, Union

HERE = Path(__file__).resolve().parent
PROTO = "r3pm/v1/registration.proto"
STUBS = ("registration_pb2.py", "registration_pb2_grpc.py")
# What `pip install DEST` needs; stage() replaces exactly these in DEST.
TREE = ("pyproject.toml", "setup.py", "README.md", "r3pm_client")
BUILD_LEFTOVERS = ("build", "r3pm_client.egg-info")

_TOP_LEVEL_IMPORT = re.compile(r"^from r3pm\.v1 import (\w+) as (\w+)$", re.MULTILINE)
_ANY_TOP_LEVEL_IMPORT = re.compile(r"^\s*(from|import)\s+r3pm\b", re.MULTILINE)


def default_proto_dir() -> Path:
    return HERE.parent.parent / "proto"


def generate_stubs(proto_dir: Union[str, Path], out_dir: Union[str, Path]) -> List[Path]:
    """Writes registration_pb2.py and registration_pb2_grpc.py of
    `proto_dir`/r3pm/v1/registration.proto into `out_dir` (a package folder),
    their imports made relative. Raises RuntimeError when grpc_tools is missing,
    protoc fails, or its output imports r3pm.v1 in a way this does not know."""
    proto_dir, out_dir = Path(proto_dir), Path(out_dir)
    if not (proto_dir / PROTO).is_file():
        raise RuntimeError(f"{proto_dir / PROTO} not found (give the proto folder with --proto-dir "
                           f"or R3PM_PROTO_DIR)")
    try:
        from grpc_tools import protoc
    except ImportError:
        raise RuntimeError("grpc_tools is missing: install python3-grpc-tools and build with "
                           "/usr/bin/python3") from None
    with tempfile.TemporaryDirectory(prefix="r3pm-stubs-") as tmp:
        status = protoc.main(["grpc_tools.protoc", f"-I{proto_dir}", f"--python_out={tmp}",
                              f"--grpc_python_out={tmp}", PROTO])
        if status != 0:
            raise RuntimeError(f"grpc_tools.protoc failed on {proto_dir / PROTO} (exit {status})")
        texts = {name: (Path(tmp) / "r3pm" / "v1" / name).read_text(encoding="utf-8") for name in STUBS}
    # grpc_tools writes `from r3pm.v1 import registration_pb2 as ...`, for a
    # top-level package r3pm; inside r3pm_client._proto the module is a sibling.
    texts["registration_pb2_grpc.py"], rewritten = _TOP_LEVEL_IMPORT.subn(
        r"from . import \1 as \2", texts["registration_pb2_grpc.py"])
    if rewritten != 1:
        raise RuntimeError(f"registration_pb2_grpc.py: expected one 'from r3pm.v1 import ... as ...' "
                           f"line to rewrite, found {rewritten}: has grpc_tools' output changed?")
    for name, text in texts.items():
        left = _ANY_TOP_LEVEL_IMPORT.search(text)
        if left:
            line = text[left.start():text.index("\n", left.start())].strip()
            raise RuntimeError(f"{name} still imports the top-level package r3pm: '{line}'")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in texts.items():
        note = (f"# In r3pm_client._proto: written by client/python/stage_package.py from {PROTO},\n"
                f"# its import of r3pm.v1 made relative.\n")
        path = out_dir / name
        path.write_text(note + text, encoding="utf-8")
        written.append(path)
    return written


def stage(dest: Union[str, Path], proto_dir: Optional[Union[str, Path]] = None) -> Path:
    """Copies the package's sources into `dest` (replacing what an earlier staging or
    build left there) and generates the stubs inside it. Returns `dest`."""
    dest = Path(dest).resolve()
    if dest == HERE or dest in HERE.parents:
        raise RuntimeError(f"{dest} holds the sources; stage into another folder")
    dest.mkdir(parents=True, exist_ok=True)
    for name in TREE + BUILD_LEFTOVERS:
        target = dest / name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        elif target.exists() or target.is_symlink():
            target.unlink()
    for name in TREE:
        source = HERE / name
        if source.is_dir():
            shutil.copytree(source, dest / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", *STUBS))
        else:
            shutil.copy2(source, dest / name)
    generate_stubs(proto_dir or default_proto_dir(), dest / "r3pm_client" / "_proto")
    return dest


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dest", help="folder to lay the package out in")
    parser.add_argument("--proto-dir", default=None,
                        help=f"folder holding {PROTO} (default: {default_proto_dir()})")
    args = parser.parse_args(argv)
    try:
        stage(args.dest, args.proto_dir)
    except (RuntimeError, OSError) as error:
        print(f"stage_package: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
