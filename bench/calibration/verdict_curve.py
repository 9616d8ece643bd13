#!/usr/bin/python3
"""The verdict's accept threshold against what it lets through, from r3pm-bench
per-pair records (run with --wrong-part for the last column):

    verdict_curve.py REPORT.json [REPORT.json ...] [--method r3pm+gicp]

For each threshold t, over the pairs of the method: true accepts (score >= t
and a success, of all pairs), false accepts (score >= t and not a success, of
those accepted), misfits accepted (score >= t and not even the symmetric
success: the pose fits clearly worse than the truth, of those accepted), and
wrong parts passed (the same scan against another part's model scoring >= t,
of those sent). The ambiguity margin is left out: this is
the score's own separation. Prints a Markdown table."""

import argparse
import json


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+")
    parser.add_argument("--method", default="r3pm+gicp")
    parser.add_argument("--thresholds", default="0.5,0.6,0.7,0.75,0.8,0.85,0.9,0.95")
    args = parser.parse_args()
    pairs = []
    for path in args.reports:
        with open(path) as f:
            pairs += [p for p in json.load(f)["per_pair"] if p["method"] == args.method and "verdict_score" in p]
    if not pairs:
        raise SystemExit(f"no {args.method} pairs with a verdict score in {args.reports}")
    wrong = [p["wrong_part_score"] for p in pairs if "wrong_part_score" in p]
    print(f"{len(pairs)} pairs, {sum(p['success'] for p in pairs)} successes, {len(wrong)} wrong-part runs\n")
    print("| accept score | true accepts (of all pairs) | false accepts (of accepted) | misfits accepted (of accepted) | wrong parts accepted |")
    print("|---|---|---|---|---|")
    for t in (float(v) for v in args.thresholds.split(",")):
        accepted = [p for p in pairs if p["verdict_score"] >= t]
        true = sum(p["success"] for p in accepted)
        false = len(accepted) - true
        misfit = sum(not p["symmetric_success"] for p in accepted)
        fa = f"{100 * false / len(accepted):.1f} %" if accepted else "n/a"
        mf = f"{100 * misfit / len(accepted):.1f} %" if accepted else "n/a"
        wp = f"{100 * sum(s >= t for s in wrong) / len(wrong):.1f} %" if wrong else "not run"
        print(f"| {t:.2f} | {100 * true / len(pairs):.1f} % | {fa} | {mf} | {wp} |")


if __name__ == "__main__":
    main()
