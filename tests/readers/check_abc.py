"""Reads an Alembic archive with the official library: one Xform per marker at the expected
world positions and times."""
import sys

from alembic3d import Abc, AbcGeom
from common import close, fail, load

path, expected_path = sys.argv[1], sys.argv[2]
want = load(expected_path)
archive = Abc.IArchive(path)
top = archive.getTop()
names = [top.getChild(i).getName() for i in range(top.getNumChildren())]
if names != want["names"]:
    fail(f"objects {names} != {want['names']}")
for i in range(top.getNumChildren()):
    child = top.getChild(i)
    if not AbcGeom.IXform.matches(child.getHeader()):
        fail(f"{child.getName()} is not an Xform")
    schema = AbcGeom.IXform(child, Abc.WrapExistingFlag.kWrapExisting).getSchema()
    sampling = schema.getTimeSampling()
    if schema.getNumSamples() != want["frames"]:
        fail(f"{child.getName()}: {schema.getNumSamples()} samples, expected {want['frames']}")
    for k in range(schema.getNumSamples()):
        t = sampling.getSampleTime(k)
        close(f"{child.getName()} time {k}", [t], [want["times"][k]], 1e-9)
        # Select by time, as a float (an int would select by index in these bindings).
        sample = schema.getValue(Abc.ISampleSelector(float(t)))
        m = sample.getMatrix()
        close(f"{child.getName()} frame {k}", [m[3][0], m[3][1], m[3][2]], want["markers"][child.getName()][k], want["tolerance"])
print(f"alembic: {len(names)} Xforms x {want['frames']} samples match")
