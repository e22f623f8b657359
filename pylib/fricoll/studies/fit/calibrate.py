"""``fit``: calibrate a scene's model constants against measurements (docs/calibration.md).

Read and check the data, choose the forward model (analytic for the infinitely wide channel,
the in-process section solver for a cross-section), fit in log space with the identifiability
checks of :mod:`fricoll.studies.fit.lsq`, write ``fitted.toml`` (the scene with the fitted
values; constants that are not identifiable keep the scene's), ``residuals.png`` and
``fit.json``, and check the fitted scene with one OpenFOAM run in ``check/``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import SceneError
from fricoll.base.jsonout import json_safe
from fricoll.core.scene import Scene, scene_to_toml
from fricoll.studies.fit.data import FitData, read_data
from fricoll.studies.fit.forward import SECTION_CELLS, forward_model
from fricoll.studies.fit.keys import parse_keys, resolve_keys
from fricoll.studies.fit.lsq import MAX_REL_STD, fit_constants
from fricoll.studies.fit.report import draw_residuals, fit_json

_FC_VELOCITY = "model.A", "model.friction_coefficient", "material.friction_angle"


def physics_reasons(scene: Scene, data: FitData) -> dict[str, str]:
    """Why a key cannot be pinned by data like these, in the physics' words (for fit.json)."""
    one_slope = not data.several_slopes
    closure = scene.model.closure
    out: dict[str, str] = {}
    if closure == "frictional-collisional":
        out["model.C"] = (
            "C enters only the granular pressure (32) and theta2 (33), not the velocity "
            "(30-31): velocities and discharges say nothing about it"
        )
        if one_slope:
            for k in _FC_VELOCITY:
                out[k] = (
                    "at one slope A and k enter the velocity only through V = A sqrt(g R "
                    "cos(theta)(tan(theta) - k rho'/rho)) (30-31): give data at several slopes "
                    "(column slope_deg) to separate them"
                )
    elif closure == "mu-i" and data.several_slopes is False:
        for k in ("model.mu_s", "model.mu_2", "model.I_0"):
            out[k] = (
                "at one slope mu = rho tan(theta)/rho' is fixed and the velocity depends on "
                "mu_s, mu_2, I_0 only through I = I_0 (mu - mu_s)/(mu_2 - mu): give data at "
                "three slopes or more (column slope_deg)"
            )
    elif closure == "mu-i":
        n = int(np.unique(data.slope_deg).size)
        if n < 3:
            for k in ("model.mu_s", "model.mu_2", "model.I_0"):
                out[k] = (
                    f"{n} slopes pin {n} values of I(mu), not the three constants of mu(I): "
                    "give data at three slopes or more"
                )
    return out


def fit(
    scene: Scene,
    data_path: str | Path,
    keys: str | list[str],
    out: str | Path,
    *,
    check: bool = True,
    noise: str = "absolute",
    max_rel_std: float = MAX_REL_STD,
    section_cells: int = SECTION_CELLS,
    timeout_s: float | None = None,
    forward: str = "analytic",
) -> dict[str, Any]:
    """Fit ``keys`` of ``scene`` to ``data_path``; write DIR ``out``; return fit.json's dict.

    Raises ValueError (bad data or keys) or SceneError before anything is written.
    """
    t0 = time.perf_counter()
    key_list = parse_keys(keys) if isinstance(keys, str) else list(keys)
    data = read_data(data_path, scene)
    fit_keys = resolve_keys(scene, key_list, data)
    model = forward_model(scene, data, section_cells, forward)
    outcome = fit_constants(
        model,
        data,
        fit_keys,
        noise=noise,
        max_rel_std=max_rel_std,
        reasons=physics_reasons(scene, data),
    )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    extra: dict[str, Any] = {"outputs": {"fit_json": str(out / "fit.json")}}
    fitted: Scene | None = None
    try:
        fitted = scene.with_values({**outcome.fitted, "name": _fitted_name(scene.name)})
    except SceneError as exc:
        extra["fitted_scene"] = {"valid": False, "problems": exc.problems}
        (out / "fitted.toml").unlink(missing_ok=True)  # an earlier fit's: not this one's
    if fitted is not None:
        path = out / "fitted.toml"
        path.write_text(scene_to_toml(fitted), encoding="utf-8")
        extra["fitted_scene"] = {"valid": True, "path": str(path), "name": fitted.name}
    extra["outputs"]["residuals_png"] = str(
        draw_residuals(scene, data, model, outcome, out / "residuals.png")
    )
    if not check:
        extra["check"] = {"status": "skipped", "reason": "--no-check"}
    elif fitted is None:
        extra["check"] = {"status": "skipped", "reason": "the fitted values make no valid scene"}
    else:
        from fricoll.studies.fit.check import run_check

        extra["check"] = run_check(fitted, data, model, outcome, out / "check", timeout_s)
    extra["wall_time_s"] = time.perf_counter() - t0
    doc = json_safe(fit_json(scene, data, model, outcome, noise, extra))
    (out / "fit.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return doc  # type: ignore[no-any-return]


def _fitted_name(name: str) -> str:
    return f"{name[:57]}-fitted"
