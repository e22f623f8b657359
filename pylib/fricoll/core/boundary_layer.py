"""Collisional boundary layer at the free surface (appendix of Ancey & Evesque 2000).

Near the free surface the normal stress vanishes, the local Coulomb number grows without bound
and the flow becomes collisional. The appendix superposes a dilute collisional layer of thickness
delta on the frictional-collisional core, described by the kinetic part of the theory of Lun et
al. (1984), to leading order in delta/h.

Derivations that differ from the printed appendix (checked by the tests):
  * The layer shear rate (A9) with f1 = phi and the dilute f2 = sqrt(pi)/(14 - 6e) is
    gammadot = (14 - 6e)/sqrt(pi) tan(theta) phi sqrt(T)/D, so the velocity gain across the layer
    (A18) and the layer discharge (A19) carry a factor phi_bar that the printed equations drop.
  * Integrating the log profile over the core gives
    q_FC = rho_p phi_bar V h (1 - delta/h + (delta/h) ln(delta/h)); the printed (A22) drops
    the -delta/h term.
Discharges in this module are mass fluxes per unit width [kg/(m s)].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize

from fricoll.base.errors import BoundaryLayerError
from fricoll.core.flow import channel_flow
from fricoll.core.scene import Scene
from fricoll.core.theory import FloatArray

SQRT_PI = math.sqrt(math.pi)


def radial_distribution(
    phi: ArrayLike, name: str = "carnahan-starling", phi_max: float = 0.635
) -> FloatArray:
    """Radial distribution function at contact g0(phi) [-].

    ``carnahan-starling``: g0 = (1 - phi/2)/(1 - phi)^3, exact for hard-sphere gases at low phi,
    finite at phi_max. ``lun-savage``: g0 = (1 - phi/phi_max)^(-2.5 phi_max), diverging at
    random close packing (Lun & Savage 1986).
    """
    phi = np.asarray(phi, dtype=float)
    if name == "carnahan-starling":
        return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3
    if name == "lun-savage":
        return (1.0 - phi / phi_max) ** (-2.5 * phi_max)
    raise ValueError(f"radial_distribution = {name!r}: use 'carnahan-starling' or 'lun-savage'")


def f1(phi: ArrayLike) -> FloatArray:
    """Kinetic pressure function, p = rho_p f1 T: f1 = phi (A3)."""
    return np.asarray(phi, dtype=float)


def f2(phi: ArrayLike, e: float, g0: ArrayLike) -> FloatArray:
    """Shear viscosity function, mu = rho_p D f2 sqrt(T) (A4)."""
    phi = np.asarray(phi, dtype=float)
    return SQRT_PI / (14.0 - 6.0 * e) * (1.0 / np.asarray(g0) + 0.25 * phi * (1 + e) * (3 * e - 1))


def f3(phi: ArrayLike, e: float, g0: ArrayLike) -> FloatArray:
    """Conductivity function of the energy flux Q (A5)."""
    phi = np.asarray(phi, dtype=float)
    return (
        2.0
        * SQRT_PI
        / ((19.0 - 15.0 * e) * (1.0 + e))
        * (1.0 / np.asarray(g0) + 0.75 * phi * (1 + e) ** 2 * (2 * e + 0.5))
    )


def f5(phi: ArrayLike, e: float, g0: ArrayLike) -> FloatArray:
    """Collisional dissipation function, eps = rho_p f5 T^(3/2)/D (A7).

    f4 (A6) is set to zero, as in the paper.
    """
    phi = np.asarray(phi, dtype=float)
    return 4.0 * (1.0 - e**2) / SQRT_PI * np.asarray(g0) * phi**2


@dataclass(frozen=True)
class LayerParameters:
    """What the layer equations need, taken from a scene."""

    D: float  #: particle diameter [m]
    phi: float  #: bulk solid fraction phi_bar [-]
    rho_p: float  #: particle density [kg/m^3]
    g: float  #: gravity [m/s^2]
    theta: float  #: slope [rad]
    V: float  #: j(theta) = Pi/(rho g sin theta) = velocity scale of the core [m/s]
    e: float  #: restitution in the layer (A4, A18)
    e_w: float  #: restitution of the energy balance (A11)
    g0: float  #: radial distribution at phi_bar [-]

    @classmethod
    def from_scene(cls, scene: Scene) -> LayerParameters:
        m, bl = scene.material, scene.boundary_layer
        flow = channel_flow(scene)
        return cls(
            D=m.particle_diameter,
            phi=m.solid_fraction,
            rho_p=m.particle_density,
            g=scene.channel.gravity,
            theta=scene.channel.theta,
            V=flow.velocity_scale,
            e=bl.restitution,
            e_w=bl.wall_restitution,
            g0=float(
                radial_distribution(
                    m.solid_fraction, bl.radial_distribution, m.random_close_packing
                )
            ),
        )

    @property
    def f5_wall(self) -> float:
        return float(f5(self.phi, self.e_w, self.g0))

    def surface_temperature(self, delta: float) -> float:
        """T0 (A11) with gammadot_FC = V/delta (A20) [m^2/s^2]."""
        shear_rate = self.V / delta
        return (
            self.D / self.f5_wall * self.phi * math.sin(self.theta) * self.g * delta * shear_rate
        ) ** (2.0 / 3.0)

    @property
    def thickness(self) -> float:
        """delta (A23) [m]: independent of the discharge; NaN where f5 of the wall vanishes
        (a solid fraction so small that no collisional layer is defined)."""
        if not self.f5_wall > 0:
            return math.nan
        return (
            (self.D * self.V) ** (2 / 3)
            * (self.phi * math.sin(self.theta) / self.f5_wall) ** (2 / 3)
            / (self.g ** (1 / 3) * math.cos(self.theta))
        )

    def velocity_gain(self, T0: float, delta: float) -> float:
        """u(inf) - u_FC across the layer, from (A9) with f1 = phi [m/s] (corrected A18)."""
        return (
            (14.0 - 6.0 * self.e)
            / SQRT_PI
            * math.tan(self.theta)
            * self.phi
            * math.sqrt(T0)
            * delta
            / self.D
        )

    def core_mass_flux(self, y0: float, h: float) -> float:
        """q_FC = rho_p phi V h (1 - d/h + (d/h) ln(d/h)), d = h - y0 [kg/(m s)] (corrected A22)."""
        r = (h - y0) / h
        return self.rho_p * self.phi * self.V * h * (1.0 - r + r * math.log(r))

    def layer_mass_flux(self, T0: float, delta: float, u_fc: float) -> float:
        """q_c = rho_p phi delta (u_FC + gain/2) [kg/(m s)] (corrected A19)."""
        return self.rho_p * self.phi * delta * (u_fc + 0.5 * self.velocity_gain(T0, delta))

    def residuals(self, T0: float, y0: float, delta: float, h: float, q: float) -> np.ndarray:
        """The four equations (A11, A17, h = y0 + delta, mass balance), scaled to O(1)."""
        u_fc = self.V * math.log(h / delta)  # (A21)
        scale_t = self.g * math.cos(self.theta) * self.thickness
        return np.array(
            [
                (T0 - self.surface_temperature(delta)) / scale_t,
                (delta - T0 / (self.g * math.cos(self.theta))) / self.thickness,
                (h - y0 - delta) / h,
                (q - self.core_mass_flux(y0, h) - self.layer_mass_flux(T0, delta, u_fc)) / q,
            ]
        )


@dataclass(frozen=True)
class LayerSolution:
    """Boundary layer and core for one flow."""

    T0_m2_s2: float  #: granular temperature at the interface (A11)
    delta_m: float  #: layer thickness (A17/A23)
    y0_m: float  #: interface height above the bed
    h_m: float  #: total depth y0 + delta
    u_interface_m_s: float  #: u_FC(y0) (A21)
    velocity_gain_m_s: float  #: u(inf) - u_FC (corrected A18)
    core_mass_flux_kg_m_s: float  #: (A22, corrected)
    layer_mass_flux_kg_m_s: float  #: (A19, corrected)

    @property
    def mass_flux_kg_m_s(self) -> float:
        return self.core_mass_flux_kg_m_s + self.layer_mass_flux_kg_m_s


def _solution(p: LayerParameters, T0: float, y0: float, delta: float, h: float) -> LayerSolution:
    u_fc = p.V * math.log(h / delta)
    return LayerSolution(
        T0,
        delta,
        y0,
        h,
        u_fc,
        p.velocity_gain(T0, delta),
        p.core_mass_flux(y0, h),
        p.layer_mass_flux(T0, delta, u_fc),
    )


def minimum_mass_flux(p: LayerParameters) -> float:
    """Mass flux of a flow that is all layer (y0 -> 0): below it no root exists [kg/(m s)]."""
    delta = p.thickness
    T0 = p.g * math.cos(p.theta) * delta
    return p.layer_mass_flux(T0, delta, 0.0)


def for_depth(p: LayerParameters, h: float) -> LayerSolution:
    """Layer and core for a given total depth h [m]."""
    delta = p.thickness
    if not h > delta:
        raise BoundaryLayerError(
            f"depth h = {h:g} m is not larger than the collisional layer delta = {delta:.4g} m: "
            "no frictional-collisional core"
        )
    return _solution(p, p.g * math.cos(p.theta) * delta, h - delta, delta, h)


def solve_for_discharge(p: LayerParameters, q: float) -> LayerSolution:
    """Solve the four coupled equations for (T0, y0, delta, h) at mass flux ``q`` [kg/(m s)].

    (A11) with gammadot_FC = V/delta (A20) and (A17) fix T0 and delta whatever q (A23), so with
    y0 = h - delta the mass balance is left in h alone. Its flux rises strictly from q_min at
    h = delta, so the root is bracketed and found by scipy's ``brentq``; the four residuals are
    checked at the end. (A 4-unknown hybrid-Powell iteration wandered to y0 > h, where the core
    flux (A22) is undefined, or stalled, for some valid discharges.) Raises
    :class:`BoundaryLayerError` when there is no root.
    """
    if not (math.isfinite(q) and q > 0):
        raise BoundaryLayerError(f"discharge q = {q!r} kg/(m s): must be positive")
    q_min = minimum_mass_flux(p)
    if q <= q_min:
        raise BoundaryLayerError(
            f"discharge q = {q:.6g} kg/(m s) has no root: it is at or below q_min = {q_min:.6g} "
            f"kg/(m s), the flux of a flow that is all collisional layer (delta = "
            f"{p.thickness:.4g} m); a frictional-collisional core needs more"
        )
    d = p.thickness
    T0 = p.g * math.cos(p.theta) * d

    def excess(h: float) -> float:
        u_fc = p.V * math.log(h / d)  # (A21)
        return p.core_mass_flux(h - d, h) + p.layer_mass_flux(T0, d, u_fc) - q

    h_hi = max(q / (p.rho_p * p.phi * p.V), 2.0 * d)
    for _ in range(2000):
        if excess(h_hi) >= 0:
            break
        h_hi *= 2.0
    h = optimize.brentq(excess, d, h_hi, xtol=1e-15 * d, rtol=1e-15, maxiter=500)
    y0 = h - d
    res = p.residuals(T0, y0, d, h, q)
    if not np.all(np.abs(res) <= 1e-9):
        raise BoundaryLayerError(
            f"boundary-layer equations did not converge for q = {q:.6g} kg/(m s): residuals {res}"
        )
    return _solution(p, T0, y0, d, h)


@dataclass(frozen=True)
class CompositeProfile:
    """Frictional-collisional core (y <= y0) joined to the collisional layer (y > y0)."""

    y_m: FloatArray
    u_m_s: FloatArray
    solid_fraction: FloatArray
    in_layer: np.ndarray  #: bool


def composite_profile(
    p: LayerParameters, sol: LayerSolution, n: int = 200, layer_extent: float = 6.0
) -> CompositeProfile:
    """Velocity and solid fraction from the bed to y0 + layer_extent * delta."""
    y_core = np.linspace(0.0, sol.y0_m, n, endpoint=False)
    y_layer = sol.y0_m + np.linspace(0.0, layer_extent * sol.delta_m, n)
    u_core = -p.V * np.log1p(-y_core / sol.h_m)
    s = (y_layer - sol.y0_m) / sol.delta_m
    u_layer = sol.u_interface_m_s + sol.velocity_gain_m_s * (1.0 - np.exp(-s))
    y = np.concatenate([y_core, y_layer])
    return CompositeProfile(
        y_m=y,
        u_m_s=np.concatenate([u_core, u_layer]),
        solid_fraction=np.concatenate([np.full(n, p.phi), p.phi * np.exp(-s)]),
        in_layer=np.concatenate([np.zeros(n, bool), np.ones(n, bool)]),
    )
