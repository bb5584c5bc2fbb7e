#!/usr/bin/env python3
"""How honest the flags of an accuracy report's default-method results are.

For every case of a report folder: the share of joint-frames flagged
(`flag = 1` in `joints.csv`), and of the joint-frames further than a bound
from the true centre, the share flagged. A tracker that says how sure it is
flags the far ones; the near ones it should leave alone.

    cargo run --release -- report            # writes target/accuracy-report/
    python3 tools/report/flagged.py [REPORT_DIR] [BOUND_MM] [METHOD]

REPORT_DIR defaults to target/accuracy-report, BOUND_MM to 30, METHOD to anchored.
"""
import csv
import math
import os
import sys

report = sys.argv[1] if len(sys.argv) > 1 else "target/accuracy-report"
bound_mm = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
method = sys.argv[3] if len(sys.argv) > 3 else "anchored"


def position(row):
    return (float(row["x"]), float(row["y"]), float(row["z"]))


print(f"{'case':40} {'joint-frames':>12} {'flagged':>8} {f'> {bound_mm:g} mm':>10} {'of those flagged':>17}")
for case in sorted(os.listdir(os.path.join(report, "truth"))):
    result = os.path.join(report, "results", f"{case}_{method}", "joints.csv")
    truth_file = os.path.join(report, "truth", case, "truth", "joints.csv")
    if not (os.path.exists(result) and os.path.exists(truth_file)):
        continue
    with open(truth_file, newline="") as f:
        truth = {(r["frame"], r["joint"]): position(r) for r in csv.DictReader(f)}
    frames = flagged = far = far_flagged = 0
    with open(result, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["frame"], row["joint"])
            if key not in truth:
                continue
            error_mm = 1000.0 * math.dist(truth[key], position(row))
            flag = row["flag"] == "1"
            frames += 1
            flagged += flag
            if error_mm > bound_mm:
                far += 1
                far_flagged += flag
    share = lambda n, d: f"{100.0 * n / d:.1f} %" if d else "-"
    print(f"{case:40} {frames:12} {share(flagged, frames):>8} {far:10} {share(far_flagged, far):>17}")
