#!/usr/bin/python3
"""r3pm-bench as a user runs it: a tiny P2 run on generated parts writes a JSON
report with the documented keys and a Markdown table, a tiny P4 run too, the
Open3D baselines with --export-pairs on one P1 pair; bad arguments exit 2."""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

bench, source = sys.argv[1], Path(sys.argv[2])
KEYS = ["rre_mean", "rre_std", "rte_mean", "rte_std", "chamfer_mean", "fitness_loose", "inlier_rmse_loose",
        "fitness_tight", "inlier_rmse_tight", "success_rate", "time_ms_median", "time_ms_p90", "stage_ms"]

with tempfile.TemporaryDirectory() as tmp:
    out, md = Path(tmp) / "p2.json", Path(tmp) / "p2.md"
    run = subprocess.run([bench, "--protocol", "p2", "--data", "generated:2000000:2", "--seeds", "2",
                          "--methods", "gicp,r3pm+gicp,r3pm,icp", "--json", str(out), "--markdown", str(md),
                          "--dump", str(Path(tmp) / "dump")], capture_output=True, text=True, timeout=280)
    assert run.returncode == 0, run.stderr
    report = json.loads(out.read_text())
    assert report["protocol"] == "p2" and report["pairs"] == 4, report
    assert list(report["methods"]) == ["r3pm", "r3pm+gicp", "icp", "gicp"], list(report["methods"])
    for name, m in report["methods"].items():
        missing = [k for k in KEYS if k not in m]
        assert not missing, (name, missing)
        assert 0.0 <= m["success_rate"] <= 1.0 and m["pairs"] == 4, (name, m)
    assert len(report["per_pair"]) == 16
    assert "| r3pm+gicp |" in md.read_text()
    for f in ["source.ply", "target.ply", "aligned.ply"]:
        assert (Path(tmp) / "dump" / f).stat().st_size > 0, f
    # The report's plots are drawn from these files.
    plots = source / "bench" / "plots.py"
    for args in (["success", "s.png", str(out)], ["timing", "t.png", str(out)], ["pair", "p.png", str(Path(tmp) / "dump")]):
        args[1] = str(Path(tmp) / args[1])
        run = subprocess.run(["/usr/bin/python3", str(plots)] + args, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0 and Path(args[1]).stat().st_size > 10000, (args, run.stderr)

    # P4: depth-camera frames at any pose, reported as such.
    out4, md4 = Path(tmp) / "p4.json", Path(tmp) / "p4.md"
    run = subprocess.run([bench, "--protocol", "p4", "--data", "generated:2000000:2", "--methods", "r3pm",
                          "--json", str(out4), "--markdown", str(md4)], capture_output=True, text=True, timeout=280)
    assert run.returncode == 0, run.stderr
    report = json.loads(out4.read_text())
    assert report["protocol"] == "p4" and report["pairs"] == 2, report
    assert "any pose" in md4.read_text(), md4.read_text()

    # The Open3D baselines, and every pair exported with each method's estimate.
    out1, export = Path(tmp) / "p1.json", Path(tmp) / "pairs"
    run = subprocess.run([bench, "--protocol", "p1", "--data", "generated:2000002:1", "--methods",
                          "open3d-fgr+icp@0.05,open3d-ransac+icp@0.025", "--json", str(out1),
                          "--export-pairs", str(export)], capture_output=True, text=True, timeout=280)
    assert run.returncode == 0, run.stderr
    report = json.loads(out1.read_text())
    assert list(report["methods"]) == ["open3d-ransac+icp@0.025", "open3d-fgr+icp@0.05"], list(report["methods"])
    for name, m in report["methods"].items():
        assert set(m["stage_ms"]) == {"features", "global", "icp"}, (name, m["stage_ms"])
    exported = json.loads((export / "pairs.json").read_text())
    [pair] = exported["pairs"]
    assert sorted(pair["estimates"]) == sorted(report["methods"]), pair["estimates"]
    assert all(len(t) == 16 for t in list(pair["estimates"].values()) + pair["ground_truth"]), pair
    for f in ["source.ply", "target.ply"]:
        assert (export / pair["dir"] / f).stat().st_size > 1000, f

for bad, needle in [(["--protocol", "p9", "--data", "x"], "p9"),
                    (["--protocol", "p1", "--data", "/nonexistent"], "not a directory"),
                    (["--protocol", "p3", "--data", "/nonexistent.json"], "cannot open manifest"),
                    (["--protocol", "p2", "--data", "generated", "--methods", "magic"], "unknown method")]:
    run = subprocess.run([bench] + bad, capture_output=True, text=True, timeout=60)
    assert run.returncode != 0 and needle in run.stderr, (bad, run.returncode, run.stderr)
print("ok")
