"""Free-surface scenarios with interFoam: the 2-D granular column collapse.

The case (``foamcase/surge/collapse``, in the layout of interFoam's damBreak tutorial): x along
a horizontal rough bed (noSlip) from a frictionless back wall (a symmetry plane), y up; the
column ``0 <= x <= L0``, ``0 <= y <= H0`` (``[scenario] column_length``, ``[channel] depth``)
is released at t = 0 under air and spreads. The granular stress is the coded source of every
fricoll case in its pressure mode (docs/model.md section 13): sigma' from the solved pressure,
bounded by the weight of the grains above (``column_bound``), the air's hydrostatic pressure
taken off; the air the flow closes over percolates up through the grains at Darcy's flux
(``[scenario] percolation_velocity``, :mod:`fricoll.core.percolation`).

Scales: the free-fall time ``sqrt(H0/g)`` (the flow stops after about 3 of them, Lajeunesse,
Monnier & Homsy 2005), the viscosity ``sqrt(g H0^3)`` (the cap is ``[solver] viscosity_cap`` of
them, Lagree, Staron & Popinet 2011 used 100) and the shear rate ``sqrt(g/H0)`` (the floor is
``[solver] regularization`` of it). Compared with the laws of Lajeunesse et al. (2005):
runout dL/L0 = 1.2 a (a <= 2.3) or 1.9 a^(2/3), final height H_f/L0 = a (a <= 0.7) or a^(1/3).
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
from fricoll.core.scene import Scene
from fricoll.foam.case import CodedSource, _num, coded_source, granular_numbers, write_case
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import read_field, time_dirs
from fricoll.foam.interfoam import (
    CLOSURE_WORDS,
    SIDEWALL_GROUP,
    InterMonitor,
    check_bounded,
    common_summary,
    courant_limit,
    decompose_dict,
    donor_column,
    run_interfoam,
    run_summary,
    sidewall_numbers,
)
from fricoll.foam.restart import Resume
from fricoll.foam.runner import finish_case, run_app
from fricoll.foam.surge import AIR_DENSITY, AIR_VISCOSITY

#: default end time in free-fall times sqrt(H0/g): without the air pockets the glass beads'
#: fronts came to rest within 5 to 9.3 of them (mu(I), a = 0.5 to 7; up to 10 with the
#: frictional-collisional closure; at 6 the fronts of a = 0.5 and 3 still moved:
#: docs/model.md section 13)
END_TIMES = 10.0
#: frames (write times) when [scenario] write_interval is not given
FRAMES = 60
#: the largest time step in free-fall times (interFoam's Courant control acts below it)
MAX_DELTA_T_TIMES = 0.01
#: the first time step, x maxDeltaT: a first step of maxDeltaT reached a Courant number of
#: 1.14 from the column's start-up (interFoam then grows the step by 20 % at most per step)
FIRST_STEP = 0.01
#: the air's kinematic viscosity, x the real air's (1.5e-2 m^2/s, as the flume's): it damps
#: interFoam's spurious air currents at the sloping diffuse interface, which otherwise drag the
#: surface of the deposit. x 1e4 (before the air's percolation) also slowed the collapse: with
#: the percolation it held the glass beads' fronts at 0.88, 0.75, 0.84 x the law (a = 0.5, 3, 7)
#: against 1.00, 0.83, 0.96 with x 100; but x 100 let Lagree's heap (a = 0.5) lose 1.2e-5 of its
#: grains in a burst of the air currents after it had stopped; x 1000: -3e-10, and the glass
#: beads' a = 3 at 0.81 (docs/model.md section 13)
AIR_VISCOSITY_FACTOR = 1.0e3
#: the face weight min(1, alpha_f/s) of the granular stress: the diffuse surface keeps its
#: friction from alpha = 0.2 up
FRACTION_SATURATION = 0.2
#: interFoam's pressure correctors: MIN_CORRECTORS per DIFFUSION_PER_CORRECTORS of the capped
#: viscosity's diffusion number nu_max maxDeltaT/dx^2 (rounded up). The heap at rest carries
#: the cap, and the correctors must carry its stress to the pressure within each step: 2 let
#: the pressure in the near-rigid heap burst every ~0.07 s; at the defaults (nu_max 100
#: sqrt(g H0^3), maxDeltaT 0.01 sqrt(H0/g)) the number is (H0/dx)^2, and the glass beads'
#: a = 0.5 on 20 cells across H0 gave the same fronts to 0.4 % with 4, 8, 16 and 32
#: correctors, but on 40 cells across their fronts at one grain came 0.67 L0 out with 8 and
#: 0.56 with 16 (on 30 cells across: 0.60 with 6, 0.58 with 12; docs/benchmarks.md)
MIN_CORRECTORS = 4
DIFFUSION_PER_CORRECTORS = 400.0
#: the shear rate of the viscosity from the cell gradient (two cells wide)
SHEAR_RATE_STENCIL = "cell"
#: the explicit transpose part of the stress, div(rho nu (grad U)^T) (the full 2 rho nu D; it
#: is zero where nu is uniform): kept, it made no difference to the bursts, which were the
#: pressure correctors' (MIN_CORRECTORS)
TRANSPOSE_TERM = True
#: a column of cells belongs to the deposit when it holds this much suspension [cells]
FRONT_CELLS = 0.5
#: the blow-up guard on int alpha u dA, x L0 H0 sqrt(g H0)
BLOW_UP_FACTOR = 10.0
#: |volume change| above this is a run-away, unless grains reached the end of the bed (the
#: frictional-collisional collapse lost 1.4e-2 while its grains flew at 20 m/s; the tallest
#: mu(I) column 5.4e-4: docs/model.md section 13)
MASS_TOLERANCE = 1e-3
#: the band around the laws of Lajeunesse et al. (2005) a run is said to agree within [-]
LAW_BAND = 0.25
#: the part of the run at its end over which the front's speed is measured
STOP_TAIL = 0.1


@dataclass(frozen=True)
class CollapsePlan:
    """The domain, its mesh and the time control of a collapse."""

    cell: float  #: side of the square cells [m]
    cells_x: int
    cells_y: int
    length: float  #: the bed, from the back wall [m]
    height: float  #: bed to the top of the air [m]
    column_length: float  #: L0 [m]
    column_height: float  #: H0 [m]
    end_time: float  #: [s]
    write_interval: float  #: [s]
    max_delta_t: float  #: [s]
    delta_t: float  #: first time step [s]
    viscosity_cap: float  #: [m^2/s]
    shear_rate_floor: float  #: [1/s]
    column_bound: float  #: beta [-]
    pressure_floor: float  #: [Pa]
    correctors: int  #: interFoam's nCorrectors
    width: float | None = None  #: between the channel's sidewalls, None: infinitely wide [m]
    wall_friction: float = 0.0  #: the sidewalls' Coulomb coefficient mu_w [-]
    percolation_velocity: float = 0.0  #: the air's Darcy flux up through the grains [m/s]

    @property
    def aspect_ratio(self) -> float:
        return self.column_height / self.column_length

    @property
    def free_fall_time(self) -> float:
        """sqrt(H0/g) [s]."""
        return math.sqrt(self.column_height / self.gravity)

    gravity: float = 9.81  #: [m/s^2]


def pressure_correctors(diffusion_number: float) -> int:
    """interFoam's nCorrectors for the capped viscosity's diffusion number nu_max dt/dx^2."""
    return MIN_CORRECTORS * max(1, math.ceil(diffusion_number / DIFFUSION_PER_CORRECTORS - 1e-9))


def plan_collapse(scene: Scene) -> CollapsePlan:
    """The domain of ``scene``'s collapse (defaults from the loader and the module)."""
    sc, ch = scene.scenario, scene.channel
    assert sc.kind == "collapse" and sc.column_length and sc.cell_size
    assert sc.domain_length and sc.domain_height and sc.column_bound is not None
    g, h0, l0 = ch.gravity, ch.depth, sc.column_length
    cell = sc.cell_size
    nx = max(4, round(sc.domain_length / cell))
    ny = max(4, round(sc.domain_height / cell))
    tff = math.sqrt(h0 / g)
    end = sc.end_time if sc.end_time is not None else END_TIMES * tff
    dt_max = MAX_DELTA_T_TIMES * tff
    cap = scene.solver.viscosity_cap * math.sqrt(g * h0**3)
    return CollapsePlan(
        cell=cell,
        cells_x=nx,
        cells_y=ny,
        length=nx * cell,
        height=ny * cell,
        column_length=l0,
        column_height=h0,
        end_time=end,
        write_interval=sc.write_interval if sc.write_interval is not None else end / FRAMES,
        max_delta_t=dt_max,
        delta_t=FIRST_STEP * dt_max,  # the start-up (p_rgh = 0 at rest) is violent
        viscosity_cap=cap,
        shear_rate_floor=scene.solver.regularization * math.sqrt(g / h0),
        column_bound=sc.column_bound,
        pressure_floor=sc.pressure_floor if sc.pressure_floor is not None else 0.0,
        correctors=pressure_correctors(cap * dt_max / cell**2),
        gravity=g,
        width=ch.width,
        wall_friction=ch.wall_friction or 0.0,
        percolation_velocity=sc.percolation_velocity or 0.0,
    )


_GROUPS = (
    (
        "Fluid (the air between the grains) and mixture [kg/m^3, m^2/s]",
        ("mixtureDensity", "fluidKinematicViscosity"),
    ),
    (
        "Granular stress (read by the coded source; see granularStressCode)",
        (
            "closure", "buoyantDensity", "particleDensity", "particleDiameter", "gravity",
            "slope", "frictionCoefficient", "collisionalCoefficient", "muS", "mu2", "I0",
            "closureViscosity", "yieldStress", "shearRateFloor", "viscosityCap",
        ),
    ),
    (
        "The 2-D domain [m]: x along the bed from the back wall, y up; the column",
        (
            "domainLength", "domainHeight", "cellSize", "cellsX", "cellsY", "columnLength",
            "columnHeight", "boxOutside", "bedArea",
        ),
    ),
    (
        "Time control [s]: interFoam's Courant limits and maxDeltaT",
        ("endTime", "deltaT", "writeInterval", "maxCourant", "maxDeltaT"),
    ),
    (
        "Gravity [m/s^2]; air [kg/m^3, m^2/s]",
        ("gravityNormal", "airDensity", "airKinematicViscosity"),
    ),
    (
        "Pressure-based granular stress: sigma' floor [Pa], column bound beta [-], the still "
        "air's weight [Pa/m], face weight saturation [-], shear-rate stencil",
        (
            "pressureFloor", "columnBound", "airWeight", "fractionSaturation",
            "shearRateStencil", "transposeTerm", "nCorrectors", "percolationVelocity",
        ),
    ),
    SIDEWALL_GROUP,
)  # fmt: skip


def collapse_values(scene: Scene, plan: CollapsePlan) -> dict[str, str]:
    """Every entry of the collapse's ``system/sceneValues``: OpenFOAM name -> text."""
    ch, mod = scene.channel, scene.model
    air_nu = AIR_VISCOSITY_FACTOR * AIR_VISCOSITY / AIR_DENSITY
    numbers = {
        **granular_numbers(scene, 0.0, plan.shear_rate_floor, plan.viscosity_cap),
        "domainLength": plan.length,
        "domainHeight": plan.height,
        "cellSize": plan.cell,
        "columnLength": plan.column_length,
        "columnHeight": plan.column_height,
        "boxOutside": 10 * (plan.length + plan.height),
        "bedArea": plan.cell,  # the 2-D mesh's depth: the report is per unit width
        "endTime": plan.end_time,
        "deltaT": plan.delta_t,
        "writeInterval": plan.write_interval,
        "maxCourant": courant_limit(scene),
        "maxDeltaT": plan.max_delta_t,
        "gravityNormal": -ch.gravity,
        "airDensity": AIR_DENSITY,
        "airKinematicViscosity": air_nu,
        "pressureFloor": plan.pressure_floor,
        "columnBound": plan.column_bound,
        "airWeight": AIR_DENSITY * ch.gravity,
        "fractionSaturation": FRACTION_SATURATION,
        "percolationVelocity": plan.percolation_velocity,
        **sidewall_numbers(plan.width, plan.wall_friction, ch.gravity, plan.column_height),
    }
    out = {k: _num(k, v) for k, v in numbers.items()}
    out["cellsX"] = str(plan.cells_x)
    out["cellsY"] = str(plan.cells_y)
    out["closure"] = CLOSURE_WORDS[mod.closure]
    out["shearRateStencil"] = SHEAR_RATE_STENCIL
    out["transposeTerm"] = "yes" if TRANSPOSE_TERM else "no"
    out["nCorrectors"] = str(plan.correctors)
    return out


def write_collapse_case(
    scene: Scene,
    case: Path,
    plan: CollapsePlan,
    code: CodedSource | None = None,
    parallel: int = 1,
) -> Path:
    """Write the collapse of ``scene`` into ``case`` (a decomposeParDict for ``parallel``)."""
    write_case(
        scene,
        case,
        code,
        values=collapse_values(scene, plan),
        kind="collapse",
        template=foamcase_dir() / "surge" / "collapse",
        base_groups=_GROUPS,
    )
    if parallel > 1:
        (case / "system" / "decomposeParDict").write_text(decompose_dict(parallel))
    return case


def lajeunesse_runout(a: float) -> float:
    """dL/L0 of Lajeunesse, Monnier & Homsy (2005): 1.2 a for a <= 2.3, 1.9 a^(2/3) above."""
    return 1.2 * a if a <= 2.3 else 1.9 * a ** (2.0 / 3.0)


def lajeunesse_height(a: float) -> float:
    """H_f/L0 of Lajeunesse et al. (2005): a for a <= 0.7, a^(1/3) above."""
    return a if a <= 0.7 else a ** (1.0 / 3.0)


@dataclass
class CollapseRun:
    """A finished collapse: its case, summary, front history, deposit and frames."""

    case: Path
    summary: dict[str, Any]
    front: dict[str, np.ndarray]
    deposit: dict[str, np.ndarray]
    frames: list[tuple[float, np.ndarray]]  #: (t, alpha as cells_y x cells_x)
    plan: CollapsePlan
    history: dict[str, np.ndarray]


def _alpha(time_dir: Path, plan: CollapsePlan) -> np.ndarray:
    a = read_field(time_dir / "alpha.suspension")
    if a.size != plan.cells_x * plan.cells_y:
        raise FricollError(f"{time_dir}: {a.size} cell values for {plan.cells_x * plan.cells_y}")
    return a.reshape(plan.cells_y, plan.cells_x)  # blockMesh order: x fastest, then y


def thickness(alpha: np.ndarray, plan: CollapsePlan) -> np.ndarray:
    """The deposit's thickness in each column of cells, integral of alpha over y [m]."""
    return np.clip(alpha, 0.0, 1.0).sum(axis=0) * plan.cell


def front_position(alpha: np.ndarray, plan: CollapsePlan) -> float:
    """x of the front [m]: the far edge of the last column holding FRONT_CELLS cells of
    suspension (a thinner film is below the mesh's resolution)."""
    th = thickness(alpha, plan)
    cols = np.nonzero(th >= FRONT_CELLS * plan.cell)[0]
    return float((cols.max() + 1) * plan.cell) if cols.size else 0.0


def level_front(x: np.ndarray, th: np.ndarray, level: float) -> float | None:
    """x [m] where the deposit's thickness ``th`` [m] (at column centres ``x``) last falls
    below ``level`` [m], linear between the two columns that straddle it; None when no column
    reaches it (docs/benchmarks.md: the front at 1 to 10 grains)."""
    at = np.nonzero(th >= level)[0]
    if not at.size:
        return None
    i = int(at.max())
    if i + 1 >= len(x):
        return float(x[i])
    return float(x[i] + (th[i] - level) / (th[i] - th[i + 1]) * (x[i + 1] - x[i]))


def volume_front(x: np.ndarray, th: np.ndarray, fraction: float) -> float:
    """x [m] behind which ``fraction`` of the deposit's volume lies, each column's volume
    spread evenly over its width (an integral measure: no thickness threshold)."""
    dx = x[1] - x[0]
    edges = np.concatenate(([x[0] - 0.5 * dx], x + 0.5 * dx))
    cum = np.concatenate(([0.0], np.cumsum(th))) / th.sum()
    return float(np.interp(fraction, cum, edges))


def trapped_air(alpha: np.ndarray, plan: CollapsePlan) -> float:
    """The air under the deposit's surface [m^2 of the 2-D mesh]: in each column of cells,
    the air fraction 1 - alpha summed over the cells below its highest cell with alpha >= 0.5
    (pockets the flow closed over: VOF keeps them unless ``[scenario] percolation_velocity``
    lets the air out through the grains, as real dry grains do)."""
    a = np.clip(alpha, 0.0, 1.0)
    full = a >= 0.5
    rows = np.arange(a.shape[0])[:, None]
    top = np.where(full.any(axis=0), a.shape[0] - 1 - np.argmax(full[::-1], axis=0), -1)
    below = rows < top[None, :]
    return float(((1.0 - a) * below).sum() * plan.cell**2)


def _initial_alpha(plan: CollapsePlan) -> np.ndarray:
    x = (np.arange(plan.cells_x) + 0.5) * plan.cell
    y = (np.arange(plan.cells_y) + 0.5) * plan.cell
    return ((y[:, None] <= plan.column_height) & (x[None, :] <= plan.column_length)).astype(float)


def evaluate_collapse(
    scene: Scene, case: Path, plan: CollapsePlan, monitor: InterMonitor
) -> tuple[dict[str, Any], dict[str, np.ndarray], dict[str, np.ndarray], list[Any]]:
    """The summary, the front's history, the final deposit and the frames of a finished run."""
    frames: list[tuple[float, np.ndarray]] = []
    for t, d in time_dirs(case):
        try:
            frames.append((t, _alpha(d, plan)))
        except (FricollError, OSError, ValueError):  # 0/: alpha set by setFields, uniform file
            if t != 0.0:
                raise
            frames.append((t, _initial_alpha(plan)))
    times = np.asarray([t for t, _ in frames])
    x_front = np.asarray([front_position(a, plan) for _, a in frames])
    final = frames[-1][1]
    th = thickness(final, plan)
    x = (np.arange(plan.cells_x) + 0.5) * plan.cell
    l0, h0, a = plan.column_length, plan.column_height, plan.aspect_ratio
    runout = float(x_front[-1] - l0)
    height = float(th.max())
    i_tail = int(np.searchsorted(times, times[-1] * (1 - STOP_TAIL)))
    i_tail = min(i_tail, len(times) - 2) if len(times) > 1 else 0
    dt_tail = times[-1] - times[i_tail]
    front_speed = float((x_front[-1] - x_front[i_tail]) / dt_tail) if dt_tail > 0 else 0.0
    law_runout, law_height = lajeunesse_runout(a), lajeunesse_height(a)
    # the time the front came within one cell of its final position
    settled = np.nonzero(np.abs(x_front - x_front[-1]) > plan.cell)[0]
    t_stop = float(times[settled[-1] + 1]) if settled.size and settled[-1] + 1 < len(times) else 0.0
    summary: dict[str, Any] = {
        **common_summary(scene, "collapse", monitor, plan.cells_x * plan.cells_y),
        "cell_size_m": plan.cell,
        "initial_length_m": l0,
        "initial_height_m": h0,
        "aspect_ratio": a,
        "runout_m": runout,
        "final_length_m": float(x_front[-1]),
        "final_height_m": height,
        "runout_rel": runout / l0,
        "final_height_rel": height / l0,
        "trapped_air_rel": trapped_air(final, plan) / (l0 * h0),
        "runout_law_rel": law_runout,
        "final_height_law_rel": law_height,
        "runout_over_law": runout / l0 / law_runout,
        "final_height_over_law": height / l0 / law_height,
        "law_band": LAW_BAND,
        "within_law_band": bool(
            abs(runout / l0 / law_runout - 1) <= LAW_BAND
            and abs(height / l0 / law_height - 1) <= LAW_BAND
        ),
        "reached_domain_end": bool(x_front.max() >= plan.length - plan.cell),
        "front_speed_final_m_s": front_speed,
        "front_settled_time_s": t_stop,
        "free_fall_time_s": plan.free_fall_time,
        "end_time_s": plan.end_time,
        "max_delta_t_s": plan.max_delta_t,
        "viscosity_cap_m2_s": plan.viscosity_cap,
        "shear_rate_floor_1_s": plan.shear_rate_floor,
        "column_bound": plan.column_bound,
        "percolation_velocity_m_s": plan.percolation_velocity,
        "pressure_floor_Pa": plan.pressure_floor,
        "pressure_correctors": plan.correctors,
        "channel_width_m": plan.width,
        "wall_friction": plan.wall_friction if plan.width is not None else None,
    }
    front = {"t_s": times, "x_front_m": x_front}
    deposit = {"x_m": x, "thickness_m": th}
    return summary, front, deposit, frames


def run_collapse(
    scene: Scene,
    case: Path,
    env: FoamEnvironment,
    progress: bool = False,
    timeout_s: float | None = None,
    notify: Callable[[str], None] | None = None,
    collect: Callable[[Path], Path] | None = None,
    on_solve: Callable[[], None] | None = None,
    parallel: int = 1,
    resume: Resume | None = None,
) -> CollapseRun:
    """Write, run and evaluate the collapse of ``scene`` (on ``parallel`` processes: strips
    along the bed); SolverError keeps the case."""
    timings: dict[str, float] = {}
    plan = plan_collapse(scene)
    if parallel > plan.cells_x // 4:
        raise ValueError(
            f"parallel = {parallel}: allowed at most {plan.cells_x // 4} for this collapse "
            f"(strips along the bed of at least 4 of its {plan.cells_x} columns of cells)"
        )
    code = coded_source()
    t = time.perf_counter()
    write_collapse_case(scene, case, plan, code, parallel)
    timings["write_case_s"] = time.perf_counter() - t
    # the blow-up guard: the grains' momentum per unit width (density aside), int alpha u dA,
    # above BLOW_UP_FACTOR x L0 H0 sqrt(g H0) (free fall from H0 gives at most sqrt(2))
    g, l0, h0 = scene.channel.gravity, plan.column_length, plan.column_height
    scale = l0 * h0 * math.sqrt(g * h0)
    monitor = InterMonitor(
        plan.end_time,
        scale,
        blow_up_factor=BLOW_UP_FACTOR,
        scale_name="the column's L0 H0 sqrt(g H0) =",
        courant_limit=courant_limit(scene),
    )
    solve, compiled = run_interfoam(
        env,
        case,
        code,
        donor_column(code),
        monitor,
        scene.name,
        timings,
        progress=progress,
        timeout_s=timeout_s,
        notify=notify,
        on_solve=on_solve,
        resume=resume,
        parallel=parallel,
    )
    check_bounded(monitor, solve, case)
    if parallel > 1:  # every written time: front.csv and the animation read them all
        timings["reconstructPar_s"] = run_app(env, "reconstructPar", case).wall_time_s
    local, _ = finish_case(env, case, False, collect, timings)
    t = time.perf_counter()
    summary, front, deposit, frames = evaluate_collapse(scene, local, plan, monitor)
    timings["read_results_s"] = time.perf_counter() - t
    lost = summary["mass_rel_error"]
    if abs(lost) > MASS_TOLERANCE and not summary["reached_domain_end"]:
        raise SolverError(
            f"ran away: the grains' volume changed by {lost:.3g} (allowed {MASS_TOLERANCE:g} "
            "while no grains reach the end of the bed)",
            solve.command,
            local,
            solve.log,
            solve.tail,
        )
    summary.update(run_summary(compiled, env, timings, parallel=parallel))
    history = {"t_s": np.asarray(monitor.times), "volume_m3": np.asarray(monitor.volumes)}
    return CollapseRun(local, summary, front, deposit, frames, plan, history)
