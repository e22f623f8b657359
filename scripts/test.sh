#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the whole test suite: theory, case writer, and the
# integration tests that run the real OpenFOAM. OpenFOAM is required here: a missing
# installation fails the OpenFOAM tests instead of skipping them. Extra arguments go to pytest.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
bash scripts/setup.sh
.venv/bin/ruff check pylib tests scripts
.venv/bin/ruff format --check pylib tests scripts
.venv/bin/mypy
FRICOLL_REQUIRE_OPENFOAM=1 .venv/bin/pytest "$@"
