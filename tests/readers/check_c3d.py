"""Reads a C3D file with ezc3d and with py-c3d; both must give the expected labels, rate, units,
points and residuals (-1 for invalid samples)."""
import sys

import c3d
import ezc3d
import numpy as np
from common import close, fail, load

path, expected_path = sys.argv[1], sys.argv[2]
want = load(expected_path)
names = want["names"]
tol = want["tolerance"]

# ezc3d
f = ezc3d.c3d(path)
labels = [l.strip() for l in f["parameters"]["POINT"]["LABELS"]["value"]]
if labels != names:
    fail(f"ezc3d labels {labels} != {names}")
close("ezc3d POINT:RATE", f["parameters"]["POINT"]["RATE"]["value"], [want["rate_hz"]], 1e-3)
units = f["parameters"]["POINT"]["UNITS"]["value"][0].strip()
if units != want["units"]:
    fail(f"ezc3d units {units!r}, expected {want['units']!r}")
points = f["data"]["points"]  # 4 x markers x frames
residuals = f["data"]["meta_points"]["residuals"]  # 1 x markers x frames
if points.shape[2] != want["frames"]:
    fail(f"ezc3d {points.shape[2]} frames, expected {want['frames']}")
for m, name in enumerate(names):
    for i in range(want["frames"]):
        r = want["residuals"][name][i]
        # ezc3d reads the residual from the high byte (the camera mask in the C3D
        # documentation), so only validity is compared here; py-c3d checks the values.
        if (residuals[0, m, i] < 0) != (r < 0):
            fail(f"ezc3d residual {name} frame {i}: {residuals[0, m, i]}, expected {r}")
        if r >= 0:
            close(f"ezc3d {name} frame {i}", points[:3, m, i], want["markers"][name][i], tol)

# py-c3d
with open(path, "rb") as handle:
    reader = c3d.Reader(handle)
    labels = [l.strip() for l in reader.point_labels]
    if labels != names:
        fail(f"c3d labels {labels} != {names}")
    close("c3d point_rate", [reader.point_rate], [want["rate_hz"]], 1e-3)
    count = 0
    for i, (_, pts, _) in enumerate(reader.read_frames()):
        count += 1
        for m, name in enumerate(names):
            r = want["residuals"][name][i]
            close(f"c3d residual {name} frame {i}", [pts[m, 3]], [r], 1e-6)
            if r >= 0:
                close(f"c3d {name} frame {i}", pts[m, :3], want["markers"][name][i], tol)
    if count != want["frames"]:
        fail(f"c3d read {count} frames, expected {want['frames']}")
print(f"ezc3d {ezc3d.__version__ if hasattr(ezc3d, '__version__') else ''} and c3d: {len(names)} markers x {want['frames']} frames match")
