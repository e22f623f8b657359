"""The Python API for scripts and notebooks: load a scene, change it, run it, look at it.

>>> import fricoll
>>> scene = fricoll.load_scene("scenes/dry-sand-chute.toml")          # or a dict, or a Path
>>> steeper = scene.replace(channel={"slope": 36.0})                   # a new, validated scene
>>> result = fricoll.run(steeper, out="runs/steeper")                  # OpenFOAM, as fricoll run
>>> result.summary["discharge_rel_error"], result.profile.head()       # dict, pandas DataFrame
>>> mesh = result.mesh()                                               # pyvista, with theory

This wing sits above ``core``, ``solvers``, ``foam`` and ``post``; ``studies`` and ``cli`` use it.
``run`` is what ``fricoll run`` does: the results folder is written through
:class:`fricoll.base.results_dir.ResultsDir` (locked, swapped in whole when complete, a failed
or stopped run kept under ``failed/``), the case is run by :func:`fricoll.foam.column.run_column`
in a work folder of the solver account when fricoll runs as root.
"""

from __future__ import annotations

import contextlib
import json
import os
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fricoll.base import stop_signals
from fricoll.base.errors import SolverError
from fricoll.base.jsonout import json_safe
from fricoll.base.results_dir import ResultsDir, results_owner
from fricoll.core import scene as _scene
from fricoll.core.scene import Scene

__all__ = ["Result", "example_scenes", "load_scene", "run", "run_scene"]


def load_scene(source: str | Path | Mapping[str, Any] | Scene) -> Scene:
    """A validated scene from a TOML file (``str`` or ``Path``), the name of a shipped example
    (``"dry-sand-chute"``: :func:`example_scenes`), a mapping of TOML tables, or a scene
    (returned as it is). Raises :class:`~fricoll.base.errors.SceneError`."""
    if isinstance(source, Scene):
        return source
    if isinstance(source, Mapping):
        return _scene.parse_scene(dict(source), source="<dict>")
    path = Path(source)
    examples = example_scenes()
    if not path.exists() and isinstance(source, str) and source in examples:
        path = examples[source]
    return _scene.load_scene(path)


def example_scenes() -> dict[str, Path]:
    """The example scenes shipped with fricoll, by name."""
    from fricoll.base.resources import example_scenes as shipped

    return shipped()


@dataclass(frozen=True)
class Result:
    """A finished run: ``summary`` (the dict of ``summary.json``), ``out``, ``case``."""

    summary: dict[str, Any]
    out: Path
    case: Path
    scene: Scene

    @property
    def is_section(self) -> bool:
        """True for a cross-section run (``section.csv``), False for a 1-D column."""
        return self.summary.get("kind") == "section"

    @property
    def profile(self) -> Any:
        """``profile.csv`` as a pandas DataFrame (one row per cell, bed first); for a
        cross-section, ``section.csv`` (one row per cell of the case, in OpenFOAM's order)."""
        import pandas as pd

        return pd.read_csv(self.out / ("section.csv" if self.is_section else "profile.csv"))

    @property
    def section(self) -> Any:
        """``section.csv`` of a cross-section run as a pandas DataFrame (one row per cell)."""
        if not self.is_section:
            raise ValueError(f"{self.out}: a 1-D column run has profile.csv, not section.csv")
        return self.profile

    def mesh(self) -> Any:
        """The final fields as a pyvista UnstructuredGrid (``pyvista.OpenFOAMReader`` on the
        case), with the cell arrays ``U``, ``p``, ``nuGranular`` (m^2/s) of OpenFOAM (float32,
        as the reader gives them) and, from ``profile.csv`` at full precision, ``u_foam``,
        ``u_theory`` (the theory's cell means) and ``rel_error``; for a cross-section, from
        ``section.csv``, ``u_foam``, ``u_reference`` (the in-process 2-D solution) and
        ``shear_rate``."""
        import os

        import numpy as np

        # off-screen VTK without an X server, and no Mesa shader cache in the home folder
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
        os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")
        import pyvista as pv

        reader = pv.OpenFOAMReader(str(self.case / "case.foam"))
        reader.set_active_time_value(reader.time_values[-1])
        grid: Any = reader.read()["internalMesh"]
        if self.summary.get("kind") == "uniform":  # a scenario: OpenFOAM's fields, air included
            return grid
        prof = self.profile
        if self.is_section:  # section.csv is in OpenFOAM's cell order, as the reader's cells
            for name, col in (
                ("u_foam", "u_foam_m_s"),
                ("u_reference", "u_reference_m_s"),
                ("shear_rate", "shear_rate_1_s"),
            ):
                grid.cell_data[name] = prof[col].to_numpy()
            return grid
        yc = np.asarray(grid.cell_centers().points)[:, 1]
        order = np.argsort(yc, kind="stable")  # cells by height, as in profile.csv
        for name, col in (
            ("u_foam", "u_foam_m_s"),
            ("u_theory", "u_theory_m_s"),
            ("rel_error", "rel_error"),
        ):
            values = np.empty(grid.n_cells)
            values[order] = prof[col].to_numpy()
            grid.cell_data[name] = values
        return grid

    def export(self, path: str | Path) -> Path:
        """Write the final mesh and cell fields (those of :meth:`mesh`) to ``path`` with meshio,
        in the format its suffix names (``.vtu``, ``.xdmf``, ``.msh``, ``.med``, ...)."""
        import meshio
        import numpy as np

        grid = self.mesh()
        cells = [(meshio_type, np.asarray(conn)) for meshio_type, conn in _meshio_cells(grid)]
        data = {name: [np.asarray(grid.cell_data[name], dtype=float)] for name in grid.cell_data}
        out = Path(path)
        meshio.write(out, meshio.Mesh(np.asarray(grid.points), cells, cell_data=data))
        return out


def _meshio_cells(grid: Any) -> list[tuple[str, Any]]:
    """pyvista cell blocks as (meshio cell type, connectivity)."""
    import pyvista as pv

    names = {
        pv.CellType.HEXAHEDRON: "hexahedron",
        pv.CellType.WEDGE: "wedge",
        pv.CellType.TETRA: "tetra",
        pv.CellType.PYRAMID: "pyramid",
        pv.CellType.POLYHEDRON: "polyhedron",
    }
    blocks = []
    for ctype, conn in grid.cells_dict.items():
        if ctype not in names:
            raise ValueError(f"cell type {ctype} has no meshio equivalent here")
        blocks.append((names[ctype], conn))
    return blocks


def run(
    scene: Scene | str | Path | Mapping[str, Any] | None = None,
    out: str | Path | None = None,
    *,
    progress: bool = False,
    plot: bool = True,
    vtk: bool = False,
    timeout_s: float | None = None,
    owner: str | None = None,
    env: Any = None,
    notify: Callable[[str], None] | None = None,
    parallel: int = 1,
    resume: bool = False,
) -> Result:
    """Run ``scene`` (default: the embedded scene) with OpenFOAM; results in ``out``
    (default ``fricoll-out/<scene name>``). Raises SolverError with the kept case on failure.

    A scene with ``[channel] width`` (or a surveyed ``section``) runs as a cross-section
    (:mod:`fricoll.foam.section`: ``section.csv``, ``section.png``), any other as the 1-D
    column (``profile.csv``, ``profile.png``). ``owner``: as root, the user (name or uid) the
    results are handed to (default: the ``sudo`` caller, else root). ``timeout_s``: wall-clock
    limit of the solver [s]. ``parallel``: MPI processes of a cross-section's or scenario's
    solver. ``resume``: an interFoam scenario continues the newest run of the same case kept
    under ``out/failed/`` from its last complete frame (:mod:`fricoll.foam.restart`); the kept
    run stays where it is.
    """
    from fricoll.foam.environment import find_openfoam

    t_start = time.perf_counter()
    sc = _scene.default_scene() if scene is None else load_scene(scene)
    _scene.check_runnable(sc)  # e.g. a fluid so viscous that eq (31) says nothing: no run
    if not (isinstance(parallel, int) and 1 <= parallel <= 1024):
        raise ValueError(f"parallel = {parallel!r}: allowed an integer in [1, 1024] (processes)")
    if parallel > 1 and sc.scenario.kind == "uniform":
        raise ValueError(
            f"parallel = {parallel}: allowed 1 for the uniform scenario (its periodic box is "
            "one column of cells; decomposing it costs more than it saves)"
        )
    if parallel > 1 and not sc.channel.is_section and not sc.scenario.active:
        raise ValueError(
            f"parallel = {parallel}: allowed 1 for a 1-D column (its {sc.mesh.cells} cells solve "
            "in a fraction of a second; --parallel is for cross-sections: [channel] width)"
        )
    if resume and not sc.scenario.active:
        raise ValueError(
            "resume: allowed only for the interFoam scenarios ([scenario] kind uniform, "
            "collapse or flume); a steady run has no frames to continue from"
        )
    out_path = Path(out) if out is not None else Path("fricoll-out") / sc.name
    env = env or find_openfoam()
    env.clean_stale_work(notify=lambda message: _say(notify, message))
    # SIGTERM/SIGHUP stop a script's run like Ctrl-C (the case kept), where nobody handles them
    with stop_signals.while_running(), ResultsDir(out_path, results_owner(owner)) as results:
        for run_id in results.finished_publications:
            _say(notify, f"published the results of run {run_id} in {out_path}: its process was "
                 "killed while swapping them in")  # fmt: skip
        for kept in results.previous_failures:
            _say(notify, f"an earlier run over {out_path} did not finish: kept at {kept}")
        # a killed run's case is copied here by the next run's clean_stale_work
        work = env.new_work_case(sc.name, rescue_to=results.attempt, rescue_owner=results.owner)
        in_place = work is None
        case = results.attempt / "case" if in_place else work
        copy = results.attempt / "case"

        def collect(c: Path) -> Path:
            if not in_place:
                skipped = env.retrieve(c, copy, results.owner)
                for entry in skipped:
                    _say(notify, f"not copied out of the solver's case: {entry}")
            return copy

        resumable = _resume(results) if resume else None
        try:
            job = _Job(
                sc, case, env, results, out_path, copy, collect, progress, plot, vtk,
                timeout_s, notify, parallel, resumable,
            )  # fmt: skip
            if sc.scenario.active:
                summary = _run_scenario(job)
            elif sc.channel.is_section:
                summary = _run_section(job)
            else:
                summary = _run_column(job)
            t = summary.pop("_outputs_t")
            summary["timings_s"]["outputs_s"] = time.perf_counter() - t
            summary["wall_time_s"] = time.perf_counter() - t_start
            results.write("summary.json", json.dumps(json_safe(summary), indent=2) + "\n")
            results.publish()
        except BaseException as exc:
            failed = _keep_failure(results, env, case, in_place, exc)
            hint = _resume_hint(sc, failed / "case")
            if isinstance(exc, SolverError):
                moved = exc.moved(failed / "case")
                if hint:
                    moved.add_note(hint)
                raise moved from None
            exc.add_note(f"case kept at: {failed / 'case'}")
            exc.add_note(f"previous results in {out_path} unchanged")
            if hint:
                exc.add_note(hint)
            raise
        finally:
            if resumable is not None and resumable.failed_fd is not None:
                os.close(resumable.failed_fd)
            if not in_place:
                env.discard(case)
    return Result(summary, out_path, out_path / "case", sc)


def _summary_in_out(summary: dict[str, Any], out_path: Path, copy: Path) -> dict[str, Any]:
    """The run's summary with its paths in ``out`` (where the attempt is swapped in), and the
    time the outputs start (``_outputs_t``, popped by :func:`run`)."""
    out = dict(summary)
    out["_outputs_t"] = time.perf_counter()
    final_case = out_path / "case"
    out["case"] = str(final_case)
    if "vtk_file" in out:
        out["vtk_file"] = str(final_case / Path(out["vtk_file"]).relative_to(copy))
    return out


@dataclass(frozen=True)
class _Job:
    """One run's scene, its case and results folders, and the caller's choices."""

    sc: Scene
    case: Path  #: where the solver runs
    env: Any  #: the OpenFOAM environment
    results: ResultsDir
    out_path: Path
    copy: Path  #: the case's place in the attempt folder
    collect: Callable[[Path], Path]  #: copies the solved case there
    progress: bool
    plot: bool
    vtk: bool
    timeout_s: float | None
    notify: Callable[[str], None] | None
    parallel: int
    resume: Any = None  #: fricoll.foam.restart.Resume of a resumed scenario run

    def solve_options(self, preload: Callable[[], None] | None) -> dict[str, Any]:
        """The keyword arguments every case kind's ``run_*`` takes."""
        return {
            "progress": self.progress,
            "timeout_s": self.timeout_s,
            "notify": self.notify,
            "collect": self.collect,
            "on_solve": preload,
        }

    def summary(self, summary: dict[str, Any]) -> dict[str, Any]:
        return _summary_in_out(summary, self.out_path, self.copy)


def _run_column(job: _Job) -> dict[str, Any]:
    """The 1-D column: run, then profile.csv and the pictures into the attempt folder."""
    from fricoll.foam.column import profile_csv, run_column

    preload = _start_preload if (job.plot or job.vtk) else None
    column = run_column(job.sc, job.case, job.env, vtk=job.vtk, **job.solve_options(preload))
    summary = job.summary(column.summary)
    job.results.write("profile.csv", profile_csv(column.profile))
    if job.plot:
        from fricoll.post.plots import plot_profile

        summary["profile_png"] = str(job.out_path / "profile.png")
        job.results.write("profile.png", _png(plot_profile, column.profile, job.sc))
    if job.vtk:
        from fricoll.post.column_figure import plot_column

        summary["column_png"] = str(job.out_path / "column.png")
        job.results.write("column.png", _png(plot_column, column.profile, job.sc))
    return summary


def _run_section(job: _Job) -> dict[str, Any]:
    """A cross-section: run, then section.csv and section.png into the attempt folder."""
    from fricoll.foam.section import run_section, section_csv

    preload = _start_section_preload if job.plot else None
    sec = run_section(
        job.sc, job.case, job.env, vtk=job.vtk, parallel=job.parallel,
        **job.solve_options(preload),
    )  # fmt: skip
    summary = job.summary(sec.summary)
    job.results.write("section.csv", section_csv(sec.table))
    if job.plot:
        import tempfile

        from fricoll.post.section_figure import plot_section

        with tempfile.TemporaryDirectory(prefix="fricoll-png-") as tmp:
            png = Path(tmp) / "section.png"
            plot_section(sec.case, sec.table, summary, job.sc, png)
            job.results.write("section.png", png.read_bytes())
        summary["section_png"] = str(job.out_path / "section.png")
    return summary


def _run_scenario(job: _Job) -> dict[str, Any]:
    """A free-surface scenario (interFoam): run, then profile.csv, history.csv, deposit.csv,
    the final state's picture and the animation into the attempt folder."""
    if job.sc.scenario.kind in ("collapse", "flume"):
        return _run_transient(job)
    from fricoll.foam.column import profile_csv
    from fricoll.foam.surge import deposit_csv, history_csv, run_uniform

    preload = _start_preload if job.plot else None
    surge = run_uniform(job.sc, job.case, job.env, resume=job.resume, **job.solve_options(preload))
    summary = job.summary(surge.summary)
    job.results.write("profile.csv", profile_csv(surge.profile))
    job.results.write("history.csv", history_csv(surge.history))
    job.results.write("deposit.csv", deposit_csv(surge))
    if job.plot:
        from fricoll.post.surge_figure import animation_gif, final_state_png

        summary["final_png"] = str(job.out_path / "final.png")
        job.results.write("final.png", final_state_png(surge, job.sc))
        summary["animation_gif"] = str(job.out_path / "animation.gif")
        job.results.write("animation.gif", animation_gif(surge, job.sc))
    return summary


def _run_transient(job: _Job) -> dict[str, Any]:
    """The column collapse or the flume surge: run, then front.csv, deposit.csv, gauges.csv
    (the flume), history.csv, the final state and the animation into the attempt folder."""
    from fricoll.foam import collapse, flume
    from fricoll.foam.interfoam import csv_bytes
    from fricoll.post import collapse_figure, flume_figure

    is_collapse = job.sc.scenario.kind == "collapse"
    run_kind: Callable[..., Any] = collapse.run_collapse if is_collapse else flume.run_flume
    figure: Any = collapse_figure if is_collapse else flume_figure
    preload = _start_preload if job.plot else None
    run = run_kind(
        job.sc, job.case, job.env, parallel=job.parallel, resume=job.resume,
        **job.solve_options(preload),
    )  # fmt: skip
    summary = job.summary(run.summary)
    job.results.write("front.csv", csv_bytes(run.front))
    job.results.write("deposit.csv", csv_bytes(run.deposit))
    gauges = getattr(run, "gauges", None)
    if gauges is not None:
        job.results.write("gauges.csv", csv_bytes(gauges))
    job.results.write("history.csv", csv_bytes(run.history))
    if job.plot:
        summary["final_png"] = str(job.out_path / "final.png")
        job.results.write("final.png", figure.final_state_png(run, job.sc))
        summary["animation_gif"] = str(job.out_path / "animation.gif")
        job.results.write("animation.gif", figure.animation_gif(run, job.sc))
    return summary


def _start_preload() -> None:
    """Import matplotlib (~0.45 s) in a thread while blockMesh and simpleFoam run in their own
    processes: the main thread then only waits on their output (docs/benchmarks.md)."""
    threading.Thread(target=_preload_figures, name="fricoll-preload", daemon=True).start()


def _start_section_preload() -> None:
    """Import pyvista and VTK (~1.3 s) in a thread while OpenFOAM runs (section.png)."""
    threading.Thread(target=_preload_section_figure, name="fricoll-preload", daemon=True).start()


def _preload_section_figure() -> None:
    with contextlib.suppress(Exception):  # the real import reports any problem
        import fricoll.post.section_figure as fig

        fig.preload()


def _preload_figures() -> None:
    """Import what the pictures need, in a thread, while the solver runs in its process."""
    with contextlib.suppress(Exception):  # the real import reports any problem
        import matplotlib.backends.backend_agg
        import matplotlib.figure
        import matplotlib.ticker  # noqa: F401

        import fricoll.post.plots  # noqa: F401


def _resume_hint(sc: Scene, kept: Path) -> str | None:
    """For a scenario whose kept case wrote a frame after t = 0: how to continue it."""
    from fricoll.foam.fields import time_dirs

    with contextlib.suppress(OSError):
        if sc.scenario.active and any(t > 0 for t, _ in time_dirs(kept)):
            return (
                "continue it from its last written frame: the same command with --resume "
                "(fricoll.run(..., resume=True))"
            )
    return None


def _resume(results: ResultsDir) -> Any:
    """``out/failed``, opened for a resumed run (the caller closes ``failed_fd``), and the
    owners its kept files may have (those of the results folder's own files)."""
    from fricoll.foam.restart import Resume

    return Resume(results.out / "failed", results.open_failed(), frozenset(results.allowed_uids()))


def _say(notify: Callable[[str], None] | None, message: str) -> None:
    if notify is not None:
        notify(message)


def _keep_failure(results: ResultsDir, env: Any, case: Path, in_place: bool, exc: BaseException):
    """Keep the failed attempt (its case and log) under ``out/failed/``; return its path."""
    if not in_place and case.exists() and not (results.attempt / "case").exists():
        with contextlib.suppress(OSError):  # e.g. a full disk: error.txt still says why
            env.retrieve(case, results.attempt / "case", results.owner)
    reason = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    return results.keep_failed(reason)


def _png(draw: Callable[..., Any], profile: Any, scene: Scene) -> bytes:
    """The PNG that ``draw(profile, scene, path)`` makes, drawn in a private temporary folder
    (the results folder gets it through :meth:`ResultsDir.write`, never by path)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="fricoll-png-") as tmp:
        path = Path(tmp) / "figure.png"
        draw(profile, scene, path)
        return path.read_bytes()


def run_scene(
    scene: Scene,
    out: str | Path,
    progress: bool = True,
    plot: bool = True,
    env: Any = None,
    timeout_s: float | None = None,
    vtk: bool = False,
    owner: str | None = None,
    parallel: int = 1,
    resume: bool = False,
) -> dict[str, Any]:
    """:func:`run`, returning the summary dict (what ``fricoll run`` writes to summary.json)."""
    return run(
        scene,
        out,
        progress=progress,
        plot=plot,
        env=env,
        timeout_s=timeout_s,
        vtk=vtk,
        owner=owner,
        parallel=parallel,
        resume=resume,
    ).summary
