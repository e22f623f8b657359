"""Per-point derived quantities and the target checks of the sweep."""

from __future__ import annotations

import math
from typing import Any

from fricoll.studies.stress.plan import INITIAL_SPREAD_TOL, REGULARIZATION_TOL

POINT_KEYS = (
    "group",
    "material",
    "slope",
    "h_over_R",
    "A",
    "C",
    "cells",
    "grading",
    "viscosity_cap",
    "linearization",
)  #: what makes a point: everything but the initial field and the regularization


def derive(rows: list[dict[str, Any]]) -> None:
    """Fill q_spread_initial and q_change_reg_x10 from the runs of each point."""
    import pandas as pd

    runs_of = [r for r in rows if not r["control"]]
    if not runs_of:
        return
    table = pd.DataFrame({k: pd.Series([r[k] for r in runs_of], dtype=object) for k in POINT_KEYS})
    groups = table.groupby(list(POINT_KEYS), sort=False, dropna=False).indices
    by_point = {key: [runs_of[i] for i in idx] for key, idx in groups.items()}
    for runs in by_point.values():
        ok = [r for r in runs if r["outcome"] == "converged"]
        regs = {r["regularization"] for r in runs}
        for reg in regs:
            same = [r for r in ok if r["regularization"] == reg]
            q_rest = next((r["discharge_foam_m2_s"] for r in same if r["initial"] == "rest"), None)
            if len(same) >= 2 and q_rest:
                qs = [r["discharge_foam_m2_s"] for r in same]
                spread = (max(qs) - min(qs)) / abs(q_rest)
                for r in same:
                    r["q_spread_initial"] = spread
        for r in ok:
            up = next(
                (
                    o
                    for o in ok
                    if o["initial"] == r["initial"]
                    and math.isclose(o["regularization"], 10 * r["regularization"], rel_tol=1e-9)
                ),
                None,
            )
            if up is not None:
                r["q_change_reg_x10"] = (up["discharge_foam_m2_s"] - r["discharge_foam_m2_s"]) / r[
                    "discharge_foam_m2_s"
                ]


def num(v: Any) -> float:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


def finite_max(vals: list[float]) -> float:
    vals = [v for v in vals if math.isfinite(v)]
    return max(vals) if vals else math.nan


BEYOND_GROUPS = ("edge",)  #: groups beyond the issue's axes: reported, not part of the targets


def checks(rows: list[dict[str, Any]], beyond: bool = False) -> dict[str, Any]:
    """The target checks of the issue over its axes (``beyond``: over the edge group)."""
    rows = [r for r in rows if (r["group"] in BEYOND_GROUPS) == beyond]
    valid = [r for r in rows if not r["control"] and r["outcome"] != "invalid"]
    conv = [r for r in valid if r["outcome"] == "converged"]
    spreads = [num(r["q_spread_initial"]) for r in conv]
    regch = [abs(num(r["q_change_reg_x10"])) for r in conv]
    controls = [r for r in rows if r["control"]]
    causes = [str(r["cause"]) for r in valid if r["outcome"] == "failed"]
    return {
        "runs": len(rows),
        "invalid_skipped": sum(1 for r in rows if not r["control"] and r["outcome"] == "invalid"),
        "valid": len(valid),
        "converged": len(conv),
        "not_converged": len(valid) - len(conv),
        "nan": sum(1 for r in valid if r["outcome"] == "nan")
        + sum(1 for c in causes if "diverged" in c or "Floating point" in c),
        "iteration_limit": sum(1 for c in causes if "iteration limit" in c),
        "timeouts": sum(1 for c in causes if c.startswith("timed out")),
        "max_q_spread_initial": finite_max(spreads),
        "spread_over_tol": sum(1 for v in spreads if math.isfinite(v) and v > INITIAL_SPREAD_TOL),
        "max_q_change_reg_x10": finite_max(regch),
        "reg_over_tol": sum(1 for v in regch if math.isfinite(v) and v > REGULARIZATION_TOL),
        "max_iterations": finite_max([num(r["iterations"]) for r in conv]),
        "max_wall_time_s": finite_max([num(r["wall_time_s"]) for r in rows]),
        "controls": len(controls),
        "controls_as_expected": sum(1 for r in controls if r["as_expected"] is True),
    }


def targets_met(c: dict[str, Any]) -> bool:
    return (
        c["not_converged"] == 0
        and c["spread_over_tol"] == 0
        and c["reg_over_tol"] == 0
        and c["controls_as_expected"] == c["controls"]
    )


def finite_absmax(vals: list[float]) -> float:
    vals = [v for v in vals if math.isfinite(v)]
    return max(vals, key=abs) if vals else math.nan
