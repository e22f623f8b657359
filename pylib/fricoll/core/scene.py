"""Scenes: one TOML file in SI units describing one steady channel flow, validated once.

A scene is loaded into frozen dataclasses. Every problem found is reported together in one
:class:`~fricoll.base.errors.SceneError`, each line naming the file, the key, the value, the allowed
range and the physical reason. Soft limits of the theory (thin flows, loose packings, Coulomb
numbers far from 1) become warnings stored on the scene.

A scene carries numbers and names only: strings are checked against fixed vocabularies or a
name pattern, so nothing from a scene can reach generated C++ or shell commands as code.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import re
import stat
import tomllib
import warnings as warnings_module
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from fricoll.base.errors import SceneError
from fricoll.core import theory as th
from fricoll.core.scenario_scene import SCENARIO_KINDS

GRAVITY = 9.81  # m/s^2
RANDOM_CLOSE_PACKING = 0.635  # phi_m for monodisperse spheres (paper, section I)
PERCOLATION_THRESHOLD = 0.52  # phi_c ~ pi/6 for spheres (paper, section I)
THIN_FLOW_H_OVER_R = 20.0  # below: collisional rather than frictional-collisional (section V)
#: error below: a flow a couple of particles deep has no depth profile to speak of
MIN_DEPTH_DIAMETERS = 2.0
COULOMB_DECADES = 2.0  # warn when the mid-depth Coulomb number is outside 10^(+-2)

CLOSURES = ("frictional-collisional", "mu-i", "newtonian", "bingham")
#: verification closures: exact 1-D solutions (fricoll.core.viscoplastic), no granular keys
VISCOUS_CLOSURES = ("newtonian", "bingham")
GRANULAR_CLOSURES = ("frictional-collisional", "mu-i")
RADIAL_DISTRIBUTIONS = ("carnahan-starling", "lun-savage")
LINEARIZATIONS = ("newton", "picard")
INITIAL_FIELDS = ("rest", "theory", "twice-theory")
SIDEWALLS = ("rough", "smooth", "frictionless")
SHAPES = ("rectangular", "trapezoidal", "surveyed")
#: [mesh] defaults of a cross-section (docs/benchmarks.md, "Cross-sections: run time against error")
SECTION_MESH_DEFAULTS: dict[str, Any] = {
    "cells_across": 40,
    "cells_depth": 60,
    "grading_across": 0.25,
    "grading_depth": 0.2,
    "bed_cell_ratio": 0.5,
}
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}\Z")  # \Z: no trailing newline


@dataclass(frozen=True)
class Material:
    """Particles and interstitial fluid."""

    particle_density: float  #: rho_p [kg/m^3]
    fluid_density: float  #: rho_f [kg/m^3] (air for dry flows)
    fluid_viscosity: float  #: mu [Pa s]
    particle_diameter: float  #: D = 2R [m]
    solid_fraction: float  #: phi [-]
    friction_angle: float  #: internal friction angle [deg]
    random_close_packing: float = RANDOM_CLOSE_PACKING  #: phi_m [-]
    percolation_threshold: float = PERCOLATION_THRESHOLD  #: phi_c [-]

    @property
    def radius(self) -> float:
        """R = D/2 [m]."""
        return 0.5 * self.particle_diameter

    @property
    def mixture_density(self) -> float:
        """rho [kg/m^3]."""
        return float(
            th.mixture_density(self.solid_fraction, self.particle_density, self.fluid_density)
        )

    @property
    def buoyant_density(self) -> float:
        """rho' [kg/m^3]."""
        return float(
            th.buoyant_density(self.solid_fraction, self.particle_density, self.fluid_density)
        )


@dataclass(frozen=True)
class Model:
    """Closure constants. ``closure`` selects the frictional-collisional law or mu(I)."""

    A: float = 1.0  #: dissipation constant (29-31) [-]
    C: float = 0.5  #: normal-stress constant, K1 = C (rho_p/rho)^2/N_Co^3 [-]
    friction_coefficient: float | None = None  #: k; None means tan(friction_angle)
    closure: str = "frictional-collisional"
    mu_s: float = 0.38  #: mu(I): static friction coefficient [-]
    mu_2: float = 0.64  #: mu(I): limiting friction coefficient [-]
    I_0: float = 0.3  #: mu(I): inertial-number constant [-]
    viscosity: float | None = None  #: newtonian, bingham: plastic viscosity eta [Pa s]
    yield_stress: float | None = None  #: bingham: yield stress tau_y [Pa]


@dataclass(frozen=True)
class Channel:
    """Inclined rough channel: infinitely wide (the 1-D column) unless ``width`` or
    ``section`` makes it a cross-section with sidewalls or banks (docs/model.md §11)."""

    slope: float  #: theta [deg]
    depth: float  #: h [m] (a surveyed section: free surface above its lowest point)
    gravity: float = GRAVITY  #: g [m/s^2]
    width: float | None = None  #: between the sidewalls; trapezoid: bed width [m]
    sidewall: str | None = None  #: rough | smooth | frictionless (sections; default rough)
    wall_friction: float | None = None  #: mu_w of smooth walls [-]
    shape: str | None = None  #: rectangular | trapezoidal | surveyed (default rectangular)
    bank_angle: float | None = None  #: trapezoid banks from the horizontal [deg]
    section: tuple[tuple[float, float], ...] | None = None  #: surveyed [[z, y], ...] [m]

    @property
    def is_section(self) -> bool:
        """True for a cross-section (walls or banks), False for the infinitely wide plane."""
        return self.width is not None or self.section is not None

    @property
    def theta(self) -> float:
        """Slope [rad]."""
        return math.radians(self.slope)


@dataclass(frozen=True)
class BoundaryLayer:
    """Collisional free-surface layer of the appendix (kinetic theory of Lun et al.)."""

    restitution: float = 0.9  #: e, particle-particle [-]
    wall_restitution: float = 0.9  #: e_w used in the layer's energy balance (A11) [-]
    radial_distribution: str = "carnahan-starling"


@dataclass(frozen=True)
class Mesh:
    """1-D column of the uniform channel (blockMesh); the ``*_across``/``*_depth`` keys mesh a
    cross-section (defaults in :data:`SECTION_MESH_DEFAULTS`, from docs/benchmarks.md)."""

    cells: int = 640  #: cells across the depth (default from docs/benchmarks.md)
    grading: float = 0.2  #: top-cell height / bed-cell height (< 1 refines the free surface)
    cells_across: int | None = None  #: section: cells from the centreline to the wall
    cells_depth: int | None = None  #: section: cells from the bed to the surface
    grading_across: float | None = None  #: section: wall cell / centreline cell width
    grading_depth: float | None = None  #: section: surface cell / bed cell height
    bed_cell_ratio: float | None = None  #: surveyed: bed and bank cell / interior cell size


@dataclass(frozen=True)
class Solver:
    """Numerical settings of the OpenFOAM run."""

    linearization: str = "newton"  #: "newton" (tangent viscosity) or "picard" (secant)
    #: newton: move each face's tangent coefficient this fraction towards the secant one
    #: (0: the tangent, the 1-D default; 0.1 in a cross-section, docs/model.md section 11)
    secant_blend: float | None = None
    unidirectional: bool = True  #: project U on the downslope direction (the 1-D column)
    relaxation: float = 1.0  #: momentum equation relaxation factor
    #: Coulomb shear-rate floor / the theory's bed shear rate [-] (reduced within E < 1e-3 of
    #: theta1, see fricoll.core.numerics)
    regularization: float = 1.0e-4
    viscosity_cap: float = 100.0  #: cap on granular viscosity / the theory's bed viscosity [-]
    initial: str = "rest"  #: initial velocity: rest, theory, twice-theory
    max_iterations: int = 2000
    #: largest Ux initial residual accepted at convergence (raised to the round-off level
    #: near theta1, see fricoll.core.numerics)
    tolerance: float = 1.0e-9
    #: relative change of q per iteration at convergence (raised likewise)
    discharge_tolerance: float = 1.0e-11
    discharge_checks: int = 3  #: consecutive iterations the discharge must stay steady


@dataclass(frozen=True)
class Scenario:
    """A transient free-surface scenario (interFoam) instead of a steady run; ``kind`` None
    (no ``[scenario]`` table) is a steady run (:mod:`fricoll.core.scenario_scene`)."""

    kind: str | None = None  #: uniform, collapse or flume
    end_time: float | None = None  #: simulated time [s]
    max_courant: float | None = None  #: interFoam maxCo and maxAlphaCo [-]
    write_interval: float | None = None  #: simulated time between written fields [s]
    pressure_floor: float | None = None  #: floor of the effective normal stress [Pa]
    air_height: float | None = None  #: uniform: air above the suspension [m]
    cells_depth: int | None = None  #: uniform: cells across the suspension's depth
    column_length: float | None = None  #: collapse: L0, the column's length [m]
    cell_size: float | None = None  #: collapse: square cells; flume: along the bed [m]
    domain_length: float | None = None  #: collapse: the bed's length from the back wall [m]
    domain_height: float | None = None  #: collapse, flume: bed to the top of the air [m]
    column_bound: float | None = None  #: collapse: beta of the pressure's column bound [-]
    #: collapse: the air's Darcy flux, 0: none; flume: the drain of the air film under the
    #: flow (default 1) [m/s]
    percolation_velocity: float | None = None
    channel_length: float | None = None  #: flume: the gate to the slope break, along the bed [m]
    pad_slope: float | None = None  #: flume: the runout pad's slope [deg]
    pad_length: float | None = None  #: flume: the slope break to the pad's end [m]
    bend_radius: float | None = None  #: flume: radius of the bed's bend onto the pad [m]
    release_length: float | None = None  #: flume: the released wedge's length behind the gate
    gauges: tuple[float, ...] | None = None  #: flume: gauge distances from the gate [m]
    cell_height: float | None = None  #: flume: the bed cells' height normal to the bed [m]
    fine_height: float | None = None  #: flume: the uniform layer of bed cells [m]
    #: flume: interFoam's pressure correctors (None: the rule of fricoll.foam.flume)
    pressure_correctors: int | None = None

    @property
    def active(self) -> bool:
        return self.kind is not None


@dataclass(frozen=True)
class Scene:
    """A validated scene. ``defaults_used`` maps each defaulted key to its value."""

    name: str
    material: Material
    model: Model
    channel: Channel
    boundary_layer: BoundaryLayer = field(default_factory=BoundaryLayer)
    mesh: Mesh = field(default_factory=Mesh)
    solver: Solver = field(default_factory=Solver)
    scenario: Scenario = field(default_factory=Scenario)
    source: str = "<dict>"
    warnings: tuple[str, ...] = ()
    defaults_used: tuple[tuple[str, Any], ...] = ()

    @property
    def friction_coefficient(self) -> float:
        """k [-]: model.friction_coefficient or tan(friction_angle) (see :func:`k_of`)."""
        return k_of(self.material, self.model)

    def to_dict(self) -> dict[str, Any]:
        """Every key with its resolved value (defaults filled in), as TOML tables."""
        out: dict[str, Any] = {"name": self.name}
        for table in TABLES:
            values = asdict(getattr(self, table))
            out[table] = {k: _as_toml(v) for k, v in values.items() if v is not None}
        if not out["scenario"]:  # a steady run: no [scenario] table at all
            del out["scenario"]
        return out

    def replace(self, **tables: dict[str, Any]) -> Scene:
        """A new validated scene with some keys changed, e.g. ``replace(mesh={"cells": 40})``.

        Keys that were defaulted are resolved again for the new scene (a section's mesh keys
        follow its shape, k follows the friction angle), so only given keys carry over."""
        data = self.to_dict()
        for dotted, _ in self.defaults_used:
            table, _, key = dotted.partition(".")
            if isinstance(data.get(table), dict):
                data[table].pop(key, None)
        for table, values in tables.items():
            if table == "name":
                data["name"] = values
            else:
                data.setdefault(table, {}).update(values)
        return parse_scene(data, source=self.source)

    def with_values(self, values: dict[str, Any]) -> Scene:
        """A new validated scene with dotted keys changed, e.g.
        ``with_values({"channel.slope": 26.0, "mesh.cells": 80})`` (``"name"`` for the name)."""
        tables: dict[str, Any] = {}
        for dotted, value in values.items():
            table, dot, key = dotted.partition(".")
            if dotted == "name":
                tables["name"] = value
            elif not dot or not key or "." in key:
                raise SceneError(
                    self.source,
                    [
                        f"{self.source}: {printable(dotted)!r}: allowed 'name' or 'table.key' "
                        f"with a table of {', '.join(TABLES)} (a dotted scene key)"
                    ],
                )
            else:
                tables.setdefault(table, {})[key] = value
        return self.replace(**tables)


def _as_toml(v: Any) -> Any:
    """A value as TOML reads it: tuples (a surveyed section) as lists."""
    return [_as_toml(x) for x in v] if isinstance(v, tuple) else v


# --- key specifications ----------------------------------------------------------------------

# (type, required, check) ; check(value, values_so_far) -> None or (allowed range, reason)
_Check = Any

TABLES = ("material", "model", "channel", "boundary_layer", "mesh", "solver", "scenario")
_CLASSES = {
    "material": Material,
    "model": Model,
    "channel": Channel,
    "boundary_layer": BoundaryLayer,
    "mesh": Mesh,
    "solver": Solver,
    "scenario": Scenario,
}
_REQUIRED_TABLES = ("material", "channel")


def _between(
    lo: float,
    hi: float,
    reason: str,
    lo_open: bool = True,
    hi_open: bool = True,
    unit: str = "",
) -> _Check:
    """A range check: lo < v < hi (``*_open``) or lo <= v <= hi; ``unit`` is shown after it."""
    suffix = f" {unit}" if unit else ""

    def check(v: float) -> tuple[str, str] | None:
        ok_lo = v > lo if lo_open else v >= lo
        ok_hi = v < hi if hi_open else v <= hi
        if ok_lo and ok_hi:
            return None
        low, high = "(" if lo_open else "[", ")" if hi_open else "]"
        return (f"{low}{lo:g}, {hi:g}{high}{suffix}", reason)

    return check


def _closed(lo: float, hi: float, reason: str, unit: str = "") -> _Check:
    return _between(lo, hi, reason, lo_open=False, hi_open=False, unit=unit)


PERCOLATION_MAX = 1e3  #: the largest [scenario] percolation_velocity [m/s]


def _percolation_check(v: float) -> tuple[str, str] | None:
    """0 (none) or 1e-6 ... 1e3 m/s: the air's Darcy flux up through the grains."""
    if v == 0.0 or 1e-6 <= v <= PERCOLATION_MAX:
        return None
    return (
        "0 or [1e-06, 1000] m/s",
        "the air's Darcy flux up through dry grains, out of the pockets the flow closes over "
        "(0: none, VOF keeps them; collapse default: Kozeny-Carman from [material]; flume "
        "default 1 m/s)",
    )


def _column_bound_check(v: float) -> tuple[str, str] | None:
    """0 (no bound) or 1e-3 ... 1: below 1e-3 the bound 1/beta x the weight means nothing."""
    if v == 0.0 or 1e-3 <= v <= 1.0:
        return None
    return (
        "0 or [0.001, 1]",
        "bound of the solved pressure to [beta, 1/beta] x the column's weight (0: none, 1: the "
        "weight)",
    )


def _finite_number(x: Any) -> bool:
    """A TOML number (not a bool) that is a finite float; an integer too large for a float
    (10**400) is not one (math.isfinite would raise OverflowError on it)."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return False
    try:
        return math.isfinite(float(x))
    except OverflowError:
        return False


def _gauges_check(v: list[Any]) -> tuple[str, str] | None:
    """Flume gauges: 1 to 100 increasing distances from the gate (m)."""
    ok = (
        1 <= len(v) <= 100
        and all(_finite_number(x) for x in v)
        and all(b > a for a, b in itertools.pairwise(v))
    )
    if ok:
        return None
    return (
        "a list of 1 to 100 increasing finite numbers, m",
        "the gauges' distances along the bed from the gate",
    )


def _choice(options: tuple[str, ...]) -> _Check:
    return lambda v: None if v in options else (" | ".join(options), "a fixed vocabulary")


def _wall_friction_check(v: float) -> tuple[str, str] | None:
    """0 or 1e-6 ... 10: no subnormal wall friction in the case's dictionary."""
    if v == 0.0 or 1e-6 <= v <= 10.0:
        return None
    return (
        "0 or [1e-06, 10]",
        "Coulomb friction coefficient of a smooth wall, mu_w (0: frictionless); below 1e-6 it "
        "is round-off of 0",
    )


def _pad_slope_check(v: float) -> tuple[str, str] | None:
    """0 (a horizontal pad) or 1e-6 ... 60 deg: no subnormal slopes in the case."""
    if v == 0.0 or 1e-6 <= v < 60.0:
        return None
    return (
        "0 or [1e-06, 60) deg",
        "the runout pad's slope, flatter than the flume; below 1e-6 deg it is round-off of 0",
    )


def _yield_stress_check(v: float) -> tuple[str, str] | None:
    """0 or 1e-9 ... 1e6 Pa: no subnormal yield stresses in the case's dictionary."""
    if v == 0.0 or 1e-9 <= v <= 1e6:
        return None
    return (
        "0 or [1e-09, 1e+06] Pa",
        "yield stress of the bingham verification closure (0 is newtonian): from none to a "
        "stiff clay; below 1e-9 Pa it is round-off of 0",
    )


def _points_check(v: list[Any]) -> tuple[str, str] | None:
    """A surveyed section: a list of at least 3 [z, y] pairs of finite numbers (m)."""
    ok = (
        len(v) >= 3
        and len(v) <= 10000
        and all(
            isinstance(p, list | tuple) and len(p) == 2 and all(_finite_number(x) for x in p)
            for p in v
        )
    )
    if ok:
        return None
    return (
        "a list of 3 to 10000 [z, y] pairs of finite numbers, m",
        "the surveyed bed and banks across the channel, z across and y up",
    )


def _secant_blend_check(v: float) -> tuple[str, str] | None:
    """0 or 1e-6 ... 1: no subnormal blends in the case's dictionary."""
    if v == 0.0 or 1e-6 <= v <= 1.0:
        return None
    return (
        "0 or [1e-06, 1]",
        "fraction of the way from the tangent (0) to the secant (1) coefficient of the newton "
        "linearization; below 1e-6 it is the tangent to round-off",
    )


# Bounds: each a physical or numerical range, wide enough for lab, field and scaled (SedFoam)
# units, narrow enough that every product the case and the theory form stays a normal double
# (docs/scenes.md gives the reasoning per key).
_NUM = float
_SPEC: dict[str, dict[str, tuple[type, _Check | None]]] = {
    "material": {
        "particle_density": (
            _NUM,
            _closed(
                1e-3,
                1e5,
                "a density is positive: from scaled units (SedFoam's rho_p = 1) to above the "
                "densest solid (osmium, 22 600 kg/m^3)",
                "kg/m^3",
            ),
        ),
        "fluid_density": (
            _NUM,
            _closed(
                1e-3,
                1e5,
                "a density is positive (air for a dry flow): from a rarefied gas to above the "
                "densest liquid (mercury, 13 600 kg/m^3)",
                "kg/m^3",
            ),
        ),
        "fluid_viscosity": (
            _NUM,
            _closed(
                1e-7,
                1e4,
                "a viscosity is positive: from a negligible gas (1e-7) to a stiff mud or pitch "
                "(1e4); beyond that the fluid, not the grains, carries the stress",
                "Pa s",
            ),
        ),
        "particle_diameter": (
            _NUM,
            _closed(1e-7, 10.0, "a particle has a size: from colloids to boulders", "m"),
        ),
        "solid_fraction": (_NUM, None),  # checked against random_close_packing below
        "friction_angle": (
            _NUM,
            _closed(
                1.0,
                85.0,
                "Coulomb friction angle of a granular material (k = tan(angle) from 0.017 to "
                "11.4; real materials lie between about 15 and 50 deg)",
                "deg",
            ),
        ),
        "random_close_packing": (
            _NUM,
            _closed(0.3, 0.7405, "a random packing: loose irregular grains to the densest spheres"),
        ),
        "percolation_threshold": (
            _NUM,
            _between(0.1, 0.7405, "a packing fraction of a contact network", lo_open=False),
        ),
    },
    "model": {
        "A": (_NUM, _closed(0.01, 100.0, "dissipation constant of eqs 29-31, O(1)")),
        "C": (_NUM, _closed(1e-4, 1e6, "normal-stress constant of eq 32")),
        "friction_coefficient": (
            _NUM,
            _closed(0.01, 100.0, "Coulomb friction coefficient k, O(0.1 ... 1) for grains"),
        ),
        "closure": (str, _choice(CLOSURES)),
        "mu_s": (_NUM, _closed(0.01, 10.0, "static friction coefficient of mu(I)")),
        "mu_2": (_NUM, _closed(0.01, 10.0, "limiting friction coefficient of mu(I)")),
        "I_0": (_NUM, _closed(1e-3, 10.0, "inertial-number constant of mu(I), O(0.3)")),
        "viscosity": (
            _NUM,
            _closed(
                1e-7,
                1e6,
                "viscosity of the newtonian and bingham verification closures: from a gas to "
                "a stiff paste",
                "Pa s",
            ),
        ),
        "yield_stress": (_NUM, _yield_stress_check),
    },
    "channel": {
        "slope": (
            _NUM,
            _between(0, 90, "an incline's angle to the horizontal", lo_open=False, unit="deg"),
        ),
        "depth": (
            _NUM,
            _closed(
                1e-5,
                1e3,
                "a flowing layer has a depth: from a film of fine powder to the deepest debris "
                "flows",
                "m",
            ),
        ),
        "gravity": (
            _NUM,
            _closed(
                0.1,
                100.0,
                "gravity pulls the flow down the slope: from a small moon to ten times the "
                "Earth's (scaled units use g = 1)",
                "m/s^2",
            ),
        ),
        "width": (
            _NUM,
            _closed(
                1e-5,
                1e4,
                "the distance between the sidewalls (trapezoid: the bed width): from a "
                "micro-channel to the widest debris-flow fans",
                "m",
            ),
        ),
        "sidewall": (str, _choice(SIDEWALLS)),
        "wall_friction": (_NUM, _wall_friction_check),
        "shape": (str, _choice(SHAPES)),
        "bank_angle": (
            _NUM,
            _between(
                0,
                90,
                "bank angle from the horizontal: 0 is a flat bank that never reaches the "
                "surface, above 90 the banks overhang",
                hi_open=False,
                unit="deg",
            ),
        ),
        "section": (list, _points_check),
    },
    "boundary_layer": {
        "restitution": (
            _NUM,
            _between(0.05, 1, "coefficient of restitution", lo_open=False, hi_open=False),
        ),
        "wall_restitution": (
            _NUM,
            _between(
                0.05,
                1,
                "coefficient of restitution; the layer's "
                "energy sink f5 ~ 1 - e_w^2 (A7, A11) vanishes at 1",
                lo_open=False,
            ),
        ),
        "radial_distribution": (str, _choice(RADIAL_DISTRIBUTIONS)),
    },
    "mesh": {
        "cells": (
            int,
            _between(
                4, 100000, "cells across the depth of the 1-D column", lo_open=False, hi_open=False
            ),
        ),
        "grading": (
            _NUM,
            _between(
                0.001, 1000, "blockMesh expansion ratio top/bed", lo_open=False, hi_open=False
            ),
        ),
        "cells_across": (
            int,
            _closed(2, 2000, "cells from the centreline to the wall of a section"),
        ),
        "cells_depth": (int, _closed(2, 2000, "cells from the bed to the surface of a section")),
        "grading_across": (
            _NUM,
            _closed(0.01, 100, "blockMesh expansion ratio wall cell / centreline cell"),
        ),
        "grading_depth": (
            _NUM,
            _closed(0.01, 100, "blockMesh expansion ratio surface cell / bed cell"),
        ),
        "bed_cell_ratio": (
            _NUM,
            _closed(0.05, 1.0, "size of the bed and bank cells / interior cells (gmsh)"),
        ),
    },
    "solver": {
        "linearization": (str, _choice(LINEARIZATIONS)),
        "secant_blend": (_NUM, _secant_blend_check),
        "unidirectional": (bool, None),
        "relaxation": (
            _NUM,
            _closed(
                1e-8,
                1.0,
                "under-relaxation factor; below 1e-8 an iteration moves U by less than the "
                "round-off of the converged field",
            ),
        ),
        "regularization": (
            _NUM,
            _closed(
                1e-12,
                0.5,
                "shear-rate floor relative to the bed shear rate; above 0.5 the floor, not the "
                "flow, sets the viscosity",
            ),
        ),
        "viscosity_cap": (
            _NUM,
            _closed(1, 1e12, "viscosity cap relative to the theory's bed viscosity"),
        ),
        "initial": (str, _choice(INITIAL_FIELDS)),
        "max_iterations": (int, _between(1, 10_000_000, "SIMPLE iterations", lo_open=False)),
        "tolerance": (
            _NUM,
            _between(
                1e-15,
                1,
                "residual target; below 1e-15 it is under double-precision round-off",
                lo_open=False,
            ),
        ),
        "discharge_tolerance": (
            _NUM,
            _between(
                1e-15,
                1,
                "relative discharge change; below 1e-15 it is under double-precision round-off",
                lo_open=False,
            ),
        ),
        "discharge_checks": (
            int,
            _between(1, 1000, "consecutive steady iterations", lo_open=False, hi_open=False),
        ),
    },
    "scenario": {
        "kind": (str, _choice(SCENARIO_KINDS)),
        "end_time": (_NUM, _closed(1e-6, 1e6, "simulated time of the scenario", "s")),
        "max_courant": (
            _NUM,
            _closed(0.01, 1.0, "interFoam's Courant limit; above 1 the interface smears", ""),
        ),
        "write_interval": (_NUM, _closed(1e-6, 1e6, "simulated time between frames", "s")),
        "pressure_floor": (
            _NUM,
            _closed(1e-12, 1e6, "floor of the effective normal stress (regularisation)", "Pa"),
        ),
        "air_height": (_NUM, _closed(1e-6, 1e3, "air layer above the suspension", "m")),
        "cells_depth": (
            int,
            _between(4, 100_000, "cells across the suspension's depth", lo_open=False),
        ),
        "column_length": (_NUM, _closed(1e-4, 1e3, "the column's length L0", "m")),
        "cell_size": (_NUM, _closed(1e-6, 10.0, "the side of the square cells", "m")),
        "domain_length": (_NUM, _closed(1e-4, 1e4, "the bed's length from the back wall", "m")),
        "domain_height": (_NUM, _closed(1e-4, 1e3, "the domain's height above the bed", "m")),
        "column_bound": (_NUM, _column_bound_check),
        "percolation_velocity": (_NUM, _percolation_check),
        "channel_length": (
            _NUM,
            _closed(1.0, 1e5, "the flume's length from the gate to the slope break", "m"),
        ),
        "pad_slope": (_NUM, _pad_slope_check),
        "pad_length": (_NUM, _closed(1.0, 1e5, "the runout pad's length", "m")),
        "bend_radius": (_NUM, _closed(0.01, 1e4, "the bend of the bed onto the pad", "m")),
        "release_length": (
            _NUM,
            _closed(0.01, 1e4, "the released wedge's length behind the gate", "m"),
        ),
        "gauges": (list, _gauges_check),
        "cell_height": (_NUM, _closed(1e-5, 10.0, "the bed cells' height", "m")),
        "fine_height": (_NUM, _closed(1e-4, 1e3, "the layer of uniform bed cells", "m")),
        "pressure_correctors": (
            int,
            _between(
                1,
                1000,
                "interFoam's pressure correctors per time step",
                lo_open=False,
                hi_open=False,
            ),
        ),
    },
}
_REQUIRED = {
    "material": {
        "particle_density",
        "fluid_density",
        "fluid_viscosity",
        "particle_diameter",
        "solid_fraction",
        "friction_angle",
    },
    "channel": {"slope", "depth"},
}


def _type_name(t: type) -> str:
    return {
        float: "a number",
        int: "an integer",
        str: "a string",
        bool: "true or false",
        list: "a list",
    }[t]


def _fmt(v: Any) -> str:
    return repr(v) if isinstance(v, str) else f"{v}"


def parse_scene(data: dict[str, Any], source: str = "<dict>") -> Scene:
    """Validate a scene mapping (as read from TOML) into a :class:`Scene`.

    ``source`` (a file name, or a label) is stored escaped to printable text (see
    :func:`printable`), so it can go into files and messages as one line.
    """
    source = printable(source)
    problems: list[str] = []
    warnings: list[str] = []
    defaults: list[tuple[str, Any]] = []

    def bad(key: str, value: Any, allowed: str, reason: str) -> None:
        problems.append(f"{source}: {key} = {_fmt(value)}: allowed {allowed} ({reason})")

    known_top = {"name", *TABLES}
    for key in data:
        if key not in known_top:
            bad(key, data[key], "one of " + ", ".join(sorted(known_top)), "unknown key")
    name = data.get("name")
    if name is None:
        problems.append(f'{source}: name: missing (a scene needs a name, e.g. name = "chute-1")')
        name = "unnamed"
    elif not isinstance(name, str) or not NAME_PATTERN.match(name):
        bad(
            "name",
            name,
            "letters, digits, '_', '.', '-' (at most 64, starting alphanumeric)",
            "used as a file and case name",
        )
        name = "unnamed"

    values: dict[str, dict[str, Any]] = {}
    for table in TABLES:
        raw = data.get(table)
        if raw is None:
            if table in _REQUIRED_TABLES:
                problems.append(f"{source}: [{table}]: missing table")
            raw = {}
        if not isinstance(raw, dict):
            bad(f"[{table}]", raw, "a table", "scene sections are TOML tables")
            raw = {}
        spec = _SPEC[table]
        got: dict[str, Any] = {}
        for key, value in raw.items():
            full = f"[{table}] {key}"
            if key not in spec:
                bad(full, value, "one of " + ", ".join(spec), "unknown key")
                continue
            typ, check = spec[key]
            if typ is float and isinstance(value, int) and not isinstance(value, bool):
                try:
                    value = float(value)
                except OverflowError:
                    bad(full, value, "a finite number", "too large for a float")
                    continue
            if not isinstance(value, typ) or (isinstance(value, bool) and typ is not bool):
                bad(full, value, _type_name(typ), f"wrong type {type(value).__name__}")
                continue
            if isinstance(value, float) and not math.isfinite(value):
                bad(full, value, "a finite number", "not a number")
                continue
            if check is not None and (res := check(value)) is not None:
                bad(full, value, *res)
                continue
            if typ is list and key == "gauges":  # flume gauges: a tuple of floats
                value = tuple(float(x) for x in cast(list[Any], value))
            elif typ is list:  # a surveyed section: tuples of floats (hashable, frozen)
                value = tuple((float(z), float(y)) for z, y in cast(list[Any], value))
            got[key] = value
        for key in sorted(_REQUIRED.get(table, set()) - raw.keys()):
            problems.append(
                f"{source}: [{table}] {key}: missing (required, {spec[key][0].__name__})"
            )
        defaults_cls = _CLASSES[table]
        for fdef in dataclasses.fields(defaults_cls):
            fname = fdef.name
            if fname not in raw and fname not in _REQUIRED.get(table, set()):
                default = fdef.default
                if default is not None:
                    defaults.append((f"{table}.{fname}", default))
        values[table] = got

    if not problems:
        from fricoll.core.scenario_scene import check_scenario, scenario_defaults
        from fricoll.core.section_scene import check_section, section_defaults

        check_scenario(values, source, problems)
        if not problems and not values["scenario"]:
            check_section(values, source, problems)
        if not problems:
            implied = section_defaults(values) if not values["scenario"] else []
            for table, key, value in implied + scenario_defaults(values):
                values[table][key] = value
                defaults = [d for d in defaults if d[0] != f"{table}.{key}"]
                defaults.append((f"{table}.{key}", value))
    if not problems:
        _check_physics(values, source, problems, warnings)
    if problems:
        raise SceneError(source, problems)
    if "friction_coefficient" not in values["model"]:
        defaults.append(
            (
                "model.friction_coefficient",
                k_of(Material(**values["material"]), Model(**values["model"])),
            )
        )
    scene = Scene(
        name=name,
        material=Material(**values["material"]),
        model=Model(**values["model"]),
        channel=Channel(**values["channel"]),
        boundary_layer=BoundaryLayer(**values["boundary_layer"]),
        mesh=Mesh(**values["mesh"]),
        solver=Solver(**values["solver"]),
        scenario=Scenario(**values["scenario"]),
        source=source,
        defaults_used=tuple(defaults),
    )
    problems.extend(derived_problems(scene))
    if problems:
        raise SceneError(source, problems)
    warnings.extend(_soft_warnings(scene))
    return Scene(**{**scene.__dict__, "warnings": tuple(warnings)})


def _check_physics(
    values: dict[str, dict[str, Any]], source: str, problems: list[str], warnings: list[str]
) -> None:
    mat = Material(**values["material"])
    model = Model(**values["model"])
    chan = Channel(**values["channel"])

    def bad(key: str, value: Any, allowed: str, reason: str) -> None:
        problems.append(f"{source}: {key} = {_fmt(value)}: allowed {allowed} ({reason})")

    if mat.particle_density <= mat.fluid_density:
        bad(
            "[material] particle_density",
            mat.particle_density,
            f"> fluid_density = {mat.fluid_density:g} kg/m^3",
            "particles lighter than or as light as the fluid float: no granular pressure",
        )
    if not 0.0 < mat.solid_fraction < mat.random_close_packing:
        bad(
            "[material] solid_fraction",
            mat.solid_fraction,
            f"(0, {mat.random_close_packing:g})",
            f"at or above random close packing phi_m = {mat.random_close_packing:g} "
            "([material] random_close_packing) the particles are jammed and cannot shear"
            if mat.solid_fraction > 0
            else "a suspension holds particles",
        )
    needs = {"viscosity": ("newtonian", "bingham"), "yield_stress": ("bingham",)}
    for key, closures in needs.items():
        value = getattr(model, key)
        if model.closure in closures and value is None:
            problems.append(
                f"{source}: [model] {key}: missing (required, float, for [model] closure = "
                f"{model.closure!r})"
            )
        elif model.closure not in closures and value is not None:
            bad(
                f"[model] {key}",
                value,
                f"only with [model] closure = {' or '.join(repr(c) for c in closures)}",
                f"closure = {model.closure!r} does not use it: the stress is "
                + (
                    "eta gammadot alone"
                    if model.closure == "newtonian"
                    else "granular, set by A, C, friction or mu(I)"
                ),
            )
    if model.closure == "mu-i" and not model.mu_2 > model.mu_s:
        bad(
            "[model] mu_2",
            model.mu_2,
            f"> mu_s = {model.mu_s:g}",
            "mu(I) rises from mu_s at I = 0 to mu_2 at large I",
        )
    if chan.depth < MIN_DEPTH_DIAMETERS * mat.particle_diameter:
        bad(
            "[channel] depth",
            chan.depth,
            f">= {MIN_DEPTH_DIAMETERS:g} x [material] particle_diameter = "
            f"{MIN_DEPTH_DIAMETERS * mat.particle_diameter:g} m",
            "a flow a couple of particles deep has no velocity profile across its depth "
            "(below 10 diameters it is already a thin, collisional flow: see the warning)",
        )
    if problems:
        return
    if values["scenario"].get("kind") in ("collapse", "flume"):
        return  # a horizontal bed, a surge: no steady window (fricoll.core.scenario_scene)
    if model.closure in VISCOUS_CLOSURES:
        _check_viscous(model, chan, mat, bad)
        return
    window = steady_window(mat, model, k_of(mat, model))
    lo, hi = window
    # mu(I) reaches mu_2 only as I -> infinity: its window is open at theta_2
    mu_i = model.closure == "mu-i"
    if not (lo < chan.slope and (chan.slope < hi if mu_i else chan.slope <= hi)):
        label = "theta1, theta2" if model.closure != "mu-i" else "theta_s, theta_2"
        if chan.slope <= lo:
            why = (
                f"{chan.slope:g} deg is at or below {label.split(', ')[0]} = {lo:.4g} deg: "
                "an immature sliding flow (the shear stress does not exceed the Coulomb "
                "yield stress, no steady shear flow)"
                + (
                    "; a horizontal bed is for a [scenario] kind = 'collapse'"
                    if chan.slope == 0
                    else ""
                )
            )
        else:
            why = (
                f"{chan.slope:g} deg is above {label.split(', ')[1]} = {hi:.4g} deg: "
                "a splashing flow (the granular pressure would be negative: the flow is "
                "collisional, not frictional-collisional)"
            )
            if model.closure == "mu-i":
                why = (
                    f"{chan.slope:g} deg is at or above theta_2 = {hi:.4g} deg: mu(I) cannot "
                    "balance the driving stress, the flow accelerates"
                )
        drivers = (
            "[model] mu_s, mu_2"
            if mu_i
            else "[model] friction_coefficient (or [material] friction_angle), A, C"
        )
        bad(
            "[channel] slope",
            chan.slope,
            f"({lo:.4g}, {hi:.4g}{')' if mu_i else ']'} deg ({label})",
            f"{why}; the window of [model] closure = {model.closure!r} follows from {drivers} "
            "and [material] particle_density, fluid_density, solid_fraction",
        )


def _check_viscous(model: Model, chan: Channel, mat: Material, bad: Any) -> None:
    """A Bingham layer flows only if its bed stress rho g sin(theta) h exceeds tau_y."""
    if model.closure != "bingham" or model.yield_stress is None:
        return
    bed = mat.mixture_density * chan.gravity * math.sin(chan.theta) * chan.depth
    if not model.yield_stress < bed:
        bad(
            "[model] yield_stress",
            model.yield_stress,
            f"< the bed shear stress rho g sin(theta) h = {bed:.6g} Pa",
            "at or above it the whole layer is rigid: no flow to compare with; the bed stress "
            "follows from [channel] depth, slope, gravity and [material] particle_density, "
            "fluid_density, solid_fraction",
        )


def k_of(mat: Material, model: Model) -> float:
    """Friction coefficient k [-]: ``model.friction_coefficient`` if given, else
    tan(friction_angle). The one implementation; :attr:`Scene.friction_coefficient` calls it."""
    if model.friction_coefficient is not None:
        return model.friction_coefficient
    return math.tan(math.radians(mat.friction_angle))


def steady_window(mat: Material, model: Model, k: float) -> tuple[float, float]:
    """(lower, upper) slope of steady uniform flow [deg] for the scene's closure (eq 33)."""
    ratio = mat.buoyant_density / mat.mixture_density
    if model.closure == "mu-i":
        return (
            math.degrees(math.atan(model.mu_s * ratio)),
            math.degrees(math.atan(model.mu_2 * ratio)),
        )
    t1, t2 = th.critical_tangents(ratio, model.A, model.C, k)
    return math.degrees(math.atan(float(t1))), math.degrees(math.atan(float(t2)))


def mid_depth_coulomb_number(scene: Scene) -> float:
    """Local Coulomb number at y = h/2 [-] (Gamma = sqrt(g/R), Sigma = rho g h/2)."""
    m = scene.material
    h = scene.channel.depth
    return float(
        th.local_coulomb_number(0.5 * h, h, m.particle_density, m.mixture_density, m.radius)
    )


def _soft_warnings(scene: Scene) -> list[str]:
    out: list[str] = []
    if scene.scenario.kind in ("collapse", "flume"):  # the steady-flow warnings do not apply
        return out
    m, c = scene.material, scene.channel
    h_over_r = c.depth / m.radius
    if h_over_r < THIN_FLOW_H_OVER_R:
        out.append(
            f"[channel] depth = {c.depth:g} m gives h/R = {h_over_r:.3g} < "
            f"{THIN_FLOW_H_OVER_R:g}: a thin flow is collisional rather than "
            "frictional-collisional (paper, section V)"
        )
    if scene.model.closure in VISCOUS_CLOSURES:
        return _mesh_and_solver_warnings(scene, out)
    if m.solid_fraction < m.percolation_threshold:
        out.append(
            f"[material] solid_fraction = {m.solid_fraction:g} is below the percolation "
            f"threshold {m.percolation_threshold:g}: no lasting contact network, friction "
            "may not carry the load"
        )
    nco = mid_depth_coulomb_number(scene)
    if abs(math.log10(nco)) > COULOMB_DECADES:
        out.append(
            f"mid-depth Coulomb number N_Co(h/2) = {nco:.3g} is more than "
            f"{COULOMB_DECADES:g} decades from 1: the frictional-collisional closure is "
            "meant for N_Co = O(1)"
        )
    deficit = viscous_discharge_deficit(scene)
    if deficit > VISCOUS_DEFICIT_WARNING:
        out.append(
            f"[material] fluid_viscosity = {m.fluid_viscosity:g} Pa s: the interstitial viscous "
            f"stress, which eq (31) neglects, lowers the discharge by about {100 * deficit:.2g} % "
            "(1.198 delta/h, delta = sqrt(mu R/(B rho V))); OpenFOAM keeps it"
            + (
                f"; above {100 * VISCOUS_DEFICIT_ERROR:g} % eq (31) does not describe the "
                "flow and a run is refused"
                if deficit > VISCOUS_DEFICIT_ERROR
                else ""
            )
        )
    return _mesh_and_solver_warnings(scene, out)


def _mesh_and_solver_warnings(scene: Scene, out: list[str]) -> list[str]:
    if scene.mesh.cells > MESH_WARNING_CELLS:
        out.append(
            f"[mesh] cells = {scene.mesh.cells} is far beyond what the 1-D column needs "
            f"(more than {MESH_WARNING_CELLS}): the default cells = {Mesh().cells} already "
            "brings the discretisation error below 1e-6 (docs/benchmarks.md); suggested "
            f"cells = {Mesh().cells}"
        )
    sol = scene.solver
    if sol.linearization == "newton" and sol.relaxation < 1.0:
        out.append(
            f"[solver] relaxation = {sol.relaxation:g} < 1 with the newton linearization: the "
            "iterations grow like cells^2 (1 - relaxation)/relaxation (docs/benchmarks.md); "
            "raise max_iterations or use 1"
        )
    return out


VISCOUS_DEFICIT_WARNING = 5e-3  # warn above a 0.5 % discharge deficit from the fluid viscosity
MESH_WARNING_CELLS = 20000  # warn above: 30x the default mesh, whose error is already < 1e-6


def viscous_discharge_deficit(scene: Scene) -> float:
    """Estimated relative discharge deficit from the fluid viscosity, 1.198 delta/h [-].

    delta = sqrt(mu R/(B rho V)) is where the fluid stress mu V/s equals the collisional stress
    B rho s V^2/R (s = h - y) of the frictional-collisional law (docs/benchmarks.md); 0 for the
    other closures.
    """
    if scene.model.closure != "frictional-collisional":
        return 0.0
    m, c, mod = scene.material, scene.channel, scene.model
    ratio = m.buoyant_density / m.mixture_density
    V = float(th.velocity_scale(mod.A, m.radius, c.gravity, c.theta, k_of(m, mod), ratio))
    if not V > 0:  # NaN below theta1
        return 0.0
    delta = math.sqrt(m.fluid_viscosity * m.radius * mod.A**2 / (m.mixture_density * V))
    return 1.198 * delta / c.depth


def check_runnable(scene: Scene) -> None:
    """Raise :class:`SceneError` if :func:`run_problems` finds any: call before a run starts."""
    problems = run_problems(scene)
    if problems:
        raise SceneError(scene.source, problems)


# --- derived numbers --------------------------------------------------------------------------

#: magnitudes every derived number must lie within: OpenFOAM reads dictionaries as doubles, and
#: a product or quotient of two such numbers must stay a normal double (about 1e-308 ... 1e308)
DERIVED_MIN = 1e-200
DERIVED_MAX = 1e200

_DENSITIES = ("[material] particle_density", "fluid_density", "solid_fraction")
_SLOPE = ("[channel] slope", "gravity")
_FRICTION = ("[model] friction_coefficient (or [material] friction_angle)",)


#: the largest collapse mesh fricoll writes (cells)
MAX_COLLAPSE_CELLS = 4_000_000


def _adder(out: list[tuple[str, str, float, tuple[str, ...]]]) -> Any:
    """``add(name, unit, fn, keys)``: append (name, unit, fn(), keys) to ``out``, NaN when
    ``fn`` raises an arithmetic or value error."""

    def add(name: str, unit: str, fn: Any, keys: tuple[str, ...]) -> None:
        try:
            value = float(fn())
        except (ArithmeticError, ValueError):
            value = math.nan
        out.append((name, unit, value, keys))

    return add


def _add_densities(add: Any, m: Material) -> None:
    """The material's derived numbers every case uses: rho, rho', rho'/rho, mu/rho."""
    add("mixture density rho", "kg/m^3", lambda: m.mixture_density, _DENSITIES)
    add("buoyant density rho'", "kg/m^3", lambda: m.buoyant_density, _DENSITIES)
    add("rho'/rho", "-", lambda: m.buoyant_density / m.mixture_density, _DENSITIES)
    add(
        "fluid kinematic viscosity mu/rho",
        "m^2/s",
        lambda: m.fluid_viscosity / m.mixture_density,
        ("[material] fluid_viscosity", *_DENSITIES),
    )


def _collapse_derived_values(scene: Scene) -> list[tuple[str, str, float, tuple[str, ...]]]:
    """(name, unit, value, input keys) of the numbers a collapse's case uses: its densities,
    scales (sqrt(g H0^3), sqrt(g/H0)), the cap and floor, the cell counts."""
    m, c, s, sc = scene.material, scene.channel, scene.solver, scene.scenario
    h0, l0 = c.depth, sc.column_length or math.nan
    geo = ("[channel] depth", "[scenario] column_length", "cell_size")
    out: list[tuple[str, str, float, tuple[str, ...]]] = []
    add = _adder(out)

    with np.errstate(all="ignore"), warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore")
        _add_densities(add, m)
        g = ("[channel] gravity", "[channel] depth")
        add(
            "viscosity cap x sqrt(g H0^3)",
            "m^2/s",
            lambda: s.viscosity_cap * math.sqrt(c.gravity * h0**3),
            (*g, "[solver] viscosity_cap"),
        )
        add(
            "shear-rate floor x sqrt(g/H0)",
            "1/s",
            lambda: s.regularization * math.sqrt(c.gravity / h0),
            (*g, "[solver] regularization"),
        )
        add("free-fall time sqrt(H0/g)", "s", lambda: math.sqrt(h0 / c.gravity), g)
        if sc.kind == "collapse":
            add("aspect ratio H0/L0", "-", lambda: h0 / l0, geo[:2])
    return out


def _derived_values(scene: Scene) -> list[tuple[str, str, float, tuple[str, ...]]]:
    """(name, unit, value, input keys that drive it) of every number the case or theory uses.

    Computed with the theory's own functions; a value that cannot be computed is NaN.
    """
    from fricoll.core.mu_i import bagnold_flow
    from fricoll.core.numerics import discharge_tolerance, residual_tolerance, shear_rate_floor
    from fricoll.core.reference import graded_faces, reference

    m, c, mod, s, mesh = scene.material, scene.channel, scene.model, scene.solver, scene.mesh
    mu_i = mod.closure == "mu-i"
    viscous = mod.closure in VISCOUS_CLOSURES
    if viscous:
        law: tuple[str, ...] = ("[model] viscosity", "yield_stress")
    elif mu_i:
        law = ("[model] mu_s", "mu_2", "I_0")
    else:
        law = ("[model] A", "C", *_FRICTION)
    flow = (*_DENSITIES, *_SLOPE, "[material] particle_diameter", *law)
    bed = (*flow, "[channel] depth")
    out: list[tuple[str, str, float, tuple[str, ...]]] = []
    add = _adder(out)

    with np.errstate(all="ignore"), warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore")
        _add_densities(add, m)
        add(
            "downslope gravity g sin(theta)", "m/s^2", lambda: c.gravity * math.sin(c.theta), _SLOPE
        )
        add("friction coefficient k", "-", lambda: k_of(m, mod), _FRICTION)
        add("collisional coefficient 1/A^2", "-", lambda: 1.0 / mod.A**2, ("[model] A",))
        if viscous:
            add(
                "kinematic viscosity eta/rho",
                "m^2/s",
                lambda: (mod.viscosity or math.nan) / m.mixture_density,
                ("[model] viscosity", *_DENSITIES),
            )
        elif mu_i:
            b = bagnold_flow(scene)
            add("inertial number I", "-", lambda: b.inertial_number, (*law, *_DENSITIES, *_SLOPE))
            add("Bagnold coefficient c", "1/(m^0.5 s)", lambda: b.c, flow)
        else:
            v = th.velocity_scale(
                mod.A,
                m.radius,
                c.gravity,
                c.theta,
                k_of(m, mod),
                m.buoyant_density / m.mixture_density,
            )
            add("velocity scale V", "m/s", lambda: v, flow)
        try:
            ref = reference(scene)
        except (ArithmeticError, ValueError):
            ref = None
        if ref is None:
            add("discharge q", "m^2/s", lambda: math.nan, bed)
            return out
        add("discharge q", "m^2/s", lambda: ref.discharge, bed)
        add(
            "bed shear stress",
            "Pa",
            lambda: ref.bed_shear_stress,
            (*_DENSITIES, *_SLOPE, "[channel] depth"),
        )
        add("bed shear rate", "1/s", lambda: ref.bed_shear_rate, bed)
        add("bed viscosity tau/(rho gammadot)", "m^2/s", lambda: ref.bed_viscosity, bed)
        add(
            "viscosity cap x bed viscosity",
            "m^2/s",
            lambda: s.viscosity_cap * ref.bed_viscosity,
            (*bed, "[solver] viscosity_cap"),
        )
        add(
            "shear-rate floor",
            "1/s",
            lambda: shear_rate_floor(scene, ref),
            (*bed, "[solver] regularization"),
        )
        add(
            "discharge tolerance",
            "-",
            lambda: discharge_tolerance(scene),
            ("[solver] discharge_tolerance", "[channel] slope", *law),
        )
        add(
            "residual tolerance",
            "-",
            lambda: residual_tolerance(scene),
            ("[solver] tolerance", "[channel] slope", *law),
        )

        def bed_cell() -> float:
            faces = graded_faces(c.depth, mesh.cells, mesh.grading)
            return float(np.min(np.diff(faces)))

        add("smallest cell height", "m", bed_cell, ("[channel] depth", "[mesh] cells", "grading"))
    return out


def derived_problems(scene: Scene) -> list[str]:
    """A problem line for every derived number that is not finite and within
    DERIVED_MIN ... DERIVED_MAX in magnitude (0 counts as out of range: all must be positive)."""
    problems: list[str] = []
    values = (
        _collapse_derived_values(scene)
        if scene.scenario.kind in ("collapse", "flume")  # no steady flow: their own numbers
        else _derived_values(scene)
    )
    for name, unit, value, keys in values:
        if math.isfinite(value) and DERIVED_MIN <= abs(value) <= DERIVED_MAX:
            continue
        problems.append(
            f"{scene.source}: derived {name} = {value:.4g} {unit}: allowed "
            f"{DERIVED_MIN:g} ... {DERIVED_MAX:g} in magnitude (OpenFOAM reads it as a double "
            f"and needs it positive; it follows from {', '.join(keys)}: move one of them "
            "towards its usual value)"
        )
    sc = scene.scenario
    if sc.kind == "collapse" and sc.domain_length and sc.domain_height and sc.cell_size:
        cells = (sc.domain_length / sc.cell_size) * (sc.domain_height / sc.cell_size)
        if not cells <= MAX_COLLAPSE_CELLS:
            problems.append(
                f"{scene.source}: [scenario] cell_size = {sc.cell_size:g}: allowed a value "
                f"giving <= {MAX_COLLAPSE_CELLS:g} cells (here {cells:.3g} over domain_length "
                f"x domain_height = {sc.domain_length:g} x {sc.domain_height:g} m; the defaults "
                "of all three follow [channel] depth and [scenario] column_length)"
            )
    if sc.kind == "flume" and sc.cell_size and sc.cell_height and sc.domain_height:
        length = (sc.channel_length or 0) + (sc.pad_length or 0) + (sc.release_length or 0)
        cells = (length / sc.cell_size) * (sc.domain_height / sc.cell_height)
        if not cells <= MAX_COLLAPSE_CELLS:
            problems.append(
                f"{scene.source}: [scenario] cell_size = {sc.cell_size:g}, cell_height = "
                f"{sc.cell_height:g}: allowed values giving <= {MAX_COLLAPSE_CELLS:g} cells "
                f"(here up to {cells:.3g} over release_length + channel_length + pad_length = "
                f"{length:g} m of bed and domain_height = {sc.domain_height:g} m; the cells' "
                "defaults follow [channel] depth)"
            )
    return problems


#: above this estimated fluid-viscosity discharge deficit eq (31) no longer describes the flow
VISCOUS_DEFICIT_ERROR = 0.5


def run_problems(scene: Scene) -> list[str]:
    """Problems that make an OpenFOAM run of a valid scene meaningless (empty if none).

    The analytic theory of such a scene is still computed (``fricoll theory`` warns), but a run
    validated against eq (31) would compare two different flows: see docs/scenes.md.
    """
    if scene.scenario.kind in ("collapse", "flume"):  # against experiments, not eq (31)
        return []
    deficit = viscous_discharge_deficit(scene)
    if not deficit > VISCOUS_DEFICIT_ERROR:
        return []
    m = scene.material
    return [
        f"{scene.source}: [material] fluid_viscosity = {_fmt(m.fluid_viscosity)}: allowed a value "
        f"with an estimated viscous discharge deficit <= {100 * VISCOUS_DEFICIT_ERROR:g} % "
        f"(here about {100 * deficit:.3g} %: the interstitial fluid, which eq (31) neglects, "
        "carries the stress over much of the depth, so eq (31) does not describe the flow; "
        "the deficit 1.198 delta/h, delta = sqrt(mu R/(B rho V)), grows with fluid_viscosity "
        "and particle_diameter, falls with [channel] depth, and follows [channel] slope, "
        "gravity, [model] A, friction_coefficient (or friction_angle) and [material] "
        "particle_density, fluid_density, solid_fraction through rho and V)"
    ]


MAX_SCENE_BYTES = 1 << 20  #: a scene file is at most 1 MiB (a real one is under 2 kB)


def printable(text: str) -> str:
    """``text`` if printable, else with every unprintable character escaped as ``repr`` does
    (``\\n``, ``\\x1b``, ...), so it fits on one line of a file or message."""
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


def _read_scene_file(p: Path, shown: str) -> str:
    """The text of a regular file of at most MAX_SCENE_BYTES, without blocking on FIFOs."""

    def fail(why: str) -> SceneError:
        return SceneError(shown, [f"{shown}: cannot read the file ({why})"])

    kinds = {
        stat.S_IFDIR: "a directory",
        stat.S_IFIFO: "a FIFO",
        stat.S_IFCHR: "a character device",
        stat.S_IFBLK: "a block device",
        stat.S_IFSOCK: "a socket",
    }

    def check(st: os.stat_result) -> None:
        if not stat.S_ISREG(st.st_mode):
            kind = kinds.get(stat.S_IFMT(st.st_mode), "not a regular file")
            raise fail(f"{kind}: a scene must be a regular file")
        if st.st_size > MAX_SCENE_BYTES:
            raise fail(f"{st.st_size} bytes: a scene file is at most {MAX_SCENE_BYTES} bytes")

    try:
        check(os.stat(p))  # before opening: opening a device or FIFO can block or act
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise fail(exc.strerror or str(exc)) from None
    try:
        check(os.fstat(fd))  # the file opened is the file checked
        chunks: list[bytes] = []
        size = 0
        while size <= MAX_SCENE_BYTES:
            chunk = os.read(fd, MAX_SCENE_BYTES + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise fail(exc.strerror or str(exc)) from None
    finally:
        os.close(fd)
    if size > MAX_SCENE_BYTES:
        raise fail(f"more than {MAX_SCENE_BYTES} bytes: a scene file is at most that")
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f"not UTF-8 text: {exc.reason} at byte {exc.start}") from None


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene TOML file (a regular file of at most 1 MiB)."""
    p = Path(path)
    shown = printable(str(p))
    text = _read_scene_file(p, shown)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(shown, [f"{shown}: not valid TOML: {printable(str(exc))}"]) from None
    except RecursionError:  # deeply nested arrays or inline tables
        raise SceneError(shown, [f"{shown}: not valid TOML: nested too deeply"]) from None
    return parse_scene(data, source=shown)


def default_scene_text() -> str:
    """The TOML of the embedded default scene."""
    from fricoll.base.resources import DEFAULT_SCENE, example_scenes

    return example_scenes()[DEFAULT_SCENE].read_text(encoding="utf-8")


def default_scene() -> Scene:
    """The embedded default scene (glass beads in water on a 25 degree chute)."""
    return parse_scene(tomllib.loads(default_scene_text()), source="<default scene>")


def scene_to_toml(scene: Scene) -> str:
    """TOML text with every resolved key, so a case can say what made it."""
    d = scene.to_dict()
    lines = [
        f"# fricoll scene, every default resolved (source: {printable(scene.source)})",
        f"name = {_toml_value(d['name'])}",
    ]
    for table in (t for t in TABLES if t in d):
        lines.append("")
        lines.append(f"[{table}]")
        for key, value in d[table].items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))
