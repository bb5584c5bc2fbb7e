#!/usr/bin/env python3
"""The published tracking method as a plain numpy + libigl script.

This is the peer that `benches/peers/run.sh` times against `voltrack track`:
what a researcher would write from the paper, with libigl's closest-point
query (`igl.point_mesh_squared_distance`) and its OBJ reader.

The method, as `voltrack track --method paper` implements it:

- frame 0: each point starts at its calibration anchor: `Vertex(i)` is vertex
  i of frame 0, `Point(x, y, z)` the closest surface point to it;
- frame 1: with frame 0's connectivity, the same surface point (same triangle
  and barycentric weights); else the calibration's `frame1` anchor; else the
  closest point to frame 0's position;
- frame t >= 2: the closest surface point to the prediction
  p(t) = c(t-1) + v(t-1) + a(t-1)/2, with v(t) = c(t) - c(t-1),
  a(t) = v(t) - v(t-1), v(0) = 0 and a(1) = 0;
- the joint is the mean of its pairs' midpoints (one pair: (A + B) / 2).

Usage:
    paper_numpy_libigl.py SEQUENCE_DIR CALIBRATION.ron OUT.csv [--compare joints.csv]

SEQUENCE_DIR holds OBJ frames, ordered by the number in the file name. OUT.csv
gets `frame,joint,x,y,z`. With --compare, the largest coordinate difference
from a voltrack `joints.csv` is printed.
"""

import argparse
import csv
import re
import sys
import time
from pathlib import Path

import igl
import numpy as np


# --- A small RON reader: just what calibration files use -----------------

_TOKEN = re.compile(
    r"\s*(?://[^\n]*|/\*.*?\*/|(\"(?:[^\"\\]|\\.)*\")|([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
    r"|([A-Za-z_][A-Za-z0-9_]*)|([()\[\]:,]))",
    re.S,
)


def _tokens(text):
    pos = 0
    out = []
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise ValueError(f"RON: cannot read at offset {pos}: {text[pos:pos + 20]!r}")
        pos = m.end()
        string, number, ident, punct = m.groups()
        if string is not None:
            out.append(("str", string[1:-1].encode().decode("unicode_escape")))
        elif number is not None:
            out.append(("num", float(number) if any(c in number for c in ".eE") else int(number)))
        elif ident is not None:
            out.append(("id", ident))
        elif punct is not None:
            out.append(("p", punct))
    return out


class _Parser:
    def __init__(self, text):
        self.toks = _tokens(text)
        self.i = 0

    def peek(self):
        return self.toks[self.i] if self.i < len(self.toks) else ("eof", None)

    def take(self, kind=None, value=None):
        tok = self.peek()
        if (kind and tok[0] != kind) or (value is not None and tok[1] != value):
            raise ValueError(f"RON: expected {value or kind}, found {tok[1]!r}")
        self.i += 1
        return tok

    def value(self):
        kind, v = self.peek()
        if kind in ("str", "num"):
            self.i += 1
            return v
        if kind == "p" and v == "[":
            self.i += 1
            items = []
            while self.peek() != ("p", "]"):
                items.append(self.value())
                if self.peek() == ("p", ","):
                    self.i += 1
            self.take("p", "]")
            return items
        if kind == "p" and v == "(":
            return self.parens(None)
        if kind == "id":
            self.i += 1
            if v in ("true", "false"):
                return v == "true"
            if v == "None":
                return None
            if self.peek() == ("p", "("):
                inner = self.parens(v)
                return inner[0] if v == "Some" else (v, inner)
            return v
        raise ValueError(f"RON: unexpected {v!r}")

    def parens(self, name):
        """A struct `(key: value, ...)` as a dict, or a tuple `(a, b)` as a list."""
        self.take("p", "(")
        fields, items = {}, []
        while self.peek() != ("p", ")"):
            if self.peek()[0] == "id" and self.toks[self.i + 1] == ("p", ":"):
                key = self.take("id")[1]
                self.take("p", ":")
                fields[key] = self.value()
            else:
                items.append(self.value())
            if self.peek() == ("p", ","):
                self.i += 1
        self.take("p", ")")
        return fields if fields else items


def read_calibration(path):
    """Joints as dicts: name, a, b (each ("Vertex", [i]) or ("Point", [x, y, z])), frame1 anchors."""
    root = _Parser(Path(path).read_text()).value()
    joints = root["joints"]
    frame1 = {j["name"]: j for j in (root.get("frame1") or [])}
    for joint in joints:
        joint["frame1"] = frame1.get(joint["name"])
    return joints


# --- The method -------------------------------------------------------------


def frames_of(folder):
    files = [p for p in Path(folder).iterdir() if p.suffix.lower() == ".obj"]

    def number(p):
        digits = re.findall(r"\d+", p.stem)
        return int(digits[-1]) if digits else -1

    return sorted(files, key=lambda p: (number(p), p.name))


SPENT = {"reading": 0.0, "closest points": 0.0}


def closest(points, V, F):
    """Closest surface points, their triangles and barycentric weights."""
    started = time.perf_counter()
    _, tri, c = igl.point_mesh_squared_distance(np.asarray(points, dtype=np.float64), V, F)
    SPENT["closest points"] += time.perf_counter() - started
    tri = np.asarray(tri, dtype=np.int64).reshape(-1)
    c = np.asarray(c).reshape(-1, 3)
    return c, tri, barycentric(c, V[F[tri]])


def barycentric(p, corners):
    """Weights of points p (n x 3) in triangles (n x 3 x 3)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    denom = d00 * d11 - d01 * d01
    denom = np.where(denom == 0.0, 1.0, denom)
    v = (d11 * d20 - d01 * d21) / denom
    w = (d00 * d21 - d01 * d20) / denom
    return np.stack([1.0 - v - w, v, w], axis=1)


def anchor_points(anchors, V, F):
    """Positions, triangles and weights of calibration anchors on one frame."""
    pos = np.zeros((len(anchors), 3))
    tri = np.zeros(len(anchors), dtype=np.int64)
    bary = np.zeros((len(anchors), 3))
    used = np.zeros(len(V), dtype=bool)
    used[F.reshape(-1)] = True
    for k, (kind, args) in enumerate(anchors):
        if kind == "Vertex":
            v = int(args[0])
            if v >= len(V):
                raise SystemExit(f"calibration: Vertex({v}) out of range ({len(V)} vertices)")
            if used[v]:
                # The corner of the first triangle that uses the vertex.
                t, corner = np.argwhere(F == v)[0]
                pos[k], tri[k] = V[v], t
                bary[k] = 0.0
                bary[k, corner] = 1.0
                continue
            target = V[v]
        else:
            target = np.array(args, dtype=np.float64)
        c, t, b = closest(target[None, :], V, F)
        pos[k], tri[k], bary[k] = c[0], t[0], b[0]
    return pos, tri, bary


def track(folder, joints):
    files = frames_of(folder)
    if len(files) < 2:
        raise SystemExit(f"{folder}: fewer than two OBJ frames")
    frame0 = [a for j in joints for a in (j["a"], j["b"])]
    frame1 = []
    for j in joints:
        f1 = j["frame1"]
        frame1 += [f1["a"], f1["b"]] if f1 else [None, None]
    n = len(frame0)
    current = previous = velocity = previous_velocity = projected = None
    tri = bary = None
    F_prev = None
    out = np.zeros((len(files), len(joints), 3))
    for t, path in enumerate(files):
        started = time.perf_counter()
        V, F = igl.read_triangle_mesh(str(path))
        SPENT["reading"] += time.perf_counter() - started
        # voltrack holds coordinates as f32: round them (and every tracked
        # position below) the same way, so the two differ by the closest-point
        # query's rounding only.
        V = np.asarray(V, dtype=np.float32).astype(np.float64)
        F = np.asarray(F, dtype=np.int64)
        if t == 0:
            c, tri, bary = anchor_points(frame0, V, F)
        elif t == 1:
            same = F_prev is not None and F.shape == F_prev.shape and np.array_equal(F, F_prev)
            c = np.zeros((n, 3))
            for k in range(n):
                if same:
                    c[k] = bary[k] @ V[F[tri[k]]]
                elif frame1[k] is not None:
                    p, tk, bk = anchor_points([frame1[k]], V, F)
                    c[k], tri[k], bary[k] = p[0], tk[0], bk[0]
                else:
                    p, tk, bk = closest(current[k][None, :], V, F)
                    c[k], tri[k], bary[k] = p[0], tk[0], bk[0]
        else:
            c, tri, bary = closest(projected, V, F)
        c = np.asarray(c, dtype=np.float32)
        previous = c if t == 0 else current
        current = c
        # The paper's finite differences and constant-acceleration prediction.
        if t == 0:
            velocity = np.zeros((n, 3), dtype=np.float32)
            previous_velocity = np.zeros((n, 3), dtype=np.float32)
        elif t == 1:
            velocity = current - previous
            previous_velocity = velocity
        else:
            previous_velocity = velocity
            velocity = current - previous
        projected = current + velocity + np.float32(0.5) * (velocity - previous_velocity)
        out[t] = (current[0::2] + current[1::2]) * np.float32(0.5)
        F_prev = F
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sequence")
    parser.add_argument("calibration")
    parser.add_argument("out")
    parser.add_argument("--compare", help="a voltrack joints.csv to compare with")
    args = parser.parse_args()
    started = time.perf_counter()
    joints = read_calibration(args.calibration)
    centres = track(args.sequence, joints)
    names = [j["name"] for j in joints]
    with open(args.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frame", "joint", "x", "y", "z"])
        for t in range(len(centres)):
            for j, name in enumerate(names):
                w.writerow([t, name, *centres[t, j]])
    seconds = time.perf_counter() - started
    print(f"numpy + libigl: {len(centres)} frames, {len(names)} joints in {seconds:.2f} s")
    print("  of which " + ", ".join(f"{k} {v:.2f} s" for k, v in SPENT.items()))
    if args.compare:
        theirs = {}
        with open(args.compare) as f:
            for row in csv.DictReader(f):
                theirs[(int(row["frame"]), row["joint"])] = [float(row[a]) for a in "xyz"]
        worst = 0.0
        for t in range(len(centres)):
            for j, name in enumerate(names):
                other = theirs.get((t, name))
                if other is None:
                    raise SystemExit(f"{args.compare}: no row for frame {t} joint {name}")
                worst = max(worst, float(np.max(np.abs(centres[t, j] - np.array(other)))))
        print(f"largest joint-centre difference from {args.compare}: {worst:.3e}")


if __name__ == "__main__":
    sys.exit(main())
