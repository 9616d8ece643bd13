#!/usr/bin/python3
"""End-to-end checks of the offline `r3pm` CLI on the bundled data.

Usage: cli_test.py R3PM_BINARY SOURCE_DIR CASE
"""
import json
import math
import os
import shutil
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


def case_batch():
    # --scan-dir: one line per scan in name order, each the result `--scan` gives for that
    # file; a bad file reported in its own line (the batch goes on, exit 1); a summary of
    # the verdicts; the CAD given by id.
    with tempfile.TemporaryDirectory() as d:
        scans = os.path.join(d, "scans")
        os.mkdir(scans)
        shutil.copy(SCAN, os.path.join(scans, "part0.ply"))
        for i, rz in [(1, 25), (2, 35)]:
            run("simulate-scan", "--mesh", CAD, "--seed", str(i), "--rz", str(rz), "-o",
                os.path.join(scans, f"part{i}.ply"))
        truncated = os.path.join(scans, "part3.ply")
        open(truncated, "wb").write(open(SCAN, "rb").read()[:700])
        open(os.path.join(scans, "notes.md"), "w").write("not a scan\n")
        cad_dir = os.path.join(SOURCE, "models/cad")
        common = ["register", "--cad", "angle_bracket", "--cad-dir", cad_dir, "--scan-dir", scans,
                  "--budget-ms", "60000"]
        jsonl = os.path.join(d, "results.jsonl")
        p = run(*common, "--out", jsonl, ok=False)
        assert p.returncode == 1, (p.returncode, p.stderr)
        lines = [json.loads(l) for l in open(jsonl)]
        assert [os.path.basename(l["scan"]) for l in lines] == ["part0.ply", "part1.ply", "part2.ply", "part3.ply"]
        assert "error" in lines[3] and "part3.ply" in lines[3]["error"], lines[3]
        for line in lines[:3]:
            assert line["cad"].endswith("angle_bracket.ply"), line["cad"]
            alone = json.loads(run("register", "--cad", CAD, "--scan", line["scan"], "--budget-ms", "60000",
                                   "--json").stdout)
            assert line["transform"] == alone["transform"] and line["verdict"] == alone["verdict"], line["scan"]
        truth = read_pose(POSE)  # the bundled sample is a scan of this part
        assert lines[0]["verdict"]["status"] == "aligned", lines[0]["verdict"]
        assert rre_deg(lines[0]["transform"], truth) < 3 and rte(lines[0]["transform"], truth) < 2
        verdicts = [l["verdict"]["status"] for l in lines[:3]]
        counts = ", ".join(f"{v} {verdicts.count(v)}" for v in ["aligned", "ambiguous", "rejected"])
        assert f"{counts}, failed 1" in p.stdout, (counts, p.stdout)
        assert "p50" in p.stdout and jsonl in p.stdout, p.stdout

        csv_path = os.path.join(d, "results.csv")
        run(*common, "--out", csv_path, ok=False)
        import csv
        rows = list(csv.DictReader(open(csv_path)))
        assert [r["status"] for r in rows] == ["ok", "ok", "ok", "error"], rows
        assert rows[0]["verdict"] == "aligned" and float(rows[0]["fitness"]) > 0.5, rows[0]
        assert float(rows[1]["r00"]) == lines[1]["transform"][0][0], (rows[1], lines[1]["transform"])
        assert "part3.ply" in rows[3]["error"], rows[3]

        os.remove(truncated)
        p = run(*common)  # all good: exit 0, JSON lines on stdout, the summary on stderr
        assert len(p.stdout.splitlines()) == 3 and "failed 0" in p.stderr, (p.stdout, p.stderr)
        p = run("register", "--cad", "no_such_part", "--cad-dir", cad_dir, "--scan-dir", scans, ok=False)
        assert "no_such_part" in p.stderr and "angle_bracket" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan-dir", scans, "--out", os.path.join(d, "r.txt"), ok=False)
        assert ".jsonl or .csv" in p.stderr, p.stderr
        p = run("register", "--cad", CAD, "--scan-dir", scans, "--scan", SCAN, ok=False)
        assert "excludes" in p.stderr, p.stderr
        empty = os.path.join(d, "empty")
        os.mkdir(empty)
        p = run("register", "--cad", CAD, "--scan-dir", empty, ok=False)
        assert "has no scan files" in p.stderr, p.stderr


{"register_json": case_register_json, "refine_from_guess": case_refine_from_guess, "bad_input": case_bad_input,
 "sample_and_info": case_sample_and_info, "depth_camera_frame": case_depth_camera_frame,
 "batch": case_batch}[CASE]()
print(f"cli {CASE}: 1 passed, 0 failed")
