#!/usr/bin/env python3
"""Which tracked points drive a take's surface-point growth ratio.

The accuracy report's growth is the mean error of the last 10 % of frames
over the first 10 % (the first floored at 1 mm, or at twice the noise for
growthN). This prints the points whose error grew most, and the ratio with
the points of root joints (joints without a `parent` in the calibration:
shoulders and hips, whose torso-side points have no segment on their side)
and without them.

    python3 tools/report/growth_points.py TAKE RESULT [N]

TAKE is a `voltrack synth` folder (truth/points.csv, calibration.ron),
RESULT a `voltrack track` output folder (points.csv); for a report case,
target/accuracy-report/truth/CASE and target/accuracy-report/results/CASE_anchored.
"""
import collections
import csv
import json
import math
import os
import re
import sys

take, result = sys.argv[1], sys.argv[2]
shown = int(sys.argv[3]) if len(sys.argv) > 3 else 8


def position(row):
    return (float(row["x"]), float(row["y"]), float(row["z"]))


truth = {
    (r["frame"], r["joint"], r["point"]): position(r)
    for r in csv.DictReader(open(os.path.join(take, "truth", "points.csv")))
}
errors = collections.defaultdict(dict)
for r in csv.DictReader(open(os.path.join(result, "points.csv"))):
    key = (r["frame"], r["joint"], r["point"])
    if key in truth:
        errors[(r["joint"], r["point"])][int(r["frame"])] = 1000 * math.dist(truth[key], position(r))

# Root joints: a `name:` entry with no `parent: Some(..)` before the next one.
calibration = open(os.path.join(take, "calibration.ron")).read()
entries = re.split(r"\bname:\s*", calibration)[1:]
roots = {
    re.match(r'"([^"]+)"', e).group(1)
    for e in entries
    if not re.search(r"parent:\s*Some", e.split("name:")[0])
}
noise_mm = 0.0
meta = os.path.join(take, "meta.json")
if os.path.exists(meta):
    noise_mm = float(json.load(open(meta)).get("noise_sigma_mm", 0.0))

frames = max(max(f) for f in errors.values()) + 1
window = max(frames // 10, 1)


def first_last(per_frame):
    first = sum(per_frame[f] for f in range(window) if f in per_frame) / window
    last = sum(per_frame[f] for f in range(frames - window, frames) if f in per_frame) / window
    return first, last


def ratio(keys):
    pairs = [first_last(errors[k]) for k in keys]
    if not pairs:
        return float("nan"), float("nan")
    first = sum(p[0] for p in pairs) / len(pairs)
    last = sum(p[1] for p in pairs) / len(pairs)
    return last / max(first, 1.0), last / max(first, 2 * noise_mm, 1.0)


rows = sorted(
    ((last - first, k, first, last) for k in errors for first, last in [first_last(errors[k])]),
    reverse=True,
)
print(f"{'joint':26} point  first 10 %  last 10 %  (mm)")
for _, (joint, point), first, last in rows[:shown]:
    root = " (root)" if joint in roots else ""
    print(f"{joint:26} {point:5} {first:10.2f} {last:10.2f}{root}")
keys = list(errors)
for label, subset in (
    ("all points", keys),
    ("root joints' points", [k for k in keys if k[0] in roots]),
    ("the other joints' points", [k for k in keys if k[0] not in roots]),
):
    g, gn = ratio(subset)
    print(f"growth / growthN, {label} ({len(subset)}): {g:.2f} / {gn:.2f}")
