"""Frictional-collisional model of Ancey & Evesque (2000), steady uniform channel flow.

All functions are vectorised with numpy: any argument may be an array and the usual
broadcasting rules apply. SI units throughout; angles in radians unless the name says ``deg``.
Equation numbers refer to the paper (Phys. Rev. E 62, 8349).

Coordinates: ``y`` is measured normal to the bed, from the bed (y = 0) to the free
surface (y = h); the flow is along x, down the slope ``theta``.

Closure used (eqs 25-29): the shear stress is Coulomb friction on the granular pressure plus a
collisional part, tau = k p + rho_p R^2 K2 gammadot^2, the normal effective stress is
sigma' = p + rho_p R^2 K1 gammadot^2, with K2 - k K1 = B (rho_p/rho)^2 / N_Co^3 (29),
K1 = C (rho_p/rho)^2 / N_Co^3 (after 31), and a constant dissipation per unit volume
tau gammadot = Pi(theta) (26). Matching (27) and (28) fixes B = 1/A^2.

Derived here (not copied from the printed equations, which carry slips):
    V = A sqrt(g R cos(theta) (tan(theta) - k rho'/rho))          velocity scale
    u(y) = -V ln(1 - y/h)                                          (30)
    q = V h                                                        (31)
    p(y) = g (h - y) cos(theta) (rho' - A^2 C (rho tan(theta) - k rho'))   (32)
    tan(theta1) = k rho'/rho,  tan(theta2) = (rho'/rho)(1/(A^2 C) + k)     (33)
The printed (30) puts the square root around ``Rg cos(theta) tan(theta) - k rho'/rho``, which
is dimensionally inconsistent; (31) shows the intended grouping.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def _a(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=float)


# --- densities -------------------------------------------------------------------------------


def mixture_density(phi: ArrayLike, rho_p: ArrayLike, rho_f: ArrayLike) -> FloatArray:
    """Mean density rho = phi rho_p + (1 - phi) rho_f [kg/m^3] (after eq 10, eq 23)."""
    phi = _a(phi)
    return phi * _a(rho_p) + (1.0 - phi) * _a(rho_f)


def buoyant_density(phi: ArrayLike, rho_p: ArrayLike, rho_f: ArrayLike) -> FloatArray:
    """Buoyant density rho' = rho - rho_f = phi (rho_p - rho_f) [kg/m^3] (after eq 25)."""
    return _a(phi) * (_a(rho_p) - _a(rho_f))


# --- stresses in the uniform channel ---------------------------------------------------------


def shear_stress(y: ArrayLike, h: ArrayLike, rho: ArrayLike, g: ArrayLike, theta: ArrayLike):
    """Bulk shear stress tau = rho g sin(theta) (h - y) [Pa] (eq 23)."""
    return _a(rho) * _a(g) * np.sin(theta) * (_a(h) - _a(y))


def normal_stress(y: ArrayLike, h: ArrayLike, rho: ArrayLike, g: ArrayLike, theta: ArrayLike):
    """Magnitude of the total bulk normal stress |sigma_n| = rho g cos(theta) (h - y) [Pa] (24)."""
    return _a(rho) * _a(g) * np.cos(theta) * (_a(h) - _a(y))


def effective_normal_stress(
    y: ArrayLike, h: ArrayLike, rho_b: ArrayLike, g: ArrayLike, theta: ArrayLike
) -> FloatArray:
    """Effective (total minus fluid) normal stress sigma' = rho' g cos(theta) (h - y) [Pa] (25)."""
    return _a(rho_b) * _a(g) * np.cos(theta) * (_a(h) - _a(y))


def overburden(y: ArrayLike, h: ArrayLike, rho: ArrayLike, g: ArrayLike) -> FloatArray:
    """Typical stress Sigma = rho g (h - y) [Pa] used in the local Coulomb number (after 25)."""
    return _a(rho) * _a(g) * (_a(h) - _a(y))


# --- dimensionless numbers -------------------------------------------------------------------


def coulomb_number(rho_p: ArrayLike, R: ArrayLike, shear_rate: ArrayLike, sigma: ArrayLike):
    """Coulomb number N_Co = rho_p R^2 Gamma^2 / Sigma [-] (eq 2)."""
    return _a(rho_p) * _a(R) ** 2 * _a(shear_rate) ** 2 / _a(sigma)


def local_coulomb_number(y: ArrayLike, h: ArrayLike, rho_p: ArrayLike, rho: ArrayLike, R):
    """Local Coulomb number with Gamma = sqrt(g/R), Sigma = rho g (h - y) (after eq 25).

    N_Co(y) = rho_p R / (rho (h - y)) [-]; independent of g. Infinite at the free surface.
    """
    with np.errstate(divide="ignore"):
        return _a(rho_p) * _a(R) / (_a(rho) * (_a(h) - _a(y)))


def mean_gap_ratio(phi: ArrayLike, phi_max: ArrayLike) -> FloatArray:
    """Mean surface-to-surface gap over radius, delta/R = 2((phi_m/phi)^(1/3) - 1) [-].

    Estimate for a uniform random arrangement whose centre spacing is D (phi_m/phi)^(1/3).
    """
    return 2.0 * ((_a(phi_max) / _a(phi)) ** (1.0 / 3.0) - 1.0)


def bagnold_number(rho_p: ArrayLike, R: ArrayLike, shear_rate: ArrayLike, mu: ArrayLike, gap):
    """Bagnold number N_Ba = (rho_p R^2 Gamma / mu) (delta/R) / ln(R/delta) [-] (eq 1).

    The paper prints ln(delta/R); for close particles (delta < R) that logarithm is negative, so
    the magnitude ln(R/delta) is used. ``gap`` is delta/R (see :func:`mean_gap_ratio`).
    """
    gap = _a(gap)
    return _a(rho_p) * _a(R) ** 2 * _a(shear_rate) / _a(mu) * gap / np.log(1.0 / gap)


def particle_reynolds_number(rho_p: ArrayLike, R: ArrayLike, shear_rate: ArrayLike, mu):
    """Generalized Reynolds number N_Re = rho_p R^2 Gamma / mu [-] (after eq 4)."""
    return _a(rho_p) * _a(R) ** 2 * _a(shear_rate) / _a(mu)


def stress_reynolds_number(sigma: ArrayLike, mu: ArrayLike, shear_rate: ArrayLike):
    """Generalized Reynolds number N_Re = Sigma / (mu Gamma) [-] (after eq 4)."""
    return _a(sigma) / (_a(mu) * _a(shear_rate))


# --- closure coefficients --------------------------------------------------------------------


def collisional_constant_B(A: ArrayLike) -> FloatArray:
    """B = 1/A^2 [-]: the constant of (29) that makes (27) and (28) agree."""
    return 1.0 / _a(A) ** 2


def k_difference(n_co: ArrayLike, A: ArrayLike, rho_p: ArrayLike, rho: ArrayLike):
    """K2 - k K1 = B (rho_p/rho)^2 / N_Co^3 [-] (eq 29)."""
    return collisional_constant_B(A) * (_a(rho_p) / _a(rho)) ** 2 / _a(n_co) ** 3


def k1(n_co: ArrayLike, C: ArrayLike, rho_p: ArrayLike, rho: ArrayLike) -> FloatArray:
    """K1 = C (rho_p/rho)^2 / N_Co^3 [-] (after eq 31)."""
    return _a(C) * (_a(rho_p) / _a(rho)) ** 2 / _a(n_co) ** 3


def k2(n_co: ArrayLike, A: ArrayLike, C: ArrayLike, k: ArrayLike, rho_p, rho) -> FloatArray:
    """K2 = k K1 + (K2 - k K1) = (B + k C) (rho_p/rho)^2 / N_Co^3 [-] (eq 29 and after 31)."""
    return _a(k) * k1(n_co, C, rho_p, rho) + k_difference(n_co, A, rho_p, rho)


# --- steady uniform flow ---------------------------------------------------------------------


def driving_excess(theta: ArrayLike, k: ArrayLike, rho_b_over_rho: ArrayLike) -> FloatArray:
    """tan(theta) - k rho'/rho [-]: positive inside the flowing range (above theta1)."""
    return np.tan(theta) - _a(k) * _a(rho_b_over_rho)


def velocity_scale(A, R, g, theta, k, rho_b_over_rho) -> FloatArray:
    """V = A sqrt(g R cos(theta) (tan(theta) - k rho'/rho)) [m/s].

    The mean velocity of the flow (31) and the prefactor of the log profile (30); equals
    j(theta) = Pi / (rho g sin(theta)) of the appendix (A20). NaN below theta1.
    """
    x = _a(g) * _a(R) * np.cos(theta) * driving_excess(theta, k, rho_b_over_rho)
    with np.errstate(invalid="ignore"):
        return _a(A) * np.sqrt(x)


def A_for_mean_velocity(u, R, g, theta, k, rho_b_over_rho) -> FloatArray:
    """The dissipation constant A that gives the mean velocity ``u`` [m/s]: u / V(A = 1),
    eq (31) read backwards (the mean velocity of the uniform flow is V, at any depth).
    NaN at or below theta1."""
    return _a(u) / velocity_scale(1.0, R, g, theta, k, rho_b_over_rho)


def A_at_splashing(C, theta, k, rho_b_over_rho) -> FloatArray:
    """The largest A for which ``theta`` is still at or below theta2 (eq 33):
    A^2 C = 1/(tan(theta) rho/rho' - k); NaN where no A > 0 is small enough (tan(theta) rho/rho'
    at or below k: the slope is below theta1, any A keeps it under theta2)."""
    excess = np.tan(theta) / _a(rho_b_over_rho) - _a(k)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(
            excess > 0, np.sqrt(1.0 / (np.where(excess > 0, excess, 1.0) * _a(C))), np.nan
        )


def dissipation(A, rho, g, theta, R, k, rho_b_over_rho) -> FloatArray:
    """Energy dissipation per unit volume Pi(theta) = A rho g sin(theta) sqrt(...) [W/m^3] (29)."""
    return _a(rho) * _a(g) * np.sin(theta) * velocity_scale(A, R, g, theta, k, rho_b_over_rho)


def shear_rate_from_dissipation(y, h, Pi, rho, g, theta) -> FloatArray:
    """gammadot = Pi / tau = Pi / (rho g sin(theta) (h - y)) [1/s] (eq 27)."""
    with np.errstate(divide="ignore"):
        return _a(Pi) / shear_stress(y, h, rho, g, theta)


def shear_rate_from_momentum(y, h, rho_p, rho, rho_b, R, g, theta, A, k) -> FloatArray:
    """gammadot = sqrt((tau - k |sigma'|) / (rho_p R^2 (K2 - k K1))) [1/s] (eq 28)."""
    tau = shear_stress(y, h, rho, g, theta)
    sig = effective_normal_stress(y, h, rho_b, g, theta)
    n_co = local_coulomb_number(y, h, rho_p, rho, R)
    denom = _a(rho_p) * _a(R) ** 2 * k_difference(n_co, A, rho_p, rho)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt((tau - _a(k) * sig) / denom)


def velocity(y: ArrayLike, h: ArrayLike, V: ArrayLike) -> FloatArray:
    """Velocity profile u(y) = -V ln(1 - y/h) [m/s] (eq 30, regrouped as in 31)."""
    with np.errstate(divide="ignore"):
        return -_a(V) * np.log1p(-_a(y) / _a(h))


def velocity_antiderivative(y: ArrayLike, h: ArrayLike, V: ArrayLike) -> FloatArray:
    """F(y) = int_0^y u dy' = V h ((1 - s) ln(1 - s) + s), s = y/h [m^2/s]; F(h) = V h."""
    s = np.minimum(_a(y) / _a(h), 1.0)
    r = 1.0 - s
    with np.errstate(divide="ignore", invalid="ignore"):
        r_ln_r = np.where(r > 0.0, r * np.log(np.where(r > 0.0, r, 1.0)), 0.0)  # 0 ln 0 = 0
    return _a(V) * _a(h) * (r_ln_r + s)


def cell_mean_velocity(y_low: ArrayLike, y_high: ArrayLike, h: ArrayLike, V: ArrayLike):
    """Mean of (30) over [y_low, y_high] [m/s]: what a finite-volume cell value approximates."""
    y_low, y_high = _a(y_low), _a(y_high)
    return (velocity_antiderivative(y_high, h, V) - velocity_antiderivative(y_low, h, V)) / (
        y_high - y_low
    )


def discharge(h: ArrayLike, V: ArrayLike) -> FloatArray:
    """Volume discharge per unit width q = int_0^h u dy = V h [m^2/s] (eq 31)."""
    return _a(V) * _a(h)


def granular_pressure(y, h, g, theta, rho, rho_b, A, C, k) -> FloatArray:
    """p = g (h-y) cos(theta) (rho' - A^2 C (rho tan(theta) - k rho')) (32) [Pa]."""
    return (
        _a(g)
        * (_a(h) - _a(y))
        * np.cos(theta)
        * (_a(rho_b) - _a(A) ** 2 * _a(C) * (_a(rho) * np.tan(theta) - _a(k) * _a(rho_b)))
    )


def critical_tangents(rho_b_over_rho, A, C, k) -> tuple[FloatArray, FloatArray]:
    """(tan(theta1), tan(theta2)) of eq 33: tan(theta1) = k rho'/rho,
    tan(theta2) = (rho'/rho) (1/(A^2 C) + k).

    The paper writes tan(theta1) = (rho'/rho) tan(phi); with a friction coefficient k other than
    tan(phi) the yield condition tau = k sigma' gives k rho'/rho, which is used here.
    """
    r = _a(rho_b_over_rho)
    return _a(k) * r, r * (1.0 / (_a(A) ** 2 * _a(C)) + _a(k))


SLIDING = "immature sliding flow"
FRICTIONAL_COLLISIONAL = "frictional-collisional"
SPLASHING = "splashing flow"


def classify_regime(theta: ArrayLike, tan_theta1: ArrayLike, tan_theta2: ArrayLike):
    """Regime name for each slope: sliding (theta <= theta1), steady, or splashing (> theta2)."""
    t = np.tan(_a(theta))
    out = np.where(
        t <= tan_theta1, SLIDING, np.where(t > tan_theta2, SPLASHING, FRICTIONAL_COLLISIONAL)
    )
    return out
