#!/usr/bin/env python3
"""Where tracked surface points go far: after a one-frame jump, or gradually.

For one take and one result: a point's *jump* on a frame is how far its
offset from its joint's tracked centre moved since the frame before, in mm
(between rebuilds a point and its joint move together, so the jump is a few
mm; a transfer that lands on the wrong surface moves it more). The script
prints how many point-frames got more than 8 mm further from the truth in
one frame, and how well the jump finds them; then, of the point-frames
further than 30 mm from the truth, how many came after a jump above 8 mm
(with the point not back within 15 mm since) and how many are flagged.

    voltrack synth ... --out TAKE && voltrack track TAKE/mesh --calibration TAKE/calibration.ron --out RESULT
    python3 tools/report/onsets.py TAKE RESULT

The jump uses the joint's centre, not its segment's rotation: on fast
rotations a point also moves about its joint between frames, so the jump's
figures are for the report's walks, not a detector.
"""
import collections
import csv
import math
import sys

if len(sys.argv) != 3:
    sys.exit(__doc__)
take, result = sys.argv[1], sys.argv[2]


def pos(row):
    return (float(row["x"]), float(row["y"]), float(row["z"]))


truth = {
    (int(r["frame"]), r["joint"], r["point"]): pos(r)
    for r in csv.DictReader(open(f"{take}/truth/points.csv"))
}
centres = {
    (int(r["frame"]), r["joint"]): pos(r) for r in csv.DictReader(open(f"{result}/joints.csv"))
}
points, flags = {}, {}
for r in csv.DictReader(open(f"{result}/points.csv")):
    key = (int(r["frame"]), r["joint"], r["point"])
    points[key] = pos(r)
    flags[key] = r["flag"] == "1"

# (jump, error change, error, frame) per point, in frame order.
history = collections.defaultdict(list)
for (frame, joint, side), p in sorted(points.items()):
    before = (frame - 1, joint, side)
    if before not in points:
        continue
    offset = [a - b for a, b in zip(p, centres[(frame, joint)])]
    offset0 = [a - b for a, b in zip(points[before], centres[(frame - 1, joint)])]
    jump = 1000 * math.dist(offset, offset0)
    error = 1000 * math.dist(p, truth[(frame, joint, side)])
    error0 = 1000 * math.dist(points[before], truth[before])
    history[(joint, side)].append((jump, error - error0, error, frame))

rows = [r for h in history.values() for r in h]
worse = [r for r in rows if r[1] > 8]
print(f"{result}: {len(worse)} of {len(rows)} point-frames got more than 8 mm further in one frame")
for bound in (5, 8, 12):
    caught = sum(r[0] > bound for r in worse)
    other = sum(r[0] > bound and r[1] <= 8 for r in rows)
    print(
        f"  a jump above {bound} mm finds {caught} of them, and fires on"
        f" {other} other point-frames ({100 * other / max(len(rows), 1):.1f} %)"
    )
far = after_jump = flagged = near = near_armed = 0
for (joint, side), h in history.items():
    armed = False
    for jump, _, error, frame in h:
        if error < 15:
            armed = False
        if jump > 8:
            armed = True
        if error <= 30:
            near += 1
            near_armed += armed
        if error > 30:
            far += 1
            after_jump += armed
            flagged += flags[(frame, joint, side)]
print(f"  of {far} point-frames over 30 mm off: {after_jump} follow a jump above 8 mm; {flagged} are flagged")
# The same count on the near ones: what following a jump means by chance.
print(f"  of {near} within 30 mm: {near_armed} ({100 * near_armed / max(near, 1):.1f} %) follow one the same way")
