"""Closed forms for steady flow through an open-channel cross-section (the 2-D exact checks).

Newtonian rectangle, width W, depth h, no slip at the bed (y = 0) and the walls (z = +-W/2),
zero shear at the free surface (y = h), G = rho g sin(theta) [Pa/m], viscosity mu [Pa s]:
mu (u_yy + u_zz) = -G. The plane profile u_0 = G (2 h y - y^2)/(2 mu) vanishes at the bed and
has zero slope at the surface, so it expands in the eigenfunctions sin(lambda_k y),
lambda_k = (2k + 1) pi/(2 h); with -u_0'' = G/mu the coefficients are
b_k = (2/h) int_0^h (G/mu) sin(lambda_k y) dy / lambda_k^2 = 2 G/(mu h lambda_k^3). Each mode
is corrected across the width by 1 - cosh(lambda_k z)/cosh(lambda_k W/2), which brings it to
zero at the walls and keeps it harmonic-plus-source:

    u(y, z) = sum_k b_k sin(lambda_k y) [1 - cosh(lambda_k z)/cosh(lambda_k W/2)],
    Q = sum_k 2 G/(mu h lambda_k^4) [W - (2/lambda_k) tanh(lambda_k W/2)],

and Q/W -> G h^3/(3 mu) as W/h grows (the 1-D plane result).

Bingham arrest (Mosolov & Miasnikov): a section stops flowing when the yield stress reaches
G r, r the inverse Cheeger constant of the section; for the open channel that of the closed
duct obtained by mirroring the section about its free surface (the surface is a plane of
symmetry). For an a x b rectangle r = [(a + b) - sqrt((a + b)^2 - (4 - pi) a b)]/(4 - pi).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core.theory import FloatArray

SERIES_TERMS = 2000  #: terms of the Fourier series (Q's terms fall like k^-4, u's like k^-3)


def _check_positive(name: str, value: float) -> None:
    if not (value > 0 and math.isfinite(value)):
        raise ValueError(f"{name} = {value!r}: must be a finite number > 0")


def _lambdas(h: float, terms: int) -> FloatArray:
    return np.asarray((2.0 * np.arange(terms) + 1.0) * math.pi / (2.0 * h), dtype=np.float64)


def newtonian_discharge(
    width: float, depth: float, G: float = 1.0, viscosity: float = 1.0, terms: int = SERIES_TERMS
) -> float:
    """Q [m^3/s] of the Newtonian rectangle (series above); G [Pa/m], viscosity [Pa s]."""
    for name, v in (("width", width), ("depth", depth), ("G", G), ("viscosity", viscosity)):
        _check_positive(name, v)
    lam = _lambdas(depth, terms)
    terms_k = (
        2.0 * G / (viscosity * depth * lam**4) * (width - 2.0 / lam * np.tanh(0.5 * lam * width))
    )
    # sum the smallest terms first for round-off
    return float(np.sum(terms_k[::-1]))


def newtonian_velocity(
    y: ArrayLike,
    z: ArrayLike,
    width: float,
    depth: float,
    G: float = 1.0,
    viscosity: float = 1.0,
    terms: int = SERIES_TERMS,
) -> FloatArray:
    """u(y, z) [m/s] of the Newtonian rectangle; y up from the bed, z across from the centreline.

    The ratio cosh(lambda z)/cosh(lambda W/2) is evaluated as exp(lambda(|z| - W/2)) times
    (1 + exp(-2 lambda |z|))/(1 + exp(-lambda W)), which cannot overflow.
    """
    for name, v in (("width", width), ("depth", depth), ("G", G), ("viscosity", viscosity)):
        _check_positive(name, v)
    y_, z_ = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(z, dtype=float))
    lam = _lambdas(depth, terms)
    b = 2.0 * G / (viscosity * depth * lam**3)
    ya = y_.reshape(-1, 1)
    za = np.abs(z_.reshape(-1, 1))
    ratio = (
        np.exp(lam * (za - 0.5 * width))
        * (1.0 + np.exp(-2.0 * lam * za))
        / (1.0 + np.exp(-lam * width))
    )
    u = (b * np.sin(lam * ya) * (1.0 - ratio))[:, ::-1].sum(axis=1)
    return u.reshape(y_.shape)


def plane_discharge(depth: float, G: float = 1.0, viscosity: float = 1.0) -> float:
    """q = G h^3/(3 mu) [m^2/s], the Newtonian plane (the wide-channel limit of Q/W)."""
    return G * depth**3 / (3.0 * viscosity)


def rectangle_cheeger_radius(a: float, b: float) -> float:
    """Inverse Cheeger constant r [m] of an a x b rectangle (Cheeger set: corners rounded by r)."""
    _check_positive("a", a)
    _check_positive("b", b)
    s = a + b
    return (s - math.sqrt(s * s - (4.0 - math.pi) * a * b)) / (4.0 - math.pi)


def open_channel_cheeger_radius(width: float, depth: float) -> float:
    """r [m] of the open rectangle W x h: that of the W x 2h duct mirrored about the surface."""
    return rectangle_cheeger_radius(width, 2.0 * depth)


def bingham_critical_yield_stress(width: float, depth: float, G: float) -> float:
    """tau_c = G r [Pa]: the yield stress at which the open rectangle stops flowing."""
    _check_positive("G", G)
    return G * open_channel_cheeger_radius(width, depth)
