"""A scene's steady uniform flow: the theory of :mod:`fricoll.core.theory` bound to one scene."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core import theory as th
from fricoll.core.scene import Scene
from fricoll.core.theory import FloatArray


@dataclass(frozen=True)
class Profile:
    """Depth profiles of the steady frictional-collisional flow (SI units)."""

    y_m: FloatArray  #: distance from the bed [m]
    u_m_s: FloatArray  #: velocity (30) [m/s]
    shear_rate_1_s: FloatArray  #: (27) [1/s]
    shear_stress_Pa: FloatArray  #: (23) [Pa]
    effective_normal_stress_Pa: FloatArray  #: sigma' (25) [Pa]
    granular_pressure_Pa: FloatArray  #: (32) [Pa]
    coulomb_number: FloatArray  #: local N_Co [-]

    def columns(self) -> dict[str, FloatArray]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class ChannelFlow:
    """Derived constants of one scene's steady uniform flow (frictional-collisional closure)."""

    theta: float  #: slope [rad]
    h: float  #: depth [m]
    g: float  #: gravity [m/s^2]
    R: float  #: particle radius [m]
    rho_p: float  #: particle density [kg/m^3]
    rho: float  #: mixture density [kg/m^3]
    rho_b: float  #: buoyant density [kg/m^3]
    mu: float  #: fluid viscosity [Pa s]
    k: float  #: friction coefficient [-]
    A: float
    B: float  #: 1/A^2 (29)
    C: float
    theta1_deg: float  #: (33)
    theta2_deg: float  #: (33)
    regime: str
    velocity_scale: float  #: V [m/s]
    dissipation: float  #: Pi (29) [W/m^3]

    @property
    def discharge(self) -> float:
        """q (31) [m^2/s]."""
        return float(th.discharge(self.h, self.velocity_scale))

    @property
    def mean_velocity(self) -> float:
        """q/h = V [m/s]."""
        return self.velocity_scale

    def velocity(self, y: ArrayLike) -> FloatArray:
        """(30) [m/s]."""
        return th.velocity(y, self.h, self.velocity_scale)

    def cell_means(self, faces: ArrayLike) -> FloatArray:
        """Mean of (30) over each interval between consecutive face positions [m/s]."""
        f = np.asarray(faces, dtype=float)
        return th.cell_mean_velocity(f[:-1], f[1:], self.h, self.velocity_scale)

    def shear_rate(self, y: ArrayLike) -> FloatArray:
        """(27) [1/s]."""
        return th.shear_rate_from_dissipation(
            y, self.h, self.dissipation, self.rho, self.g, self.theta
        )

    def shear_stress(self, y: ArrayLike) -> FloatArray:
        """(23) [Pa]."""
        return th.shear_stress(y, self.h, self.rho, self.g, self.theta)

    @property
    def bed_shear_stress(self) -> float:
        """tau(0) (23) [Pa]."""
        return float(self.shear_stress(0.0))

    def profile(self, y: ArrayLike) -> Profile:
        y = np.asarray(y, dtype=float)
        return Profile(
            y_m=y,
            u_m_s=self.velocity(y),
            shear_rate_1_s=self.shear_rate(y),
            shear_stress_Pa=self.shear_stress(y),
            effective_normal_stress_Pa=th.effective_normal_stress(
                y, self.h, self.rho_b, self.g, self.theta
            ),
            granular_pressure_Pa=th.granular_pressure(
                y, self.h, self.g, self.theta, self.rho, self.rho_b, self.A, self.C, self.k
            ),
            coulomb_number=th.local_coulomb_number(y, self.h, self.rho_p, self.rho, self.R),
        )


def channel_flow(scene: Scene) -> ChannelFlow:
    """Bind the frictional-collisional theory to ``scene``."""
    m, c, mod = scene.material, scene.channel, scene.model
    k = scene.friction_coefficient
    rho, rho_b = m.mixture_density, m.buoyant_density
    ratio = rho_b / rho
    theta = c.theta
    V = float(th.velocity_scale(mod.A, m.radius, c.gravity, theta, k, ratio))
    t1r, t2r = th.critical_tangents(ratio, mod.A, mod.C, k)
    t1, t2 = math.degrees(math.atan(float(t1r))), math.degrees(math.atan(float(t2r)))
    return ChannelFlow(
        theta=theta,
        h=c.depth,
        g=c.gravity,
        R=m.radius,
        rho_p=m.particle_density,
        rho=rho,
        rho_b=rho_b,
        mu=m.fluid_viscosity,
        k=k,
        A=mod.A,
        B=float(th.collisional_constant_B(mod.A)),
        C=mod.C,
        theta1_deg=t1,
        theta2_deg=t2,
        regime=str(th.classify_regime(theta, t1r, t2r)),
        velocity_scale=V,
        dissipation=float(th.dissipation(mod.A, rho, c.gravity, theta, m.radius, k, ratio)),
    )


def profile_points(h: float, n: int) -> FloatArray:
    """``n`` depths from the bed to just below the surface, y_i = h i/n (the surface, where (30)
    is singular, is left out) [m]."""
    if n < 2:
        raise ValueError(f"--points = {n}: need at least 2 points")
    return h * np.arange(n) / n
