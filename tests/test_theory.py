"""Hand-checked values of the frictional-collisional theory (Ancey & Evesque 2000, sec. IV).

Every expected number is worked out below from the scene's inputs with the paper's equations
(regrouped as in the module docstring of fricoll.core.theory); none is copied from the code
under test.
Literals quoted in comments were obtained with a pocket calculator from those expressions.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fricoll.core import theory as th
from fricoll.core.flow import channel_flow, profile_points
from fricoll.core.scene import default_scene, load_scene

SCENES = Path(__file__).resolve().parents[1] / "scenes"
G = 9.81
REL = 1e-9


def close(a: float, b: float, rel: float = REL) -> bool:
    return math.isclose(float(a), float(b), rel_tol=rel, abs_tol=0.0)


# --- scene 1: 3 mm glass beads in water, 25 deg, 10 cm (the embedded default) ----------------
#   rho_p = 2500, rho_f = 1000, phi = 0.6, D = 3 mm -> R = 1.5 mm, friction angle 30 deg,
#   A = 1, C = 0.5, theta = 25 deg, h = 0.1 m, g = 9.81
GB_RHO = 0.6 * 2500 + 0.4 * 1000  # 1500 + 400 = 1900 kg/m^3
GB_RHO_B = 0.6 * (2500 - 1000)  # 0.6 * 1500 = 900 kg/m^3
GB_RATIO = 900 / 1900  # = 9/19 = 0.473684...
GB_K = 1 / math.sqrt(3)  # tan 30 deg = 0.577350...
GB_TAN1 = GB_K * 9 / 19  # 0.577350 * 0.473684 = 0.273482
GB_TAN2 = 9 / 19 * (1 / (1.0**2 * 0.5) + GB_K)  # 0.473684 * (2 + 0.577350) = 1.220850
GB_TH = math.radians(25.0)
GB_EXCESS = math.tan(GB_TH) - GB_TAN1  # 0.466308 - 0.273482 = 0.192826
GB_V = 1.0 * math.sqrt(G * 1.5e-3 * math.cos(GB_TH) * GB_EXCESS)
#   = sqrt(9.81 * 0.0015 * 0.906308 * 0.192826) = sqrt(0.00257159) = 0.0507108 m/s
GB_Q = GB_V * 0.1  # 0.00507108 m^2/s


def test_glass_beads_hand_arithmetic_is_what_we_think() -> None:
    """Guard the worked numbers above against typos (pocket-calculator values)."""
    assert GB_RHO == 1900.0 and GB_RHO_B == 900.0
    assert close(GB_TAN1, 0.2734817, 1e-6)
    assert close(GB_TAN2, 1.2208501, 1e-6)
    assert close(math.degrees(math.atan(GB_TAN1)), 15.29534, 1e-6)
    assert close(math.degrees(math.atan(GB_TAN2)), 50.67905, 1e-6)
    assert close(GB_V, 0.05071083, 1e-6)


def test_glass_beads_scene_values() -> None:
    scene = default_scene()
    f = channel_flow(scene)
    assert close(f.rho, GB_RHO) and close(f.rho_b, GB_RHO_B)
    assert close(f.k, GB_K)
    assert close(f.R, 1.5e-3)
    assert close(f.theta1_deg, 15.29534, 1e-6)
    assert close(f.theta2_deg, 50.67905, 1e-6)
    assert f.regime == "frictional-collisional"
    assert close(f.velocity_scale, GB_V)
    assert close(f.mean_velocity, 0.05071083, 1e-6)
    assert close(f.discharge, GB_Q)
    assert close(f.discharge, 0.005071083, 1e-6)
    # B = 1/A^2 = 1
    assert f.B == 1.0
    # Pi = rho g sin(theta) V = 1900 * 9.81 * 0.422618 * 0.0507108 = 399.458 W/m^3
    assert close(f.dissipation, 1900 * G * math.sin(GB_TH) * GB_V)
    assert close(f.dissipation, 399.4584, 1e-6)
    # tau(0) = rho g sin(theta) h = 1900 * 9.81 * 0.422618 * 0.1 = 787.718 Pa
    assert close(f.bed_shear_stress, 787.7182, 1e-6)


def test_glass_beads_profile_at_depth() -> None:
    """At y = h/2 = 0.05 m, by hand."""
    f = channel_flow(default_scene())
    prof = f.profile(np.array([0.0, 0.05]))
    # u(h/2) = -V ln(1/2) = V ln 2 = 0.0507108 * 0.693147 = 0.0351498 m/s
    assert close(prof.u_m_s[1], GB_V * math.log(2.0))
    assert prof.u_m_s[0] == 0.0
    # gammadot = V/(h - y): bed 0.507108 1/s, mid-depth 1.014217 1/s
    assert close(prof.shear_rate_1_s[0], GB_V / 0.1)
    assert close(prof.shear_rate_1_s[1], GB_V / 0.05)
    # tau = rho g sin(theta) (h - y) = 1900 * 9.81 * 0.422618 * 0.05 = 393.859 Pa
    assert close(prof.shear_stress_Pa[1], 393.8591, 1e-6)
    # sigma' = rho' g cos(theta) (h - y) = 900 * 9.81 * 0.906308 * 0.05 = 400.090 Pa
    assert close(prof.effective_normal_stress_Pa[1], 900 * G * math.cos(GB_TH) * 0.05)
    assert close(prof.effective_normal_stress_Pa[1], 400.0896, 1e-6)
    # p (32) = g (h-y) cos (rho' - A^2 C (rho tan(theta) - k rho'))
    #        = 9.81 * 0.05 * 0.906308 * (900 - 0.5 * (1900 * 0.466308 - 0.577350 * 900))
    #        = 0.444544 * (900 - 0.5 * (885.985 - 519.615)) = 0.444544 * 716.815 = 318.656 Pa
    p_hand = G * 0.05 * math.cos(GB_TH) * (900 - 0.5 * (1900 * math.tan(GB_TH) - GB_K * 900))
    assert close(prof.granular_pressure_Pa[1], p_hand)
    assert close(prof.granular_pressure_Pa[1], 318.6559, 1e-6)
    # N_Co(y) = rho_p R / (rho (h - y)) = 2500 * 0.0015 / (1900 * 0.05) = 3.75/95 = 0.0394737
    assert close(prof.coulomb_number[1], 3.75 / 95)
    # the frictional and collisional parts add up to sigma' (25):
    # sigma' - p = rho_p R^2 K1 gammadot^2 = C rho (h-y) V^2 / R
    collisional = 0.5 * 1900 * 0.05 * GB_V**2 / 1.5e-3
    assert close(
        prof.effective_normal_stress_Pa[1] - prof.granular_pressure_Pa[1], collisional, 1e-9
    )


# --- scene 2: dry sand in air, 34 deg, 5 cm (scenes/dry-sand-chute.toml) ----------------------
#   rho_p = 2650, rho_f = 1.2, phi = 0.58, D = 1 mm -> R = 0.5 mm, friction angle 32 deg,
#   A = 0.8, C = 0.6, theta = 34 deg, h = 0.05 m
DS_RHO = 0.58 * 2650 + 0.42 * 1.2  # 1537 + 0.504 = 1537.504 kg/m^3
DS_RHO_B = 0.58 * (2650 - 1.2)  # 0.58 * 2648.8 = 1536.304 kg/m^3
DS_RATIO = DS_RHO_B / DS_RHO  # 0.999220
DS_K = math.tan(math.radians(32.0))  # 0.624869
DS_TAN1 = DS_K * DS_RATIO  # 0.624382
DS_TAN2 = DS_RATIO * (1 / (0.8**2 * 0.6) + DS_K)  # 0.999220 * (2.604167 + 0.624869) = 3.226516
DS_TH = math.radians(34.0)
DS_V = 0.8 * math.sqrt(G * 0.5e-3 * math.cos(DS_TH) * (math.tan(DS_TH) - DS_TAN1))
#   = 0.8 * sqrt(0.004905 * 0.829038 * (0.674509 - 0.624382)) = 0.8 * sqrt(2.03839e-4) = 0.0114217


def test_dry_sand_hand_arithmetic_is_what_we_think() -> None:
    assert close(DS_RHO, 1537.504) and close(DS_RHO_B, 1536.304)
    assert close(DS_TAN1, 0.6243817, 1e-6)
    assert close(DS_TAN2, 3.2265158, 1e-6)
    assert close(DS_V, 0.01142173, 1e-6)


def test_dry_sand_scene_values() -> None:
    scene = load_scene(SCENES / "dry-sand-chute.toml")
    f = channel_flow(scene)
    assert close(f.rho, DS_RHO) and close(f.rho_b, DS_RHO_B)
    assert close(f.theta1_deg, math.degrees(math.atan(DS_TAN1)))
    assert close(f.theta1_deg, 31.97990, 1e-6)
    assert close(f.theta2_deg, 72.78013, 1e-6)
    assert f.regime == "frictional-collisional"
    assert close(f.velocity_scale, DS_V)
    # q = V h = 0.0114217 * 0.05 = 5.71086e-4 m^2/s
    assert close(f.discharge, 5.710865e-4, 1e-6)
    # B = 1/A^2 = 1/0.64 = 1.5625
    assert close(f.B, 1.5625)
    # bed granular pressure (32): 9.81 * 0.05 * cos34 * (1536.304 - 0.384 * (1537.504 * tan34
    #   - 0.624869 * 1536.304)) = 0.406643 * (1536.304 - 0.384 * 77.0703) = 612.693 Pa
    p0 = float(th.granular_pressure(0.0, 0.05, G, DS_TH, f.rho, f.rho_b, 0.8, 0.6, f.k))
    assert close(p0, 612.6926, 1e-6)


# --- scene 3: the debris-flow scene, a larger A and C -----------------------------------------
def test_debris_flow_scene_values() -> None:
    #   rho = 0.55 * 2650 + 0.45 * 1100 = 1457.5 + 495 = 1952.5; rho' = 0.55 * 1550 = 852.5
    #   k = tan 38 deg = 0.781286; tan(theta1) = 0.781286 * 852.5/1952.5 = 0.341125
    #   tan(theta2) = 0.436620 * (1/(1.44 * 0.4) + 0.781286) = 0.436620 * 2.517397 = 1.099145
    #   V = 1.2 sqrt(9.81 * 0.01 * cos20 (tan20 - 0.341125)) = 1.2 sqrt(0.0921838 * 0.0228455)
    #     = 1.2 sqrt(0.00210598) = 1.2 * 0.0458911 = 0.0550693 m/s
    f = channel_flow(load_scene(SCENES / "debris-flow.toml"))
    ratio = 852.5 / 1952.5
    k = math.tan(math.radians(38.0))
    t20 = math.radians(20.0)
    assert close(f.rho, 1952.5) and close(f.rho_b, 852.5)
    assert close(math.tan(math.radians(f.theta1_deg)), k * ratio)
    assert close(math.tan(math.radians(f.theta2_deg)), ratio * (1 / (1.2**2 * 0.4) + k))
    v = 1.2 * math.sqrt(G * 0.01 * math.cos(t20) * (math.tan(t20) - k * ratio))
    assert close(v, 0.0550693, 1e-5)
    assert close(f.velocity_scale, v)
    assert close(f.discharge, 1.5 * v)


# --- individual functions ---------------------------------------------------------------------
def test_densities() -> None:
    assert float(th.mixture_density(0.6, 2500, 1000)) == 1900.0
    assert float(th.buoyant_density(0.6, 2500, 1000)) == 900.0
    # rho - rho' = rho_f for any phi
    phi = np.linspace(0.1, 0.6, 6)
    assert np.allclose(
        th.mixture_density(phi, 2500, 1000) - th.buoyant_density(phi, 2500, 1000),
        1000.0,
        rtol=0,
        atol=1e-9,
    )


def test_closure_coefficients() -> None:
    # N_Co = 0.5, rho_p/rho = 2500/1900: K1 = C (rho_p/rho)^2 / N_Co^3 = 0.5 * 1.731302 / 0.125
    r2 = (2500 / 1900) ** 2
    assert close(th.k1(0.5, 0.5, 2500, 1900), 0.5 * r2 / 0.125)
    assert close(th.k1(0.5, 0.5, 2500, 1900), 6.925208, 1e-6)
    # K2 - k K1 = B (rho_p/rho)^2 / N_Co^3, B = 1/A^2 = 1/4 for A = 2
    assert close(th.collisional_constant_B(2.0), 0.25)
    assert close(th.k_difference(0.5, 2.0, 2500, 1900), 0.25 * r2 / 0.125)
    # K2 = (B + k C) (rho_p/rho)^2 / N_Co^3
    assert close(th.k2(0.5, 2.0, 0.5, 0.6, 2500, 1900), (0.25 + 0.6 * 0.5) * r2 / 0.125)


def test_dimensionless_numbers() -> None:
    # N_Co = rho_p R^2 Gamma^2 / Sigma = 2500 * 1e-6 * 100 / 250 = 1e-3
    assert close(th.coulomb_number(2500, 1e-3, 10.0, 250.0), 1e-3)
    # local N_Co with Gamma = sqrt(g/R), Sigma = rho g (h - y): = rho_p R / (rho (h - y))
    assert close(th.local_coulomb_number(0.02, 0.1, 2500, 1900, 1.5e-3), 3.75 / (1900 * 0.08))
    assert float(th.local_coulomb_number(0.1, 0.1, 2500, 1900, 1.5e-3)) == math.inf
    # delta/R = 2((phi_m/phi)^(1/3) - 1): phi_m/phi = 8 gives 2 * (2 - 1) = 2; 0 at phi_m
    assert close(th.mean_gap_ratio(0.635 / 8, 0.635), 2.0)
    assert float(th.mean_gap_ratio(0.635, 0.635)) == 0.0
    # N_Ba = N_Re (delta/R)/ln(R/delta): 2500 * 1e-6 * 4 / 1e-3 = 10, gap 0.1: 10 * 0.1/ln 10
    assert close(th.particle_reynolds_number(2500, 1e-3, 4.0, 1e-3), 10.0)
    assert close(th.bagnold_number(2500, 1e-3, 4.0, 1e-3, 0.1), 1.0 / math.log(10.0))
    assert float(th.bagnold_number(2500, 1e-3, 4.0, 1e-3, 0.1)) > 0
    assert close(th.stress_reynolds_number(100.0, 1e-3, 4.0), 100.0 / 4e-3)


def test_stresses_in_the_channel() -> None:
    # theta = 30 deg: sin = 1/2, cos = sqrt(3)/2; rho = 2000, g = 10, h - y = 0.3
    t = math.radians(30)
    assert close(th.shear_stress(0.2, 0.5, 2000, 10, t), 2000 * 10 * 0.5 * 0.3)
    assert close(th.normal_stress(0.2, 0.5, 2000, 10, t), 2000 * 10 * math.sqrt(3) / 2 * 0.3)
    assert close(
        th.effective_normal_stress(0.2, 0.5, 1000, 10, t), 1000 * 10 * math.sqrt(3) / 2 * 0.3
    )
    assert close(th.overburden(0.2, 0.5, 2000, 10), 6000.0)


def test_velocity_antiderivative_and_cell_means_by_hand() -> None:
    # F(y) = V h ((1-s) ln(1-s) + s): F(h/2) = V h (0.5 ln 0.5 + 0.5) = V h * 0.153426
    assert close(th.velocity_antiderivative(0.5, 1.0, 2.0), 2.0 * (0.5 * math.log(0.5) + 0.5))
    assert float(th.velocity_antiderivative(1.0, 1.0, 2.0)) == 2.0  # F(h) = V h
    assert float(th.velocity_antiderivative(0.0, 1.0, 2.0)) == 0.0
    # mean over the whole depth = V (the mean velocity); over the top half:
    # (V h - F(h/2)) / (h/2) = 2 V (1 - 0.153426) = 1.693147 V
    assert close(th.cell_mean_velocity(0.0, 1.0, 1.0, 2.0), 2.0)
    assert close(th.cell_mean_velocity(0.5, 1.0, 1.0, 2.0), 2 * 2.0 * (0.5 - 0.5 * math.log(0.5)))


def test_velocity_scale_is_nan_below_theta1_and_zero_at_theta1() -> None:
    ratio, k = 9 / 19, GB_K
    th1 = math.atan(k * ratio)
    assert float(th.velocity_scale(1.0, 1.5e-3, G, th1, k, ratio)) == pytest.approx(0, abs=1e-12)
    assert math.isnan(float(th.velocity_scale(1.0, 1.5e-3, G, 0.5 * th1, k, ratio)))


def test_velocity_singular_at_surface() -> None:
    assert float(th.velocity(1.0, 1.0, 0.3)) == math.inf
    assert float(th.velocity(0.0, 1.0, 0.3)) == 0.0


def test_critical_tangents_by_hand() -> None:
    t1, t2 = th.critical_tangents(GB_RATIO, 1.0, 0.5, GB_K)
    assert close(t1, GB_TAN1) and close(t2, GB_TAN2)
    # A^2 C = 4 * 0.25 = 1: tan(theta2) = ratio (1 + k)
    _, t2b = th.critical_tangents(0.5, 2.0, 0.25, 0.6)
    assert close(t2b, 0.5 * 1.6)


# --- regimes and vectorisation ----------------------------------------------------------------
def test_classify_regime_vectorised() -> None:
    slopes_deg = np.array([5.0, 15.0, 15.29534, 16.0, 25.0, 50.0, 50.67905, 51.0, 80.0])
    sliding, fc, splash = "immature sliding flow", "frictional-collisional", "splashing flow"
    # 15.29534 is just below theta1 = 15.2953443 deg, 50.67905 just above theta2 = 50.6790480 deg
    expect = [sliding] * 3 + [fc] * 3 + [splash] * 3
    out = th.classify_regime(np.radians(slopes_deg), GB_TAN1, GB_TAN2)
    assert out.shape == slopes_deg.shape
    assert list(out) == expect
    # the same answer one slope at a time
    assert [
        str(th.classify_regime(math.radians(s), GB_TAN1, GB_TAN2)) for s in slopes_deg
    ] == expect
    # exactly at theta1 the flow does not shear yet, exactly at theta2 it still does
    assert str(th.classify_regime(math.atan(0.25), 0.25, 1.0)) == "immature sliding flow"
    assert str(th.classify_regime(math.atan(1.0), 0.25, 1.0)) == "frictional-collisional"


def test_functions_vectorised_over_slope_depth_and_y() -> None:
    ratio, k, R = GB_RATIO, GB_K, 1.5e-3
    slopes = np.radians([18.0, 25.0, 40.0])
    V = th.velocity_scale(1.0, R, G, slopes, k, ratio)
    assert V.shape == (3,)
    for i, s in enumerate(slopes):
        assert close(V[i], math.sqrt(G * R * math.cos(s) * (math.tan(s) - k * ratio)))
    depths = np.array([0.05, 0.1, 0.2])
    assert np.array_equal(th.discharge(depths, V[1]), depths * V[1])
    # y along rows, depth along columns
    y = np.array([[0.0], [0.01], [0.04]])
    u = th.velocity(y, depths[None, :], V[1])
    assert u.shape == (3, 3)
    for i in range(3):
        for j in range(3):
            assert close(u[i, j], -V[1] * math.log(1 - y[i, 0] / depths[j]), 1e-12)
    p = th.granular_pressure(y, 0.1, G, slopes[None, :], GB_RHO, GB_RHO_B, 1.0, 0.5, k)
    assert p.shape == (3, 3)
    assert close(
        p[1, 1],
        G * 0.09 * math.cos(slopes[1]) * (900 - 0.5 * (1900 * math.tan(slopes[1]) - k * 900)),
    )
    g27 = th.shear_rate_from_momentum(y, 0.1, 2500, GB_RHO, GB_RHO_B, R, G, slopes[None, :], 1.0, k)
    assert g27.shape == (3, 3)
    assert np.allclose(g27, V[None, :] / (0.1 - y), rtol=1e-12)


def test_profile_points() -> None:
    y = profile_points(0.1, 4)
    assert np.allclose(y, [0.0, 0.025, 0.05, 0.075])
    with pytest.raises(ValueError, match="at least 2"):
        profile_points(0.1, 1)


@given(
    u=st.floats(1e-3, 50.0),
    theta_deg=st.floats(5.0, 60.0),
    k=st.floats(0.1, 1.2),
    ratio=st.floats(0.05, 0.9),
    radius=st.floats(1e-5, 1e-2),
)
def test_A_for_a_mean_velocity_gives_it_back_and_the_splashing_bound_is_theta2(
    u: float, theta_deg: float, k: float, ratio: float, radius: float
) -> None:
    """eq (31) read backwards: V(A(u)) = u above theta1; at A_at_splashing the slope is
    theta2 (eq 33); both undefined (NaN) at or below theta1."""
    theta = math.radians(theta_deg)
    a = th.A_for_mean_velocity(u, radius, 9.81, theta, k, ratio)
    a_max = th.A_at_splashing(0.5, theta, k, ratio)
    if math.tan(theta) <= k * ratio * (1 + 1e-9):
        assert math.isnan(float(a)) and math.isnan(float(a_max))
        return
    if math.tan(theta) < k * ratio * (1 + 1e-6):
        return  # within round-off of theta1
    v = th.velocity_scale(a, radius, 9.81, theta, k, ratio)
    assert float(v) == pytest.approx(u, rel=1e-9)
    _, tan2 = th.critical_tangents(ratio, a_max, 0.5, k)
    assert float(tan2) == pytest.approx(math.tan(theta), rel=1e-9)
