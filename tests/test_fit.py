"""``fricoll fit``: recovery of known constants from synthetic data, identifiability, bad data.

Synthetic data sets are made from a known scene with the core's analytic steady states (or the
in-process section solver) plus Gaussian noise from a fixed seed; the fit starts from other
values and must land within its own stated uncertainty.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fricoll
from fricoll.cli.main import main
from fricoll.core.flow import channel_flow
from fricoll.core.mu_i import bagnold_flow
from fricoll.core.scene import Scene
from fricoll.core.viscoplastic import viscoplastic_flow
from fricoll.foam.environment import FoamEnvironment
from fricoll.studies.fit.calibrate import fit
from fricoll.studies.fit.data import read_data
from fricoll.studies.fit.forward import SectionModel, forward_model
from fricoll.studies.fit.keys import resolve_keys
from fricoll.studies.fit.lsq import fit_constants

#: a fit "within its stated uncertainty": |fitted - true| below this many standard deviations
#: (a fixed seed: 3 std would fail by chance once in 370 seeds)
WITHIN_STD = 3.0


def _csv(path: Path, **cols: object) -> Path:
    arrays = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in cols.items()}
    n = max(a.size for a in arrays.values())
    lines = [",".join(arrays)]
    for i in range(n):
        lines.append(",".join(repr(float(a[i] if a.size > 1 else a[0])) for a in arrays.values()))
    path.write_text("\n".join(lines) + "\n")
    return path


def _within(entry: dict, truth: float) -> bool:
    return abs(entry["value"] - truth) <= WITHIN_STD * entry["std"]


def _profile_data(truth: Scene, rng: np.random.Generator, n: int = 30, rel: float = 0.01):
    h = truth.channel.depth
    y = np.linspace(0.02, 0.95, n) * h
    u = channel_flow(truth).velocity(y)
    return y, u + rng.normal(0.0, rel * float(u.max()), n)


def _flume_series(truth: Scene, rng: np.random.Generator, rel: float = 0.01):
    """Mean velocities at three slopes and three depths, with 1 % noise and its sigma."""
    rows = []
    for slope in (22.0, 25.0, 28.0):
        for h in (0.02, 0.05, 0.1):
            v = channel_flow(truth.with_values({"channel.slope": slope, "channel.depth": h}))
            rows.append((slope, h, v.mean_velocity))
    s, h, v = (np.array(c) for c in zip(*rows, strict=True))
    sigma = rel * v
    return s, h, v + rng.normal(0.0, 1.0, v.size) * sigma, sigma


# --- recovery ----------------------------------------------------------------------------------


def test_profile_fit_recovers_A_within_its_std_and_writes_a_loadable_scene(tmp_path: Path):
    scene = fricoll.load_scene("glass-beads-water")  # A = 1
    truth = scene.with_values({"model.A": 0.8})
    y, u = _profile_data(truth, np.random.default_rng(1))
    data = _csv(tmp_path / "profile.csv", y_m=y, u_m_s=u)
    doc = fit(scene, data, "model.A", tmp_path / "out", check=False)
    a = doc["model.A"]
    assert a["identifiable"] and _within(a, 0.8)
    assert 0 < a["std"] < 0.05 * a["value"]  # 30 points at 1 %: a tight constant
    assert doc["weighting"]["sigma_given"] is False
    assert "estimated" in doc["weighting"]["sigma_source"]
    fitted = fricoll.load_scene(tmp_path / "out" / "fitted.toml")
    assert a["value"] == pytest.approx(fitted.model.A, rel=1e-12)
    assert (tmp_path / "out" / "residuals.png").stat().st_size > 10_000
    on_disk = json.loads((tmp_path / "out" / "fit.json").read_text())
    assert on_disk["model.A"]["value"] == a["value"] and on_disk["check"]["status"] == "skipped"


def test_given_sigma_is_used_and_the_covariance_is_not_rescaled(tmp_path: Path):
    scene = fricoll.load_scene("glass-beads-water")
    truth = scene.with_values({"model.A": 0.9})
    y, u = _profile_data(truth, np.random.default_rng(5))
    sigma = np.full(y.size, 0.01 * float(np.max(u)))
    d1 = fit(scene, _csv(tmp_path / "a.csv", y_m=y, u_m_s=u, u_std_m_s=sigma), "model.A",
             tmp_path / "a", check=False)  # fmt: skip
    d2 = fit(scene, _csv(tmp_path / "b.csv", y_m=y, u_m_s=u, u_std_m_s=10 * sigma), "model.A",
             tmp_path / "b", check=False)  # fmt: skip
    assert d1["weighting"]["sigma_given"] and d1["weighting"]["sigma_estimate"] is None
    assert d1["model.A"]["value"] == pytest.approx(d2["model.A"]["value"], rel=1e-9)
    assert d2["model.A"]["std"] == pytest.approx(10 * d1["model.A"]["std"], rel=1e-6)
    assert _within(d1["model.A"], 0.9)


@settings(max_examples=15, deadline=None)
@given(a=st.floats(0.2, 5.0), slope=st.floats(24.0, 40.0))
def test_noise_free_profile_gives_back_A(a: float, slope: float) -> None:
    scene = fricoll.load_scene("glass-beads-water")
    truth = scene.with_values({"model.A": a, "model.C": 1e-3, "channel.slope": slope})
    start = truth.with_values({"model.A": 1.0})
    h = truth.channel.depth
    y = np.linspace(0.05, 0.9, 12) * h
    u = channel_flow(truth).velocity(y)
    u = u * (1 + 1e-9 * np.cos(np.arange(y.size)))  # a residual for the noise estimate
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        data = read_data(_csv(Path(d) / "p.csv", y_m=y, u_m_s=u), start)
    out = fit_constants(forward_model(start, data), data, resolve_keys(start, ["model.A"], data))
    assert out.fitted["model.A"] == pytest.approx(a, rel=1e-6)


def test_coverage_about_68_percent_within_one_std(tmp_path: Path):
    """Over many noisy flume series ~68 % of the fits lie within 1 std of the truth."""
    scene = fricoll.load_scene("glass-beads-water")
    truth = scene.with_values({"model.A": 0.8, "model.friction_coefficient": 0.5})
    start = scene.with_values({"model.friction_coefficient": 0.45})
    rng = np.random.default_rng(12345)
    trials = 150
    hits = {"model.A": 0, "model.friction_coefficient": 0}
    for i in range(trials):
        s, h, v, sig = _flume_series(truth, rng)
        path = _csv(tmp_path / f"d{i}.csv", slope_deg=s, depth_m=h, mean_velocity_m_s=v, sigma=sig)
        data = read_data(path, start)
        keys = resolve_keys(start, list(hits), data)
        out = fit_constants(forward_model(start, data), data, keys)
        for r in out.keys:
            true = 0.8 if r.key == "model.A" else 0.5
            assert r.identifiable and r.value is not None and r.std is not None
            hits[r.key] += abs(r.value - true) <= r.std
    for key, n in hits.items():
        assert 0.55 <= n / trials <= 0.80, (key, n / trials)  # binomial sd at 68 %: 0.038


def test_several_slopes_separate_A_from_k(tmp_path: Path):
    scene = fricoll.load_scene("glass-beads-water")  # A = 1, k = tan 30 deg
    truth = scene.with_values({"model.A": 0.8, "model.friction_coefficient": 0.5})
    s, h, v, sig = _flume_series(truth, np.random.default_rng(7))
    data = _csv(tmp_path / "series.csv", slope_deg=s, depth_m=h, mean_velocity_m_s=v, sigma=sig)
    doc = fit(scene, data, "model.A,model.friction_coefficient", tmp_path / "out", check=False)
    assert _within(doc["model.A"], 0.8)
    assert _within(doc["model.friction_coefficient"], 0.5)
    assert doc["held_keys"] == {}
    corr = np.array(doc["correlation"]["matrix"])
    assert corr.shape == (2, 2) and abs(corr[0, 1]) < 1  # correlated, not degenerate
    fitted = fricoll.load_scene(tmp_path / "out" / "fitted.toml")
    assert fitted.friction_coefficient == pytest.approx(doc["model.friction_coefficient"]["value"])


def test_one_slope_cannot_separate_A_from_k(tmp_path: Path):
    scene = fricoll.load_scene("glass-beads-water")
    truth = scene.with_values({"model.A": 0.8})
    y, u = _profile_data(truth, np.random.default_rng(3))
    data = _csv(tmp_path / "profile.csv", y_m=y, u_m_s=u)
    doc = fit(scene, data, "model.A,model.friction_coefficient", tmp_path / "out", check=False)
    k = doc["model.friction_coefficient"]
    assert k["identifiable"] is False and k["value"] is None and k["std"] is None
    assert "slope_deg" in k["reason"] and "model.A" in k["reason"]
    # A carries V alone, conditional on k at the scene's value (the truth here)
    assert doc["model.A"]["conditional_on"] == {"model.friction_coefficient": k["held_at"]}
    assert _within(doc["model.A"], 0.8)
    fitted = fricoll.load_scene(tmp_path / "out" / "fitted.toml")
    assert fitted.friction_coefficient == scene.friction_coefficient


def test_C_is_reported_as_not_identifiable_from_a_profile(tmp_path: Path):
    scene = fricoll.load_scene("dry-sand-chute")  # A = 0.8, C = 0.6
    truth = scene.with_values({"model.A": 0.7, "model.C": 0.3})
    y, u = _profile_data(truth, np.random.default_rng(11))
    data = _csv(tmp_path / "profile.csv", y_m=y, u_m_s=u)
    doc = fit(scene, data, "model.A,model.C", tmp_path / "out", check=False)
    c = doc["model.C"]
    assert c == {**c, "value": None, "std": None, "identifiable": False, "held_at": 0.6}
    assert "granular pressure" in c["reason"]
    assert _within(doc["model.A"], 0.7)
    assert fricoll.load_scene(tmp_path / "out" / "fitted.toml").model.C == 0.6


def test_mu_i_constants_need_several_slopes(tmp_path: Path):
    scene = fricoll.load_scene("sedfoam-avalanche-mu-i")  # mu_s 0.38, mu_2 0.64, I_0 0.3
    truth = scene.with_values({"model.mu_s": 0.36, "model.mu_2": 0.66, "model.I_0": 0.25})
    rng = np.random.default_rng(2)
    rows = []
    for slope in (22.0, 24.0, 26.0, 28.0, 30.0):
        b = bagnold_flow(truth.with_values({"channel.slope": slope}))
        for y in np.linspace(0.05, 0.45, 8):
            rows.append((slope, y, float(b.velocity(y)) * (1 + 0.01 * rng.normal())))
    s, y, u = (np.array(c) for c in zip(*rows, strict=True))
    keys = "model.mu_s,model.mu_2,model.I_0"
    many = fit(scene, _csv(tmp_path / "m.csv", slope_deg=s, y_m=y, u_m_s=u), keys,
               tmp_path / "m", check=False, noise="relative")  # fmt: skip
    for key, true in (("model.mu_s", 0.36), ("model.mu_2", 0.66), ("model.I_0", 0.25)):
        assert many[key]["identifiable"] and _within(many[key], true), key
    one = s == 26.0
    single = fit(scene, _csv(tmp_path / "o.csv", y_m=y[one], u_m_s=u[one]), keys,
                 tmp_path / "o", check=False, noise="relative")  # fmt: skip
    assert single["fitted_keys"] == ["model.mu_s"]
    for key in ("model.mu_2", "model.I_0"):
        assert single[key]["value"] is None and single[key]["std"] is None
        assert "I = I_0" in single[key]["reason"]


def test_bingham_film_gives_back_yield_stress_and_viscosity(tmp_path: Path):
    scene = fricoll.load_scene("glass-beads-water").with_values(
        {"model.closure": "bingham", "model.viscosity": 2.0, "model.yield_stress": 50.0}
    )
    truth = scene.with_values({"model.viscosity": 3.0, "model.yield_stress": 80.0})
    h = truth.channel.depth
    y = np.linspace(0.02, 0.98, 40) * h
    u = viscoplastic_flow(truth).velocity(y)
    u = u + np.random.default_rng(4).normal(0.0, 0.005 * float(u.max()), y.size)
    doc = fit(scene, _csv(tmp_path / "b.csv", y_m=y, u_m_s=u), "model.yield_stress,model.viscosity",
              tmp_path / "b", check=False)  # fmt: skip
    assert _within(doc["model.yield_stress"], 80.0) and _within(doc["model.viscosity"], 3.0)


def test_section_discharges_fit_on_the_in_process_solver(tmp_path: Path):
    scene = fricoll.load_scene("flume-rough-walls")
    truth = scene.with_values({"model.A": 0.8})
    depths = np.array([0.05, 0.08, 0.1, 0.14])
    data = _csv(tmp_path / "q.csv", depth_m=depths, discharge_m3_s=np.ones(4))
    q = SectionModel(truth, read_data(data, truth), cells=8).predict({})
    q = q * (1 + 0.01 * np.random.default_rng(9).normal(size=q.size))
    _csv(data, depth_m=depths, discharge_m3_s=q)
    doc = fit(scene, data, "model.A,model.C", tmp_path / "out", check=False, section_cells=8)
    assert _within(doc["model.A"], 0.8)
    assert doc["model.C"]["identifiable"] is False
    assert "section solver" in doc["forward_model"]


def test_viscous_forward_model_gives_back_A_where_the_analytic_one_is_biased(tmp_path: Path):
    """Data from the column with the fluid's viscous stress (what OpenFOAM solves): the viscous
    forward model returns A, eq (30)-(31) alone is off by the fluid's share of the stress."""
    from fricoll.solvers.direct import viscous_reference

    scene = fricoll.load_scene("glass-beads-water")
    truth = scene.with_values({"model.A": 0.8})
    depths = np.array([0.03, 0.06, 0.1, 0.15])
    q = [viscous_reference(truth.with_values({"channel.depth": h})).discharge for h in depths]
    q = np.array(q) * (1 + 1e-9 * np.cos(np.arange(depths.size)))  # a residual to estimate
    data = _csv(tmp_path / "q.csv", depth_m=depths, discharge_m2_s=q)
    viscous = fit(scene, data, "model.A", tmp_path / "v", check=False, forward="viscous")
    analytic = fit(scene, data, "model.A", tmp_path / "a", check=False)
    assert viscous["model.A"]["value"] == pytest.approx(0.8, rel=1e-6)
    assert "viscous" in viscous["forward_model"]
    bias = analytic["model.A"]["value"] / 0.8 - 1
    assert -5e-3 < bias < -1e-4  # the fluid carries part of the stress: a smaller A fits
    with pytest.raises(ValueError, match="--forward viscous: allowed only"):
        fit(fricoll.load_scene("flume-rough-walls"), data, "model.A", tmp_path / "s",
            check=False, forward="viscous")  # fmt: skip


def test_a_constant_the_noise_hides_is_not_returned_as_a_number(tmp_path: Path):
    """A yield stress far below what the noise can resolve: its relative std is huge."""
    scene = fricoll.load_scene("glass-beads-water").with_values(
        {"model.closure": "bingham", "model.viscosity": 2.0, "model.yield_stress": 1.0}
    )
    h = scene.channel.depth
    y = np.linspace(0.02, 0.9, 20) * h
    u = viscoplastic_flow(scene.with_values({"model.yield_stress": 1e-3})).velocity(y)
    u = u + np.random.default_rng(6).normal(0.0, 0.05 * float(u.max()), y.size)
    doc = fit(scene, _csv(tmp_path / "b.csv", y_m=y, u_m_s=u), "model.viscosity,model.yield_stress",
              tmp_path / "b", check=False)  # fmt: skip
    ty = doc["model.yield_stress"]
    assert ty["identifiable"] is False and ty["value"] is None and ty["std"] is None
    assert "relative std" in ty["reason"] or "bound" in ty["reason"]
    assert doc["model.viscosity"]["identifiable"] is True
    assert _within(doc["model.viscosity"], 2.0)


def test_slopes_too_close_for_the_noise_leave_k_unpinned(tmp_path: Path):
    """Three slopes 1 deg apart at 5 % noise: k's relative std is far above 0.5."""
    scene = fricoll.load_scene("glass-beads-water")
    truth = scene.with_values({"model.A": 0.8, "model.friction_coefficient": 0.5})
    rows = [
        (s, h, channel_flow(truth.with_values({"channel.slope": s, "channel.depth": h})))
        for s in (24.0, 25.0, 26.0)
        for h in (0.02, 0.05, 0.1)
    ]
    v = np.array([f.mean_velocity for _, _, f in rows])
    v = v * (1 + 0.05 * np.random.default_rng(3).normal(size=v.size))
    data = _csv(tmp_path / "d.csv", slope_deg=[r[0] for r in rows], depth_m=[r[1] for r in rows],
                mean_velocity_m_s=v)  # fmt: skip
    doc = fit(scene, data, "model.A,model.friction_coefficient", tmp_path / "o", check=False,
              noise="relative")  # fmt: skip
    k = doc["model.friction_coefficient"]
    assert k["identifiable"] is False and k["value"] is None
    assert "relative std" in k["reason"] and "--max-rel-std" in k["reason"]
    assert doc["model.A"]["identifiable"] is True
    assert doc["model.A"]["conditional_on"] == {"model.friction_coefficient": k["held_at"]}
    # the singular values at the start are both well above zero: it is the noise, not the model
    assert min(doc["sensitivity_at_start"]["singular_values"]) > 1e-3


def test_section_refuses_a_profile(tmp_path: Path):
    scene = fricoll.load_scene("flume-rough-walls")
    data = _csv(tmp_path / "p.csv", y_m=[0.01, 0.02, 0.03], u_m_s=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"cross-section.*mean velocities or discharges"):
        fit(scene, data, "model.A", tmp_path / "out", check=False)


def test_fitted_values_outside_the_steady_window_are_reported_not_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = fricoll.load_scene("dry-sand-chute")  # slope 34 deg, theta2 72.8 deg with A = 0.8
    truth = scene.with_values({"model.A": 7.0, "model.C": 0.3})  # theta2 above 34 deg
    y, u = _profile_data(truth, np.random.default_rng(8))
    data = _csv(tmp_path / "p.csv", y_m=y, u_m_s=u)
    out = tmp_path / "out"
    out.mkdir()
    (out / "fitted.toml").write_text("# an earlier fit's\n")
    # with the scene's C = 0.6, A = 7 puts theta2 below the slope: no valid fitted scene
    assert main(["fit", "dry-sand-chute", str(data), "--fit", "model.A", "--out", str(out)]) == 1
    doc = json.loads((out / "fit.json").read_text())
    assert _within(doc["model.A"], 7.0)
    assert doc["fitted_scene"]["valid"] is False
    assert "theta2" in doc["fitted_scene"]["problems"][0]
    assert doc["check"]["status"] == "skipped" and not (out / "fitted.toml").exists()
    assert "no valid scene" in capsys.readouterr().out


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("y_m\n0.01\n0.02\n", "measured columns: none"),
        ("u_m_s\n0.01\n0.02\n", "missing column 'y_m'"),
        ("mean_velocity_m_s\n0.01\n0.02\n", "missing column 'depth_m'"),
        ("y_m,u_m_s\n0.01,0.1\n0.02,nan\n", "line 3, u_m_s = nan: allowed a finite number"),
        ("y_m,u_m_s\n0.01,0.1\n0.02,fast\n", "line 3, u_m_s = 'fast': allowed a number"),
        ("depth_m,discharge_m2_s\n-0.1,0.1\n0.2,0.3\n", r"line 2, depth_m = -0.1: allowed > 0"),
        ("y_m,u_m_s\n0.01,0.1\n0.2,0.3\n", r"line 3, y_m = 0.2: allowed < the depth h = 0.1 m"),
        ("y_m,u_m_s,depth_m\n0.01,0.1,0.05\n0.06,0.3,0.05\n", "y_m = 0.06: allowed < the depth"),
        ("y_m,u_m_s,u_std_m_s\n0.01,0.1,0\n0.02,0.2,0.1\n", "u_std_m_s = 0: allowed > 0"),
        ("y_m,u_m_s\n0.01,0.1\n", "1 data rows: allowed at least 2"),
        ("depth_m,discharge_m2_s,mean_velocity_m_s\n0.1,1,1\n0.2,1,1\n", "exactly one of"),
        ("depth_m,discharge_m3_s\n0.1,1\n0.2,1\n", "needs a cross-section"),
        ("y_m,u_m_s,slope_deg\n0.01,0.1,95\n0.02,0.2,25\n", r"slope_deg = 95: allowed \(0, 90\)"),
    ],
)
def test_bad_data_files_are_named_with_line_column_value_and_reason(
    tmp_path: Path, text: str, match: str
) -> None:
    scene = fricoll.load_scene("glass-beads-water")  # depth 0.1 m
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_data(path, scene)


def test_slope_outside_the_steady_window_is_a_scene_error(tmp_path: Path):
    scene = fricoll.load_scene("glass-beads-water")  # theta1 about 15 deg
    data = _csv(tmp_path / "d.csv", slope_deg=[10.0, 25.0], depth_m=0.1, discharge_m2_s=[1, 2])
    with pytest.raises(fricoll.base.errors.SceneError, match=r"slope 10 deg.*theta1"):
        fit(scene, data, "model.A", tmp_path / "out", check=False)


@pytest.mark.parametrize(
    ("keys", "match"),
    [
        ("model.mu_s", "closure 'frictional-collisional': model.A.*does not use it"),
        ("model.B", "no such scene key"),
        ("channel.slope", "not a model constant"),
        ("model.A,model.A", "model.A given twice"),
        ("model.friction_coefficient,material.friction_angle", "one constant"),
    ],
)
def test_bad_keys_say_what_is_allowed(tmp_path: Path, keys: str, match: str) -> None:
    scene = fricoll.load_scene("glass-beads-water")
    data = _csv(tmp_path / "p.csv", y_m=[0.01, 0.02, 0.03], u_m_s=[0.01, 0.02, 0.03])
    with pytest.raises(ValueError, match=match):
        fit(scene, data, keys, tmp_path / "out", check=False)


def test_friction_angle_is_refused_when_the_scene_sets_k(tmp_path: Path) -> None:
    scene = fricoll.load_scene("glass-beads-water").with_values({"model.friction_coefficient": 0.5})
    data = _csv(tmp_path / "p.csv", y_m=[0.01, 0.02, 0.03], u_m_s=[0.01, 0.02, 0.03])
    with pytest.raises(ValueError, match=r"does not enter k; allowed model\.friction_coefficient"):
        fit(scene, data, "material.friction_angle", tmp_path / "out", check=False)


def test_a_spreadsheet_byte_order_mark_and_comments_are_read(tmp_path: Path) -> None:
    scene = fricoll.load_scene("glass-beads-water")
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbf# from a flume\ny_m,u_m_s,note\n0.01,0.1,a\n0.02,0.2,b\n")
    data = read_data(path, scene)
    assert data.kind == "profile" and data.n == 2 and data.ignored_columns == ("note",)
    assert data.sigma is None and list(data.slope_deg) == [25.0, 25.0]


def test_cli_bad_key_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = _csv(tmp_path / "p.csv", y_m=[0.01, 0.02, 0.03], u_m_s=[0.01, 0.02, 0.03])
    status = main(["fit", "glass-beads-water", str(data), "--fit", "model.I_0", "--no-check"])
    assert status == 2
    assert "--fit model.I_0: allowed" in capsys.readouterr().err


# --- end to end with OpenFOAM ------------------------------------------------------------------


@pytest.mark.openfoam
def test_cli_fit_with_the_openfoam_check(
    foam: FoamEnvironment, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = fricoll.load_scene("glass-beads-water")
    truth = scene.with_values({"model.A": 0.8})
    y, u = _profile_data(truth, np.random.default_rng(21))
    data = _csv(tmp_path / "profile.csv", y_m=y, u_m_s=u)
    out = tmp_path / "out"
    argv = ["fit", "glass-beads-water", str(data), "--fit", "model.A,model.C", "--out", str(out)]
    assert main([*argv, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    doc = json.loads((out / "fit.json").read_text())
    assert printed == doc
    assert _within(doc["model.A"], 0.8) and doc["model.C"]["identifiable"] is False
    chk = doc["check"]
    assert chk["status"] == "ok", chk
    summary = json.loads((out / "check" / "summary.json").read_text())
    assert chk["foam"] == summary["discharge_foam_m2_s"]
    fitted = fricoll.load_scene(out / "fitted.toml")
    assert summary["scene"] == fitted.name
    # OpenFOAM keeps the fluid's viscous stress, which eq (31) leaves out (README): 0.15 % here
    assert abs(chk["foam_vs_fitted_model_rel_error"]) < 5e-3
    vs = chk["vs_data"]
    assert vs["rows"] == y.size
    assert vs["rms_data_minus_foam_m_s"] == pytest.approx(
        vs["rms_data_minus_fitted_model_m_s"], rel=0.05
    )
    assert (out / "residuals.png").is_file()
    assert main(argv) == 0  # again, into the same folder, with the printed summary
    text = capsys.readouterr().out
    assert "model.A = " in text and "OpenFOAM check" in text and "not identifiable" in text
    assert math.isfinite(json.loads((out / "fit.json").read_text())["model.A"]["std"])


@pytest.mark.openfoam
def test_viscous_fit_matches_its_openfoam_check(foam: FoamEnvironment, tmp_path: Path) -> None:
    """The flume series shipped in docs/data, fitted on the column with the fluid's stress: the
    OpenFOAM run of the fitted scene gives the fitted model's mean velocity."""
    data = Path(__file__).parents[1] / "docs" / "data" / "fit-flume-series.csv"
    out = tmp_path / "out"
    keys = "model.A,model.friction_coefficient"
    argv = ["fit", "glass-beads-water", str(data), "--fit", keys, "--out", str(out)]
    assert main([*argv, "--forward", "viscous"]) == 0
    doc = json.loads((out / "fit.json").read_text())
    assert _within(doc["model.A"], 0.8) and _within(doc["model.friction_coefficient"], 0.5)
    assert doc["check"]["quantity"] == "mean_velocity_m_s"
    # the column's discretisation (640 cells) against the continuous law: docs/benchmarks.md
    assert abs(doc["check"]["foam_vs_fitted_model_rel_error"]) < 1e-4
    assert doc["check"]["vs_data"]["rows"] == 1  # the scene's own slope and depth


@pytest.mark.openfoam
def test_a_failed_check_is_reported_with_its_case(
    foam: FoamEnvironment, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = fricoll.load_scene("glass-beads-water")
    y, u = _profile_data(scene.with_values({"model.A": 0.8}), np.random.default_rng(22))
    data = _csv(tmp_path / "profile.csv", y_m=y, u_m_s=u)
    out = tmp_path / "out"
    argv = ["fit", "glass-beads-water", str(data), "--fit", "model.A", "--out", str(out)]
    assert main([*argv, "--timeout", "0.01"]) == 1  # the solver is stopped at once
    doc = json.loads((out / "fit.json").read_text())
    chk = doc["check"]
    assert chk["status"] == "failed" and "timed out" in chk["error"]
    assert Path(chk["case_kept"]).is_dir()
    assert (out / "fitted.toml").is_file() and _within(doc["model.A"], 0.8)
    assert "OpenFOAM check FAILED" in capsys.readouterr().out
