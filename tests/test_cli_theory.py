"""`fricoll theory`: JSON summary, profile CSV, and clean failures on bad input."""

from __future__ import annotations

import csv
import importlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fricoll.cli.main import main
from fricoll.core.scene import Mesh, Solver, default_scene, scene_to_toml
from strategies import PROFILE_COLUMNS

# the module (fricoll.cli re-exports main(), which hides the submodule's attribute)
cli_main = importlib.import_module("fricoll.cli.main")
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
        ("depth = -1.0", ["[channel] depth = -1.0", "allowed [1e-05, 1000] m"]),
        ("fluid_viscosity = 1e31", ["fluid_viscosity = 1e+31", "allowed [1e-07, 10000] Pa s"]),
        ("particle_diameter = 1e-300", ["particle_diameter = 1e-300", "[1e-07, 10] m"]),
        ("gravity = 1e-300", ["[channel] gravity = 1e-300", "[0.1, 100] m/s^2"]),
        ("I_0 = 1e300", ["[model] I_0 = 1e+300", "[0.001, 10]"]),
        ("relaxation = 1e-301", ["[solver] relaxation = 1e-301", "[1e-08, 1]"]),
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
    # delta/D grows like A^(2/3): with A = 100, C = 1e-4, k = 0.5 at 31 deg the collisional
    # layer is 13.1 mm thick, so an 8 mm flow (2.7 particle diameters) is thinner than it
    text = scene_to_toml(default_scene())
    for old, new in (
        ("A = 1.0", "A = 100.0"),
        ("C = 0.5", "C = 0.0001\nfriction_coefficient = 0.5"),
        ("slope = 25.0", "slope = 31.0"),
        ("depth = 0.1", "depth = 0.008"),
    ):
        assert f"\n{old}\n" in text
        text = text.replace(f"\n{old}\n", f"\n{new}\n")
    thin = tmp_path / "film.toml"
    thin.write_text(text)
    rc, out, err = call(capsys, "theory", str(thin))
    assert rc == 0
    layer = json.loads(out)["boundary_layer"]
    assert "not larger than the collisional layer" in layer["error"]
    assert math.isclose(layer["thickness_m"], 0.0131, rel_tol=0.01)
    rc, out, err = call(capsys, "theory", str(thin), "--composite", str(tmp_path / "c.csv"))
    assert rc == 1 and "fricoll: error: depth h = 0.008 m" in err and "Traceback" not in err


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


# --- exits: signals, closed pipes, internal errors --------------------------------------------
def test_closed_pipe_exits_141_quietly() -> None:
    """The reader closes the pipe before fricoll writes: EPIPE, exit 128 + SIGPIPE, no message."""
    exe = [str(FRICOLL)] if FRICOLL.exists() else [sys.executable, "-m", "fricoll.cli"]
    proc = subprocess.Popen(
        [*exe, "theory"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before the interpreter has even imported fricoll
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 141
    assert err == b""


def test_theory_into_head_ends_quietly(tmp_path: Path) -> None:
    exe = str(FRICOLL) if FRICOLL.exists() else f"{sys.executable} -m fricoll.cli"
    errfile = tmp_path / "stderr"
    res = subprocess.run(
        ["bash", "-c", f'{exe} theory 2>"{errfile}" | head -1; echo "status=${{PIPESTATUS[0]}}"'],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    first, status = res.stdout.splitlines()
    assert first == "{"
    # 141 when head closed the pipe before fricoll's last write; 0 when it all fit the pipe
    assert status in ("status=141", "status=0")
    assert errfile.read_text() == ""


def _blocking_command(ready: list[str], cleaned: list[str], signum: int) -> object:
    def cmd(args: object) -> int:
        try:
            ready.append("ready")
            os.kill(os.getpid(), signum)
            time.sleep(30)  # the handler raises before this returns (else rc would be 0)
            return 0
        finally:
            cleaned.append("cleanup ran")  # what a run does to keep its case

    return cmd


@pytest.mark.parametrize(
    ("signum", "name"), [(signal.SIGTERM, "SIGTERM"), (signal.SIGHUP, "SIGHUP")]
)
def test_signal_is_handled_like_ctrl_c(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, signum: int, name: str
) -> None:
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP)}
    ready: list[str] = []
    cleaned: list[str] = []
    monkeypatch.setattr(cli_main, "cmd_theory", _blocking_command(ready, cleaned, signum))
    rc, out, err = call(capsys, "theory")
    assert ready == ["ready"] and cleaned == ["cleanup ran"]
    assert rc == 128 + signum
    assert err == f"fricoll: interrupted by {name}\n" and out == ""
    assert {s: signal.getsignal(s) for s in before} == before  # handlers restored


def test_keyboard_interrupt_exits_130(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def cmd(args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_main, "cmd_theory", cmd)
    rc, out, err = call(capsys, "theory")
    assert rc == 130 and err == "fricoll: interrupted\n" and out == ""


def test_sigterm_to_a_real_process() -> None:
    code = (
        "import sys, time\n"
        "import importlib\n"
        "m = importlib.import_module('fricoll.cli.main')\n"
        "def cmd(args):\n"
        "    try:\n"  # 'ready' inside the try: a signal right after it still runs the cleanup
        "        print('ready', flush=True)\n"
        "        time.sleep(60)\n"
        "    finally:\n"
        "        print('cleanup', flush=True)\n"
        "m.cmd_theory = cmd\n"
        "sys.exit(m.main(['theory']))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    assert proc.stdout.readline() == "ready\n"
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert out == "cleanup\n" and err == "fricoll: interrupted by SIGTERM\n"


@pytest.mark.parametrize("debug", [False, True])
def test_internal_error_is_one_line_and_exit_70(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, debug: bool
) -> None:
    def cmd(args: object) -> int:
        return {}["no such key"]  # a bug: KeyError

    monkeypatch.setattr(cli_main, "cmd_theory", cmd)
    if debug:
        monkeypatch.setenv("FRICOLL_DEBUG", "1")
    else:
        monkeypatch.delenv("FRICOLL_DEBUG", raising=False)
    rc, out, err = call(capsys, "theory")
    assert rc == 70 and out == ""
    assert err.startswith("fricoll: internal error: KeyError: 'no such key'\n")
    if debug:
        assert "Traceback (most recent call last)" in err and "in cmd" in err
    else:
        assert "Traceback" not in err and "please report it" in err and "FRICOLL_DEBUG=1" in err


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_special_files_are_refused_at_once(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, kind: str
) -> None:
    path = tmp_path / "scene.toml"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path = Path("/dev/zero")
    rc, out, err = call(capsys, "theory", str(path))
    assert rc == 2 and out == "" and "a scene must be a regular file" in err


def test_composite_refused_for_a_verification_closure(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    scene = tmp_path / "newtonian.toml"
    scene.write_text(
        'name = "film"\n[material]\nparticle_density = 2500.0\nfluid_density = 1000.0\n'
        "fluid_viscosity = 1e-3\nparticle_diameter = 3e-3\nsolid_fraction = 0.6\n"
        'friction_angle = 30.0\n[model]\nclosure = "newtonian"\nviscosity = 1.0\n'
        "[channel]\nslope = 25.0\ndepth = 0.01\n"
    )
    rc, _, err = call(capsys, "theory", str(scene), "--composite", str(tmp_path / "c.csv"))
    assert rc == 2 and "--composite" in err and "'newtonian'" in err
    assert not (tmp_path / "c.csv").exists()
