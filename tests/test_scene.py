"""Scene validation: every error path of parse_scene / load_scene and its message, the soft
warnings, defaults and the TOML round trip."""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import re
import tomllib
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pytest

from fricoll.base.errors import SceneError
from fricoll.core.scene import (
    Mesh,
    Model,
    Scene,
    Solver,
    check_runnable,
    default_scene,
    default_scene_text,
    derived_problems,
    load_scene,
    parse_scene,
    run_problems,
    scene_to_toml,
    steady_window,
)

SCENES = Path(__file__).resolve().parents[1] / "scenes"
SRC = "chute.toml"

# glass beads in water: rho = 0.6 * 2500 + 0.4 * 1000 = 1900, rho' = 0.6 * 1500 = 900,
# k = tan 30 deg; theta1 = atan(k * 9/19) = atan(0.273482) = 15.2953 deg,
# theta2 = atan(9/19 * (1/(1 * 0.5) + k)) = atan(1.220850) = 50.6790 deg
THETA1 = math.degrees(math.atan(math.tan(math.radians(30)) * 900 / 1900))
THETA2 = math.degrees(math.atan(900 / 1900 * (1 / 0.5 + math.tan(math.radians(30)))))
# the same with mu(I) defaults: theta_s = atan(0.38 * 9/19) = 10.204, theta_2 = atan(0.64 * 9/19)
THETA_S = math.degrees(math.atan(0.38 * 900 / 1900))
THETA_MU2 = math.degrees(math.atan(0.64 * 900 / 1900))


def base() -> dict[str, Any]:
    """A minimal valid scene (only the required keys plus A and C)."""
    return {
        "name": "glass-beads",
        "material": {
            "particle_density": 2500.0,
            "fluid_density": 1000.0,
            "fluid_viscosity": 1e-3,
            "particle_diameter": 3e-3,
            "solid_fraction": 0.6,
            "friction_angle": 30.0,
        },
        "model": {"A": 1.0, "C": 0.5},
        "channel": {"slope": 25.0, "depth": 0.1},
    }


def with_(table: str | None = None, **kv: Any) -> dict[str, Any]:
    d = copy.deepcopy(base())
    if table is None:
        d.update(kv)
    else:
        d.setdefault(table, {}).update(kv)
    return d


def problems(data: dict[str, Any]) -> list[str]:
    with pytest.raises(SceneError) as err:
        parse_scene(data, source=SRC)
    exc = err.value
    assert exc.source == SRC
    assert str(exc).startswith(f"invalid scene {SRC}:")
    for p in exc.problems:
        assert p.startswith(f"{SRC}: ")  # every line names the file
        assert f"  - {p}" in str(exc)
    return exc.problems


def one(data: dict[str, Any]) -> str:
    probs = problems(data)
    assert len(probs) == 1, probs
    return probs[0]


def numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]


def has_number(text: str, value: float, rel: float = 1e-3) -> bool:
    return any(math.isclose(x, value, rel_tol=rel) for x in numbers(text))


# --- valid scenes -----------------------------------------------------------------------------
def test_minimal_scene_and_defaults() -> None:
    s = parse_scene(base(), source=SRC)
    assert isinstance(s, Scene) and s.name == "glass-beads" and s.source == SRC
    assert s.warnings == ()
    assert s.material.radius == 1.5e-3
    assert s.material.mixture_density == 1900.0 and s.material.buoyant_density == 900.0
    assert math.isclose(s.channel.theta, 25 * math.pi / 180)
    d = dict(s.defaults_used)
    expected = {
        "material.random_close_packing": 0.635,
        "material.percolation_threshold": 0.52,
        "model.closure": "frictional-collisional",
        "model.mu_s": 0.38,
        "model.mu_2": 0.64,
        "model.I_0": 0.3,
        "channel.gravity": 9.81,
        "boundary_layer.restitution": 0.9,
        "boundary_layer.wall_restitution": 0.9,
        "boundary_layer.radial_distribution": "carnahan-starling",
    }
    for key, value in expected.items():
        assert d[key] == value, key
    # the numerical tables (OpenFOAM run settings): every key defaulted, with its declared value
    for table, cls in (("mesh", Mesh), ("solver", Solver)):
        for key, value in asdict(cls()).items():
            if value is None:  # the section keys: resolved only for a cross-section
                assert f"{table}.{key}" not in d, key
                continue
            assert d[f"{table}.{key}"] == value, key
    # k defaults to tan(friction_angle) and is reported as a default too
    assert math.isclose(d["model.friction_coefficient"], 1 / math.sqrt(3), rel_tol=1e-12)
    assert math.isclose(s.friction_coefficient, 1 / math.sqrt(3), rel_tol=1e-12)
    # given keys are not defaults, and nothing else is
    assert "model.A" not in d and "channel.slope" not in d
    optional = (
        {
            f"{table}.{key}"
            for table, values in s.to_dict().items()
            if table != "name"
            for key in values
        }
        - {f"material.{k}" for k in base()["material"]}
        - {"model.A", "model.C", "channel.slope", "channel.depth"}
    )
    assert set(d) == optional | {"model.friction_coefficient"}


def test_given_keys_are_not_defaults_and_ints_become_floats() -> None:
    s = parse_scene(
        with_("model", friction_coefficient=0.2)
        | {"channel": {"slope": 25, "depth": 1, "gravity": 10}},
        source=SRC,
    )
    d = dict(s.defaults_used)
    assert "model.friction_coefficient" not in d and "channel.gravity" not in d
    assert s.friction_coefficient == 0.2
    assert isinstance(s.channel.depth, float) and s.channel.depth == 1.0
    assert isinstance(s.channel.gravity, float)


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.toml")), ids=lambda p: p.name)
def test_bundled_scenes_load_clean(path: Path) -> None:
    s = load_scene(path)
    assert s.source == str(path)
    if path.name in {"glass-beads-water.toml", "dry-sand-chute.toml", "debris-flow.toml"}:
        assert s.warnings == ()  # thick, dense, N_Co = O(1e-2)


def test_default_scene_matches_shipped_file() -> None:
    s = default_scene()
    assert s.source == "<default scene>"
    assert s.to_dict() == load_scene(SCENES / "glass-beads-water.toml").to_dict()
    assert "glass-beads-water" in default_scene_text()


def test_toml_round_trip_and_replace(tmp_path: Path) -> None:
    s = default_scene()
    text = scene_to_toml(s)
    again = parse_scene(tomllib.loads(text), source="again")
    assert again.to_dict() == s.to_dict()
    # every key is written out but k, which stays "tan(friction_angle)" unless given
    assert [k for k, _ in again.defaults_used] == ["model.friction_coefficient"]
    f = tmp_path / "s.toml"
    f.write_text(text)
    assert load_scene(f).to_dict() == s.to_dict()
    r = s.replace(mesh={"cells": 40}, name="other")
    assert r.mesh.cells == 40 and r.name == "other" and r.channel == s.channel
    with pytest.raises(SceneError, match="slope"):
        s.replace(channel={"slope": 80.0})


# --- structure --------------------------------------------------------------------------------
def test_unknown_top_level_key() -> None:
    p = one(with_(materials={"x": 1}))
    assert "materials" in p and "unknown key" in p
    assert "material" in p.split("allowed", 1)[1] and "channel" in p


def test_unknown_key_in_a_table() -> None:
    p = one(with_("material", density=2500.0))
    assert "[material] density = 2500.0" in p and "unknown key" in p
    assert "particle_density" in p and "solid_fraction" in p  # the allowed keys


def test_missing_keys_are_all_reported() -> None:
    d = base()
    del d["material"]["particle_density"]
    del d["channel"]["depth"]
    probs = problems(d)
    assert len(probs) == 2
    assert any("[material] particle_density: missing" in p and "required" in p for p in probs)
    assert any("[channel] depth: missing" in p for p in probs)


def test_missing_table() -> None:
    d = base()
    del d["channel"]
    probs = problems(d)
    assert any("[channel]: missing table" in p for p in probs)
    assert any("[channel] slope: missing" in p for p in probs)
    assert any("[channel] depth: missing" in p for p in probs)
    # [model] is optional
    d = base()
    del d["model"]
    assert parse_scene(d).model.A == 1.0


def test_missing_name() -> None:
    d = base()
    del d["name"]
    p = one(d)
    assert "name: missing" in p


def test_table_that_is_not_a_table() -> None:
    p = one(with_(model=3))
    assert "[model] = 3" in p and "a table" in p


# --- types ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("table", "key", "value", "allowed", "got"),
    [
        ("channel", "slope", "25", "a number", "str"),
        ("channel", "slope", True, "a number", "bool"),
        ("material", "particle_density", [2500.0], "a number", "list"),
        ("mesh", "cells", 80.0, "an integer", "float"),
        ("mesh", "cells", True, "an integer", "bool"),
        ("mesh", "cells", "80", "an integer", "str"),
        ("model", "closure", 3, "a string", "int"),
        ("boundary_layer", "radial_distribution", False, "a string", "bool"),
    ],
)
def test_wrong_types(table: str, key: str, value: Any, allowed: str, got: str) -> None:
    p = one(with_(table, **{key: value}))
    assert f"[{table}] {key} = " in p
    assert repr(value) in p or str(value) in p
    assert f"allowed {allowed}" in p and f"wrong type {got}" in p


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_non_finite_numbers(value: float) -> None:
    p = one(with_("channel", depth=value))
    assert "[channel] depth" in p and str(value) in p and "finite" in p


def test_non_finite_from_toml(tmp_path: Path) -> None:
    f = tmp_path / "inf.toml"
    f.write_text(scene_to_toml(default_scene()).replace("slope = 25.0", "slope = inf"))
    with pytest.raises(SceneError) as err:
        load_scene(f)
    assert str(f) in str(err.value) and "[channel] slope = inf" in str(err.value)
    assert "finite" in str(err.value)


def test_integer_too_large_for_a_float() -> None:
    p = one(with_("channel", depth=10**400))
    assert "[channel] depth" in p and "finite" in p and "too large" in p


def test_integer_too_large_for_a_float_in_a_list_is_a_scene_error() -> None:
    """In the lists of numbers too (found by tests/test_scene_fuzz.py: OverflowError)."""
    flume = tomllib.loads((SCENES / "usgs-flume.toml").read_text())
    flume["scenario"]["gauges"] = [32.0, 10**400]
    with pytest.raises(SceneError, match=r"\[scenario\] gauges = .*increasing finite numbers"):
        parse_scene(flume, source="s.toml")
    p = one(with_("channel", section=[[0.0, 1.0], [1.0, 10**400], [2.0, 1.0]]))
    assert "[channel] section" in p and "finite" in p


# --- ranges and physics -----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("table", "key", "value", "allowed", "reason"),
    [
        ("material", "particle_diameter", 0.0, "[1e-07, 10] m", "a particle has a size"),
        ("material", "particle_diameter", -3e-3, "[1e-07, 10] m", "a particle has a size"),
        ("material", "particle_diameter", 1e-300, "[1e-07, 10] m", "a particle has a size"),
        ("material", "particle_diameter", 1e300, "[1e-07, 10] m", "a particle has a size"),
        ("material", "particle_density", 0.0, "[0.001, 100000] kg/m^3", "density is positive"),
        ("material", "particle_density", -2500.0, "[0.001, 100000] kg/m^3", "density"),
        ("material", "particle_density", 1e6, "[0.001, 100000] kg/m^3", "osmium"),
        ("material", "fluid_density", 0.0, "[0.001, 100000] kg/m^3", "density is positive"),
        ("material", "fluid_density", 1e-320, "[0.001, 100000] kg/m^3", "density is positive"),
        ("material", "fluid_viscosity", 0.0, "[1e-07, 10000] Pa s", "viscosity is positive"),
        ("material", "fluid_viscosity", 1e31, "[1e-07, 10000] Pa s", "viscosity is positive"),
        ("material", "fluid_viscosity", 1e300, "[1e-07, 10000] Pa s", "viscosity is positive"),
        ("channel", "depth", 0.0, "[1e-05, 1000] m", "a flowing layer has a depth"),
        ("channel", "depth", -0.1, "[1e-05, 1000] m", "a flowing layer has a depth"),
        ("channel", "depth", 1e31, "[1e-05, 1000] m", "a flowing layer has a depth"),
        ("channel", "gravity", 0.0, "[0.1, 100] m/s^2", "gravity"),
        ("channel", "gravity", 1e-300, "[0.1, 100] m/s^2", "gravity"),
        ("model", "A", 0.0, "[0.01, 100]", "dissipation constant"),
        ("model", "C", -1.0, "[0.0001, 1e+06]", "normal-stress constant"),
        ("model", "friction_coefficient", 0.0, "[0.01, 100]", "Coulomb friction coefficient"),
        ("model", "I_0", 1e300, "[0.001, 10]", "inertial-number constant"),
        ("model", "mu_s", 1e-310, "[0.01, 10]", "static friction"),
        ("solver", "regularization", 1e-301, "[1e-12, 0.5]", "shear-rate floor"),
        ("solver", "relaxation", 1e-301, "[1e-08, 1]", "under-relaxation"),
        ("solver", "tolerance", 1e-300, "[1e-15, 1)", "round-off"),
    ],
)
def test_values_outside_their_physical_bounds(
    table: str, key: str, value: float, allowed: str, reason: str
) -> None:
    p = one(with_(table, **{key: value}))
    assert f"[{table}] {key} = {value}: allowed {allowed} (" in p and reason in p


@pytest.mark.parametrize(
    ("table", "key", "value", "allowed"),
    [
        ("material", "friction_angle", 90.0, "[1, 85] deg"),
        ("material", "friction_angle", 0.0, "[1, 85] deg"),
        ("material", "random_close_packing", 0.8, "[0.3, 0.7405]"),
        ("material", "random_close_packing", 1e-300, "[0.3, 0.7405]"),
        ("material", "percolation_threshold", 0.0, "[0.1, 0.7405)"),
        ("channel", "slope", 90.0, "[0, 90) deg"),
        ("boundary_layer", "restitution", 1.5, "[0.05, 1]"),
        ("boundary_layer", "restitution", 1e-320, "[0.05, 1]"),
        ("boundary_layer", "wall_restitution", 1.0, "[0.05, 1)"),
        ("mesh", "cells", 3, None),
        ("mesh", "grading", 0.0, None),
        ("solver", "relaxation", 0.0, None),
        ("solver", "max_iterations", 0, None),
    ],
)
def test_out_of_range_values(table: str, key: str, value: float, allowed: str | None) -> None:
    p = one(with_(table, **{key: value}))
    assert f"[{table}] {key} = {value}: allowed " in p
    if allowed is not None:  # mesh and solver ranges belong to the OpenFOAM side
        assert f"allowed {allowed}" in p


def test_bounds_keep_the_extremes_the_studies_use() -> None:
    """Corners of tests/strategies.py and of the stress sweep's axes stay valid scenes."""
    ok = [
        with_("material", fluid_viscosity=1e-7, particle_diameter=1e-4),
        with_("solver", regularization=1e-9, relaxation=1e-6, max_iterations=9_999_999),
        with_("solver", discharge_tolerance=0.5, discharge_checks=1, viscosity_cap=1000.0),
        with_("mesh", cells=1280, grading=0.001),
        with_("channel", depth=30.0),  # h/R = 20000 for the glass beads
        with_("channel", gravity=1.0, slope=25.0),
    ]
    for d in ok:
        parse_scene(d)
    # the widest A, C of the sweep: (0.1, 0.01) and (10, 1e4), slope mid-window
    for A, C in ((0.1, 0.01), (10.0, 1e4), (0.1, 100.0)):
        d = with_("model", A=A, C=C)
        s0 = parse_scene(base())
        lo, hi = steady_window(s0.material, Model(A=A, C=C), s0.friction_coefficient)
        d["channel"]["slope"] = 0.5 * (lo + hi)
        parse_scene(d)


def test_depth_of_at_least_two_particle_diameters() -> None:
    # D = 3 mm: 6 mm is the least depth (a thin-flow warning); a thinner flow is refused
    s = parse_scene(with_("channel", depth=6e-3))
    assert s.channel.depth == 6e-3 and any("thin flow" in w for w in s.warnings)
    p = one(with_("channel", depth=5.9e-3))
    assert "[channel] depth = 0.0059: allowed >= 2 x [material] particle_diameter = 0.006 m" in p
    assert "a couple of particles" in p


def test_derived_numbers_out_of_range_name_their_keys() -> None:
    # the bounds keep every derived number in range, so the check is a safety net: exercise it
    # on scenes built around the validation (dataclasses.replace skips parse_scene)
    ok = parse_scene(base())
    assert derived_problems(ok) == []
    # R = 5e-301 m: V = A sqrt(g R ...) ~ 9e-151 m/s, the bed viscosity tau0/(rho V/h) ~ 4e148
    # m^2/s, times a cap of 1e60 is 4e208, beyond 1e200; V itself is still representable
    tiny = dataclasses.replace(
        ok,
        material=dataclasses.replace(ok.material, particle_diameter=1e-300),
        solver=dataclasses.replace(ok.solver, viscosity_cap=1e60),
    )
    (p,) = derived_problems(tiny)
    assert p.startswith(f"{ok.source}: derived viscosity cap x bed viscosity = 4.478e+208 m^2/s")
    assert "allowed 1e-200 ... 1e+200 in magnitude" in p
    assert "[material] particle_diameter" in p and "[solver] viscosity_cap" in p
    # g = 1e-300 m/s^2: g sin(25 deg) = 4.226e-301
    g0 = dataclasses.replace(ok, channel=dataclasses.replace(ok.channel, gravity=1e-300))
    probs = derived_problems(g0)
    assert any("derived downslope gravity g sin(theta) = 4.226e-301" in p for p in probs)
    assert all("gravity" in p for p in probs)


def test_slopes_within_round_off_of_theta1_cannot_be_run() -> None:
    # one ulp above theta1 the window check passes, but V = A sqrt(g R cos(theta) (tan(theta)
    # - k rho'/rho)) is ~1e-10 m/s: the fluid stress carries the flow, eq (31) does not
    s = parse_scene(base())
    lo, _ = steady_window(s.material, s.model, s.friction_coefficient)
    near = parse_scene(with_("channel", slope=math.nextafter(lo, 90.0)))
    (w,) = near.warnings
    assert "fluid_viscosity" in w and "a run is refused" in w
    (p,) = run_problems(near)
    assert "[material] fluid_viscosity = 0.001: allowed" in p and "[channel] slope" in p
    with pytest.raises(SceneError) as err:
        check_runnable(near)
    assert err.value.problems == [p]
    # 0.25 deg above theta1 (the stress sweep's closest regular axis) is fine
    assert run_problems(parse_scene(with_("channel", slope=lo + 0.25))) == []
    check_runnable(parse_scene(base()))


def test_viscous_deficit_above_half_cannot_be_run() -> None:
    # delta = sqrt(mu R A^2/(rho V)), deficit 1.198 delta/h; glass beads (V = 0.0507108 m/s,
    # rho = 1900, R = 1.5e-3, h = 0.1): mu = 100 Pa s gives 1.198 sqrt(100 * 1.5e-3/(1900 *
    # 0.0507108))/0.1 = 47.3 % (a warning), mu = 200 Pa s gives 66.8 % (refused for a run)
    v = 0.0507108
    assert math.isclose(1.198 * math.sqrt(100 * 1.5e-3 / (1900 * v)) / 0.1, 0.473, rel_tol=2e-3)
    s = parse_scene(with_("material", fluid_viscosity=100.0))
    (w,) = s.warnings
    assert "about 47 %" in w and "refused" not in w
    assert run_problems(s) == []
    s = parse_scene(with_("material", fluid_viscosity=200.0), source=SRC)
    (w,) = s.warnings
    assert "about 67 %" in w and "above 50 % eq (31) does not describe the flow" in w
    (p,) = run_problems(s)
    assert p.startswith(f"{SRC}: [material] fluid_viscosity = 200.0: allowed") and "<= 50 %" in p
    assert "about 66.8 %" in p and "eq (31) does not describe the flow" in p
    assert "[channel] depth" in p
    # the stress sweep's closest approach to theta1 (1e-8 deg, water, h/R = 200) stays runnable
    d = with_("channel", depth=0.3)
    d["channel"]["slope"] = steady_window(s.material, s.model, s.friction_coefficient)[0] + 1e-8
    assert run_problems(parse_scene(d)) == []


def test_mesh_far_beyond_need_is_a_warning() -> None:
    assert parse_scene(with_("mesh", cells=20000)).warnings == ()
    s = parse_scene(with_("mesh", cells=20001))
    (w,) = s.warnings
    assert "[mesh] cells = 20001" in w and "suggested cells = 640" in w


def test_wall_restitution_one_would_leave_no_layer_energy_sink() -> None:
    p = one(with_("boundary_layer", wall_restitution=1.0))
    assert "1 - e_w^2" in p
    # e = 1 in the layer's momentum (A4, A9) is fine
    assert parse_scene(with_("boundary_layer", restitution=1.0)).boundary_layer.restitution == 1.0


@pytest.mark.parametrize(
    ("table", "key", "options"),
    [
        ("model", "closure", "frictional-collisional | mu-i | newtonian | bingham"),
        ("boundary_layer", "radial_distribution", "carnahan-starling | lun-savage"),
        ("solver", "linearization", "newton | picard"),
        ("solver", "initial", "rest | theory | twice-theory"),
    ],
)
def test_vocabularies(table: str, key: str, options: str) -> None:
    p = one(with_(table, **{key: "$(rm -rf /)"}))
    assert f"[{table}] {key} = '$(rm -rf /)'" in p and options in p


@pytest.mark.parametrize("rho_p", [1000.0, 800.0])
def test_particles_not_heavier_than_the_fluid(rho_p: float) -> None:
    p = one(with_("material", particle_density=rho_p))
    assert f"[material] particle_density = {rho_p}" in p
    assert "> fluid_density = 1000 kg/m^3" in p
    assert "lighter than or as light as the fluid" in p


@pytest.mark.parametrize("phi", [0.635, 0.7])
def test_solid_fraction_at_or_above_random_close_packing(phi: float) -> None:
    p = one(with_("material", solid_fraction=phi))
    assert f"[material] solid_fraction = {phi}" in p and "allowed (0, 0.635)" in p
    assert "random close packing" in p and "0.635" in p and "cannot shear" in p


def test_solid_fraction_against_a_custom_close_packing() -> None:
    p = one(with_("material", solid_fraction=0.61, random_close_packing=0.6))
    assert "solid_fraction = 0.61" in p and "(0, 0.6)" in p and "phi_m = 0.6" in p


@pytest.mark.parametrize("phi", [0.0, -0.1])
def test_solid_fraction_not_positive(phi: float) -> None:
    p = one(with_("material", solid_fraction=phi))
    assert f"solid_fraction = {phi}" in p and "a suspension holds particles" in p


def test_slope_below_theta1_is_immature_sliding() -> None:
    p = one(with_("channel", slope=10.0))
    assert "[channel] slope = 10.0" in p
    assert "immature sliding flow" in p
    assert "theta1" in p and "theta2" in p
    assert has_number(p, THETA1) and has_number(p, THETA2)
    assert math.isclose(THETA1, 15.2953, rel_tol=1e-5)
    assert "Coulomb yield stress" in p


def test_slope_above_theta2_is_splashing() -> None:
    p = one(with_("channel", slope=60.0))
    assert "[channel] slope = 60.0" in p and "splashing flow" in p
    assert "theta1" in p and "theta2" in p
    assert has_number(p, THETA1) and has_number(p, THETA2)
    assert math.isclose(THETA2, 50.6790, rel_tol=1e-5)
    assert "granular pressure" in p


def test_slope_exactly_at_the_critical_angles() -> None:
    # the window is (theta1, theta2]: at theta1 the shear stress only equals the yield stress
    # (no flow, "in excess of" theta1, sec. IV); at theta2 p = 0 is still admissible (33)
    s = parse_scene(base())
    lo, hi = steady_window(s.material, s.model, s.friction_coefficient)
    assert math.isclose(lo, THETA1, rel_tol=1e-12) and math.isclose(hi, THETA2, rel_tol=1e-12)
    p = one(with_("channel", slope=lo))
    assert "at or below theta1" in p and "immature sliding flow" in p
    assert parse_scene(with_("channel", slope=hi)).channel.slope == hi
    p = one(with_("channel", slope=math.nextafter(hi, 90.0)))
    assert "splashing flow" in p


def test_slope_window_follows_friction_coefficient_and_constants() -> None:
    # k = 0.2: theta1 = atan(0.2 * 9/19) = atan(0.0947368) = 5.4119 deg;
    # A = 2, C = 0.25: A^2 C = 1, theta2 = atan(9/19 * (1 + 0.2)) = atan(0.568421) = 29.6158 deg
    ok = with_("model", friction_coefficient=0.2, A=2.0, C=0.25)
    ok["channel"]["slope"] = 6.0
    assert parse_scene(ok).channel.slope == 6.0
    ok["channel"]["slope"] = 30.0
    p = one(ok)
    assert has_number(p, math.degrees(math.atan(0.2 * 9 / 19)))
    assert has_number(p, math.degrees(math.atan(9 / 19 * 1.2)))
    assert has_number(p, 29.6158)


def test_debris_flow_slope_messages() -> None:
    # rho = 1952.5, rho' = 852.5, k = tan 38: theta1 = atan(0.341125) = 18.8331 deg,
    # theta2 = atan(0.436620 * (1/(1.44 * 0.4) + 0.781286)) = atan(1.099145) = 47.7032 deg
    d = tomllib.loads((SCENES / "debris-flow.toml").read_text())
    d["channel"]["slope"] = 15.0
    p = one(d)
    assert "immature sliding flow" in p
    assert has_number(p, 18.8331) and has_number(p, 47.7032)


def test_mu_i_closure_window() -> None:
    p = one(with_("model", closure="mu-i"))  # 25 deg is above theta_2 = 16.87 deg
    assert "[channel] slope = 25.0" in p and "theta_2" in p and "theta_s" in p
    assert "mu(I) cannot balance the driving stress" in p
    assert has_number(p, THETA_S) and has_number(p, THETA_MU2)
    assert math.isclose(THETA_MU2, 16.8651, rel_tol=1e-5)
    low = with_("model", closure="mu-i")
    low["channel"]["slope"] = 8.0
    p = one(low)
    assert "immature sliding flow" in p and has_number(p, THETA_S, 1e-3)
    ok = with_("model", closure="mu-i")
    ok["channel"]["slope"] = 14.0
    s = parse_scene(ok)
    assert s.model.closure == "mu-i"
    # mu(I) -> mu_2 only as I -> infinity: theta_2 itself is not a steady flow
    lo, hi = steady_window(s.material, s.model, s.friction_coefficient)
    assert math.isclose(lo, THETA_S, rel_tol=1e-12) and math.isclose(hi, THETA_MU2, rel_tol=1e-12)
    at = with_("model", closure="mu-i")
    at["channel"]["slope"] = hi
    p = one(at)
    assert "at or above theta_2" in p and f"({lo:.4g}, {hi:.4g}) deg" in p
    at["channel"]["slope"] = lo
    assert "at or below theta_s" in one(at)
    # a frictional-collisional slope is not checked against the mu(I) window and vice versa
    assert parse_scene(base()).channel.slope == 25.0


def test_mu_i_needs_mu_2_above_mu_s() -> None:
    p = one(with_("model", closure="mu-i", mu_s=0.5, mu_2=0.4))
    assert "[model] mu_2 = 0.4" in p and "> mu_s = 0.5" in p and "mu(I) rises" in p
    # not an error for the frictional-collisional closure, which does not use them
    assert parse_scene(with_("model", mu_s=0.5, mu_2=0.4)).model.mu_2 == 0.4


def test_all_problems_reported_together() -> None:
    d = with_("material", particle_diameter=-1.0, foo=1)
    d["mesh"] = {"cells": 2.5}
    d["name"] = "bad name"
    probs = problems(d)
    assert len(probs) == 4
    joined = "\n".join(probs)
    for piece in ("particle_diameter", "[material] foo", "[mesh] cells", "name = 'bad name'"):
        assert piece in joined


# --- names ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name",
    [
        "bad name",
        "",
        "-leading-dash",
        ".hidden",
        "a/b",
        "a;b",
        "x" * 65,
        "chute\n",
        "chute\nrm",
        "é",
        3,
        None,
    ],
)
def test_bad_names(name: Any) -> None:
    d = base()
    d["name"] = name
    p = one(d)
    if name is None:
        assert "name: missing" in p
    else:
        assert f"name = {name!r}" in p or f"name = {name}" in p
        assert "used as a file and case name" in p and "letters, digits" in p


@pytest.mark.parametrize("name", ["a", "chute-1", "Run_2.b", "x" * 64, "9lives"])
def test_good_names(name: str) -> None:
    d = base()
    d["name"] = name
    assert parse_scene(d).name == name


# --- files ------------------------------------------------------------------------------------
def test_invalid_toml(tmp_path: Path) -> None:
    f = tmp_path / "broken.toml"
    f.write_text('name = "x"\n[material\nparticle_density = 1\n')
    with pytest.raises(SceneError) as err:
        load_scene(f)
    assert err.value.source == str(f)
    assert f"{f}: not valid TOML" in str(err.value)
    assert "line 2" in str(err.value)


def test_missing_file(tmp_path: Path) -> None:
    f = tmp_path / "nope.toml"
    with pytest.raises(SceneError) as err:
        load_scene(f)
    assert f"{f}: cannot read the file" in str(err.value)
    assert "No such file" in str(err.value)


def test_directory_is_unreadable(tmp_path: Path) -> None:
    with pytest.raises(SceneError) as err:
        load_scene(tmp_path)
    assert f"{tmp_path}: cannot read the file" in str(err.value)


def test_binary_file_is_unreadable(tmp_path: Path) -> None:
    f = tmp_path / "binary.toml"
    f.write_bytes(b"\xff\xfe\x00name = 1")
    with pytest.raises(SceneError) as err:
        load_scene(f)
    assert f"{f}: cannot read the file" in str(err.value) and "UTF-8" in str(err.value)


def test_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    with pytest.raises(SceneError) as err:
        load_scene(fifo)  # a plain open() would wait here for a writer, forever
    assert f"{fifo}: cannot read the file (a FIFO: a scene must be a regular file)" in str(
        err.value
    )


@pytest.mark.parametrize(
    ("path", "kind"), [("/dev/zero", "a character device"), ("/dev/null", "a character device")]
)
def test_devices_are_refused(path: str, kind: str) -> None:
    with pytest.raises(SceneError) as err:
        load_scene(path)  # /dev/zero used to be read until MemoryError
    assert f"{path}: cannot read the file ({kind}: a scene must be a regular file)" in str(
        err.value
    )


def test_directory_is_named_as_such(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="a directory: a scene must be a regular file"):
        load_scene(tmp_path)


def test_file_larger_than_one_mebibyte(tmp_path: Path) -> None:
    f = tmp_path / "big.toml"
    text = scene_to_toml(default_scene())
    f.write_text(text + "#" * (2**20 - len(text.encode())) + "\n")  # 1 MiB + 1 byte
    with pytest.raises(SceneError) as err:
        load_scene(f)
    assert f"{2**20 + 1} bytes: a scene file is at most 1048576 bytes" in str(err.value)
    f.write_text(text + "#" * (2**20 - len(text.encode()) - 1) + "\n")  # exactly 1 MiB: fine
    assert load_scene(f).to_dict() == default_scene().to_dict()


def test_unprintable_path_is_escaped_in_source_and_case_toml(tmp_path: Path) -> None:
    d = tmp_path / "a\nname = 'evil'\n[x]\x1b[31m"
    d.mkdir()
    f = d / "s.toml"
    f.write_text(scene_to_toml(default_scene()))
    s = load_scene(f)
    assert s.source.isprintable() and "\n" not in s.source and "\x1b" not in s.source
    assert s.source == str(f).replace("\n", "\\n").replace("\x1b", "\\x1b")
    text = scene_to_toml(s)
    assert text.splitlines()[0] == f"# fricoll scene, every default resolved (source: {s.source})"
    assert set(tomllib.loads(text)) == set(s.to_dict())  # no key injected
    assert "x" not in tomllib.loads(text)
    # the same through parse_scene's own source argument, and in error messages
    with pytest.raises(SceneError) as err:
        parse_scene(with_("channel", slope=80.0), source="line1\nline2")
    assert err.value.source == "line1\\nline2" and "\n  - line1\\nline2: [channel]" in str(
        err.value
    )
    # a printable path (spaces, accents) is kept as it is
    assert parse_scene(base(), source="dir é/x y.toml").source == "dir é/x y.toml"


def test_file_problems_name_the_file(tmp_path: Path) -> None:
    f = tmp_path / "steep.toml"
    f.write_text(scene_to_toml(default_scene()).replace("slope = 25.0", "slope = 70.0"))
    with pytest.raises(SceneError) as err:
        load_scene(f)
    assert err.value.problems[0].startswith(f"{f}: [channel] slope = 70.0")


# --- warnings ---------------------------------------------------------------------------------
def test_thin_flow_warning() -> None:
    # h/R = 0.02/0.0015 = 13.33 < 20
    s = parse_scene(with_("channel", depth=0.02))
    # the thin flow also makes the fluid-viscosity deficit 1.198 delta/h exceed 0.5 %:
    # 0.1495 % at h = 0.1 m (docs/benchmarks.md) scales as 1/h -> 0.75 % at h = 0.02 m
    assert len(s.warnings) == 2
    (w,) = [x for x in s.warnings if "thin flow" in x]
    (v,) = [x for x in s.warnings if "fluid_viscosity" in x]
    assert "about 0.75 %" in v and "(31)" in v
    assert "[channel] depth = 0.02" in w and "h/R = 13.3" in w and "< 20" in w
    assert "thin flow" in w and "collisional" in w
    # h/R = 0.03/0.0015 = 20 exactly: no warning
    assert parse_scene(with_("channel", depth=0.03)).warnings == ()


def test_loose_packing_warning() -> None:
    # phi = 0.5 < 0.52; the window moves to (13.9, 47.8) deg, 25 deg still flows
    s = parse_scene(with_("material", solid_fraction=0.5))
    assert len(s.warnings) == 1
    w = s.warnings[0]
    assert "solid_fraction = 0.5" in w and "percolation threshold 0.52" in w
    assert parse_scene(with_("material", solid_fraction=0.52)).warnings == ()


def test_coulomb_number_warnings() -> None:
    # N_Co(h/2) = rho_p R / (rho h/2) = 2500 * 0.0015 / (1900 * 0.5) = 0.00394737 < 10^-2
    s = parse_scene(with_("channel", depth=1.0))
    assert len(s.warnings) == 1
    w = s.warnings[0]
    assert "N_Co(h/2) = 0.00395" in w and "2 decades" in w
    # 2500 * 0.0015 / (1900 * 0.15) = 0.0131579: within two decades
    assert parse_scene(with_("channel", depth=0.3)).warnings == ()
    # the high side, N_Co(h/2) = rho_p R/(rho h/2) > 100, needs a thin and very dilute flow:
    # dry grains (rho_p = 2650, air 1.2) at phi = 0.001, rho = 2.65 + 0.999 * 1.2 = 3.8488,
    # h = 2 D = 2e-3 m (the least depth): N_Co(h/2) = 2650 * 5e-4/(3.8488 * 1e-3) = 344.3
    d = with_(
        "material",
        particle_density=2650.0,
        fluid_density=1.2,
        fluid_viscosity=1.8e-5,
        particle_diameter=1e-3,
        solid_fraction=0.001,
    )
    rho, rho_b = 3.8488, 0.001 * 2648.8
    t1 = math.degrees(math.atan(rho_b / rho / math.sqrt(3)))
    t2 = math.degrees(math.atan(rho_b / rho * (2 + 1 / math.sqrt(3))))
    d["channel"].update(depth=2e-3, slope=0.5 * (t1 + t2))
    s = parse_scene(d)
    assert any("N_Co(h/2) = 344 " in w for w in s.warnings), s.warnings
    assert any("thin flow" in w for w in s.warnings)
    assert any("percolation" in w for w in s.warnings)


def test_relaxation_warning_with_newton() -> None:
    s = parse_scene(with_("solver", relaxation=0.7))
    assert len(s.warnings) == 1 and "relaxation = 0.7 < 1" in s.warnings[0]
    assert parse_scene(with_("solver", relaxation=0.7, linearization="picard")).warnings == ()


def test_with_values_changes_dotted_keys() -> None:
    s = default_scene()
    t = s.with_values({"channel.slope": 26.0, "mesh.cells": 80, "name": "steeper"})
    assert (t.channel.slope, t.mesh.cells, t.name) == (26.0, 80, "steeper")
    assert t.material == s.material and s.channel.slope == 25.0
    with pytest.raises(SceneError, match=r"\[channel\] slope = 80.0"):
        s.with_values({"channel.slope": 80.0})
    with pytest.raises(SceneError, match=r"\[channel\] depht = 1.0: allowed one of slope"):
        s.with_values({"channel.depht": 1.0})
    with pytest.raises(SceneError, match="unknown key"):
        s.with_values({"chanel.slope": 26.0})
    for bad in ("slope", "channel.", "channel.slope.deg"):
        with pytest.raises(SceneError, match=re.escape("allowed 'name' or 'table.key'")):
            s.with_values({bad: 26.0})


# --- the verification closures (issue 7) --------------------------------------------------
# base(): rho = 1900 kg/m^3, slope 25 deg, depth from base(); bed stress rho g sin(theta) h


def _bed_stress(d: dict[str, Any]) -> float:
    c = d["channel"]
    return 1900.0 * 9.81 * math.sin(math.radians(c["slope"])) * c["depth"]


def _viscous(closure: str, **model: Any) -> dict[str, Any]:
    d = copy.deepcopy(base())
    d["model"] = {"closure": closure, **model}  # no A, C: not required
    return d


def test_newtonian_needs_only_viscosity() -> None:
    s = parse_scene(_viscous("newtonian", viscosity=2.0))
    assert s.model.viscosity == 2.0 and s.model.yield_stress is None
    assert "viscosity" in s.to_dict()["model"] and "yield_stress" not in s.to_dict()["model"]
    assert s.warnings == ()  # no Coulomb-number or thin-flow warnings of the granular law
    p = one(_viscous("newtonian"))
    assert "[model] viscosity: missing" in p and "'newtonian'" in p


def test_newtonian_ignores_the_steady_window() -> None:
    # 5 deg is far below theta1 = 15.3 deg of the granular law: a viscous film still flows
    s = parse_scene({**_viscous("newtonian", viscosity=1.0), "channel": {**base()["channel"]}})
    low = s.replace(channel={"slope": 5.0})
    assert low.channel.slope == 5.0


def test_bingham_keys_and_rigid_layer() -> None:
    d = _viscous("bingham", viscosity=1.0)
    p = one(d)
    assert "[model] yield_stress: missing" in p
    tau0 = _bed_stress(d)
    assert parse_scene(_viscous("bingham", viscosity=1.0, yield_stress=0.9 * tau0))
    p = one(_viscous("bingham", viscosity=1.0, yield_stress=tau0 * 1.01))
    assert "[model] yield_stress" in p and "rigid" in p
    assert numbers(p.split("allowed")[1])[0] == pytest.approx(tau0, rel=1e-5)
    for bad_value, allowed in ((-1.0, "[1e-09, 1e+06] Pa"), (2e6, "0 or [1e-09"), (1e-300, "0 or")):
        assert allowed in one(_viscous("bingham", viscosity=1.0, yield_stress=bad_value))
    assert "[1e-07, 1e+06] Pa s" in one(_viscous("newtonian", viscosity=0.0))


@pytest.mark.parametrize(
    ("closure", "key"),
    [
        ("frictional-collisional", "viscosity"),
        ("mu-i", "viscosity"),
        ("frictional-collisional", "yield_stress"),
        ("newtonian", "yield_stress"),
    ],
)
def test_verification_keys_rejected_elsewhere(closure: str, key: str) -> None:
    d = with_("model", closure=closure, **{key: 1.0})
    if closure == "newtonian":
        d["model"]["viscosity"] = 1.0
    if closure == "mu-i":
        d["channel"]["slope"] = 13.0  # inside the mu(I) window
    p = one(d)
    assert f"[model] {key} = 1.0" in p and "only with [model] closure" in p


def test_shipped_scenes_keep_their_keys() -> None:
    for path in sorted(SCENES.glob("*.toml")):
        model = load_scene(path).to_dict()["model"]
        assert "viscosity" not in model and "yield_stress" not in model
