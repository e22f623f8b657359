"""`fricoll theory`: JSON summary, profile CSV, and clean failures on bad input."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from fricoll.cli.main import main
from fricoll.core.scene import Mesh, Solver, default_scene, scene_to_toml
from strategies import PROFILE_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"
FRICOLL = Path(sys.executable).with_name("fricoll")
COLUMNS = PROFILE_COLUMNS

# glass beads in water, 25 deg, 10 cm (see test_theory.py for the arithmetic)
GB_V = math.sqrt(
    9.81
    * 1.5e-3
    * math.cos(math.radians(25))
    * (math.tan(math.radians(25)) - 9 / 19 / math.sqrt(3))
)  # 0.0507108 m/s


def _no_nan(const: str) -> float:
    raise AssertionError(f"non-JSON constant {const} in the output")


def run(*args: str) -> subprocess.CompletedProcess[str]:
    exe = [str(FRICOLL)] if FRICOLL.exists() else [sys.executable, "-m", "fricoll.cli"]
    return subprocess.run([*exe, *args], capture_output=True, text=True, timeout=120, check=False)


def call(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def write_scene(path: Path, **channel: float) -> Path:
    text = scene_to_toml(default_scene())
    for key, value in channel.items():
        old = f"{key} = {getattr(default_scene().channel, key)!r}"
        assert old in text
        text = text.replace(old, f"{key} = {value!r}")
    path.write_text(text)
    return path


def test_theory_json_in_a_real_process() -> None:
    res = run("theory", str(SCENES / "glass-beads-water.toml"))
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    out = json.loads(res.stdout, parse_constant=_no_nan)
    for key in (
        "theta1_deg",
        "theta2_deg",
        "regime",
        "discharge_m2_s",
        "mean_velocity_m_s",
        "surface_layer_thickness_m",
        "defaults",
    ):
        assert key in out, key
    # theta1 = atan(tan30 * 9/19) = 15.2953 deg, theta2 = atan(9/19 * (2 + tan30)) = 50.6790 deg
    assert math.isclose(out["theta1_deg"], 15.29534, rel_tol=1e-6)
    assert math.isclose(out["theta2_deg"], 50.67905, rel_tol=1e-6)
    assert out["regime"] == "frictional-collisional"
    assert math.isclose(out["mean_velocity_m_s"], GB_V, rel_tol=1e-9)
    assert math.isclose(out["discharge_m2_s"], 0.1 * GB_V, rel_tol=1e-9)
    # delta = T0/(g cos theta) = 4.15027e-4 m (see test_boundary_layer.py)
    assert math.isclose(out["surface_layer_thickness_m"], 4.150268e-4, rel_tol=1e-6)
    d = out["defaults"]
    assert d["channel.gravity"] == 9.81 and d["model.closure"] == "frictional-collisional"
    assert d["boundary_layer.wall_restitution"] == 0.9
    assert d["mesh.cells"] == Mesh().cells and d["solver.initial"] == Solver().initial
    assert math.isclose(d["model.friction_coefficient"], 1 / math.sqrt(3), rel_tol=1e-12)
    assert "model.A" not in d and "channel.slope" not in d
    assert out["warnings"] == []


def test_bad_input_in_a_real_process(tmp_path: Path) -> None:
    bad = write_scene(tmp_path / "steep.toml", slope=70.0)
    res = run("theory", str(bad))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr and res.stdout == ""
    assert f"fricoll: error: invalid scene {bad}" in res.stderr
    assert "[channel] slope = 70.0" in res.stderr and "splashing flow" in res.stderr


def test_default_scene_without_argument(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = call(capsys, "theory")
    assert rc == 0 and err == ""
    s = json.loads(out, parse_constant=_no_nan)
    assert s["scene"] == "glass-beads-water" and s["source"] == "<default scene>"
    assert s["slope_deg"] == 25.0
    # derived constants, by hand: rho = 1900, rho' = 900, B = 1/A^2 = 1, A^2 C = 0.5
    der = s["derived"]
    assert der["mixture_density_kg_m3"] == 1900.0 and der["buoyant_density_kg_m3"] == 900.0
    assert der["B"] == 1.0 and der["A2C"] == 0.5
    # h/R = 0.1/0.0015 = 66.67; solid mass flux rho_p phi q = 2500 * 0.6 * 0.00507108 = 7.60662
    assert math.isclose(der["h_over_R"], 0.1 / 1.5e-3, rel_tol=1e-12)
    assert math.isclose(s["solid_mass_flux_kg_m_s"], 1500 * 0.1 * GB_V, rel_tol=1e-9)
    # the layer block and the mu(I) block: 25 deg is outside the mu(I) window
    assert math.isclose(s["boundary_layer"]["thickness_m"], s["surface_layer_thickness_m"])
    assert "error" not in s["boundary_layer"]
    assert "error" in s["mu_i"] and "no steady mu(I) flow" in s["mu_i"]["error"]
    assert s["constants"]["channel"]["depth"] == 0.1


@pytest.mark.parametrize("points", [2, 7, 101])
def test_profile_csv(capsys: pytest.CaptureFixture[str], tmp_path: Path, points: int) -> None:
    csv_path = tmp_path / "sub" / "dir" / "out.csv"
    rc, out, _ = call(
        capsys,
        "theory",
        str(SCENES / "glass-beads-water.toml"),
        "--profile",
        str(csv_path),
        "--points",
        str(points),
    )
    assert rc == 0
    assert json.loads(out)["profile_csv"] == str(csv_path)
    with csv_path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == COLUMNS
    body = [[float(v) for v in r] for r in rows[1:]]
    assert len(body) == points
    assert all(len(r) == len(COLUMNS) and all(math.isfinite(v) for v in r) for r in body)
    for i, r in enumerate(body):
        y = 0.1 * i / points  # y_i = h i/N, the singular surface left out
        assert math.isclose(r[0], y, rel_tol=1e-9, abs_tol=1e-15)
        assert math.isclose(r[1], -GB_V * math.log(1 - y / 0.1), rel_tol=1e-8, abs_tol=1e-15)
        assert math.isclose(r[2], GB_V / (0.1 - y), rel_tol=1e-8)
        # tau = 1900 * 9.81 * sin 25 * (h - y); N_Co = 2500 * 0.0015/(1900 (h - y))
        assert math.isclose(
            r[3], 1900 * 9.81 * math.sin(math.radians(25)) * (0.1 - y), rel_tol=1e-8
        )
        assert math.isclose(r[6], 3.75 / (1900 * (0.1 - y)), rel_tol=1e-8)
        assert 0 < r[5] < r[4]


def test_composite_csv(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "composite.csv"
    rc, out, _ = call(capsys, "theory", "--composite", str(path), "--points", "20")
    assert rc == 0 and json.loads(out)["composite_csv"] == str(path)
    rows = list(csv.reader(path.open(newline="")))
    assert rows[0] == ["y_m", "u_m_s", "solid_fraction", "region"]
    assert len(rows) == 1 + 2 * 20
    assert [r[3] for r in rows[1:]] == ["core"] * 20 + ["layer"] * 20


def test_warnings_go_to_stderr(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    thin = write_scene(tmp_path / "thin.toml", depth=0.02)
    rc, out, err = call(capsys, "theory", str(thin))
    assert rc == 0
    assert err.startswith("warning: [channel] depth = 0.02") and "thin flow" in err
    lines = [ln.removeprefix("warning: ") for ln in err.rstrip("\n").split("\n")]
    assert json.loads(out)["warnings"] == lines  # the thin flow and the fluid-viscosity deficit


@pytest.mark.parametrize(
    ("line", "pieces"),
    [
        (None, ["cannot read the file", "No such file"]),
        ("[material", ["not valid TOML"]),
        ("slope = 5.0", ["[channel] slope = 5.0", "immature sliding flow", "15.3", "50.68"]),
        ("depth = -1.0", ["[channel] depth = -1.0", "allowed > 0"]),
        ("particle_density = 900.0", ["particle_density = 900.0", "as light as the fluid"]),
        ("solid_fraction = 0.7", ["solid_fraction = 0.7", "random close packing"]),
        ("wall_restitution = 1.0", ["wall_restitution = 1.0", "1 - e_w^2"]),
    ],
)
def test_bad_scene_exits_2_with_message(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, line: str | None, pieces: list[str]
) -> None:
    """The default scene with one line replaced (``None``: no file at all)."""
    path = tmp_path / "bad.toml"
    if line is not None:
        key = line.split(" = ")[0]
        lines = scene_to_toml(default_scene()).splitlines()
        hits = [i for i, old in enumerate(lines) if old.startswith(f"{key} = ") or old == f"{key}]"]
        assert len(hits) == 1
        lines[hits[0]] = line
        path.write_text("\n".join(lines) + "\n")
    rc, out, err = call(capsys, "theory", str(path))
    assert rc == 2 and out == ""
    assert err.startswith("fricoll: error: ") and str(path) in err
    assert "Traceback" not in err
    for piece in pieces:
        assert piece in err, piece


def test_bad_points(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = call(capsys, "theory", "--profile", str(tmp_path / "p.csv"), "--points", "1")
    assert rc == 2 and "--points = 1" in err and "at least 2" in err and "Traceback" not in err
    assert not (tmp_path / "p.csv").exists()
    with pytest.raises(SystemExit) as exc:
        main(["theory", "--points", "many"])
    assert exc.value.code == 2
    assert "invalid int value" in capsys.readouterr().err


def test_unwritable_profile_path(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    rc, out, err = call(capsys, "theory", "--profile", str(blocker / "out.csv"))
    assert rc == 1 and out == ""
    assert err.startswith("fricoll: error: ") and str(blocker) in err
    assert "Traceback" not in err


def test_composite_for_a_flow_thinner_than_the_layer(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # delta = 4.15e-4 m for the glass beads; a 3e-4 m flow is a valid (warned) scene
    thin = write_scene(tmp_path / "film.toml", depth=3e-4)
    rc, out, err = call(capsys, "theory", str(thin))
    assert rc == 0
    layer = json.loads(out)["boundary_layer"]
    assert "not larger than the collisional layer" in layer["error"]
    rc, out, err = call(capsys, "theory", str(thin), "--composite", str(tmp_path / "c.csv"))
    assert rc == 1 and "fricoll: error: depth h = 0.0003 m" in err and "Traceback" not in err


def test_mu_i_scene_summary(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    text = scene_to_toml(default_scene()).replace(
        'closure = "frictional-collisional"', 'closure = "mu-i"'
    )
    text = text.replace("slope = 25.0", "slope = 14.0")
    path = tmp_path / "mu.toml"
    path.write_text(text)
    rc, out, _ = call(capsys, "theory", str(path))
    assert rc == 0
    s = json.loads(out, parse_constant=_no_nan)
    assert s["closure"] == "mu-i"
    # mu = (19/9) tan 14 = 0.526359, I = 0.3 * 0.146359/0.113641 = 0.386373 (test_mu_i.py)
    assert math.isclose(s["mu_i"]["friction"], 19 / 9 * math.tan(math.radians(14)), rel_tol=1e-12)
    assert math.isclose(s["mu_i"]["inertial_number"], 0.3863727, rel_tol=1e-6)
    # 14 deg is below theta1 = 15.3 deg of the frictional-collisional law: V is NaN -> null
    assert s["regime"] == "immature sliding flow"
    assert s["discharge_m2_s"] is None
