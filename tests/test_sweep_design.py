"""The sweep's design, keys, cache records and table without OpenFOAM (fricoll.studies.sweep)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricoll.api import load_scene
from fricoll.studies.sweep import analyse, cache, table
from fricoll.studies.sweep.design import DesignError, make_design, parse_vary
from fricoll.studies.sweep.engine import plan

SCENE = load_scene("dry-sand-chute")


def test_list_range_and_log_range():
    assert parse_vary("channel.slope=20,24,28", SCENE).values == (20.0, 24.0, 28.0)
    r = parse_vary("channel.slope=20:34:8", SCENE).values
    assert r == (20.0, 22.0, 24.0, 26.0, 28.0, 30.0, 32.0, 34.0)  # end included, no round-off
    lg = parse_vary("model.A=log:0.1:10:3", SCENE).values
    assert lg == (0.1, 1.0, 10.0)
    assert parse_vary("mesh.cells=40:80:3", SCENE).values == (40, 60, 80)
    assert all(isinstance(v, int) for v in parse_vary("mesh.cells=40,80", SCENE).values)
    assert parse_vary("model.closure=mu-i,frictional-collisional", SCENE).values == (
        "mu-i",
        "frictional-collisional",
    )


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("channel.slop=20,30", ["channel.slop", "not a scene key"]),
        ("slope=20,30", ["slope", "not a scene key"]),
        ("channel.slope", ["KEY=SPEC"]),
        ("channel.slope=20:30", ["START:STOP:COUNT"]),
        ("channel.slope=20:30:1", ["count 1", "2 to"]),
        ("channel.slope=20:30:x", ["count 'x'"]),
        ("channel.slope=20,abc", ["'abc' is not a number"]),
        ("channel.slope=20,nan", ["finite"]),
        ("model.A=log:0:1:3", ["START and STOP > 0"]),
        ("mesh.cells=40.5,80", ["40.5 is not an integer"]),
        ("model.A=uniform:2:1", ["LO < HI"]),
        ("model.A=normal:1", ["normal:MEAN:SD"]),
        ("model.closure=uniform:0:1", ["only a real-valued key"]),
        ("channel.section=1,2", ["cannot be swept"]),
    ],
)
def test_bad_vary_names_the_key_and_what_is_allowed(spec, words):
    with pytest.raises(DesignError) as err:
        parse_vary(spec, SCENE)
    for w in words:
        assert w in str(err.value)


def test_design_errors():
    with pytest.raises(DesignError, match="nothing to vary"):
        make_design(SCENE, [])
    with pytest.raises(DesignError, match="needs --samples"):
        make_design(SCENE, ["model.A=uniform:0.5:1"])
    with pytest.raises(DesignError, match="no --vary KEY=DIST"):
        make_design(SCENE, ["model.A=0.5,1"], samples=10)
    with pytest.raises(DesignError, match="given twice"):
        make_design(SCENE, ["model.A=0.5,1", "model.A=2,3"])
    with pytest.raises(DesignError, match="--closure bogus"):
        make_design(SCENE, [], closure="bogus")
    with pytest.raises(DesignError, match="at most"):
        make_design(SCENE, ["channel.slope=30:40:2000", "channel.depth=0.01:0.1:20"])


def test_grid_is_the_product_in_axis_order():
    d = make_design(SCENE, ["channel.slope=32,34", "channel.depth=0.02,0.05,0.1"], closure="both")
    pts = d.points()
    assert len(pts) == 2 * 3 * 2
    assert list(pts[0]) == ["channel.slope", "channel.depth", "model.closure"]
    assert len({json.dumps(p, sort_keys=True) for p in pts}) == len(pts)


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(-1e3, 1e3, allow_nan=False),
    b=st.floats(-1e3, 1e3, allow_nan=False),
    n=st.integers(2, 200),
)
def test_range_has_both_ends_and_count(a, b, n):
    vals = parse_vary(f"model.C={a!r}:{b!r}:{n}", SCENE).values
    assert len(vals) == n
    assert vals[0] == pytest.approx(a, abs=1e-9 * max(1.0, abs(a)))
    assert vals[-1] == pytest.approx(b, abs=1e-9 * max(1.0, abs(b)))
    steps = np.diff(vals)
    assert np.all(steps >= -1e-9) or np.all(steps <= 1e-9)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(2, 60), seed=st.integers(0, 10_000))
def test_latin_hypercube_hits_every_stratum_once(n, seed):
    d = make_design(
        SCENE, ["model.A=uniform:0.5:1.5", "model.C=loguniform:0.1:1"], samples=n, seed=seed
    )
    pts = d.points()
    assert len(pts) == n
    a = np.array([p["model.A"] for p in pts])
    c = np.array([p["model.C"] for p in pts])
    assert np.all((a >= 0.5) & (a <= 1.5)) and np.all((c >= 0.1) & (c <= 1.0))
    # Latin hypercube: each of the n equal-probability strata holds exactly one sample
    strata_a = np.floor((a - 0.5) / 1.0 * n).clip(0, n - 1)
    strata_c = np.floor(np.log(c / 0.1) / math.log(10) * n).clip(0, n - 1)
    assert len(set(strata_a)) == n and len(set(strata_c)) == n
    assert d.points() == pts  # the seed makes the design reproducible


def test_sampled_design_is_repeated_for_each_grid_point():
    d = make_design(SCENE, ["model.A=normal:0.8:0.05"], closure="both", samples=5, seed=3)
    pts = d.points()
    assert len(pts) == 10
    a_fc = [p["model.A"] for p in pts if p["model.closure"] == "frictional-collisional"]
    a_mu = [p["model.A"] for p in pts if p["model.closure"] == "mu-i"]
    assert a_fc == a_mu


def test_key_follows_content_and_code_not_name():
    code = cache.code_version()
    k = cache.point_key(SCENE, code)
    assert cache.point_key(SCENE.replace(name="another-name"), code) == k
    assert cache.point_key(SCENE.with_values({"channel.depth": 0.051}), code) != k
    assert cache.point_key(SCENE, code + " changed") != k
    assert "C++" in code and "templates" in code


def test_a_half_written_or_foreign_record_is_not_read_back(tmp_path):
    key = "0123456789abcdef0123"
    d = cache.point_dir(tmp_path, key)
    d.mkdir(parents=True)
    (d / cache.RECORD).write_text('{"key": "0123456789abcdef0123", "status": "o')  # truncated
    assert cache.read_record(tmp_path, key) is None
    (d / cache.RECORD).write_text(json.dumps({"key": "other", "status": "ok"}))
    assert cache.read_record(tmp_path, key) is None
    cache.write_record(d, {"key": key, "status": "ok", "summary": {"x": 1}})
    assert cache.read_record(tmp_path, key)["summary"] == {"x": 1}
    assert [p.name for p in d.iterdir()] == [cache.RECORD]  # no temporary file left


def test_plan_refuses_points_outside_the_window_with_the_reason(tmp_path):
    d = make_design(SCENE, ["channel.slope=30,34,36,34"], closure="both")
    pts = plan(SCENE, d, tmp_path)
    by = {(p.values["channel.slope"], p.values["model.closure"]): p for p in pts}
    below = by[(30.0, "frictional-collisional")]
    assert below.record is not None and below.record["status"] == "invalid"
    assert "theta1" in below.record["reason"] and "30" in below.record["reason"]
    above = by[(36.0, "mu-i")]
    assert above.record is not None and "theta_2" in above.record["reason"]
    ok = by[(34.0, "frictional-collisional")]
    assert ok.record is None and ok.key
    dups = [p for p in pts if p.duplicate_of is not None]
    assert len(dups) == 1  # slope 34 given twice runs once (mu(I) refuses 34 before keying)
    rows = table.frame(pts, SCENE, d.keys, tmp_path)
    ratio = SCENE.material.buoyant_density / SCENE.material.mixture_density
    assert rows.loc[below.index, "regime"] == "immature sliding flow"
    assert rows.loc[above.index, "regime"] == "accelerating (above theta_2)"
    assert rows.loc[ok.index, "status"] == "pending"
    assert rows.loc[ok.index, "theta1_deg"] == pytest.approx(
        math.degrees(math.atan(SCENE.friction_coefficient * ratio))  # eq 33
    )


def test_flatten_and_power_law_exponent():
    assert table.flatten({"a": {"b": 1, "c": {"d": 2}}, "e": [1, 2]}) == {
        "a.b": 1,
        "a.c.d": 2,
        "e": "[1, 2]",
    }
    h = np.array([0.01, 0.02, 0.05, 0.1])
    assert analyse.power_law_exponent(h, 3.0 * h**2.5) == pytest.approx(2.5, rel=1e-12)
    assert math.isnan(analyse.power_law_exponent([0.1, 0.1], [1.0, 2.0]))


def test_a_sweep_without_discharges_has_no_rating_curve() -> None:
    """A collapse sweep varies channel.depth (H0) but its rows carry runouts, no discharge."""
    import pandas as pd

    df = pd.DataFrame(
        {
            "point": [0, 1],
            "status": ["ok", "ok"],
            "channel.depth": [0.149, 0.2],
            "model.closure": ["mu-i", "mu-i"],
            "runout_rel": [0.95, 1.4],
        }
    )
    assert analyse.rating_curves(df, ["channel.depth"]) == []
