"""Python client of the r3pm registration service (API: proto/r3pm/v1).

    import numpy as np, r3pm_client
    client = r3pm_client.Client("localhost:50051")
    result = client.register("angle_bracket", np.asarray(r3pm_client.read_points("scan.ply")))
    T = r3pm_client.transform_matrix(result)   # (4, 4) float64, scan -> CAD frame

`result` is the r3pm.v1.RegistrationResult message: result.fitness,
result.inlier_rmse, result.chamfer_distance, ... (figures for the whole scan);
whether to trust it:
r3pm_client.verdict(result) -> {"status": "aligned" | "ambiguous" | "rejected",
"score": .., "margin": ..}. With inspection=r3pm_client.pb.InspectionOptions(...)
the scan is also measured against the CAD surface: r3pm_client.inspection(result)
(a dict of its statistics) and r3pm_client.deviations(result) (per point, with
return_deviations=True). client.identify(points, candidates=[...]) says which
part a scan shows: r3pm_client.identification(result). Points are an (N, 3)
numpy array or a sequence of (x, y, z), checked before they are sent
(ValueError). `r3pm_client.pb` is the generated message module (options, enums).

Command line: python3 -m r3pm_client --server HOST:PORT register --cad ID SCAN
[--inspect] [--json] | identify SCAN [--candidates A,B] [--json] | list | info
(TLS: --tls-ca CA.pem [--tls-cert C.pem --tls-key K.pem] [--tls-server-name NAME]
[--token-file FILE] or R3PM_TOKEN, as for r3pm-client).
"""

from ._pb import pb, pb_grpc
from .cli import main
from .client import CHUNK_POINTS, Client, ResultStream, retry_pushback_s, scan_chunks
from .points import PointsLike, as_points, read_points
from .results import deviations, identification, inspection, transform_matrix, verdict

__version__ = "0.1.0"

__all__ = ["CHUNK_POINTS", "Client", "PointsLike", "ResultStream", "as_points", "deviations",
           "identification", "inspection", "main", "pb", "pb_grpc", "read_points", "retry_pushback_s",
           "scan_chunks", "transform_matrix", "verdict"]
