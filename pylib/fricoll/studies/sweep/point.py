"""One point of a sweep, as a Dask worker runs it: a real ``fricoll run`` in its own folder.

:func:`run_point` is what is submitted to the cluster. It takes the point's scene as TOML text
(a scene carries numbers and names only; the worker parses and validates it again, so nothing
but a scene crosses from the client to the solver) and returns the point's record, which it
has also written to ``DIR/runs/<key>/point.json`` (:mod:`.cache`).
"""

from __future__ import annotations

import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fricoll.studies.sweep.cache import write_record


@dataclass(frozen=True)
class PointTask:
    """What a worker needs for one point (plain data: it is pickled to the worker)."""

    key: str  #: cache key (:func:`fricoll.studies.sweep.cache.point_key`)
    scene_toml: str  #: the point's scene, as ``scene.toml``
    out: str  #: the run's ``--out``: ``DIR/runs/<key>``
    code: str  #: code version the key was made with (checked on the worker)
    plot: bool = False  #: draw profile.png / section.png for the point
    timeout_s: float | None = None  #: wall-clock limit of the solver [s]


def run_point(task: PointTask) -> dict[str, Any]:
    """Run one point with :func:`fricoll.api.run`; return and write its record.

    A solver that fails or diverges gives ``status: failed`` with its cause and the kept case;
    any other error (OpenFOAM missing on this worker, an interruption) is raised, so Dask
    reports it and no record is written: the point runs again on the next sweep.
    """
    import socket

    from fricoll.api import run
    from fricoll.base.errors import SceneError, SolverError
    from fricoll.core.scene import parse_scene
    from fricoll.studies.sweep.cache import code_version

    mine = code_version()
    if mine != task.code:
        raise RuntimeError(
            f"worker {socket.gethostname()} has {mine}, the sweep was planned with "
            f"{task.code}: install the same fricoll on every worker (README, 'Sweeps')"
        )
    t0 = time.time()
    out = Path(task.out)
    record: dict[str, Any] = {
        "key": task.key,
        "code": task.code,
        "worker": socket.gethostname(),
        "started_unix_s": t0,
    }
    try:
        scene = parse_scene(tomllib.loads(task.scene_toml), source=f"sweep point {task.key}")
        result = run(scene, out, progress=False, plot=task.plot, timeout_s=task.timeout_s)
    except SolverError as exc:
        record.update(status="failed", reason=exc.cause, case=str(exc.case), log_tail=exc.tail)
    except SceneError as exc:  # the client validated it; a different worker install may not
        record.update(status="invalid", reason=str(exc))
    else:
        record.update(status="ok", reason="", summary=result.summary)
    record["point_wall_time_s"] = time.time() - t0
    write_record(out, record)
    return record
