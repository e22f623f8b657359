"""Free-surface scenarios with interFoam: the uniform channel with a real free surface.

The case (``foamcase/surge/uniform``, in the layout of interFoam's damBreak tutorial): a
periodic box, x down the slope (cyclic), y normal to the bed, the suspension (``alpha.suspension
= 1``, the mixture's density, the fluid's viscosity) ``[channel] depth`` deep under
``[scenario] air_height`` of air, released from rest. The granular stress is the coded source
of the steady cases, the same C++ and library, in its pressure mode: sigma' = alpha_f (rho'/rho)
max(p - p_surface, p_floor) from the solved pressure (docs/model.md section 13). Gravity in the
box is its bed-normal part; the suspension's weight down the slope is added by the coded source.

Time step: interFoam's Courant control (``max_courant``) and a diffusion limit of the lagged
granular viscosity, ``maxDeltaT = DIFFUSION_NUMBER dy^2 / nu_bed`` (nu_bed: the theory's bed
viscosity, the largest of the steady flow). The run ends at ``end_time`` (default
``SPINUP_TIMES`` h^2/nu_bed); the summary says how steady it got (the discharge's drift over the
last tenth of the run) and compares the final state with the analytic core.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import FricollError, SolverError
from fricoll.base.resources import foamcase_dir
from fricoll.core.numerics import shear_rate_floor, viscosity_cap
from fricoll.core.reference import Reference, reference
from fricoll.core.scene import Scene
from fricoll.foam.case import CodedSource, _num, case_values, coded_source, write_case
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import read_field, read_vector_field, time_dirs
from fricoll.foam.interfoam import (
    InterMonitor,
    bound_problems,
    common_summary,
    courant_limit,
    run_interfoam,
    run_summary,
)
from fricoll.foam.restart import Resume
from fricoll.foam.runner import finish_case

#: air above the suspension [kg/m^3, Pa s]; in a scene of scaled units (SedFoam's rho_p = 1)
#: the air's density is AIR_DENSITY_RATIO x the mixture's instead, so it stays 1000x lighter
AIR_DENSITY = 1.2
AIR_VISCOSITY = 1.8e-5
AIR_DENSITY_RATIO = 1e-3


def air_density(scene: Scene) -> float:
    """The density of the air layer [kg/m^3]: 1.2, or 1e-3 x the mixture's if that is less."""
    return min(AIR_DENSITY, AIR_DENSITY_RATIO * scene.material.mixture_density)


#: nu_bed dt/dy^2 of the time step: 80 ran stable in the prototype sweep, 150-250 did not
#: (a noisy limit cycle or a runaway: the viscosity is lagged by a step); docs/model.md §13
DIFFUSION_NUMBER = 40.0
#: default end time in h^2/nu_bed: the discharge was within 0.1 % of its steady value after
#: 23 (frictional-collisional) to 27 (mu(I)) of them
SPINUP_TIMES = 40.0
#: frames (write times) when [scenario] write_interval is not given
FRAMES = 40
#: the part of the run at its end over which steadiness is measured
STEADY_TAIL = 0.1
#: cells with y/h at most this count as interior (the surface is singular, as in the column)
INTERIOR_FRACTION = 0.9
#: a finished run is refused when its discharge changed by more than DRIFT_TOLERANCE over the
#: last STEADY_TAIL, or alpha left [0, 1] by more than ALPHA_TOLERANCE (fricoll.foam.interfoam;
#: the noisiest clean run of docs/stability.md drifted 1.3e-3 with alpha at 1.006; the shipped
#: runs 2e-5 to 5e-5)
DRIFT_TOLERANCE = 1e-2


@dataclass(frozen=True)
class UniformPlan:
    """The box, its mesh and the time control of a uniform scenario."""

    cells_x: int
    cells_y: int  #: over the whole box height
    cells_depth: int  #: over the suspension
    dy: float  #: cell height [m]
    box_length: float  #: along the slope and across [m] (one cell along the slope)
    box_height: float  #: suspension + air [m]
    end_time: float  #: [s]
    write_interval: float  #: [s]
    max_delta_t: float  #: the diffusion limit [s]
    delta_t: float  #: first time step [s]
    pressure_floor: float  #: [Pa]
    pressure_surface: float  #: the air column's weight at the surface [Pa]


def plan_uniform(scene: Scene, ref: Reference | None = None) -> UniformPlan:
    """The box of ``scene``'s uniform scenario (defaults from the module's constants)."""
    ref = ref or reference(scene)
    sc, ch = scene.scenario, scene.channel
    assert sc.kind == "uniform" and sc.cells_depth and sc.air_height is not None
    h = ch.depth
    dy = h / sc.cells_depth
    cells_air = max(2, round(sc.air_height / dy))
    height = h + cells_air * dy
    spin = h * h / ref.bed_viscosity
    end = sc.end_time if sc.end_time is not None else SPINUP_TIMES * spin
    dt_max = DIFFUSION_NUMBER * dy * dy / ref.bed_viscosity
    cos_t = math.cos(ch.theta)
    # no floor by default: up to 1 % of the bed stress moved the discharge by < 1.4e-5
    floor = sc.pressure_floor if sc.pressure_floor is not None else 0.0
    return UniformPlan(
        cells_x=1,
        cells_y=sc.cells_depth + cells_air,
        cells_depth=sc.cells_depth,
        dy=dy,
        box_length=h,  # one cell h long: square cells (dy x dy) blew up within 0.1 s
        box_height=height,
        end_time=end,
        write_interval=sc.write_interval if sc.write_interval is not None else end / FRAMES,
        max_delta_t=dt_max,
        delta_t=min(dt_max, 1e-3 * end),
        pressure_floor=floor,
        pressure_surface=air_density(scene) * ch.gravity * cos_t * (height - h),
    )


def uniform_values(scene: Scene, plan: UniformPlan, ref: Reference) -> dict[str, str]:
    """The scenario's entries of ``system/sceneValues`` beside the column's."""
    ch = scene.channel
    numbers = {
        "boxLength": plan.box_length,
        "boxHeight": plan.box_height,
        "boxOutside": 2 * plan.box_length + 1.0,
        "endTime": plan.end_time,
        "deltaT": plan.delta_t,
        "writeInterval": plan.write_interval,
        "maxCourant": courant_limit(scene),
        "maxDeltaT": plan.max_delta_t,
        "gravityNormal": -ch.gravity * math.cos(ch.theta),
        "airDensity": air_density(scene),
        "airKinematicViscosity": AIR_VISCOSITY / AIR_DENSITY,
        "pressureFloor": plan.pressure_floor,
        "pressureSurface": plan.pressure_surface,
        "bedArea": plan.box_length * plan.box_length,
    }
    out = {k: _num(k, v) for k, v in numbers.items()}
    out["cellsX"] = str(plan.cells_x)
    out["cellsY"] = str(plan.cells_y)
    return out


_GROUPS = (
    (
        "The periodic box [m]: x down the slope, y normal to the bed",
        ("boxLength", "boxHeight", "boxOutside", "cellsX", "cellsY"),
    ),
    (
        "Time control [s]: interFoam's Courant limits and the diffusion limit maxDeltaT",
        ("endTime", "deltaT", "writeInterval", "maxCourant", "maxDeltaT"),
    ),
    (
        "Gravity normal to the bed [m/s^2]; air [kg/m^3, m^2/s]",
        ("gravityNormal", "airDensity", "airKinematicViscosity"),
    ),
    (
        "Pressure-based granular stress [Pa]: floor of sigma', the pressure at the surface",
        ("pressureFloor", "pressureSurface"),
    ),
)


def write_uniform_case(
    scene: Scene,
    case: Path,
    plan: UniformPlan,
    code: CodedSource | None = None,
    ref: Reference | None = None,
) -> Path:
    """Write the uniform scenario of ``scene`` into ``case``."""
    ref = ref or reference(scene)
    values = case_values(scene, ref)
    extra = uniform_values(scene, plan, ref)
    values.update(extra)
    groups = [(t, tuple(k for k in keys if k in extra)) for t, keys in _GROUPS]
    write_case(
        scene,
        case,
        code,
        ref,
        values=values,
        extra_groups=groups,
        kind="uniform",
        template=foamcase_dir() / "surge" / "uniform",
    )
    return case


@dataclass
class SurgeRun:
    """A finished scenario run: its case, its summary numbers, its profile and history."""

    case: Path
    summary: dict[str, Any]
    profile: dict[str, np.ndarray]
    history: dict[str, np.ndarray]
    frames: list[tuple[float, np.ndarray, np.ndarray]]  #: (t, u of the column, alpha)
    plan: UniformPlan


def run_uniform(
    scene: Scene,
    case: Path,
    env: FoamEnvironment,
    progress: bool = False,
    timeout_s: float | None = None,
    notify: Callable[[str], None] | None = None,
    collect: Callable[[Path], Path] | None = None,
    on_solve: Callable[[], None] | None = None,
    resume: Resume | None = None,
) -> SurgeRun:
    """Write, run and evaluate the uniform scenario of ``scene``; SolverError keeps the case."""
    timings: dict[str, float] = {}
    ref = reference(scene)
    plan = plan_uniform(scene, ref)
    code = coded_source()
    t = time.perf_counter()
    write_uniform_case(scene, case, plan, code, ref)
    timings["write_case_s"] = time.perf_counter() - t
    monitor = InterMonitor(
        plan.end_time,
        ref.discharge,
        courant_limit=courant_limit(scene),
    )
    solve, compiled = run_interfoam(
        env,
        case,
        code,
        # the library is compiled by one simpleFoam iteration of the scene's steady column
        lambda tmp: write_case(scene, tmp / "column", code, ref),
        monitor,
        scene.name,
        timings,
        progress=progress,
        timeout_s=timeout_s,
        notify=notify,
        on_solve=on_solve,
        resume=resume,
    )
    check_settled(monitor, solve, case)
    local, _ = finish_case(env, case, False, collect, timings)
    t = time.perf_counter()
    summary, profile, frames = evaluate_uniform(scene, local, plan, ref, monitor)
    timings["read_results_s"] = time.perf_counter() - t
    summary.update(run_summary(compiled, env, timings))
    history = {
        "t_s": np.asarray(monitor.times),
        "discharge_m2_s": np.asarray(monitor.discharges),
        "volume_m3": np.asarray(monitor.volumes),
    }
    return SurgeRun(local, summary, profile, history, frames, plan)


def tail_drift(times: list[float], discharges: list[float]) -> float:
    """Relative change of the discharge over the last STEADY_TAIL of the run [-]."""
    i = int(np.searchsorted(times, times[-1] * (1 - STEADY_TAIL)))
    q_tail = discharges[min(i, len(discharges) - 1)]
    return (discharges[-1] - q_tail) / discharges[-1] if discharges[-1] else math.inf


def check_settled(monitor: InterMonitor, solve: Any, case: Path) -> None:
    """Raise SolverError (the case kept) for a run that reached its end time but ran away:
    the volume fraction out of its bounds, the Courant number above 1 (interFoam's own
    control lost), or a discharge still drifting (docs/stability.md: runaways at too large a
    time step 'completed' with alpha at 2-3 and the discharge off by 100-200 %)."""
    problems = bound_problems(monitor)
    drift = tail_drift(monitor.times, monitor.discharges)
    if not abs(drift) <= DRIFT_TOLERANCE:
        problems.append(
            f"the discharge still changes by {drift:.3g} over the last tenth of the run "
            f"(allowed {DRIFT_TOLERANCE:g}; a longer [scenario] end_time may settle it)"
        )
    if problems:
        raise SolverError(
            "diverged or not settled: " + "; ".join(problems),
            solve.command,
            case,
            solve.log,
            solve.tail,
        )


def _column(case: Path, time_dir: Path, plan: UniformPlan) -> tuple[np.ndarray, np.ndarray]:
    """(u, alpha) of the box at one time, x-averaged, one value per cell row from the bed."""
    u = read_vector_field(time_dir / "U")[:, 0]
    a = read_field(time_dir / "alpha.suspension")
    n = plan.cells_x * plan.cells_y
    if u.size != n or a.size != n:
        raise FricollError(f"{time_dir}: {u.size} and {a.size} cell values for {n} cells")
    shape = (plan.cells_y, plan.cells_x)  # blockMesh order: x fastest, then y
    return u.reshape(shape).mean(axis=1), a.reshape(shape).mean(axis=1)


def evaluate_uniform(
    scene: Scene, case: Path, plan: UniformPlan, ref: Reference, monitor: InterMonitor
) -> tuple[dict[str, Any], dict[str, np.ndarray], list[tuple[float, np.ndarray, np.ndarray]]]:
    """The final state against the analytic core, conservation, and the frames."""
    h = scene.channel.depth
    times = time_dirs(case)
    u, alpha = _column(case, times[-1][1], plan)
    faces = plan.dy * np.arange(plan.cells_y + 1)
    nd = plan.cells_depth
    y_low, y_high = faces[:nd], faces[1 : nd + 1]
    yc = 0.5 * (y_low + y_high)
    u_th = ref.cell_means(faces[: nd + 1])
    us = u[:nd]
    rel = (us - u_th) / u_th
    interior = yc / h <= INTERIOR_FRACTION
    q_fields = float(np.sum(alpha * u) * plan.dy)
    q_log = monitor.discharges[-1]
    surface = float(np.sum(alpha) * plan.dy)
    summary: dict[str, Any] = {
        **common_summary(scene, "uniform", monitor, plan.cells_x * plan.cells_y),
        "cells_depth": plan.cells_depth,
        "discharge_foam_m2_s": q_log,
        "discharge_fields_m2_s": q_fields,
        "discharge_theory_m2_s": ref.discharge,
        "discharge_rel_error": (q_log - ref.discharge) / ref.discharge,
        "discharge_drift_last_tenth": tail_drift(monitor.times, monitor.discharges),
        "profile_max_rel_error_interior": float(np.max(np.abs(rel[interior]))),
        "profile_max_rel_error_all": float(np.max(np.abs(rel))),
        "surface_velocity_foam_m_s": float(us[-1]),
        "surface_height_m": surface,
        "surface_height_rel_error": (surface - h) / h,
        "end_time_s": plan.end_time,
        "max_delta_t_s": plan.max_delta_t,
        "spinup_time_scale_s": h * h / ref.bed_viscosity,
        "diffusion_number": DIFFUSION_NUMBER,
        "viscosity_cap_m2_s": viscosity_cap(scene, ref),
        "shear_rate_floor_1_s": shear_rate_floor(scene, ref),
        "pressure_floor_Pa": plan.pressure_floor,
        "pressure_surface_Pa": plan.pressure_surface,
    }
    profile = {
        "y_m": yc,
        "u_foam_m_s": us,
        "u_theory_m_s": u_th,
        "u_theory_point_m_s": ref.velocity(yc),
        "rel_error": rel,
        "y_low_m": y_low,
        "y_high_m": y_high,
    }
    frames = []
    for t, d in times:
        try:
            uu, aa = _column(case, d, plan)
        except (FricollError, OSError, ValueError):  # 0/: U uniform (0 0 0), at rest
            if t != 0.0:
                raise
            uu = np.zeros(plan.cells_y)
            aa = (faces[:-1] + 0.5 * plan.dy < h).astype(float)
        frames.append((t, uu, aa))
    return summary, profile, frames


def history_csv(history: dict[str, np.ndarray]) -> bytes:
    """``history.csv``: t_s, discharge_m2_s, volume_m3, one row per time step."""
    import io

    buf = io.StringIO()
    cols = ("t_s", "discharge_m2_s", "volume_m3")
    data = np.column_stack([history[c] for c in cols])
    np.savetxt(buf, data, delimiter=",", header=",".join(cols), comments="", fmt="%.12g")
    return buf.getvalue().encode()


def deposit_csv(run: SurgeRun) -> bytes:
    """``deposit.csv``: x_m, thickness_m of the final layer (alpha integrated over y); the
    periodic box has one column of cells, so one row."""
    _, _, alpha = run.frames[-1]
    thickness = float(np.sum(alpha) * run.plan.dy)
    x = 0.5 * run.plan.box_length
    return f"x_m,thickness_m\n{x:.12g},{thickness:.12g}\n".encode()
