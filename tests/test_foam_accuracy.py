"""OpenFOAM results checked at the discretisation error, and the summary recomputed.

Every run is compared with three things, each independent of what the pipeline reports:

(a) the in-process Newton solve of the same discrete equations (``solve_direct``: the same
    law with the fluid stress, the same graded faces), cell by cell, to round-off;
(b) the continuous law with the fluid stress (``viscous_reference``), whose difference to a
    discrete solution is the discretisation error of the scene's mesh;
(c) ``summary.json`` and ``profile.csv``, recomputed here from the case's fields and from eq (30)
    and (31) (or the Bagnold profile for mu(I)) written out below from the scene's inputs.

A 0.1 % error in the C++ (or in the Python mirror of the law) fails (a) by eight orders of
magnitude; a wrong reference or theory fails (b) or (c). ``scripts/mutations.py`` shows it.
Skipped on a machine without OpenFOAM, except where FRICOLL_REQUIRE_OPENFOAM=1 or CI=true.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fricoll.api import run_scene
from fricoll.core.local_law import LocalLaw
from fricoll.core.scene import Scene, load_scene
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import face_heights, latest_time, read_vector_field
from fricoll.solvers.direct import solve_direct, viscous_reference

SCENES = Path(__file__).resolve().parents[1] / "scenes"
# (scene, [solver] initial): every shipped scene from rest, the default one from every start
RUNS = [
    ("glass-beads-water", "rest"),
    ("glass-beads-water", "theory"),
    ("glass-beads-water", "twice-theory"),
    ("dry-sand-chute", "rest"),
    ("debris-flow", "rest"),
    ("sedfoam-avalanche-mu-i", "rest"),
]

# (a) OpenFOAM against solve_direct. Measured 2026-12-16 (v1912, default settings): faces equal
# to 9e-16 m; cell velocities to at most 1.9e-13 of the surface velocity (twice-theory start;
# 8e-14 from rest). OpenFOAM stops when the discharge is steady to 1e-11 per iteration, after
# Newton's quadratic convergence: a few times 1e-13 is the noise, so 1e-11 leaves 50 times.
FACES_TOL = 1e-12  #: |y_foam - y_direct| / h
DIRECT_TOL = 1e-11  #: max |u_foam - u_direct| / |u_surface|

# (b) solve_direct (= OpenFOAM to 1e-13) against viscous_reference at the scene's own mesh,
# measured 2026-12-16: relative discharge error; max relative cell error for 0.05 <= y/h <= 0.9
# (the error decays from the bed cell at first order: -1.05e-3 there for the log profile,
# +1.67e-3 for mu(I), the same in every frictional-collisional scene since the profile depends
# on y/h only); max |u - u_ref| over all cells, in units of the surface velocity (the top cells,
# where the thin viscous layer under the free surface is under-resolved). Tolerances: three
# times the measured value.
MEASURED_DISCRETISATION = {
    "glass-beads-water": (3.61e-7, 3.06e-5, 3.09e-3),
    "dry-sand-chute": (4.27e-5, 3.06e-5, 3.72e-3),  # air: the surface layer is thinnest
    "debris-flow": (2.78e-7, 3.06e-5, 1.69e-3),
    "sedfoam-avalanche-mu-i": (3.06e-5, 1.56e-4, 9.45e-5),  # 100 uniform cells
}
TOL_FACTOR = 3.0
BAND = (0.05, 0.9)  #: y/h range of the banded cell check

# (c) numbers written by the pipeline and recomputed here
CSV_RTOL = 1e-11  #: profile.csv is written with 12 significant digits
SAME_NUMBER = 1e-12  #: the same float64 arithmetic in another order
# Cell means are differences of the antiderivative at nearby faces: in the bed cell (s = y/h of
# a few 1e-3) (1 - s) ln(1 - s) + s ~ s^2/2 keeps about 11 digits, so two correct codes differ
# by up to 1e-10 there (measured 6e-12); the error metrics built on them by as much, absolutely.
CELL_MEAN_RTOL = 1e-9
ERROR_ATOL = 1e-9  #: on relative errors of order 1e-3
INTERIOR_FRACTION = 0.9  #: cells with centre y/h <= 0.9 are "interior" in summary.json
# The stress of the law on the solved bed gradient equals the weight of the column above the bed
# (the momentum balance the discrete equations hold): measured 3e-13, relative.
BED_STRESS_TOL = 1e-10

# The law without the fluid stress against eq (30)-(31) (or the Bagnold profile): only the
# regularisation of the Coulomb term (shear-rate floor 1e-4 of the bed shear rate) separates
# them. Measured 2026-12-16, discharge / worst cell mean: glass-beads-water 1.2e-9 / 3.5e-9,
# dry-sand-chute 1.0e-8 / 3.1e-8, debris-flow 1.2e-8 / 3.7e-8, sedfoam 5.0e-8 / 8.4e-8.
INVISCID_TOL = 3e-7


# --- the theory, written out from the scene's inputs (not from fricoll.core) ------------------


def _densities(scene: Scene) -> tuple[float, float]:
    """(rho, rho') = (phi rho_p + (1 - phi) rho_f, phi (rho_p - rho_f)) [kg/m^3]."""
    m = scene.material
    phi = m.solid_fraction
    return (
        phi * m.particle_density + (1.0 - phi) * m.fluid_density,
        phi * (m.particle_density - m.fluid_density),
    )


def _antiderivative(scene: Scene) -> tuple[Any, float]:
    """(F, q): F(y) = int_0^y u of the scene's analytic profile [m^2/s], q = F(h)."""
    c, mod = scene.channel, scene.model
    h, theta, g = c.depth, math.radians(c.slope), c.gravity
    rho, rho_b = _densities(scene)
    d = scene.material.particle_diameter
    if mod.closure == "mu-i":
        mu = rho * math.tan(theta) / rho_b
        inertial = mod.I_0 * (mu - mod.mu_s) / (mod.mu_2 - mu)
        cc = inertial / d * math.sqrt(rho_b * g * math.cos(theta) / scene.material.particle_density)

        def bagnold(y: np.ndarray) -> np.ndarray:
            # u = (2/3) c (h^1.5 - (h - y)^1.5); F(0) = 0
            return 2.0 / 3.0 * cc * (h**1.5 * y + 0.4 * ((h - y) ** 2.5 - h**2.5))

        return bagnold, 0.4 * cc * h**2.5
    k = mod.friction_coefficient
    if k is None:
        k = math.tan(math.radians(scene.material.friction_angle))
    # eq (31): V = A sqrt(g R cos(theta) (tan(theta) - k rho'/rho)), q = V h
    V = mod.A * math.sqrt(g * 0.5 * d * math.cos(theta) * (math.tan(theta) - k * rho_b / rho))

    def log_profile(y: np.ndarray) -> np.ndarray:
        # u = -V ln(1 - y/h) (eq 30): F = V h ((1 - s) ln(1 - s) + s), 0 ln 0 = 0
        r = 1.0 - np.minimum(y / h, 1.0)
        r_ln_r = np.where(r > 0, r * np.log(np.where(r > 0, r, 1.0)), 0.0)
        return V * h * (r_ln_r + 1.0 - r)

    return log_profile, V * h


def _theory_cell_means(scene: Scene, faces: np.ndarray) -> np.ndarray:
    F, _ = _antiderivative(scene)
    return np.diff(F(faces)) / np.diff(faces)


# --- one OpenFOAM run per (scene, start), shared by the checks ---------------------------------


@dataclass(frozen=True)
class Run:
    name: str
    scene: Scene
    out: Path
    summary: dict[str, Any]
    faces: np.ndarray  #: from the case's mesh [m]
    u: np.ndarray  #: downslope velocity of the latest time [m/s]


@pytest.fixture(scope="module", params=RUNS, ids=[f"{n}-{i}" for n, i in RUNS])
def run(request: pytest.FixtureRequest, foam: FoamEnvironment, tmp_path_factory) -> Run:
    name, initial = request.param
    scene = load_scene(SCENES / f"{name}.toml").replace(solver={"initial": initial})
    out = tmp_path_factory.mktemp(f"{name}-{initial}")
    summary = run_scene(scene, out, progress=False, plot=False, env=foam)
    case = out / "case"
    u = read_vector_field(latest_time(case) / "U")
    return Run(name, scene, out, summary, face_heights(case), u[:, 0])


# --- (a) the same discrete solution as the in-process solve -----------------------------------


@pytest.mark.openfoam
def test_same_discrete_solution_as_in_process_solve(run: Run) -> None:
    direct = solve_direct(run.scene, initial="rest")
    h = run.scene.channel.depth
    assert run.faces.size == run.scene.mesh.cells + 1
    assert np.max(np.abs(run.faces - direct.faces)) <= FACES_TOL * h
    scale = abs(float(direct.u[-1]))
    worst = float(np.max(np.abs(run.u - direct.u))) / scale
    assert worst <= DIRECT_TOL, (
        f"{run.name}: OpenFOAM differs from the in-process solve by {worst:.3g} of the "
        f"surface velocity (cell {int(np.argmax(np.abs(run.u - direct.u)))})"
    )


# --- (b) the continuous law with the fluid stress, at the discretisation error -----------------


@pytest.mark.openfoam
def test_viscous_reference_at_the_discretisation_error(run: Run) -> None:
    q_tol, band_tol, all_tol = (TOL_FACTOR * v for v in MEASURED_DISCRETISATION[run.name])
    ref = viscous_reference(run.scene, faces=run.faces)
    u_ref = ref.cell_means(run.faces)
    q = float(np.sum(run.u * np.diff(run.faces)))
    q_err = (q - ref.discharge) / ref.discharge
    assert abs(q_err) <= q_tol, f"{run.name}: discharge {q_err:+.3g} from the viscous reference"
    yc = 0.5 * (run.faces[:-1] + run.faces[1:]) / run.scene.channel.depth
    band = (yc >= BAND[0]) & (yc <= BAND[1])
    band_err = float(np.max(np.abs((run.u - u_ref)[band] / u_ref[band])))
    assert band_err <= band_tol, f"{run.name}: cell error {band_err:.3g} for y/h in {BAND}"
    all_err = float(np.max(np.abs(run.u - u_ref))) / abs(ref.surface_velocity)
    assert all_err <= all_tol, f"{run.name}: cell error {all_err:.3g} of the surface velocity"


# --- (c) the summary and profile.csv, recomputed ----------------------------------------------


@pytest.mark.openfoam
def test_summary_and_profile_recomputed(run: Run) -> None:
    s = run.summary
    assert json.loads((run.out / "summary.json").read_text()) == s
    h = run.scene.channel.depth
    faces, u = run.faces, run.u
    dy = np.diff(faces)
    yc = 0.5 * (faces[:-1] + faces[1:])
    data = np.genfromtxt(run.out / "profile.csv", delimiter=",", names=True)
    assert data.size == run.scene.mesh.cells == s["cells"] == u.size
    np.testing.assert_allclose(data["y_low_m"], faces[:-1], rtol=CSV_RTOL, atol=SAME_NUMBER * h)
    np.testing.assert_allclose(data["y_high_m"], faces[1:], rtol=CSV_RTOL, atol=SAME_NUMBER * h)
    np.testing.assert_allclose(data["y_m"], yc, rtol=CSV_RTOL, atol=SAME_NUMBER * h)
    np.testing.assert_allclose(data["u_foam_m_s"], u, rtol=CSV_RTOL, err_msg="u_foam_m_s vs U")
    u_th = _theory_cell_means(run.scene, faces)
    np.testing.assert_allclose(
        data["u_theory_m_s"], u_th, rtol=CELL_MEAN_RTOL, err_msg="u_theory_m_s vs eq (30) means"
    )

    q = float(np.sum(u * dy))
    _, q_th = _antiderivative(run.scene)
    assert s["discharge_foam_m2_s"] == pytest.approx(q, rel=SAME_NUMBER, abs=0.0)
    assert s["discharge_theory_m2_s"] == pytest.approx(q_th, rel=SAME_NUMBER, abs=0.0)
    assert s["discharge_rel_error"] == pytest.approx((q - q_th) / q_th, abs=SAME_NUMBER)
    rel = (u - u_th) / u_th
    inner = yc / h <= INTERIOR_FRACTION
    assert s["profile_max_rel_error_interior"] == pytest.approx(
        float(np.max(np.abs(rel[inner]))), abs=ERROR_ATOL
    )
    l2 = math.sqrt(
        float(np.sum((u - u_th)[inner] ** 2 * dy[inner]) / np.sum(u_th[inner] ** 2 * dy[inner]))
    )
    assert s["profile_l2_rel_error_interior"] == pytest.approx(l2, abs=ERROR_ATOL)
    assert s["profile_max_rel_error_all"] == pytest.approx(
        float(np.max(np.abs(rel))), abs=ERROR_ATOL
    )
    assert s["surface_velocity_foam_m_s"] == u[-1]

    # bed: the weight of the column, rho g sin(theta) h, carried by the law on the bed gradient
    rho, _ = _densities(run.scene)
    theta = math.radians(run.scene.channel.slope)
    tau_0 = rho * run.scene.channel.gravity * math.sin(theta) * h
    law = LocalLaw.from_scene(run.scene)
    tau_law = float(law.total_stress(u[0] / (yc[0] - faces[0]), law.sigma_eff(faces[0])))
    assert tau_law == pytest.approx(tau_0, rel=BED_STRESS_TOL, abs=0.0)
    assert s["bed_shear_stress_theory_Pa"] == pytest.approx(tau_0, rel=SAME_NUMBER, abs=0.0)
    assert s["bed_shear_stress_foam_Pa"] == pytest.approx(tau_law, rel=SAME_NUMBER, abs=0.0)
    assert s["bed_shear_stress_rel_error"] == pytest.approx(
        (tau_law - tau_0) / tau_0, abs=SAME_NUMBER
    )


# --- the law without the fluid stress is the paper's theory (no OpenFOAM) ---------------------


@pytest.mark.parametrize("name", sorted(MEASURED_DISCRETISATION))
def test_law_without_fluid_stress_is_the_theory(name: str) -> None:
    scene = load_scene(SCENES / f"{name}.toml")
    faces = solve_direct(scene).faces
    ref = viscous_reference(scene, fluid_viscosity=0.0, faces=faces)
    _, q_th = _antiderivative(scene)
    assert ref.discharge == pytest.approx(q_th, rel=INVISCID_TOL, abs=0.0)
    u_th = _theory_cell_means(scene, faces)
    np.testing.assert_allclose(ref.cell_means(faces), u_th, rtol=INVISCID_TOL)
