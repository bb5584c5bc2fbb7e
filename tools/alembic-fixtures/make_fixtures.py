#!/usr/bin/env python3
"""Write the Alembic test fixtures with the official Alembic library (alembic3d bindings)
and a JSON dump of what that library reads back from each file.

    python3 make_fixtures.py OUTDIR            # the fixtures of crates/io/tests/fixtures/alembic
    python3 make_fixtures.py --bench OUTDIR    # one large sequence for the decode bench

The JSON (one per archive) lists every PolyMesh with, per sample: its time, world-space
positions (parent Xforms applied as the library evaluates them at that time), face
counts and face indices, exactly as stored (Alembic's clockwise winding).
"""
import json
import math
import os
import sys

import imath
from alembic3d import Abc, AbcCoreAbstract, AbcGeom

FPS = 24.0


# ---------------------------------------------------------------- writing helpers

def v3f_array(pts):
    a = imath.V3fArray(len(pts))
    for i, p in enumerate(pts):
        a[i] = imath.V3f(*p)
    return a


def int_array(vals):
    a = imath.IntArray(len(vals))
    for i, v in enumerate(vals):
        a[i] = int(v)
    return a


def uniform(arch, fps=FPS, start=1.0 / FPS):
    return arch.addTimeSampling(AbcCoreAbstract.TimeSampling(1.0 / fps, start))


def time_vector(times):
    tv = AbcCoreAbstract.TimeVector()
    tv.extend([float(t) for t in times])
    return tv


def set_mesh(mesh, pts, idx, cnt):
    mesh.getSchema().set(AbcGeom.OPolyMeshSchemaSample(v3f_array(pts), int_array(idx), int_array(cnt)))


def grid(nx, ny, wobble=0.0, z=0.0):
    """Quads over [0,1]^2, wound as Alembic stores them (clockwise seen from +z)."""
    pts = [(i / nx, j / ny + wobble * math.sin(3 * i / nx + j), z) for j in range(ny + 1) for i in range(nx + 1)]
    idx, cnt = [], []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            idx += [a, a + nx + 1, a + nx + 2, a + 1]
            cnt.append(4)
    return pts, idx, cnt


def ngon_mesh(t):
    """A triangle, a quad, a pentagon and a hexagon side by side, plus a fan-friendly 8-gon."""
    pts, idx, cnt = [], [], []
    for k, n in enumerate([3, 4, 5, 6, 8]):
        base = len(pts)
        for c in range(n):
            a = -2 * math.pi * c / n  # clockwise
            pts.append((k * 1.2 + 0.5 * math.cos(a), 0.5 * math.sin(a) + 0.05 * t, 0.1 * math.sin(t + k)))
        idx += list(range(base, base + n))
        cnt.append(n)
    return pts, idx, cnt


# ---------------------------------------------------------------- the fixtures

def write_constant(path):
    arch = Abc.OArchive(path)
    ts = uniform(arch)
    mesh = AbcGeom.OPolyMesh(arch.getTop(), "sheet", ts)
    for f in range(6):
        pts, idx, cnt = grid(3, 2, wobble=0.1 * f)
        set_mesh(mesh, pts, idx, cnt)


def write_changing(path):
    """Topology changes every 3 frames; frames 9..11 return to the first topology."""
    arch = Abc.OArchive(path)
    ts = uniform(arch, start=0.0)
    mesh = AbcGeom.OPolyMesh(arch.getTop(), "volcap", ts)
    sizes = [(2, 1), (3, 2), (4, 2), (2, 1)]
    for f in range(12):
        nx, ny = sizes[f // 3]
        pts, idx, cnt = grid(nx, ny, wobble=0.03 * (f % 3 + 1))
        set_mesh(mesh, pts, idx, cnt)


def write_xform_chain(path):
    """A mesh under three animated Xforms; the top one is sampled at 48 fps."""
    arch = Abc.OArchive(path)
    ts24 = uniform(arch)
    ts48 = uniform(arch, fps=48.0, start=1.0 / 48.0)
    rig = AbcGeom.OXform(arch.getTop(), "rig", ts48)
    arm = AbcGeom.OXform(rig, "arm", ts24)
    hand = AbcGeom.OXform(arm, "hand", ts24)
    mesh = AbcGeom.OPolyMesh(hand, "handShape", ts24)
    for f in range(16):
        s = AbcGeom.XformSample()
        s.setTranslation(imath.V3d(0.05 * f, 0.5, -0.2))
        s.setYRotation(7.5 * f)
        rig.getSchema().set(s)
    for f in range(8):
        s = AbcGeom.XformSample()
        s.setTranslation(imath.V3d(0.0, -0.3, 0.1))
        s.setRotation(imath.V3d(1.0, 1.0, 0.0), 11.0 * f)
        s.setScale(imath.V3d(1.0, 0.9 + 0.02 * f, 1.1))
        s.setXRotation(-4.0 * f)
        arm.getSchema().set(s)
        s = AbcGeom.XformSample()
        m = imath.M44d()
        m.makeIdentity()
        c, sn = math.cos(0.1 * f), math.sin(0.1 * f)
        m[0][0], m[0][2], m[2][0], m[2][2] = c, -sn, sn, c
        m[3][0], m[3][1], m[3][2] = 0.1, 0.05 * f, 0.0   # row-vector convention: translation in row 3
        s.setMatrix(m)
        s.setZRotation(3.0 * f)
        hand.getSchema().set(s)
        pts, idx, cnt = ngon_mesh(f)
        set_mesh(mesh, pts, idx, cnt)


def write_multi(path):
    """Three meshes; only /group/moving changes. /group/reset sits under an Xform that
    does not inherit its parent's transform."""
    arch = Abc.OArchive(path)
    ts = uniform(arch)
    still = AbcGeom.OPolyMesh(arch.getTop(), "still", ts)
    group = AbcGeom.OXform(arch.getTop(), "group", ts)
    moving = AbcGeom.OPolyMesh(group, "moving", ts)
    reset = AbcGeom.OXform(group, "reset", ts)
    reset_mesh = AbcGeom.OPolyMesh(reset, "resetShape", ts)
    for f in range(4):
        s = AbcGeom.XformSample()
        s.setTranslation(imath.V3d(1.0 + 0.1 * f, 0.0, 0.0))
        group.getSchema().set(s)
        s = AbcGeom.XformSample()
        s.setTranslation(imath.V3d(0.0, 2.0, 0.0))
        s.setInheritsXforms(f % 2 == 0)
        reset.getSchema().set(s)
        pts, idx, cnt = grid(2, 2)
        set_mesh(still, pts, idx, cnt)
        set_mesh(reset_mesh, pts, idx, cnt)
        pts, idx, cnt = grid(2, 2, wobble=0.05 * f)
        set_mesh(moving, pts, idx, cnt)


def write_two_animated(path):
    arch = Abc.OArchive(path)
    ts = uniform(arch)
    a = AbcGeom.OPolyMesh(arch.getTop(), "a", ts)
    b = AbcGeom.OPolyMesh(arch.getTop(), "b", ts)
    for f in range(3):
        for m in (a, b):
            pts, idx, cnt = grid(1, 1, wobble=0.1 * f)
            set_mesh(m, pts, idx, cnt)


def write_ngons(path):
    arch = Abc.OArchive(path)
    ts = uniform(arch)
    mesh = AbcGeom.OPolyMesh(arch.getTop(), "ngons", ts)
    for f in range(3):
        pts, idx, cnt = ngon_mesh(f)
        set_mesh(mesh, pts, idx, cnt)


def write_acyclic(path):
    arch = Abc.OArchive(path)
    tst = AbcCoreAbstract.TimeSamplingType(AbcCoreAbstract.AcyclicFlag.kAcyclic)
    times = [0.0, 0.1, 0.35, 0.4, 1.25]
    ts = arch.addTimeSampling(AbcCoreAbstract.TimeSampling(tst, time_vector(times)))
    mesh = AbcGeom.OPolyMesh(arch.getTop(), "irregular", ts)
    for f in range(len(times)):
        pts, idx, cnt = grid(2, 1, wobble=0.02 * f)
        set_mesh(mesh, pts, idx, cnt)


def write_cyclic(path):
    """Two samples per 1/24 s cycle (shutter open and close)."""
    arch = Abc.OArchive(path)
    tst = AbcCoreAbstract.TimeSamplingType(2, 1.0 / FPS)
    ts = arch.addTimeSampling(AbcCoreAbstract.TimeSampling(tst, time_vector([1.0 / FPS, 1.0 / FPS + 0.01])))
    xf = AbcGeom.OXform(arch.getTop(), "mover", ts)
    mesh = AbcGeom.OPolyMesh(xf, "moverShape", ts)
    for f in range(7):
        s = AbcGeom.XformSample()
        s.setTranslation(imath.V3d(0.0, 0.0, 0.1 * f))
        xf.getSchema().set(s)
        pts, idx, cnt = grid(2, 1, wobble=0.02 * f)
        set_mesh(mesh, pts, idx, cnt)


def write_empty(path):
    """Frame 1 of 3 is an empty mesh (no points, no faces)."""
    arch = Abc.OArchive(path)
    ts = uniform(arch)
    mesh = AbcGeom.OPolyMesh(arch.getTop(), "sometimes", ts)
    for f in range(3):
        if f == 1:
            set_mesh(mesh, [], [], [])
        else:
            pts, idx, cnt = grid(2, 1, wobble=0.02 * f)
            set_mesh(mesh, pts, idx, cnt)


FIXTURES = {
    "constant_topology": write_constant,
    "changing_topology": write_changing,
    "xform_chain": write_xform_chain,
    "multi_mesh": write_multi,
    "two_animated": write_two_animated,
    "ngons": write_ngons,
    "acyclic": write_acyclic,
    "cyclic": write_cyclic,
    "empty_mesh": write_empty,
}


# ---------------------------------------------------------------- bench sequence

def write_bench(path, frames=270, block=9, nx=181, ny=181):
    """~65k triangles (181*181 quads), topology changing every `block` frames."""
    import numpy as np
    arch = Abc.OArchive(path)
    ts = uniform(arch, start=0.0)
    mesh = AbcGeom.OPolyMesh(arch.getTop(), "performer", ts)
    for f in range(frames):
        k = f // block
        w = nx + (k % 2)  # the grid width alternates, so the topology changes per block
        ii, jj = np.meshgrid(np.arange(w + 1), np.arange(ny + 1))
        x = ii.ravel() / w
        y = jj.ravel() / ny
        z = 0.05 * np.sin(6.0 * x + 0.1 * f) * np.cos(4.0 * y)
        pts = imath.V3fArray(len(x))
        for n, p in enumerate(np.stack([x, y, z], axis=1).astype(np.float32)):
            pts[n] = imath.V3f(float(p[0]), float(p[1]), float(p[2]))
        a = (jj[:-1, :-1] * (w + 1) + ii[:-1, :-1]).ravel()
        quads = np.stack([a, a + w + 1, a + w + 2, a + 1], axis=1).ravel()
        idx = imath.IntArray(len(quads))
        for n, v in enumerate(quads):
            idx[n] = int(v)
        cnt = imath.IntArray(len(a))
        for n in range(len(a)):
            cnt[n] = 4
        mesh.getSchema().set(AbcGeom.OPolyMeshSchemaSample(pts, idx, cnt))


# ---------------------------------------------------------------- reading back

def world_matrix(obj, time):
    """Object-to-world matrix (row-vector convention) of obj's parents at `time`."""
    m = imath.M44d()
    m.makeIdentity()
    parent = obj.getParent()
    while parent.valid() and parent.getFullName() != "/":
        if AbcGeom.IXform.matches(parent.getMetaData()):
            x = AbcGeom.IXform(parent, Abc.WrapExistingFlag.kWrapExisting).getSchema()
            # A float selects by time, with the library's default nearest-index rule.
            sample = x.getValue(Abc.ISampleSelector(float(time)))
            m = m * sample.getMatrix()
            if not sample.getInheritsXforms():
                break
        parent = parent.getParent()
    return m


def dump(path):
    arch = Abc.IArchive(path)
    meshes = []

    def walk(obj):
        for i in range(obj.getNumChildren()):
            child = obj.getChild(i)
            if AbcGeom.IPolyMesh.matches(child.getMetaData()):
                schema = AbcGeom.IPolyMesh(child, Abc.WrapExistingFlag.kWrapExisting).getSchema()
                samples = []
                for k in range(schema.getNumSamples()):
                    # Never ISampleSelector(int): the bindings select by *time* then.
                    t = schema.getTimeSampling().getSampleTime(k)
                    s = schema.getValue(Abc.ISampleSelector(float(t)))
                    m = world_matrix(child, t)
                    pos = []
                    for p in s.getPositions():
                        w = imath.V3d(p[0], p[1], p[2]) * m
                        pos.append([w[0], w[1], w[2]])
                    samples.append({
                        "time_s": t,
                        "positions": pos,
                        "face_counts": [int(c) for c in s.getFaceCounts()],
                        "face_indices": [int(c) for c in s.getFaceIndices()],
                    })
                meshes.append({
                    "path": child.getFullName(),
                    "animated": schema.getTopologyVariance() != AbcGeom.MeshTopologyVariance.kConstantTopology,
                    "samples": samples,
                })
            walk(child)

    walk(arch.getTop())
    return {"meshes": meshes}


def main():
    args = sys.argv[1:]
    if args and args[0] == "--bench":
        out = args[1] if len(args) > 1 else "."
        os.makedirs(out, exist_ok=True)
        path = os.path.join(out, "bench_270.abc")
        write_bench(path)
        print(path)
        return
    out = args[0] if args else os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                            "../../crates/io/tests/fixtures/alembic")
    os.makedirs(out, exist_ok=True)
    for name, write in FIXTURES.items():
        path = os.path.join(out, name + ".abc")
        write(path)
        with open(os.path.join(out, name + ".json"), "w") as f:
            json.dump(dump(path), f, separators=(",", ":"))
        print(f"{path}: {os.path.getsize(path)} bytes")


if __name__ == "__main__":
    main()
