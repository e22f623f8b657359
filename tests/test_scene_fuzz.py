"""Fuzz the scene loader: single-key variants of the shipped scenes, random values of every kind.

Each variant must give either a valid scene whose OpenFOAM dictionary entries are all finite,
representable numbers, or a SceneError naming the key that was changed; never another
exception. The same variants written as TOML files must make ``fricoll theory`` exit 0 or 2
without a traceback. No OpenFOAM needed.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fricoll.base.errors import SceneError
from fricoll.cli.main import main
from fricoll.core.scene import (
    TABLES,
    BoundaryLayer,
    Channel,
    Material,
    Mesh,
    Model,
    Scenario,
    Scene,
    Solver,
    parse_scene,
)
from fricoll.foam.case import case_values
from fricoll.foam.collapse import collapse_values, plan_collapse
from fricoll.foam.flume import flume_values, plan_flume

SCENES = Path(__file__).resolve().parents[1] / "scenes"
BASES: dict[str, dict[str, Any]] = {
    p.stem: tomllib.loads(p.read_text()) for p in sorted(SCENES.glob("*.toml"))
}
#: a verification closure beside the shipped scenes: the bingham keys and the rigid-layer check
BASES["bingham-film"] = {
    **BASES["glass-beads-water"],
    "name": "bingham-film",
    "model": {"closure": "bingham", "viscosity": 1.0, "yield_stress": 50.0},
}
_CLASSES = (Material, Model, Channel, BoundaryLayer, Mesh, Solver, Scenario)
#: (table or None for the top level, key): every key of every table, the name, the tables
KEYS: list[tuple[str | None, str]] = [
    (None, "name"),
    *((None, t) for t in TABLES),
    *(
        (t, f.name)
        for t, cls in zip(TABLES, _CLASSES, strict=True)
        for f in dataclasses.fields(cls)
    ),
]
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf)", re.I)
#: every scalar dictionary number of a valid scene lies within these magnitudes
MIN_MAGNITUDE, MAX_MAGNITUDE = 1e-200, 1e200
#: entries that are exactly 0 where the closure does not use them (the verification closures'
#: viscosity and yield stress; the fluid viscosity under newtonian and bingham)
ZERO_WHEN_UNUSED = (
    "sideWallFriction",
    "padSlope",
    "closureViscosity",
    "yieldStress",
    "fluidKinematicViscosity",
    "wallFriction",
    "slipVelocityFloor",
    "secantBlend",
    "slope",  # the collapse's horizontal bed
    "pressureFloor",  # the collapse's default: no floor
    "columnBound",  # 0: no bound
    "percolationVelocity",  # 0: VOF keeps the air pockets
)
PER_KEY = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))


# --- values -----------------------------------------------------------------------------------
def _decade_float(sign: float, mantissa: float, exponent: int) -> float:
    return sign * float(f"{mantissa!r}e{exponent}")  # inf beyond 1.8e308, 0 below 5e-324


#: log-uniform over 1e-330 ... 1e330, weighted towards the ends where doubles stop behaving
extreme_floats = st.builds(
    _decade_float,
    st.sampled_from([1.0, -1.0]),
    st.floats(1.0, 9.999),
    st.one_of(st.integers(-330, -190), st.integers(190, 330), st.integers(-330, 330)),
)
special_floats = st.sampled_from(  # (nan and inf come from st.floats())
    [0.0, -0.0, 5e-324, 1e-320, 1e-300, 1e300, 1.7976931348623157e308, -1e-300, -1.0]
)
huge_ints = st.one_of(
    st.sampled_from([2**63, -(2**63) - 1, 10**400, -(10**400), 0, -1]),
    st.integers(-(10**30), 10**30),
)
nasty_strings = st.one_of(
    st.sampled_from(
        ["a\nb = 1\n[x]", '"', "'", '\\"', "$(rm -rf /)", "newton", "mu-i", "theory", "", " "]
    ),
    st.text(st.characters(exclude_categories=("Cs",)), max_size=20),
)
scalars = st.one_of(
    extreme_floats, special_floats, huge_ints, nasty_strings, st.booleans(), st.floats()
)
values = st.one_of(
    scalars,
    st.lists(scalars, max_size=3),
    st.dictionaries(st.text(max_size=8), scalars, max_size=3),
)


@st.composite
def variants(
    draw: st.DrawFn, keys: list[tuple[str | None, str]] = KEYS
) -> tuple[dict[str, Any], str | None, str]:
    """A shipped scene with one of ``keys`` set to a random value (often near its own)."""
    data = {
        k: (dict(v) if isinstance(v, dict) else v)
        for k, v in draw(st.sampled_from(sorted(BASES.items())))[1].items()
    }
    table, key = draw(st.sampled_from(keys))
    current = data.get(key) if table is None else data.get(table, {}).get(key)
    if current is None and table is not None:  # a key the scene leaves at its default
        cls = _CLASSES[TABLES.index(table)]
        current = next(f.default for f in dataclasses.fields(cls) if f.name == key)
    numeric = isinstance(current, float | int) and not isinstance(current, bool)
    pick = draw(st.integers(0, 9))
    value: Any
    if numeric and pick < 4:
        # around the current value: times 10^(-30 ... 30), crossing the bounds of every key
        value = type(current)(current * 10.0 ** draw(st.floats(-30.0, 30.0)))
    elif pick < 7:
        value = draw(st.one_of(extreme_floats, special_floats))
    else:
        value = draw(values)
    if table is None:
        data[key] = value
    else:
        data.setdefault(table, {})
        if isinstance(data[table], dict):
            data[table][key] = value
    return data, table, key


def _names_key(message: str, key: str) -> bool:
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(key)}(?![A-Za-z0-9_])", message) is not None


def _check_case_numbers(scene: Scene) -> None:
    if scene.scenario.kind == "collapse":  # no steady theory: the collapse's own entries
        entries = collapse_values(scene, plan_collapse(scene))
    elif scene.scenario.kind == "flume":  # likewise the flume's
        entries = flume_values(scene, plan_flume(scene))
    else:
        entries = case_values(scene)
    for name, text in entries.items():
        tokens = NUMBER.findall(text)
        if re.fullmatch(NUMBER, text.strip()):  # a scalar: finite and representable
            x = float(text)
            assert math.isfinite(x), (name, text)
            assert (
                MIN_MAGNITUDE <= abs(x) <= MAX_MAGNITUDE
                or (
                    name
                    in (
                        "cells",
                        "maxIterations",
                        "dischargeChecks",
                        "cellsX",
                        "cellsY",
                        "cellsAlong",
                        "rows",
                    )
                    and x >= 1
                )
                or (name in ZERO_WHEN_UNUSED and x == 0.0)
            ), (name, text)
        for tok in tokens:  # vectors and lists (downslopeGravity, initialVelocity)
            x = float(tok)
            assert math.isfinite(x), (name, tok)
            assert x == 0.0 or 1e-300 <= abs(x) <= MAX_MAGNITUDE, (name, tok)


def check_variant(data: dict[str, Any], table: str | None, key: str) -> Scene | None:
    """The scene, or None for a SceneError that names ``key``; any other exception escapes."""
    try:
        scene = parse_scene(data, source="fuzz.toml")
    except SceneError as exc:
        assert _names_key(str(exc), key), (table, key, str(exc))
        return None
    _check_case_numbers(scene)
    return scene


@pytest.mark.parametrize("where", KEYS, ids=[f"{t or ''}.{k}" for t, k in KEYS])
def test_single_key_variants_give_a_runnable_scene_or_a_scene_error(
    where: tuple[str | None, str],
) -> None:
    @PER_KEY
    @given(variants(keys=[where]))
    def fuzz(variant: tuple[dict[str, Any], str | None, str]) -> None:
        check_variant(*variant)

    fuzz()


def test_the_fuzzer_reaches_both_outcomes_and_every_key() -> None:
    """The strategy is not degenerate: valid and invalid variants, every key drawn."""
    seen: set[tuple[str | None, str]] = set()
    outcomes = {"valid": 0, "error": 0}

    # 1500: with the collapse keys (67 in all) 600 examples drew fewer than 90 % of them in
    # about one run in six (hypothesis does not draw sampled_from uniformly)
    @settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
    @given(variants())
    def collect(variant: tuple[dict[str, Any], str | None, str]) -> None:
        seen.add((variant[1], variant[2]))
        outcomes["valid" if check_variant(*variant) is not None else "error"] += 1

    collect()
    assert outcomes["valid"] >= 30 and outcomes["error"] >= 30, outcomes
    assert len(seen) >= 0.9 * len(KEYS), sorted(set(KEYS) - seen)


@pytest.mark.parametrize(
    ("table", "key", "value"),
    [  # the extreme values of issue 11, each refused with its key named
        ("material", "fluid_viscosity", 1e300),
        ("material", "particle_diameter", 1e300),
        ("model", "I_0", 1e300),
        ("material", "particle_diameter", 1e-300),
        ("channel", "gravity", 1e-300),
        ("channel", "depth", 1e31),
        ("solver", "relaxation", 1e-301),
        ("solver", "regularization", 1e-320),
        ("material", "fluid_viscosity", 1e31),
    ],
)
def test_issue_extremes(table: str, key: str, value: float) -> None:
    for base in BASES.values():
        data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
        data.setdefault(table, {})[key] = value
        assert check_variant(data, table, key) is None  # refused, naming the key


# --- the same variants as files, through `fricoll theory` ----------------------------------------
def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\' or ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_string(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(data: dict[str, Any]) -> str:
    """TOML text of a scene mapping (top-level scalars first, then the tables)."""
    top = [
        f"{_toml_string(k)} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)
    ]
    tables = [
        f"[{_toml_string(k)}]\n"
        + "".join(f"{_toml_string(kk)} = {_toml_value(vv)}\n" for kk, vv in v.items())
        for k, v in data.items()
        if isinstance(v, dict)
    ]
    return "\n".join(top) + "\n\n" + "\n".join(tables)


def test_toml_writer_round_trips() -> None:
    for base in BASES.values():
        assert tomllib.loads(to_toml(base)) == base
    odd = {"name": 'a\n"b\\', "material": {"x": [1.5, -math.inf], "y": {"k": 10**400}}}
    again = tomllib.loads(to_toml(odd))
    assert again["name"] == odd["name"] and again["material"]["y"]["k"] == 10**400


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(variants())
def test_theory_cli_exits_0_or_2_without_traceback(
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
    variant: tuple[dict[str, Any], str | None, str],
) -> None:
    data, _, key = variant
    path = tmp_path_factory.mktemp("fuzz") / "scene.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    rc = main(["theory", str(path)])
    out, err = capsys.readouterr()
    assert rc in (0, 2), (rc, err)
    assert "Traceback" not in err and "internal error" not in err
    if rc == 2:
        assert err.startswith("fricoll: error: invalid scene ") and out == ""
        assert _names_key(err, key), (key, err)
    else:
        assert out.startswith("{")
