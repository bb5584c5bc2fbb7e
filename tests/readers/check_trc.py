"""Reads a TRC file with OpenSim's own TRCFileAdapter and compares it with the expectation."""
import sys

import opensim
from common import close, fail, load

path, expected_path = sys.argv[1], sys.argv[2]
want = load(expected_path)
table = opensim.TimeSeriesTableVec3(path)
labels = list(table.getColumnLabels())
if labels != want["names"]:
    fail(f"marker names {labels} != {want['names']}")
if table.getNumRows() != want["frames"]:
    fail(f"{table.getNumRows()} frames, expected {want['frames']}")
units = table.getTableMetaDataAsString("Units")
if units != want["units"]:
    fail(f"units {units!r}, expected {want['units']!r}")
rate = float(table.getTableMetaDataAsString("DataRate"))
close("DataRate", [rate], [want["rate_hz"]], 1e-6)
times = list(table.getIndependentColumn())
close("times", times, want["times"], 1e-9)
for c, name in enumerate(labels):
    column = table.getDependentColumnAtIndex(c)
    for i in range(table.getNumRows()):
        v = column[i]
        close(f"{name} frame {i}", [v.get(0), v.get(1), v.get(2)], want["markers"][name][i], want["tolerance"])
print(f"opensim {opensim.GetVersion()}: {len(labels)} markers x {len(times)} frames match")
