#!/usr/bin/env python3
"""Stress sweep of the free-surface uniform scenario (interFoam, issue 8): try to break it.

Usage: .venv/bin/python scripts/stress-surge.py [--out DIR] [--quick | --added | --only ID,...]
       [--keep]

Two bases, both ``[scenario] kind = "uniform"`` from rest:

* ``fc``: scenes/uniform-free-surface.toml (glass beads in water, frictional-collisional);
* ``mui``: scenes/sedfoam-avalanche-mu-i.toml with ``[scenario] kind = "uniform"`` added (mu(I),
  scaled units), built as a dict and parsed with fricoll.core.scene.parse_scene.

Axes, one at a time around the defaults (max_courant 0.5, diffusion number 40, viscosity_cap
10, regularization 1e-4, pressure_floor 0): mesh (cells_depth 30, 60, 120, 240), Courant
number (0.1, 0.5, 1.0), the diffusion number of the time step (20, 40, 80, 160, and 320 beyond
the axis to find the limit), viscosity_cap (3, 10, 100), regularization (1e-5, 1e-4, 1e-3),
pressure_floor (0, 1e-3 and 1e-2 x the bed's rho' g cos(theta) h). Every axis but the mesh runs
on cells_depth 60 (the scene's default is 120) to keep the sweep near 15 minutes on 2 cores;
then a few corners chosen because they look dangerous, and five runs added after the first
sweep to bracket the limits it found (``ADDED``; ``--added`` runs only these). The diffusion
number is the module constant fricoll.foam.surge.DIFFUSION_NUMBER, monkeypatched for the run
(``dn`` in the CSV).

Each run is ``fricoll.run(scene, out=DIR/runs/<id>, plot=False)``; a SolverError is a row
(outcome ``failed`` and its cause, the case kept), never a crash. ``checks`` compares a
finished run with issue 8's bounds: discharge within 1 %, interior profile within 2 %,
|mass_rel_error| <= 1e-6, alpha in [-1e-6, 1 + 1e-6], drift over the last tenth below 1e-3;
it lists what broke. ``nan``: the solver's log has a NaN. ``busy`` is the machine's busy
cores during the run (/proc/stat, as scripts/bench-sweep.py), 1 for this run alone.

Writes ``DIR/stress-surge.csv`` (row by row as the sweep goes) and ``DIR/stress-surge.md``,
and prints the markdown table.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import shutil
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import fricoll
import fricoll.foam.surge as surge
from fricoll.base.errors import FricollError, SolverError
from fricoll.base.jsonout import machine_info
from fricoll.core.reference import reference
from fricoll.core.scene import Scene, parse_scene
from study_rows import CellFormat, markdown_table  # scripts/study_rows.py, beside this file

ROOT = Path(__file__).resolve().parent.parent
CPU_TICK = os.sysconf("SC_CLK_TCK")
AXIS_CELLS = 60  #: cells_depth of every axis but the mesh
#: the runs added after the first sweep (docs/stability.md)
ADDED = (
    "fc-corner-dn80+cells120",
    "fc-corner-dn120+cells120",
    "fc-corner-dn80+cells240",
    "fc-viscosity_cap-30.0",
    "mui-corner-dn320+cells120",
)
DEFAULT_DN = surge.DIFFUSION_NUMBER
NAN = re.compile(r"\bnan\b", re.IGNORECASE)

COLUMNS = (
    "id",
    "closure",
    "varied",
    "value",
    "cells_depth",
    "cells",
    "dn",
    "max_courant_set",
    "viscosity_cap",
    "regularization",
    "pressure_floor_Pa",
    "outcome",
    "cause",
    "checks",
    "nan",
    "time_steps",
    "wall_s",
    "solver_wall_s",
    "busy",
    "max_courant",
    "discharge_rel_error",
    "profile_max_rel_error_interior",
    "mass_rel_error",
    "alpha_min",
    "alpha_max",
    "discharge_drift_last_tenth",
    "simulated_time_s",
    "end_time_s",
)


def busy_cpu_s() -> float:
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    return (sum(v) - v[3] - v[4]) / CPU_TICK


def base_scene(name: str) -> Scene:
    if name == "fc":
        return fricoll.load_scene(ROOT / "scenes" / "uniform-free-surface.toml")
    data = tomllib.loads((ROOT / "scenes" / "sedfoam-avalanche-mu-i.toml").read_text())
    data["scenario"] = {"kind": "uniform"}
    return parse_scene(data)


def bed_stress(scene: Scene) -> float:
    """rho' g cos(theta) h [Pa]: the effective normal stress at the bed."""
    m, ch = scene.material, scene.channel
    return m.buoyant_density * ch.gravity * math.cos(ch.theta) * ch.depth


@dataclass(frozen=True)
class Spec:
    id: str
    base: str
    varied: str
    value: str
    values: dict[str, Any] = field(default_factory=dict)
    dn: float = DEFAULT_DN
    floor_ratio: float | None = None  #: pressure_floor as a fraction of bed_stress
    quick: bool = False


def specs() -> list[Spec]:
    s: list[Spec] = []
    for b in ("fc", "mui"):

        def add(varied: str, value: Any, b: str = b, **kw: Any) -> None:
            values = {"scenario.cells_depth": AXIS_CELLS, **kw.pop("values", {})}
            s.append(Spec(f"{b}-{varied}-{value}", b, varied, str(value), values, **kw))

        add("default", "defaults", quick=True)
        for n in (30, 120, 240):
            add("cells_depth", n, values={"scenario.cells_depth": n}, quick=n == 30)
        for co in (0.1, 1.0):
            add("max_courant", co, values={"scenario.max_courant": co})
        for dn in (20, 80, 160, 320):
            add("dn", dn, dn=dn, quick=dn == 160)
        for cap in (3.0, 100.0):
            add("viscosity_cap", cap, values={"solver.viscosity_cap": cap})
        for reg in (1e-5, 1e-3):
            add("regularization", reg, values={"solver.regularization": reg})
        for r in (1e-3, 1e-2):
            add("pressure_floor", f"{r:g}xbed", floor_ratio=r)
        # corners
        add("corner", "dn80+Co1", dn=80, values={"scenario.max_courant": 1.0})
        add("corner", "dn160+cells120", dn=160, values={"scenario.cells_depth": 120})
        add("corner", "dn160+Co1+cells30", dn=160, values={
            "scenario.cells_depth": 30, "scenario.max_courant": 1.0})  # fmt: skip
        add("corner", "cap100+dn80", dn=80, values={"solver.viscosity_cap": 100.0})
        add("corner", "cap3+reg1e-3+floor1e-3", floor_ratio=1e-3, values={
            "solver.viscosity_cap": 3.0, "solver.regularization": 1e-3})  # fmt: skip
        # added after the first sweep, to bracket the limits it found
        if b == "fc":
            add("corner", "dn80+cells120", dn=80, values={"scenario.cells_depth": 120})
            add("corner", "dn120+cells120", dn=120, values={"scenario.cells_depth": 120})
            add("corner", "dn80+cells240", dn=80, values={"scenario.cells_depth": 240})
            add("viscosity_cap", 30.0, values={"solver.viscosity_cap": 30.0})
        else:
            add("corner", "dn320+cells120", dn=320, values={"scenario.cells_depth": 120})
    return s


def scan_log(log: Path | None, end_time: float, q_theory: float) -> dict[str, Any]:
    """Steps, max Courant, alpha range and NaN of a (failed) run, read back from its log."""
    if log is None or not log.is_file():
        return {}
    mon = surge.InterMonitor(end_time, q_theory)
    nan = False
    for line in log.read_text(errors="replace").splitlines():
        nan = nan or bool(NAN.search(line))
        try:
            mon(line.strip())
        except ValueError:
            nan = True
    out: dict[str, Any] = {"time_steps": mon.steps, "max_courant": mon.max_courant, "nan": nan}
    if mon.times:
        out.update(
            simulated_time_s=mon.times[-1],
            alpha_min=mon.alpha_min,
            alpha_max=mon.alpha_max,
            discharge_rel_error=(mon.discharges[-1] - q_theory) / q_theory,
            mass_rel_error=(mon.volumes[-1] - mon.volumes[0]) / mon.volumes[0],
        )
    return out


def checks(row: dict[str, Any]) -> str:
    broke = []

    def val(k: str) -> float:
        v = row.get(k)
        return float(v) if v is not None else math.nan

    if not abs(val("discharge_rel_error")) <= 0.01:
        broke.append("q>1%")
    if not val("profile_max_rel_error_interior") <= 0.02:
        broke.append("profile>2%")
    if not abs(val("mass_rel_error")) <= 1e-6:
        broke.append("mass>1e-6")
    if not (val("alpha_min") >= -1e-6 and val("alpha_max") <= 1 + 1e-6):
        broke.append("alpha out of [0,1]")
    if not abs(val("discharge_drift_last_tenth")) <= 1e-3:
        broke.append("drift>1e-3")
    return "pass" if not broke else " ".join(broke)


def run_one(spec: Spec, out: Path, keep: bool) -> dict[str, Any]:
    base = base_scene(spec.base)
    values = dict(spec.values)
    if spec.floor_ratio is not None:
        values["scenario.pressure_floor"] = spec.floor_ratio * bed_stress(base)
    scene = base.with_values(values)
    ref = reference(scene)
    surge.DIFFUSION_NUMBER = spec.dn
    try:
        plan = surge.plan_uniform(scene, ref)
        row: dict[str, Any] = {
            "id": spec.id,
            "closure": scene.model.closure,
            "varied": spec.varied,
            "value": spec.value,
            "cells_depth": plan.cells_depth,
            "cells": plan.cells_x * plan.cells_y,
            "dn": spec.dn,
            "max_courant_set": scene.scenario.max_courant,
            "viscosity_cap": scene.solver.viscosity_cap,
            "regularization": scene.solver.regularization,
            "pressure_floor_Pa": plan.pressure_floor,
            "end_time_s": plan.end_time,
        }
        run_dir = out / "runs" / spec.id
        if run_dir.exists():
            shutil.rmtree(run_dir)
        t, b = time.perf_counter(), busy_cpu_s()
        try:
            result = fricoll.run(scene, out=run_dir, plot=False)
        except SolverError as e:
            wall = time.perf_counter() - t
            row.update(outcome="failed", cause=e.cause.splitlines()[0], wall_s=wall)
            row.update(scan_log(e.log, plan.end_time, ref.discharge))
            row["checks"] = "-"
        except FricollError as e:  # e.g. an unreadable field of a blown-up run
            wall = time.perf_counter() - t
            row.update(outcome="failed", cause=f"{type(e).__name__}: {str(e).splitlines()[0]}")
            row.update(wall_s=wall, checks="-")
            row.update(scan_log(run_dir / "case" / "log.interFoam", plan.end_time, ref.discharge))
        else:
            wall = time.perf_counter() - t
            S = result.summary
            row.update({k: S.get(k) for k in COLUMNS if k in S})
            row.update(outcome="ok", cause="", wall_s=wall, solver_wall_s=S["solver_wall_time_s"])
            row["nan"] = scan_log(result.case / "log.interFoam", plan.end_time, ref.discharge).get(
                "nan", False
            ) or not all(
                math.isfinite(float(S[k]))
                for k in ("discharge_rel_error", "profile_max_rel_error_interior", "alpha_max")
            )
            row["checks"] = checks(row)
            if not keep:
                shutil.rmtree(result.case, ignore_errors=True)
        row["busy"] = (busy_cpu_s() - b) / wall
    finally:
        surge.DIFFUSION_NUMBER = DEFAULT_DN
    return row


#: how the tables write each float column (study_rows.cell; others .3g)
FORMATS: dict[str, CellFormat] = {
    **dict.fromkeys(("wall_s", "solver_wall_s"), ".1f"),
    "busy": ".2f",
    "discharge_rel_error": lambda v: f"{100 * v:+.3f} %",
    "profile_max_rel_error_interior": lambda v: f"{100 * v:.3f} %",
}


TABLE = (
    ("closure", "closure"),
    ("varied", "varied"),
    ("value", "value"),
    ("cells_depth", "cells deep"),
    ("time_steps", "steps"),
    ("wall_s", "wall [s]"),
    ("busy", "busy cores"),
    ("max_courant", "max Co"),
    ("discharge_rel_error", "q error"),
    ("profile_max_rel_error_interior", "interior profile"),
    ("mass_rel_error", "mass"),
    ("alpha_min", "alpha min"),
    ("alpha_max", "alpha max"),
    ("discharge_drift_last_tenth", "drift"),
    ("nan", "NaN"),
    ("outcome", "outcome"),
    ("checks", "checks"),
)


TEXT = ("closure", "varied", "value", "nan", "outcome", "checks")


def table(rows: list[dict[str, Any]]) -> str:
    return markdown_table(rows, TABLE, TEXT, FORMATS)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="stress-surge-out", type=Path)
    ap.add_argument("--quick", action="store_true", help="a few runs only (a smoke test)")
    ap.add_argument("--only", help="comma-separated run ids")
    ap.add_argument("--added", action="store_true", help="only the runs added after the first")
    ap.add_argument("--keep", action="store_true", help="keep the cases of successful runs")
    a = ap.parse_args()
    todo = specs()
    if a.only:
        ids = set(a.only.split(","))
        todo = [s for s in todo if s.id in ids]
    elif a.added:
        todo = [s for s in todo if s.id in ADDED]
    elif a.quick:
        todo = [s for s in todo if s.quick]
    a.out.mkdir(parents=True, exist_ok=True)
    info = machine_info()
    t0, b0 = time.perf_counter(), busy_cpu_s()
    rows: list[dict[str, Any]] = []
    with open(a.out / "stress-surge.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for i, spec in enumerate(todo):
            row = run_one(spec, a.out, a.keep)
            rows.append(row)
            w.writerow(row)
            f.flush()
            print(
                f"[{i + 1}/{len(todo)}] {spec.id}: {row['outcome']} {row.get('checks', '')} "
                f"{row['wall_s']:.1f} s {row.get('cause', '')}",
                file=sys.stderr,
                flush=True,
            )
    wall = time.perf_counter() - t0
    busy = (busy_cpu_s() - b0) / wall
    md = table(rows)
    head = (
        f"{len(rows)} runs in {wall:.0f} s wall, busy cores {busy:.2f} over the sweep; "
        f"{info['cpu_model']}, {info['nproc']} cores, {info['os']}, Python {info['python']}, "
        f"{info['date_utc']}"
    )
    (a.out / "stress-surge.md").write_text(head + "\n\n" + md + "\n")
    (a.out / "stress-surge.json").write_text(
        json.dumps({"machine": info, "wall_s": wall, "busy_cores": busy, "rows": rows}, indent=1)
    )
    print(head)
    print()
    print(md)


if __name__ == "__main__":
    main()
