"""Reading results: a transform as numpy, a verdict, an inspection and an
identification as the CLI's JSON gives them."""

import math
from typing import Any, Dict, List, Optional, Union

import numpy as np
import numpy.typing as npt

from ._pb import IdentificationResult, Inspection, pb

_VERDICTS = {pb.VERDICT_STATUS_ALIGNED: "aligned", pb.VERDICT_STATUS_AMBIGUOUS: "ambiguous",
             pb.VERDICT_STATUS_REJECTED: "rejected"}
_REFERENCES = {pb.INSPECTION_REFERENCE_MESH: "mesh", pb.INSPECTION_REFERENCE_POINTS: "points"}
# The words of `r3pm identify` (core ToString(CandidateStage)).
_STAGES = {pb.CANDIDATE_STAGE_PRUNED_BY_SIZE: "pruned-by-size",
           pb.CANDIDATE_STAGE_PRUNED_BY_SHAPE: "pruned-by-shape",
           pb.CANDIDATE_STAGE_NOT_REACHED: "not-reached",
           pb.CANDIDATE_STAGE_REGISTERED: "registered", pb.CANDIDATE_STAGE_FAILED: "failed"}


def transform_matrix(result: Any) -> "npt.NDArray[np.float64]":
    """The 4x4 scan -> CAD transform, in the scan's unit, of a RegistrationResult
    (or of its `runner_up`, an Alternative, of an IdentificationCandidate, or of a
    Transform) as a float64 array: `cad_xyz = scan_xyz @ T[:3, :3].T + T[:3, 3]`.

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
               if failure is not None and getattr(failure, "code_name", "") else "")
        raise ValueError(f"the result holds no 4x4 transform ({values.size} values, not 16){why}")
    return values.reshape(4, 4)


def verdict(result: Any) -> Dict[str, Union[str, float]]:
    """The verdict of a RegistrationResult as the CLI's JSON gives it: {"status":
    "aligned" | "ambiguous" | "rejected", "score": .., "margin": ..}; status
    "unknown" when the server sent none (an older server)."""
    v = result.verdict
    return {"status": _VERDICTS.get(v.status, "unknown"), "score": v.score, "margin": v.margin}


def _inspection_of(result: Any) -> Inspection:
    """The Inspection message of a RegistrationResult (or the message itself)."""
    if hasattr(result, "deviations_f32"):
        return result
    if not hasattr(result, "inspection"):
        raise ValueError(f"takes a RegistrationResult or an Inspection, not {type(result).__name__}")
    if not result.HasField("inspection"):
        raise ValueError("the result holds no inspection: register with "
                         "inspection=pb.InspectionOptions(...) to have the scan inspected")
    return result.inspection


def deviations(result: Any) -> "npt.NDArray[np.float32]":
    """Every received point's deviation from the CAD surface, in the result's unit
    and the order the points were sent (signed for a mesh, positive outside; NaN
    for a point that was not finite), as a float32 array, from a
    RegistrationResult or its Inspection.

    Raises ValueError when the result holds none: register with
    inspection=pb.InspectionOptions(return_deviations=True)."""
    message = _inspection_of(result)
    data = message.deviations_f32
    if not data:
        raise ValueError("the inspection holds no per-point deviations: ask for them with "
                         "inspection=pb.InspectionOptions(return_deviations=True)")
    if len(data) % 4:
        raise ValueError(f"inspection.deviations_f32 has {len(data)} bytes, not a whole number of "
                         f"float32 values")
    # Little-endian on the wire; a writable native copy for the caller.
    return np.frombuffer(data, dtype="<f4").astype(np.float32)


def inspection(result: Any) -> Dict[str, Any]:
    """The inspection of a RegistrationResult (or an Inspection) as the CLI's JSON
    gives it: {"reference": "mesh" | "points", "inspected_points",
    "unrelated_points", "max_deviation", "deviation": {"mean", "std", "min",
    "max", "p50", "p90", "p95", "p99"}, "bands": [{"limit", "points", "share"}],
    "tolerance", "out_of_tolerance_points", "coverage", "coverage_radius"};
    lengths in the result's unit. Raises ValueError when it holds none."""
    i = _inspection_of(result)
    return {
        "reference": _REFERENCES.get(i.reference, "unknown"),
        "inspected_points": int(i.inspected_points),
        "unrelated_points": int(i.unrelated_points),
        "max_deviation": i.max_deviation,
        "deviation": {"mean": i.deviation_mean, "std": i.deviation_std, "min": i.deviation_min,
                      "max": i.deviation_max, "p50": i.deviation_p50, "p90": i.deviation_p90,
                      "p95": i.deviation_p95, "p99": i.deviation_p99},
        "bands": [{"limit": b.limit, "points": int(b.points), "share": b.share} for b in i.bands],
        "tolerance": i.tolerance,
        "out_of_tolerance_points": int(i.out_of_tolerance_points),
        "coverage": i.coverage,
        "coverage_radius": i.coverage_radius,
    }


def _finite_or_none(value: float) -> Optional[float]:
    # A candidate pruned by size has an infinite distance; JSON has no infinity
    # (the CLI writes null).
    return value if math.isfinite(value) else None


def identification(result: IdentificationResult) -> Dict[str, Any]:
    """An IdentificationResult as `r3pm identify --json` gives it: {"cad_id": the
    part found, or None (unknown), "candidates": [{"cad_id", "stage"
    ("registered", "failed", "not-reached", "pruned-by-shape", "pruned-by-size"),
    "shape_distance" (None when infinite), "score", "verdict", "transform" (4x4
    nested lists, scan -> CAD), "fitness"; the last four None unless registered;
    "failure" when it failed}], "times_ms": {"prune", "register", "total"}}."""
    candidates: List[Dict[str, Any]] = []
    for c in result.candidates:
        registered = c.stage == pb.CANDIDATE_STAGE_REGISTERED
        entry: Dict[str, Any] = {
            "cad_id": c.cad_id,
            "stage": _STAGES.get(c.stage, "unknown"),
            "shape_distance": _finite_or_none(c.shape_distance),
            "score": c.score if registered else None,
            "verdict": _VERDICTS.get(c.verdict, "unknown") if registered else None,
            "transform": transform_matrix(c).tolist() if registered else None,
            "fitness": c.fitness if registered else None,
        }
        if c.failure:
            entry["failure"] = c.failure
        candidates.append(entry)
    return {"cad_id": result.cad_id or None, "candidates": candidates,
            "times_ms": {"prune": result.prune_ms, "register": result.register_ms,
                         "total": result.total_ms}}
