#!/usr/bin/env python3
"""How much each rebuild moves the tracked points' error, and what it follows.

A tracked point rides its triangle within a topology segment, so its error
changes little between rebuilds; at each rebuild the transfer adds a step.
Summed over a take, those steps are the surface points' drift. This prints:

- the size of the steps in each point's error vector (tracked minus the true
  point snapped to that frame's mesh), at rebuilds and within segments:
  median, 90th and 99th percentile, and the share of all drift the largest
  tenth of rebuild steps makes;
- how much of the rebuild steps the true point's own motion explains (a
  tracker that lags a moving limb makes steps along its velocity): the
  least-squares step = k_v velocity + k_a acceleration, and the share of the
  steps' energy that explains;
- how well per-vertex extrapolation of the true points over the frames before
  a rebuild predicts the rebuild frame (linear, quadratic, cubic): what the
  transfer's prediction would miss if the surface moved as the points do.

    python3 tools/report/rebuild_steps.py TAKE RESULT

TAKE is a `voltrack synth` folder (truth/points.csv, truth/snapped_points.csv,
meta.json), RESULT a `voltrack track` output folder (points.csv); for a report
case, target/accuracy-report/truth/CASE and
target/accuracy-report/results/CASE_anchored.
"""
import csv
import json
import math
import os
import sys

take, result = sys.argv[1], sys.argv[2]


def read(path):
    out = {}
    for r in csv.DictReader(open(path)):
        out[(int(r["frame"]), r["joint"], r["point"])] = tuple(
            1000 * float(r[c]) for c in "xyz"
        )
    return out


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def norm(a):
    return math.sqrt(sum(x * x for x in a))


def percentile(values, q):
    values = sorted(values)
    if not values:
        return float("nan")
    k = (len(values) - 1) * q
    lo = math.floor(k)
    hi = min(lo + 1, len(values) - 1)
    return values[lo] + (values[hi] - values[lo]) * (k - lo)


truth = read(os.path.join(take, "truth", "points.csv"))
snapped = read(os.path.join(take, "truth", "snapped_points.csv"))
tracked = read(os.path.join(result, "points.csv"))
meta = json.load(open(os.path.join(take, "meta.json")))
starts = set(meta["segment_starts"])
frames = meta["frames"]
points = sorted({(j, p) for (_, j, p) in truth})

rebuild, within = [], []
steps, velocities, accelerations = [], [], []
for j, p in points:
    if any((f, j, p) not in tracked for f in range(frames)):
        sys.exit(f"{result}/points.csv lacks frames of {j} point {p}")
    error = [sub(tracked[(f, j, p)], snapped[(f, j, p)]) for f in range(frames)]
    for f in range(1, frames):
        step = sub(error[f], error[f - 1])
        (rebuild if f in starts else within).append(norm(step))
        if f in starts and f >= 2:
            steps.append(step)
            velocities.append(sub(truth[(f, j, p)], truth[(f - 1, j, p)]))
            accelerations.append(
                sub(
                    sub(truth[(f, j, p)], truth[(f - 1, j, p)]),
                    sub(truth[(f - 1, j, p)], truth[(f - 2, j, p)]),
                )
            )

print(f"{take}: {len(points)} points, {frames} frames, {len(starts) - 1} rebuilds")
print("steps of the error vector (mm)      median     p90     p99")
for name, values in (("at rebuilds", rebuild), ("within segments", within)):
    print(
        f"  {name:<32} {percentile(values, 0.5):7.2f} {percentile(values, 0.9):7.2f}"
        f" {percentile(values, 0.99):7.2f}"
    )
top = sorted(rebuild, reverse=True)[: max(len(rebuild) // 10, 1)]
print(f"  largest tenth of rebuild steps: {100 * sum(top) / max(sum(rebuild), 1e-9):.0f} % of their sum")

# Least squares over every axis: step = kv v + ka a.
svv = sum(v * v for s in velocities for v in s)
saa = sum(a * a for s in accelerations for a in s)
sva = sum(v * a for sv, sa in zip(velocities, accelerations) for v, a in zip(sv, sa))
ssv = sum(x * v for sx, sv in zip(steps, velocities) for x, v in zip(sx, sv))
ssa = sum(x * a for sx, sa in zip(steps, accelerations) for x, a in zip(sx, sa))
det = svv * saa - sva * sva
if det > 0:
    kv = (ssv * saa - ssa * sva) / det
    ka = (ssa * svv - ssv * sva) / det
    total = sum(x * x for s in steps for x in s)
    left = sum(
        (x - kv * v - ka * a) ** 2
        for sx, sv, sa in zip(steps, velocities, accelerations)
        for x, v, a in zip(sx, sv, sa)
    )
    print(
        f"rebuild steps against the true motion: {kv:+.3f} velocity {ka:+.3f} acceleration,"
        f" {100 * (1 - left / max(total, 1e-12)):.1f} % explained"
    )

print("extrapolating the true points to each rebuild frame (mm)   median     p95")
schemes = {
    "linear (2 frames)": (2, lambda q: tuple(2 * a - b for a, b in zip(q[0], q[1]))),
    "quadratic (3 frames)": (
        3,
        lambda q: tuple(3 * a - 3 * b + c for a, b, c in zip(q[0], q[1], q[2])),
    ),
    "cubic (4 frames)": (
        4,
        lambda q: tuple(
            4 * a - 6 * b + 4 * c - d for a, b, c, d in zip(q[0], q[1], q[2], q[3])
        ),
    ),
}
for name, (needed, predict) in schemes.items():
    misses = []
    for j, p in points:
        for f in starts:
            if f >= 4:
                history = [truth[(f - k, j, p)] for k in range(1, needed + 1)]
                misses.append(norm(sub(predict(history), truth[(f, j, p)])))
    print(f"  {name:<56} {percentile(misses, 0.5):6.2f} {percentile(misses, 0.95):7.2f}")
