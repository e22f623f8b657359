"""Running one spec of the sweep through :func:`fricoll.api.run_scene` into a CSV row."""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

from fricoll.foam.logs import iterations as log_iterations
from fricoll.studies.stress.plan import (
    COLUMNS,
    CONTROLS,
    Spec,
    base_scene,
    build_scene,
    window,
)


def run_one(spec: Spec, rid: str, root: Path, timeout_s: float, keep: bool) -> dict[str, Any]:
    """Run one spec; every outcome (converged, SolverError, invalid scene) becomes a row."""
    from fricoll.api import run_scene
    from fricoll.base.errors import SceneError, SolverError
    from fricoll.core.flow import channel_flow
    from fricoll.core.numerics import yield_excess
    from fricoll.solvers.direct import viscous_reference

    row: dict[str, Any] = {c: "" for c in COLUMNS}
    row.update({k.name: getattr(spec, k.name) for k in fields(spec)})
    row["id"] = rid
    extra: dict[str, dict[str, Any]] = {}
    expected = "converged"
    if spec.control:
        _, extra, expected, ctl_timeout = next(c for c in CONTROLS if c[0] == spec.control)
        timeout_s = ctl_timeout or timeout_s
    row["expected"] = expected
    lo, hi = window(spec.material, spec.A, spec.C)
    row["theta1_deg"], row["theta2_deg"] = lo, hi
    if spec.A is None or spec.C is None:
        b = base_scene(spec.material)
        row["A"] = spec.A if spec.A is not None else b.model.A
        row["C"] = spec.C if spec.C is not None else b.model.C
    t0 = time.perf_counter()
    try:
        scene = build_scene(spec, extra)
    except SceneError as exc:
        row.update(outcome="invalid", cause=f"invalid scene: {exc.problems[0]}")
        row["as_expected"] = expected == "invalid scene"
        return row
    row["slope_deg"] = scene.channel.slope
    row["yield_excess"] = yield_excess(scene)
    row["depth_m"] = scene.channel.depth
    row["grading"] = scene.mesh.grading
    row["discharge_theory_m2_s"] = channel_flow(scene).discharge
    q_visc = viscous_reference(scene).discharge
    row["discharge_viscous_m2_s"] = q_visc
    out = root / rid
    try:
        s = run_scene(scene, out, progress=False, plot=False, timeout_s=timeout_s)
    except SolverError as exc:
        row.update(
            outcome="failed",
            cause=exc.cause,
            iterations=log_iterations(exc.log) if exc.log is not None else None,
            wall_time_s=time.perf_counter() - t0,
        )
        row["as_expected"] = exc.cause.startswith(expected)
        if row["as_expected"] and not keep:
            shutil.rmtree(out, ignore_errors=True)
        return row
    q = s["discharge_foam_m2_s"]
    row.update(
        outcome="converged" if math.isfinite(q) else "nan",
        iterations=s["iterations"],
        wall_time_s=time.perf_counter() - t0,
        discharge_foam_m2_s=q,
        discharge_rel_error=s["discharge_rel_error"],
        discharge_rel_error_viscous=(q - q_visc) / q_visc,
        profile_max_rel_error_interior=s["profile_max_rel_error_interior"],
        bed_shear_stress_rel_error=s["bed_shear_stress_rel_error"],
    )
    row["as_expected"] = row["outcome"] == expected
    if row["as_expected"] and not keep:
        shutil.rmtree(out, ignore_errors=True)
    return row
