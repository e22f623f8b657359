"""The collisional free-surface layer of the appendix (A11-A23, with the corrections listed in
fricoll.boundary_layer): hand-checked values, and properties over random valid scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from fricoll.base.errors import BoundaryLayerError
from fricoll.core.boundary_layer import (
    LayerParameters,
    composite_profile,
    f1,
    f2,
    f3,
    f5,
    for_depth,
    minimum_mass_flux,
    radial_distribution,
    solve_for_discharge,
)
from fricoll.core.scene import default_scene
from strategies import fc_scenes

SQRT_PI = math.sqrt(math.pi)
PROPS = settings(max_examples=50, deadline=None)


def close(a: float, b: float, rel: float = 1e-9) -> bool:
    return math.isclose(float(a), float(b), rel_tol=rel, abs_tol=0.0)


# --- kinetic-theory functions (A3-A7) ---------------------------------------------------------
def test_radial_distributions_by_hand() -> None:
    # Carnahan-Starling at phi = 0.6: (1 - 0.3)/(1 - 0.6)^3 = 0.7/0.064 = 10.9375
    assert close(radial_distribution(0.6), 10.9375)
    assert close(radial_distribution(0.6, "carnahan-starling"), 0.7 / 0.4**3)
    # Lun-Savage: (1 - 0.6/0.635)^(-2.5 * 0.635) = 0.0551181^(-1.5875) = 99.585
    assert close(radial_distribution(0.6, "lun-savage", 0.635), 99.58531, 1e-6)
    # both reduce to 1 in a dilute gas; vectorised over phi
    assert np.allclose(radial_distribution(np.array([0.0, 0.0])), 1.0)
    assert close(radial_distribution(0.0, "lun-savage"), 1.0)
    out = radial_distribution(np.array([0.1, 0.3, 0.5]))
    assert out.shape == (3,) and np.all(np.diff(out) > 0)
    with pytest.raises(ValueError, match="'percus-yevick'"):
        radial_distribution(0.3, "percus-yevick")


def test_kinetic_functions_by_hand() -> None:
    assert float(f1(0.3)) == 0.3
    # dilute limit (phi -> 0, g0 = 1): f2 = sqrt(pi)/(14 - 6e), the form used in (A9)
    assert close(f2(0.0, 0.9, 1.0), SQRT_PI / (14 - 5.4))
    # f2(0.4, 0.8, g0 = 2) = sqrt(pi)/9.2 * (0.5 + 0.1 * 1.8 * 1.4) = 0.192658 * 0.752
    assert close(f2(0.4, 0.8, 2.0), SQRT_PI / 9.2 * (0.5 + 0.1 * 1.8 * 1.4))
    # f3(0.4, 0.8, 2) = 2 sqrt(pi)/(7 * 1.8) * (0.5 + 0.75 * 0.4 * 3.24 * 2.1)
    assert close(f3(0.4, 0.8, 2.0), 2 * SQRT_PI / (7.0 * 1.8) * (0.5 + 0.75 * 0.4 * 3.24 * 2.1))
    # f5 = 4 (1 - e^2)/sqrt(pi) g0 phi^2: 4 * 0.19 / 1.772454 * 10.9375 * 0.36 = 1.688337
    assert close(f5(0.6, 0.9, 10.9375), 1.688337, 1e-6)
    assert float(f5(0.6, 1.0, 10.9375)) == 0.0  # elastic: no dissipation


# --- hand-checked layer of the default scene --------------------------------------------------
#   D = 3 mm, phi = 0.6, rho_p = 2500, theta = 25 deg, g = 9.81, e = e_w = 0.9, h = 0.1 m,
#   V = 0.0507108 m/s (see test_theory.py), g0 = 10.9375, f5(e_w) = 1.688337
DEF_V = math.sqrt(
    9.81
    * 1.5e-3
    * math.cos(math.radians(25))
    * (math.tan(math.radians(25)) - 9 / 19 / math.sqrt(3))
)
DEF_F5 = 4 * (1 - 0.81) / SQRT_PI * 10.9375 * 0.36
# (A11) with gammadot_FC = V/delta: T0 = (D/f5 phi sin(theta) g V)^(2/3)
#     = (0.003/1.688337 * 0.6 * 0.422618 * 9.81 * 0.0507108)^(2/3) = (2.24146e-4)^(2/3)
DEF_T0 = (0.003 / DEF_F5 * 0.6 * math.sin(math.radians(25)) * 9.81 * DEF_V) ** (2 / 3)
# (A17) delta = T0/(g cos(theta)) = 0.00368995/(9.81 * 0.906308) = 4.15027e-4 m
DEF_DELTA = DEF_T0 / (9.81 * math.cos(math.radians(25)))


def test_default_layer_by_hand() -> None:
    assert close(DEF_T0, 0.003689953, 1e-6)
    assert close(DEF_DELTA, 4.150268e-4, 1e-6)
    p = LayerParameters.from_scene(default_scene())
    assert close(p.V, DEF_V) and close(p.g0, 10.9375) and close(p.f5_wall, DEF_F5)
    # (A23) gives the same thickness as (A11) + (A17)
    assert close(p.thickness, DEF_DELTA)
    assert close(p.surface_temperature(DEF_DELTA), DEF_T0)
    sol = for_depth(p, 0.1)
    assert close(sol.delta_m, DEF_DELTA) and close(sol.T0_m2_s2, DEF_T0)
    assert close(sol.y0_m, 0.1 - DEF_DELTA) and sol.h_m == 0.1
    # (A21) u_FC = V ln(h/delta) = 0.0507108 * ln(240.948) = 0.0507108 * 5.484634 = 0.278128
    assert close(sol.u_interface_m_s, 0.2781277, 1e-6)
    # corrected (A18): gain = (14 - 6e)/sqrt(pi) tan(theta) phi sqrt(T0) delta/D
    #   = 8.6/1.772454 * 0.466308 * 0.6 * 0.0607450 * 4.15027e-4/0.003 = 0.0114081 m/s
    gain = 8.6 / SQRT_PI * math.tan(math.radians(25)) * 0.6 * math.sqrt(DEF_T0) * DEF_DELTA / 3e-3
    assert close(gain, 0.01140808, 1e-6)
    assert close(sol.velocity_gain_m_s, gain)
    # corrected (A22): q_FC = rho_p phi V h (1 - d/h + (d/h) ln(d/h)), d/h = 4.15027e-3
    #   = 2500 * 0.6 * 0.0507108 * 0.1 * (1 - 0.00415027 - 0.0227626) = 7.40191 kg/(m s)
    assert close(sol.core_mass_flux_kg_m_s, 7.401909, 1e-6)
    # corrected (A19): q_c = rho_p phi delta (u_FC + gain/2)
    #   = 2500 * 0.6 * 4.15027e-4 * (0.278128 + 0.0057040) = 0.176697 kg/(m s)
    assert close(sol.layer_mass_flux_kg_m_s, 0.1766967, 1e-6)
    assert close(sol.mass_flux_kg_m_s, 7.401909 + 0.1766967, 1e-6)
    # q_min: all layer, u_FC = 0: 2500 * 0.6 * 4.15027e-4 * 0.0057040 = 0.00355099 kg/(m s)
    assert close(minimum_mass_flux(p), 0.003550995, 1e-6)


def test_wall_restitution_changes_thickness_as_a_power_law() -> None:
    # delta ~ f5(e_w)^(-2/3) ~ (1 - e_w^2)^(-2/3): e_w 0.9 -> 0.6 multiplies delta by
    # ((1 - 0.36)/(1 - 0.81))^(-2/3) = (0.64/0.19)^(-2/3)
    s = default_scene()
    d09 = LayerParameters.from_scene(s).thickness
    d06 = LayerParameters.from_scene(s.replace(boundary_layer={"wall_restitution": 0.6})).thickness
    assert close(d06 / d09, (0.64 / 0.19) ** (-2 / 3))


# --- errors -----------------------------------------------------------------------------------
def test_for_depth_rejects_a_flow_thinner_than_the_layer() -> None:
    p = LayerParameters.from_scene(default_scene())
    with pytest.raises(BoundaryLayerError) as err:
        for_depth(p, 0.5 * p.thickness)
    msg = str(err.value)
    assert "not larger than the collisional layer" in msg
    assert f"{0.5 * p.thickness:g}" in msg and f"{p.thickness:.4g}" in msg
    with pytest.raises(BoundaryLayerError):
        for_depth(p, p.thickness)


@pytest.mark.parametrize("q", [0.0, -1.0, math.nan, math.inf])
def test_solve_rejects_non_positive_discharge(q: float) -> None:
    p = LayerParameters.from_scene(default_scene())
    with pytest.raises(BoundaryLayerError, match="must be positive"):
        solve_for_discharge(p, q)


def test_solve_rejects_discharge_at_or_below_q_min() -> None:
    p = LayerParameters.from_scene(default_scene())
    q_min = minimum_mass_flux(p)
    for q in (q_min, 0.5 * q_min):
        with pytest.raises(BoundaryLayerError) as err:
            solve_for_discharge(p, q)
        assert "q_min" in str(err.value) and f"{q_min:.6g}" in str(err.value)
    # just above q_min there is a root with a very thin core
    sol = solve_for_discharge(p, 1.01 * q_min)
    assert 0 < sol.y0_m < sol.delta_m


# --- properties -------------------------------------------------------------------------------
def layer_equations(
    p: LayerParameters, T0: float, y0: float, delta: float, h: float, q: float
) -> list[float]:
    """The four equations written out again, relative errors."""
    e11 = (p.D / p.f5_wall * p.phi * math.sin(p.theta) * p.g * delta * (p.V / delta)) ** (2 / 3)
    e17 = T0 / (p.g * math.cos(p.theta))
    r = delta / h
    core = p.rho_p * p.phi * p.V * h * (1 - r + r * math.log(r))
    gain = (14 - 6 * p.e) / SQRT_PI * math.tan(p.theta) * p.phi * math.sqrt(T0) * delta / p.D
    layer = p.rho_p * p.phi * delta * (p.V * math.log(h / delta) + 0.5 * gain)
    return [T0 / e11 - 1, delta / e17 - 1, (y0 + delta) / h - 1, (core + layer) / q - 1]


@PROPS
@given(fc_scenes(), st.floats(1.001, 1e6))
def test_solution_satisfies_its_equations(scene, factor) -> None:
    p = LayerParameters.from_scene(scene)
    q = factor * minimum_mass_flux(p)
    sol = solve_for_discharge(p, q)
    res = p.residuals(sol.T0_m2_s2, sol.y0_m, sol.delta_m, sol.h_m, q)
    assert res.shape == (4,)
    assert np.all(np.abs(res) < 1e-9)
    assert np.allclose(
        layer_equations(p, sol.T0_m2_s2, sol.y0_m, sol.delta_m, sol.h_m, q), 0, atol=1e-9
    )
    assert close(sol.mass_flux_kg_m_s, q, 1e-9)
    # the thickness does not depend on the discharge (A23)
    assert close(sol.delta_m, p.thickness, 1e-12)
    assert sol.y0_m > 0 and sol.h_m > sol.delta_m
    # the residuals notice a wrong solution
    assert (
        np.max(np.abs(p.residuals(sol.T0_m2_s2, sol.y0_m, sol.delta_m, 1.01 * sol.h_m, q))) > 1e-4
    )
    assert np.max(np.abs(p.residuals(1.1 * sol.T0_m2_s2, sol.y0_m, sol.delta_m, sol.h_m, q))) > 1e-3


@PROPS
@given(fc_scenes())
def test_discharge_round_trip_recovers_depth(scene) -> None:
    p = LayerParameters.from_scene(scene)
    h = scene.channel.depth
    fwd = for_depth(p, h)
    assert np.all(
        np.abs(p.residuals(fwd.T0_m2_s2, fwd.y0_m, fwd.delta_m, fwd.h_m, fwd.mass_flux_kg_m_s))
        < 1e-12
    )
    back = solve_for_discharge(p, fwd.mass_flux_kg_m_s)
    assert close(back.h_m, h, 1e-9)
    assert close(back.y0_m, fwd.y0_m, 1e-9)
    assert close(back.T0_m2_s2, fwd.T0_m2_s2, 1e-12)
    # a deeper flow carries more: the mass flux increases with h
    assert for_depth(p, 1.5 * h).mass_flux_kg_m_s > fwd.mass_flux_kg_m_s


@PROPS
@given(fc_scenes())
def test_layer_velocity_profile_matches_A9_and_integrates_to_layer_flux(scene) -> None:
    p = LayerParameters.from_scene(scene)
    sol = for_depth(p, scene.channel.depth)
    n, extent = 4001, 40.0
    prof = composite_profile(p, sol, n=n, layer_extent=extent)
    y, u, phi = prof.y_m, prof.u_m_s, prof.solid_fraction
    assert y.shape == u.shape == phi.shape == prof.in_layer.shape == (2 * n,)
    core, layer = ~prof.in_layer, prof.in_layer
    assert np.all(np.diff(y) >= 0) and np.all(np.diff(u) >= 0)
    assert y[layer][0] == sol.y0_m
    # velocity continuous at the interface: core profile (30) at y0 is u_FC (A21)
    assert close(u[layer][0], -p.V * math.log1p(-sol.y0_m / sol.h_m), 1e-9)
    assert close(u[layer][0], sol.u_interface_m_s, 1e-12)
    # du/dy just above y0 (second-order one-sided difference) equals (A9) with f1 = phi,
    # dilute f2 = sqrt(pi)/(14 - 6e): gammadot = (14 - 6e)/sqrt(pi) tan(theta) phi sqrt(T0)/D
    fine = composite_profile(p, sol, n=2001, layer_extent=0.5)
    yf, uf = fine.y_m[fine.in_layer], fine.u_m_s[fine.in_layer]
    dudy = (-3 * uf[0] + 4 * uf[1] - uf[2]) / (2 * (yf[1] - yf[0]))
    a9 = (14 - 6 * p.e) / SQRT_PI * math.tan(p.theta) * p.phi * math.sqrt(sol.T0_m2_s2) / p.D
    # truncation error of the one-sided difference: up to ~1e-6 in steep layers (hypothesis
    # found 1.04e-6 with 2001 points over half the layer), far below a wrong (A9)
    assert close(dudy, a9, 1e-5)
    yl, ul = y[layer], u[layer]
    # the solid fraction decays as (A15), phi_bar at the interface
    assert close(phi[layer][0], p.phi, 1e-15)
    s = (yl - sol.y0_m) / sol.delta_m
    assert np.allclose(phi[layer], p.phi * np.exp(-s), rtol=1e-12)
    assert np.all(phi[core] == p.phi)
    # (A17): delta = (1/phi_bar) int phi dy
    assert close(integrate.simpson(phi[layer], x=yl) / p.phi, sol.delta_m, 1e-7)
    # mass flux of the layer: int rho_p phi u dy from y0 to (practically) infinity
    q_layer = integrate.simpson(p.rho_p * phi[layer] * ul, x=yl)
    assert close(q_layer, sol.layer_mass_flux_kg_m_s, 1e-7)
    # mass flux of the core: quad of rho_p phi u over [0, y0] with u from (30)
    q_core, _ = integrate.quad(
        lambda yy: p.rho_p * p.phi * -p.V * math.log1p(-yy / sol.h_m),
        0.0,
        sol.y0_m,
        epsabs=0.0,
        epsrel=1e-12,
        limit=500,
    )
    assert close(q_core, sol.core_mass_flux_kg_m_s, 1e-8)
    # the core part of the composite profile is (30)
    assert np.allclose(u[core], -p.V * np.log1p(-y[core] / sol.h_m), rtol=1e-12)
    # the velocity gain is what the layer adds far above y0
    assert close(ul[-1] - ul[0], sol.velocity_gain_m_s * (1 - math.exp(-extent)), 1e-8)


@PROPS
@given(fc_scenes())
def test_core_shear_rate_at_interface_is_A20(scene) -> None:
    from fricoll.core.flow import channel_flow

    p = LayerParameters.from_scene(scene)
    sol = for_depth(p, scene.channel.depth)
    f = channel_flow(scene)
    # (A20) gammadot_FC(y0) = j(theta)/delta with j = Pi/(rho g sin theta) = V
    assert close(f.shear_rate(sol.y0_m), p.V / sol.delta_m, 1e-9)
    assert close(f.dissipation / (f.rho * f.g * math.sin(f.theta)), p.V, 1e-12)
