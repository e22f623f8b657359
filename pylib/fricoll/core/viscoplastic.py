"""Exact steady films of the verification closures: Newtonian and Bingham, in 1-D.

The momentum balance of the uniform channel fixes the shear stress, tau = G (h - y) with
G = rho g sin(theta) (eq 23), whatever the closure. With tau = eta gammadot (newtonian) the
film has u(y) = (G/eta)(h y - y^2/2) and q = G h^3/(3 eta). With
tau = tau_y + eta gammadot where tau > tau_y and gammadot = 0 elsewhere (bingham) the layer
shears only below the yield surface h_p = h - tau_y/G, where tau = tau_y, and rides as a rigid
plug above it:
u(y) = (G/eta)(h_p y - y^2/2) for y <= h_p, u = U_p = G h_p^2/(2 eta) above, and
q = G h_p^2 (3 h - h_p)/(6 eta). tau_y = 0 gives the Newtonian film.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core.scene import VISCOUS_CLOSURES, Scene
from fricoll.core.theory import FloatArray


@dataclass(frozen=True)
class ViscoplasticFlow:
    """Steady uniform film of a Bingham (or, with tau_y = 0, Newtonian) layer."""

    h: float  #: depth [m]
    G: float  #: downslope weight per volume rho g sin(theta) [Pa/m]
    eta: float  #: viscosity [Pa s]
    tau_y: float  #: yield stress [Pa] (0: newtonian)

    @property
    def plug_height(self) -> float:
        """Yield surface h_p = h - tau_y/G [m] (h for the Newtonian film)."""
        return self.h - self.tau_y / self.G

    @property
    def plug_velocity(self) -> float:
        """U_p = G h_p^2/(2 eta) [m/s], the velocity from h_p to the surface."""
        return self.G * self.plug_height**2 / (2.0 * self.eta)

    def velocity(self, y: ArrayLike) -> FloatArray:
        """u(y) [m/s]."""
        hp = self.plug_height
        y = np.asarray(y, dtype=float)
        sheared = self.G / self.eta * (hp * y - 0.5 * y**2)
        return np.where(y < hp, sheared, self.plug_velocity)

    def shear_rate(self, y: ArrayLike) -> FloatArray:
        """gammadot = (G/eta) max(h_p - y, 0) [1/s]."""
        return self.G / self.eta * np.maximum(self.plug_height - np.asarray(y, dtype=float), 0.0)

    def shear_stress(self, y: ArrayLike) -> FloatArray:
        """tau = G (h - y) (23) [Pa]."""
        return self.G * (self.h - np.asarray(y, dtype=float))

    def cell_means(self, faces: ArrayLike) -> FloatArray:
        """Exact mean of u over each interval between consecutive faces [m/s].

        Below h_p the mean of the parabola over [a, b] is (G/eta)(h_p (a + b)/2 -
        (a^2 + a b + b^2)/6), written without differences of large antiderivatives; a cell
        cut by h_p is the length-weighted sum of its sheared and plug parts.
        """
        f = np.asarray(faces, dtype=float)
        a, b = f[:-1], f[1:]
        hp = self.plug_height
        lo, hi = np.minimum(a, hp), np.minimum(b, hp)  # sheared part [lo, hi]
        sheared = hi - lo
        k = self.G / self.eta
        mean_sheared = k * (0.5 * hp * (lo + hi) - (lo * lo + lo * hi + hi * hi) / 6.0)
        plug = (b - a) - sheared
        return (mean_sheared * sheared + self.plug_velocity * plug) / (b - a)

    @property
    def discharge(self) -> float:
        """q = G h_p^2 (3 h - h_p)/(6 eta) [m^2/s] (G h^3/(3 eta) for newtonian)."""
        hp = self.plug_height
        return self.G * hp**2 * (3.0 * self.h - hp) / (6.0 * self.eta)

    @property
    def mean_velocity(self) -> float:
        return self.discharge / self.h

    @property
    def surface_velocity(self) -> float:
        return float(self.velocity(self.h))

    @property
    def bed_shear_stress(self) -> float:
        """tau(0) = G h [Pa]."""
        return self.G * self.h

    @property
    def bed_shear_rate(self) -> float:
        """gammadot(0) = (G h - tau_y)/eta [1/s]."""
        return self.G * self.plug_height / self.eta


def viscoplastic_flow(scene: Scene) -> ViscoplasticFlow:
    """The exact film of a scene with [model] closure = "newtonian" or "bingham"."""
    mod, m, c = scene.model, scene.material, scene.channel
    if mod.closure not in VISCOUS_CLOSURES or mod.viscosity is None:
        raise ValueError(
            f"[model] closure = {mod.closure!r}: the viscoplastic film needs closure newtonian "
            "or bingham with [model] viscosity"
        )
    G = m.mixture_density * c.gravity * math.sin(c.theta)
    tau_y = (mod.yield_stress or 0.0) if mod.closure == "bingham" else 0.0
    return ViscoplasticFlow(h=c.depth, G=G, eta=mod.viscosity, tau_y=tau_y)
