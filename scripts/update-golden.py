#!/usr/bin/env python3
"""Regenerate the golden case tests/golden/glass-beads-water from the embedded default scene.

Run after a deliberate change to the case templates or the C++; review the diff before committing.
"""

import shutil
from pathlib import Path

from fricoll.core.scene import default_scene
from fricoll.foam.case import write_case

GOLDEN = Path(__file__).resolve().parents[1] / "tests" / "golden" / "glass-beads-water"

if __name__ == "__main__":
    if GOLDEN.exists():
        shutil.rmtree(GOLDEN)
    write_case(default_scene(), GOLDEN)
    print(f"wrote {GOLDEN}")
