#!/usr/bin/env bash
# Installs the independent readers that the export tests round-trip through:
# Python venvs in target/readers/venv (OpenSim, ezc3d, c3d, Alembic) and
# target/readers/venv-blender (Blender's bpy, which pins an older numpy than
# OpenSim needs), and the Khronos glTF validator in target/readers/node_modules.
# Every package is optional: one that cannot install is reported, and the tests
# that need it print `SKIPPED: ...` instead of passing silently.
set -uo pipefail
cd "$(dirname "$0")/../.."
root=target/readers
mkdir -p "$root"
python=${PYTHON:-python3.11}
command -v "$python" >/dev/null || python=python3

install() { # venv, packages...
    local venv=$1
    shift
    if [ ! -x "$venv/bin/python" ]; then
        "$python" -m venv "$venv" || { echo "readers: no venv (python venv module missing)"; return; }
        "$venv/bin/pip" install --quiet --upgrade pip >/dev/null 2>&1 || true
    fi
    # Each package on its own, so one failure does not hide the others.
    for pkg in "$@"; do
        local start
        start=$(date +%s)
        if "$venv/bin/pip" install --quiet "$pkg"; then
            echo "readers: $pkg installed in $(( $(date +%s) - start )) s"
        else
            echo "readers: $pkg could not be installed; its tests will be SKIPPED"
        fi
    done
}
install "$root/venv" numpy ezc3d c3d alembic3d opensim
# bpy 4.2-4.5 are the releases built for Python 3.11.
install "$root/venv-blender" "bpy>=4.2,<5"

if command -v npm >/dev/null; then
    start=$(date +%s)
    if npm install --silent --no-audit --no-fund --prefix "$root" gltf-validator >/dev/null 2>&1; then
        echo "readers: gltf-validator installed in $(( $(date +%s) - start )) s"
    else
        echo "readers: gltf-validator could not be installed; its test will be SKIPPED"
    fi
else
    echo "readers: npm missing; the glTF validator test will be SKIPPED"
fi
exit 0
