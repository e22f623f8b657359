"""What every interFoam scenario (``foam/surge.py``, ``foam/collapse.py``, ``foam/flume.py``)
shares: the monitor of interFoam's output, the progress bar on simulated time, the run from a
written case to the solved one (library, ``0/``, blockMesh, setFields, the solver serial or
parallel, its end time checked), the bounds a finished run must keep (and the SolverError when
it did not), the summary keys common to every kind, the closure words of the coded source, the
decomposition in strips along the bed, the donor column that compiles a missing library, and
the CSV writer of the scenario outputs.
"""

from __future__ import annotations

import contextlib
import math
import re
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import SolverError
from fricoll.base.resources import example_scenes
from fricoll.core.scenario_scene import DEFAULT_MAX_COURANT
from fricoll.core.scene import Scene
from fricoll.foam.case import CodedSource, foam_header, write_case
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.library_cache import ensure_library
from fricoll.foam.restart import (
    Restart,
    Resume,
    choose,
    frame_index,
    replay,
    start_from_latest,
)
from fricoll.foam.runner import AppRun, run_app, run_solver

#: a finished run is refused when alpha leaves [0, 1] by more than this, or when its Courant
#: number went past what interFoam's own control allows (``courant_allowed``)
ALPHA_TOLERANCE = 1e-3
#: how far interFoam may stretch a step past its Courant limit to land on a frame: with
#: ``writeControl adjustableRunTime`` OpenFOAM's Time rounds the steps left to the next write
#: time to a whole number, which lengthens each by up to (k + 1/2)/k, k >= 1 (measured on the
#: flume at max_courant 0.9: 1.006 and 1.06 in the steps before a frame, docs/stability.md)
FRAME_STRETCH = 1.5
#: |q| above this times the theory's: diverged (a kind may pass its own factor and scale)
BLOW_UP_FACTOR = 1e3

_TIME = re.compile(r"^Time = (\S+)")
_COURANT = re.compile(r"^Courant Number mean: \S+ max: (\S+)")
_REPORT = re.compile(r"^fricoll: time (\S+) discharge (\S+) volume (\S+) alpha (\S+) (\S+)")


@dataclass
class InterMonitor:
    """Watches interFoam's output: time, Courant number, the coded source's report."""

    end_time: float
    q_theory: float
    bar: Any = None
    times: list[float] = field(default_factory=list)
    discharges: list[float] = field(default_factory=list)
    volumes: list[float] = field(default_factory=list)
    steps: int = 0
    max_courant: float = 0.0
    alpha_min: float = math.inf
    alpha_max: float = -math.inf
    blow_up_factor: float = BLOW_UP_FACTOR  #: |q| above this x q_theory: diverged
    courant_limit: float = 0.0  #: interFoam's maxCo of the run (0: not known)
    scale_name: str = "the theory's"  #: what q_theory is, in the message
    restart: Restart | None = None  #: where a resumed run continued from (--resume)

    def __call__(self, line: str) -> str | None:
        if (m := _TIME.match(line)) is not None:
            self.steps += 1
            if self.bar is not None:
                self.bar.n = min(float(m.group(1)), self.end_time)
                self.bar.refresh()
        elif (m := _COURANT.match(line)) is not None:
            co = float(m.group(1))
            if not math.isfinite(co):
                return f"diverged: Courant number {m.group(1)}"
            self.max_courant = max(self.max_courant, co)
        elif (m := _REPORT.match(line)) is not None:
            t, q, v, a0, a1 = (float(x) for x in m.groups())
            if not all(math.isfinite(x) for x in (q, v, a0, a1)):
                return f"diverged: at t = {t:g} s the discharge is {q} and the volume {v}"
            if abs(q) > self.blow_up_factor * abs(self.q_theory):
                return (
                    f"diverged: discharge {q:.4g} m^2/s at t = {t:g} s exceeds "
                    f"{self.blow_up_factor:g} times {self.scale_name} {self.q_theory:.4g} m^2/s"
                )
            self.times.append(t)
            self.discharges.append(q)
            self.volumes.append(v)
            self.alpha_min = min(self.alpha_min, a0)
            self.alpha_max = max(self.alpha_max, a1)
        return None


def progress_bar(label: str, end: float) -> Any:
    """A progress bar on simulated time (on a terminal only: tqdm on stderr)."""
    import sys

    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(
        total=end,
        desc=label,
        unit="s",
        leave=False,
        dynamic_ncols=True,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.4g}/{total:.4g} s simulated "
        "[{elapsed}<{remaining}]",
    )


def courant_limit(scene: Scene) -> float:
    """interFoam's ``maxCo`` (and ``maxAlphaCo``) for a scenario: ``[scenario] max_courant``,
    which the loader fills with DEFAULT_MAX_COURANT when a scene leaves it out."""
    return scene.scenario.max_courant or DEFAULT_MAX_COURANT


def courant_allowed(courant_limit: float) -> float:
    """The largest Courant number a run under interFoam's ``maxCo`` = ``courant_limit`` may
    reach with its control intact: 1, or FRAME_STRETCH x the limit where that is more (a limit
    above 2/3). Beyond it a step outran the control: a burst within one step."""
    return max(1.0, FRAME_STRETCH * courant_limit)


def bound_problems(monitor: InterMonitor) -> list[str]:
    """What a finished run broke: alpha out of [0, 1] by more than ALPHA_TOLERANCE, or the
    Courant number above ``courant_allowed``."""
    problems = []
    if monitor.alpha_min < -ALPHA_TOLERANCE or monitor.alpha_max > 1 + ALPHA_TOLERANCE:
        problems.append(
            f"alpha.suspension reached [{monitor.alpha_min:.6g}, {monitor.alpha_max:.6g}] "
            f"(allowed [0, 1] within {ALPHA_TOLERANCE:g})"
        )
    allowed = courant_allowed(monitor.courant_limit)
    if monitor.max_courant > allowed:
        why = (
            "interFoam's control lost"
            if allowed == 1.0
            else f"{FRAME_STRETCH:g} x max_courant {monitor.courant_limit:g}: past the stretch "
            "of a step to a frame"
        )
        problems.append(
            f"the Courant number reached {monitor.max_courant:.3g} (> {allowed:.3g}, {why})"
        )
    return problems


def run_interfoam(
    env: FoamEnvironment,
    case: Path,
    code: CodedSource,
    compile_case: Callable[[Path], Path],
    monitor: InterMonitor,
    label: str,
    timings: dict[str, float],
    progress: bool = False,
    timeout_s: float | None = None,
    notify: Callable[[str], None] | None = None,
    on_solve: Callable[[], None] | None = None,
    parallel: int = 1,
    before_fields: tuple[str, ...] = (),
    resume: Resume | None = None,
) -> tuple[AppRun, bool]:
    """From a written case to a solved one: the library (compiled, when missing, by one
    simpleFoam iteration of ``compile_case(tmp)``, a steady column of the same code), ``0/``
    from ``0.orig/``, the case handed over, blockMesh, setFields and interFoam (on ``parallel``
    processes when the case has its decomposeParDict); SolverError when it stopped before the
    monitor's end time; ``before_fields``: applications run between blockMesh and setFields.

    ``resume``: continue the newest kept case of the same scene from its last complete frame
    (fricoll.foam.restart: checked, brought in before the hand-over, its logs replayed into
    the monitor; no setFields, ``startFrom latestTime``). A parallel run that stops is
    reconstructed (its written frames) before the error goes on, so that it can be resumed.
    Returns the solver's run and whether this call compiled."""
    t = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fricoll-column-") as tmp:
        column = compile_case(Path(tmp))
        compiled = ensure_library(env, code, case, notify=notify, compile_from=column)
    timings["library_s"] = time.perf_counter() - t
    shutil.copytree(case / "0.orig", case / "0")  # Allrun's restore0Dir, before the hand-over
    if resume is not None:
        t = time.perf_counter()
        monitor.restart = _bring_in(env, case, resume, notify)
        timings["resume_s"] = time.perf_counter() - t
    env.hand_over(case)
    if on_solve is not None:
        on_solve()
    timings["blockMesh_s"] = run_app(env, "blockMesh", case).wall_time_s
    for app in before_fields:  # e.g. topoSet: the sets setFields fills
        timings[f"{app}_s"] = run_app(env, app, case).wall_time_s
    if monitor.restart is None:
        timings["setFields_s"] = run_app(env, "setFields", case).wall_time_s
    else:
        replay(monitor, case, monitor.restart.logs)
        _steps_of_frame(monitor, case / monitor.restart.frames[-1], notify)
    monitor.bar = progress_bar(label, monitor.end_time) if progress else None
    try:
        solve = run_solver(env, "interFoam", case, parallel, monitor, timeout_s, timings)
    except BaseException:
        if parallel > 1:  # the frames out of processor*/, for --resume
            with contextlib.suppress(Exception):
                run_app(env, "reconstructPar", case)
        raise
    finally:
        if monitor.bar is not None:
            monitor.bar.close()
    timings["interFoam_s"] = solve.wall_time_s
    end = monitor.end_time
    if not monitor.times or monitor.times[-1] < end * (1 - 1e-9):
        reached = monitor.times[-1] if monitor.times else 0.0
        raise SolverError(
            f"interFoam stopped at t = {reached:g} s before the end time {end:g} s",
            solve.command,
            case,
            solve.log,
            solve.tail,
        )
    return solve, compiled


def _steps_of_frame(
    monitor: InterMonitor, frame: Path, notify: Callable[[str], None] | None
) -> None:
    """The steps before the restart are the frame's ``index``: a kept log can end before its
    last frame (a parallel run's last output lost when it was stopped); the history then has
    a gap, which is said."""
    index = frame_index(frame)
    if index is None or index == monitor.steps:
        return
    if notify is not None:
        last = monitor.times[-1] if monitor.times else 0.0
        notify(
            f"--resume: the kept log has {monitor.steps} time steps up to t = {last:g} s, the "
            f"frame {frame.name} was written after {index}: the step count is the frame's, the "
            f"history has no entries from {last:g} to {frame.name} s"
        )
    monitor.steps = index


def _bring_in(
    env: FoamEnvironment, case: Path, resume: Resume, notify: Callable[[str], None] | None
) -> Restart:
    """The kept frames into the written ``case`` (root's, not yet handed over), which then
    starts from its latest time."""
    start_from_latest(case)
    # without the solver account the kept case is our own: reconstructPar there, as by hand
    rebuild = env.reconstruct_frames if env.account is None else None
    restart = choose(resume, case, notify, rebuild)
    if notify is not None:
        notify(f"--resume: continuing the run kept at {restart.kept} from t = {restart.time:g} s")
    return restart


def common_summary(scene: Scene, kind: str, monitor: InterMonitor, cells: int) -> dict[str, Any]:
    """The summary keys of every scenario kind, from its monitor."""
    v0, v1 = monitor.volumes[0], monitor.volumes[-1]
    return {
        "scene": scene.name,
        "kind": kind,
        "closure": scene.model.closure,
        "completed": True,
        "simulated_time_s": monitor.times[-1],
        "time_steps": monitor.steps,
        "max_courant": monitor.max_courant,
        "mass_rel_error": (v1 - v0) / v0,
        "alpha_min": monitor.alpha_min,
        "alpha_max": monitor.alpha_max,
        "cells": cells,
        "resumed_from_s": None if monitor.restart is None else monitor.restart.time,
        "resumed_from_case": None if monitor.restart is None else str(monitor.restart.kept),
    }


def run_summary(
    compiled: bool, env: FoamEnvironment, timings: dict[str, float], **extra: Any
) -> dict[str, Any]:
    """The keys about the run itself, added to a kind's summary at the end."""
    return {
        "compiled": compiled,
        "openfoam_version": env.version,
        "solver_wall_time_s": timings["interFoam_s"],
        **extra,
        "timings_s": timings,
    }


#: the shipped scene whose steady column compiles a missing library
COMPILE_SCENE = "glass-beads-water"


#: the sidewalls' velocity floor uR, x sqrt(g h) for the scenario's height scale h: |u| is
#: regularised as sqrt(u^2 + uR^2) in their Coulomb stress
WALL_VELOCITY_FLOOR = 1e-3
#: the sceneValues group of a long-section's width-averaged sidewalls (granularStressLaw.H)
SIDEWALL_GROUP = (
    "The sidewalls, width-averaged: W [m], mu_w [-] (0: none, an infinitely wide channel), "
    "the velocity floor [m/s]",
    ("channelWidth", "sideWallFriction", "sideWallVelocityFloor"),
)


def sidewall_numbers(
    width: float | None, wall_friction: float, gravity: float, height: float
) -> dict[str, float]:
    """The sidewalls' sceneValues entries: W, mu_w and the velocity floor
    WALL_VELOCITY_FLOOR sqrt(g height); no walls (``width`` None) is mu_w = 0, which the
    C++ skips without reading W (written as 1)."""
    return {
        "channelWidth": width if width is not None else 1.0,
        "sideWallFriction": wall_friction if width is not None else 0.0,
        "sideWallVelocityFloor": WALL_VELOCITY_FLOOR * math.sqrt(gravity * height),
    }


#: the coded source's word for each [model] closure
CLOSURE_WORDS = {
    "frictional-collisional": "frictionalCollisional",
    "mu-i": "muI",
    "newtonian": "newtonian",
    "bingham": "bingham",
}


def check_bounded(monitor: InterMonitor, solve: Any, case: Path) -> None:
    """Raise SolverError (the case kept) when alpha left [0, 1] or the Courant number went past
    ``courant_allowed``."""
    if problems := bound_problems(monitor):
        raise SolverError(
            "diverged: " + "; ".join(problems), solve.command, case, solve.log, solve.tail
        )


def decompose_dict(n: int) -> str:
    """``system/decomposeParDict``: ``n`` strips along the bed (method simple, x split), so
    that every column of cells, whose weight bounds the pressure, stays on one processor."""
    return (
        foam_header("decomposeParDict", location="system")
        + f"\nnumberOfSubdomains {int(n)};\n\nmethod          simple;\n\n"
        "simpleCoeffs\n{\n"
        f"    n           ({int(n)} 1 1);   // x along the bed: whole columns per processor\n"
        "    delta       0.001;\n}\n\n"
        "// ************************************************************************* //\n"
    )


def donor_column(code: CodedSource) -> Callable[[Path], Path]:
    """Writes, into a folder, the steady column that compiles a missing library: a shipped
    scene's (COMPILE_SCENE), as a scenario has no steady column of its own."""

    def write(tmp: Path) -> Path:
        from fricoll.core.scene import load_scene

        return write_case(load_scene(example_scenes()[COMPILE_SCENE]), tmp / "column", code)

    return write


def csv_bytes(columns: dict[str, np.ndarray]) -> bytes:
    """A CSV file of equal-length columns, the header from the keys."""
    import io

    buf = io.StringIO()
    data = np.column_stack(list(columns.values()))
    np.savetxt(buf, data, delimiter=",", header=",".join(columns), comments="", fmt="%.12g")
    return buf.getvalue().encode()
