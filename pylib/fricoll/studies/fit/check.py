"""The OpenFOAM check of a fitted scene: one real ``fricoll run``, compared with the fitted model
and, where the data hold rows at the scene's own slope and depth, with the data."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import FricollError, SolverError
from fricoll.core.scene import Scene
from fricoll.studies.fit.data import FitData
from fricoll.studies.fit.forward import ColumnModel, Forward
from fricoll.studies.fit.lsq import FitOutcome


def _at_scene(scene: Scene, data: FitData) -> np.ndarray:
    """Rows measured at the scene's slope and depth."""
    c = scene.channel
    same = np.isclose(data.slope_deg, c.slope, rtol=1e-9, atol=0.0) & np.isclose(
        data.depth_m, c.depth, rtol=1e-9, atol=0.0
    )
    return np.flatnonzero(same)


def _foam_quantity(summary: dict[str, Any], column: str, depth: float) -> float:
    """The data's quantity from a run's summary.json."""
    if summary.get("kind") == "section":
        q = float(summary["discharge_foam_m3_s"])
        return {
            "discharge_m3_s": q,
            "discharge_m2_s": float(summary["discharge_per_width_m2_s"]),
            "mean_velocity_m_s": q / float(summary["area_m2"]),
        }[column]
    q = float(summary["discharge_foam_m2_s"])
    return q if column == "discharge_m2_s" else q / depth


def run_check(
    fitted: Scene,
    data: FitData,
    model: Forward,
    outcome: FitOutcome,
    out: Path,
    timeout_s: float | None = None,
) -> dict[str, Any]:
    """Run ``fitted`` with OpenFOAM into ``out`` and compare; a failure is returned, not raised."""
    from fricoll.api import run

    values = {**outcome.held, **outcome.fitted}
    c = fitted.channel
    try:
        result = run(fitted, out, progress=False, plot=True, timeout_s=timeout_s)
    except SolverError as exc:
        return {
            "status": "failed",
            "run_folder": str(out),
            "error": exc.cause,
            "case_kept": str(exc.case),
            "log": str(exc.log) if exc.log is not None else None,
            "log_tail": exc.tail,
        }
    except (FricollError, OSError) as exc:
        return {"status": "failed", "run_folder": str(out), "error": str(exc)}
    s = result.summary
    depth_column = data.column if data.kind != "profile" else "discharge_m2_s"
    foam = _foam_quantity(s, depth_column, c.depth)
    if isinstance(model, ColumnModel):  # the fitted scene's own flow, by the fit's model
        flow = model.steady(fitted)
        model_value = float(
            flow.mean_velocity if depth_column == "mean_velocity_m_s" else flow.discharge
        )
    else:
        model_value = float(model.curve(values, c.slope, np.array([c.depth]))[0])
    check: dict[str, Any] = {
        "status": "ok",
        "run_folder": str(out),
        "kind": s.get("kind", "column"),
        "quantity": depth_column,
        "foam": foam,
        "fitted_model": model_value,
        "foam_vs_fitted_model_rel_error": (foam - model_value) / model_value,
        "iterations": s.get("iterations"),
        "wall_time_s": s.get("wall_time_s"),
        "run_discharge_rel_error": s.get("discharge_rel_error"),
    }
    rows = _at_scene(fitted, data)
    if rows.size == 0:
        check["vs_data"] = (
            f"not comparable: no row of the data at the scene's slope {c.slope:g} deg and depth "
            f"{c.depth:g} m"
        )
        return check
    if data.kind == "profile":
        assert data.y_m is not None
        prof = result.profile
        y = np.concatenate([[0.0], prof["y_m"].to_numpy()])
        u = np.concatenate([[0.0], prof["u_foam_m_s"].to_numpy()])
        u_at = np.interp(data.y_m[rows], y, u)
        d_foam = data.value[rows] - u_at
        d_fit = outcome.residual[rows]
        check["vs_data"] = {
            "rows": int(rows.size),
            "rms_data_minus_foam_m_s": float(np.sqrt(np.mean(d_foam**2))),
            "rms_data_minus_fitted_model_m_s": float(np.sqrt(np.mean(d_fit**2))),
            "rms_foam_minus_fitted_model_m_s": float(
                np.sqrt(np.mean((u_at - outcome.predicted[rows]) ** 2))
            ),
            "note": "OpenFOAM cell values interpolated linearly to the data's heights",
        }
    else:
        measured = data.value[rows]
        check["vs_data"] = {
            "rows": int(rows.size),
            "data": [float(v) for v in measured],
            "foam_minus_data_rel": [float((foam - v) / v) for v in measured],
            "foam_minus_data_in_sigma": [
                float((foam - v) / sg) for v, sg in zip(measured, outcome.sigma[rows], strict=True)
            ],
        }
    return check
