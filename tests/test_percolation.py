"""The air's Darcy flux out of a dry packing (fricoll.core.percolation), against Carman's form
of the Kozeny-Carman law written from the packing's specific surface."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fricoll.core.percolation import kozeny_carman_permeability, percolation_velocity


def carman(d: float, phi: float) -> float:
    """k = eps^3 / (K S^2 (1 - eps)^2), S = 6/d the grains' surface per their volume, Kozeny's
    constant K = 5 (Carman 1937)."""
    eps, s = 1.0 - phi, 6.0 / d
    return eps**3 / (5.0 * s**2 * (1.0 - eps) ** 2)


@given(
    d=st.floats(1e-5, 1e-1),
    phi=st.floats(0.05, 0.74),
    scale=st.floats(0.1, 10.0),
)
def test_permeability_is_carmans_and_grows_as_the_grains_squared(
    d: float, phi: float, scale: float
) -> None:
    k = kozeny_carman_permeability(d, phi)
    assert k == pytest.approx(carman(d, phi), rel=1e-12)
    assert kozeny_carman_permeability(scale * d, phi) == pytest.approx(scale**2 * k, rel=1e-12)


@given(phi=st.floats(0.05, 0.73), dphi=st.floats(0.005, 0.01))
def test_a_denser_packing_lets_the_air_out_more_slowly(phi: float, dphi: float) -> None:
    w = [percolation_velocity(1e-3, p, 2500.0, 1.2, 1.8e-5, 9.81) for p in (phi, phi + dphi)]
    assert w[1] < w[0]


def test_darcy_flux_of_the_buoyant_weight() -> None:
    """w = k phi (rho_p - rho_f) g / mu_f: the glass beads of Lajeunesse et al. in air."""
    d, phi, rho_p, rho_f, mu, g = 1.15e-3, 0.6, 2500.0, 1.2, 1.8e-5, 9.81
    w = percolation_velocity(d, phi, rho_p, rho_f, mu, g)
    assert w == pytest.approx(carman(d, phi) * phi * (rho_p - rho_f) * g / mu, rel=1e-12)
    assert 0.5 < w < 2.0  # m/s: of the order of the collapse's own speed sqrt(g H0)/2
    # water instead of air: 55 times as viscous, the buoyant weight a little smaller
    w_water = percolation_velocity(d, phi, rho_p, 1000.0, 1.0e-3, g)
    assert w_water == pytest.approx(w * (1.8e-5 / 1.0e-3) * (1500.0 / 2498.8), rel=1e-12)
