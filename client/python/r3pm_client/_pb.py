"""Where the generated stubs come from.

An installed package carries its own, `r3pm_client._proto`. A source checkout has
none until it is built; there the top-level package `r3pm.v1` that
client/python/generate_stubs.sh writes (into the build tree, or into
client/python) is used when it is on sys.path, as the server tests and
`python3 client/python/r3pm_client.py` have it."""

import importlib
from types import ModuleType
from typing import Any, Tuple

_PACKAGED = __package__ + "._proto"
_TOP_LEVEL = "r3pm.v1"


def _load(package: str) -> Tuple[ModuleType, ModuleType]:
    return (importlib.import_module(package + ".registration_pb2"),
            importlib.import_module(package + ".registration_pb2_grpc"))


def _missing(error: ModuleNotFoundError, package: str) -> bool:
    """Whether `error` says that the stubs under `package` are absent (rather than
    that something they import is)."""
    parts = (package + ".registration_pb2").split(".")
    return error.name in {".".join(parts[:i]) for i in range(1, len(parts) + 1)}


try:
    pb, pb_grpc = _load(_PACKAGED)
    SOURCE = _PACKAGED
except ModuleNotFoundError as packaged:
    if not _missing(packaged, _PACKAGED):
        raise
    try:
        pb, pb_grpc = _load(_TOP_LEVEL)
    except ModuleNotFoundError as top_level:
        if not _missing(top_level, _TOP_LEVEL):
            raise
        raise ImportError(
            "r3pm_client: the generated gRPC stubs are missing. Install the package "
            "(pip install --no-deps --no-build-isolation client/python), or put the folder "
            "that client/python/generate_stubs.sh wrote on PYTHONPATH") from None
    SOURCE = _TOP_LEVEL

# The generated messages carry no static types (Debian's protoc 3.5 predates
# --pyi_out); these names say in signatures which message a value is.
RegistrationResult = Any
IdentificationResult = Any
Inspection = Any
ListCadModelsResponse = Any
ServerInfo = Any
ScanHeader = Any
ScanChunk = Any
