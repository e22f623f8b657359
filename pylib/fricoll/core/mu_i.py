"""The mu(I) rheology (Jop, Forterre & Pouliquen 2006) and its steady inclined-plane profile.

tau = mu(I) P, mu(I) = mu_s + (mu_2 - mu_s) / (I_0/I + 1), I = gammadot d / sqrt(P/rho_p),
with P the effective granular pressure. In a steady uniform channel
tau = rho g sin(theta) (h - y) and P = rho' g cos(theta) (h - y), so mu = (rho/rho') tan(theta)
and I are uniform, and integrating gammadot = I sqrt(P/rho_p)/d gives the Bagnold profile
u(y) = (2/3) c (h^(3/2) - (h - y)^(3/2)), c = (I/d) sqrt(rho' g cos(theta)/rho_p),
q = (2/5) c h^(5/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core.scene import Scene
from fricoll.core.theory import FloatArray


def friction(I: ArrayLike, mu_s: float, mu_2: float, I_0: float) -> FloatArray:
    """mu(I) [-]."""
    I = np.asarray(I, dtype=float)
    return mu_s + (mu_2 - mu_s) * I / (I_0 + I)


def inertial_number(mu: ArrayLike, mu_s: float, mu_2: float, I_0: float) -> FloatArray:
    """Inverse of :func:`friction`: I = I_0 (mu - mu_s)/(mu_2 - mu) for mu_s < mu < mu_2."""
    mu = np.asarray(mu, dtype=float)
    return I_0 * (mu - mu_s) / (mu_2 - mu)


@dataclass(frozen=True)
class BagnoldFlow:
    """Steady uniform mu(I) flow of one scene."""

    h: float  #: depth [m]
    d: float  #: particle diameter [m]
    friction: float  #: mu = rho tan(theta)/rho' [-]
    inertial_number: float  #: I [-]
    c: float  #: (I/d) sqrt(rho' g cos(theta)/rho_p) [1/(m^0.5 s)]

    def velocity(self, y: ArrayLike) -> FloatArray:
        """u(y) [m/s]."""
        y = np.asarray(y, dtype=float)
        return 2.0 / 3.0 * self.c * (self.h**1.5 - (self.h - y) ** 1.5)

    def shear_rate(self, y: ArrayLike) -> FloatArray:
        """gammadot(y) = c sqrt(h - y) [1/s]."""
        return self.c * np.sqrt(self.h - np.asarray(y, dtype=float))

    def cell_means(self, faces: ArrayLike) -> FloatArray:
        """Mean of u over each interval between consecutive faces [m/s]."""
        f = np.asarray(faces, dtype=float)
        F = 2.0 / 3.0 * self.c * (self.h**1.5 * f + 0.4 * (self.h - f) ** 2.5)
        return (F[1:] - F[:-1]) / (f[1:] - f[:-1])

    @property
    def surface_velocity(self) -> float:
        return float(self.velocity(self.h))

    @property
    def discharge(self) -> float:
        """q = (2/5) c h^(5/2) [m^2/s]."""
        return 0.4 * self.c * self.h**2.5

    @property
    def mean_velocity(self) -> float:
        return self.discharge / self.h


def bagnold_flow(scene: Scene, depth: float | None = None) -> BagnoldFlow:
    """The mu(I) steady flow of ``scene`` (its [model] mu_s, mu_2, I_0), optionally at ``depth``."""
    m, c, mod = scene.material, scene.channel, scene.model
    h = c.depth if depth is None else depth
    mu = m.mixture_density * math.tan(c.theta) / m.buoyant_density
    if not mod.mu_s < mu < mod.mu_2:
        raise ValueError(
            f"mu = rho tan(theta)/rho' = {mu:.4g} outside (mu_s, mu_2) = "
            f"({mod.mu_s:g}, {mod.mu_2:g}): no steady mu(I) flow"
        )
    I = float(inertial_number(mu, mod.mu_s, mod.mu_2, mod.I_0))
    cc = (
        I
        / m.particle_diameter
        * math.sqrt(m.buoyant_density * c.gravity * math.cos(c.theta) / m.particle_density)
    )
    return BagnoldFlow(h=h, d=m.particle_diameter, friction=mu, inertial_number=I, c=cc)
