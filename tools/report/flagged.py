#!/usr/bin/env python3
"""How honest the flags of an accuracy report's default-method results are.

For every case of a report folder, for the joint centres (`joints.csv`) and
for the tracked surface points (`points.csv`): the share of frames flagged
(`flag = 1`), and of the frames further than a bound from the truth, the
share flagged. A tracker that says how sure it is flags the far ones; the
near ones it should leave alone.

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


def honesty(result_file, truth_file, keys):
    """(frames, flagged, far, far and flagged, median error of the flagged
    frames, 95th percentile of the unflagged ones) of one result file."""
    with open(truth_file, newline="") as f:
        truth = {tuple(r[k] for k in keys): position(r) for r in csv.DictReader(f)}
    frames = flagged = far = far_flagged = 0
    errors = {True: [], False: []}
    with open(result_file, newline="") as f:
        for row in csv.DictReader(f):
            key = tuple(row[k] for k in keys)
            if key not in truth:
                continue
            error_mm = 1000.0 * math.dist(truth[key], position(row))
            flag = row["flag"] == "1"
            frames += 1
            flagged += flag
            errors[flag].append(error_mm)
            if error_mm > bound_mm:
                far += 1
                far_flagged += flag
    flagged_errors, kept_errors = sorted(errors[True]), sorted(errors[False])
    median = flagged_errors[len(flagged_errors) // 2] if flagged_errors else math.nan
    p95 = kept_errors[int(0.95 * (len(kept_errors) - 1))] if kept_errors else math.nan
    return frames, flagged, far, far_flagged, median, p95


def share(n, d):
    return f"{100.0 * n / d:.1f} %" if d else "-"


far_label = f"> {bound_mm:g} mm"
print(
    f"{'':40} {'joint-frames':>12} {'flagged':>8} {far_label:>9} {'of those flagged':>16}"
    f"   {'point-frames':>12} {'flagged':>8} {far_label:>9} {'of those flagged':>16}"
    f"   {'points: flagged median':>22} {'unflagged p95 (mm)':>18}"
)
for case in sorted(os.listdir(os.path.join(report, "truth"))):
    result = os.path.join(report, "results", f"{case}_{method}")
    truth = os.path.join(report, "truth", case, "truth")
    columns = []
    errors = ""
    for kind, keys in (("joints", ("frame", "joint")), ("points", ("frame", "joint", "point"))):
        result_file = os.path.join(result, f"{kind}.csv")
        truth_file = os.path.join(truth, f"{kind}.csv")
        if not (os.path.exists(result_file) and os.path.exists(truth_file)):
            break
        frames, flagged, far, far_flagged, median, p95 = honesty(result_file, truth_file, keys)
        errors = f"   {median:22.1f} {p95:18.1f}"
        columns.append(
            f"{frames:12} {share(flagged, frames):>8} {far:9} {share(far_flagged, far):>16}"
        )
    if len(columns) == 2:
        print(f"{case:40} {columns[0]}   {columns[1]}{errors}")
