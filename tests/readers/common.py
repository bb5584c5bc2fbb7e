"""Shared by the reader checks: the expectation file the Rust test writes, and a comparison."""
import json
import sys


def load(path):
    with open(path) as f:
        return json.load(f)


def fail(message):
    print(f"MISMATCH: {message}", file=sys.stderr)
    sys.exit(1)


def close(name, got, want, tolerance):
    got = [float(v) for v in got]
    want = [float(v) for v in want]
    if len(got) != len(want) or any(abs(g - w) > tolerance for g, w in zip(got, want)):
        fail(f"{name}: read {got}, expected {want} (tolerance {tolerance})")
