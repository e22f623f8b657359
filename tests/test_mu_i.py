"""mu(I) rheology and its Bagnold profile on the incline: hand values and properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from fricoll.core.mu_i import bagnold_flow, friction, inertial_number
from fricoll.core.scene import default_scene
from strategies import mu_i_scenes

PROPS = settings(max_examples=60, deadline=None)


def close(a: float, b: float, rel: float = 1e-9) -> bool:
    return math.isclose(float(a), float(b), rel_tol=rel, abs_tol=0.0)


def test_friction_law_by_hand() -> None:
    # mu(I) = mu_s + (mu_2 - mu_s)/(I_0/I + 1): I = I_0 gives the midpoint (mu_s + mu_2)/2
    assert close(friction(0.3, 0.38, 0.64, 0.3), 0.51)
    assert float(friction(0.0, 0.38, 0.64, 0.3)) == 0.38
    # I = 0.1: 0.38 + 0.26/(3 + 1) = 0.445
    assert close(friction(0.1, 0.38, 0.64, 0.3), 0.445)
    # the inverse: mu = 0.445 -> I = 0.3 * 0.065/0.195 = 0.1
    assert close(inertial_number(0.445, 0.38, 0.64, 0.3), 0.1)
    # vectorised, increasing, bounded by mu_2
    big = friction(np.array([0.01, 1.0, 100.0, 1e8]), 0.38, 0.64, 0.3)
    assert big.shape == (4,) and np.all(np.diff(big) > 0) and np.all(big < 0.64)


def test_bagnold_flow_of_a_hand_checked_scene() -> None:
    # glass beads (rho = 1900, rho' = 900, d = 3 mm, h = 0.1 m) on 14 deg with mu(I) defaults
    #   mu = (rho/rho') tan(theta) = (19/9) * 0.249328 = 0.526359 in (0.38, 0.64)
    #   I = 0.3 (0.526359 - 0.38)/(0.64 - 0.526359) = 0.3 * 0.146359/0.113641 = 0.386373
    #   c = (I/d) sqrt(rho' g cos(theta)/rho_p) = 128.791 * sqrt(900 * 9.81 * 0.970296/2500)
    #     = 128.791 * sqrt(3.426696) = 128.791 * 1.851134 = 238.409 1/(m^0.5 s)
    #   q = (2/5) c h^(5/2) = 0.4 * 238.409 * 0.00316228 = 0.301566 m^2/s
    scene = default_scene().replace(model={"closure": "mu-i"}, channel={"slope": 14.0})
    b = bagnold_flow(scene)
    mu = 19 / 9 * math.tan(math.radians(14))
    assert close(b.friction, mu) and close(mu, 0.5263591, 1e-6)
    assert close(b.inertial_number, 0.3 * (mu - 0.38) / (0.64 - mu))
    assert close(b.inertial_number, 0.3863727, 1e-6)
    assert close(b.c, 238.4092, 1e-6)
    assert close(b.discharge, 0.3015664, 1e-6)
    assert close(b.mean_velocity, 3.015664, 1e-6)
    # u(h) = (2/3) c h^(3/2) = 0.666667 * 238.409 * 0.0316228 = 5.02611 m/s
    assert close(b.surface_velocity, 5.026107, 1e-6)
    assert b.d == 3e-3 and b.h == 0.1
    # a different depth: q ~ h^(5/2), so doubling h multiplies q by 2^2.5 = 5.656854
    assert close(bagnold_flow(scene, depth=0.2).discharge / b.discharge, 2**2.5)


def test_bagnold_flow_outside_the_mu_window() -> None:
    # the default scene (25 deg) has mu = (19/9) tan 25 = 0.984443 > mu_2 = 0.64
    with pytest.raises(ValueError) as err:
        bagnold_flow(default_scene())
    msg = str(err.value)
    assert "0.9844" in msg and "(0.38, 0.64)" in msg and "no steady mu(I) flow" in msg


@PROPS
@given(mu_i_scenes())
def test_inverse_of_friction(scene) -> None:
    m = scene.model
    b = bagnold_flow(scene)
    assert b.inertial_number > 0
    assert close(friction(b.inertial_number, m.mu_s, m.mu_2, m.I_0), b.friction, 1e-12)
    mus = np.linspace(m.mu_s, m.mu_2, 12)[1:-1]
    assert np.allclose(
        friction(inertial_number(mus, m.mu_s, m.mu_2, m.I_0), m.mu_s, m.mu_2, m.I_0),
        mus,
        rtol=1e-12,
    )


@PROPS
@given(mu_i_scenes())
def test_stress_balance_tau_equals_mu_of_I_times_P(scene) -> None:
    b = bagnold_flow(scene)
    mat, ch, mod = scene.material, scene.channel, scene.model
    rho = mat.solid_fraction * mat.particle_density + (1 - mat.solid_fraction) * mat.fluid_density
    rho_b = mat.solid_fraction * (mat.particle_density - mat.fluid_density)
    th = math.radians(ch.slope)
    y = ch.depth * np.linspace(0.0, 0.99, 50)
    tau = rho * ch.gravity * math.sin(th) * (ch.depth - y)
    P = rho_b * ch.gravity * math.cos(th) * (ch.depth - y)
    # local inertial number from the profile's own shear rate: I = gammadot d / sqrt(P/rho_p)
    I_local = b.shear_rate(y) * mat.particle_diameter / np.sqrt(P / mat.particle_density)
    assert np.allclose(I_local, b.inertial_number, rtol=1e-10)
    assert np.allclose(friction(I_local, mod.mu_s, mod.mu_2, mod.I_0) * P, tau, rtol=1e-10)
    # shear rate is du/dy of the velocity
    eps = 1e-7 * ch.depth
    yc = y[1:-1]
    dudy = (b.velocity(yc + eps) - b.velocity(yc - eps)) / (2 * eps)
    assert np.allclose(dudy, b.shear_rate(yc), rtol=1e-5)


@PROPS
@given(mu_i_scenes())
def test_integral_of_velocity_is_discharge(scene) -> None:
    b = bagnold_flow(scene)
    assert float(b.velocity(0.0)) == 0.0
    val, _ = integrate.quad(lambda y: float(b.velocity(y)), 0.0, b.h, epsabs=0, epsrel=1e-12)
    assert close(val, b.discharge, 1e-10)
    assert close(b.mean_velocity * b.h, b.discharge, 1e-14)
    # concave Bagnold profile: the surface velocity is 5/3 of the mean
    assert close(b.surface_velocity / b.mean_velocity, 5 / 3, 1e-12)


@PROPS
@given(mu_i_scenes(), st.lists(st.integers(1, 9999), min_size=1, max_size=30))
def test_cell_means_consistent(scene, inner) -> None:
    b = bagnold_flow(scene)
    faces = b.h * np.unique(np.concatenate([[0.0], np.asarray(inner) / 1e4, [1.0]]))
    means = b.cell_means(faces)
    widths = np.diff(faces)
    assert means.shape == widths.shape
    assert close(float(np.sum(means * widths)), b.discharge, 1e-10)
    u = b.velocity(faces)
    assert np.all(means >= u[:-1] * (1 - 1e-12)) and np.all(means <= u[1:] * (1 + 1e-12))
    # against quadrature, for the bed cell and the top cell; the closed-form mean of the bed cell
    # loses ~eps (h/width)^2 to cancellation, hence 1e-6 for cells down to h/10^4
    for lo, hi, m in ((faces[0], faces[1], means[0]), (faces[-2], faces[-1], means[-1])):
        val, _ = integrate.quad(lambda y: float(b.velocity(y)), lo, hi, epsabs=0, epsrel=1e-12)
        assert close(val / (hi - lo), m, 1e-6)


@PROPS
@given(mu_i_scenes(), st.floats(0.1, 10.0))
def test_discharge_scales_as_h_to_five_halves(scene, a) -> None:
    b1 = bagnold_flow(scene)
    b2 = bagnold_flow(scene, depth=a * scene.channel.depth)
    assert close(b2.discharge / b1.discharge, a**2.5, 1e-10)
    assert b2.inertial_number == b1.inertial_number
