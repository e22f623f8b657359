"""`fricoll bench`: the command line, the whole run, and re-plotting from a bench.csv."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from fricoll.base.errors import FricollError
from fricoll.base.jsonout import json_safe, machine_info
from fricoll.studies.bench.analyse import analyse, analyse_orders, recommend
from fricoll.studies.bench.figures import plot_convergence, plot_pareto
from fricoll.studies.bench.measure import (
    measure_breakdown,
    measure_cold_compile,
    measure_in_process,
    measure_openfoam,
    relaxation_study,
    run_cli,
)
from fricoll.studies.bench.plan import (
    DEFAULT_OUT,
    FULL_SCENES,
    QUICK_SCENES,
    Bench,
    Variant,
    load_bench_scene,
    plan,
)
from fricoll.studies.bench.report import read_csv, write_csv


def run_bench(
    out: Path,
    quick: bool = False,
    scenes: list[str] | None = None,
    keep_cases: bool = False,
    cold_compile: bool | None = None,
    log=None,
) -> Bench:
    """Run the benchmark into ``out``; return what was measured (also written to ``out``)."""
    from fricoll.core.scene import Mesh, default_scene
    from fricoll.foam.environment import find_openfoam

    def say(msg: str) -> None:
        if log is not None:
            print(msg, file=log, flush=True)

    env = find_openfoam()  # fails early, with the setup hint, when OpenFOAM is missing
    scenes = list(scenes or (QUICK_SCENES if quick else FULL_SCENES))
    for s in scenes:
        load_bench_scene(s)  # a bad scene key stops here, before any run
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    bench = Bench()
    bench.info["machine"] = machine_info()
    bench.info["openfoam_version"] = env.version
    bench.info["command"] = "fricoll bench" + (" --quick" if quick else "")
    bench.info["quick"] = quick
    bench.info["scenes"] = scenes
    mesh_default = (Mesh().cells, Mesh().grading)
    bench.info["default_mesh"] = {"cells": mesh_default[0], "grading": mesh_default[1]}
    default_name = default_scene().name

    # a warm cache: the first run compiles if needed, and is not counted
    wall, _rc, err, warm = run_cli(default_scene(), out / "runs" / "warm-up")
    if warm is None:
        raise FricollError(f"warm-up `fricoll run` failed: {err.strip()}")
    bench.info["warm_up"] = {"total_wall_time_s": wall, "compiled": warm["compiled"]}
    shutil.rmtree(out / "runs" / "warm-up" / "run" / "case", ignore_errors=True)

    variants = plan(quick, scenes)
    grids = list(
        dict.fromkeys(
            Variant(v.scene, v.cells, v.grading, v.series) for v in variants if v.default_settings
        )
    )
    for i, v in enumerate(variants, 1):
        row = measure_openfoam(v, out, keep_cases)
        bench.rows.append(row)
        say(
            f"bench [{i}/{len(variants)}] {row['scene']} {v.cells} cells grading {v.grading:g} "
            f"{v.linearization} relax {v.relaxation:g} from {v.initial} {v.linear_solver}: "
            + (
                f"{row['iterations']} it, {row['total_wall_time_s']:.2f} s, q error "
                f"{100 * row['discharge_rel_error']:+.4f} % (vs viscous "
                f"{100 * row['discharge_rel_error_viscous']:+.2e} %)"
                if row["converged"]
                else f"FAILED: {row['error']}"
            )
        )
    for v in grids:
        bench.rows.extend(measure_in_process(v))
    say("bench: timing breakdown of the default `fricoll run`")
    rec = recommend(bench.rows, default_name)
    others = []
    if not quick and "cells" in rec and (rec["cells"], rec["grading"]) != mesh_default:
        others.append((rec["cells"], rec["grading"]))
    bench.info["breakdown"] = measure_breakdown(out, quick, tuple(others))
    bench.info["relaxation_study"] = relaxation_study(quick)
    if cold_compile if cold_compile is not None else not quick:
        say("bench: cold compile (empty library cache)")
        bench.info["cold_compile"] = measure_cold_compile(out)
    analyse(bench, default_name, mesh_default)
    write_csv(bench.rows, out / "bench.csv")
    plot_pareto(bench.rows, out / "pareto.png", default_name)
    plot_convergence(bench.rows, bench.info["observed_orders"], out / "convergence.png")
    bench.info["bench_wall_time_s"] = time.perf_counter() - t_start
    (out / "bench.json").write_text(json.dumps(json_safe(bench.info), indent=2) + "\n")
    return bench


def replot(csv_path: Path, out: Path) -> tuple[Path, Path]:
    """Draw pareto.png and convergence.png into ``out`` from a bench.csv (and the observed
    orders of the bench.json beside it, when there is one) without running anything."""
    from fricoll.core.scene import default_scene

    csv_path = Path(csv_path)
    if not csv_path.is_file():
        raise FricollError(
            f"--replot {csv_path}: no such file (a bench.csv written by fricoll bench)"
        )
    rows = read_csv(csv_path)
    info_path = csv_path.with_suffix(".json")
    orders = None
    if info_path.is_file():
        orders = json.loads(info_path.read_text()).get("observed_orders")
    if orders is None:
        orders = analyse_orders(rows)
    out.mkdir(parents=True, exist_ok=True)
    return (
        plot_pareto(rows, out / "pareto.png", default_scene().name),
        plot_convergence(rows, orders, out / "convergence.png"),
    )


def cmd_bench(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.replot:
        pareto, convergence = replot(Path(args.replot), out)
        print(f"bench: redrawn {pareto} and {convergence} from {args.replot}")
        return 0
    scenes = args.scenes.split(",") if args.scenes else None
    bench = run_bench(
        out,
        quick=args.quick,
        scenes=scenes,
        keep_cases=args.keep_cases,
        cold_compile=False if args.no_cold_compile else None,
        log=sys.stderr,
    )
    info = bench.info
    print(
        f"bench: {len(bench.rows)} rows in {out}/bench.csv; bench.json, pareto.png, convergence.png"
    )
    ov = info.get("overhead", {})
    if ov:
        print(
            f"  default scene, {ov['mesh']['cells']} cells grading {ov['mesh']['grading']:g}: "
            f"fricoll run {ov['fricoll_run_total_s']:.2f} s, simpleFoam "
            f"{ov['simpleFoam_s']:.3f} s, direct Newton {1e3 * ov['direct_newton_from_rest_s']:.2f}"
            f" ms (ratio {ov['ratio_fricoll_run_to_direct_newton']:.0f}), analytic "
            f"{1e6 * ov['analytic_evaluation_s']:.0f} us"
        )
    for name, t in info.get("targets", {}).items():
        print(f"  target {name}: {'met' if t.get('met') else 'NOT met'}")
    rec = info.get("recommendation", {})
    if "cells" in rec:
        print(f"  recommended default mesh: cells = {rec['cells']}, grading = {rec['grading']:g}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` sub-command."""
    p = sub.add_parser(
        "bench",
        help="run time against error: refinement series and solver settings",
        description="Refinement series (10 to 1280 cells, uniform and graded) of several "
        "scenes and a sweep of solver settings, each run as `fricoll run`, beside an "
        "in-process direct solve of the same discrete equations and the analytic profile. "
        "Writes bench.csv, bench.json, pareto.png and convergence.png.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a small real benchmark for CI (under a minute): default scene from 10 to 160 "
        "cells plus the default mesh, two other scenes at 40 cells",
    )
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT, help=f"default {DEFAULT_OUT}")
    p.add_argument(
        "--scenes",
        metavar="LIST",
        help="comma-separated scene keys: 'default', stems of scenes/*.toml, or TOML paths "
        f"(default {','.join(FULL_SCENES)}; --quick: {','.join(QUICK_SCENES)})",
    )
    p.add_argument("--keep-cases", action="store_true", help="keep every run's OpenFOAM case")
    p.add_argument(
        "--no-cold-compile",
        action="store_true",
        help="skip the cold-compile measurement of the full run (about 20 s)",
    )
    p.add_argument(
        "--replot",
        metavar="CSV",
        help="run nothing: redraw pareto.png and convergence.png into --out from a bench.csv "
        "(orders from the bench.json beside it, else computed from the CSV)",
    )
    p.set_defaults(func=cmd_bench)
