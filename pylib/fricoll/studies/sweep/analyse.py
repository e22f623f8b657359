"""What a sweep's table says: rating-curve exponents, the sidewall ratio, the sensitivity.

Each function takes the results table (:mod:`.table`) and returns plain numbers, which
``sweep.json`` holds and :mod:`.figures` draws.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: the discharge law's exponent in depth for the infinitely wide plane: q = V h (eq 31, V
#: independent of depth) and the Bagnold profile of mu(I), q = (2/5) c h^(5/2)
THEORY_EXPONENT = {"frictional-collisional": 1.0, "mu-i": 2.5, "newtonian": 3.0}
#: outputs whose spread and rank correlations a sampled design reports, when present
SENSITIVITY_OUTPUTS = (
    "discharge_foam_m2_s",
    "discharge_foam_m3_s",
    "discharge_per_width_over_1d",
    "surface_velocity_foam_m_s",
    "bed_shear_stress_foam_Pa",
    "wall_load_share",
)


def ok_rows(df: Any) -> Any:
    return df[df["status"] == "ok"]


def discharge_column(df: Any) -> str:
    """``discharge_foam_m3_s`` for cross-sections (the channel's rating curve), else the
    discharge per unit width ``discharge_foam_m2_s``."""
    ok = ok_rows(df)
    if "discharge_foam_m3_s" in ok and ok["discharge_foam_m3_s"].notna().any():
        return "discharge_foam_m3_s"
    return "discharge_foam_m2_s"


def group_keys(varied: list[str], *drop: str) -> list[str]:
    """The varied keys a figure draws one line per value of (all but its own axes), with the
    closure first."""
    keys = [k for k in varied if k not in drop]
    return sorted(keys, key=lambda k: k != "model.closure")


def groups(df: Any, keys: list[str]) -> list[tuple[dict[str, Any], Any]]:
    """(values of ``keys``, rows) for each combination present in ``df``."""
    if not keys:
        return [({}, df)] if len(df) else []
    out = []
    for vals, sub in df.groupby(keys, sort=True, dropna=False):
        vals = vals if isinstance(vals, tuple) else (vals,)
        out.append((dict(zip(keys, vals, strict=True)), sub))
    return out


def power_law_exponent(x: Any, y: Any) -> float:
    """Least-squares slope of log y against log x (NaN with fewer than 2 distinct x)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if len(np.unique(x[keep])) < 2:
        return math.nan
    return float(np.polyfit(np.log(x[keep]), np.log(y[keep]), 1)[0])


def rating_curves(df: Any, varied: list[str]) -> list[dict[str, Any]]:
    """One entry per line of the rating curve: its group, the fitted exponent of discharge in
    depth, the plane theory's exponent for its closure, and its points."""
    col = discharge_column(df)
    if "channel.depth" not in varied or col not in df:  # a collapse has no discharge
        return []
    out = []
    for vals, sub in groups(ok_rows(df), group_keys(varied, "channel.depth")):
        sub = sub.sort_values("channel.depth")
        closure = str(sub["model.closure"].iloc[0])
        out.append(
            {
                "group": vals,
                "closure": closure,
                "column": col,
                "depth_m": sub["channel.depth"].tolist(),
                "discharge": sub[col].tolist(),
                "fitted_exponent": power_law_exponent(sub["channel.depth"], sub[col]),
                "theory_exponent": THEORY_EXPONENT.get(closure, math.nan),
                "points": len(sub),
                "scene_point": int(sub["point"].iloc[0]),  # a scene of the group, for theory
            }
        )
    return out


def sidewall_curves(df: Any, varied: list[str]) -> list[dict[str, Any]]:
    """q/q_1D against W/h for each group, when widths vary."""
    if "channel.width" not in varied or "discharge_per_width_over_1d" not in df:
        return []
    out = []
    ok = ok_rows(df)
    ok = ok[ok["discharge_per_width_over_1d"].notna()]
    for vals, sub in groups(ok, group_keys(varied, "channel.width", "channel.depth")):
        ratio = (sub["channel.width"] / sub["channel.depth"]).to_numpy()
        order = np.argsort(ratio)
        out.append(
            {
                "group": vals,
                "width_over_depth": ratio[order].tolist(),
                "q_over_q1d": sub["discharge_per_width_over_1d"].to_numpy()[order].tolist(),
            }
        )
    return out


def sensitivity(df: Any, inputs: list[str], varied: list[str]) -> list[dict[str, Any]]:
    """For a sampled design: each output's spread (median, 5 and 95 % quantiles, coefficient of
    variation) and its Spearman rank correlation with each sampled input, per group of the grid
    keys (e.g. per closure)."""
    if not inputs:
        return []
    out = []
    grid = [k for k in group_keys(varied) if k not in inputs]
    for vals, sub in groups(ok_rows(df), grid):
        outputs = [c for c in SENSITIVITY_OUTPUTS if c in sub and sub[c].notna().sum() >= 3]
        for o in outputs:
            y = sub[o].astype(float)
            if y.nunique() < 2:
                continue
            entry: dict[str, Any] = {
                "group": vals,
                "output": o,
                "runs": int(y.notna().sum()),
                "median": float(y.median()),
                "q05": float(y.quantile(0.05)),
                "q95": float(y.quantile(0.95)),
                "cv": float(y.std() / abs(y.mean())) if y.mean() != 0 else math.nan,
            }
            for i in inputs:
                entry[f"spearman[{i}]"] = float(sub[i].astype(float).corr(y, method="spearman"))
            out.append(entry)
    return out
