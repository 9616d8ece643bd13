"""Reading a RegistrationResult: its transform as numpy, and its verdict."""

from typing import Any, Dict, Union

import numpy as np
import numpy.typing as npt

from ._pb import pb

_VERDICTS = {pb.VERDICT_STATUS_ALIGNED: "aligned", pb.VERDICT_STATUS_AMBIGUOUS: "ambiguous",
             pb.VERDICT_STATUS_REJECTED: "rejected"}


def transform_matrix(result: Any) -> "npt.NDArray[np.float64]":
    """The 4x4 scan -> CAD transform, in the scan's unit, of a RegistrationResult
    (or of its `runner_up`, an Alternative, or of a Transform) as a float64 array:
    `cad_xyz = scan_xyz @ T[:3, :3].T + T[:3, 3]`.

    Raises ValueError when the message holds no transform (a failed scan of
    register_stream, whose `failure` is set)."""
    transform = result if hasattr(result, "matrix") else getattr(result, "transform", None)
    if transform is None:
        raise ValueError(f"transform_matrix takes a RegistrationResult, an Alternative or a "
                         f"Transform, not {type(result).__name__}")
    values = np.array(transform.matrix, dtype=np.float64)
    if values.size != 16:
        failure = getattr(result, "failure", None)
        why = (f": the scan failed ({failure.code_name}: {failure.message})"
               if failure is not None and failure.code_name else "")
        raise ValueError(f"the result holds no 4x4 transform ({values.size} values, not 16){why}")
    return values.reshape(4, 4)


def verdict(result: Any) -> Dict[str, Union[str, float]]:
    """The verdict of a RegistrationResult as the CLI's JSON gives it: {"status":
    "aligned" | "ambiguous" | "rejected", "score": .., "margin": ..}; status
    "unknown" when the server sent none (an older server)."""
    v = result.verdict
    return {"status": _VERDICTS.get(v.status, "unknown"), "score": v.score, "margin": v.margin}
