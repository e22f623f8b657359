#!/usr/bin/env python3
"""Stress sweep and mesh convergence of the USGS flume surge (interFoam, issue 8): try to break it.

Usage: .venv/bin/python scripts/stress-flume.py [--out DIR] [--jobs N] [--quick]
       [--only ID,...] [--keep] [--before-drain] [--retable RAW.csv ...]

The base: scenes/usgs-flume.toml (mu(I), mu_s 0.80 as calibrated, the air film under the surge
drained; ``--before-drain``: mu_s 0.70 and no drain, the scene docs/stability.md's table was
measured on; the 60 m pad) on a mesh
twice as coarse along the bed as the shipped one: ``cell_size`` = 20 ``cell_height``, the
shipped cell_height h_g/64 = 2.6 cm (h_g = 1.667 m, the release's thickness), 8 343 cells. The
surge's body is 6 to 11 cm deep at the gauges, so the cells normal to the bed are the scarce
resolution; the coarser cells along the bed halve the cost. Axes, one at a time around the
base:

* mesh (``mesh-*``): ``[scenario] cell_height`` h_g/32 and h_g/128 at the base's cell_size
  (0.52 m), and ``cell_size`` 1.04 m and 0.26 m (the shipped mesh) at the base's
  cell_height, and 0.13 m (``mesh-along-0.13``, ``--only``: four times the shipped mesh's
  cost): the front speed and the runout against each direction's cell size, with
  Richardson's extrapolation over each series of three. Every run takes the pressure
  correctors of fricoll.foam.flume.pressure_correctors (16 on the base, 4 on h_g/32, 68 on
  h_g/128, 24 on 1.04 m, 8 on 0.26 m); h_g/128 is not in the default sweep (``--only``: at
  68 correctors an estimated 3 s per step), nor ``mesh-height-hg128-to-90m``, h_g/128 with
  half the rule's correctors up to 11.65 s, past the last gauge (1.5 h on a shared machine);
* time step: ``[scenario] max_courant`` 0.25 and 0.9 (the base 0.5; the rule gives them 8 and
  24 correctors);
* the pressure correctors (``[scenario] pressure_correctors``): half and twice the rule's:
  8 and 32 on the base, twice (16) on the shipped mesh (``correctors-double-shipped-mesh``,
  against ``mesh-along-0.26``), and twice and four times (8, 16) on h_g/32
  (``correctors-*-hg32``: does the rule's 4 hold on the coarse rows?);
* regularisation: ``[solver] regularization`` (the shear-rate floor, x sqrt(g/h_g)) 1e-5 and
  1e-2 (default 1e-4); ``[solver] viscosity_cap`` (x sqrt(g h_g^3)) 10 and 1000 (default 100);
  ``[scenario] pressure_floor`` 1e-3 and 1e-2 x rho' g h_g (default 0);
* the air film's drain (``[scenario] percolation_velocity``, docs/model.md section 14): 0.3 and
  3 m/s (default 1 m/s); with ``--before-drain`` these rows run at mu_s 0.70 with the drain.

The air's viscosity factor is not an axis: its trials (docs/stability.md) cut the time step
to 1e-4 s at x 100 and let sheets of grains ride on air at x 1e4, each by hand.

Each run is ``fricoll.run(scene, out=DIR/runs/<id>, plot=False)``; a failure is a row (outcome
``failed`` and its cause, the case kept), never a crash. ``checks`` compares a finished run
with issue 8's bounds: |mass_rel_error| <= 1e-6 (what left through the open top and outlet
counted), alpha in [0, 1] +- 1e-3, no NaN in the log, the front past all three gauges, the
deposit inside the domain and at rest (its front moved less than one column over the last
tenth of the run). ``d_speed`` and ``d_runout``: the change of the front speed (32 to 90 m)
and of the runout on the pad from the base. ``busy``: the machine's busy cores during the run.

``--only`` runs the ids given, in that order. ``--retable`` makes no runs: the tables again from
raw CSVs of earlier (or stopped) sweeps, later rows replacing earlier ids.

Writes ``DIR/stress-flume.raw.csv`` (row by row: a stopped sweep keeps its rows),
``DIR/stress-flume.csv``, ``DIR/stress-flume.md`` and ``DIR/stress-flume.json``, and prints the
markdown tables. A run on the base mesh (16 correctors) takes 7.5 to 12.5 min of interFoam on
the 2-core project machine, 7.5 alone and the rest beside another run (docs/stability.md has
each run's time): two side by side each take up to 1.6 x as long.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import shutil
import sys
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from study_rows import (  # beside this file
    CellFormat,
    attempt,
    busy_cpu,
    busy_since,
    markdown_table,
    richardson,
    run_rows,
)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pylib"))

SCENE = ROOT / "scenes" / "usgs-flume.toml"
H_G = 1.667  #: [m], the scene's [channel] depth: the release's thickness at the gate
CELL_HEIGHT = H_G / 64  #: [m], the shipped bed cells' height (the scene's default)
BASE_ALONG = 20.0  #: the base's cell_size / cell_height (the shipped mesh: 10)
NAN = re.compile(r"\bnan\b", re.IGNORECASE)
TIMEOUT_S = 3600.0
#: a heavy run's limit: h_g/128 with 34 correctors took 3 600 s for 7.2 of its 11.65 s with two
#: other runs on the machine's two cores (2026-12-23), and was stopped there
HEAVY_TIMEOUT_S = 6 * 3600.0
#: the smallest observed order a series is extrapolated at (below it, the differences barely
#: shrink and Richardson's correction d/(2^p - 1) is larger than the differences measured)
MIN_ORDER = 0.5

COLUMNS = (
    "id", "varied", "value", "cells", "cell_size_m", "cell_height_m", "max_courant_set",
    "correctors", "regularization", "viscosity_cap", "pressure_floor_Pa", "outcome", "cause",
    "checks", "nan", "time_steps", "max_courant", "front_speed_m_s", "d_speed",
    "speed_32_66_m_s", "speed_66_90_m_s", "arrival_32_s", "arrival_90_s", "peak_32_m",
    "peak_66_m", "peak_90_m", "runout_m", "d_runout", "runout_body_m", "deposit_on_pad_m3",
    "mass_rel_error",
    "outflow_outlet_rel", "outflow_atmosphere_rel", "alpha_min", "alpha_max",
    "front_speed_final_m_s", "reached_domain_end", "simulated_time_s", "solver_wall_time_s",
    "wall_s", "busy",
)  # fmt: skip


@dataclass(frozen=True)
class Spec:
    id: str
    varied: str
    value: str
    scenario: dict[str, Any] = field(default_factory=dict)  #: [scenario] keys over the base's
    solver: dict[str, Any] = field(default_factory=dict)  #: [solver] keys
    #: [scenario] pressure_correctors = this x the rule's (fricoll.foam.flume), None: the rule
    corrector_factor: float | None = None
    #: run only this many of the base's frames (its write_interval kept): past the last gauge
    end_frames: int | None = None
    floor_ratio: float | None = None  #: pressure_floor / (rho' g h_g)
    quick: bool = False
    heavy: bool = False  #: left out of the default sweep (``--only`` runs it)
    before_drain: bool = False  #: the scene as the table was measured (``--before-drain``)


#: ``--before-drain``: the shipped scene as docs/stability.md's table was measured (2026-12-23,
#: before the air film's drain: mu_s 0.70 for its 9.97 m/s, no percolation)
BEFORE_DRAIN = {"model": {"mu_s": 0.70, "mu_2": 0.98}, "scenario": {"percolation_velocity": 0.0}}


def base_mesh(cell_height: float = CELL_HEIGHT, along: float = BASE_ALONG) -> dict[str, float]:
    return {"cell_height": round(cell_height, 9), "cell_size": round(along * CELL_HEIGHT, 9)}


def specs() -> list[Spec]:
    s = [Spec("default", "default", "base", quick=True)]
    for n in (32, 128):
        mesh = base_mesh(H_G / n)
        s.append(Spec(f"mesh-height-hg{n}", "cell_height", f"h_g/{n}", mesh, quick=n == 32,
                      heavy=n == 128))  # fmt: skip
    # h_g/128 with half the rule's 68 correctors, stopped past the 90 m gauge (38 of 60 frames,
    # 11.65 s): the front speed normal to the bed where the full run costs hours
    label = "h_g/128, 34 correctors, to 11.65 s"
    s.append(Spec("mesh-height-hg128-to-90m", "cell_height", label, base_mesh(H_G / 128),
                  corrector_factor=0.5, end_frames=38, heavy=True))  # fmt: skip
    for name, factor in (("double", 2.0), ("quadruple", 4.0)):  # is the rule's 4 enough there?
        s.append(Spec(f"correctors-{name}-hg32", "correctors", f"{name} the rule's, h_g/32",
                      base_mesh(H_G / 32), corrector_factor=factor))  # fmt: skip
    for along in (40.0, 10.0, 5.0):  # 0.13 m: four times the shipped mesh's cost, --only
        mesh = base_mesh(along=along)
        size = f"{mesh['cell_size']:.2f}"
        s.append(Spec(f"mesh-along-{size}", "cell_size", f"{size} m", mesh, heavy=along == 5.0))
    for co in (0.25, 0.9):
        s.append(Spec(f"max_courant-{co}", "max_courant", str(co), {"max_courant": co}))
    for name, factor in (("half", 0.5), ("double", 2.0)):
        s.append(Spec(f"correctors-{name}", "correctors", f"{name} the rule's",
                      corrector_factor=factor))  # fmt: skip
    s.append(Spec("correctors-double-shipped-mesh", "correctors", "double, the shipped mesh",
                  base_mesh(along=10.0), corrector_factor=2.0))  # fmt: skip
    for reg in (1e-5, 1e-2):
        s.append(Spec(f"regularization-{reg:g}", "regularization", f"{reg:g}",
                      solver={"regularization": reg}))  # fmt: skip
    for cap in (10.0, 1000.0):
        s.append(Spec(f"viscosity_cap-{cap:g}", "viscosity_cap", f"{cap:g}",
                      solver={"viscosity_cap": cap}))  # fmt: skip
    for r in (1e-3, 1e-2):
        s.append(Spec(f"pressure_floor-{r:g}", "pressure_floor", f"{r:g} x rho' g h_g",
                      floor_ratio=r))  # fmt: skip
    for w in (0.3, 3.0):  # the air film's drain, a numerical device: how much does it move?
        s.append(Spec(f"percolation-{w:g}", "percolation_velocity", f"{w:g} m/s",
                      {"percolation_velocity": w}))  # fmt: skip
    return s


def scene_data(spec: Spec) -> dict[str, Any]:
    data = tomllib.loads(SCENE.read_text())
    data["name"] = f"stress-flume-{spec.id}"
    if spec.before_drain:
        for table, keys in BEFORE_DRAIN.items():
            data[table].update(keys)
    sc = data["scenario"]
    sc.update(base_mesh())
    sc.update(spec.scenario)
    if spec.solver:
        data.setdefault("solver", {}).update(spec.solver)
    if spec.floor_ratio is not None:
        m, ch = data["material"], data["channel"]
        buoyant = m["solid_fraction"] * (m["particle_density"] - m["fluid_density"])
        sc["pressure_floor"] = spec.floor_ratio * buoyant * 9.81 * ch["depth"]
    if spec.corrector_factor is not None or spec.end_frames is not None:
        before = plan(data, spec.id)
        if spec.corrector_factor is not None:
            sc["pressure_correctors"] = max(1, round(spec.corrector_factor * before.correctors))
        if spec.end_frames is not None:
            sc["write_interval"] = before.write_interval
            sc["end_time"] = spec.end_frames * before.write_interval
    return data


def plan(data: dict[str, Any], sid: str) -> Any:
    """The scene of ``data`` as the loader reads it, and its flume plan."""
    from fricoll.core.scene import parse_scene
    from fricoll.foam.flume import plan_flume

    return plan_flume(parse_scene(data, source=f"{sid}.toml"))


def log_facts(log: Path) -> dict[str, Any]:
    """NaN and the time steps, read back from an interFoam log."""
    if not log.is_file():
        return {}
    text = log.read_text(errors="replace")
    return {
        "nan": bool(NAN.search(text)),
        "time_steps": len(re.findall(r"^Time = ", text, re.MULTILINE)),
    }


def val(row: dict[str, Any], key: str) -> float:
    v = row.get(key)
    try:
        return float(v) if v not in (None, "") else math.nan
    except (TypeError, ValueError):
        return math.nan


def checks(row: dict[str, Any]) -> str:
    broke = []
    if not abs(val(row, "mass_rel_error")) <= 1e-6:
        broke.append("mass>1e-6")
    if not (val(row, "alpha_min") >= -1e-3 and val(row, "alpha_max") <= 1 + 1e-3):
        broke.append("alpha out of [0,1]+-1e-3")
    if row.get("nan"):
        broke.append("NaN")
    if math.isnan(val(row, "arrival_90_s")):
        broke.append("not past 90 m")
    if row.get("reached_domain_end"):
        broke.append("left the domain")
    moved = val(row, "front_speed_final_m_s") * 0.1 * val(row, "simulated_time_s")
    if not moved <= 1.01 * val(row, "cell_size_m"):
        broke.append("front moving")
    return "pass" if not broke else " ".join(broke)


def one(args: tuple[Spec, Path, bool]) -> dict[str, Any]:
    spec, out, keep = args
    from fricoll.core.scene import parse_scene
    from fricoll.foam.flume import plan_flume
    from fricoll.foam.interfoam import courant_limit

    data = scene_data(spec)
    scene = parse_scene(data, source=f"{spec.id}.toml")
    the_plan = plan_flume(scene)
    row: dict[str, Any] = {  # the values the loader and the plan give the run
        "id": spec.id,
        "varied": spec.varied,
        "value": spec.value,
        "max_courant_set": courant_limit(scene),
        "regularization": scene.solver.regularization,
        "viscosity_cap": scene.solver.viscosity_cap,
        "pressure_floor_Pa": the_plan.pressure_floor,
        "cell_size_m": scene.scenario.cell_size,
        "cell_height_m": scene.scenario.cell_height,
        "correctors": the_plan.correctors,
    }
    run_dir = out / "runs" / spec.id
    mark = busy_cpu()
    limit = HEAVY_TIMEOUT_S if spec.heavy else TIMEOUT_S
    res, failure = attempt(data, run_dir, limit, log_facts)
    row.update(failure)
    if res is not None:
        s = res.summary
        row.update({k: s[k] for k in COLUMNS if k in s})
        for g, t, peak in zip(s["gauges_m"], s["front_arrival_s"], s["peak_depth_m"], strict=True):
            row[f"arrival_{g:g}_s"], row[f"peak_{g:g}_m"] = t, peak
        speeds = s["front_speed_between_gauges_m_s"]
        row["speed_32_66_m_s"], row["speed_66_90_m_s"] = [*speeds, None, None][:2]
        row.update(outcome="ok", cause="")
        row["nan"] = log_facts(res.case / "log.interFoam").get("nan", False)
        row["checks"] = checks(row)
        if not keep:
            shutil.rmtree(res.case, ignore_errors=True)
    row["wall_s"], row["busy"] = busy_since(mark)
    return row


def finish(rows: list[dict[str, Any]]) -> None:
    """Each row's change of front speed (relative) and runout [m] from the base."""
    base = next((r for r in rows if r["id"] == "default" and r["outcome"] == "ok"), None)
    for r in rows:
        ok = base is not None and r["outcome"] == "ok"
        u, u0 = val(r, "front_speed_m_s"), val(base or {}, "front_speed_m_s")
        r["d_speed"] = u / u0 - 1 if ok else None
        r["d_runout"] = val(r, "runout_m") - val(base or {}, "runout_m") if ok else None


def convergence(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The two mesh series (normal to the bed, along it), three meshes each, extrapolated."""
    by_id = {r["id"]: r for r in rows}
    series = {
        "cell_height (cell_size 0.52 m)": ["mesh-height-hg32", "default", "mesh-height-hg128"],
        "cell_size (cell_height h_g/64)": ["mesh-along-1.04", "default", "mesh-along-0.26"],
        "cell_size, finer (cell_height h_g/64)": ["default", "mesh-along-0.26", "mesh-along-0.13"],
    }
    out = []
    for name, ids in series.items():
        got = [by_id.get(i) for i in ids]
        if not all(r and r["outcome"] == "ok" for r in got):
            continue
        entry: dict[str, Any] = {"series": name, "ids": ids}
        for key in ("front_speed_m_s", "runout_m", "runout_body_m", "speed_66_90_m_s", "peak_66_m"):
            v = [val(r, key) for r in got if r]
            order, ext = richardson(*v) or (math.nan, math.nan)
            entry[key] = {"values": v, "extrapolated": ext, "order": order}
        out.append(entry)
    return out


#: how the tables write each float column (study_rows.cell; others .3g)
FORMATS: dict[str, CellFormat] = {
    **dict.fromkeys(
        ("wall_s", "solver_wall_time_s", "time_steps", "pressure_floor_Pa", "cells"), ".0f"
    ),
    **dict.fromkeys(
        (
            "busy",
            "max_courant",
            "runout_m",
            "runout_body_m",
            "front_speed_m_s",
            "speed_32_66_m_s",
            "speed_66_90_m_s",
        ),
        ".2f",
    ),
    "d_runout": "+.2f",
    "d_speed": lambda v: f"{100 * v:+.1f} %",
    **dict.fromkeys(("peak_32_m", "peak_66_m", "peak_90_m", "cell_size_m", "cell_height_m"), ".3f"),
    **dict.fromkeys(("mass_rel_error", "alpha_min", "outflow_outlet_rel"), ".1e"),
}


TABLE = (
    ("varied", "varied"), ("value", "value"), ("cells", "cells"), ("time_steps", "steps"),
    ("max_courant", "max Co"), ("front_speed_m_s", "front 32-90 m/s"), ("d_speed", "change"),
    ("speed_66_90_m_s", "66-90 m/s"), ("peak_66_m", "peak at 66 m"), ("runout_m", "runout m"),
    ("d_runout", "change m"), ("runout_body_m", "body runout m"),
    ("mass_rel_error", "volume"), ("outflow_outlet_rel", "out"),
    ("alpha_min", "alpha min"), ("alpha_max", "alpha max"), ("nan", "NaN"),
    ("solver_wall_time_s", "interFoam s"), ("busy", "busy"), ("outcome", "outcome"),
    ("checks", "checks"),
)  # fmt: skip
TEXT = ("varied", "value", "nan", "outcome", "checks")


def convergence_table(conv: list[dict[str, Any]]) -> str:
    lines = [
        "| series | quantity | coarse | base | fine | extrapolated | order |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for e in conv:
        for key in ("front_speed_m_s", "runout_m", "runout_body_m", "speed_66_90_m_s", "peak_66_m"):
            q = e[key]
            cells = [f"{x:.3f}" for x in q["values"]]
            # an order below MIN_ORDER is not the asymptotic range: no extrapolation
            asymptotic = not math.isnan(q["order"]) and q["order"] >= MIN_ORDER
            ext = f"{q['extrapolated']:.3f}" if asymptotic else "—"
            order = "—" if math.isnan(q["order"]) else f"{q['order']:.2f}"
            lines.append(f"| {e['series']} | {key} | {' | '.join(cells)} | {ext} | {order} |")
    return "\n".join(lines)


def read_rows(paths: list[Path]) -> list[dict[str, Any]]:
    """The rows of raw CSVs, numbers parsed and the checks made again; later ids win."""
    by_id: dict[str, dict[str, Any]] = {}
    for path in paths:
        with path.open() as f:
            for r in csv.DictReader(f):
                row: dict[str, Any] = {}
                for k, v in r.items():
                    if k in TEXT or k in ("id", "cause") or v == "":
                        row[k] = v if v != "" else None
                    elif v in ("True", "False"):
                        row[k] = v == "True"
                    else:
                        try:
                            row[k] = float(v)
                        except ValueError:
                            row[k] = v
                row["nan"] = r.get("nan") == "True"
                if row.get("outcome") == "ok":
                    row["checks"] = checks(row)
                by_id[r["id"]] = row
    return list(by_id.values())


def write_tables(rows: list[dict[str, Any]], out: Path, head: str, info: dict[str, Any]) -> None:
    """The CSV, the markdown tables and the JSON of a sweep's rows, in the sweep's order."""
    order = {s.id: i for i, s in enumerate(specs())}
    rows = sorted((r for r in rows if r["id"] in order), key=lambda r: order[r["id"]])
    finish(rows)
    with (out / "stress-flume.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    conv = convergence(rows)
    md = head + "\n\n" + markdown_table(rows, TABLE, TEXT, FORMATS)
    if conv:
        md += "\n\n" + convergence_table(conv)
    (out / "stress-flume.md").write_text(md + "\n")
    (out / "stress-flume.json").write_text(
        json.dumps({"machine": info, "rows": rows, "convergence": conv}, indent=1, default=str)
        + "\n"
    )
    print(md)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="/tmp/fricoll-stress-flume", type=Path)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="the base and h_g/32 only")
    ap.add_argument("--only", help="comma-separated run ids")
    ap.add_argument("--keep", action="store_true", help="keep the cases of finished runs")
    ap.add_argument("--retable", type=Path, nargs="+", help="no runs: the tables of raw CSVs")
    ap.add_argument(
        "--before-drain",
        action="store_true",
        help="the scene as docs/stability.md's table was measured (mu_s 0.70, no drain)",
    )
    a = ap.parse_args()
    from fricoll.base.jsonout import machine_info

    info = machine_info()
    if a.retable:
        a.out.mkdir(parents=True, exist_ok=True)
        rows = read_rows(a.retable)
        head = f"{len(rows)} runs from {', '.join(map(str, a.retable))}; tabled {info['date_utc']}"
        write_tables(rows, a.out, head, info)
        return 0
    todo = specs()
    if a.only:  # run in the order given; the tables in the sweep's order
        by_id = {s.id: s for s in todo}
        unknown = [i for i in a.only.split(",") if i not in by_id]
        if unknown:
            ap.error(f"--only: unknown run ids {unknown}; known: {list(by_id)}")
        todo = [by_id[i] for i in a.only.split(",")]
    elif a.quick:
        todo = [s for s in todo if s.quick]
    else:
        todo = [s for s in todo if not s.heavy]
    if a.before_drain:
        todo = [replace(s, before_drain=True) for s in todo]
    a.out.mkdir(parents=True, exist_ok=True)
    mark = busy_cpu()
    rows = run_rows(
        one,
        [(s, a.out, a.keep) for s in todo],
        a.out / "stress-flume.raw.csv",
        COLUMNS,
        a.jobs,
        lambda r: (
            f"{r['id']}: {r['outcome']} {r.get('checks', '')} {r['wall_s']:.0f} s "
            f"front {r.get('front_speed_m_s')} {r.get('cause', '')}"
        ),
    )
    wall, busy = busy_since(mark)
    head = (
        f"{len(rows)} runs in {wall:.0f} s wall, {a.jobs} at a time, busy cores {busy:.2f}; "
        f"{info['cpu_model']}, {info['nproc']} cores, {info['os']}, Python {info['python']}, "
        f"{info['date_utc']}"
    )
    write_tables(rows, a.out, head, info)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
