"""The depth-averaged basal resistance (docs/model.md section 12) and ``fricoll export``.

Every expected number here is written out from the scene's inputs (eq 31, eq 33, the Bagnold
profile, the Voellmy law), not taken from fricoll.core: the law must reproduce the steady
solution, the Voellmy parameters must give its velocity at the fitted depth, and the stated
depth range must end where the velocity error reaches the accuracy (or where the theory stops).
The law is then checked against solved columns: the in-process finite-volume solve, which keeps
the fluid viscosity eq (31) neglects, and one OpenFOAM run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fricoll.api import load_scene
from fricoll.cli.main import main
from fricoll.core import depth_averaged as da
from fricoll.core.scene import Scene, parse_scene
from strategies import fc_scene_dicts, mu_i_scene_dicts

ROUND_OFF = 1e-12  #: the same float64 arithmetic in another order
#: a range end found by brentq on the slope (xtol 1e-12 rad): the error there within 1e-8
SLOPE_END_TOL = 1e-8
PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --- the theory written out from the scene's inputs ---------------------------------------------


def _consts(scene: Scene) -> dict[str, float]:
    m, c, mod = scene.material, scene.channel, scene.model
    phi = m.solid_fraction
    rho = phi * m.particle_density + (1 - phi) * m.fluid_density
    rho_b = phi * (m.particle_density - m.fluid_density)
    k = mod.friction_coefficient
    if k is None:
        k = math.tan(math.radians(m.friction_angle))
    return {
        "rho": rho,
        "rho_b": rho_b,
        "rho_p": m.particle_density,
        "g": c.gravity,
        "R": 0.5 * m.particle_diameter,
        "d": m.particle_diameter,
        "k": k,
        "A": mod.A,
        "theta": math.radians(c.slope),
    }


def _fc_velocity(c: dict[str, float], theta: float) -> float:
    """eq (31): V = A sqrt(g R cos(theta)(tan(theta) - k rho'/rho)) [m/s]."""
    return c["A"] * math.sqrt(
        c["g"] * c["R"] * math.cos(theta) * (math.tan(theta) - c["k"] * c["rho_b"] / c["rho"])
    )


def _mu_i(scene: Scene, I: float) -> float:
    mod = scene.model
    return mod.mu_s + (mod.mu_2 - mod.mu_s) * I / (mod.I_0 + I)


def _bagnold_velocity(scene: Scene, c: dict[str, float], h: float, theta: float) -> float:
    """Mean velocity (2/5) c h^(3/2) of the Bagnold profile, I from mu(I) = rho tan/rho'."""
    mod = scene.model
    mu = c["rho"] * math.tan(theta) / c["rho_b"]
    I = mod.I_0 * (mu - mod.mu_s) / (mod.mu_2 - mu)
    cc = I / c["d"] * math.sqrt(c["rho_b"] * c["g"] * math.cos(theta) / c["rho_p"])
    return 0.4 * cc * h**1.5


def _window(scene: Scene, c: dict[str, float]) -> tuple[float, float]:
    """Steady slopes [rad]: eq (33), or (atan(mu_s rho'/rho), atan(mu_2 rho'/rho))."""
    r = c["rho_b"] / c["rho"]
    mod = scene.model
    if mod.closure == "mu-i":
        return math.atan(mod.mu_s * r), math.atan(mod.mu_2 * r)
    return math.atan(c["k"] * r), math.atan(r * (1 / (mod.A**2 * mod.C) + c["k"]))


def _voellmy_velocity(mu: float, xi: float, h: float, theta: float) -> float:
    """Steady Voellmy flow: rho g h sin = mu rho g h cos + rho g u^2/xi."""
    return math.sqrt(max(xi * h * math.cos(theta) * (math.tan(theta) - mu), 0.0))


def _exact_velocity(scene: Scene, c: dict[str, float], h: float, theta: float) -> float:
    if scene.model.closure == "mu-i":
        return _bagnold_velocity(scene, c, h, theta)
    return _fc_velocity(c, theta)


def _velocity_error(scene: Scene, e: da.VoellmyExport, h: float, theta: float) -> float:
    c = _consts(scene)
    return _voellmy_velocity(e.mu, e.xi_m_s2, h, theta) / _exact_velocity(scene, c, h, theta) - 1


def _slope_in_window(scene_dict: dict[str, Any], fraction: float) -> dict[str, Any]:
    """The scene mapping with its slope moved to ``fraction`` of its window (by hand)."""
    scene = parse_scene(scene_dict)
    lo, hi = (math.degrees(t) for t in _window(scene, _consts(scene)))
    out = json.loads(json.dumps(scene_dict))
    out["channel"]["slope"] = lo + fraction * (hi - lo)
    return out


# --- the law reproduces the steady solution -------------------------------------------------------


@PROPERTY
@given(fc_scene_dicts(), st.floats(0.01, 0.99), st.floats(0.01, 100.0))
def test_fc_law_is_the_force_balance_at_the_steady_velocity(
    d: dict[str, Any], fraction: float, depth_factor: float
) -> None:
    """tau_b(h, V(theta), theta) = rho g h sin(theta) at every slope of the window, any depth."""
    scene = parse_scene(d)
    c = _consts(scene)
    lo, hi = _window(scene, c)
    theta = lo + fraction * (hi - lo)
    h = depth_factor * scene.channel.depth
    V = _fc_velocity(c, theta)
    law = da.basal_law(scene)
    tau = float(law.basal_shear_stress(h, V, theta))
    assert tau == pytest.approx(c["rho"] * c["g"] * h * math.sin(theta), rel=ROUND_OFF)
    assert float(law.steady_velocity(h, theta)) == pytest.approx(V, rel=ROUND_OFF)
    # the Voellmy form: mu = tan(theta1), xi = g A^2 R/h, the same stress at every (h, u)
    mu, xi = (float(v) for v in law.tangent_voellmy(h, 0.3 * V, theta))
    assert mu == pytest.approx(math.tan(lo), rel=ROUND_OFF)
    assert xi == pytest.approx(c["g"] * c["A"] ** 2 * c["R"] / h, rel=ROUND_OFF)
    for u in (0.0, 0.5 * V, V, 3.0 * V):
        voellmy = mu * c["rho"] * c["g"] * h * math.cos(theta) + c["rho"] * c["g"] * u**2 / xi
        assert float(law.basal_shear_stress(h, u, theta)) == pytest.approx(voellmy, rel=ROUND_OFF)


@PROPERTY
@given(mu_i_scene_dicts(), st.floats(0.01, 0.99), st.floats(0.01, 100.0))
def test_mu_i_law_is_the_force_balance_at_the_bagnold_velocity(
    d: dict[str, Any], fraction: float, depth_factor: float
) -> None:
    scene = parse_scene(d)
    c = _consts(scene)
    lo, hi = _window(scene, c)
    theta = lo + fraction * (hi - lo)
    h = depth_factor * scene.channel.depth
    u = _bagnold_velocity(scene, c, h, theta)
    law = da.basal_law(scene)
    tau = float(law.basal_shear_stress(h, u, theta))
    assert tau == pytest.approx(c["rho"] * c["g"] * h * math.sin(theta), rel=1e-11)
    assert float(law.steady_velocity(h, theta)) == pytest.approx(u, rel=ROUND_OFF)
    # the local Voellmy law: the same stress and d(tau)/du at (h, u)
    mu, xi = (float(v) for v in law.tangent_voellmy(h, u, theta))

    def voellmy(v: float) -> float:
        return mu * c["rho"] * c["g"] * h * math.cos(theta) + c["rho"] * c["g"] * v**2 / xi

    def exact(v: float) -> float:
        I = (
            2.5
            * v
            * c["d"]
            / (h**1.5 * math.sqrt(c["rho_b"] * c["g"] * math.cos(theta) / c["rho_p"]))
        )
        return c["rho_b"] * c["g"] * h * math.cos(theta) * _mu_i(scene, I)

    assert voellmy(u) == pytest.approx(tau, rel=1e-11)
    du = 1e-5 * u
    slope_exact = (exact(u + du) - exact(u - du)) / (2 * du)
    slope_voellmy = (voellmy(u + du) - voellmy(u - du)) / (2 * du)
    assert slope_voellmy == pytest.approx(slope_exact, rel=1e-6)


@PROPERTY
@given(fc_scene_dicts(), st.floats(0.0, 1.0), st.floats(0.05, 0.95))
def test_equilibrium_slope_inverts_the_law(d: dict[str, Any], depth_f: float, vel_f: float) -> None:
    """The table's equilibrium slope: the steady flow at that slope is the row's (h, u)."""
    scene = parse_scene(d)
    c = _consts(scene)
    lo, hi = _window(scene, c)
    law = da.basal_law(scene)
    h = scene.channel.depth * 10 ** (2 * depth_f - 1)
    u = vel_f * _fc_velocity(c, hi)
    theta = float(law.equilibrium_slope(h, u))
    assert lo < theta <= hi
    assert _fc_velocity(c, theta) == pytest.approx(u, rel=1e-9)


@PROPERTY
@given(mu_i_scene_dicts(), st.floats(0.0, 1.0), st.floats(0.05, 3.0))
def test_mu_i_equilibrium_slope_inverts_the_law(
    d: dict[str, Any], depth_f: float, vel_f: float
) -> None:
    scene = parse_scene(d)
    c = _consts(scene)
    lo, hi = _window(scene, c)
    law = da.basal_law(scene)
    h = scene.channel.depth * 10 ** (2 * depth_f - 1)
    u = vel_f * _bagnold_velocity(scene, c, h, c["theta"])
    theta = float(law.equilibrium_slope(h, u))
    assert lo < theta < hi
    assert _bagnold_velocity(scene, c, h, theta) == pytest.approx(u, rel=1e-9)


# --- the Voellmy export and its stated ranges ---------------------------------------------------


def _place_depth(scene: Scene, accuracy: float, where: float) -> float | None:
    """A depth at fraction ``where`` (log) of the theory's range, None if the range is empty."""
    rng = da.theory_depth_range(scene, accuracy)
    if not rng.low < rng.high:
        return None
    # clamped: low (high/low)^1 can round one ulp above high (hypothesis found it at 1000 m)
    return min(max(rng.low * (rng.high / rng.low) ** where, rng.low), rng.high)


def _check_depth_range(scene: Scene, e: da.VoellmyExport, data: st.DataObject) -> None:
    """At a range end set by the frozen law the velocity error is the accuracy; at an end set by
    the theory it is below; inside it is below, just outside a frozen end above."""
    theta = math.radians(scene.channel.slope)
    theory = da.theory_depth_range(scene, e.accuracy)
    for end, why, side in zip(
        e.valid_depth_range_m, e.valid_depth_range_limited_by, (-1, 1), strict=True
    ):
        err = _velocity_error(scene, e, end, theta)
        if why.startswith(da.FROZEN_XI):
            assert abs(err) == pytest.approx(e.accuracy, rel=1e-9)
            assert abs(_velocity_error(scene, e, end * (1 + side * 1e-6), theta)) > e.accuracy
        else:
            assert abs(err) < e.accuracy
            assert end == (theory.low if side < 0 else theory.high)
    lo, hi = e.valid_depth_range_m
    for f in data.draw(st.lists(st.floats(0.001, 0.999), min_size=1, max_size=5)):
        assert abs(_velocity_error(scene, e, lo + f * (hi - lo), theta)) < e.accuracy


@PROPERTY
@given(fc_scene_dicts(), st.floats(0.0, 1.0), st.floats(0.005, 0.5), st.data())
def test_fc_voellmy_export(d: dict[str, Any], where: float, accuracy: float, data) -> None:
    scene = parse_scene(d)
    c = _consts(scene)
    H = _place_depth(scene, accuracy, where)
    assume(H is not None)
    assert H is not None
    e = da.voellmy_export(scene, H, accuracy)
    assert e.mapping == "exact"
    assert e.mu == pytest.approx(c["k"] * c["rho_b"] / c["rho"], rel=ROUND_OFF)
    assert e.xi_m_s2 == pytest.approx(c["g"] * c["A"] ** 2 * c["R"] / H, rel=ROUND_OFF)
    # the Voellmy steady velocity at H is eq (31)'s, at every slope of the window
    lo, hi = _window(scene, c)
    for f in (0.1, 0.5, 1.0):
        t = lo + f * (hi - lo)
        assert _voellmy_velocity(e.mu, e.xi_m_s2, H, t) == pytest.approx(
            _fc_velocity(c, t), rel=1e-9
        )
    assert e.mean_velocity_m_s == pytest.approx(_fc_velocity(c, c["theta"]), rel=ROUND_OFF)
    _check_depth_range(scene, e, data)
    assert e.valid_slope_range_deg[1] == pytest.approx(math.degrees(hi), rel=ROUND_OFF)
    assert e.valid_slope_range_deg[0] >= math.degrees(lo)


@PROPERTY
@given(mu_i_scene_dicts(), st.floats(0.0, 1.0), st.floats(0.005, 0.5), st.data())
def test_mu_i_voellmy_export(d: dict[str, Any], where: float, accuracy: float, data) -> None:
    scene = parse_scene(d)
    c = _consts(scene)
    H = _place_depth(scene, accuracy, where)
    assume(H is not None)
    assert H is not None
    e = da.voellmy_export(scene, H, accuracy)
    assert e.mapping == "local-tangent"
    theta = c["theta"]
    V = _bagnold_velocity(scene, c, H, theta)
    assert _voellmy_velocity(e.mu, e.xi_m_s2, H, theta) == pytest.approx(V, rel=1e-9)
    _check_depth_range(scene, e, data)
    # the slope range at H: its ends where the error reaches the accuracy, or the window's
    lo, hi = _window(scene, c)
    for end, why, stop in zip(
        e.valid_slope_range_deg, e.valid_slope_range_limited_by, (lo, hi), strict=True
    ):
        t = math.radians(end)
        err = _velocity_error(scene, e, H, t)
        if why.startswith(da.FROZEN_XI):
            assert abs(err) == pytest.approx(e.accuracy, abs=SLOPE_END_TOL)
        else:
            assert t == pytest.approx(stop, rel=ROUND_OFF)
    s_lo, s_hi = (math.radians(v) for v in e.valid_slope_range_deg)
    for f in (0.01, 0.3, 0.7, 0.99):
        assert abs(_velocity_error(scene, e, H, s_lo + f * (s_hi - s_lo))) < e.accuracy


def test_theory_depth_range_by_hand() -> None:
    """h/R >= 20, the mid-depth Coulomb number within two decades, the viscous deficit
    1.198 delta/h <= accuracy with delta = sqrt(mu_f R A^2/(rho V)) (docs/model.md section 7)."""
    for name in ("glass-beads-water", "dry-sand-chute", "debris-flow"):
        scene = load_scene(name)
        c = _consts(scene)
        for accuracy in (0.001, 0.05):
            V = _fc_velocity(c, c["theta"])
            delta = math.sqrt(
                scene.material.fluid_viscosity * c["R"] * c["A"] ** 2 / (c["rho"] * V)
            )
            low = max(
                20 * c["R"], 2 * c["rho_p"] * c["R"] / (100 * c["rho"]), 1.198 * delta / accuracy
            )
            high = min(2 * c["rho_p"] * c["R"] * 100 / c["rho"], 1e3)
            rng = da.theory_depth_range(scene, accuracy)
            assert (rng.low, rng.high) == pytest.approx((low, high), rel=ROUND_OFF)
    mu_i = load_scene("sedfoam-avalanche-mu-i")  # mu(I): no Coulomb-number or viscous bounds
    rng = da.theory_depth_range(mu_i, 0.05)
    assert (rng.low, rng.high) == pytest.approx((20 * 0.01, 1e3), rel=ROUND_OFF)


def test_verification_closures_are_refused() -> None:
    from strategies import film_scene

    with pytest.raises(ValueError, match=r"closure = 'newtonian': allowed .*frictional"):
        da.basal_law(film_scene("newtonian", viscosity=1.0))


# --- against solved columns: the in-process finite-volume solve and OpenFOAM --------------------


def _law_gap_bound(scene: Scene, h: float, u_run: float) -> float:
    """|tau_law(h, u_run) - tau_law(h, u_theory)| / (rho g h sin): what the run's velocity
    error alone moves the law's stress by, written out by hand."""
    c = _consts(scene)
    theta = c["theta"]
    weight = c["rho"] * c["g"] * h * math.sin(theta)
    if scene.model.closure == "mu-i":
        u_th = _bagnold_velocity(scene, c, h, theta)
        scale = (
            2.5 * c["d"] / (h**1.5 * math.sqrt(c["rho_b"] * c["g"] * math.cos(theta) / c["rho_p"]))
        )
        normal = c["rho_b"] * c["g"] * h * math.cos(theta)
        gap = normal * abs(_mu_i(scene, scale * u_run) - _mu_i(scene, scale * u_th))
    else:
        u_th = _fc_velocity(c, theta)
        gap = c["rho"] * h * abs(u_run**2 - u_th**2) / (c["A"] ** 2 * c["R"])
    return gap / weight


@pytest.mark.parametrize(
    "name", ["glass-beads-water", "dry-sand-chute", "debris-flow", "sedfoam-avalanche-mu-i"]
)
@pytest.mark.parametrize("depth_factor", [0.5, 1.0, 1.5])
def test_law_against_the_direct_solve(name: str, depth_factor: float) -> None:
    """The law at the solved column's depth-averaged velocity gives its bed shear stress within
    the solve's velocity error (the fluid viscosity, which eq 31 neglects, slows it)."""
    from fricoll.core.local_law import LocalLaw
    from fricoll.solvers.direct import bed_shear_stress, solve_direct

    base = load_scene(name)
    scene = base.with_values({"channel.depth": depth_factor * base.channel.depth})
    h = scene.channel.depth
    sol = solve_direct(scene)
    u_run = sol.discharge / h
    tau_run = bed_shear_stress(LocalLaw.from_scene(scene), sol.u, sol.faces)
    c = _consts(scene)
    weight = c["rho"] * c["g"] * h * math.sin(c["theta"])
    assert tau_run == pytest.approx(weight, rel=1e-10)  # the solve's force balance
    law = da.basal_law(scene)
    gap = abs(float(law.basal_shear_stress(h, u_run)) - tau_run) / weight
    bound = _law_gap_bound(scene, h, u_run)
    assert bound > 0
    assert gap <= bound * (1 + 1e-6) + 1e-10
    assert gap >= bound * (1 - 1e-6) - 1e-10  # not better than the velocity error explains
    # the velocity error is the solve's: a few per mille at most on these scenes
    u_th = _exact_velocity(scene, c, h, c["theta"])
    assert abs(u_run / u_th - 1) < 0.01


@pytest.mark.openfoam
def test_law_against_an_openfoam_run(foam: Any, tmp_path: Path) -> None:
    """One real 1-D run: the law and the exported Voellmy (mu, xi) at the run's depth-averaged
    velocity give its bed shear stress within what the run's discharge error explains."""
    import fricoll

    scene = load_scene("dry-sand-chute")
    result = fricoll.run(scene, out=tmp_path / "run", plot=False, env=foam)
    s = result.summary
    h = scene.channel.depth
    u_run = s["discharge_foam_m2_s"] / h
    tau_run = s["bed_shear_stress_foam_Pa"]
    c = _consts(scene)
    weight = c["rho"] * c["g"] * h * math.sin(c["theta"])
    assert tau_run == pytest.approx(weight, rel=1e-9)
    e = s["discharge_rel_error"]
    assert u_run / _fc_velocity(c, c["theta"]) - 1 == pytest.approx(e, rel=1e-9, abs=1e-12)
    # the run's error moves the stress by ((1 + e)^2 - 1) of the collisional share
    share = 1 - c["k"] * c["rho_b"] / (c["rho"] * math.tan(c["theta"]))
    explained = abs((1 + e) ** 2 - 1) * share
    law = da.basal_law(scene)
    gap = abs(float(law.basal_shear_stress(h, u_run)) - tau_run) / tau_run
    assert gap <= explained * (1 + 1e-6) + 1e-9
    v = da.voellmy_export(scene)
    voellmy = (
        v.mu * c["rho"] * c["g"] * h * math.cos(c["theta"])
        + c["rho"] * c["g"] * u_run**2 / v.xi_m_s2
    )
    assert abs(voellmy - tau_run) / tau_run <= explained * (1 + 1e-6) + 1e-9


# --- the command line ---------------------------------------------------------------------------


def _run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    rc = main(["export", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_voellmy_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run_cli(
        capsys, "dry-sand-chute", "--format", "voellmy", "--depth", "0.05", "--json"
    )
    assert rc == 0
    d = json.loads(out)
    assert {"mu", "xi_m_s2", "depth_m", "valid_depth_range_m"} <= d.keys()
    c = _consts(load_scene("dry-sand-chute"))
    assert d["depth_m"] == 0.05
    assert d["mu"] == pytest.approx(c["k"] * c["rho_b"] / c["rho"], rel=ROUND_OFF)
    assert d["xi_m_s2"] == pytest.approx(c["g"] * c["A"] ** 2 * c["R"] / 0.05, rel=ROUND_OFF)
    lo, hi = d["valid_depth_range_m"]
    assert (lo, hi) == pytest.approx((0.05 * 0.95**2, 0.05 * 1.05**2), rel=ROUND_OFF)
    rc, text, _ = _run_cli(capsys, "dry-sand-chute", "--depth", "0.05")
    assert rc == 0 and "mu = " in text and "xi = " in text and f"{lo:.6g}" in text


def test_cli_voellmy_mu_i_and_a_cross_section(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run_cli(capsys, "flume-smooth-walls", "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["closure"] == "mu-i" and d["mapping"] == "local-tangent"
    assert "warning:" in err and "sidewalls" in err and "infinitely wide plane" in err
    assert any("sidewalls" in w for w in d["warnings"])


def test_cli_table_reads_back_with_pandas(capsys: pytest.CaptureFixture[str], tmp_path: Path):
    import pandas as pd

    path = tmp_path / "sub" / "law.csv"
    rc, out, _ = _run_cli(
        capsys,
        "dry-sand-chute",
        "--format",
        "table",
        "--out",
        str(path),
        "--depths",
        "0.02:0.1:5",
        "--velocities",
        "0,0.01,0.02",
        "--json",
    )
    assert rc == 0
    assert json.loads(out)["rows"] == 15
    df = pd.read_csv(path)
    assert {"depth_m", "velocity_m_s", "basal_shear_stress_Pa"} <= set(df.columns)
    assert len(df) == 15 and df["steady"].dtype == bool
    scene = load_scene("dry-sand-chute")
    c = _consts(scene)
    expected = c["k"] * c["rho_b"] * c["g"] * df["depth_m"] * math.cos(c["theta"]) + c["rho"] * df[
        "depth_m"
    ] * df["velocity_m_s"] ** 2 / (c["A"] ** 2 * c["R"])
    assert np.allclose(df["basal_shear_stress_Pa"], expected, rtol=1e-11, atol=0)
    assert not df.loc[df["velocity_m_s"] == 0, "steady"].any()
    # the default grid, on standard output
    rc, out, _ = _run_cli(capsys, "sedfoam-avalanche-mu-i", "--format", "table")
    assert rc == 0
    import io

    df = pd.read_csv(io.StringIO(out))
    assert len(df) == da.TABLE_DEPTHS * da.TABLE_VELOCITIES
    assert df["basal_shear_stress_Pa"].gt(0).all()
    assert not df.loc[df["velocity_m_s"] == 0, "steady"].any()  # at rest: the yield slope
    assert df.loc[df["velocity_m_s"] > 0, "steady"].all()  # mu(I) holds every speed steady


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--depth", "-0.1"], [r"--depth = -0\.1 m", r"allowed > 0 m", "a flow depth"]),
        (["--depth", "0.005"], [r"--depth = 0\.005 m", r"allowed \[0\.01, ", r"h/R >= 20"]),
        (["--depth", "0.5"], [r"--depth = 0\.5 m", r"allowed \[0\.01, ", "Coulomb number"]),
        (["--accuracy", "1.5"], [r"--accuracy = 1\.5", r"allowed \(0, 1\)", "relative error"]),
        (
            ["--format", "table", "--depths", "0.02,0.5"],
            [r"--depths value = 0\.5 m", r"allowed \[0\.01, ", "Coulomb"],
        ),
        (
            ["--format", "table", "--velocities=-1,2"],
            [r"--velocities = '-1,2'", ">= 0 m/s", "not negative"],
        ),
        (["--out", "x.csv"], [r"--out = x\.csv", "only with --format table"]),
    ],
)
def test_cli_bad_inputs(
    capsys: pytest.CaptureFixture[str], args: list[str], expected: list[str]
) -> None:
    import re

    rc, out, err = _run_cli(capsys, "dry-sand-chute", *args)
    assert rc == 2 and out == ""
    for pattern in expected:
        assert re.search(pattern, err), (pattern, err)


def test_cli_wrong_closure(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "film.toml"
    path.write_text(
        'name = "film"\n[material]\nparticle_density = 2500.0\nfluid_density = 1000.0\n'
        "fluid_viscosity = 1e-3\nparticle_diameter = 1e-3\nsolid_fraction = 0.5\n"
        'friction_angle = 25.0\n[model]\nclosure = "newtonian"\nviscosity = 1.0\n'
        "[channel]\nslope = 25.0\ndepth = 0.01\n"
    )
    for fmt in ("voellmy", "table"):
        rc, out, err = _run_cli(capsys, str(path), "--format", fmt)
        assert rc == 2 and out == ""
        assert "[model] closure = 'newtonian'" in err
        assert "allowed 'frictional-collisional' or 'mu-i'" in err
        assert "without grains" in err
