#!/usr/bin/env bash
# Times `voltrack track` against a plain numpy + libigl script of the published
# method (paper_numpy_libigl.py) on the pipeline bench's input: the demo arm,
# 270 frames of about 65,000 triangles, rebuilt every 5 frames, as OBJ files.
#
#   bash benches/peers/run.sh [FRAMES] [TRIANGLES]     # default 270 65000
#
# Run from anywhere; everything goes under the repository's target/:
# target/peers-venv (numpy, libigl), target/peers-data (sequence, results).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
frames="${1:-270}"
triangles="${2:-65000}"
target="$root/target"
venv="$target/peers-venv"
data="$target/peers-data"
seq="$data/demo-${frames}f-${triangles}t"

if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -c "import numpy, igl" 2>/dev/null ||
  "$venv/bin/pip" install --quiet numpy libigl

cargo build --release --quiet -p voltrack-cli --manifest-path "$root/Cargo.toml"
voltrack="$target/release/voltrack"

# The same generator and settings as benches/pipeline.rs (seed 7, 30 fps).
if [ ! -e "$seq/complete" ]; then
  rm -rf "$seq"
  "$voltrack" demo --frames "$frames" --triangles "$triangles" --remesh-every 5 \
    --write-sequence "$seq" --quiet >/dev/null
  touch "$seq/complete"
fi

now() { date +%s.%N; }
seconds() { python3 -c "print($2 - $1)"; }
ratio() { python3 -c "print($1 / $2)"; }

# Each command once to warm the page cache, then timed.
cat "$seq"/*.obj >/dev/null

t0=$(now)
"$voltrack" track "$seq" --calibration "$seq/calibration.ron" --out "$data/out-default" --quiet >/dev/null
t1=$(now)
"$voltrack" track "$seq" --calibration "$seq/calibration.ron" --out "$data/out-paper" --method paper --quiet >/dev/null
t2=$(now)
"$venv/bin/python" "$root/benches/peers/paper_numpy_libigl.py" "$seq" "$seq/calibration.ron" \
  "$data/numpy-libigl-joints.csv" --compare "$data/out-paper/joints.csv"
t3=$(now)

default_s=$(seconds "$t0" "$t1")
paper_s=$(seconds "$t1" "$t2")
peer_s=$(seconds "$t2" "$t3")
printf 'input: %s frames, ~%s triangles (OBJ, rebuilt every 5 frames), %s cores\n' "$frames" "$triangles" "$(nproc)"
printf 'numpy + libigl (published method): %7.2f s\n' "$peer_s"
printf 'voltrack track --method paper:     %7.2f s  (%.1fx faster)\n' "$paper_s" "$(ratio "$peer_s" "$paper_s")"
printf 'voltrack track (default, anchored): %6.2f s  (%.1fx faster)\n' "$default_s" "$(ratio "$peer_s" "$default_s")"
