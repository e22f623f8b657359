"""The exact 1-D films of the verification closures (newtonian, bingham), their reference,
local law, numerics and theory summary, and the in-process direct solve against them."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from scipy.integrate import quad

from fricoll.core import numerics
from fricoll.core.local_law import LocalLaw
from fricoll.core.reference import graded_faces, reference
from fricoll.core.summary import theory_summary
from fricoll.core.viscoplastic import ViscoplasticFlow, viscoplastic_flow
from fricoll.solvers.direct import solve_direct
from strategies import FILM_DEPTH, film_scene

# rho = 0.5 * 2500 + 0.5 * 1000 = 1750 kg/m^3; G = rho g sin(25 deg) = 1750 * 9.81 * 0.4226183
G_HAND = 1750.0 * 9.81 * 0.42261826174  # = 7255.2990 Pa/m
H = FILM_DEPTH  # m
TAU0 = G_HAND * H  # bed stress 72.553 Pa


scene = film_scene


def test_newtonian_discharge_by_hand() -> None:
    # q = G h^3/(3 eta) = 7255.299 * 1e-6 / 3 / 2 (eta = 2 Pa s) = 1.2092165e-3 m^2/s
    f = viscoplastic_flow(scene("newtonian", viscosity=2.0))
    assert abs(f.G / G_HAND - 1.0) < 1e-9
    assert f.discharge == pytest.approx(1.2092165e-3, rel=1e-6)
    assert f.plug_height == H and f.tau_y == 0.0
    # surface velocity G h^2/(2 eta) = 7255.299e-4/4
    assert f.surface_velocity == pytest.approx(0.18138248, rel=1e-6)


def test_bingham_discharge_plug_and_continuity() -> None:
    tau_y = 50.0
    f = viscoplastic_flow(scene("bingham", viscosity=1.0, yield_stress=tau_y))
    hp = H - tau_y / G_HAND  # 3.1084853e-3 m
    assert f.plug_height == pytest.approx(3.1084853e-3, rel=1e-6)
    # q by quadrature of the piecewise profile, independent of the closed form
    q_num, _ = quad(lambda y: float(f.velocity(y)), 0.0, H, points=[hp], epsabs=0, epsrel=1e-13)
    assert f.discharge == pytest.approx(q_num, rel=1e-11)
    # and by hand: G hp^2 (3h - hp)/6 = 7255.299 * 9.66268e-6 * 0.02689151/6 = 3.142078e-4
    assert f.discharge == pytest.approx(3.142078e-4, rel=1e-5)
    y = np.linspace(f.plug_height, H, 7)
    assert np.all(f.velocity(y) == f.plug_velocity)  # rigid plug
    assert np.all(f.shear_rate(y) == 0.0)
    eps = 1e-9 * H
    assert float(f.velocity(hp - eps)) == pytest.approx(f.plug_velocity, rel=1e-8)
    # below the yield surface the stress balance tau_y + eta u' = G (h - y) holds exactly
    ys = np.linspace(0.0, hp, 11)
    du = (f.velocity(ys + 1e-7) - f.velocity(ys - 1e-7)) / 2e-7
    assert np.allclose(tau_y + 1.0 * du[1:-1], G_HAND * (H - ys[1:-1]), rtol=1e-6)
    assert f.bed_shear_rate == pytest.approx((TAU0 - tau_y) / 1.0, rel=1e-9)


def test_zero_yield_stress_is_newtonian() -> None:
    b = ViscoplasticFlow(h=H, G=G_HAND, eta=1.5, tau_y=0.0)
    assert b.discharge == pytest.approx(G_HAND * H**3 / (3 * 1.5), rel=1e-14)


@pytest.mark.parametrize("tau_y", [0.0, 20.0, 65.0])
def test_cell_means_are_exact_integrals(tau_y: float) -> None:
    f = ViscoplasticFlow(h=H, G=G_HAND, eta=1.0, tau_y=tau_y)
    faces = np.array([0.0, 1e-5, 1.3e-3, f.plug_height - 1e-4, f.plug_height + 2e-4, 7e-3, H])
    faces = np.unique(np.clip(faces, 0.0, H))
    want = []
    for a, b in itertools.pairwise(faces):
        pts = [f.plug_height] if a < f.plug_height < b else None
        want.append(
            quad(lambda y: float(f.velocity(y)), a, b, points=pts, epsrel=1e-13)[0] / (b - a)
        )
    assert np.allclose(f.cell_means(faces), want, rtol=1e-12, atol=0)
    assert float(np.sum(f.cell_means(faces) * np.diff(faces))) == pytest.approx(
        f.discharge, rel=1e-13
    )


def test_reference_and_law_of_the_verification_closures() -> None:
    s = scene("bingham", viscosity=1.0, yield_stress=50.0)
    r = reference(s)
    assert r.bed_shear_stress == pytest.approx(TAU0, rel=1e-9)
    assert r.bed_shear_rate == pytest.approx(TAU0 - 50.0, rel=1e-9)
    assert r.bed_viscosity == pytest.approx(TAU0 / (1750.0 * (TAU0 - 50.0)), rel=1e-9)
    faces = graded_faces(H, 40, 0.2)
    assert np.sum(r.cell_means(faces) * np.diff(faces)) == pytest.approx(r.discharge, rel=1e-13)
    law = LocalLaw.from_scene(s)
    assert law.nu_fluid == 0.0  # the closure's viscosity is the whole stress
    gd_r = 1e-4 * (TAU0 - 50.0)  # regularization x bed shear rate
    assert law.gd_reg == pytest.approx(gd_r, rel=1e-9)
    gd = np.array([0.0, 0.3 * gd_r, gd_r, 10.0, 1e3])
    tau = law.total_stress(gd, law.sigma_eff(0.0))
    assert np.allclose(tau, 50.0 * gd / np.sqrt(gd**2 + gd_r**2) + 1.0 * gd, rtol=1e-13)
    # tangent = d tau/d gd / rho, by a central difference
    gd1 = np.array([0.5 * gd_r, 3 * gd_r, 7.0])
    _, nu_t = law.viscosities(gd1, law.sigma_eff(0.0))
    step = 1e-6 * gd1
    dtau = (law.total_stress(gd1 + step, 0.0) - law.total_stress(gd1 - step, 0.0)) / (2 * step)
    assert np.allclose(nu_t, dtau / 1750.0, rtol=1e-6)
    # the cap sits above the regularised law's largest viscosity: it never bites
    assert law.nu_max == pytest.approx(2 * (50.0 / gd_r + 1.0) / 1750.0, rel=1e-9)
    n = LocalLaw.from_scene(scene("newtonian", viscosity=3.5))
    nu_s, nu_t = n.viscosities(np.array([0.0, 1.0, 1e4]), np.zeros(3))
    assert np.all(nu_s == 3.5 / 1750.0) and np.all(nu_t == 3.5 / 1750.0)


def test_numerics_of_the_verification_closures() -> None:
    n = scene("newtonian", viscosity=1.0)
    assert math.isnan(numerics.yield_excess(n)) and numerics.floor_factor(n) == 1.0
    assert numerics.discharge_tolerance(n) == n.solver.discharge_tolerance
    assert numerics.residual_tolerance(n) == n.solver.tolerance
    b = scene("bingham", viscosity=1.0, yield_stress=50.0)
    K = 50.0 / (1.0 * 1e-4 * (TAU0 - 50.0))  # 2.217e4
    assert numerics.plug_stiffness(b) == pytest.approx(K, rel=1e-9)
    assert numerics.discharge_tolerance(b) == numerics.MAX_DISCHARGE_TOLERANCE  # 1e5 eps K
    assert numerics.residual_tolerance(b) == pytest.approx(1e4 * 2.220446e-16 * K, rel=1e-6)


def test_theory_summary_of_the_verification_closures() -> None:
    out = theory_summary(scene("bingham", viscosity=1.0, yield_stress=50.0))
    assert out["theta1_deg"] is None and "verification closure" in out["boundary_layer"]["error"]
    assert out["discharge_m2_s"] == pytest.approx(3.142078e-4, rel=1e-5)
    assert out["derived"]["plug_height_m"] == pytest.approx(3.1084853e-3, rel=1e-6)
    assert theory_summary(scene("newtonian", viscosity=1.0))["regime"] == "viscous film"


# Discretisation error of the column's finite volumes (graded mesh, one-sided bed gradient),
# measured 2026-12-16 with solve_direct on the default mesh (640 cells, grading 0.2):
# newtonian max cell error 3.29e-6 of the surface velocity, 1.32e-5 at 320 cells (ratio 4.0);
# bingham (regularization 1e-8, so that the regularisation error ~ gd_r (h - h_p) is 1e-8 of
# U_p) 3.41e-5 and 1.36e-4 (ratio 4.0). Bounds: three times the default-mesh values, the ratio
# at second order within 15 %.
DISCRETE = {"newtonian": 1e-5, "bingham": 1e-4}


@pytest.mark.parametrize(
    ("closure", "model"),
    [
        ("newtonian", {"viscosity": 1.0}),
        ("bingham", {"viscosity": 1.0, "yield_stress": 50.0, "solver": {"regularization": 1e-8}}),
    ],
)
def test_direct_solve_is_second_order(closure: str, model: dict[str, Any]) -> None:
    s = scene(closure, **model)
    r = reference(s)
    errs = []
    for cells in (640, 320):
        d = solve_direct(s, cells=cells)
        um = r.cell_means(d.faces)
        errs.append(float(np.max(np.abs(d.u - um)) / np.max(um)))
    assert errs[0] < DISCRETE[closure]
    assert errs[1] / errs[0] == pytest.approx(4.0, rel=0.15)


def test_bingham_near_arrest_direct() -> None:
    s = scene("bingham", viscosity=1.0, yield_stress=0.9 * TAU0)
    d = solve_direct(s)
    r = reference(s)
    # regularisation error about 2 gd_r (h - h_p)/U_p (gd_r = 1e-4 x bed shear rate): 1.8e-2
    f = viscoplastic_flow(s)
    bound = 2.0 * 1e-4 * f.bed_shear_rate * (H - f.plug_height) / f.plug_velocity
    assert abs(d.discharge / r.discharge - 1.0) < bound


@pytest.mark.parametrize("tau_y", [0.0, 50.0])
def test_flux_inversion_and_viscous_reference(tau_y: float) -> None:
    """The law's inversion (direct.py's _shear_rate, started from the unregularised film) gives
    the Newton solve's cells, and its continuous profile is the exact film up to the
    regularisation (1e-8 x bed shear rate here, so within 1e-6)."""
    from fricoll.solvers.direct import solve_by_flux_inversion, viscous_reference

    model: dict[str, Any] = {"viscosity": 1.0, "solver": {"regularization": 1e-8}}
    if tau_y:
        model["yield_stress"] = tau_y
    s = scene("bingham" if tau_y else "newtonian", **model)
    d = solve_direct(s, cells=80)
    inv = solve_by_flux_inversion(s, cells=80)
    assert np.allclose(inv.u, d.u, rtol=1e-9, atol=0)
    v = viscous_reference(s)
    assert v.discharge == pytest.approx(viscoplastic_flow(s).discharge, rel=1e-6)
