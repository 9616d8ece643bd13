#!/usr/bin/python3
"""Checks r3pm-bench's Open3D baselines (bench/open3d_baselines.cpp) against the
same recipe written in Open3D's own Python, on the pairs a bench run exported:

   r3pm-bench --protocol p1 ... --methods open3d-fgr+icp@0.05,open3d-ransac+icp@0.05 \\
              --export-pairs DIR
   /usr/bin/python3 bench/calibration/open3d_reference.py DIR

For each pair and each open3d method the bench ran, the recipe runs here on the
same points (the exported float32 PLY), with the same voxel, the same seed of
Open3D's random engine and one OpenMP thread; the report gives the largest
difference of the two 4x4 transforms and each side's success (RRE < 5 deg and
RTE < 0.05 against the closest listed pose). FGR is deterministic and RANSAC
too for a seed on one thread, so both should agree to rounding.

Needs Debian's python3-open3d (0.16), hence /usr/bin/python3."""

import json
import math
import os
import sys

os.environ["OMP_NUM_THREADS"] = "1"  # before Open3D loads libgomp: as the bench's runs

import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402

reg = o3d.pipelines.registration


def prepare(pcd, voxel):
    down = pcd.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    fpfh = reg.compute_fpfh_feature(down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
    return down, fpfh


def register(method, source, target, seed):
    name, fraction = method.split("@")
    diagonal = np.linalg.norm(target.get_max_bound() - target.get_min_bound())
    voxel = float(fraction) * diagonal
    src, src_fpfh = prepare(source, voxel)
    tgt, tgt_fpfh = prepare(target, voxel)
    o3d.utility.random.seed(seed)
    if name == "open3d-ransac+icp":
        distance = 1.5 * voxel
        coarse = reg.registration_ransac_based_on_feature_matching(
            src, tgt, src_fpfh, tgt_fpfh, False, distance, reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(distance)],
            reg.RANSACConvergenceCriteria(100000, 0.999))
    elif name == "open3d-fgr+icp":
        coarse = reg.registration_fgr_based_on_feature_matching(
            src, tgt, src_fpfh, tgt_fpfh,
            reg.FastGlobalRegistrationOption(maximum_correspondence_distance=0.5 * voxel))
    else:
        raise ValueError(method)
    fine = reg.registration_icp(src, tgt, 0.4 * voxel, coarse.transformation,
                                reg.TransformationEstimationPointToPlane())
    return fine.transformation


def success(estimate, poses):
    best = math.inf
    for pose in poses:
        c = np.clip((np.trace(pose[:3, :3] @ estimate[:3, :3].T) - 1) / 2, -1, 1)
        rre, rte = math.degrees(math.acos(c)), np.linalg.norm(pose[:3, 3] - estimate[:3, 3])
        best = min(best, 0 if rre < 5 and rte < 0.05 else 1)
    return best == 0


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    root = sys.argv[1]
    exported = json.load(open(os.path.join(root, "pairs.json")))
    print(f"Open3D {o3d.__version__}; pairs from: {exported['command']}")
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    tally = {}
    for pair in exported["pairs"]:
        source = o3d.io.read_point_cloud(os.path.join(root, pair["dir"], "source.ply"))
        target = o3d.io.read_point_cloud(os.path.join(root, pair["dir"], "target.ply"))
        poses = [np.array(p).reshape(4, 4) for p in pair["ground_truth"]]
        for method, values in pair["estimates"].items():
            if not method.startswith("open3d-"):
                continue
            cpp = np.array(values).reshape(4, 4)
            python = register(method, source, target, pair["open3d_seed"])
            diff = float(np.abs(cpp - python).max())
            ok_cpp, ok_py = success(cpp, poses), success(python, poses)
            t = tally.setdefault(method, {"pairs": 0, "cpp": 0, "python": 0, "max_diff": 0.0, "same": 0})
            t["pairs"] += 1
            t["cpp"] += ok_cpp
            t["python"] += ok_py
            t["max_diff"] = max(t["max_diff"], diff)
            t["same"] += diff < 1e-6
            print(f"{pair['name']:40s} {method:24s} max |C++ - Python| {diff:.2e}  success C++ {ok_cpp:d} Python {ok_py:d}")
    print()
    print("| method | pairs | same transform (1e-6) | largest difference | success C++ | success Python |")
    print("|---|---|---|---|---|---|")
    for method, t in tally.items():
        print(f"| {method} | {t['pairs']} | {t['same']} | {t['max_diff']:.2e} | {t['cpp']} | {t['python']} |")


if __name__ == "__main__":
    main()
