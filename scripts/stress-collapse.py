#!/usr/bin/env python3
"""Stress sweep of the granular column collapse (interFoam, issue 8): try to break it.

Usage: .venv/bin/python scripts/stress-collapse.py [--out DIR] [--jobs N] [--quick]
       [--only ID,...] [--keep] [--retable RAW.csv ...]

The base: scenes/glass-bead-collapse.toml with L0 = 0.3 m (a = 0.5, H0 = 0.15 m; 40 cells along
L0, 3 248 cells), with mu(I) (``mui``) and with the seed's frictional-collisional closure
(``fc``, k = tan 22 deg, A = FC_A, C = 0.5; only the runs FC_RUNS). Axes, one at a time
around the defaults:

* mesh: ``[scenario] cell_size`` L0/20 (the finer meshes: scripts/bench-collapse.py);
* time step: maxDeltaT 0.005, 0.02 and 0.04 sqrt(H0/g) (the module constant
  fricoll.foam.collapse.MAX_DELTA_T_TIMES, monkeypatched; the default 0.01), and
  ``[scenario] max_courant`` 0.25 and 1.0 at 0.04 sqrt(H0/g) (where the Courant number,
  not maxDeltaT, sets the step);
* regularisation: ``[solver] regularization`` (the shear-rate floor, x sqrt(g/H0)) 1e-5, 1e-3,
  1e-2 (default 1e-4); ``[solver] viscosity_cap`` (x sqrt(g H0^3)) 10 and 1000 (default 100);
  ``[scenario] pressure_floor`` 1e-3 and 1e-2 x rho' g H0;
* the air: ``[scenario] percolation_velocity`` 0.1 and 10 x its Darcy default, and the air's
  viscosity factor (fricoll.foam.collapse.AIR_VISCOSITY_FACTOR, monkeypatched) 1e2 and 1e4
  (default 1e3).

Each run is ``fricoll.run(scene, out=DIR/runs/<id>, plot=False)``; a failure is a row (outcome
``failed`` and its cause, the case kept), never a crash. ``checks`` compares a finished run with
issue 8's bounds: |mass_rel_error| <= 1e-6, alpha in [0, 1] +- 1e-3 (the runner's own bound), no
NaN in the log, the front at rest over the last tenth of the run (within one cell), and the
runout within the 25 % band of the law of Lajeunesse et al. (2005). ``front_1d_lin_rel`` is
dL/L0 at the front where the deposit is one grain thick, between column centres (the
half-cell runout is quantised to the cell); ``d_runout`` its change from the base's own default
run. ``busy``: the machine's busy cores during the run.

Writes ``DIR/stress-collapse.csv`` (row by row) and ``DIR/stress-collapse.md``, and prints the
markdown table. ``--jobs 2`` runs two at a time (the 22 runs took about 26 min one at a
time, beside other runs).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from study_rows import (  # scripts/study_rows.py, beside this file
    CellFormat,
    attempt,
    busy_cpu,
    busy_since,
    markdown_table,
    run_rows,
)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pylib"))

SCENE = ROOT / "scenes" / "glass-bead-collapse.toml"
L0 = 0.3  #: [m]: a = 0.5 with the scene's H0 = 0.15 m
CELLS = 40  #: along L0, the default mesh
FC_A = 25.0  #: the collisional coefficient of the fc base (docs/model.md section 13)
NAN = re.compile(r"\bnan\b", re.IGNORECASE)
TIMEOUT_S = 1800.0
#: the fc base runs the corners of each axis only (the machine's time)
FC_RUNS = {
    "fc-default-defaults", "fc-max_delta_t-0.04", "fc-max_courant-1.0-dt0.04",
    "fc-regularization-0.01", "fc-viscosity_cap-10.0",
}  # fmt: skip
#: the shortest span the summary's final front speed is taken over, x the run's time: the
#: write times from 0.9 of it to its end, 60 frames (fricoll.foam.collapse's STOP_TAIL, FRAMES)
TAIL = 5.0 / 60.0
H0 = 0.15  #: [m], the scene's column height: the run's time when a row does not have it
GRAIN = 1.15e-3  #: [m], the scene's particle_diameter

COLUMNS = (
    "id", "closure", "varied", "value", "cells", "max_delta_t_times", "max_courant_set",
    "regularization", "viscosity_cap", "pressure_floor_Pa", "percolation_velocity_m_s",
    "air_viscosity_factor", "outcome", "cause", "checks", "nan", "time_steps", "max_courant",
    "runout_rel", "front_1d_lin_rel", "d_runout", "runout_over_law", "final_height_rel",
    "final_height_over_law",
    "mass_rel_error", "alpha_min", "alpha_max", "trapped_air_rel", "front_speed_final_m_s",
    "front_settled_time_s", "simulated_time_s", "cell_size_m", "solver_wall_time_s", "wall_s",
    "busy",
)  # fmt: skip


@dataclass(frozen=True)
class Spec:
    id: str
    base: str
    varied: str
    value: str
    tables: dict[str, dict[str, Any]] = field(default_factory=dict)
    dt_times: float | None = None  #: MAX_DELTA_T_TIMES, None: the module's
    air_factor: float | None = None  #: AIR_VISCOSITY_FACTOR, None: the module's
    floor_ratio: float | None = None  #: pressure_floor / (rho' g H0)
    percolation_ratio: float | None = None  #: percolation_velocity / its default
    quick: bool = False


def specs() -> list[Spec]:
    s: list[Spec] = []
    for b in ("mui", "fc"):

        def add(varied: str, value: Any, b: str = b, **kw: Any) -> None:
            spec = Spec(f"{b}-{varied}-{value}", b, varied, str(value), **kw)
            if b == "mui" or spec.id in FC_RUNS:
                s.append(spec)

        add("default", "defaults", quick=True)
        for n in (20,):  # finer meshes: scripts/bench-collapse.py
            add("cells", n, tables={"scenario": {"cell_size": round(L0 / n, 9)}}, quick=True)
        for dt in (0.005, 0.02, 0.04):
            add("max_delta_t", dt, dt_times=dt)
        for co in (0.25, 1.0):
            add("max_courant", f"{co}-dt0.04", dt_times=0.04,
                tables={"scenario": {"max_courant": co}})  # fmt: skip
        for reg in (1e-5, 1e-3, 1e-2):
            add("regularization", reg, tables={"solver": {"regularization": reg}})
        for cap in (10.0, 1000.0):
            add("viscosity_cap", cap, tables={"solver": {"viscosity_cap": cap}})
        for r in (1e-3, 1e-2):
            add("pressure_floor", f"{r:g}xbed", floor_ratio=r)
        for r in (0.1, 10.0):
            add("percolation", f"{r:g}xdarcy", percolation_ratio=r)
        for f in (1e2, 1e4):
            add("air_viscosity", f"{f:g}", air_factor=f)
    return s


def scene_data(spec: Spec) -> dict[str, Any]:
    data = tomllib.loads(SCENE.read_text())
    data["name"] = f"stress-collapse-{spec.id}"
    data["scenario"]["column_length"] = L0
    data["scenario"].setdefault("cell_size", round(L0 / CELLS, 9))
    if spec.base == "fc":
        data["model"] = {"closure": "frictional-collisional", "A": FC_A, "C": 0.5}
    for table, values in spec.tables.items():
        data.setdefault(table, {}).update(values)
    m, ch = data["material"], data["channel"]
    if spec.floor_ratio is not None:
        buoyant = m["solid_fraction"] * (m["particle_density"] - m["fluid_density"])
        data["scenario"]["pressure_floor"] = spec.floor_ratio * buoyant * 9.81 * ch["depth"]
    if spec.percolation_ratio is not None:
        from fricoll.core.scene import parse_scene

        default = parse_scene(data).scenario.percolation_velocity
        assert default is not None
        data["scenario"]["percolation_velocity"] = spec.percolation_ratio * default
    return data


def log_facts(log: Path) -> dict[str, Any]:
    """NaN, steps, max Courant and alpha's range, read back from an interFoam log."""
    if not log.is_file():
        return {}
    text = log.read_text(errors="replace")
    amin = [float(x) for x in re.findall(r"Min\(alpha\.suspension\) = (\S+)", text)]
    amax = [float(x) for x in re.findall(r"Max\(alpha\.suspension\) = (\S+)", text)]
    co = [float(x) for x in re.findall(r"Courant Number mean: \S+ max: (\S+)", text)]
    out: dict[str, Any] = {
        "nan": bool(NAN.search(text)),
        "time_steps": len(re.findall(r"^Time = ", text, re.MULTILINE)),
    }
    if amin and amax:
        out.update(alpha_min=min(amin), alpha_max=max(amax))
    if co:
        out["max_courant"] = max(co)
    return out


def grain_front(run_dir: Path) -> float | None:
    """dL/L0 at the front where the final deposit is one grain thick (d = 1.15 mm),
    interpolated between column centres (fricoll.foam.collapse.level_front)."""
    import numpy as np

    from fricoll.foam.collapse import level_front

    path = run_dir / "deposit.csv"
    if not path.is_file():
        return None
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    x = level_front(data[:, 0], data[:, 1], GRAIN)
    return None if x is None else (x - L0) / L0


def checks(row: dict[str, Any]) -> str:
    broke = []

    def val(k: str) -> float:
        v = row.get(k)
        return float(v) if v not in (None, "") else math.nan

    if not abs(val("mass_rel_error")) <= 1e-6:
        broke.append("mass>1e-6")
    if not (val("alpha_min") >= -1e-3 and val("alpha_max") <= 1 + 1e-3):
        broke.append("alpha out of [0,1]+-1e-3")
    if row.get("nan"):
        broke.append("NaN")
    t_end = val("simulated_time_s")
    if math.isnan(t_end):  # a row of the first sweep: 10 free-fall times
        t_end = 10.0 * math.sqrt(H0 / 9.81)
    cell = val("cell_size_m")
    if math.isnan(cell):
        cell = L0 / (float(row["value"]) if row.get("varied") == "cells" else CELLS)
    moved = val("front_speed_final_m_s") * TAIL * t_end
    if not moved <= 1.01 * cell:  # one cell: the tail's creep (as tests/test_collapse)
        broke.append("front moving")
    if not abs(val("runout_over_law") - 1.0) <= 0.25:
        broke.append("runout outside the band")
    return "pass" if not broke else " ".join(broke)


def one(args: tuple[Spec, Path, bool]) -> dict[str, Any]:
    spec, out, keep = args
    import shutil

    import fricoll.foam.collapse as collapse

    data = scene_data(spec)
    row: dict[str, Any] = {
        "id": spec.id,
        "closure": "mu-i" if spec.base == "mui" else "frictional-collisional",
        "varied": spec.varied,
        "value": spec.value,
        "max_delta_t_times": spec.dt_times or collapse.MAX_DELTA_T_TIMES,
        "max_courant_set": data["scenario"].get("max_courant", 0.5),
        "air_viscosity_factor": spec.air_factor or collapse.AIR_VISCOSITY_FACTOR,
        "regularization": data.get("solver", {}).get("regularization", 1e-4),
        "viscosity_cap": data.get("solver", {}).get("viscosity_cap", 100.0),
    }
    saved = collapse.MAX_DELTA_T_TIMES, collapse.AIR_VISCOSITY_FACTOR
    if spec.dt_times is not None:
        collapse.MAX_DELTA_T_TIMES = spec.dt_times
    if spec.air_factor is not None:
        collapse.AIR_VISCOSITY_FACTOR = spec.air_factor
    run_dir = out / "runs" / spec.id
    mark = busy_cpu()
    try:
        res, failure = attempt(data, run_dir, TIMEOUT_S, log_facts)
        row.update(failure)
    finally:
        collapse.MAX_DELTA_T_TIMES, collapse.AIR_VISCOSITY_FACTOR = saved
    if res is not None:
        s = res.summary
        row.update({k: s[k] for k in COLUMNS if k in s})
        row.update(outcome="ok", cause="", cells=s["cells"])
        row.update(simulated_time_s=s["simulated_time_s"], cell_size_m=s["cell_size_m"])
        row["nan"] = log_facts(res.case / "log.interFoam").get("nan", False)
        row["checks"] = checks(row)
        row["front_1d_lin_rel"] = grain_front(run_dir)
        if not keep:
            shutil.rmtree(res.case, ignore_errors=True)
    row["wall_s"], row["busy"] = busy_since(mark)
    sc = data["scenario"]
    row["pressure_floor_Pa"] = sc.get("pressure_floor", 0.0)
    row.setdefault("percolation_velocity_m_s", sc.get("percolation_velocity"))
    return row


#: how the tables write each float column (study_rows.cell; others .3g)
FORMATS: dict[str, CellFormat] = {
    **dict.fromkeys(("wall_s", "solver_wall_time_s", "time_steps"), ".0f"),
    **dict.fromkeys(("busy", "runout_over_law"), ".2f"),
    **dict.fromkeys(("runout_rel", "front_1d_lin_rel", "final_height_rel"), ".3f"),
    "d_runout": "+.3f",
    **dict.fromkeys(("mass_rel_error", "alpha_min", "trapped_air_rel"), ".1e"),
}


TABLE = (
    ("closure", "closure"), ("varied", "varied"), ("value", "value"), ("time_steps", "steps"),
    ("max_courant", "max Co"), ("runout_rel", "dL/L0"), ("front_1d_lin_rel", "at 1 d"),
    ("d_runout", "change"),
    ("runout_over_law", "/ law"), ("final_height_rel", "H_f/L0"),
    ("mass_rel_error", "volume"), ("alpha_min", "alpha min"), ("alpha_max", "alpha max"),
    ("trapped_air_rel", "trapped air"), ("nan", "NaN"), ("solver_wall_time_s", "interFoam s"),
    ("busy", "busy"), ("outcome", "outcome"), ("checks", "checks"),
)  # fmt: skip
TEXT = ("closure", "varied", "value", "nan", "outcome", "checks")


def table(rows: list[dict[str, Any]]) -> str:
    return markdown_table(rows, TABLE, TEXT, FORMATS)


def finish(rows: list[dict[str, Any]]) -> None:
    """Each row's change of runout against its base's default run."""
    key = "front_1d_lin_rel"
    base = {r["closure"]: r.get(key) for r in rows if r["varied"] == "default"}
    for r in rows:
        ref, v = base.get(r["closure"]), r.get(key)
        r["d_runout"] = v - ref if isinstance(v, float) and isinstance(ref, float) else None


def retable(paths: list[Path], out: Path) -> int:
    """The table of earlier sweeps' raw CSVs, their checks made again, into ``out``."""
    import csv

    by_id: dict[str, dict[str, Any]] = {}
    for path in paths:
        with path.open() as f:
            for r in csv.DictReader(f):
                row: dict[str, Any] = {}
                for k, v in r.items():
                    try:
                        row[k] = float(v) if k not in TEXT and k != "cause" and v else v
                    except ValueError:
                        row[k] = v
                row["nan"] = r.get("nan") == "True"
                if row.get("outcome") == "ok":
                    row["checks"] = checks(row)
                    row["front_1d_lin_rel"] = grain_front(path.parent / "runs" / r["id"])
                by_id[r["id"]] = row
    order = {s.id: i for i, s in enumerate(specs())}  # ids no longer swept are left out
    rows = sorted((r for r in by_id.values() if r["id"] in order), key=lambda r: order[r["id"]])
    finish(rows)
    md = table(rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "stress-collapse.md").write_text(md + "\n")
    print(md)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="/tmp/fricoll-stress-collapse", type=Path)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="a few runs only (a smoke test)")
    ap.add_argument("--only", help="comma-separated run ids")
    ap.add_argument("--keep", action="store_true", help="keep the cases of finished runs")
    ap.add_argument(
        "--retable",
        type=Path,
        nargs="+",
        help="no runs: the table again from these raw CSVs (later rows replace earlier ids)",
    )
    a = ap.parse_args()
    if a.retable:
        return retable(a.retable, a.out)
    todo = specs()
    if a.only:
        ids = set(a.only.split(","))
        todo = [s for s in todo if s.id in ids]
    elif a.quick:
        todo = [s for s in todo if s.quick]
    a.out.mkdir(parents=True, exist_ok=True)
    from fricoll.base.jsonout import machine_info

    info = machine_info()
    mark = busy_cpu()
    rows = run_rows(
        one,
        [(s, a.out, a.keep) for s in todo],
        a.out / "stress-collapse.raw.csv",
        COLUMNS,
        a.jobs,
        lambda r: (
            f"{r['id']}: {r['outcome']} {r.get('checks', '')} {r['wall_s']:.0f} s "
            f"{r.get('cause', '')}"
        ),
    )
    finish(rows)
    import csv

    with (a.out / "stress-collapse.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    wall, busy = busy_since(mark)
    head = (
        f"{len(rows)} runs in {wall:.0f} s wall, {a.jobs} at a time, busy cores {busy:.2f}; "
        f"{info['cpu_model']}, {info['nproc']} cores, {info['os']}, "
        f"Python {info['python']}, {info['date_utc']}"
    )
    md = table(rows)
    (a.out / "stress-collapse.md").write_text(head + "\n\n" + md + "\n")
    (a.out / "stress-collapse.json").write_text(
        json.dumps({"machine": info, "rows": rows}, indent=1, default=str) + "\n"
    )
    print(head + "\n\n" + md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
