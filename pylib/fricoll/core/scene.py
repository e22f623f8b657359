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
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from fricoll.base.errors import SceneError
from fricoll.core import theory as th

GRAVITY = 9.81  # m/s^2
RANDOM_CLOSE_PACKING = 0.635  # phi_m for monodisperse spheres (paper, section I)
PERCOLATION_THRESHOLD = 0.52  # phi_c ~ pi/6 for spheres (paper, section I)
THIN_FLOW_H_OVER_R = 20.0  # below: collisional rather than frictional-collisional (section V)
COULOMB_DECADES = 2.0  # warn when the mid-depth Coulomb number is outside 10^(+-2)

CLOSURES = ("frictional-collisional", "mu-i")
RADIAL_DISTRIBUTIONS = ("carnahan-starling", "lun-savage")
LINEARIZATIONS = ("newton", "picard")
INITIAL_FIELDS = ("rest", "theory", "twice-theory")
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


@dataclass(frozen=True)
class Channel:
    """Inclined rough channel, infinitely wide."""

    slope: float  #: theta [deg]
    depth: float  #: h [m]
    gravity: float = GRAVITY  #: g [m/s^2]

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
    """1-D column of the uniform channel (blockMesh)."""

    cells: int = 640  #: cells across the depth (default from docs/benchmarks.md)
    grading: float = 0.2  #: top-cell height / bed-cell height (< 1 refines the free surface)


@dataclass(frozen=True)
class Solver:
    """Numerical settings of the OpenFOAM run."""

    linearization: str = "newton"  #: "newton" (tangent viscosity) or "picard" (secant)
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
class Scene:
    """A validated scene. ``defaults_used`` maps each defaulted key to its value."""

    name: str
    material: Material
    model: Model
    channel: Channel
    boundary_layer: BoundaryLayer = field(default_factory=BoundaryLayer)
    mesh: Mesh = field(default_factory=Mesh)
    solver: Solver = field(default_factory=Solver)
    source: str = "<dict>"
    warnings: tuple[str, ...] = ()
    defaults_used: tuple[tuple[str, Any], ...] = ()

    @property
    def friction_coefficient(self) -> float:
        """k [-]: model.friction_coefficient or tan(friction_angle)."""
        if self.model.friction_coefficient is not None:
            return self.model.friction_coefficient
        return math.tan(math.radians(self.material.friction_angle))

    def to_dict(self) -> dict[str, Any]:
        """Every key with its resolved value (defaults filled in), as TOML tables."""
        out: dict[str, Any] = {"name": self.name}
        for table in TABLES:
            values = asdict(getattr(self, table))
            out[table] = {k: v for k, v in values.items() if v is not None}
        return out

    def replace(self, **tables: dict[str, Any]) -> Scene:
        """A new validated scene with some keys changed, e.g. ``replace(mesh={"cells": 40})``."""
        data = self.to_dict()
        for table, values in tables.items():
            if table == "name":
                data["name"] = values
            else:
                data.setdefault(table, {}).update(values)
        return parse_scene(data, source=self.source)


# --- key specifications ----------------------------------------------------------------------

# (type, required, check) ; check(value, values_so_far) -> None or (allowed range, reason)
_Check = Any

TABLES = ("material", "model", "channel", "boundary_layer", "mesh", "solver")
_CLASSES = {
    "material": Material,
    "model": Model,
    "channel": Channel,
    "boundary_layer": BoundaryLayer,
    "mesh": Mesh,
    "solver": Solver,
}
_REQUIRED_TABLES = ("material", "channel")


def _positive(reason: str) -> _Check:
    return lambda v: None if v > 0 else ("> 0", reason)


def _between(lo: float, hi: float, reason: str, lo_open=True, hi_open=True) -> _Check:
    def check(v: float):
        ok_lo = v > lo if lo_open else v >= lo
        ok_hi = v < hi if hi_open else v <= hi
        if ok_lo and ok_hi:
            return None
        return (f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}", reason)

    return check


def _choice(options: tuple[str, ...]) -> _Check:
    return lambda v: None if v in options else (" | ".join(options), "a fixed vocabulary")


_NUM = float
_SPEC: dict[str, dict[str, tuple[type, _Check | None]]] = {
    "material": {
        "particle_density": (_NUM, _positive("a density is positive")),
        "fluid_density": (_NUM, _positive("a density is positive (air for a dry flow)")),
        "fluid_viscosity": (_NUM, _positive("a viscosity is positive")),
        "particle_diameter": (_NUM, _positive("a particle has a size")),
        "solid_fraction": (_NUM, None),  # checked against random_close_packing below
        "friction_angle": (_NUM, _between(0, 90, "Coulomb friction angle of a granular material")),
        "random_close_packing": (
            _NUM,
            _between(0, 0.7405, "at most the densest sphere packing", hi_open=False),
        ),
        "percolation_threshold": (_NUM, _between(0, 0.7405, "a packing fraction")),
    },
    "model": {
        "A": (_NUM, _positive("dissipation constant of eqs 29-31")),
        "C": (_NUM, _positive("normal-stress constant of eq 32")),
        "friction_coefficient": (_NUM, _positive("Coulomb friction coefficient k")),
        "closure": (str, _choice(CLOSURES)),
        "mu_s": (_NUM, _positive("static friction coefficient of mu(I)")),
        "mu_2": (_NUM, _positive("limiting friction coefficient of mu(I)")),
        "I_0": (_NUM, _positive("inertial-number constant of mu(I)")),
    },
    "channel": {
        "slope": (_NUM, _between(0, 90, "an incline's angle to the horizontal")),
        "depth": (_NUM, _positive("a flowing layer has a depth")),
        "gravity": (_NUM, _positive("gravity pulls the flow down the slope")),
    },
    "boundary_layer": {
        "restitution": (_NUM, _between(0, 1, "coefficient of restitution", hi_open=False)),
        "wall_restitution": (
            _NUM,
            _between(
                0,
                1,
                "coefficient of restitution; the layer's "
                "energy sink f5 ~ 1 - e_w^2 (A7, A11) vanishes at 1",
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
    },
    "solver": {
        "linearization": (str, _choice(LINEARIZATIONS)),
        "unidirectional": (bool, None),
        "relaxation": (_NUM, _between(0, 1, "under-relaxation factor", hi_open=False)),
        "regularization": (_NUM, _between(0, 1, "shear-rate floor relative to the bed shear rate")),
        "viscosity_cap": (
            _NUM,
            _between(
                1, 1e12, "viscosity cap relative to the theory's bed viscosity", lo_open=False
            ),
        ),
        "initial": (str, _choice(INITIAL_FIELDS)),
        "max_iterations": (int, _between(1, 10_000_000, "SIMPLE iterations", lo_open=False)),
        "tolerance": (_NUM, _between(0, 1, "residual target")),
        "discharge_tolerance": (_NUM, _between(0, 1, "relative discharge change")),
        "discharge_checks": (
            int,
            _between(1, 1000, "consecutive steady iterations", lo_open=False, hi_open=False),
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
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}[t]


def _fmt(v: Any) -> str:
    return repr(v) if isinstance(v, str) else f"{v}"


def parse_scene(data: dict[str, Any], source: str = "<dict>") -> Scene:
    """Validate a scene mapping (as read from TOML) into a :class:`Scene`."""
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
        source=source,
        defaults_used=tuple(defaults),
    )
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
            f"at or above random close packing phi_m = {mat.random_close_packing:g} the "
            "particles are jammed and cannot shear"
            if mat.solid_fraction > 0
            else "a suspension holds particles",
        )
    if model.closure == "mu-i" and not model.mu_2 > model.mu_s:
        bad(
            "[model] mu_2",
            model.mu_2,
            f"> mu_s = {model.mu_s:g}",
            "mu(I) rises from mu_s at I = 0 to mu_2 at large I",
        )
    if problems:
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
        bad(
            "[channel] slope",
            chan.slope,
            f"({lo:.4g}, {hi:.4g}{')' if mu_i else ']'} deg ({label})",
            why,
        )


def k_of(mat: Material, model: Model) -> float:
    """Friction coefficient k [-]."""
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
    out = []
    m, c = scene.material, scene.channel
    h_over_r = c.depth / m.radius
    if h_over_r < THIN_FLOW_H_OVER_R:
        out.append(
            f"[channel] depth = {c.depth:g} m gives h/R = {h_over_r:.3g} < "
            f"{THIN_FLOW_H_OVER_R:g}: a thin flow is collisional rather than "
            "frictional-collisional (paper, section V)"
        )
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


def viscous_discharge_deficit(scene: Scene) -> float:
    """Estimated relative discharge deficit from the fluid viscosity, 1.198 delta/h [-].

    delta = sqrt(mu R/(B rho V)) is where the fluid stress mu V/s equals the collisional stress
    B rho s V^2/R (s = h - y) of the frictional-collisional law (docs/benchmarks.md); 0 for mu(I).
    """
    if scene.model.closure == "mu-i":
        return 0.0
    m, c, mod = scene.material, scene.channel, scene.model
    ratio = m.buoyant_density / m.mixture_density
    V = float(th.velocity_scale(mod.A, m.radius, c.gravity, c.theta, k_of(m, mod), ratio))
    if not V > 0:  # NaN below theta1
        return 0.0
    delta = math.sqrt(m.fluid_viscosity * m.radius * mod.A**2 / (m.mixture_density * V))
    return 1.198 * delta / c.depth


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene TOML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(str(p), [f"{p}: cannot read the file ({exc.strerror})"]) from None
    except UnicodeDecodeError as exc:
        raise SceneError(
            str(p),
            [f"{p}: cannot read the file (not UTF-8 text: {exc.reason} at byte {exc.start})"],
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(str(p), [f"{p}: not valid TOML: {exc}"]) from None
    return parse_scene(data, source=str(p))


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
        f"# fricoll scene, every default resolved (source: {scene.source})",
        f"name = {_toml_value(d['name'])}",
    ]
    for table in TABLES:
        lines.append("")
        lines.append(f"[{table}]")
        for key, value in d[table].items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))
