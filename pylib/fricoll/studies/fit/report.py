"""What a fit writes: ``fit.json``, ``residuals.png`` and the summary printed by the CLI."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.core.scene import Scene
from fricoll.studies.fit.data import FitData
from fricoll.studies.fit.forward import Forward, SectionModel
from fricoll.studies.fit.lsq import FitOutcome

_LABEL = {
    "u_m_s": "velocity u [m/s]",
    "mean_velocity_m_s": "mean velocity [m/s]",
    "discharge_m2_s": "discharge per unit width q [m^2/s]",
    "discharge_m3_s": "discharge Q [m^3/s]",
}


def key_entries(outcome: FitOutcome) -> dict[str, dict[str, Any]]:
    """``{key: {"value", "std", ...}}`` for every requested key (null when not identifiable)."""
    out: dict[str, dict[str, Any]] = {}
    for r in outcome.keys:
        e: dict[str, Any] = {
            "value": r.value,
            "std": r.std,
            "identifiable": r.identifiable,
        }
        if r.identifiable and r.value is not None and r.std is not None:
            e["relative_std"] = r.std / r.value
            if outcome.held:
                e["conditional_on"] = dict(outcome.held)
        else:
            e["reason"] = r.reason
            e["held_at"] = r.start
        e.update(
            {
                "start": r.start,
                "bounds": [r.lower, r.upper],
                "unit": r.unit,
                "sensitivity_rms": r.sensitivity_rms,
            }
        )
        out[r.key] = e
    return out


def fit_json(
    scene: Scene,
    data: FitData,
    model: Forward,
    outcome: FitOutcome,
    noise: str,
    extra: dict[str, Any],
) -> dict[str, Any]:
    """The content of ``fit.json``: each requested key at the top level, then the rest."""
    rms = float(np.sqrt(np.mean(outcome.residual**2)))
    keys = list(outcome.fitted)
    doc: dict[str, Any] = key_entries(outcome)
    doc.update(
        {
            "keys": [r.key for r in outcome.keys],
            "fitted_keys": keys,
            "held_keys": dict(outcome.held),
            "scene": scene.name,
            "scene_source": scene.source,
            "closure": scene.model.closure,
            "data": data.source,
            "data_kind": data.kind,
            "measured_column": data.column,
            "unit": data.unit,
            "n_points": data.n,
            "slopes_deg": sorted({float(v) for v in data.slope_deg}),
            "depths_m": sorted({float(v) for v in data.depth_m}),
            "ignored_columns": list(data.ignored_columns),
            "forward_model": model.description,
            "weighting": {
                "sigma_source": outcome.sigma_source,
                "sigma_given": data.sigma is not None,
                "noise_model": None if data.sigma is not None else noise,
                "sigma_estimate": outcome.sigma_scale,
                "chi2": outcome.chi2,
                "dof": outcome.dof,
                "chi2_per_dof": outcome.chi2 / outcome.dof if outcome.dof else None,
            },
            "covariance": {"keys": keys, "matrix": outcome.covariance.tolist()},
            "correlation": {"keys": keys, "matrix": outcome.correlation.tolist()},
            "sensitivity_singular_values": outcome.singular_values,
            "sensitivity_at_start": {
                "keys": [r.key for r in outcome.keys],
                "singular_values": outcome.start_singular_values,
                "note": "of S/sqrt(n), S the relative-sensitivity Jacobian at the scene's values:"
                " a near-zero value is a combination of the keys the data do not see",
            },
            "residual_rms": rms,
            "residual_rms_relative": rms / float(np.sqrt(np.mean(data.value**2))),
            "fit_time_s": outcome.wall_time_s,
            "model_evaluations": outcome.evaluations,
        }
    )
    doc.update(extra)
    return doc


def draw_residuals(
    scene: Scene, data: FitData, model: Forward, outcome: FitOutcome, path: Path
) -> Path:
    """Data with the fitted curve (left) and the residuals (right), one colour per condition."""
    from fricoll.post.mpl import new_figure, save

    values = {**outcome.held, **outcome.fitted}
    fig = new_figure(10.5, 4.6)
    ax, ax2 = fig.subplots(1, 2)
    label = _LABEL[data.column]
    profile = data.kind == "profile"
    depths = data.depth_m if profile else np.zeros(data.n)
    pairs = sorted({(float(s), float(h)) for s, h in zip(data.slope_deg, depths, strict=True)})
    for i, (slope, h) in enumerate(pairs):
        color = f"C{i % 10}"
        rows = np.flatnonzero((data.slope_deg == slope) & ((data.depth_m == h) | (not profile)))
        x = data.abscissa[rows]
        err = outcome.sigma[rows]
        tag = f"slope {slope:g} deg" + (f", h = {h:g} m" if profile else "")
        if profile:
            top = float(np.max(x))
            yy = np.linspace(0.0, min(h * (1 - 1e-3), top + 0.5 * (h - top)), 300)
            u = model.curve(values, slope, yy, h)
            ax.plot(u, yy, "-", color=color, lw=1, label=f"fit, {tag}")
            ax.errorbar(
                data.value[rows], x, xerr=err, fmt="o", ms=3, mfc="none", color=color,
                elinewidth=0.6, label=f"data, {tag}",
            )  # fmt: skip
            ax2.errorbar(
                outcome.residual[rows], x, xerr=err, fmt="o", ms=3, mfc="none", color=color,
                elinewidth=0.6, label=tag,
            )  # fmt: skip
        else:
            lo, hi = float(np.min(x)), float(np.max(x))
            # a section's model solves (and meshes) once a depth: drawn at the data's depths
            at_data = isinstance(model, SectionModel)
            hh = np.unique(x) if at_data or hi <= lo else np.linspace(lo, hi, 40)
            fit_label = f"fit, {tag}" + (" (at the data's depths)" if at_data else "")
            ax.plot(hh, model.curve(values, slope, hh), "-", color=color, lw=1, label=fit_label)
            ax.errorbar(
                x, data.value[rows], yerr=err, fmt="o", ms=3, mfc="none", color=color,
                elinewidth=0.6, label=f"data, {tag}",
            )  # fmt: skip
            ax2.errorbar(
                x, outcome.residual[rows], yerr=err, fmt="o", ms=3, mfc="none", color=color,
                elinewidth=0.6, label=tag,
            )  # fmt: skip
    unit = data.unit
    if profile:
        ax.set_xlabel(label)
        ax.set_ylabel("height above the bed y [m]")
        ax2.axvline(0.0, color="k", lw=0.6)
        ax2.set_xlabel(f"residual data - fit [{unit}]")
        ax2.set_ylabel("height above the bed y [m]")
    else:
        ax.set_xlabel("depth h [m]")
        ax.set_ylabel(label)
        ax2.axhline(0.0, color="k", lw=0.6)
        ax2.set_xlabel("depth h [m]")
        ax2.set_ylabel(f"residual data - fit [{unit}]")
    fitted = ", ".join(
        f"{k} = {r.value:.4g} ± {r.std:.2g}"
        for k, r in ((r.key, r) for r in outcome.keys)
        if r.value is not None and r.std is not None
    )
    held = ", ".join(f"{k} held at {v:.4g}" for k, v in outcome.held.items())
    fig.suptitle(
        f"{scene.name}: {fitted or 'nothing fitted'}"
        + (f"\n{held} (not identifiable)" if held else ""),
        fontsize=10,
    )
    ax.set_title("data and the fitted model", fontsize=9)
    ax2.set_title("residuals (error bars: the sigma used)", fontsize=9)
    for a in (ax, ax2):
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    save(fig, path)
    return path


def summary_lines(doc: dict[str, Any]) -> list[str]:
    """The short summary ``fricoll fit`` prints."""
    lines = [
        f"{doc['scene']}: fit of {', '.join(doc['keys'])} to {doc['n_points']} {doc['data_kind']}"
        f" rows of {doc['data']} ({doc['fit_time_s']:.3g} s, {doc['forward_model']})"
    ]
    for k in doc["keys"]:
        e = doc[k]
        if e["identifiable"]:
            unit = "" if e["unit"] == "-" else f" {e['unit']}"
            lines.append(
                f"  {k} = {e['value']:.6g} ± {e['std']:.3g}{unit} ({100 * e['relative_std']:.3g} %)"
            )
        else:
            lines.append(f"  {k}: not identifiable, held at {e['held_at']:.6g}: {e['reason']}")
    w = doc["weighting"]
    chi = w["chi2_per_dof"]
    lines.append(
        f"  residual rms {doc['residual_rms']:.4g} {doc['unit']} "
        f"({100 * doc['residual_rms_relative']:.3g} % of the data rms); sigma "
        f"{w['sigma_source']}" + (f"; chi2/dof {chi:.3g}" if chi is not None else "")
    )
    chk = doc.get("check", {})
    if chk.get("status") == "ok":
        lines.append(
            f"  OpenFOAM check: {chk['quantity']} {chk['foam']:.6g}, fitted model "
            f"{chk['fitted_model']:.6g} ({100 * chk['foam_vs_fitted_model_rel_error']:+.4f} %)"
            f" in {chk['run_folder']}"
        )
    elif chk.get("status") == "failed":
        lines.append(f"  OpenFOAM check FAILED ({chk['run_folder']}): {chk['error']}")
        if chk.get("case_kept"):
            lines.append(f"    case kept at {chk['case_kept']} (log {chk['log']})")
    elif chk.get("status") == "skipped":
        lines.append(f"  OpenFOAM check skipped: {chk['reason']}")
    fs = doc.get("fitted_scene", {})
    if fs.get("valid"):
        lines.append(f"  fitted scene {fs['path']}; figure {doc['outputs']['residuals_png']}")
    elif fs:
        lines.append("  the fitted values make no valid scene:")
        lines.extend(f"    - {p}" for p in fs.get("problems", []))
    return lines


def finite_or_none(v: float | None) -> float | None:
    return v if v is not None and math.isfinite(v) else None
