#!/usr/bin/env python3
"""r3pm-train as a user runs it: train the context variant, fine-tune from its
file (the architecture comes from the file), the errors of a mismatch, and a
diverging run that leaves its last checkpoint intact.

Usage: train_cli_test.py R3PM_TRAIN R3PM
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

TRAIN, R3PM = sys.argv[1], sys.argv[2]
TINY = ["--generated", "4", "--part-resolution", "16", "--val-shapes", "2", "--points", "32",
        "--batch", "2", "--threads", "1", "--log-every", "1", "--validate-every", "2"]


def run(*args, expect=0):
    p = subprocess.run([*args], capture_output=True, text=True, timeout=600)
    if p.returncode != expect:
        sys.exit(f"{' '.join(args)}: exit {p.returncode}, expected {expect}\n{p.stdout}\n{p.stderr}")
    return p


def info(path):
    return json.loads(run(R3PM, "info", "--model", str(path), "--json").stdout)


with tempfile.TemporaryDirectory() as tmp:
    tmp = Path(tmp)
    run(TRAIN, "--out", str(tmp / "base"), "--variant", "context", "--steps", "3",
        "--export", str(tmp / "base.r3w"), *TINY)
    base = info(tmp / "base.r3w")
    assert base["variant"] == "context", base
    assert base["local_widths"] == [5, 64, 64, 128], base
    assert base["local_neighbors"] == 16 and base["feature_dim"] == 64 + 128, base
    assert any(t["name"] == "local.0.weight" for t in base["tensors"]), base["tensors"]

    # Fine-tuning without --variant continues the file's network.
    out = run(TRAIN, "--out", str(tmp / "tuned"), "--init", str(tmp / "base.r3w"), "--steps", "2",
              "--export", str(tmp / "tuned.r3w"), *TINY).stdout
    assert "initialised from" in out, out
    assert info(tmp / "tuned.r3w")["variant"] == "context"

    # The descriptor term: logged, validated by its hit rate, recorded in the file.
    out = run(TRAIN, "--out", str(tmp / "desc"), "--init", str(tmp / "base.r3w"), "--steps", "2",
              "--descriptor-loss", "0.5", "--export", str(tmp / "desc.r3w"), *TINY).stdout
    assert "desc " in out and "descriptor hits" in out, out
    meta = info(tmp / "desc.r3w")["metadata"]
    assert meta["loss"]["descriptor"] == 0.5, meta
    err = run(TRAIN, "--out", str(tmp / "desc"), "--descriptor-loss", "-1", "--steps", "1", *TINY, expect=105).stderr
    assert "--descriptor-loss" in err, err

    # Resuming does too, and asking for another network is refused by name.
    run(TRAIN, "--out", str(tmp / "tuned"), "--resume", "--steps", "3", *TINY)
    err = run(TRAIN, "--out", str(tmp / "other"), "--init", str(tmp / "base.r3w"), "--variant", "paper",
              "--steps", "1", *TINY, expect=2).stderr
    assert "different network" in err and "variant: paper vs context" in err, err
    err = run(TRAIN, "--out", str(tmp / "bad"), "--variant", "ppf", "--steps", "1", *TINY, expect=2).stderr
    assert "unknown network variant 'ppf'" in err, err
    # A run that diverges names the step and leaves the last good checkpoint as it was.
    run(TRAIN, "--out", str(tmp / "div"), "--variant", "paper", "--steps", "2", *TINY)
    good = (tmp / "div" / "checkpoint.r3w").read_bytes()
    err = run(TRAIN, "--out", str(tmp / "div"), "--resume", "--steps", "10", "--lr", "1e8", *TINY,
              expect=2).stderr
    assert "training diverged at step 4" in err, err
    assert (tmp / "div" / "checkpoint.r3w").read_bytes() == good
    assert json.loads((tmp / "div" / "state.json").read_text())["step"] == 2
print("ok")
