"""``fricoll sweep``: plan, run on Dask, tabulate, draw, and say what happened in one line."""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fricoll.base.errors import FricollError
from fricoll.base.jsonout import json_safe
from fricoll.core.scene import Scene
from fricoll.studies.sweep import analyse, table
from fricoll.studies.sweep.cache import atomic_write_bytes, code_version
from fricoll.studies.sweep.design import Design, make_design
from fricoll.studies.sweep.engine import Point, SweepRun, execute, plan

LOCK = ".sweep.lock"


@dataclass
class SweepResult:
    """A finished (or stopped) sweep: its table, its numbers (``sweep.json``), its points."""

    table: Any  #: pandas DataFrame of results.parquet
    numbers: dict[str, Any]
    points: list[Point]
    out: Path


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """One sweep writes ``out`` at a time (an flock on ``out/.sweep.lock``)."""
    fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FricollError(
                f"{out}: another fricoll sweep is writing this folder; wait for it or choose "
                "another --out"
            ) from None
        yield
    finally:
        os.close(fd)


def sweep(
    base: Scene,
    design: Design,
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    timeout_s: float | None = None,
    retry_failed: bool = False,
    point_plots: bool = False,
    progress: bool = True,
    figures: bool = True,
    command: str = "",
) -> SweepResult:
    """Run ``design`` over ``base`` into ``out``: ``runs/<key>/`` per point, ``results.parquet``
    and ``.csv``, ``sweep.json`` and the figures. The table is written even when the sweep is
    stopped (unfinished points as ``pending``) and the interruption re-raised."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with _locked(out):
        points = plan(base, design, out, retry_failed=retry_failed)
        run: SweepRun | None = None
        stopped = True
        try:
            run = execute(
                points,
                out,
                scheduler=scheduler,
                workers=workers,
                plot=point_plots,
                timeout_s=timeout_s,
                progress=progress,
            )
            stopped = False
        finally:
            df = table.frame(points, base, design.keys, out)
            table.write_tables(df, out)
            numbers = _numbers(df, design, points, run, out, command, time.perf_counter() - t0)
            numbers["interrupted"] = stopped
            if not stopped and figures:
                from fricoll.studies.sweep.figures import draw_all

                scenes = {p.index: p.scene for p in points if p.scene is not None}
                numbers["figures"] = draw_all(
                    df, base, design.keys, design.sampled_keys, numbers, scenes, out
                )
            text = json.dumps(json_safe(numbers), indent=2, default=str) + "\n"
            atomic_write_bytes(out / "sweep.json", text.encode())
    return SweepResult(df, numbers, points, out)


def _numbers(
    df: Any,
    design: Design,
    points: list[Point],
    run: SweepRun | None,
    out: Path,
    command: str,
    wall: float,
) -> dict[str, Any]:
    status = df["status"].value_counts().to_dict() if len(df) else {}
    fresh = [
        p
        for p in points
        if p.record
        and not p.cached
        and p.duplicate_of is None
        and p.key is not None
        and p.record["status"] in ("ok", "failed")
    ]
    run_time = sum(float(p.record.get("point_wall_time_s", 0.0)) for p in fresh if p.record)
    numbers: dict[str, Any] = {
        "command": command,
        "code_version": code_version(),
        "results": str(out / "results.parquet"),
        "points": len(points),
        "status": {k: int(v) for k, v in status.items()},
        "cached": sum(p.cached for p in points),
        "ran": len(fresh),
        "scheduler": run.scheduler if run else "",
        "workers": run.workers if run else 0,
        "wall_time_s": wall,
        "cluster_start_s": run.cluster_start_s if run else 0.0,
        "engine_wall_time_s": run.wall_time_s if run else 0.0,
        "runs_time_s": run_time,
        "runs_per_minute": 60.0 * len(fresh) / run.wall_time_s if run and fresh else None,
        "design": {
            "axes": [
                {"key": a.key, "values": list(a.values)}
                if not a.sampled
                else {"key": a.key, "distribution": a.distribution, "parameters": a.parameters}
                for a in design.axes
            ],
            "samples": design.samples,
            "seed": design.seed,
        },
    }
    numbers["rating_curve"] = analyse.rating_curves(df, design.keys)
    numbers["sidewall_curve"] = analyse.sidewall_curves(df, design.keys)
    numbers["sensitivity"] = analyse.sensitivity(df, design.sampled_keys, design.keys)
    if numbers["sensitivity"]:
        import pandas as pd

        sens = pd.DataFrame(
            [
                {
                    **{f"group.{k}": v for k, v in e["group"].items()},
                    **{k: v for k, v in e.items() if k != "group"},
                }
                for e in numbers["sensitivity"]
            ]
        )
        atomic_write_bytes(out / "sensitivity.csv", sens.to_csv(index=False).encode())
    return numbers


def summary_line(name: str, result: SweepResult) -> str:
    """``sweep NAME: 40 points: 25 ok, 15 refused; 25 run on 2 worker(s) (local), 0 cached,
    in 4.1 s; results in DIR/results.parquet``"""
    n = result.numbers
    st = n["status"]
    parts = [f"{st.get('ok', 0)} ok"]
    for key, word in (("invalid", "refused"), ("failed", "failed"), ("pending", "pending")):
        if st.get(key):
            parts.append(f"{st[key]} {word}")
    where = f" on {n['workers']} worker(s) ({n['scheduler']})" if n["ran"] else ""
    return (
        f"sweep {name}: {n['points']} points: {', '.join(parts)}; {n['ran']} run{where}, "
        f"{n['cached']} cached, in {n['wall_time_s']:.1f} s; results in {n['results']}"
    )


def cmd_sweep(args: argparse.Namespace) -> int:
    from fricoll.cli.main import _scene, dumps

    base = _scene(args.scene)
    design = make_design(base, args.vary or [], args.closure, args.samples, args.seed)
    if args.workers is not None and not 1 <= args.workers <= 1024:
        raise ValueError(f"--workers {args.workers}: allowed 1 to 1024 (worker processes)")
    if args.timeout is not None and not args.timeout > 0:
        raise ValueError(f"--timeout {args.timeout:g}: a wall-clock limit in seconds, > 0")
    if args.scheduler and args.workers:
        raise ValueError("--workers: the external cluster (--scheduler) has its own workers")
    out = Path(args.out)
    if args.dry_run:
        points = (
            plan(base, design, out, retry_failed=args.retry_failed)
            if out.exists()
            else (plan(base, design, Path(os.devnull)))
        )
        for p in points:
            state = p.record["status"] + (" (cached)" if p.cached else "") if p.record else "to run"
            print(f"{p.index:5d}  {json.dumps(p.values)}  {state}")
        return 0
    result = sweep(
        base,
        design,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        timeout_s=args.timeout,
        retry_failed=args.retry_failed,
        point_plots=args.point_plots,
        progress=not args.quiet,
        figures=not args.no_plot,
        command=" ".join(["fricoll", *sys.argv[1:]]),
    )
    if args.json:
        print(dumps(result.numbers))
    else:
        print(summary_line(base.name, result))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser(
        "sweep",
        help="run a scene over a grid or a sampled design of its keys, on Dask (docs/sweeps.md)",
        description="Every point is a real fricoll run in DIR/runs/<key>/; the table is "
        "DIR/results.parquet and .csv (one row per point), the figures DIR/*.png. Points "
        "done before (same scene, same code) are read back, not run again.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="SPEC: a list 20,24,28 | a range START:STOP:COUNT (ends included) | "
        "log:START:STOP:COUNT | with --samples, a distribution uniform:LO:HI, "
        "loguniform:LO:HI, normal:MEAN:SD, lognormal:MEDIAN:SIGMA, triangular:LO:MODE:HI",
    )
    s.add_argument("scene", help="scene TOML file or the name of a shipped example")
    s.add_argument(
        "--vary",
        action="append",
        metavar="KEY=SPEC",
        help="a scene key and its values, e.g. channel.slope=24:32:5 (repeatable)",
    )
    s.add_argument(
        "--closure",
        nargs="?",
        const="both",
        metavar="LIST",
        help="also vary [model] closure: 'both' (the default when the flag is given "
        "alone: frictional-collisional and mu-i) or a comma list",
    )
    s.add_argument(
        "--samples",
        type=int,
        metavar="N",
        help="a Latin-hypercube design of N points over the --vary distributions",
    )
    s.add_argument("--seed", type=int, default=0, help="seed of the sampled design (default 0)")
    s.add_argument("--out", required=True, metavar="DIR", help="the sweep's folder")
    s.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="submit to this running Dask scheduler instead of a local cluster",
    )
    s.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local cluster: worker processes (default: the cores, one solver each)",
    )
    s.add_argument(
        "--timeout", type=float, metavar="SECONDS", help="wall-clock limit of each point's solver"
    )
    s.add_argument(
        "--retry-failed",
        action="store_true",
        help="run again the points whose solver failed before (default: reuse them)",
    )
    s.add_argument(
        "--point-plots", action="store_true", help="draw each point's profile.png / section.png"
    )
    s.add_argument("--no-plot", action="store_true", help="skip the sweep's figures")
    s.add_argument(
        "--dry-run", action="store_true", help="list the points and which are done, run nothing"
    )
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--json", action="store_true", help="print sweep.json")
    s.set_defaults(func=cmd_sweep)
