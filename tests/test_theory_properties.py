"""Properties of the frictional-collisional channel flow over random valid scenes."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from fricoll.core import theory as th
from fricoll.core.flow import ChannelFlow, channel_flow
from strategies import PROFILE_COLUMNS, fc_scenes

PROPS = settings(max_examples=60, deadline=None)


def depths(f: ChannelFlow, n: int = 41) -> np.ndarray:
    """Depths from the bed to just below the surface."""
    return f.h * np.linspace(0.0, 0.98, n)


@PROPS
@given(fc_scenes(), st.floats(0.16, 20.0), st.floats(0.16, 20.0))  # >= 2 D deep
def test_discharge_is_linear_in_depth(scene, a, b) -> None:
    f = channel_flow(scene)
    h1, h2 = a * f.h, b * f.h
    q1 = channel_flow(scene.replace(channel={"depth": h1})).discharge
    q2 = channel_flow(scene.replace(channel={"depth": h2})).discharge
    # q = V h with V independent of h: q(h)/h is the same for every depth
    assert math.isclose(q1 / h1, q2 / h2, rel_tol=1e-12)
    assert math.isclose(q1 / h1, f.discharge / f.h, rel_tol=1e-12)
    # and q(h1 + h2) = q(h1) + q(h2)
    q12 = float(th.discharge(h1 + h2, f.velocity_scale))
    assert math.isclose(q12, q1 + q2, rel_tol=1e-12)
    # mean velocity independent of depth
    assert channel_flow(scene.replace(channel={"depth": h1})).mean_velocity == f.mean_velocity


@PROPS
@given(fc_scenes())
def test_no_slip_and_monotone_convex_profile(scene) -> None:
    f = channel_flow(scene)
    assert float(f.velocity(0.0)) == 0.0
    y = depths(f)
    u = f.velocity(y)
    assert np.all(np.diff(u) > 0)
    # convex (paper, after eq 30): increments grow with y on a uniform grid
    assert np.all(np.diff(u, 2) > 0)
    assert f.velocity_scale > 0 and f.regime == "frictional-collisional"


@PROPS
@given(fc_scenes())
def test_dissipation_uniform_and_equal_to_pi(scene) -> None:
    f = channel_flow(scene)
    y = depths(f)
    tau = f.shear_stress(y)
    # (26) with the profile's own shear rate, (27)
    assert np.allclose(tau * f.shear_rate(y), f.dissipation, rtol=1e-12, atol=0)
    # and with du/dy of the velocity profile (30), by central differences
    eps = 1e-6 * f.h
    yc = f.h * np.linspace(0.01, 0.9, 30)
    dudy = (f.velocity(yc + eps) - f.velocity(yc - eps)) / (2 * eps)
    power = f.shear_stress(yc) * dudy
    assert np.allclose(power, power[0], rtol=1e-5)
    assert np.allclose(power, f.dissipation, rtol=1e-5)
    # Pi = A rho g sin(theta) sqrt(R g cos(theta) (tan(theta) - k rho'/rho)) (29), by hand
    pi_hand = (
        f.A
        * f.rho
        * f.g
        * math.sin(f.theta)
        * math.sqrt(f.R * f.g * math.cos(f.theta) * (math.tan(f.theta) - f.k * f.rho_b / f.rho))
    )
    assert math.isclose(f.dissipation, pi_hand, rel_tol=1e-12)


@PROPS
@given(fc_scenes())
def test_shear_rates_27_and_28_agree(scene) -> None:
    f = channel_flow(scene)
    y = depths(f)
    g27 = th.shear_rate_from_dissipation(y, f.h, f.dissipation, f.rho, f.g, f.theta)
    g28 = th.shear_rate_from_momentum(y, f.h, f.rho_p, f.rho, f.rho_b, f.R, f.g, f.theta, f.A, f.k)
    assert np.all(np.isfinite(g28)) and np.all(g28 > 0)
    assert np.allclose(g27, g28, rtol=1e-10, atol=0)
    # the momentum equations (25) hold with K1, K2 of the closure at every depth
    n_co = th.local_coulomb_number(y, f.h, f.rho_p, f.rho, f.R)
    p = th.granular_pressure(y, f.h, f.g, f.theta, f.rho, f.rho_b, f.A, f.C, f.k)
    coll = f.rho_p * f.R**2 * g27**2
    sigma = th.effective_normal_stress(y, f.h, f.rho_b, f.g, f.theta)
    tau = f.shear_stress(y)
    assert np.allclose(p + coll * th.k1(n_co, f.C, f.rho_p, f.rho), sigma, rtol=1e-9)
    assert np.allclose(f.k * p + coll * th.k2(n_co, f.A, f.C, f.k, f.rho_p, f.rho), tau, rtol=1e-9)


@PROPS
@given(fc_scenes())
def test_granular_pressure_between_critical_slopes(scene) -> None:
    f = channel_flow(scene)
    ratio = f.rho_b / f.rho
    t1, t2 = th.critical_tangents(ratio, f.A, f.C, f.k)
    th1, th2 = math.atan(float(t1)), math.atan(float(t2))
    assert math.isclose(math.degrees(th1), f.theta1_deg, rel_tol=1e-12)
    assert math.isclose(math.degrees(th2), f.theta2_deg, rel_tol=1e-12)
    assert th1 < f.theta < th2
    y = depths(f)
    sigma2 = th.effective_normal_stress(y, f.h, f.rho_b, f.g, th2)
    p2 = th.granular_pressure(y, f.h, f.g, th2, f.rho, f.rho_b, f.A, f.C, f.k)
    # p vanishes at theta2 (relative to the normal stress it would carry)
    assert np.all(np.abs(p2) <= 1e-10 * sigma2[0])
    # yield condition at theta1: tau = k sigma', no collisional stress, V = 0
    tau1 = th.shear_stress(y, f.h, f.rho, f.g, th1)
    sig1 = th.effective_normal_stress(y, f.h, f.rho_b, f.g, th1)
    assert np.allclose(tau1, f.k * sig1, rtol=1e-10)
    p1 = th.granular_pressure(y, f.h, f.g, th1, f.rho, f.rho_b, f.A, f.C, f.k)
    assert np.allclose(p1, sig1, rtol=1e-10)
    v1 = float(th.velocity_scale(f.A, f.R, f.g, th1, f.k, ratio))
    # V is the square root of a difference that vanishes at theta1: round-off eps there gives
    # V/V(theta) ~ sqrt(eps/(tan(theta) - tan(theta1))), up to ~1e-7 (hypothesis found 1.01e-7)
    assert v1 == 0.0 or v1 < 1e-6 * f.velocity_scale or math.isnan(v1)
    # strictly inside: 0 < p < sigma' at the scene's slope; p < 0 beyond theta2
    p = th.granular_pressure(y, f.h, f.g, f.theta, f.rho, f.rho_b, f.A, f.C, f.k)
    sigma = th.effective_normal_stress(y, f.h, f.rho_b, f.g, f.theta)
    assert np.all(p > 0) and np.all(p < sigma)
    beyond = min(th2 + 0.5 * (math.pi / 2 - th2), th2 + math.radians(5))
    assert float(th.granular_pressure(0.0, f.h, f.g, beyond, f.rho, f.rho_b, f.A, f.C, f.k)) < 0
    regimes = th.classify_regime(np.array([0.5 * th1, f.theta, beyond]), t1, t2)
    assert list(regimes) == ["immature sliding flow", "frictional-collisional", "splashing flow"]


@PROPS
@given(fc_scenes())
def test_integral_of_velocity_is_discharge(scene) -> None:
    f = channel_flow(scene)
    V, h = f.velocity_scale, f.h
    # u = -V ln(1 - y/h) = -V ln(h - y) + V ln h: integrate the log singularity at y = h with
    # quad's algebraic-logarithmic weight w(y) = ln(h - y) (alpha = beta = 0)
    singular, _ = integrate.quad(lambda _y: -V, 0.0, h, weight="alg-logb", wvar=(0.0, 0.0))
    numeric = singular + V * math.log(h) * h
    assert math.isclose(numeric, f.discharge, rel_tol=1e-9)

    # the code's own profile, singularity removed by y = h (1 - e^-t), dy = h e^-t dt
    # (the tail t > 30 carries e^-30 (1 + 30) ~ 3e-12 of q)
    def integrand(t: float) -> float:
        return float(f.velocity(-h * math.expm1(-t))) * h * math.exp(-t)

    subst, _ = integrate.quad(integrand, 0.0, 30.0, epsabs=0.0, epsrel=1e-12, limit=200)
    assert math.isclose(subst, f.discharge, rel_tol=1e-9)
    # plain adaptive quadrature of the profile itself agrees too
    plain, _ = integrate.quad(
        lambda y: float(f.velocity(y)), 0.0, h, epsabs=0.0, epsrel=1e-10, limit=200
    )
    assert math.isclose(plain, f.discharge, rel_tol=1e-7)


@PROPS
@given(fc_scenes(), st.lists(st.integers(1, 9999), min_size=1, max_size=30))
def test_cell_means_integrate_to_discharge(scene, inner) -> None:
    f = channel_flow(scene)
    # a graded mesh of cells at least h/10^4 thick, the top cell touching the free surface
    faces = f.h * np.unique(np.concatenate([[0.0], np.asarray(inner) / 1e4, [1.0]]))
    means = f.cell_means(faces)
    widths = np.diff(faces)
    assert means.shape == widths.shape
    assert math.isclose(float(np.sum(means * widths)), f.discharge, rel_tol=1e-10)
    # each mean lies between the velocities at its faces (u increases with y)
    u = f.velocity(faces)
    assert np.all(means >= u[:-1] * (1 - 1e-12))
    assert np.all(means[:-1] <= u[1:-1] * (1 + 1e-12))
    # and equals the quadrature of u over the cell for interior cells
    for lo, hi, m in list(zip(faces[:-1], faces[1:], means, strict=True))[:-1][:5]:
        val, _ = integrate.quad(lambda y: float(f.velocity(y)), lo, hi, epsabs=0, epsrel=1e-12)
        assert math.isclose(val / (hi - lo), m, rel_tol=1e-8)


@PROPS
@given(fc_scenes(), st.integers(2, 300))
def test_profile_columns_are_consistent(scene, n) -> None:
    from fricoll.core.flow import profile_points

    f = channel_flow(scene)
    prof = f.profile(profile_points(f.h, n))
    cols = prof.columns()
    assert list(cols) == PROFILE_COLUMNS
    assert all(v.shape == (n,) for v in cols.values())
    assert all(np.all(np.isfinite(v)) for v in cols.values())
    assert np.allclose(prof.shear_rate_1_s, f.velocity_scale / (f.h - prof.y_m), rtol=1e-12)
    # N_Co(y) (h - y) is uniform (after eq 25)
    assert np.allclose(prof.coulomb_number * (f.h - prof.y_m), f.rho_p * f.R / f.rho, rtol=1e-12)
