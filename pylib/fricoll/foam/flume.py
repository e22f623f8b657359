"""Free-surface scenarios with interFoam: a debris-flow surge down a flume (the USGS flume).

The case (``foamcase/surge/flume``): a long-section unrolled along the bed (a bed-fitted frame,
as the depth-averaged debris-flow models use; the bend's curvature is left out): x along the
bed from the gate (the origin), y normal to it, one cell across. The bed runs from the head
box's back wall, ``release_length`` behind the gate, down ``[channel] slope`` to the start of
the bend, R tan(dtheta/2) before the slope break ``channel_length`` from the gate; over the
bend's arc R dtheta the slope falls linearly to ``pad_slope``, and the pad ends ``pad_length``
beyond the break at an open outlet. interFoam's gravity is the normal component g cos(theta)
of the flume's slope; the coded source adds the rest of the suspension's weight, alpha rho g
(sin theta(x), cos theta_1 - cos theta(x)). A wedge of suspension, thick ``[channel] depth`` h_g
at the gate and thinning to nothing at the back wall, is released at t = 0 (the gate removed).

The granular stress is the coded source of every fricoll case in its pressure mode (docs/model.md
section 13) with the sidewalls' Coulomb friction width-averaged: -(2 mu_w sigma'/W) u/|u|
([channel] wall_friction, width). Gauges (``gauges``, m along the bed from the gate) are
probes of alpha at the centres of the cells of the column that holds them, every time step;
the flow depth is the layer on the bed (rows from the bed up to the first with alpha below
1/2), so that a dilute cloud over the flow is not counted. The suspension's flux out of the
open outlet and top is recorded too, so that its volume is checked with what left. The air VOF
leaves in the bed cells where the front overruns the bed drains down through the suspension
above it (``percolation_velocity``, the collapse's percolation), so that the surge does not
slide on it and the gauges see its body.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.base.errors import FricollError, SolverError
from fricoll.base.resources import foamcase_dir
from fricoll.core import theory as th
from fricoll.core.scenario_scene import FLUME_CELL_HEIGHT
from fricoll.core.scene import Scene
from fricoll.foam.case import (
    CodedSource,
    _num,
    coded_source,
    foam_header,
    granular_numbers,
    write_case,
)
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import function_object_rows, read_field, time_dirs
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

#: default end time, x the frictionless sliding time to the slope break sqrt(2 L/(g sin theta))
END_TIMES = 3.0
#: frames (write times) when [scenario] write_interval is not given
FRAMES = 60
#: the largest time step [s] (interFoam's Courant control acts below it) and the first one
MAX_DELTA_T = 0.01
FIRST_STEP = 1e-4
#: the air's kinematic viscosity, x the real air's (docs/model.md section 14): x 1e4 (the
#: collapse's until 2026-12-17) dragged the air along so strongly that thin sheets of grains
#: rode on it at 18-23 m/s; x 100 and x 1 let interFoam's parasitic air currents reach 50-130
#: m/s within 5 s and cut the time step to 1e-4 s; x 1e3 is the compromise measured in the
#: calibration
AIR_VISCOSITY_FACTOR = 1.0e3
#: the face weight min(1, alpha_f/s) of the granular stress (as the collapse)
FRACTION_SATURATION = 0.2
#: interFoam's pressure correctors (``pressure_correctors``): CORRECTORS for each
#: STEP_PER_CORRECTORS [s] of the expected time step on bed cells FLUME_CELL_HEIGHT h_g high
#: (the loader's default cell_height), the step scaled by the square of the bed cells'
#: refinement; the step expected is interFoam's Courant limit max_courant cell_size /
#: COURANT_SPEED, at most MAX_DELTA_T. Measured in the flume's stress sweep (docs/stability.md;
#: before the air film's drain): the front speed with 4, 8, 16, 32 correctors came to 10.70,
#: 10.27, 10.09, 10.05 m/s on cells 0.52 m long (a mean step of 6.8 ms), 11.28, 10.75, 10.36,
#: 10.29 on 1.04 m (9.4 ms) and 10.21, 10.16, 10.13 (4 to 16) on 0.26 m (3.7 ms); the rule
#: gives those meshes 16, 24 (10.39 m/s) and 8:
#: within 0.4, 1 and 0.3 % of the most correctors run
CORRECTORS = 4
STEP_PER_CORRECTORS = 1.8e-3
#: the speed [m/s] that sets the flume's Courant number: not the surge's (10 m/s) but the air
#: it drags over the pad and the spray; the sweep's mean steps at max_courant 0.5 were 3.7 ms
#: on cells 0.26 m long and 6.8 ms on 0.52 m (35 and 38 m/s)
COURANT_SPEED = 35.0
#: a run's mean time step this many times the expected one gets a warning (``corrector_check``)
STEP_SLACK = 1.25
SHEAR_RATE_STENCIL = "cell"
#: the explicit transpose part of the stress is left out: in the dilute spray cells the capped
#: Coulomb viscosity (rho nu_S with the mixture's rho, in a cell of air's density) made it an
#: explicit diffusion far past its limit, and those cells reached 400 m/s within 0.3 s
TRANSPOSE_TERM = False
#: the graded cells above fine_height grow by about this ratio from one row to the next
GROWTH = 1.2
#: a column of cells is reached by the flow when it holds this many bed cells of suspension
FRONT_CELLS = 0.5
#: ... and by the surge's body when it holds this many: ahead of the body of the drained surge
#: a tongue 0.3 to 0.8 bed cells thick runs on, at FRONT_CELLS, so that runout_m jumps with
#: any change of the run (docs/stability.md); runout_body_m is read at this thickness
BODY_CELLS = 2.0
#: the front has arrived at a gauge when its depth reaches this many bed cells
ARRIVAL_CELLS = 1.0
#: the blow-up guard on int alpha u dA, x the released area x the frictionless speed at the break
BLOW_UP_FACTOR = 3.0
#: |volume change| (with what left through the open boundaries) above this is a run-away
MASS_TOLERANCE = 1e-3
#: the part of the run at its end over which the deposit's front speed is measured
STOP_TAIL = 0.1


@dataclass(frozen=True)
class FlumePlan:
    """The flume's geometry, its mesh (three blocks along the bed) and its time control.

    Along-bed distance ``s`` [m] is measured from the gate (s = 0), negative in the head box;
    on the bend it is the arc length, so that s_pad0 = bend_start + R dtheta."""

    slope: float  #: theta [deg]
    pad_slope: float  #: [deg]
    radius: float  #: R [m]
    channel_length: float  #: gate to the nominal slope break [m]
    pad_length: float  #: slope break to the outlet [m]
    release_length: float  #: L_r [m]
    release_thickness: float  #: h_g at the gate [m]
    width: float  #: W [m]
    wall_friction: float  #: mu_w [-]
    cell_size: float  #: along the bed (slope block) [m]
    rows: np.ndarray  #: the cell rows' heights normal to the bed, bed first [m]
    rows_fine: int
    expansion: float  #: blockMesh's last/first of the graded rows [-]
    cells_along: int
    height: float  #: domain_height [m]
    gauges: tuple[float, ...]  #: [m from the gate]
    end_time: float  #: [s]
    write_interval: float  #: [s]
    viscosity_cap: float  #: [m^2/s]
    shear_rate_floor: float  #: [1/s]
    pressure_floor: float  #: [Pa]
    correctors: int  #: interFoam's pressure correctors (``pressure_correctors``)
    gravity: float = 9.81
    #: the drain of the air VOF leaves under the flow, as the collapse's percolation [m/s]
    percolation_velocity: float = 0.0  # the loader's default for a flume scene: 1

    @property
    def dtheta(self) -> float:
        return math.radians(self.slope - self.pad_slope)

    @property
    def setback(self) -> float:
        """R tan(dtheta/2): from the nominal slope break to either end of the bend [m]."""
        return self.radius * math.tan(self.dtheta / 2.0)

    @property
    def bend_start(self) -> float:
        return self.channel_length - self.setback

    @property
    def bend_end(self) -> float:
        return self.bend_start + self.radius * self.dtheta

    @property
    def bed_end(self) -> float:
        return self.bend_end + self.pad_length - self.setback

    @property
    def cells(self) -> int:
        return self.cells_along * len(self.rows)

    @property
    def release_area(self) -> float:
        """The released wedge per unit width, h_g L_r / 2 [m^2]."""
        return 0.5 * self.release_thickness * self.release_length

    @property
    def release_volume(self) -> float:
        """W h_g L_r / 2 [m^3]."""
        return self.width * self.release_area

    def column_edges(self) -> np.ndarray:
        """x of the edges of every column of cells along the bed [m] (cells_along + 1)."""
        return np.linspace(-self.release_length, self.bed_end, self.cells_along + 1)

    def column_centres(self) -> np.ndarray:
        e = self.column_edges()
        return 0.5 * (e[1:] + e[:-1])

    def polyline_distance(self, s: np.ndarray | float) -> np.ndarray:
        """Distance along the nominal (unbent) bed from the gate [m]: s on the slope, the
        slope break plus the distance along the pad beyond the bend."""
        s = np.asarray(s, dtype=float)
        frac = np.clip((s - self.bend_start) / max(self.bend_end - self.bend_start, 1e-300), 0, 1)
        bend = self.bend_start + 2 * self.setback * frac  # the two tangents of the bend
        return np.where(
            s <= self.bend_start,
            s,
            np.where(
                s >= self.bend_end, self.channel_length + self.setback + s - self.bend_end, bend
            ),
        )

    def slope_profile(self) -> tuple[tuple[float, float], ...]:
        """(x [m], theta [deg]) of the bed, piecewise linear: the flume, the bend, the pad."""
        return (
            (self.bend_start, self.slope),
            (self.bend_end, self.pad_slope),
        )

    def cell_index(self) -> np.ndarray:
        """OpenFOAM's cell label of every (row, column along the bed): blockMesh numbers the
        cells along the bed first, then across."""
        rows = len(self.rows)
        return np.arange(rows)[:, None] * self.cells_along + np.arange(self.cells_along)[None, :]

    def gauge_columns(self) -> list[int]:
        """The column of cells (along the bed) that holds each gauge."""
        edges = self.column_edges()
        return [int(np.searchsorted(edges, g, side="right") - 1) for g in self.gauges]


def graded_rows(fine: float, cell_height: float, height: float) -> tuple[np.ndarray, int, float]:
    """Row heights normal to the bed [m]: uniform cells of about ``cell_height`` over ``fine``,
    then rows growing geometrically (ratio about GROWTH) to ``height``; also the number of
    uniform rows and blockMesh's expansion ratio (last/first) of the graded rows."""
    n_fine = max(1, round(fine / cell_height))
    dn = fine / n_fine
    rest = height - fine
    n = 1
    while dn * sum(GROWTH**k for k in range(1, n + 1)) < rest and n < 1000:
        n += 1
    r = GROWTH
    if n > 1:  # the ratio that fills `rest` with n cells from about dn * r
        lo, hi = 1.0 + 1e-9, 10.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if dn * sum(mid**k for k in range(1, n + 1)) < rest:
                lo = mid
            else:
                hi = mid
        r = 0.5 * (lo + hi)
    sizes = np.array([r**k for k in range(n)])
    graded = rest * sizes / sizes.sum()  # blockMesh: geometric, last/first = r^(n-1)
    rows = np.concatenate([np.full(n_fine, dn), graded])
    return rows, n_fine, float(r ** (n - 1)) if n > 1 else 1.0


def expected_time_step(cell_size: float, max_courant: float) -> float:
    """interFoam's time step [s] expected on cells ``cell_size`` [m] long under ``max_courant``:
    max_courant cell_size / COURANT_SPEED, at most MAX_DELTA_T."""
    return min(MAX_DELTA_T, max_courant * cell_size / COURANT_SPEED)


def pressure_correctors(
    cell_height: float, release_thickness: float, cell_size: float, max_courant: float
) -> int:
    """interFoam's pressure correctors for bed cells ``cell_height`` x ``cell_size`` [m] under
    a release ``release_thickness`` [m] thick at the Courant limit ``max_courant``:
    CORRECTORS x round(dt r^2 / STEP_PER_CORRECTORS), at least CORRECTORS; dt the expected
    time step (``expected_time_step``), r = FLUME_CELL_HEIGHT h_g / cell_height.

    The load on the p-U coupling within a step is the granular viscosity's diffusion number
    nu dt/dy^2, and it is largest in the thick, slow wedge as it collapses through the gate,
    where nu is set by the grains (not the mesh): the correctors grow with dt/dy^2. Too few
    let the pressure in the wedge swing by MPa from one step to the next and burst the
    velocity normal to the bed (4 on cells 0.52 m long at max_courant 0.9: Courant numbers of
    1.9 to 3.6 in the first second, none above 0.92 with 8), made the front up to 10 % too
    fast (4 on cells 1.04 m long: 11.28 m/s against 10.29 with 32), and on h_g/128 let the
    wedge blow up within 0.03 s (docs/stability.md)."""
    dt = expected_time_step(cell_size, max_courant)
    return correctors_for_step(dt, cell_height, release_thickness)


def correctors_for_step(dt: float, cell_height: float, release_thickness: float) -> int:
    """The rule of ``pressure_correctors`` for a time step ``dt`` [s]: CORRECTORS x
    round(dt r^2 / STEP_PER_CORRECTORS), at least CORRECTORS, r = FLUME_CELL_HEIGHT h_g /
    cell_height."""
    r2 = (FLUME_CELL_HEIGHT * release_thickness / cell_height) ** 2
    return CORRECTORS * max(1, math.floor(dt * r2 / STEP_PER_CORRECTORS + 0.5))


def corrector_check(plan: FlumePlan, scene: Scene, steps: int, simulated: float) -> dict[str, Any]:
    """The time step the corrector rule assumed against the one the run took: the summary's
    ``time_step_expected_s`` (``expected_time_step``), ``time_step_mean_s`` (simulated time
    over steps), ``pressure_correctors_for_mean_step`` (the rule at the mean step), and
    ``warnings``: one when the mean step was more than STEP_SLACK x the expected one and the
    rule at it asks for more correctors than the run had (its air slower than COURANT_SPEED;
    not when the scene set ``pressure_correctors`` itself). The rule is applied to the same
    cell_height as in ``plan_flume`` (the scene's, not the meshed rows[0])."""
    sc = scene.scenario
    assert sc.cell_height is not None
    expected = expected_time_step(plan.cell_size, courant_limit(scene))
    mean = simulated / steps if steps > 0 else 0.0
    needed = correctors_for_step(mean, sc.cell_height, plan.release_thickness)
    warnings = []
    chosen = sc.pressure_correctors is not None
    if not chosen and mean > STEP_SLACK * expected and needed > plan.correctors:
        warnings.append(
            f"the mean time step {1e3 * mean:.3g} ms was {mean / expected:.2g} x the "
            f"{1e3 * expected:.3g} ms the pressure correctors were set for (the air slower "
            f"than {COURANT_SPEED:g} m/s): {plan.correctors} correctors, the rule at the mean "
            f"step gives {needed}; too few let the released wedge's pressure swing and make "
            f"the front fast (docs/stability.md). Set [scenario] pressure_correctors = "
            f"{needed} and run again to check the result"
        )
    return {
        "time_step_expected_s": expected,
        "time_step_mean_s": mean,
        "pressure_correctors_for_mean_step": needed,
        "warnings": warnings,
    }


def plan_flume(scene: Scene) -> FlumePlan:
    """The flume of ``scene`` (defaults from the loader and the module)."""
    sc, ch = scene.scenario, scene.channel
    assert sc.kind == "flume" and sc.channel_length and sc.pad_length and sc.bend_radius
    assert sc.release_length and sc.cell_size and sc.cell_height and sc.fine_height
    assert sc.domain_height and sc.gauges is not None and sc.pad_slope is not None
    assert ch.width is not None and ch.wall_friction is not None
    g, h_g = ch.gravity, ch.depth
    rows, n_fine, expansion = graded_rows(sc.fine_height, sc.cell_height, sc.domain_height)
    dtheta = math.radians(ch.slope - sc.pad_slope)
    setback = sc.bend_radius * math.tan(dtheta / 2.0)
    bed = sc.release_length + sc.channel_length - 2 * setback + sc.bend_radius * dtheta
    bed += sc.pad_length
    t_slide = math.sqrt(2.0 * sc.channel_length / (g * math.sin(ch.theta)))
    end = sc.end_time if sc.end_time is not None else END_TIMES * t_slide
    return FlumePlan(
        slope=ch.slope,
        pad_slope=sc.pad_slope,
        radius=sc.bend_radius,
        channel_length=sc.channel_length,
        pad_length=sc.pad_length,
        release_length=sc.release_length,
        release_thickness=h_g,
        width=ch.width,
        wall_friction=ch.wall_friction,
        cell_size=sc.cell_size,
        rows=rows,
        rows_fine=n_fine,
        expansion=expansion,
        cells_along=max(8, round(bed / sc.cell_size)),
        height=sc.domain_height,
        gauges=tuple(sc.gauges),
        end_time=end,
        write_interval=sc.write_interval if sc.write_interval is not None else end / FRAMES,
        viscosity_cap=scene.solver.viscosity_cap * math.sqrt(g * h_g**3),
        shear_rate_floor=scene.solver.regularization * math.sqrt(g / h_g),
        pressure_floor=sc.pressure_floor if sc.pressure_floor is not None else 0.0,
        correctors=sc.pressure_correctors
        or pressure_correctors(sc.cell_height, h_g, sc.cell_size, courant_limit(scene)),
        gravity=g,
        percolation_velocity=sc.percolation_velocity or 0.0,
    )


_GROUPS = (
    (
        "Fluid (the water between the grains) and mixture [kg/m^3, m^2/s]",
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
    SIDEWALL_GROUP,
    (
        "The flume [m, deg], unrolled along its bed from the gate (x = 0): the released wedge "
        "h_g thick at the gate, releaseLength long; the slope theta(x) through bedSlopeX, "
        "bedSlopeAngle (the bend between them)",
        (
            "flumeSlope", "padSlope", "bendRadius", "channelLength", "padLength",
            "releaseLength", "releaseThickness", "bedSlopeX", "bedSlopeAngle",
        ),
    ),
    (
        "The mesh: the bed from the head box's back wall to the outlet, the domain's height, "
        "the cells along the bed and across it (uniform over the fine layer, then graded)",
        (
            "bedStart", "bedEnd", "domainHeight", "meshDepth", "bedArea", "cellsAlong", "rows",
            "fineFraction", "fineCellFraction", "gradedFraction", "gradedCellFraction",
            "gradedExpansion",
        ),
    ),
    (
        "Time control [s]: interFoam's Courant limits and maxDeltaT",
        ("endTime", "deltaT", "writeInterval", "maxCourant", "maxDeltaT"),
    ),
    (
        "Gravity normal to the flume's bed [m/s^2]; air [kg/m^3, m^2/s]",
        ("gravityNormal", "airDensity", "airKinematicViscosity"),
    ),
    (
        "Pressure-based granular stress: sigma' floor [Pa], the still air's weight [Pa/m], "
        "face weight saturation [-], shear-rate stencil, correctors",
        (
            "pressureFloor", "airWeight", "fractionSaturation", "shearRateStencil",
            "transposeTerm", "nCorrectors",
        ),
    ),
    (
        "The air VOF leaves under the flow drains down through the suspension above it [m/s] "
        "(0: none)",
        ("percolationVelocity",),
    ),
)  # fmt: skip


def flume_values(scene: Scene, plan: FlumePlan) -> dict[str, str]:
    """Every entry of the flume's ``system/sceneValues``: OpenFOAM name -> text."""
    ch, mod = scene.channel, scene.model
    n_rows = len(plan.rows)
    fine = float(plan.rows[: plan.rows_fine].sum())
    g_n = ch.gravity * math.cos(math.radians(plan.slope))
    numbers = {
        # slope 0: gravity is the box's own (constant/g), the slope is in the mesh
        **granular_numbers(scene, 0.0, plan.shear_rate_floor, plan.viscosity_cap),
        **sidewall_numbers(plan.width, plan.wall_friction, ch.gravity, plan.release_thickness),
        "flumeSlope": plan.slope,
        "padSlope": plan.pad_slope,
        "bendRadius": plan.radius,
        "channelLength": plan.channel_length,
        "padLength": plan.pad_length,
        "releaseLength": plan.release_length,
        "releaseThickness": plan.release_thickness,
        "bedStart": -plan.release_length,
        "bedEnd": plan.bed_end,
        "domainHeight": plan.height,
        "meshDepth": plan.cell_size,
        "bedArea": plan.cell_size,  # the 2-D mesh's depth: the report is per unit width
        "fineFraction": fine / plan.height,
        "fineCellFraction": plan.rows_fine / n_rows,
        "gradedFraction": 1.0 - fine / plan.height,
        "gradedCellFraction": (n_rows - plan.rows_fine) / n_rows,
        "gradedExpansion": plan.expansion,
        "endTime": plan.end_time,
        "deltaT": FIRST_STEP,
        "writeInterval": plan.write_interval,
        "maxCourant": courant_limit(scene),
        "maxDeltaT": MAX_DELTA_T,
        "gravityNormal": -g_n,
        "airDensity": AIR_DENSITY,
        "airKinematicViscosity": AIR_VISCOSITY_FACTOR * AIR_VISCOSITY / AIR_DENSITY,
        "pressureFloor": plan.pressure_floor,
        "airWeight": AIR_DENSITY * g_n,
        "fractionSaturation": FRACTION_SATURATION,
        "percolationVelocity": plan.percolation_velocity,
    }
    out = {k: _num(k, v) for k, v in numbers.items()}
    out["cellsAlong"] = str(plan.cells_along)
    profile = plan.slope_profile()
    out["bedSlopeX"] = "(" + " ".join(_num("bedSlopeX", x) for x, _ in profile) + ")"
    out["bedSlopeAngle"] = "(" + " ".join(_num("bedSlopeAngle", t) for _, t in profile) + ")"
    out["rows"] = str(n_rows)
    out["closure"] = CLOSURE_WORDS[mod.closure]
    out["shearRateStencil"] = SHEAR_RATE_STENCIL
    out["transposeTerm"] = "yes" if TRANSPOSE_TERM else "no"
    out["nCorrectors"] = str(plan.correctors)
    return out


def _vec(v: np.ndarray | tuple[float, float], z: float = 0.0) -> str:
    return f"({float(v[0])!r} {float(v[1])!r} {z!r})"


def topo_set_dict(plan: FlumePlan) -> str:
    """``system/topoSetDict``: the cellSet ``release`` (behind the gate, under the wedge's
    top) that setFields fills."""
    big = 10.0 * (plan.release_length + plan.height + 1.0)
    z0, dz = -1.0, plan.cell_size + 2.0
    # under the wedge's top, the line from (-L_r, 0) to (0, h_g): u along it, w up from it
    u = np.array([plan.release_length, plan.release_thickness])
    u = u / np.linalg.norm(u)
    w = np.array([-u[1], u[0]])
    origin = np.array([-plan.release_length, 0.0]) - big * u - big * w
    actions = [
        "    {\n        name    release;\n        type    cellSet;\n        action  new;\n"
        "        source  boxToCell;          // behind the gate\n"
        f"        box     ({-plan.release_length - 1.0!r} -1 {z0!r}) (0 {plan.height + 1.0!r} "
        f"{z0 + dz!r});\n    }}",
        "    {\n        name    release;\n        type    cellSet;\n        action  subset;\n"
        "        source  rotatedBoxToCell;   // under the wedge's top (origin: a corner)\n"
        f"        origin  {_vec(origin, z0)};\n        i       {_vec(2 * big * u)};\n"
        f"        j       {_vec(big * w)};\n        k       (0 0 {dz!r});\n    }}",
    ]
    return (
        foam_header("topoSetDict", location="system")
        + "\n// Written by fricoll from the scene (foam/flume.py): the released wedge\n"
        "actions\n(\n" + "\n".join(actions) + "\n);\n\n" + "// " + "*" * 73 + " //\n"
    )


#: the probes of the gauges: the rows of cells up to this height above the bed, x domain_height
GAUGE_PROBE_HEIGHT = 0.5
#: a row of a gauge's column belongs to the flow while its volume fraction is at least this
BED_LAYER_ALPHA = 0.5


def gauge_rows(plan: FlumePlan) -> int:
    """How many rows of cells, from the bed, each gauge probes."""
    tops = np.cumsum(plan.rows)
    below = int(np.searchsorted(tops, GAUGE_PROBE_HEIGHT * plan.height)) + 1
    return min(len(plan.rows), below)


def gauge_functions(plan: FlumePlan) -> str:
    """``system/gaugeFunctions``: probes of alpha at the centres of the cells of every gauge's
    column (the rows up to GAUGE_PROBE_HEIGHT x domain_height), and the suspension's flux out
    of the open outlet and top, every time step."""
    heights = np.cumsum(plan.rows) - 0.5 * plan.rows
    edges = plan.column_edges()
    z = 0.5 * plan.cell_size
    points = []
    for g, col in zip(plan.gauges, plan.gauge_columns(), strict=True):
        x = 0.5 * float(edges[col] + edges[col + 1])
        points += [
            f"        ({x!r} {float(y)!r} {z!r})   // gauge {g:g} m"
            for y in heights[: gauge_rows(plan)]
        ]
    out = [
        "// Written by fricoll from the scene (foam/flume.py): included by controlDict",
        "",
        "gauges      // alpha at the cell centres of each gauge's column, bed first",
        "{",
        "    type            probes;",
        '    libs            ("libsampling.so");',
        "    writeControl    timeStep;",
        "    writeInterval   1;",
        "    fields          (alpha.suspension);",
        "    probeLocations",
        "    (",
        *points,
        "    );",
        "}",
    ]
    for patch in ("outlet", "atmosphere"):
        out += [
            "",
            f"{patch}Outflow     // the suspension's volume flux out of the {patch} [m^3/s]",
            "{",
            "    type            surfaceFieldValue;",
            '    libs            ("libfieldFunctionObjects.so");',
            "    regionType      patch;",
            f"    name            {patch};",
            "    operation       sum;",
            "    fields          (alphaPhi0.suspension);",
            "    writeFields     false;",
            "    log             false;",
            "    writeControl    timeStep;",
            "    writeInterval   1;",
            "}",
        ]
    return "\n".join(out) + "\n"


def write_flume_case(
    scene: Scene,
    case: Path,
    plan: FlumePlan,
    code: CodedSource | None = None,
    parallel: int = 1,
) -> Path:
    """Write the flume of ``scene`` into ``case`` (a decomposeParDict for ``parallel``)."""
    write_case(
        scene,
        case,
        code,
        values=flume_values(scene, plan),
        kind="flume",
        template=foamcase_dir() / "surge" / "flume",
        base_groups=_GROUPS,
    )
    (case / "system" / "topoSetDict").write_text(topo_set_dict(plan))
    p_rgh = case / "0.orig" / "p_rgh"
    p_rgh.write_text(p_rgh_field(scene, plan, p_rgh.read_text()))
    (case / "system" / "gaugeFunctions").write_text(gauge_functions(plan))
    if parallel > 1:
        (case / "system" / "decomposeParDict").write_text(decompose_dict(parallel))
    return case


@dataclass
class FlumeRun:
    """A finished flume surge: its case, summary, front, deposit, gauges and frames."""

    case: Path
    summary: dict[str, Any]
    front: dict[str, np.ndarray]
    deposit: dict[str, np.ndarray]
    gauges: dict[str, np.ndarray]  #: long format: t_s, x_m, depth_m
    frames: list[tuple[float, np.ndarray]]  #: (t, thickness along the bed per column)
    plan: FlumePlan
    history: dict[str, np.ndarray]


def thickness(alpha: np.ndarray, plan: FlumePlan, index: np.ndarray) -> np.ndarray:
    """The flow's thickness normal to the bed in each column of cells [m]: sum alpha dn."""
    return (np.clip(alpha[index], 0.0, 1.0) * plan.rows[:, None]).sum(axis=0)


def front_position(
    th: np.ndarray, plan: FlumePlan, edges: np.ndarray, cells: float = FRONT_CELLS
) -> float:
    """s of the front [m]: the far edge of the run of columns, each holding ``cells`` bed
    cells of suspension, that contains the thickest column (patches ahead of it, such as a
    dilute cloud's grains gathered at the outlet, are not the flow's front)."""
    on = th >= cells * plan.rows[0]
    j = int(np.argmax(th))
    if not on[j]:
        return float(edges[0])
    ahead = np.nonzero(~on[j:])[0]
    last = j + (int(ahead[0]) - 1 if ahead.size else len(th) - 1 - j)
    return float(edges[last + 1])


def bed_layer_depth(alpha: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The flow depth of columns of alpha (time x rows, bed first) [m]: the rows from the bed up
    to the first with alpha below BED_LAYER_ALPHA, that row's alpha x its height added; a
    dilute cloud above the flow (spray) is not counted."""
    a = np.clip(alpha, 0.0, 1.0)
    below = a < BED_LAYER_ALPHA
    first = np.where(below.any(axis=1), below.argmax(axis=1), a.shape[1])
    full = np.cumsum(np.concatenate([[0.0], rows[: a.shape[1]]]))[first]
    partial = (
        np.where(first < a.shape[1], a[np.arange(len(a)), np.minimum(first, a.shape[1] - 1)], 0.0)
        * rows[np.minimum(first, a.shape[1] - 1)]
    )
    return full + partial


def read_gauges(case: Path, plan: FlumePlan) -> dict[str, np.ndarray]:
    """The gauges' depth records from postProcessing/gauges/<start>/alpha.suspension (the
    probes, every start of the run joined: a case restarted by hand with ``startFrom
    latestTime`` keeps its record whole): long format (``t_s``, ``x_m``, ``depth_m``), the
    depth of :func:`bed_layer_depth`."""
    data, files = function_object_rows(case, "gauges", "alpha.suspension")
    n = gauge_rows(plan)
    if data.shape[1] != 1 + n * len(plan.gauges):
        raise FricollError(f"{files[0]}: {data.shape[1] - 1} probes for {n * len(plan.gauges)}")
    ts, xs, ds = [], [], []
    for i, g in enumerate(plan.gauges):
        ts.append(data[:, 0])
        xs.append(np.full(len(data), g))
        ds.append(bed_layer_depth(data[:, 1 + i * n : 1 + (i + 1) * n], plan.rows))
    return {"t_s": np.concatenate(ts), "x_m": np.concatenate(xs), "depth_m": np.concatenate(ds)}


def outflow_volume(case: Path, patch: str) -> float:
    """The suspension's volume that left through ``patch`` [m^3 of the 2-D mesh]: its flux
    (postProcessing/<patch>Outflow/<start>/surfaceFieldValue.dat, every start joined, one row
    per time step, the flux of the step ending at the row's time) times the step."""
    data, _ = function_object_rows(case, f"{patch}Outflow", "surfaceFieldValue.dat")
    if data.size == 0:
        return 0.0
    t = data[:, 0]
    dt = np.diff(np.concatenate([[0.0], t]))
    return float(np.sum(data[:, 1] * dt))


def arrival_times(gauges: dict[str, np.ndarray], plan: FlumePlan) -> list[float | None]:
    """The first time each gauge's depth reached ARRIVAL_CELLS bed cells [s] (None: never)."""
    out: list[float | None] = []
    for g in plan.gauges:
        sel = gauges["x_m"] == g
        t, d = gauges["t_s"][sel], gauges["depth_m"][sel]
        hit = np.nonzero(d >= ARRIVAL_CELLS * plan.rows[0])[0]
        out.append(float(t[hit[0]]) if hit.size else None)
    return out


def evaluate_flume(
    scene: Scene, case: Path, plan: FlumePlan, monitor: InterMonitor
) -> tuple[
    dict[str, Any], dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray], list[Any]
]:
    """The summary, the front's history, the deposit, the gauges and the frames of a run."""
    index = plan.cell_index()
    edges = plan.column_edges()
    centres = 0.5 * (edges[1:] + edges[:-1])
    frames: list[tuple[float, np.ndarray]] = []
    for t, d in time_dirs(case):
        if t == 0.0 and not (d / "alpha.suspension").is_file():
            continue
        try:
            alpha = read_field(d / "alpha.suspension")
        except (FricollError, OSError, ValueError):
            if t != 0.0:
                raise
            continue  # 0/: restored from 0.orig, uniform until setFields wrote it
        if alpha.size != plan.cells:
            if t == 0.0:
                continue
            raise FricollError(f"{d}: {alpha.size} cell values for {plan.cells}")
        frames.append((t, thickness(alpha, plan, index)))
    times = np.asarray([t for t, _ in frames])
    s_front = np.asarray([front_position(th, plan, edges) for _, th in frames])
    final = frames[-1][1]
    gauges = read_gauges(case, plan)
    arrivals = arrival_times(gauges, plan)
    reached = [(g, t) for g, t in zip(plan.gauges, arrivals, strict=True) if t is not None]
    speeds = [
        (b[0] - a[0]) / (b[1] - a[1]) if b[1] > a[1] else math.nan
        for a, b in itertools.pairwise(reached)
    ]
    front_speed = (
        (reached[-1][0] - reached[0][0]) / (reached[-1][1] - reached[0][1])
        if len(reached) >= 2 and reached[-1][1] > reached[0][1]
        else None
    )
    peak = []
    for g in plan.gauges:
        sel = gauges["x_m"] == g
        peak.append(float(gauges["depth_m"][sel].max()) if np.any(sel) else 0.0)
    on_pad = centres >= plan.bend_end
    cols = np.diff(edges)
    front_final = float(plan.polyline_distance(s_front[-1]))
    runout = front_final - plan.channel_length
    body_final = float(plan.polyline_distance(front_position(final, plan, edges, BODY_CELLS)))
    deposit_area = float((final * cols)[on_pad].sum())
    i_tail = int(np.searchsorted(times, times[-1] * (1 - STOP_TAIL)))
    i_tail = min(i_tail, len(times) - 2) if len(times) > 1 else 0
    dt_tail = times[-1] - times[i_tail]
    tail_speed = float((s_front[-1] - s_front[i_tail]) / dt_tail) if dt_tail > 0 else 0.0
    total_area = float((final * cols).sum())
    v0 = monitor.volumes[0]
    out_end, out_top = outflow_volume(case, "outlet"), outflow_volume(case, "atmosphere")
    summary: dict[str, Any] = {
        **common_summary(scene, "flume", monitor, plan.cells),
        # the suspension's volume conserved: what is in the domain and what left through the
        # open outlet and top (docs/model.md section 14)
        "mass_rel_error": (monitor.volumes[-1] + out_end + out_top - v0) / v0,
        "outflow_outlet_rel": out_end / v0,
        "outflow_atmosphere_rel": out_top / v0,
        **seed_theory_needs(scene, front_speed),
        "front_speed_m_s": front_speed,
        "runout_m": runout,
        "runout_body_m": body_final - plan.channel_length,
        "front_body_final_m": body_final,
        "gauges_m": list(plan.gauges),
        "front_arrival_s": arrivals,
        "front_speed_between_gauges_m_s": speeds,
        "peak_depth_m": peak,
        "front_final_m": front_final,
        "deposit_on_pad_m3": plan.width * deposit_area,
        "deposit_on_pad_fraction": deposit_area / total_area if total_area > 0 else 0.0,
        "deposit_max_thickness_on_pad_m": float(final[on_pad].max()) if on_pad.any() else 0.0,
        "front_speed_final_m_s": tail_speed,
        "reached_domain_end": bool(s_front.max() >= plan.bed_end - plan.cell_size),
        "volume_in_domain_rel": (monitor.volumes[-1] - v0) / v0,
        "release_volume_m3": plan.release_volume,
        "release_thickness_m": plan.release_thickness,
        "release_length_m": plan.release_length,
        "channel_width_m": plan.width,
        "wall_friction": plan.wall_friction,
        "slope_deg": plan.slope,
        "pad_slope_deg": plan.pad_slope,
        "channel_length_m": plan.channel_length,
        "pad_length_m": plan.pad_length,
        "bend_radius_m": plan.radius,
        "cell_size_m": plan.cell_size,
        "cell_height_m": float(plan.rows[0]),
        "end_time_s": plan.end_time,
        "viscosity_cap_m2_s": plan.viscosity_cap,
        "shear_rate_floor_1_s": plan.shear_rate_floor,
        "pressure_floor_Pa": plan.pressure_floor,
        "pressure_correctors": plan.correctors,
        "percolation_velocity_m_s": plan.percolation_velocity,
        **corrector_check(plan, scene, monitor.steps, monitor.times[-1]),
    }
    x_front = plan.polyline_distance(s_front)
    front = {"t_s": times, "x_front_m": np.asarray(x_front, dtype=float)}
    deposit = {
        "x_m": np.asarray(plan.polyline_distance(centres), dtype=float),
        "thickness_m": final,
    }
    return summary, front, deposit, gauges, frames


#: the front speed published for the USGS flume's gate-release surges [m/s] (the issue's
#: "around 10 m/s"), against which the seed theory's needs are stated
PUBLISHED_FRONT_SPEED = 10.0


def seed_theory_needs(scene: Scene, front_speed: float | None) -> dict[str, Any]:
    """What the seed's frictional-collisional theory needs to move at the surge's speed on the
    flume's slope: its uniform flow's mean velocity is V = A sqrt(g R cos(theta) (tan(theta) -
    k rho'/rho)) at any depth (eq 31), so a speed fixes A; and the flow stays
    frictional-collisional (theta <= theta2, eq 33) only for A^2 C <= 1/(tan(theta) rho/rho'
    - k). Both with the scene's k, C, R and densities."""
    m, ch, mod = scene.material, scene.channel, scene.model
    args = (m.radius, ch.gravity, ch.theta, scene.friction_coefficient)
    ratio = m.buoyant_density / m.mixture_density

    def a_for(u: float | None) -> float | None:
        if u is None:
            return None
        value = float(th.A_for_mean_velocity(u, *args, ratio))
        return value if math.isfinite(value) else None

    a_max = float(th.A_at_splashing(mod.C, ch.theta, scene.friction_coefficient, ratio))
    v_max = float(th.velocity_scale(a_max, *args, ratio)) if math.isfinite(a_max) else math.nan
    return {
        "seed_theory_A_for_front_speed": a_for(front_speed),
        "seed_theory_A_for_published_speed": a_for(PUBLISHED_FRONT_SPEED),
        "published_front_speed_m_s": PUBLISHED_FRONT_SPEED,
        "seed_theory_A_max_frictional_collisional": a_max if math.isfinite(a_max) else None,
        "seed_theory_max_mean_velocity_m_s": v_max if math.isfinite(v_max) else None,
    }


def run_flume(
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
) -> FlumeRun:
    """Write, run and evaluate the flume surge of ``scene`` (on ``parallel`` processes: strips
    along x); SolverError keeps the case."""
    timings: dict[str, float] = {}
    plan = plan_flume(scene)
    if parallel > plan.cells_along // 4:
        raise ValueError(
            f"parallel = {parallel}: allowed at most {plan.cells_along // 4} for this flume "
            f"(strips along the bed of at least 4 of its {plan.cells_along} columns of cells)"
        )
    code = coded_source()
    t = time.perf_counter()
    write_flume_case(scene, case, plan, code, parallel)
    timings["write_case_s"] = time.perf_counter() - t
    g = scene.channel.gravity
    speed = math.sqrt(2 * g * plan.channel_length * math.sin(math.radians(plan.slope)))
    monitor = InterMonitor(
        plan.end_time,
        plan.release_area * speed,
        blow_up_factor=BLOW_UP_FACTOR,
        scale_name="the released area times the frictionless speed at the slope break,",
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
        before_fields=("topoSet",),
    )
    check_bounded(monitor, solve, case)
    if parallel > 1:
        timings["reconstructPar_s"] = run_app(env, "reconstructPar", case).wall_time_s
    local, _ = finish_case(env, case, False, collect, timings)
    t = time.perf_counter()
    summary, front, deposit, gauges, frames = evaluate_flume(scene, local, plan, monitor)
    timings["read_results_s"] = time.perf_counter() - t
    lost = summary["mass_rel_error"]
    if abs(lost) > MASS_TOLERANCE:
        raise SolverError(
            f"ran away: the grains' volume, counted with what left through the outlet and the "
            f"top, changed by {lost:.3g} (allowed {MASS_TOLERANCE:g})",
            solve.command,
            local,
            solve.log,
            solve.tail,
        )
    summary.update(run_summary(compiled, env, timings, parallel=parallel))
    for warning in summary["warnings"]:
        if notify is not None:
            notify(f"warning: {warning}")
    history = {"t_s": np.asarray(monitor.times), "volume_m3": np.asarray(monitor.volumes)}
    return FlumeRun(local, summary, front, deposit, gauges, frames, plan, history)


def cell_centres(plan: FlumePlan) -> np.ndarray:
    """(x, y) of every cell centre [m] in OpenFOAM's order."""
    heights = np.cumsum(plan.rows) - 0.5 * plan.rows
    index = plan.cell_index()
    out = np.empty((plan.cells, 2))
    out[index.ravel(), 0] = np.broadcast_to(plan.column_centres()[None, :], index.shape).ravel()
    out[index.ravel(), 1] = np.broadcast_to(heights[:, None], index.shape).ravel()
    return out


def wedge_top(plan: FlumePlan, x: np.ndarray) -> np.ndarray:
    """The released wedge's thickness at ``x`` [m]: h_g (x + L_r)/L_r behind the gate, else 0."""
    x = np.asarray(x, dtype=float)
    top = plan.release_thickness * (x + plan.release_length) / plan.release_length
    return np.where((x >= -plan.release_length) & (x <= 0.0), top, 0.0)


def initial_p_rgh(scene: Scene, plan: FlumePlan) -> np.ndarray:
    """p_rgh [Pa] of the wedge at rest under still air: (rho_air - rho) g_n (H - h(x)) in the
    wedge (h its top, H the domain's, g_n the box's gravity), 0 in the air. interFoam (v1912)
    starts from the given p_rgh; 0 would leave the wedge out of balance by up to
    rho g_n (H - h) (35 kPa for the shipped flume)."""
    xy = cell_centres(plan)
    top = wedge_top(plan, xy[:, 0])
    inside = (xy[:, 1] <= top) & (xy[:, 0] >= -plan.release_length) & (xy[:, 0] <= 0.0)
    g_n = scene.channel.gravity * math.cos(math.radians(plan.slope))
    rho = scene.material.mixture_density
    out = np.zeros(plan.cells)
    out[inside] = (AIR_DENSITY - rho) * g_n * (plan.height - top[inside])
    return out


def p_rgh_field(scene: Scene, plan: FlumePlan, template: str) -> str:
    """``0.orig/p_rgh``: the template with the hydrostatic initial field of the wedge."""
    values = initial_p_rgh(scene, plan)
    body = "\n".join(repr(float(v)) for v in values)
    field = f"nonuniform List<scalar>\n{values.size}\n(\n{body}\n)\n"
    marker = "internalField   uniform 0;"
    if marker not in template:
        raise FricollError("foamcase/surge/flume/0.orig/p_rgh: no 'internalField uniform 0;'")
    return template.replace(marker, f"internalField   {field};")
