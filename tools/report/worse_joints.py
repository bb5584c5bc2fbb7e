#!/usr/bin/env python3
"""Lists, for every case of an accuracy report, the joints whose centre RMSE
is worse with the default method than with the published one.

Issue 7 asks that no joint be worse than the published method in any case of
the matrix; the report's table gives whole cases only. This scores each
case's two results with `voltrack eval` (into a scratch folder) and compares
joint by joint.

    cargo run --release -- report            # writes target/accuracy-report/
    python3 tools/report/worse_joints.py [REPORT_DIR] [VOLTRACK_BINARY]
"""
import csv
import os
import subprocess
import sys
import tempfile

report = sys.argv[1] if len(sys.argv) > 1 else "target/accuracy-report"
binary = sys.argv[2] if len(sys.argv) > 2 else "target/release/voltrack"
scratch = tempfile.mkdtemp(prefix="worse-joints-")
results = os.path.join(report, "results")
cases = sorted({d[: -len("_anchored")] for d in os.listdir(results) if d.endswith("_anchored")})


def centre_rmse(case, method):
    out = os.path.join(scratch, f"{case}_{method}")
    subprocess.run(
        [binary, "eval", "--truth", os.path.join(report, "truth", case),
         "--result", os.path.join(results, f"{case}_{method}"), "--out", out, "--no-plots"],
        check=True, capture_output=True)
    with open(os.path.join(out, "summary.csv")) as f:
        return {r["joint"]: float(r["rmse_mm"]) for r in csv.DictReader(f)
                if r["kind"] == "centre" and r["joint"] != "(all)"}


worse_cases = 0
for case in cases:
    if not os.path.isdir(os.path.join(results, f"{case}_paper")):
        continue
    anchored, paper = centre_rmse(case, "anchored"), centre_rmse(case, "paper")
    worse = [(j, anchored[j], paper[j]) for j in anchored if j in paper and anchored[j] > paper[j]]
    worse_cases += bool(worse)
    listed = ", ".join(f"{j} {a:.1f} > {p:.1f} mm" for j, a, p in worse) or "none"
    print(f"{case}: {listed}")
print(f"{worse_cases} of {len(cases)} cases have a joint worse than the published method")
