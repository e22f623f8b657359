"""The sweep's tidy table: one row per point, ``results.parquet`` and ``results.csv``.

Columns, in this order: ``point`` (its index in the design), ``status`` (``ok``, ``invalid``:
bad values or outside the steady window, never run; ``failed``: the run failed, its case kept;
``pending``: not run, the sweep was stopped), ``reason``, ``cached``, the varied keys, the
steady window of the point's material and closure (``theta1_deg``, ``theta2_deg``) and its
``regime``, every other scene key (dotted, as in the scene: ``channel.depth``), every number of
the run's ``summary.json`` under its own name (``discharge_foam_m2_s``; nested tables dotted:
``timings_s.solver_s``), and ``run_dir``, ``case_kept``, ``key``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
from pathlib import Path
from typing import Any

from fricoll.core import theory as th
from fricoll.core.scene import GRANULAR_CLOSURES, Scene, k_of, steady_window
from fricoll.studies.sweep.cache import atomic_write_bytes, point_dir
from fricoll.studies.sweep.engine import Point

#: below theta1, inside the window, above theta2 (eq 33; for mu(I): theta_s and theta_2)
REGIMES = {
    "frictional-collisional": (th.SLIDING, th.FRICTIONAL_COLLISIONAL, th.SPLASHING),
    "mu-i": ("static (below theta_s)", "steady mu(I)", "accelerating (above theta_2)"),
}
#: summary keys that repeat a scene key or only describe paths (kept out of the table)
SKIPPED_SUMMARY = {"case", "profile_png", "section_png", "column_png", "vtk_file"}


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables as dotted keys; lists as JSON text (a column holds scalars)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "."))
        elif isinstance(v, list | tuple):
            out[name] = json.dumps(v)
        else:
            out[name] = v
    return out


def window(base: Scene, values: dict[str, Any]) -> tuple[float, float, str]:
    """(theta1, theta2, regime) of the point's material, closure and slope; NaN and '' where
    the values do not make a material (e.g. a negative density)."""
    try:
        tables: dict[str, dict[str, Any]] = {"material": {}, "model": {}, "channel": {}}
        for dotted, v in values.items():
            table, _, key = dotted.partition(".")
            if table in tables:
                tables[table][key] = v
        mat = dataclasses.replace(base.material, **tables["material"])
        mod = dataclasses.replace(base.model, **tables["model"])
        slope = float(tables["channel"].get("slope", base.channel.slope))
        if mod.closure not in GRANULAR_CLOSURES:
            return math.nan, math.nan, ""
        t1, t2 = steady_window(mat, mod, k_of(mat, mod))
    except (TypeError, ValueError, ZeroDivisionError, ArithmeticError):
        return math.nan, math.nan, ""
    if not (math.isfinite(t1) and math.isfinite(t2)):
        return t1, t2, ""
    names = REGIMES[mod.closure]
    return t1, t2, names[0] if slope <= t1 else names[2] if slope >= t2 else names[1]


def row(p: Point, base: Scene, varied: list[str], out: Path) -> dict[str, Any]:
    """The table row of one point."""
    rec = p.record or {"status": "pending", "reason": "not run: the sweep was stopped"}
    r: dict[str, Any] = {
        "point": p.index,
        "status": rec["status"],
        "reason": _first_line(str(rec.get("reason", ""))),
        "cached": p.cached,
    }
    r.update({k: p.values[k] for k in varied})
    t1, t2, regime = window(base, p.values)
    r.update(theta1_deg=t1, theta2_deg=t2, regime=regime)
    scene = flatten(_scene_dict(base, p))
    r.update({k: v for k, v in scene.items() if k not in r})
    summary = rec.get("summary") or {}
    for k, v in flatten(summary).items():
        if k not in SKIPPED_SUMMARY and k not in r:
            r[k] = v
    r["run_dir"] = str(point_dir(out, p.key)) if p.key else ""
    r["case_kept"] = str(rec.get("case", "")) if rec["status"] == "failed" else ""
    r["key"] = p.key or ""
    return r


def _scene_dict(base: Scene, p: Point) -> dict[str, Any]:
    if p.scene is not None:
        return p.scene.to_dict()
    data = base.to_dict()  # an invalid point: the base scene with the point's values on it
    for dotted, v in p.values.items():
        table, _, key = dotted.partition(".")
        data.setdefault(table, {})[key] = v
    return data


def _first_line(text: str) -> str:
    return text.strip().splitlines()[0] if text.strip() else ""


def frame(points: list[Point], base: Scene, varied: list[str], out: Path) -> Any:
    """The table as a pandas DataFrame, columns in the documented order."""
    import pandas as pd

    rows = [row(p, base, varied, out) for p in points]
    df = pd.DataFrame(rows)
    for col in df.columns:  # a column of mixed Python types (e.g. None and str) as text
        if df[col].dtype == object:
            kinds = {type(v) for v in df[col] if v is not None and v == v}
            if len(kinds) > 1:
                df[col] = [None if v is None else str(v) for v in df[col]]
    return df


def write_tables(df: Any, out: Path) -> tuple[Path, Path]:
    """``results.parquet`` and ``results.csv`` in ``out``, each replaced whole."""
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    parquet = out / "results.parquet"
    atomic_write_bytes(parquet, buf.getvalue())
    csv = out / "results.csv"
    atomic_write_bytes(csv, df.to_csv(index=False).encode())
    return parquet, csv
