"""The sweep on dask.distributed: plan the points, skip the done ones, run the rest, collect.

The engine is Dask's (a scheduler, workers, futures); fricoll adds only what a sweep of solver
runs needs around it:

* every point is validated on the client before anything is submitted: a point with bad values
  or outside the steady window becomes a row with the loader's reason and never reaches a
  worker;
* a point whose ``point.json`` is there with the same key is read back, not run
  (:mod:`.cache`); equal points (the same scene twice) run once;
* the local cluster has one single-threaded worker process per core (one solver process per
  worker); ``scheduler`` submits to an existing cluster instead;
* a worker that dies is replaced by Dask and its point resubmitted (the scheduler's
  ``allowed-failures``); a point that keeps killing workers is a failed row;
* Ctrl-C, SIGTERM or SIGHUP cancels what is still queued, writes the table of what finished
  (the others as ``pending``) and re-raises: the same command resumes.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fricoll.base.errors import SceneError
from fricoll.core.scene import Scene, check_runnable, scene_to_toml
from fricoll.studies.sweep.cache import (
    code_version,
    point_dir,
    point_key,
    read_record,
)
from fricoll.studies.sweep.design import Design
from fricoll.studies.sweep.point import PointTask, run_point


@dataclass
class Point:
    """One point of the design and what became of it."""

    index: int
    values: dict[str, Any]  #: the varied keys and their values
    scene: Scene | None = None  #: None when the values make no valid scene
    key: str | None = None
    record: dict[str, Any] | None = None  #: None while pending
    cached: bool = False
    duplicate_of: int | None = None  #: the index of an equal point that runs for both


@dataclass
class SweepRun:
    """The points after a sweep, and how long it took."""

    points: list[Point]
    workers: int
    scheduler: str  #: "local" or the address given
    wall_time_s: float
    cluster_start_s: float = 0.0
    submitted: int = 0
    interrupted: bool = False
    extra: dict[str, Any] = field(default_factory=dict)


def default_workers() -> int:
    """Cores this process may use (one worker, one solver process, per core)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def plan(base: Scene, design: Design, out: Path, retry_failed: bool = False) -> list[Point]:
    """The points, each validated, keyed, and read back from the cache when done."""
    code = code_version()
    points: list[Point] = []
    first: dict[str, int] = {}
    for i, values in enumerate(design.points()):
        p = Point(index=i, values=values)
        points.append(p)
        try:
            p.scene = base.with_values(values)
            check_runnable(p.scene)
        except SceneError as exc:
            p.scene = None
            p.record = {"status": "invalid", "reason": _reason(exc)}
            continue
        except ValueError as exc:  # e.g. a value TOML cannot hold
            p.scene = None
            p.record = {"status": "invalid", "reason": str(exc)}
            continue
        p.key = point_key(p.scene, code)
        if p.key in first:
            p.duplicate_of = first[p.key]
            continue
        first[p.key] = i
        record = read_record(out, p.key)
        if record is not None and not (retry_failed and record["status"] == "failed"):
            p.record, p.cached = record, True
    return points


def _reason(exc: SceneError) -> str:
    """The loader's message without the file name it repeats on every line."""
    prefix = f"{exc.source}: "
    return "; ".join(p[len(prefix) :] if p.startswith(prefix) else p for p in exc.problems)


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A connected ``distributed.Client``: to ``scheduler``, or to a new local cluster."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
        memory_limit=0,  # a solver run is small; no spilling or pausing
    )
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def execute(
    points: list[Point],
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    plot: bool = False,
    timeout_s: float | None = None,
    progress: bool = True,
    on_done: Callable[[Point], None] | None = None,
) -> SweepRun:
    """Run the pending points on Dask; fill in their records. Re-raises an interruption after
    marking the run ``interrupted`` (the caller writes the table in a ``finally``)."""
    t0 = time.perf_counter()
    n_workers = workers or default_workers()
    todo = [p for p in points if p.record is None and p.duplicate_of is None]
    run = SweepRun(points, n_workers, scheduler or "local", 0.0)
    if not todo:
        _copy_duplicates(points)
        run.wall_time_s = time.perf_counter() - t0
        return run
    from distributed import as_completed
    from tqdm import tqdm

    code = code_version()
    bar = tqdm(
        total=len(points),
        initial=len(points) - len(todo) - sum(p.duplicate_of is not None for p in points),
        unit="run",
        desc="sweep",
        disable=not progress,
        dynamic_ncols=True,
    )
    try:
        with dask_client(scheduler, n_workers) as client:
            run.cluster_start_s = time.perf_counter() - t0
            if scheduler:
                run.workers = len(client.scheduler_info().get("workers", {}))
            by_future = {}
            for p in todo:
                assert p.scene is not None and p.key is not None
                task = PointTask(
                    key=p.key,
                    scene_toml=scene_to_toml(p.scene),
                    out=str(point_dir(out, p.key).resolve()),
                    code=code,
                    plot=plot,
                    timeout_s=timeout_s,
                )
                fut = client.submit(run_point, task, key=f"fricoll-point-{p.key}", pure=False)
                by_future[fut] = p
            run.submitted = len(by_future)
            try:
                for fut in as_completed(list(by_future)):
                    p = by_future[fut]
                    p.record = _outcome(fut)
                    bar.update(1 + sum(q.duplicate_of == p.index for q in points))
                    if on_done is not None:
                        on_done(p)
            except BaseException:
                run.interrupted = True
                with contextlib.suppress(Exception):
                    client.cancel(list(by_future))
                raise
    finally:
        bar.close()
        _copy_duplicates(points)
        run.wall_time_s = time.perf_counter() - t0
    return run


def _outcome(fut: Any) -> dict[str, Any]:
    """The record a finished future gives; an exception on the worker is a failed row whose
    point runs again next time (no point.json was written)."""
    try:
        return dict(fut.result())
    except Exception as exc:
        name = type(exc).__name__
        cause = "the worker died while running it (KilledWorker)" if name == "KilledWorker" else ""
        return {"status": "failed", "reason": cause or f"{name}: {exc}", "rerun": True}


def _copy_duplicates(points: list[Point]) -> None:
    for p in points:
        if p.duplicate_of is not None:
            src = points[p.duplicate_of]
            p.record, p.cached = src.record, src.cached
