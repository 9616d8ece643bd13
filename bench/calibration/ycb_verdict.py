#!/usr/bin/python3
"""Registers the real depth-camera views of the YCB-Video frames in the
development data with `r3pm register`, as a depth camera delivers them (the
object's label mask dilated by 8 pixels, back-projected in the camera frame,
metres), against the object's point model, and against another object's model
(a wrong part); prints each result's error and verdict as a Markdown table.

   bench/calibration/ycb_verdict.py R3PM_BINARY [../shared/data/ycb_video_frames]

The models are sparse point samples (0.7-2.7 mm apart), so distances to them
are inflated by up to half that spacing. Needs numpy, scipy and Pillow."""

import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image
from scipy import ndimage


def read_meta(base):
    lines = [l.split() for l in open(base + "-meta.txt").read().splitlines() if l.strip() and not l.startswith("#")]
    fields = {words[0]: words[1:] for words in lines if words[0] != "object"}
    factor = float(fields["factor_depth"][0])
    k = np.array([float(x) for x in fields["intrinsic_matrix"]]).reshape(3, 3)
    poses = {}
    for words in lines:
        if words[0] == "object":
            poses[int(words[1])] = np.array([float(x) for x in words[2:14]]).reshape(3, 4)
    return factor, k, poses


def write_xyz(path, points):
    np.savetxt(path, points, fmt="%.6f")


def rotation_error_deg(a, b):
    c = (np.trace(a @ b.T) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1, 1))))


def main():
    binary = sys.argv[1]
    root = sys.argv[2] if len(sys.argv) > 2 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "ycb_video_frames")
    classes = open(os.path.join(root, "classes.txt")).read().split()
    views = []
    for name in sorted(os.listdir(os.path.join(root, "data"))):
        if not name.endswith("-meta.txt"):
            continue
        base = os.path.join(root, "data", name[:-len("-meta.txt")])
        factor, k, poses = read_meta(base)
        depth = np.array(Image.open(base + "-depth.png")).astype(np.float64) / factor
        label = np.array(Image.open(base + "-label.png"))
        v, u = np.mgrid[0:depth.shape[0], 0:depth.shape[1]]
        for index, pose in poses.items():
            roi = ndimage.binary_dilation(label == index, iterations=8) & (depth > 0)
            z = depth[roi]
            scan = np.stack([(u[roi] - k[0, 2]) * z / k[0, 0], (v[roi] - k[1, 2]) * z / k[1, 1], z], axis=1)
            views.append((os.path.basename(base), classes[index - 1], scan, pose))
    print("| frame | object | points | RRE ° | RTE mm | verdict | score | seen share | wrong part: verdict (score) | ms |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for i, (frame, cls, scan, pose) in enumerate(views):
            scan_path = os.path.join(tmp, f"{frame}-{cls}.xyz")
            write_xyz(scan_path, scan)
            results = []
            other = views[(i + 1) % len(views)][1]
            for model in (cls, other):
                cad = os.path.join(tmp, model + ".xyz")
                if not os.path.exists(cad):
                    write_xyz(cad, np.loadtxt(os.path.join(root, "models", model, "points.xyz"))[:, :3])
                run = subprocess.run([binary, "register", "--cad", cad, "--scan", scan_path, "--scan-unit", "m",
                                      "--cad-unit", "m", "--json"], capture_output=True, text=True)
                if run.returncode != 0:
                    results.append({"error": run.stderr.strip()})
                    continue
                results.append(json.loads(run.stdout))
            own, wrong = results
            if "error" in own:
                print(f"| {frame} | {cls} | {len(scan)} | error: {own['error']} | | | | | | |")
                continue
            t = np.array(own["transform"])
            truth = np.eye(4)
            truth[:3, :3], truth[:3, 3] = pose[:, :3].T, -pose[:, :3].T @ pose[:, 3]  # camera -> model
            rre = rotation_error_deg(t[:3, :3], truth[:3, :3])
            # The model centre's position in the camera frame: the error a user sees.
            rte = np.linalg.norm(np.linalg.inv(t)[:3, 3] - pose[:, 3]) * 1000
            v = own["verdict"]
            seen = "n/a" if v["seen_share"] is None else f"{v['seen_share']:.2f}"
            w = "error" if "error" in wrong else f"{wrong['verdict']['status']} ({wrong['verdict']['score']:.2f})"
            print(f"| {frame} | {cls} | {len(scan)} | {rre:.1f} | {rte:.1f} | {v['status']} | {v['score']:.2f} | "
                  f"{seen} | {w} | {own['times_ms']['total']:.0f} |")


if __name__ == "__main__":
    main()
