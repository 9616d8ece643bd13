#!/usr/bin/python3
"""End-to-end checks of the offline `r3pm` CLI on the bundled data.

Usage: cli_test.py R3PM_BINARY SOURCE_DIR CASE
"""
import json
import math
import os
import subprocess
import sys
import tempfile

R3PM, SOURCE, CASE = sys.argv[1], sys.argv[2], sys.argv[3]
CAD = os.path.join(SOURCE, "models/cad/angle_bracket.ply")
SCAN = os.path.join(SOURCE, "models/samples/angle_bracket_scan.ply")
POSE = os.path.join(SOURCE, "models/samples/angle_bracket_scan.pose.txt")


def run(*args, ok=True):
    p = subprocess.run([R3PM, *args], capture_output=True, text=True, timeout=300)
    if ok and p.returncode != 0:
        sys.exit(f"r3pm {' '.join(args)} failed ({p.returncode}): {p.stderr}")
    if not ok and p.returncode == 0:
        sys.exit(f"r3pm {' '.join(args)} should have failed: {p.stdout}")
    return p


def read_pose(path):
    rows = [list(map(float, l.split())) for l in open(path) if l.strip() and not l.startswith("#")]
    assert len(rows) == 4 and all(len(r) == 4 for r in rows), path
    return rows


def rre_deg(a, b):
    tr = sum(a[i][k] * b[i][k] for i in range(3) for k in range(3))  # tr(A B^T)
    return math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1) / 2))))


def rte(a, b):
    return math.sqrt(sum((a[i][3] - b[i][3]) ** 2 for i in range(3)))


def check_rigid(t):
    for i in range(3):
        for k in range(3):
            dot = sum(t[r][i] * t[r][k] for r in range(3))
            assert abs(dot - (1.0 if i == k else 0.0)) < 1e-6, t
    assert t[3] == [0, 0, 0, 1], t


def case_register_json():
    out = json.loads(run("register", "--cad", CAD, "--scan", SCAN, "--json").stdout)
    for key in ["transform", "fitness", "inlier_rmse", "inlier_rmse_defined", "chamfer", "tolerance", "inliers",
                "points_received", "non_finite_dropped", "points_used", "times_ms", "model_version"]:
        assert key in out, key
    check_rigid(out["transform"])
    assert out["points_received"] > 1000 and out["non_finite_dropped"] == 0
    assert out["points_used"] == 512
    for stage in ["preprocess", "coarse", "hypotheses", "fine", "evaluate", "total"]:
        assert out["times_ms"][stage] >= 0
    assert 0 <= out["fitness"] <= 1
    # The sample is a scan of this part: aligned, with a margin over any other placement.
    verdict = out["verdict"]
    assert verdict["status"] == "aligned", verdict
    assert 0 <= verdict["margin"] <= verdict["score"] <= 1, verdict
    record = out["hypotheses"]
    assert record["tried"] >= 1 and record["sources"][0]["source"] == "network", record
    assert record["winner"] in [s["source"] for s in record["sources"]], record
    assert record["verification_tolerance"] >= out["tolerance"], record


def case_refine_from_guess():
    # GICP alone from a guess 8 degrees off the truth recovers the ground truth.
    gt = read_pose(POSE)
    c, s = math.cos(math.radians(8)), math.sin(math.radians(8))
    rz = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    guess = [[sum(rz[i][j] * gt[j][k] for j in range(3)) for k in range(3)] + [gt[i][3] + 1.0] for i in range(3)]
    guess.append([0, 0, 0, 1])
    with tempfile.TemporaryDirectory() as d:
        guess_file = os.path.join(d, "guess.txt")
        with open(guess_file, "w") as f:
            f.write("# 4x4 guess\n" + "\n".join(" ".join(repr(v) for v in row) for row in guess) + "\n")
        aligned = os.path.join(d, "aligned.ply")
        out = json.loads(run("register", "--cad", CAD, "--scan", SCAN, "--coarse", "none", "--initial-guess",
                             guess_file, "--out", aligned, "--json").stdout)
        assert os.path.getsize(aligned) > 1000
    t = out["transform"]
    assert rre_deg(t, gt) < 1.0, (rre_deg(t, gt), t)
    assert rte(t, gt) < 0.5, (rte(t, gt), t)  # mm, on a ~90 mm part
    assert out["fitness"] > 0.8, out["fitness"]


def case_bad_input():
    with tempfile.TemporaryDirectory() as d:
        garbage = os.path.join(d, "garbage.ply")
        open(garbage, "wb").write(b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                                   b"property float z\nend_header\n1 2 3\n4 5\n")
        p = run("register", "--cad", CAD, "--scan", garbage, ok=False)
        errors = [l for l in p.stderr.splitlines() if "error" in l]
        assert len(errors) == 1 and "garbage.ply" in errors[0], p.stderr
        p = run("register", "--cad", CAD, "--scan", SCAN, "--coarse", "magic", ok=False)
        assert "magic" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan", SCAN, "--iterations", "0", ok=False)
        assert "iterations" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan", SCAN, "--budget-ms", "-1", ok=False)
        assert "--budget-ms" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan", SCAN, "--hypotheses", "network,magic", ok=False)
        assert "unknown hypothesis source 'magic'" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan", SCAN, "--sensor", "1,2", ok=False)
        assert "--sensor needs three comma-separated numbers" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan", SCAN, "--sensor", "1,x,2", ok=False)
        assert "'x' is not a number" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan", os.path.join(d, "missing.ply"), ok=False)
        assert "missing.ply" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan", SCAN, "--model", os.path.join(d, "none.r3w"), ok=False)
        assert "none.r3w" in p.stderr, p.stderr


def case_sample_and_info():
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "cloud.ply")
        p = run("sample", "--mesh", CAD, "-n", "1000", "-o", out)
        assert "1000 points" in p.stdout, p.stdout
        weights = os.path.join(SOURCE, "models/r3pm-default.r3w")
        if os.path.exists(weights):
            info = json.loads(run("info", "--model", weights, "--json").stdout)
            assert info["checksum"].startswith("sha256:"), info
            local = info["local_widths"][-1] if info["local_widths"] else 0
            assert info["feature_dim"] == info["phi_widths"][-1] + local, info
            sizes = [math.prod(t["shape"]) for t in info["tensors"]]
            assert info["parameters"] == sum(sizes) > 0, info
        p = run("info", "--model", out, ok=False)  # a PLY is not a weights file
        assert "cloud.ply" in p.stderr, p.stderr


def case_depth_camera_frame():
    # A simulated depth-camera frame and its truth: under the written pose the frame
    # lies on the part (evaluated by register with both stages off).
    with tempfile.TemporaryDirectory() as d:
        frame, pose = os.path.join(d, "frame.ply"), os.path.join(d, "pose.txt")
        p = run("simulate-scan", "--mesh", CAD, "--sensor", "depth-camera", "--seed", "4", "-o", frame,
                "--pose-out", pose)
        assert "camera at 0." in p.stdout, p.stdout
        check_rigid(read_pose(pose))
        out = json.loads(run("register", "--cad", CAD, "--scan", frame, "--coarse", "none", "--refine", "none",
                             "--initial-guess", pose, "--json").stdout)
        assert out["points_received"] > 500, out["points_received"]
        assert out["fitness"] > 0.5, out["fitness"]  # depth noise and edges: never all within 1 %
        run("simulate-scan", "--mesh", CAD, "--sensor", "depth-camera", "--distance-min", "0.01", "-o", frame,
            ok=False)


{"register_json": case_register_json, "refine_from_guess": case_refine_from_guess, "bad_input": case_bad_input,
 "sample_and_info": case_sample_and_info, "depth_camera_frame": case_depth_camera_frame}[CASE]()
print(f"cli {CASE}: 1 passed, 0 failed")
