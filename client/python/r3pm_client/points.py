"""Scan points: the client-side checks, the wire format, and the file readers."""

import struct
from typing import Any, Iterable, List, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

# What `register` accepts: an (N, 3) array (float32, float64 or integers), or any
# sequence or iterable of (x, y, z).
PointsLike = Union[npt.ArrayLike, Iterable[Sequence[float]]]

_FLOAT32_MAX = float(np.finfo(np.float32).max)


def as_points(points: PointsLike, what: str = "points") -> "npt.NDArray[np.float32]":
    """The points as the service receives them: a C-contiguous (N, 3) array of
    little-endian float32, N > 0, every coordinate finite.

    Raises ValueError naming the problem (with `what` naming the argument): not
    numbers, not of shape (N, 3), empty, NaN or infinite coordinates, or values
    beyond float32's range. (The server itself drops non-finite points; the
    client refuses them so that a scan is never registered on fewer points than
    the caller meant.)"""
    if isinstance(points, (str, bytes)):
        raise ValueError(f"{what} must be (x, y, z) numbers, not {type(points).__name__}")
    try:
        source: Any = points
        if not isinstance(points, np.ndarray) and not hasattr(points, "__array__"):
            source = list(points)  # type: ignore[arg-type]  # generators too, as before
        array = np.asarray(source)
    except TypeError:
        raise ValueError(f"{what} must be an (N, 3) array or a sequence of (x, y, z), "
                         f"not {type(points).__name__}") from None
    except ValueError as error:  # rows of different lengths
        raise ValueError(f"{what} must be (x, y, z) triples: {error}") from None
    if array.dtype.kind not in "fiu":
        try:
            if array.dtype.kind != "O":  # bool, complex, strings, dates: a mistake
                raise TypeError
            array = array.astype(np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{what} must be real numbers; got {array.dtype} values") from None
    if array.ndim >= 1 and array.shape[0] == 0:
        raise ValueError(f"{what}: the scan is empty; it needs at least one (x, y, z) point")
    if array.ndim != 2 or array.shape[1] != 3:
        hint = ""
        if array.ndim == 2 and array.shape[0] == 3:
            hint = " (is it transposed? pass points.T)"
        elif array.ndim == 2 and array.shape[1] > 3:
            hint = " (pass points[:, :3] for the coordinates alone)"
        raise ValueError(f"{what} must have shape (N, 3); got {array.shape}{hint}")
    with np.errstate(over="ignore", invalid="ignore"):
        xyz = np.ascontiguousarray(array, dtype="<f4")
    finite = np.isfinite(xyz).all(axis=1)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        first = int(bad[0])
        original = array[first]
        if np.isfinite(original.astype(np.float64)).all():
            problem = f"beyond float32's range (|x| > {_FLOAT32_MAX:.3g})"
            remedy = "send them in a larger unit"
        else:
            problem = "not finite (NaN or infinity)"
            remedy = "drop them first, e.g. points[np.isfinite(points).all(axis=1)]"
        raise ValueError(f"{what}: {bad.size} of {len(xyz)} points have a coordinate {problem}, "
                         f"the first at index {first}: {tuple(original.tolist())}; {remedy}")
    return xyz


def pack(points: "npt.NDArray[np.float32]") -> bytes:
    """Packed little-endian float32 xyz of points that `as_points` returned."""
    return points.astype("<f4", copy=False).tobytes()


_PLY_TYPES = {"char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
              "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I",
              "uint32": "I", "float": "f", "float32": "f", "double": "d", "float64": "d"}


def read_points(path: str) -> List[Tuple[float, float, float]]:
    """x, y, z of a PLY (ascii or binary little-endian vertex element, no list
    properties before the vertices) or of an .xyz/.txt file ("x y z ..." per line).
    A list of tuples, as before; `numpy.asarray(read_points(path))` is the (N, 3) array."""
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(b"ply"):
        rows = (line.replace(b",", b" ").split() for line in data.splitlines())
        return [_xyz(row[0], row[1], row[2]) for row in rows if row and row[0][:1] != b"#"]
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
        return [_xyz(r[ix], r[iy], r[iz]) for r in (line.split() for line in lines)]
    if encoding != "binary_little_endian":
        raise ValueError(f"{path}: PLY format {encoding} is not supported")
    record = struct.Struct("<" + "".join(t for _, t in props))
    return [_xyz(v[ix], v[iy], v[iz]) for v in
            (record.unpack_from(data, end + i * record.size) for i in range(count))]


def _xyz(x: Any, y: Any, z: Any) -> Tuple[float, float, float]:
    return float(x), float(y), float(z)
