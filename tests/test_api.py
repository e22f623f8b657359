"""The Python API and the case as a user meets it: the README's example, a wheel installed into
a fresh virtual environment, a case re-run by hand with ./Allrun, one code hash for every scene.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import fricoll
from fricoll.base.errors import SceneError
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import latest_time, read_vector_field

ROOT = Path(__file__).resolve().parents[1]
VENV_PY = Path(sys.executable)


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(
        r"<!-- api-example:start -->\s*```python\n(.*?)```\s*<!-- api-example:end -->", text, re.S
    )
    assert m is not None, "README.md lost its API example"
    return m.group(1)


def test_load_scene_accepts_paths_names_and_dicts() -> None:
    by_str = fricoll.load_scene(str(ROOT / "scenes" / "dry-sand-chute.toml"))
    by_path = fricoll.load_scene(ROOT / "scenes" / "dry-sand-chute.toml")
    by_name = fricoll.load_scene("dry-sand-chute")
    by_dict = fricoll.load_scene(by_name.to_dict())
    assert by_str.to_dict() == by_path.to_dict() == by_name.to_dict() == by_dict.to_dict()
    assert set(fricoll.example_scenes()) >= {"dry-sand-chute", "glass-beads-water"}
    with pytest.raises(SceneError, match="no-such-scene"):
        fricoll.load_scene("no-such-scene")


def test_with_values_gives_a_new_validated_scene() -> None:
    scene = fricoll.load_scene("dry-sand-chute")
    steeper = scene.with_values({"channel.slope": 36.0, "mesh.cells": 80})
    assert steeper.channel.slope == 36.0 and steeper.mesh.cells == 80
    assert scene.channel.slope == 34.0  # the original is unchanged (frozen)
    with pytest.raises(SceneError, match="slope"):
        scene.with_values({"channel.slope": 10.0})  # below theta1: immature sliding
    with pytest.raises(SceneError, match="no_such_key"):
        scene.with_values({"channel.no_such_key": 1.0})


@pytest.mark.openfoam
def test_readme_example_runs(foam: FoamEnvironment, tmp_path: Path) -> None:
    r = subprocess.run(
        [str(VENV_PY), "-c", _readme_example()],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    out = tmp_path / "fricoll-out" / "steeper"
    lines = r.stdout.splitlines()
    rel = float(lines[0])
    summary = __import__("json").loads((out / "summary.json").read_text())
    assert rel == pytest.approx(summary["discharge_rel_error"], rel=1e-12)
    assert abs(rel) < 5e-3  # dry sand: the fluid term is small (docs/model.md)
    assert "u_foam_m_s" in lines[1]
    assert (tmp_path / lines[-1]).resolve() == (out / "case").resolve()


@pytest.mark.openfoam
def test_result_mesh_carries_theory_error_and_viscosity(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    result = fricoll.run(fricoll.load_scene("glass-beads-water"), tmp_path / "r", env=foam)
    df = result.profile
    assert list(df.columns[:3]) == ["y_m", "u_foam_m_s", "u_theory_m_s"]
    assert len(df) == result.summary["cells"]
    mesh = result.mesh()
    assert mesh.n_cells == len(df)
    u_vtk = np.asarray(mesh.cell_data["U"])[:, 0]
    yc = np.asarray(mesh.cell_centers().points)[:, 1]
    # the reader's float32 U, ordered by cell height, is the profile's u to single precision
    order = np.argsort(yc)
    assert np.allclose(u_vtk[order], df["u_foam_m_s"], rtol=1e-6, atol=0)
    assert np.allclose(np.asarray(mesh.cell_data["u_foam"])[order], df["u_foam_m_s"], rtol=0)
    nu = np.asarray(mesh.cell_data["nuGranular"])
    assert np.all(nu > 0) and np.all(np.isfinite(nu))
    # the viscosity the C++ wrote is the law's: tau = rho (nu + nu_fluid) du/dy at mid-depth
    scene = result.scene
    rho = scene.material.mixture_density
    i = int(np.argmin(np.abs(df["y_m"] - 0.5 * scene.channel.depth)))
    dudy = np.gradient(df["u_foam_m_s"], df["y_m"])[i]
    tau = rho * 9.81 * np.sin(scene.channel.theta) * (scene.channel.depth - df["y_m"][i])
    nu_fluid = scene.material.fluid_viscosity / rho
    assert rho * (nu[order][i] + nu_fluid) * dudy == pytest.approx(tau, rel=2e-2)
    # meshio export to the formats users ask for, values intact
    import meshio

    for suffix in ("vtu", "vtk"):
        back = meshio.read(result.export(tmp_path / f"column.{suffix}"))
        assert back.cells[0].type == "hexahedron" and len(back.cells[0].data) == len(df)
        u_back = np.asarray(back.cell_data["u_foam"][0]).ravel()
        assert np.array_equal(np.sort(u_back), np.sort(df["u_foam_m_s"].to_numpy()))


def _foam_bash(case: Path, command: str, user: str | None) -> subprocess.CompletedProcess:
    """``command`` in ``case`` with OpenFOAM's environment sourced, as an ordinary user."""
    script = (
        "source /opt/fricoll/OpenFOAM-v1912/etc/bashrc WM_MPLIB=SYSTEMOPENMPI "
        f"WM_LABEL_SIZE=32 WM_COMPILER=Gcc WM_PRECISION_OPTION=DP >/dev/null 2>&1; "
        f"cd {case} && {command}"
    )
    argv = ["bash", "--norc", "--noprofile", "-c", script]
    if user is not None:
        argv = ["/usr/sbin/runuser", "-u", user, "--", *argv]
    env = {"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "HOME": "/tmp", "LC_ALL": "C"}
    return subprocess.run(argv, capture_output=True, text=True, timeout=600, env=env)


@pytest.mark.openfoam
def test_case_reruns_by_hand_with_allrun(foam: FoamEnvironment, tmp_path: Path) -> None:
    result = fricoll.run(
        fricoll.load_scene("glass-beads-water"), tmp_path / "r", plot=False, env=foam
    )
    u_pipeline = read_vector_field(latest_time(result.case) / "U")
    # an ordinary user's copy of the case, as a user would take it
    user = foam.account if os.geteuid() == 0 else None
    import tempfile

    home = Path(tempfile.mkdtemp(prefix="fricoll-byhand-"))  # reachable by the account
    home.chmod(0o755)
    mine = home / "case"
    shutil.copytree(result.case, mine, symlinks=True)
    if user is not None:
        subprocess.run(["chown", "-R", user, str(mine)], check=True)
    r = _foam_bash(mine, "./Allclean && ./Allrun", user)
    assert r.returncode == 0, r.stdout + r.stderr
    log = (mine / "log.simpleFoam").read_text()
    assert "fricoll: converged in" in log
    assert "wmake" not in log  # the shared library was loaded, not compiled again
    u_hand = read_vector_field(latest_time(mine) / "U")
    assert latest_time(mine).name == latest_time(result.case).name
    assert np.array_equal(u_hand, u_pipeline)  # the same fields, bit for bit
    assert (latest_time(mine) / "nuGranular").is_file()
    shutil.rmtree(home)


@pytest.mark.openfoam
def test_one_code_hash_for_every_scene(foam: FoamEnvironment, tmp_path: Path) -> None:
    names = set()
    for scene in ("glass-beads-water", "debris-flow", "sedfoam-avalanche-mu-i"):
        result = fricoll.run(fricoll.load_scene(scene), tmp_path / scene, plot=False, env=foam)
        assert result.summary["compiled"] is False or scene == "glass-beads-water"
        lib = result.case / "dynamicCode" / "platforms" / foam.wm_options / "lib"
        names |= {p.name for p in lib.iterdir()}
        log = (result.case / "log.simpleFoam").read_text()
        assert "Creating new library" not in log and "wmake" not in log
    assert len(names) == 1  # OpenFOAM's sha1 of the code entries did not change with the scene


@pytest.mark.openfoam
def test_wheel_in_a_fresh_venv_runs_a_scene(foam: FoamEnvironment, tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    r = subprocess.run(
        [str(VENV_PY), "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    (wheel,) = wheels.glob("fricoll-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    r = subprocess.run(
        [str(venv / "bin" / "pip"), "install", "-q", str(wheel)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr
    # from a folder far from the checkout: the template, the C++ and the scenes come from the wheel
    where = subprocess.run(
        [str(venv / "bin" / "python"), "-c", textwrap.dedent("""
            from fricoll.base.resources import foamcase_dir, example_scenes
            print(foamcase_dir()); print(sorted(example_scenes()))
        """)],
        cwd=tmp_path, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert str(venv) in where.stdout.splitlines()[0]
    assert "dry-sand-chute" in where.stdout
    r = subprocess.run(
        [str(venv / "bin" / "fricoll"), "doctor"], cwd=tmp_path, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run(
        [str(venv / "bin" / "fricoll"), "run", "dry-sand-chute", "--out", "o", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    summary = __import__("json").loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["scene"] == "dry-sand-chute" and abs(summary["discharge_rel_error"]) < 5e-3


@pytest.mark.openfoam
def test_compare_runs_on_its_default_scene(foam: FoamEnvironment, tmp_path: Path) -> None:
    r = subprocess.run(
        [str(VENV_PY.with_name("fricoll")), "compare", "--quiet", "--out", "cmp"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr
    info = __import__("json").loads((tmp_path / "cmp" / "compare.json").read_text())
    closures = {run["closure"] for run in info["runs"]}
    assert closures == {"frictional-collisional", "mu-i"} and len(info["runs"]) == 6
    assert (tmp_path / "cmp" / "compare.png").read_bytes()[:4] == b"\x89PNG"
