#!/usr/bin/python3
"""PNG plots from r3pm-bench's JSON reports (Debian's python3-matplotlib).

  bench/plots.py success  OUT.png  REPORT.json...          success rate vs initial rotation, per method
  bench/plots.py timing   OUT.png  REPORT.json...          time per pair vs network points (one report per N)
  bench/plots.py pair     OUT.png  DUMP_DIR                one registration before / after (r3pm-bench --dump)
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display on servers and CI
import matplotlib.pyplot as plt  # noqa: E402

ORDER = ["r3pm", "r3pm+gicp", "icp", "gicp", "fpfh+gicp", "open3d-ransac+icp@0.05", "open3d-ransac+icp@0.025",
         "open3d-fgr+icp@0.05", "open3d-fgr+icp@0.025"]


def load(paths):
    reports = []
    for p in paths:
        with open(p) as f:
            reports.append(json.load(f))
    return reports


def success_vs_rotation(out, reports, bin_deg=15):
    hits = defaultdict(lambda: defaultdict(lambda: [0, 0]))  # method -> bin -> [ok, n]
    for r in reports:
        for p in r["per_pair"]:
            b = int(p["initial_rotation_deg"] // bin_deg) * bin_deg
            cell = hits[p["method"]][b]
            cell[0] += bool(p["success"])
            cell[1] += 1
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for m in [m for m in ORDER if m in hits]:
        bins = sorted(hits[m])
        ax.plot([b + bin_deg / 2 for b in bins], [100.0 * hits[m][b][0] / hits[m][b][1] for b in bins],
                marker="o", label=m)
    protocols = ", ".join(sorted({r["protocol"] for r in reports}))
    ax.set(xlabel="initial rotation angle (deg, bin centre)", ylabel="success rate (%)", ylim=(-2, 102),
           title=f"Success (RRE < 5 deg, RTE < 0.05, closest valid pose) vs. initial rotation: {protocols}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def timing_vs_points(out, reports):
    series = defaultdict(list)  # method -> [(points, median ms, p90 ms)]
    for r in reports:
        n = r.get("network_points")
        if n is None:
            raise SystemExit(f"{r.get('command', '?')}: report has no network_points")
        for m, s in r["methods"].items():
            series[m].append((n, s["time_ms_median"], s["time_ms_p90"]))
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for m in [m for m in ORDER if m in series]:
        pts = sorted(series[m])
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts],
                    yerr=[[0] * len(pts), [p[2] - p[1] for p in pts]], marker="o", capsize=3, label=m)
    ax.set(xscale="log", yscale="log", xlabel="network points N (r3pm); baselines use their own sampling",
           ylabel="time per pair, ms (median, bar to p90)", title="Time per pair vs. points")
    ax.set_xticks(sorted({p[0] for s in series.values() for p in s}))
    ax.get_xaxis().set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def read_ply_points(path):
    with open(path, "rb") as f:
        header, count, binary = [], 0, False
        while True:
            line = f.readline().decode("ascii").strip()
            header.append(line)
            if line.startswith("element vertex"):
                count = int(line.split()[2])
            if line.startswith("format"):
                binary = "binary_little_endian" in line
            if line == "end_header":
                break
        props = [h for h in header if h.startswith("property")]
        if binary:
            import struct
            size = {"float": 4, "double": 8}
            fmt = "<" + "".join("f" if p.split()[1] == "float" else "d" for p in props)
            stride = sum(size[p.split()[1]] for p in props)
            data = f.read(stride * count)
            return [struct.unpack_from(fmt, data, i * stride)[:3] for i in range(count)]
        return [tuple(map(float, f.readline().split()[:3])) for _ in range(count)]


def pair_picture(out, dump):
    dump = Path(dump)
    src, tgt, ali = (read_ply_points(dump / n) for n in ("source.ply", "target.ply", "aligned.ply"))
    fig = plt.figure(figsize=(10, 4.6))
    # One box for both views, so "before" and "after" are drawn at the same scale.
    everything = src + tgt + ali
    lo = [min(p[k] for p in everything) for k in range(3)]
    hi = [max(p[k] for p in everything) for k in range(3)]
    for i, (title, moving) in enumerate((("before", src), ("after r3pm+gicp", ali))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        ax.scatter(*zip(*tgt), s=1, c="tab:gray", alpha=0.35, label="target (CAD)")
        ax.scatter(*zip(*moving), s=2, c="tab:red", label="scan")
        ax.set_title(title)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_axis_off()
        if i == 0:
            ax.legend(loc="upper left", markerscale=5)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv):
    if len(argv) < 4 or argv[1] not in ("success", "timing", "pair"):
        raise SystemExit(__doc__)
    kind, out = argv[1], argv[2]
    if kind == "success":
        success_vs_rotation(out, load(argv[3:]))
    elif kind == "timing":
        timing_vs_points(out, load(argv[3:]))
    else:
        pair_picture(out, argv[3])
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv)
