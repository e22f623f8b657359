#!/usr/bin/env python3
"""Cost of the free-surface uniform scenario: the coded granular stress against stock interFoam.

Usage: .venv/bin/python scripts/bench-surge.py [--out DIR] [--repeat N] [--base fc|mui]
       [--cells-depth N]  (as root, with the solver account)

1. ``fricoll run SCENE --out DIR/full`` (pictures on) and ``--no-plot``: the wall time of a
   whole run, split by summary.json's ``timings_s`` (interFoam, pictures and CSVs = outputs_s,
   the rest); the pictures are the difference of the two ``outputs_s``. Then
   ``fricoll run SCENE --parallel 2``, which is refused for the one-column box (its message is
   recorded).
2. Copies of that run's ``case/``, re-run by hand as the solver account (``runuser``, the
   bashrc line of fricoll-case.json, ``./Allclean && ./Allrun``), interleaved and repeated
   ``--repeat`` times (default 2): ``coded`` is the case as fricoll wrote it; ``stock-rest`` has
   an empty system/fvOptions and the suspension's nu in constant/transportProperties set to the
   theory's bed viscosity (nu_bed): nothing drives it, it stays at rest; ``stock-driven`` is
   stock-rest plus the suspension's weight down the slope from OpenFOAM's own
   vectorSemiImplicitSource on a cellZone of the suspension's cells (topoSet boxToCell, run by
   Allrun after blockMesh): a Newtonian film of nu_bed; ``stock-driven-nu/10`` the same with
   nu_bed / 10. All keep the same controlDict (maxDeltaT = DIFFUSION_NUMBER dy^2 / nu_bed,
   endTime, maxCo), so they take the same steps when the Courant limit does not bite (stock
   interFoam with nu_bed does not stay quiet at that step: docs/benchmarks.md). Wall time per
   step = interFoam's last ``ExecutionTime`` over its ``Time =`` lines; the logs are copied to
   ``DIR/logs/``.

SCENE: ``fc`` scenes/uniform-free-surface.toml (default, cells_depth 120 as shipped), ``mui``
scenes/sedfoam-avalanche-mu-i.toml with ``[scenario] kind = "uniform"``. ``busy`` is the
machine's busy cores during each measurement (/proc/stat, as scripts/bench-sweep.py): 1 when
only this run is busy. Writes ``DIR/bench-surge.json`` and prints the markdown tables.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

BIN = Path(sys.executable).parent
FRICOLL = str(BIN / "fricoll")
ROOT = Path(__file__).resolve().parent.parent
SCENE_FC = ROOT / "scenes" / "uniform-free-surface.toml"
SCENE_MUI = ROOT / "scenes" / "sedfoam-avalanche-mu-i.toml"
RUNUSER = "/usr/sbin/runuser"
#: variant -> (stock, driven, the suspension's nu / nu_bed)
VARIANTS: dict[str, tuple[bool, bool, float]] = {
    "coded": (False, True, 0.0),
    "stock-rest": (True, False, 1.0),
    "stock-driven": (True, True, 1.0),
    "stock-driven-nu/10": (True, True, 0.1),
}

_HEADER = """/*--------------------------------*- C++ -*----------------------------------*\\
  fricoll scripts/bench-surge.py: stock interFoam for the overhead benchmark
\\*---------------------------------------------------------------------------*/
FoamFile
{
    version     2.0;
    format      ascii;
    class       dictionary;
    object      %s;
}
"""

STOCK_FVOPTIONS_DRIVEN = """
// the suspension's weight down the slope, rho_mix g sin(theta) [N/m^3], on its cells
downslopeWeight
{
    type            vectorSemiImplicitSource;
    active          yes;
    selectionMode   cellZone;
    cellZone        suspension;
    volumeMode      specific;
    injectionRateSuSp
    {
        U           ((%r 0 0) 0);
    }
}
"""

TOPOSET = """
actions
(
    {
        name    suspension;
        type    cellZoneSet;
        action  new;
        source  boxToCell;
        box     (-1 -1 -1) (%r %r %r);
    }
);
"""

CPU_TICK = os.sysconf("SC_CLK_TCK")
_STEP = re.compile(r"^Time = \S+", re.MULTILINE)
_EXEC = re.compile(r"^ExecutionTime = (\S+) s\s+ClockTime = (\S+) s", re.MULTILINE)
_COURANT = re.compile(r"^Courant Number mean: \S+ max: (\S+)", re.MULTILINE)


def busy_cpu_s() -> float:
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    return (sum(v) - v[3] - v[4]) / CPU_TICK


def scene_file(base: str, cells_depth: int | None, out: Path) -> Path:
    """The scene to run, as a file (the mu(I) one and any cells_depth override are written)."""
    if base == "fc" and cells_depth is None:
        return SCENE_FC
    from fricoll.core.scene import parse_scene, scene_to_toml

    data = tomllib.loads((SCENE_FC if base == "fc" else SCENE_MUI).read_text())
    data.setdefault("scenario", {})["kind"] = "uniform"
    if cells_depth is not None:
        data["scenario"]["cells_depth"] = cells_depth
    f = out / "scene.toml"
    f.write_text(scene_to_toml(parse_scene(data)))
    return f


def full_run(scene: Path, out: Path, plot: bool) -> dict[str, Any]:
    cmd = [FRICOLL, "run", str(scene), "--out", str(out), "--quiet"]
    if not plot:
        cmd.append("--no-plot")
    t, b = time.perf_counter(), busy_cpu_s()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}\n{proc.stderr}")
    s = json.loads((out / "summary.json").read_text())
    tm = s["timings_s"]
    return {
        "command": " ".join(["fricoll", *cmd[1:]]),
        "plot": plot,
        "command_wall_s": wall,
        "busy_cores": (busy_cpu_s() - b) / wall,
        "wall_time_s": s["wall_time_s"],
        "interFoam_s": tm["interFoam_s"],
        "outputs_s": tm["outputs_s"],
        "mesh_and_fields_s": tm["blockMesh_s"] + tm["setFields_s"],
        "rest_s": s["wall_time_s"] - tm["interFoam_s"] - tm["outputs_s"],
        "timings_s": tm,
        "time_steps": s["time_steps"],
        "cells": s["cells"],
        "cells_depth": s["cells_depth"],
        "max_courant": s["max_courant"],
        "discharge_rel_error": s["discharge_rel_error"],
        "simulated_time_s": s["simulated_time_s"],
        "max_delta_t_s": s["max_delta_t_s"],
        "compiled": s["compiled"],
    }


def refused_parallel(scene: Path, out: Path) -> dict[str, Any]:
    cmd = [FRICOLL, "run", str(scene), "--out", str(out), "--quiet", "--parallel", "2"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    lines = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
    return {
        "command": " ".join(["fricoll", *cmd[1:]]),
        "returncode": proc.returncode,
        "message": lines[-1] if lines else "",
    }


def _write(path: Path, obj: str, body: str) -> None:
    path.write_text(_HEADER % obj + body)


def make_stock(case: Path, driven: bool, nu_factor: float) -> dict[str, Any]:
    """Turn a copy of a fricoll uniform case into stock interFoam (see the module doc)."""
    from fricoll.core.reference import reference
    from fricoll.core.scene import load_scene

    scene = load_scene(case / "scene.toml")
    nu_bed = nu_factor * reference(scene).bed_viscosity
    tp = case / "constant" / "transportProperties"
    text, n = re.subn(
        r"(suspension[^{]*\{[^}]*?\bnu\s+)\$fluidKinematicViscosity;",
        lambda m: f"{m.group(1)}{nu_bed!r};",
        tp.read_text(),
    )
    if n != 1:
        raise SystemExit(f"{tp}: the suspension's nu entry was not found")
    tp.write_text(text)
    body = ""
    info: dict[str, Any] = {"nu_suspension_m2_s": nu_bed}
    if driven:
        ch = scene.channel
        force = scene.material.mixture_density * ch.gravity * np.sin(ch.theta)
        body = STOCK_FVOPTIONS_DRIVEN % float(force)
        big = 2 * ch.depth + 1.0
        _write(case / "system" / "topoSetDict", "topoSetDict", TOPOSET % (big, ch.depth, big))
        allrun = case / "Allrun"
        text = allrun.read_text()
        if "runApplication topoSet" not in text:
            text = text.replace(
                "runApplication blockMesh\n", "runApplication blockMesh\nrunApplication topoSet\n"
            )
        allrun.write_text(text)
        info["downslope_force_N_m3"] = float(force)
        info["newtonian_discharge_m2_s"] = float(
            ch.gravity * np.sin(ch.theta) * ch.depth**3 / (3 * nu_bed)
        )
    _write(case / "system" / "fvOptions", "fvOptions", body)
    return info


def allrun(env: Any, case: Path, bashrc: str) -> dict[str, Any]:
    script = f"{bashrc} >/dev/null 2>&1; cd {case} && ./Allclean && ./Allrun"
    t, b = time.perf_counter(), busy_cpu_s()
    proc = subprocess.run(
        [RUNUSER, "-u", env.account, "--", "bash", "-c", script], capture_output=True, text=True
    )
    wall = time.perf_counter() - t
    busy = (busy_cpu_s() - b) / wall
    if proc.returncode != 0:
        raise SystemExit(f"Allrun failed in {case}:\n{proc.stdout}\n{proc.stderr}")
    log = (case / "log.interFoam").read_text()
    if "wmake" in log or "Compiling" in log:
        raise SystemExit(f"{case}: interFoam compiled the coded source (not a warm benchmark)")
    steps = len(_STEP.findall(log))
    execs = _EXEC.findall(log)
    if not steps or not execs or "End" not in log[-200:]:
        raise SystemExit(f"{case}: log.interFoam did not finish\n{log[-2000:]}")
    exec_s, clock_s = (float(x) for x in execs[-1])
    q = re.findall(r"^fricoll: time \S+ discharge (\S+)", log, re.MULTILINE)
    return {
        "allrun_wall_s": wall,
        "busy_cores": busy,
        "time_steps": steps,
        "interFoam_execution_s": exec_s,
        "interFoam_clock_s": clock_s,
        "s_per_step": exec_s / steps,
        "max_courant": max(float(x) for x in _COURANT.findall(log)),
        "discharge_m2_s": float(q[-1]) if q else None,
    }


def discharge_of(case: Path) -> float:
    """q = sum(alpha u dy) at the last time, for the stock cases (no coded report)."""
    from fricoll.foam.fields import read_field, read_vector_field, time_dirs

    _, last = time_dirs(case)[-1]
    u = read_vector_field(last / "U")[:, 0]
    a = read_field(last / "alpha.suspension")
    values = (case / "system" / "sceneValues").read_text()
    m = re.search(r"^boxHeight\s+(\S+);", values, re.MULTILINE)
    assert m is not None
    dy = float(m.group(1)) / u.size  # one column of cells
    return float(np.sum(a * u) * dy)


def main() -> None:
    from fricoll.base.jsonout import machine_info
    from fricoll.foam.environment import find_openfoam

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="bench-surge-out", type=Path)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--base", choices=("fc", "mui"), default="fc")
    ap.add_argument("--cells-depth", type=int, default=None)
    a = ap.parse_args()
    if a.out.exists():
        shutil.rmtree(a.out)
    a.out.mkdir(parents=True)
    env = find_openfoam()
    if env.account is None:
        raise SystemExit("needs the solver account: run as root")
    info = machine_info()
    t0, b0 = time.perf_counter(), busy_cpu_s()
    scene = scene_file(a.base, a.cells_depth, a.out)

    # 1. whole runs, pictures on and off; --parallel refused
    full = [full_run(scene, a.out / "full", True), full_run(scene, a.out / "full-noplot", False)]
    parallel = refused_parallel(scene, a.out / "parallel")

    # 2. the coded case against stock interFoam, re-run by hand, interleaved
    source = a.out / "full" / "case"
    bashrc = json.loads((source / "fricoll-case.json").read_text())["environment"]
    works: dict[str, Path] = {}
    stock_info: dict[str, Any] = {}
    rows: list[dict[str, Any]] = []
    try:
        for v in VARIANTS:
            work = env.new_work_case(f"bench-{v}")
            assert work is not None
            subprocess.run(["cp", "-r", f"{source}/.", str(work)], check=True)
            stock, driven, nu_factor = VARIANTS[v]
            if stock:
                stock_info[v] = make_stock(work, driven, nu_factor)
            env.hand_over(work)
            works[v] = work
        for r in range(a.repeat):
            for v in VARIANTS:
                row = {"variant": v, "repeat": r, **allrun(env, works[v], bashrc)}
                (a.out / "logs").mkdir(exist_ok=True)
                name = v.replace("/", "")
                shutil.copy(works[v] / "log.interFoam", a.out / "logs" / f"{name}-{r}.log")
                if row["discharge_m2_s"] is None:
                    row["discharge_m2_s"] = discharge_of(works[v])
                rows.append(row)
                print(
                    f"{v} #{r}: {row['time_steps']} steps, {row['interFoam_execution_s']:.2f} s, "
                    f"{1e3 * row['s_per_step']:.3f} ms/step, busy {row['busy_cores']:.2f}",
                    file=sys.stderr,
                    flush=True,
                )
    finally:
        for w in works.values():
            env.discard(w)
    wall = time.perf_counter() - t0
    per_step = {v: [r["s_per_step"] for r in rows if r["variant"] == v] for v in VARIANTS}
    mean = {v: statistics.mean(x) for v, x in per_step.items()}
    ratios = {
        "coded_over_stock_driven": mean["coded"] / mean["stock-driven"],
        "coded_over_stock_rest": mean["coded"] / mean["stock-rest"],
        "coded_over_stock_driven_nu10": mean["coded"] / mean["stock-driven-nu/10"],
        "coded_over_stock_driven_per_repeat": [
            c / s for c, s in zip(per_step["coded"], per_step["stock-driven"], strict=True)
        ],
    }
    result = {
        "machine": info,
        "wall_s": wall,
        "busy_cores": (busy_cpu_s() - b0) / wall,
        "scene": str(scene),
        "full_runs": full,
        "parallel": parallel,
        "stock": stock_info,
        "allrun": rows,
        "s_per_step_mean": mean,
        "ratios": ratios,
    }
    (a.out / "bench-surge.json").write_text(json.dumps(result, indent=1) + "\n")
    print(report(result))


def report(res: dict[str, Any]) -> str:
    m = res["machine"]
    out = [
        f"{m['cpu_model']}, {m['nproc']} cores, {m['os']}, Python {m['python']}, {m['date_utc']};"
        f" {res['wall_s']:.0f} s in all, busy cores {res['busy_cores']:.2f}",
        "",
        "| variant | repeat | steps | interFoam [s] | per step [ms] | Allrun wall [s] | max Co "
        "| q [m^2/s] | busy cores |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in res["allrun"]:
        out.append(
            f"| {r['variant']} | {r['repeat']} | {r['time_steps']} | "
            f"{r['interFoam_execution_s']:.2f} | {1e3 * r['s_per_step']:.3f} | "
            f"{r['allrun_wall_s']:.2f} | {r['max_courant']:.3g} | {r['discharge_m2_s']:.4g} | "
            f"{r['busy_cores']:.2f} |"
        )
    rt = res["ratios"]
    per = ", ".join(f"{x:.2f}" for x in rt["coded_over_stock_driven_per_repeat"])
    out += [
        "",
        f"coded / stock-driven per step: {rt['coded_over_stock_driven']:.2f} (per repeat {per});"
        f" coded / stock-rest: {rt['coded_over_stock_rest']:.2f}; coded / stock-driven-nu/10: "
        f"{rt['coded_over_stock_driven_nu10']:.2f}",
        "",
        "| fricoll run | steps | cells | wall [s] | interFoam [s] | outputs [s] | mesh + fields [s]"
        " | rest [s] | busy cores |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for f in res["full_runs"]:
        out.append(
            f"| {'pictures' if f['plot'] else '--no-plot'} | {f['time_steps']} | {f['cells']} | "
            f"{f['wall_time_s']:.2f} | {f['interFoam_s']:.2f} | {f['outputs_s']:.2f} | "
            f"{f['mesh_and_fields_s']:.2f} | {f['rest_s']:.2f} | {f['busy_cores']:.2f} |"
        )
    p = res["parallel"]
    out += ["", f"`{p['command']}`: exit {p['returncode']}: {p['message']}"]
    return "\n".join(out)


if __name__ == "__main__":
    main()
