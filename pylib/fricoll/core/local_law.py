"""The local granular stress law of the OpenFOAM source, in Python.

A mirror of ``foamcase/granularStress/granularStressLaw.H`` (same regularisation and cap), used
to evaluate the bed shear stress of a solved profile and by the in-process direct solver.

frictional-collisional: tau = k sigma' gd/sqrt(gd^2 + gd_r^2) + B Sigma^3 gd^2/(rho^2 R g^3),
Sigma = rho sigma'/(rho' cos(theta)), B = 1/A^2. In the uniform channel, with
tau = rho g sin(theta)(h - y) and sigma' = rho' g cos(theta)(h - y), solving for gd gives
gd = V/(h - y), the log profile (30): since tau - k sigma' = rho g cos(theta)(tan(theta) -
k rho'/rho)(h - y) and B Sigma^3/(rho^2 R g^3) = B rho (h - y)^3/R,
gd^2 = g R cos(theta)(tan(theta) - k rho'/rho)/(B (h - y)^2) = V^2/(h - y)^2 with B = 1/A^2.

mu(I): tau = P (mu_s gd/sqrt(gd^2 + gd_r^2) + (mu_2 - mu_s) gd/(gd_0 + gd)),
gd_0 = I_0 sqrt(P/rho_p)/d, P = sigma'.

newtonian: tau = eta gd; bingham: tau = tau_y gd/sqrt(gd^2 + gd_r^2) + eta gd (the yield
stress regularised as the Coulomb part). For both the fluid viscosity is left out (nu_fluid = 0,
and 0 in the case's transportProperties): the closure's eta is the whole viscous stress.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core.numerics import shear_rate_floor, viscosity_cap
from fricoll.core.reference import Reference, reference
from fricoll.core.scene import VISCOUS_CLOSURES, Scene
from fricoll.core.theory import FloatArray


@dataclass(frozen=True)
class LocalLaw:
    """Constants of the local law for one scene (SI units)."""

    mu_i: bool
    rho: float
    rho_b: float
    rho_p: float
    d: float
    g: float
    cos_theta: float
    sin_theta: float
    h: float
    k: float
    B: float
    mu_s: float
    mu_2: float
    I_0: float
    gd_reg: float  #: shear-rate floor [1/s]
    nu_max: float  #: kinematic viscosity cap [m^2/s]
    nu_fluid: float  #: mu/rho [m^2/s] (0 for newtonian, bingham)
    viscous: bool = False  #: newtonian or bingham
    eta_k: float = 0.0  #: eta/rho [m^2/s] (newtonian, bingham)
    tau_y_k: float = 0.0  #: tau_y/rho [m^2/s^2] (bingham)

    @classmethod
    def from_scene(cls, scene: Scene, ref: Reference | None = None) -> LocalLaw:
        m, c, mod = scene.material, scene.channel, scene.model
        ref = ref or reference(scene)
        viscous = mod.closure in VISCOUS_CLOSURES
        return cls(
            mu_i=mod.closure == "mu-i",
            rho=m.mixture_density,
            rho_b=m.buoyant_density,
            rho_p=m.particle_density,
            d=m.particle_diameter,
            g=c.gravity,
            cos_theta=math.cos(c.theta),
            sin_theta=math.sin(c.theta),
            h=c.depth,
            k=scene.friction_coefficient,
            B=1.0 / mod.A**2,
            mu_s=mod.mu_s,
            mu_2=mod.mu_2,
            I_0=mod.I_0,
            gd_reg=shear_rate_floor(scene, ref),
            nu_max=viscosity_cap(scene, ref),
            nu_fluid=0.0 if viscous else m.fluid_viscosity / m.mixture_density,
            viscous=viscous,
            eta_k=(mod.viscosity or 0.0) / m.mixture_density if viscous else 0.0,
            tau_y_k=(mod.yield_stress or 0.0) / m.mixture_density
            if mod.closure == "bingham"
            else 0.0,
        )

    def sigma_eff(self, y: ArrayLike) -> FloatArray:
        """sigma' = rho' g cos(theta) (h - y) [Pa]."""
        return self.rho_b * self.g * self.cos_theta * np.maximum(self.h - np.asarray(y), 0.0)

    def driving_stress(self, y: ArrayLike) -> FloatArray:
        """tau = rho g sin(theta) (h - y) (23) [Pa]."""
        return self.rho * self.g * self.sin_theta * np.maximum(self.h - np.asarray(y), 0.0)

    def viscosities(self, gd: ArrayLike, sig: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(secant, tangent) granular kinematic viscosities [m^2/s], capped as in the C++."""
        g_ = np.abs(np.asarray(gd, dtype=float))
        s_ = np.asarray(sig, dtype=float)
        return self._viscosities(g_, s_)

    def _viscosities(self, gd: FloatArray, sig: FloatArray) -> tuple[FloatArray, FloatArray]:
        r2 = gd**2 + self.gd_reg**2
        r = np.sqrt(r2)
        if self.viscous:
            nu_s = self.tau_y_k / r + self.eta_k
            nu_t = self.tau_y_k * self.gd_reg**2 / (r2 * r) + self.eta_k
            capped = nu_s > self.nu_max
            nu_s = np.where(capped, self.nu_max, nu_s)
            nu_t = np.minimum(np.where(capped, self.nu_max, nu_t), self.nu_max)
            return nu_s, nu_t
        if self.mu_i:
            gd0 = self.I_0 * np.sqrt(sig / self.rho_p) / self.d
            dm = (self.mu_2 - self.mu_s) * sig
            s = gd0 + gd
            safe = np.where(s > 0, s, 1.0)
            tau_over = self.mu_s * sig / r + np.where(s > 0, dm / safe, 0.0)
            dtau = self.mu_s * sig * self.gd_reg**2 / (r2 * r) + np.where(
                s > 0, dm * gd0 / safe**2, 0.0
            )
        else:
            sigma = self.rho * sig / (self.rho_b * self.cos_theta)
            b = self.B * sigma**3 / (self.rho**2 * 0.5 * self.d * self.g**3)
            tau_over = self.k * sig / r + b * gd
            dtau = self.k * sig * self.gd_reg**2 / (r2 * r) + 2.0 * b * gd
        nu_s = tau_over / self.rho
        nu_t = dtau / self.rho
        capped = nu_s > self.nu_max
        nu_s = np.where(capped, self.nu_max, nu_s)
        nu_t = np.minimum(np.where(capped, self.nu_max, nu_t), self.nu_max)
        return nu_s, nu_t

    def total_stress(self, gd: ArrayLike, sig: ArrayLike) -> FloatArray:
        """Granular plus fluid shear stress rho (nu_s + nu_fluid) gd [Pa]."""
        nu_s, _ = self.viscosities(gd, sig)
        return self.rho * (nu_s + self.nu_fluid) * np.asarray(gd, dtype=float)
