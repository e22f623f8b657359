#!/usr/bin/env python3
"""Sweep throughput: the same points run one after another with ``fricoll run``, and as a
``fricoll sweep`` on 1 and on 2 local Dask workers, in one measurement; then the cost of a
cached point and the overhead Dask adds per run.

Usage: .venv/bin/python scripts/bench-sweep.py [--out DIR] [--repeat N] [--scene NAME]

The points: ``--scene`` (default dry-sand-chute, a 1-D column of 640 cells) at slopes 32 to
36 deg (4) and depths 0.02 to 0.1 m (5): 20 runs, all inside the steady window. Each of the
three ways is run ``--repeat`` times (default 2), interleaved (sequential, 1 worker, 2 workers,
sequential, ...), each time into a fresh folder, so a change of the machine's load shows as a
spread, not as a bias of one way. ``busy_cores`` is the CPU time the whole machine spent
busy per second of wall time during the measurement (/proc/stat): about 1 for one solver at
a time on an idle machine, 2 when both cores are busy.

Writes ``DIR/sweep-bench.json`` and prints the table of docs/benchmarks.md, "Sweeps".
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

BIN = Path(sys.executable).parent
FRICOLL = str(BIN / "fricoll")
CPU_TICK = os.sysconf("SC_CLK_TCK")
SLOPES = "channel.slope=32:36:4"
DEPTHS = "channel.depth=0.02:0.1:5"


def busy_cpu_s() -> float:
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    return (sum(v) - v[3] - v[4]) / CPU_TICK


def timed(cmd: list[str]) -> tuple[float, float, subprocess.CompletedProcess[str]]:
    """(wall s, busy cores, the finished process)."""
    t, b = time.perf_counter(), busy_cpu_s()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}\n{proc.stderr}")
    return wall, (busy_cpu_s() - b) / wall, proc


def points(scene: str, out: Path) -> list[Path]:
    """The sweep's points as scene files (the design is the sweep's own, from --dry-run)."""
    from fricoll.api import load_scene
    from fricoll.core.scene import scene_to_toml
    from fricoll.studies.sweep.design import make_design

    base = load_scene(scene)
    files = []
    out.mkdir(parents=True, exist_ok=True)
    for i, values in enumerate(make_design(base, [SLOPES, DEPTHS]).points()):
        f = out / f"point{i:02d}.toml"
        f.write_text(scene_to_toml(base.with_values(values)))
        files.append(f)
    return files


def sequential(files: list[Path], out: Path) -> dict[str, Any]:
    t, b = time.perf_counter(), busy_cpu_s()
    runs = []
    for f in files:
        wall, _, _ = timed(
            [FRICOLL, "run", str(f), "--out", str(out / f.stem), "--no-plot", "--quiet"]
        )
        summary = json.loads((out / f.stem / "summary.json").read_text())
        runs.append((wall, summary["wall_time_s"]))
    wall = time.perf_counter() - t
    return {
        "way": "fricoll run, one after another",
        "wall_s": wall,
        "busy_cores": (busy_cpu_s() - b) / wall,
        "runs": len(files),
        "runs_per_minute": 60 * len(files) / wall,
        "command_wall_s_mean": statistics.mean(r[0] for r in runs),
        "run_in_process_s_mean": statistics.mean(r[1] for r in runs),
    }


def swept(scene: str, out: Path, workers: int, label: str) -> dict[str, Any]:
    cmd = [
        FRICOLL,
        "sweep",
        scene,
        "--vary",
        SLOPES,
        "--vary",
        DEPTHS,
        "--out",
        str(out),
        "--workers",
        str(workers),
        "--quiet",
        "--no-plot",
    ]
    wall, busy, _ = timed(cmd)
    n = json.loads((out / "sweep.json").read_text())
    records = [json.loads(p.read_text()) for p in (out / "runs").glob("*/point.json")]
    run_mean = statistics.mean(r["summary"]["wall_time_s"] for r in records if "summary" in r)
    point_mean = statistics.mean(r["point_wall_time_s"] for r in records)
    row = {
        "way": label,
        "wall_s": wall,
        "busy_cores": busy,
        "runs": n["ran"],
        "cached": n["cached"],
        "runs_per_minute": 60 * max(n["ran"], n["points"]) / wall,
        "cluster_start_s": n["cluster_start_s"],
        "engine_wall_s": n["engine_wall_time_s"],
        "run_in_process_s_mean": run_mean,
        "point_on_worker_s_mean": point_mean,
    }
    if n["ran"]:
        # per run, what the engine took beyond the runs themselves, with `workers` in parallel
        per_run = (n["engine_wall_time_s"] - n["cluster_start_s"]) * workers / n["ran"]
        row["engine_s_per_run"] = per_run
        row["dask_overhead_s_per_run"] = per_run - point_mean
        row["dask_overhead_ratio"] = (per_run - point_mean) / point_mean
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="bench-sweep-out", type=Path)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--scene", default="dry-sand-chute")
    a = ap.parse_args()
    if a.out.exists():
        shutil.rmtree(a.out)
    files = points(a.scene, a.out / "scenes")
    # one warm-up run so that the compiled library is in the cache for every way
    timed([FRICOLL, "run", str(files[0]), "--out", str(a.out / "warm"), "--no-plot", "--quiet"])
    rows = []
    for r in range(a.repeat):
        rows.append({"repeat": r, **sequential(files, a.out / f"seq{r}")})
        rows.append({"repeat": r, **swept(a.scene, a.out / f"w1-{r}", 1, "sweep, 1 worker")})
        rows.append({"repeat": r, **swept(a.scene, a.out / f"w2-{r}", 2, "sweep, 2 workers")})
        rows.append({"repeat": r, **swept(a.scene, a.out / f"w2-{r}", 2, "sweep, all cached")})
    machine = (
        f"{platform.node()}: {os.cpu_count()} cores, {platform.processor() or ''} "
        f"Python {platform.python_version()}"
    )
    doc = {"command": " ".join(sys.argv), "machine": machine, "points": len(files), "rows": rows}
    (a.out / "sweep-bench.json").write_text(json.dumps(doc, indent=2) + "\n")
    print(f"{len(files)} points of {a.scene}; {machine}")
    print(
        "| way | repeat | wall [s] | runs/min | busy cores | cluster start [s] | "
        "run in process [s] | Dask overhead per run [s] (ratio) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for row in rows:
        over = (
            f"{row['dask_overhead_s_per_run']:.3f} ({row['dask_overhead_ratio']:.2f})"
            if "dask_overhead_s_per_run" in row
            else ""
        )
        print(
            f"| {row['way']} | {row['repeat']} | {row['wall_s']:.2f} | "
            f"{row['runs_per_minute']:.0f} | {row['busy_cores']:.2f} | "
            f"{row.get('cluster_start_s', 0):.2f} | {row['run_in_process_s_mean']:.3f} | "
            f"{over} |"
        )


if __name__ == "__main__":
    main()
