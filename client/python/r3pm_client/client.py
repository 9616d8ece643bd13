"""The channel to one r3pm server and its calls."""

import time
from typing import Any, Callable, Iterable, Iterator, List, Optional, Sequence, Tuple, TypeVar

import grpc
import numpy as np
import numpy.typing as npt

from ._pb import (IdentificationResult, ListCadModelsResponse, RegistrationResult, ScanChunk, ScanHeader,
                  ServerInfo, pb, pb_grpc)
from .points import PointsLike, as_points, pack

CHUNK_POINTS = 65536  # points per message: 768 KiB, far below the server's message limit

Metadata = Sequence[Tuple[str, str]]
_Reply = TypeVar("_Reply")


def scan_chunks(header: ScanHeader, points: PointsLike,
                chunk_points: int = CHUNK_POINTS) -> Iterator[ScanChunk]:
    """The messages of one scan: the header with the first points, then the rest;
    end_of_scan on the last. The points are checked here, before the first
    message (ValueError, see `as_points`)."""
    return _chunks(header, as_points(points), chunk_points)


def _chunks(header: ScanHeader, xyz: "npt.NDArray[np.float32]",
            chunk_points: int = CHUNK_POINTS) -> Iterator[ScanChunk]:
    if chunk_points < 1:
        raise ValueError(f"chunk_points must be positive; got {chunk_points}")
    begin = 0
    while True:
        end = min(len(xyz), begin + chunk_points)
        chunk = pb.ScanChunk(points_xyz=pack(xyz[begin:end]), end_of_scan=end == len(xyz))
        if begin == 0:
            chunk.header.CopyFrom(header)
        yield chunk
        begin = end
        if begin >= len(xyz):
            return


def _read_file(path: str, what: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as error:
        raise ValueError(f"cannot read the {what} '{path}': {error.strerror}") from None


def retry_pushback_s(error: BaseException) -> Optional[float]:
    """The pause in seconds a RESOURCE_EXHAUSTED answer asks for (its
    grpc-retry-pushback-ms trailer), or None."""
    code = getattr(error, "code", None)
    if code is None or code() != grpc.StatusCode.RESOURCE_EXHAUSTED:
        return None
    for key, value in error.trailing_metadata() or ():  # type: ignore[attr-defined]
        if key == "grpc-retry-pushback-ms" and value.isdigit():
            return int(value) / 1000.0
    return None


class ResultStream:
    """The results of `Client.register_stream`, one per scan, in order. Also the
    gRPC call: `cancel()`, `code()`, `details()`, ... reach it.

    A scan the client refuses (its points fail `as_points`), or an error raised
    by the caller's iterable of scans, ends the stream there: the results of the
    scans before it come first, then that error is raised."""

    def __init__(self, call: Any, refused: List[BaseException]) -> None:
        self._call = call
        self._refused = refused

    def __iter__(self) -> "ResultStream":
        return self

    def __next__(self) -> RegistrationResult:
        try:
            return next(self._call)
        except StopIteration:
            if self._refused:
                raise self._refused[0] from None
            raise
        except grpc.RpcError as error:
            if self._refused:
                raise self._refused[0] from error
            raise

    def __getattr__(self, name: str) -> Any:
        return getattr(self._call, name)


class Client:
    """A channel to one r3pm server; its methods are the service's calls."""

    def __init__(self, address: str, timeout: Optional[float] = None, tls: bool = False,
                 tls_ca: Optional[str] = None, tls_cert: Optional[str] = None,
                 tls_key: Optional[str] = None, tls_server_name: Optional[str] = None,
                 token: Optional[str] = None) -> None:
        """`address`: host:port. `timeout`: each call's deadline in seconds (None:
        none). TLS when `tls` or any tls_* argument is given: the server's
        certificate is verified against the PEM file `tls_ca` (gRPC's default roots
        when None) and must name the host, or `tls_server_name`; `tls_cert` and
        `tls_key` (PEM files) are the client certificate for mutual TLS. `token`:
        the bearer token sent with every call as "authorization: Bearer <token>"."""
        if bool(tls_cert) != bool(tls_key):
            raise ValueError("tls_cert and tls_key go together (mutual TLS)")
        self._channel: grpc.Channel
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
        self._metadata: Optional[Metadata] = None
        if token is not None:
            token = token.strip()
            if not token:
                raise ValueError("the bearer token is empty")
            self._metadata = (("authorization", "Bearer " + token),)
        self._stub: Any = pb_grpc.RegistrationStub(self._channel)
        self._timeout = timeout

    def register(self, cad_id: str, xyz: PointsLike, request_id: str = "",
                 unit: int = pb.LENGTH_UNIT_UNSPECIFIED, overload_retries: int = 3,
                 **options: Any) -> RegistrationResult:
        """Registers one scan and returns its r3pm.v1.RegistrationResult
        (`transform_matrix(result)` is its 4x4 numpy transform).

        `xyz`: an (N, 3) numpy array (float32 or float64) or a sequence of
        (x, y, z); checked before anything is sent (ValueError naming the problem:
        shape, empty, NaN or infinite coordinates). `unit`: a pb.LENGTH_UNIT_* of
        the coordinates. `options`: fields of r3pm.v1.RegistrationOptions
        (iterations, points, tolerance, refine, coarse_method, seed,
        hypotheses=pb.HypothesisOptions(budget_ms=..), sensor_position=pb.Vector3(..),
        inspection=pb.InspectionOptions(bands=[..], tolerance=.., return_deviations=True):
        the aligned scan is then measured against the CAD surface, see `inspection`
        and `deviations`). A server at its in-flight limit answers
        RESOURCE_EXHAUSTED with a retry pushback; the call is then sent again after
        that pause, up to `overload_retries` times. Any other failure raises
        grpc.RpcError."""
        points = as_points(xyz)
        header = pb.ScanHeader(cad_id=cad_id, request_id=request_id, unit=unit,
                               options=pb.RegistrationOptions(**options),
                               expected_points=len(points))
        return self._with_pushback(
            lambda: self._stub.Register(_chunks(header, points), timeout=self._timeout,
                                        metadata=self._metadata),
            overload_retries)

    def identify(self, xyz: PointsLike, candidates: Sequence[str] = (), request_id: str = "",
                 unit: int = pb.LENGTH_UNIT_UNSPECIFIED, shortlist: int = 0, budget_ms: float = 0,
                 overload_retries: int = 3, **options: Any) -> IdentificationResult:
        """Which part a scan shows: registers it against the CAD models `candidates`
        (ids; empty: every model of the server's library) and returns the
        r3pm.v1.IdentificationResult. Its `cad_id` is the part found, empty when
        none is aligned (an unknown part); `candidates` ranks them, registered
        ones first (see `identification` for a dict).

        `shortlist`: candidates registered in full after the cheap pruning, 1..64
        (0: the server's default, 4). `budget_ms`: time for the whole
        identification (0: the server's, 400 ms); the client's timeout caps it.
        `xyz`, `unit`, `options` (every candidate's RegistrationOptions) and the
        overload retries are as for `register`."""
        if isinstance(candidates, (str, bytes)):
            raise ValueError(f"candidates must be a sequence of CAD ids, not one string "
                             f"({candidates!r}); pass [{candidates!r}]")
        points = as_points(xyz)
        header = pb.ScanHeader(request_id=request_id, unit=unit,
                               options=pb.RegistrationOptions(**options),
                               expected_points=len(points), candidate_cad_ids=list(candidates),
                               identification=pb.IdentificationOptions(shortlist=shortlist,
                                                                       budget_ms=budget_ms))
        return self._with_pushback(
            lambda: self._stub.IdentifyPart(_chunks(header, points), timeout=self._timeout,
                                            metadata=self._metadata),
            overload_retries)

    @staticmethod
    def _with_pushback(call: Callable[[], _Reply], overload_retries: int) -> _Reply:
        """`call()`, sent again after the pause an overloaded server asks for
        (RESOURCE_EXHAUSTED with a retry pushback), at most `overload_retries`
        times. `call` makes its messages anew each time: a stream is read once."""
        retries = max(overload_retries, 0)
        for attempt in range(retries + 1):
            try:
                return call()
            except grpc.RpcError as error:
                pause = retry_pushback_s(error)
                if attempt == retries or pause is None:
                    raise
                time.sleep(pause)
        raise AssertionError("unreachable")

    def register_stream(self, scans: Iterable[Tuple[str, PointsLike]]) -> ResultStream:
        """Registers (cad_id, xyz) pairs over one stream and yields their results
        in order; a scan the server cannot register gets a result with `failure`
        set and the stream goes on. Each scan's points are checked as the stream
        reaches it (see ResultStream for a refused one)."""
        refused: List[BaseException] = []

        def messages() -> Iterator[ScanChunk]:
            iterator = iter(scans)
            index = 0
            while True:
                # This runs on gRPC's thread, where an exception would only cancel the
                # call: it is kept for ResultStream to raise to the caller instead.
                try:
                    cad_id, xyz = next(iterator)
                    points = as_points(xyz, what=f"scan {index} ({cad_id!r})")
                except StopIteration:
                    return
                except Exception as error:  # noqa: BLE001 - handed to the caller
                    refused.append(error)
                    return
                yield from _chunks(pb.ScanHeader(cad_id=cad_id, expected_points=len(points)), points)
                index += 1

        call = self._stub.RegisterStream(messages(), timeout=self._timeout, metadata=self._metadata)
        return ResultStream(call, refused)

    def list_cad_models(self) -> ListCadModelsResponse:
        return self._stub.ListCadModels(pb.ListCadModelsRequest(), timeout=self._timeout,
                                        metadata=self._metadata)

    def server_info(self) -> ServerInfo:
        return self._stub.GetServerInfo(pb.GetServerInfoRequest(), timeout=self._timeout,
                                        metadata=self._metadata)

    def close(self) -> None:
        """Closes the channel; the client is unusable afterwards."""
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
