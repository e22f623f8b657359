#!/usr/bin/env bash
# Set up fricoll on this machine: OpenFOAM v1912 with what coded fvOptions need
# (scripts/setup-openfoam.sh) and .venv/ at the repository root with fricoll installed
# editable, with its test tools. Idempotent; a second call takes a few seconds.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
PY=${PYTHON:-python3}
VENV=$ROOT/.venv
STAMP=$VENV/.fricoll-installed
t0=$(date +%s)

bash "$ROOT/scripts/setup-openfoam.sh"

if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
    echo "setup: ERROR: $PY is not Python >= 3.11 (set PYTHON=...)" >&2
    exit 1
fi
want=$(cat pyproject.toml | sha1sum | cut -d' ' -f1)
if [ -x "$VENV/bin/python" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
    echo "[setup] .venv                             already present"
else
    [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV" || {
        echo "setup: ERROR: cannot create $VENV (is python3-venv installed?)" >&2; exit 1; }
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet -e ".[test]" || {
        echo "setup: ERROR: pip install of fricoll and its dependencies failed" >&2; exit 1; }
    echo "$want" > "$STAMP"
    echo "[setup] .venv                             installed"
fi
"$VENV/bin/fricoll" doctor > /dev/null
echo "[setup] done in $(( $(date +%s) - t0 )) s; the CLI is $VENV/bin/fricoll"
