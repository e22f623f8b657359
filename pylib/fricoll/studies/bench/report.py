"""bench.csv: one row per run (pandas), written and read back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fricoll.base.errors import FricollError
from fricoll.studies.bench.measure import BREAKDOWN_KEYS

# --- outputs ---------------------------------------------------------------------------------

CSV_COLUMNS = (
    "scene",
    "closure",
    "method",
    "series",
    "cells",
    "grading",
    "linearization",
    "relaxation",
    "initial",
    "linear_solver",
    "repeats",
    "converged",
    "compiled",
    "iterations",
    "solver_wall_time_s",
    "total_wall_time_s",
    "run_scene_wall_time_s",
    "startup_exit_s",
    *BREAKDOWN_KEYS,
    "discharge_m2_s",
    "discharge_rel_error",
    "profile_max_rel_error_interior",
    "profile_l2_rel_error_interior",
    "profile_max_rel_error_all",
    "bed_shear_stress_rel_error",
    "discharge_rel_error_viscous",
    "profile_max_rel_error_interior_viscous",
    "profile_l2_rel_error_interior_viscous",
    "profile_max_rel_error_all_viscous",
    "bed_shear_stress_rel_error_viscous",
    "direct_max_rel_diff",
    "direct_discharge_rel_diff",
    "replay_converged",
    "replay_iterations",
    "error",
)


def _cell(v: Any) -> Any:
    """bench.csv's spelling of a value: booleans as true/false, None and NaN empty."""
    if isinstance(v, bool):
        return "true" if v else "false"
    return v


def write_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    """bench.csv: one row per run, the columns of CSV_COLUMNS. Every value keeps its Python
    type (object columns), so floats are written as their shortest round-trip repr."""
    import pandas as pd

    table = pd.DataFrame(
        {c: pd.Series([_cell(r.get(c)) for r in rows], dtype=object) for c in CSV_COLUMNS}
    )
    table.to_csv(path, index=False, na_rep="")
    return path


def read_csv(path: Path) -> list[dict[str, Any]]:
    """The rows of a bench.csv as written by :func:`write_csv` (true/false as booleans, empty
    cells as NaN), for re-plotting."""
    import pandas as pd

    table = pd.read_csv(path, true_values=["true"], false_values=["false"])
    missing = [c for c in ("scene", "method", "series", "cells", "grading") if c not in table]
    if missing:
        raise FricollError(f"{path}: not a bench.csv (missing columns {', '.join(missing)})")
    for c in ("converged", "replay_converged", "compiled"):
        if c in table:
            table[c] = table[c].map(lambda v: v is True or v == "true")
    for c in ("scene", "closure", "method", "series", "linearization", "initial", "linear_solver"):
        if c in table:
            table[c] = table[c].fillna("").astype(str)
    return table.to_dict("records")
