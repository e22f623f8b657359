"""Forward models: the measured quantity predicted from trial values of the fitted constants.

* :class:`ColumnModel`, the infinitely wide channel: the analytic steady states of the core
  (eqs 30-31 for the frictional-collisional closure, the Bagnold profile of mu(I), the exact
  newtonian and bingham films), microseconds an evaluation.
* :class:`SectionModel`, a cross-section ([channel] width or a surveyed section): the
  in-process P1 finite-element solver of :mod:`fricoll.solvers.section` on a coarse mesh
  (``cells`` across the half width and across the depth, refined twice as the reference of
  ``fricoll run``), one solve per depth and slope of the data, warm-started from the last.

Trial scenes are built with :func:`dataclasses.replace`, without the scene's validation, so
that a constant the data do not see (C) cannot make a trial fail; the bounds of
:mod:`fricoll.studies.fit.keys` keep every trial inside the steady window, and the fitted
scene is validated once at the end.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Protocol

import numpy as np

from fricoll.base.errors import SceneError
from fricoll.core.scene import VISCOUS_CLOSURES, Scene
from fricoll.core.theory import FloatArray
from fricoll.studies.fit.data import FitData

#: default mesh of the section forward model: cells across the half width and across the depth
#: (the in-process solver runs on twice as many each way; docs/calibration.md has its error)
SECTION_CELLS = 16

#: forward models of the infinitely wide channel (``--forward``)
FORWARD_MODELS = ("analytic", "viscous")


def trial_scene(scene: Scene, values: dict[str, float]) -> Scene:
    """``scene`` with the dotted ``values`` set, not validated (see the module docstring)."""
    tables: dict[str, dict[str, Any]] = {}
    for key, v in values.items():
        table, _, name = key.partition(".")
        tables.setdefault(table, {})[name] = float(v)
    return dataclasses.replace(
        scene,
        **{t: dataclasses.replace(getattr(scene, t), **kv) for t, kv in tables.items()},
    )


def at_condition(scene: Scene, slope_deg: float, depth_m: float) -> Scene:
    """The trial scene at one slope and depth of the data (not validated)."""
    ch = dataclasses.replace(scene.channel, slope=float(slope_deg), depth=float(depth_m))
    return dataclasses.replace(scene, channel=ch)


def steady_flow(scene: Scene) -> Any:
    """The analytic steady flow of ``scene`` with its own closure (velocity, discharge)."""
    from fricoll.core.flow import channel_flow
    from fricoll.core.mu_i import bagnold_flow
    from fricoll.core.viscoplastic import viscoplastic_flow

    if scene.model.closure == "mu-i":
        return bagnold_flow(scene)
    if scene.model.closure in VISCOUS_CLOSURES:
        return viscoplastic_flow(scene)
    return channel_flow(scene)


class Forward(Protocol):
    """Predicts the data's measured column for trial values of the fitted constants."""

    description: str

    def predict(self, values: dict[str, float]) -> FloatArray: ...

    def curve(
        self, values: dict[str, float], slope_deg: float, x: FloatArray, depth_m: float = 0.0
    ) -> FloatArray:
        """The measured quantity along ``x``: heights of a profile at ``depth_m``, or depths."""
        ...


def _groups(data: FitData) -> list[tuple[float, float, np.ndarray]]:
    """(slope, depth, row indices) of each distinct condition of the data."""
    pairs = np.column_stack([data.slope_deg, data.depth_m])
    uniq, inv = np.unique(pairs, axis=0, return_inverse=True)
    inv = np.asarray(inv).ravel()
    return [(float(s), float(h), np.flatnonzero(inv == i)) for i, (s, h) in enumerate(uniq)]


def check_conditions(scene: Scene, data: FitData) -> None:
    """Every slope and depth of the data makes a valid scene with the scene's constants
    (else the SceneError, named after the data file and its row)."""
    for slope, depth, rows in _groups(data):
        try:
            scene.with_values({"channel.slope": slope, "channel.depth": depth})
        except SceneError as exc:
            raise SceneError(
                data.source,
                [
                    f"{data.source}: rows at slope {slope:g} deg, depth {depth:g} m "
                    f"({rows.size} rows) with the constants of scene {scene.name}: {p}"
                    for p in exc.problems
                ],
            ) from None


class ColumnModel:
    """The analytic steady state of the infinitely wide channel (see the module docstring)."""

    description = "analytic steady state of the core (eqs 30-31, Bagnold, exact films)"
    cheap = True  #: microseconds an evaluation: central differences in the least squares

    def __init__(self, scene: Scene, data: FitData):
        self.scene = scene
        self.data = data
        self.groups = _groups(data)

    def steady(self, scene: Scene) -> Any:
        """The steady flow of ``scene`` (``velocity(y)``, ``discharge``, ``mean_velocity``)."""
        return steady_flow(scene)

    def _value(self, flow: Any, rows: np.ndarray) -> FloatArray:
        d = self.data
        if d.kind == "profile":
            assert d.y_m is not None
            return np.asarray(flow.velocity(d.y_m[rows]), dtype=float)
        v = flow.mean_velocity if d.kind == "mean_velocity" else flow.discharge
        return np.full(rows.size, float(v))

    def predict(self, values: dict[str, float]) -> FloatArray:
        sc = trial_scene(self.scene, values)
        out = np.empty(self.data.n)
        for slope, depth, rows in self.groups:
            out[rows] = self._value(self.steady(at_condition(sc, slope, depth)), rows)
        return out

    def curve(
        self, values: dict[str, float], slope_deg: float, x: FloatArray, depth_m: float = 0.0
    ) -> FloatArray:
        sc = trial_scene(self.scene, values)
        d = self.data
        if d.kind == "profile":
            flow = self.steady(at_condition(sc, slope_deg, depth_m))
            return np.asarray(flow.velocity(x), dtype=float)
        out = []
        for h in x:
            f = self.steady(at_condition(sc, slope_deg, float(h)))
            out.append(f.mean_velocity if d.kind == "mean_velocity" else f.discharge)
        return np.asarray(out, dtype=float)


class ViscousColumnModel(ColumnModel):
    """The infinitely wide channel with the interstitial fluid's viscous stress kept, as the
    OpenFOAM case has it: :func:`fricoll.solvers.direct.viscous_reference`, the continuous
    solution of the coded source's local law by quadrature (about 12 ms a condition)."""

    description = (
        "in-process column with the fluid's viscous stress (solvers/direct.py viscous_reference)"
    )
    cheap = False  #: milliseconds an evaluation: forward differences in the least squares

    def steady(self, scene: Scene) -> Any:
        from fricoll.solvers.direct import viscous_reference

        return _MeanVelocity(viscous_reference(scene), scene.channel.depth)


@dataclasses.dataclass(frozen=True)
class _MeanVelocity:
    """Adds ``mean_velocity`` = q/h to a flow that has ``velocity`` and ``discharge``."""

    flow: Any
    h: float

    def velocity(self, y: FloatArray) -> FloatArray:
        return np.asarray(self.flow.velocity(y), dtype=float)

    @property
    def discharge(self) -> float:
        return float(self.flow.discharge)

    @property
    def mean_velocity(self) -> float:
        return self.discharge / self.h


class SectionModel:
    """The in-process 2-D solver of the cross-section on a coarse mesh (module docstring)."""

    def __init__(self, scene: Scene, data: FitData, cells: int = SECTION_CELLS):
        if data.kind == "profile":
            raise ValueError(
                f"{data.source}: a velocity profile (y_m, u_m_s) for the cross-section "
                f"{scene.name}: allowed mean velocities or discharges against depth (depth_m "
                "with mean_velocity_m_s, discharge_m2_s or discharge_m3_s): in a section the "
                "velocity varies across the channel as well as with height, so one column of "
                "heights does not say where it was measured"
            )
        if not (isinstance(cells, int) and 2 <= cells <= 200):
            raise ValueError(
                f"--section-cells {cells}: allowed an integer in [2, 200] (cells across the "
                "half width and the depth of the forward model)"
            )
        self.scene = scene
        self.data = data
        self.cells = cells
        self.groups = _groups(data)
        self.description = (
            f"in-process P1 section solver (solvers/section.py), {cells} x {cells} cells "
            "refined twice"
        )
        self._meshes: dict[float, tuple[Any, Any]] = {}
        self._last: dict[tuple[float, float], FloatArray] = {}
        self.solves = 0
        self.cheap = False  #: one solve per condition: forward differences in the least squares

    def _coarse(self, sc: Scene) -> Scene:
        mesh = sc.mesh
        if sc.channel.shape == "surveyed" or mesh.cells_across is None:
            ch = dataclasses.replace(mesh, cells_depth=self.cells)
        else:
            ch = dataclasses.replace(mesh, cells_across=self.cells, cells_depth=self.cells)
        return dataclasses.replace(sc, mesh=ch)

    def _mesh(self, sc: Scene) -> tuple[Any, Any]:
        from fricoll.foam.section import plan_section, reference_mesh

        h = sc.channel.depth
        if h not in self._meshes:
            plan = plan_section(sc)
            self._meshes[h] = (plan, reference_mesh(sc, plan))
        return self._meshes[h]

    def _measure(self, sc: Scene) -> dict[str, float]:
        from fricoll.core.local_law import LocalLaw
        from fricoll.core.numerics import slip_velocity_floor
        from fricoll.core.reference import reference
        from fricoll.solvers.section import SceneLaw, scene_loading, solve_section

        sc = self._coarse(sc)
        plan, mesh = self._mesh(sc)
        ref = reference(sc)
        c = sc.channel
        smooth = c.sidewall == "smooth"
        key = (c.slope, c.depth)
        sol = solve_section(
            mesh,
            SceneLaw(LocalLaw.from_scene(sc, ref)),
            scene_loading(sc),
            sidewall=c.sidewall or "rough",
            initial=self._last.get(key),
            wall_friction=c.wall_friction if smooth else None,
            slip_regularization=slip_velocity_floor(sc, ref) if smooth else None,
        )
        self.solves += 1
        self._last[key] = sol.u
        q = plan.factor * sol.discharge
        return {
            "discharge_m3_s": q,
            "discharge_m2_s": q / plan.wetted.surface_width,
            "mean_velocity_m_s": q / plan.wetted.area,
        }

    def predict(self, values: dict[str, float]) -> FloatArray:
        sc = trial_scene(self.scene, values)
        out = np.empty(self.data.n)
        for slope, depth, rows in self.groups:
            out[rows] = self._measure(at_condition(sc, slope, depth))[self.data.column]
        return out

    def curve(
        self, values: dict[str, float], slope_deg: float, x: FloatArray, depth_m: float = 0.0
    ) -> FloatArray:
        sc = trial_scene(self.scene, values)
        col = self.data.column
        return np.array([self._measure(at_condition(sc, slope_deg, float(h)))[col] for h in x])


def forward_model(
    scene: Scene,
    data: FitData,
    section_cells: int = SECTION_CELLS,
    forward: str = "analytic",
) -> Forward:
    """The forward model for ``scene``'s geometry (checks the data's conditions first).

    ``forward`` (the infinitely wide channel): "analytic" (:class:`ColumnModel`) or "viscous"
    (:class:`ViscousColumnModel`); a cross-section always uses :class:`SectionModel`, which
    keeps the fluid's viscous stress as the OpenFOAM case does.
    """
    if forward not in FORWARD_MODELS:
        raise ValueError(f"--forward {forward!r}: allowed {', '.join(FORWARD_MODELS)}")
    check_conditions(scene, data)
    if scene.channel.is_section:
        if forward != "analytic":
            raise ValueError(
                f"--forward {forward}: allowed only for the infinitely wide channel; the "
                f"cross-section {scene.name} is fitted on the in-process section solver, which "
                "already keeps the fluid's viscous stress"
            )
        return SectionModel(scene, data, section_cells)
    if data.column == "discharge_m3_s":
        raise ValueError(f"{data.source}: discharge_m3_s needs a cross-section scene")
    return ViscousColumnModel(scene, data) if forward == "viscous" else ColumnModel(scene, data)
