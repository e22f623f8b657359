"""OpenFOAM runs of channel cross-sections (issue 7): the shipped scenes against the in-process
2-D reference, and the exact checks of the 2-D machinery.

1. frictionless walls reproduce the 1-D column (discharge and profile), every closure;
2. a rough-walled channel's discharge per unit width and centreline tend to the 1-D values;
3. the Newtonian series solution, discharge and velocity field, at second order;
4. the Bingham arrest at the Cheeger yield stress;
5. the force balance of every run;
6. smooth walls with mu(I): Jop et al.'s width-averaged basal friction.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fricoll.api import load_scene, run, run_scene
from fricoll.core import open_channel as oc
from fricoll.core.scene import Scene
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import latest_time, read_vector_field
from fricoll.foam.section import SECTION_COLUMNS

pytestmark = pytest.mark.openfoam

REPO = Path(__file__).resolve().parents[1]
#: the issue's bound on the OpenFOAM discharge against the in-process reference
REFERENCE_BOUND = 5e-3
#: |bed + walls - weight| / weight: the forces come from the solved matrix's own coefficients,
#: so they balance to the linear solver's tolerance (measured 2e-12 ... 2e-10)
FORCE_BALANCE = 1e-8
SUMMARY_KEYS = (
    "width_m",
    "sidewall",
    "shape",
    "discharge_foam_m3_s",
    "discharge_per_width_m2_s",
    "discharge_reference_m3_s",
    "discharge_rel_error",
    "discharge_1d_m2_s",
    "wall_load_share",
    "force_balance_rel_error",
    "converged",
    "iterations",
    "cells",
    "wall_time_s",
)


def _section(out: Path) -> dict[str, np.ndarray]:
    data = np.genfromtxt(out / "section.csv", delimiter=",", names=True)
    assert tuple(data.dtype.names) == SECTION_COLUMNS
    return {k: np.asarray(data[k]) for k in SECTION_COLUMNS}


@pytest.mark.parametrize("name", ["flume-rough-walls", "flume-smooth-walls", "surveyed-gully"])
def test_shipped_section_scenes_match_the_reference(
    name: str, foam: FoamEnvironment, tmp_path: Path
) -> None:
    """Done-when of issue 7: converged from rest, within 0.5 % of the in-process reference,
    balanced, with section.csv and the picture."""
    out = tmp_path / name
    result = run(name, out, env=foam)
    s = result.summary
    for key in SUMMARY_KEYS:
        assert key in s, key
    assert s["converged"] is True and s["kind"] == "section"
    assert abs(s["discharge_rel_error"]) < REFERENCE_BOUND, s["discharge_rel_error"]
    assert s["force_balance_rel_error"] < FORCE_BALANCE
    assert s["iterations"] < 3000  # from rest, bounded
    assert json.loads((out / "summary.json").read_text())["cells"] == s["cells"]
    table = _section(out)
    assert table["y_m"].size == s["cells"]
    # the velocity field, not only the discharge, follows the reference: within 1 % of the
    # largest velocity below the top 10 % (measured 4e-4 ... 7e-3); in the top cells the log
    # singularity of the surface meets the banks (up to 12 % on the gully's waterline cells)
    assert s["velocity_max_rel_error_interior"] < 0.01
    # the reference's own force split agrees with OpenFOAM's
    assert s["wall_load_share"] == pytest.approx(s["reference_wall_load_share"], abs=0.01)
    png = out / "section.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if s["sidewall"] == "smooth":
        # 6. Jop et al. (2005): mu_b = tan(theta) (rho/rho') - mu_w h/W; the walls slide
        # everywhere but at the bed corner (measured 1e-8)
        assert abs(s["jop_deviation"]) < 1e-6
    if s["shape"] == "surveyed":
        assert s["wall_load_share"] == 0.0  # the whole wetted perimeter is the bed
        assert s["half_section"] is False  # the survey is not symmetric
    else:
        assert s["half_section"] is True and 0.05 < s["wall_load_share"] < 0.5
    assert s["discharge_per_width_over_1d"] < 1.0  # walls only slow the flow down
    # pandas and pyvista see the same cells
    df = result.section
    assert list(df.columns) == list(SECTION_COLUMNS) and len(df) == s["cells"]
    grid = result.mesh()
    assert grid.n_cells == s["cells"]
    assert np.allclose(grid.cell_data["u_foam"], df["u_foam_m_s"].to_numpy())


def _frictionless(scene: Scene, cells: int) -> Scene:
    h = scene.channel.depth
    return scene.with_values(
        {
            "channel.width": 2 * h,
            "channel.sidewall": "frictionless",
            "mesh.cells_across": 3,
            "mesh.cells_depth": cells,
            "mesh.grading_depth": 0.2,
            "mesh.grading_across": 1.0,
            "solver.discharge_tolerance": 1e-11,
            "solver.tolerance": 1e-9,
            # the column's own (tangent) iteration: with shear-free walls every shearing face
            # has its normal along the gradient, where the anisotropic tangent is the 1-D one
            "solver.secant_blend": 0.0,
        }
    )


CLOSURES = {
    "frictional-collisional": ("glass-beads-water", {}),
    "mu-i": ("sedfoam-avalanche-mu-i", {}),
    "newtonian": ("glass-beads-water", {"model.closure": "newtonian", "model.viscosity": 2.0}),
    "bingham": (
        "glass-beads-water",
        {"model.closure": "bingham", "model.viscosity": 2.0, "model.yield_stress": 300.0},
    ),
}


@pytest.mark.parametrize("closure", sorted(CLOSURES))
def test_frictionless_walls_reproduce_the_column(
    closure: str, foam: FoamEnvironment, tmp_path: Path
) -> None:
    """1. Shear-free walls: every column of cells is the 1-D column, discharge and profile."""
    name, values = CLOSURES[closure]
    base = load_scene(name).with_values(values)
    cells = 40
    sec = _frictionless(base, cells)
    col = base.with_values({"mesh.cells": cells, "mesh.grading": 0.2})
    s = run_scene(sec, tmp_path / "section", progress=False, plot=False, env=foam)
    c = run_scene(col, tmp_path / "column", progress=False, plot=False, env=foam)
    q_col = c["discharge_foam_m2_s"]
    assert s["discharge_per_width_m2_s"] == pytest.approx(q_col, rel=1e-6)
    assert s["wall_load_share"] == pytest.approx(0.0, abs=1e-9)
    table = _section(tmp_path / "section")
    prof = np.genfromtxt(tmp_path / "column" / "profile.csv", delimiter=",", names=True)
    for k in range(3):  # each of the three columns of cells across the half width
        z = np.unique(np.round(table["z_m"], 12))[k]
        mine = np.abs(table["z_m"] - z) < 1e-9
        order = np.argsort(table["y_m"][mine])
        u = table["u_foam_m_s"][mine][order]
        assert np.allclose(table["y_m"][mine][order], prof["y_m"], rtol=0, atol=1e-12)
        assert np.max(np.abs(u - prof["u_foam_m_s"])) < 1e-6 * np.max(prof["u_foam_m_s"])
    # and the in-process 2-D reference is the plane too
    assert s["discharge_reference_m3_s"] / s["width_m"] == pytest.approx(
        s["discharge_1d_m2_s"], rel=2e-3
    )


def _newtonian(width: float, h: float, n: int) -> Scene:
    return load_scene("glass-beads-water").with_values(
        {
            "channel.depth": h,
            "channel.width": width,
            "model.closure": "newtonian",
            "model.viscosity": 1.0,
            "mesh.cells_across": n,
            "mesh.cells_depth": n,
            "mesh.grading_depth": 1.0,
            "mesh.grading_across": 1.0,
            "solver.discharge_tolerance": 1e-12,
            "solver.tolerance": 1e-9,
        }
    )


def test_newtonian_section_converges_to_the_series_at_second_order(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """3. The open-channel Fourier series (core.open_channel): discharge and velocity field."""
    W, h = 0.2, 0.1
    q_err, u_err = [], []
    for n in (10, 20, 40):
        sc = _newtonian(W, h, n)
        s = run_scene(sc, tmp_path / f"n{n}", progress=False, plot=False, env=foam)
        m = sc.material
        G = m.mixture_density * sc.channel.gravity * math.sin(sc.channel.theta)
        Q = oc.newtonian_discharge(W, h, G, 1.0)
        t = _section(tmp_path / f"n{n}")
        u_ex = oc.newtonian_velocity(t["y_m"], t["z_m"], W, h, G, 1.0)
        q_err.append(abs(s["discharge_foam_m3_s"] - Q) / Q)
        u_err.append(float(np.max(np.abs(t["u_foam_m_s"] - u_ex)) / np.max(u_ex)))
        assert s["force_balance_rel_error"] < FORCE_BALANCE
    print(f"\nNewtonian section: discharge errors {q_err}, velocity errors {u_err}")
    # second order: the error falls fourfold with each halving of the cells (observed >= 1.8)
    for errs in (q_err, u_err):
        assert math.log2(errs[1] / errs[2]) > 1.8, errs
    assert q_err[-1] < 2e-3


def _bingham(tau_ratio: float, regularization: float) -> Scene:
    base = load_scene("glass-beads-water")
    W, h = 0.2, 0.1
    G = base.material.mixture_density * base.channel.gravity * math.sin(base.channel.theta)
    tau_c = oc.bingham_critical_yield_stress(W, h, G)
    return base.with_values(
        {
            "channel.width": W,
            "model.closure": "bingham",
            "model.viscosity": 1.0,
            "model.yield_stress": tau_ratio * tau_c,
            "solver.regularization": regularization,
            "solver.max_iterations": 20000,
            "mesh.cells_across": 32,
            "mesh.cells_depth": 32,
            "mesh.grading_depth": 1.0,
            "mesh.grading_across": 1.0,
        }
    )


def test_bingham_section_stops_at_the_cheeger_yield_stress(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """4. Arrest at tau_c = G r (Mosolov & Miasnikov): below, the discharge stays finite as
    the regularisation shrinks; above, it is creep that falls with the regularisation."""
    q: dict[tuple[float, float], float] = {}
    for ratio in (0.98, 1.02):
        for reg in (1e-4, 1e-5):
            sc = _bingham(ratio, reg)
            s = run_scene(sc, tmp_path / f"{ratio}-{reg}", progress=False, plot=False, env=foam)
            q[ratio, reg] = s["discharge_foam_m3_s"]
    print(f"\nBingham section discharges {q}")
    assert q[1.02, 1e-5] < 0.5 * q[1.02, 1e-4]  # creep: ~ tenfold smaller
    assert q[0.98, 1e-5] > 0.5 * q[0.98, 1e-4]  # flowing: a finite limit


def test_parallel_run_gives_the_serial_answer(foam: FoamEnvironment, tmp_path: Path) -> None:
    """--parallel 2: decomposePar, mpirun as the solver account, reconstructPar."""
    sc = load_scene("flume-rough-walls").with_values(
        {"mesh.cells_across": 20, "mesh.cells_depth": 30}
    )
    a = run_scene(sc, tmp_path / "serial", progress=False, plot=False, env=foam)
    b = run_scene(sc, tmp_path / "mpi", progress=False, plot=False, env=foam, parallel=2)
    assert b["parallel"] == 2 and (tmp_path / "mpi" / "case" / "processor1").is_dir()
    assert b["discharge_foam_m3_s"] == pytest.approx(a["discharge_foam_m3_s"], rel=1e-7)
    ua = _section(tmp_path / "serial")["u_foam_m_s"]
    ub = _section(tmp_path / "mpi")["u_foam_m_s"]
    assert np.max(np.abs(ua - ub)) < 1e-6 * np.max(ua)
    with pytest.raises(ValueError, match="parallel = 2: allowed 1 for a 1-D column"):
        run("glass-beads-water", tmp_path / "col", env=foam, parallel=2)


def test_section_case_reruns_by_hand_as_an_ordinary_user(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """./Allclean && ./Allrun (blockMesh, checkMesh, simpleFoam) as the solver account gives the
    fields of the fricoll run, bit for bit, without compiling."""
    if foam.account is None:
        pytest.skip("needs the solver account (run as root)")
    sc = load_scene("flume-rough-walls").with_values(
        {"mesh.cells_across": 16, "mesh.cells_depth": 24}
    )
    out = tmp_path / "run"
    run_scene(sc, out, progress=False, plot=False, env=foam)
    u_fricoll = read_vector_field(latest_time(out / "case") / "U")
    work = foam.new_work_case("byhand")
    assert work is not None
    try:
        subprocess.run(["cp", "-r", f"{out / 'case'}/.", str(work)], check=True)
        foam.hand_over(work)
        bashrc = json.loads((out / "case" / "fricoll-case.json").read_text())["environment"]
        script = f"{bashrc} >/dev/null 2>&1; cd {work} && ./Allclean && ./Allrun"
        subprocess.run(
            ["/usr/sbin/runuser", "-u", foam.account, "--", "bash", "-c", script],
            check=True,
            capture_output=True,
        )
        log = (work / "log.simpleFoam").read_text()
        assert "Compiling" not in log and "wmake" not in log
        u_hand = read_vector_field(latest_time(work) / "U")
        assert np.array_equal(u_hand, u_fricoll)
    finally:
        foam.discard(work)


def test_cli_runs_a_section_and_prints_its_summary(foam: FoamEnvironment, tmp_path: Path) -> None:
    out = tmp_path / "cli"
    scene = tmp_path / "narrow.toml"
    text = (REPO / "scenes" / "flume-rough-walls.toml").read_text()
    scene.write_text(text + "\n[mesh]\ncells_across = 12\ncells_depth = 20\n")
    done = subprocess.run(
        [str(REPO / ".venv" / "bin" / "fricoll"), "run", str(scene), "--out", str(out), "--json",
         "--no-plot", "--quiet"],
        capture_output=True,
        text=True,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    s: dict[str, Any] = json.loads(done.stdout)
    assert s["cells"] == 240 and s["shape"] == "rectangular" and s["converged"]
    assert (out / "section.csv").is_file() and not (out / "profile.csv").exists()


def test_wide_rough_channel_tends_to_the_plane(foam: FoamEnvironment, tmp_path: Path) -> None:
    """2. Rough walls: q/W rises towards the plane's q as W/h grows, and the centreline profile
    of a wide channel is the 1-D column's (the in-process curve from W/h = 0.5 to 50 is in
    tests/test_section_reference.py and docs/benchmarks.md)."""
    base = load_scene("glass-beads-water")
    h = base.channel.depth
    common = {"mesh.cells_depth": 30, "mesh.grading_depth": 0.2}
    plane = _frictionless(base, 30)
    p = run_scene(plane, tmp_path / "plane", progress=False, plot=False, env=foam)
    q1 = p["discharge_per_width_m2_s"]
    ratios = []
    for r, nz, wg in ((1.0, 12, 1.0), (5.0, 30, 0.2), (20.0, 40, 0.05)):
        sc = base.with_values(
            {"channel.width": r * h, "mesh.cells_across": nz, "mesh.grading_across": wg, **common}
        )
        s = run_scene(sc, tmp_path / f"w{r}", progress=False, plot=False, env=foam)
        ratios.append(s["discharge_per_width_m2_s"] / q1)
        # 30 cells deep, half the default: within 1 % (the 0.5 % bound is for default meshes)
        assert abs(s["discharge_rel_error"]) < 2 * REFERENCE_BOUND
    print(f"\nOpenFOAM rough walls q/q_1D at W/h = 1, 5, 20: {ratios}")
    assert ratios[0] < ratios[1] < ratios[2] < 1.0
    # a wall layer of fixed size: 1 - q/q_1D ~ 0.6 h/W (the in-process curve) -> 0.97 at 20
    assert ratios[2] == pytest.approx(1.0 - 0.6 / 20.0, abs=0.01)
    t = _section(tmp_path / "w20.0")
    col = _section(tmp_path / "plane")
    axis = t["z_m"] == np.min(t["z_m"])  # the cells next to the symmetry plane
    ref_axis = col["z_m"] == np.min(col["z_m"])
    order, ref_order = np.argsort(t["y_m"][axis]), np.argsort(col["y_m"][ref_axis])
    u, u1 = t["u_foam_m_s"][axis][order], col["u_foam_m_s"][ref_axis][ref_order]
    inside = t["y_m"][axis][order] <= 0.9 * h
    assert np.max(np.abs(u - u1)[inside]) / np.max(u1) < 2e-3
