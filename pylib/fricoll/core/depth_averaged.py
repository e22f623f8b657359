"""The depth-averaged basal resistance implied by the steady uniform flow (docs/model.md §12).

A shallow-flow model (RAMMS, r.avaflow, OpenFOAM's finite-area avalanche module) carries the
depth h and the depth-averaged velocity u = q/h and needs the basal shear stress tau_b(h, u).
In steady uniform flow the force balance (23) at the bed gives tau_b = rho g h sin(theta) and
the closure gives the mean velocity; eliminating the slope between the two gives the law.

frictional-collisional (eq 31, mean velocity V = A sqrt(g R cos(theta)(tan(theta) - k rho'/rho)),
the same at every depth): tan(theta) = k rho'/rho + u^2/(A^2 g R cos(theta)), so

    tau_b(h, u, theta) = k rho' g h cos(theta) + rho h u^2 / (A^2 R).

Voellmy, tau_b = mu rho g h cos(theta) + rho g u^2/xi, holds it exactly with
mu = k rho'/rho = tan(theta1) (eq 33), the same at every depth and slope, and
xi = g A^2 R / h, which must follow the depth: the collisional stress grows with h/R at a given
velocity (V does not depend on h), whereas a constant xi makes u grow as sqrt(h). With xi frozen
at a depth H the steady velocity at depth h is V sqrt(h/H).

mu(I) (the Bagnold profile, u = (2/5) c h^(3/2), I = (5/2) u d / (h^(3/2) sqrt(rho' g cos(theta)
/ rho_p))): tau_b(h, u, theta) = rho' g h cos(theta) mu(I). No Voellmy law holds it at more than
one depth; :func:`tangent_voellmy` gives the local one that matches the value and the velocity
derivative of tau_b at (h, u), and a frozen one is off by H/h in velocity at depth h.

SI units; slopes in radians unless a name says ``deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fricoll.core import mu_i as mi
from fricoll.core import theory as th
from fricoll.core.scene import (
    COULOMB_DECADES,
    GRANULAR_CLOSURES,
    THIN_FLOW_H_OVER_R,
    Scene,
    steady_window,
    viscous_discharge_deficit,
)
from fricoll.core.theory import FloatArray

DEFAULT_ACCURACY = 0.05  #: relative error of the steady mean velocity the ranges are stated for
MAX_SCENE_DEPTH = 1e3  #: [channel] depth's upper bound in a scene [m]
#: relative error on the slope range's ends (brentq's xtol on the slope, in rad)
_SLOPE_XTOL = 1e-12
_SLOPE_SCAN = 4000  #: slopes scanned across the mu(I) window for the ends of the slope range

#: how the reason of a range end set by mu and xi frozen at depth H (not by the theory) starts
FROZEN_XI = "mu and xi frozen at depth_m"


@dataclass(frozen=True)
class BasalLaw:
    """The exact depth-averaged basal shear stress of one scene's closure (SI units)."""

    closure: str  #: frictional-collisional | mu-i
    rho: float  #: mixture density [kg/m^3]
    rho_b: float  #: buoyant density rho' [kg/m^3]
    rho_p: float  #: particle density [kg/m^3]
    g: float  #: gravity [m/s^2]
    R: float  #: particle radius [m]
    k: float  #: friction coefficient [-]
    A: float  #: dissipation constant (29-31) [-]
    mu_s: float  #: mu(I) [-]
    mu_2: float  #: mu(I) [-]
    I_0: float  #: mu(I) [-]
    theta: float  #: the scene's slope [rad]
    window_deg: tuple[float, float]  #: steady slopes (theta1, theta2] or (theta_s, theta_2) [deg]

    @property
    def fc(self) -> bool:
        """True for the frictional-collisional closure, False for mu(I)."""
        return self.closure == "frictional-collisional"

    @property
    def voellmy_friction(self) -> float:
        """mu = k rho'/rho = tan(theta1) [-]: the Voellmy friction of the frictional-collisional
        law (exact at every depth and slope)."""
        return self.k * self.rho_b / self.rho

    def _theta(self, theta: ArrayLike | None) -> FloatArray:
        return np.asarray(self.theta if theta is None else theta, dtype=float)

    def inertial_number(self, h: ArrayLike, u: ArrayLike, theta: ArrayLike | None = None):
        """I = (5/2) u d / (h^(3/2) sqrt(rho' g cos(theta)/rho_p)) [-] of the Bagnold profile."""
        t = self._theta(theta)
        h = np.asarray(h, dtype=float)
        scale = np.sqrt(self.rho_b * self.g * np.cos(t) / self.rho_p)
        return 2.5 * np.asarray(u, dtype=float) * 2.0 * self.R / (h**1.5 * scale)

    def basal_shear_stress(
        self, h: ArrayLike, u: ArrayLike, theta: ArrayLike | None = None
    ) -> FloatArray:
        """tau_b(h, u, theta) [Pa] at depth h [m] and depth-averaged velocity u [m/s]."""
        t = self._theta(theta)
        h, u = np.asarray(h, dtype=float), np.asarray(u, dtype=float)
        normal = self.rho_b * self.g * h * np.cos(t)  # effective normal stress at the bed (25)
        if self.fc:
            return self.k * normal + self.rho * h * u**2 / (self.A**2 * self.R)
        return normal * mi.friction(self.inertial_number(h, u, t), self.mu_s, self.mu_2, self.I_0)

    def steady_velocity(self, h: ArrayLike, theta: ArrayLike | None = None) -> FloatArray:
        """Mean velocity q/h of the steady uniform flow at depth h [m/s] (31; Bagnold for mu(I)).

        NaN outside the steady window."""
        t = self._theta(theta)
        h = np.asarray(h, dtype=float)
        ratio = self.rho_b / self.rho
        if self.fc:
            return th.velocity_scale(self.A, self.R, self.g, t, self.k, ratio) * np.ones_like(h)
        mu = np.tan(t) / ratio
        with np.errstate(invalid="ignore", divide="ignore"):
            I = np.where(
                (mu > self.mu_s) & (mu < self.mu_2),
                mi.inertial_number(mu, self.mu_s, self.mu_2, self.I_0),
                np.nan,
            )
        c = I / (2.0 * self.R) * np.sqrt(self.rho_b * self.g * np.cos(t) / self.rho_p)
        return 0.4 * c * h**1.5

    def tangent_voellmy(
        self, h: ArrayLike, u: ArrayLike, theta: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """(mu, xi [m/s^2]) of the Voellmy law with the same tau_b and d(tau_b)/du at (h, u).

        frictional-collisional: (k rho'/rho, g A^2 R/h) at every u (tau_b is quadratic in u).
        mu(I): mu = (rho'/rho)(mu(I) - I mu'(I)/2), xi = 2 rho u^2/(rho' h cos(theta) I mu'(I));
        xi is NaN at u = 0.
        """
        t = self._theta(theta)
        h, u = np.asarray(h, dtype=float), np.asarray(u, dtype=float)
        if self.fc:
            shape = np.broadcast(h, u, t).shape
            mu = np.full(shape, self.voellmy_friction)
            return mu, np.broadcast_to(self.g * self.A**2 * self.R / h, shape).copy()
        I = self.inertial_number(h, u, t)
        d_mu = (self.mu_2 - self.mu_s) * self.I_0 / (self.I_0 + I) ** 2  # mu'(I)
        ratio = self.rho_b / self.rho
        mu = ratio * (mi.friction(I, self.mu_s, self.mu_2, self.I_0) - 0.5 * I * d_mu)
        with np.errstate(invalid="ignore", divide="ignore"):
            xi = np.where(u > 0, 2.0 * u**2 / (ratio * h * np.cos(t) * I * d_mu), np.nan)
        return mu, xi

    def equilibrium_slope(self, h: ArrayLike, u: ArrayLike) -> FloatArray:
        """The slope [rad] at which (h, u) is the steady uniform flow, from the window's lower
        end (u = 0) upwards; NaN where there is none (frictional-collisional: u too large for
        any slope)."""
        h, u = np.broadcast_arrays(np.asarray(h, dtype=float), np.asarray(u, dtype=float))
        mu = self.voellmy_friction
        if self.fc:
            # A^2 g R (sin(theta) - mu cos(theta)) = u^2 and
            # sin(theta) - mu cos(theta) = sqrt(1 + mu^2) sin(theta - atan(mu))
            s = u**2 / (self.A**2 * self.g * self.R * math.hypot(1.0, mu))
            with np.errstate(invalid="ignore"):
                return np.where(s <= 1.0, math.atan(mu) + np.arcsin(np.minimum(s, 1.0)), np.nan)
        lo = np.full(h.shape, math.radians(self.window_deg[0]))
        hi = np.full(h.shape, math.radians(self.window_deg[1]))
        for _ in range(100):  # bisection on rho tan(theta) - rho' mu(I(theta)), < 0 at lo
            mid = 0.5 * (lo + hi)
            f = self.rho * np.tan(mid) - self.basal_shear_stress(h, u, mid) / (
                self.g * h * np.cos(mid)
            )
            lo, hi = np.where(f < 0, mid, lo), np.where(f < 0, hi, mid)
        return 0.5 * (lo + hi)

    def is_steady(self, theta: ArrayLike) -> NDArray[np.bool_]:
        """True where the slope lies in the steady window (theta1, theta2] or (theta_s, theta_2)."""
        t = np.degrees(np.asarray(theta, dtype=float))
        lo, hi = self.window_deg
        with np.errstate(invalid="ignore"):
            return (t > lo) & ((t <= hi) if self.fc else (t < hi))


def basal_law(scene: Scene) -> BasalLaw:
    """The basal law of ``scene``'s closure; ValueError for the verification closures."""
    closure = scene.model.closure
    if closure not in GRANULAR_CLOSURES:
        raise ValueError(
            f"{scene.source}: [model] closure = {closure!r}: allowed "
            f"{' or '.join(repr(c) for c in GRANULAR_CLOSURES)} (a depth-averaged basal "
            "resistance of grains is derived from a granular closure; the verification "
            "closures newtonian and bingham describe viscous films without grains)"
        )
    m, c, mod = scene.material, scene.channel, scene.model
    k = scene.friction_coefficient
    return BasalLaw(
        closure=closure,
        rho=m.mixture_density,
        rho_b=m.buoyant_density,
        rho_p=m.particle_density,
        g=c.gravity,
        R=m.radius,
        k=k,
        A=mod.A,
        mu_s=mod.mu_s,
        mu_2=mod.mu_2,
        I_0=mod.I_0,
        theta=c.theta,
        window_deg=steady_window(m, mod, k),
    )


def voellmy_stress(mu: ArrayLike, xi: ArrayLike, h, u, rho: float, g: float, theta) -> FloatArray:
    """Voellmy basal shear stress mu rho g h cos(theta) + rho g u^2/xi [Pa]."""
    h, u = np.asarray(h, dtype=float), np.asarray(u, dtype=float)
    return np.asarray(mu) * rho * g * h * np.cos(theta) + rho * g * u**2 / np.asarray(xi)


def voellmy_velocity(mu: ArrayLike, xi: ArrayLike, h: ArrayLike, theta: ArrayLike) -> FloatArray:
    """Steady velocity of a Voellmy law, sqrt(xi h cos(theta)(tan(theta) - mu)) [m/s]; 0 where
    the slope does not exceed the friction (the law holds the flow at rest)."""
    x = np.asarray(xi) * np.asarray(h) * np.cos(theta) * (np.tan(theta) - np.asarray(mu))
    return np.sqrt(np.maximum(x, 0.0))


# --- where the law holds ----------------------------------------------------------------------


@dataclass(frozen=True)
class DepthRange:
    """[low, high] depths [m], each end with the condition that sets it."""

    low: float
    high: float
    low_reason: str
    high_reason: str

    def contains(self, h: float) -> bool:
        return self.low <= h <= self.high

    def describe(self) -> str:
        return (
            f"[{self.low:.6g}, {self.high:.6g}] m (low end: {self.low_reason}; high end: "
            f"{self.high_reason})"
        )


def theory_depth_range(scene: Scene, accuracy: float = DEFAULT_ACCURACY) -> DepthRange:
    """Depths at which the scene's closure itself describes the steady flow [m].

    The tightest of: h/R >= THIN_FLOW_H_OVER_R (thinner flows are collisional, paper section V);
    frictional-collisional also the mid-depth Coulomb number within COULOMB_DECADES of 1 and the
    fluid-viscosity discharge deficit 1.198 delta/h (which eq 31 neglects) at most ``accuracy``;
    at most MAX_SCENE_DEPTH (a scene's largest depth).
    """
    m = scene.material
    lows = [
        (
            THIN_FLOW_H_OVER_R * m.radius,
            f"h/R >= {THIN_FLOW_H_OVER_R:g}: a thinner flow is collisional rather than "
            "frictional-collisional (paper, section V)",
        )
    ]
    highs = [(MAX_SCENE_DEPTH, f"the largest [channel] depth of a scene, {MAX_SCENE_DEPTH:g} m")]
    if scene.model.closure == "frictional-collisional":
        # N_Co(h/2) = rho_p R/(rho h/2) within 10^(+-COULOMB_DECADES)
        base = 2.0 * m.particle_density * m.radius / m.mixture_density
        reason = (
            f"mid-depth Coulomb number N_Co(h/2) = 2 rho_p R/(rho h) within "
            f"10^(+-{COULOMB_DECADES:g}): the closure is meant for N_Co = O(1)"
        )
        lows.append((base / 10.0**COULOMB_DECADES, reason))
        highs.append((base * 10.0**COULOMB_DECADES, reason))
        # the deficit is 1.198 delta/h with delta independent of h
        deficit_depth = viscous_discharge_deficit(scene) * scene.channel.depth
        if deficit_depth > 0:
            lows.append(
                (
                    deficit_depth / accuracy,
                    f"the fluid-viscosity discharge deficit 1.198 delta/h, which eq (31) "
                    f"neglects, at most the accuracy {accuracy:g} (delta = "
                    f"{deficit_depth / 1.198:.3g} m)",
                )
            )
    low, low_reason = max(lows)
    high, high_reason = min(highs)
    return DepthRange(low, high, low_reason, high_reason)


def frozen_depth_range(closure: str, depth: float, accuracy: float) -> DepthRange:
    """Depths at which a Voellmy law fitted at ``depth`` H gives the steady mean velocity within
    ``accuracy``: the velocity is V sqrt(h/H) against V (frictional-collisional), hence
    [H (1 - a)^2, H (1 + a)^2]; V_H sqrt(h/H) against V_H (h/H)^(3/2) (mu(I)), hence
    [H/(1 + a), H/(1 - a)]."""
    why = f"{FROZEN_XI} = {depth:g} m: here the steady velocity is off by the accuracy {accuracy:g}"
    if closure == "frictional-collisional":
        return DepthRange(depth * (1 - accuracy) ** 2, depth * (1 + accuracy) ** 2, why, why)
    return DepthRange(depth / (1 + accuracy), depth / (1 - accuracy), why, why)


def check_accuracy(accuracy: float, name: str = "accuracy") -> None:
    """ValueError unless 0 < accuracy < 1."""
    if not (math.isfinite(accuracy) and 0.0 < accuracy < 1.0):
        raise ValueError(
            f"{name} = {accuracy:g}: allowed (0, 1) (the relative error of the steady mean "
            "velocity a range is stated for, e.g. 0.05 for 5 %)"
        )


def check_depth(scene: Scene, depth: float, accuracy: float, name: str = "depth") -> DepthRange:
    """The theory's depth range; ValueError naming ``name`` if ``depth`` [m] lies outside it."""
    if not (math.isfinite(depth) and depth > 0.0):
        raise ValueError(f"{name} = {depth:g} m: allowed > 0 m (a flow depth)")
    rng = theory_depth_range(scene, accuracy)
    if rng.low > rng.high:
        raise ValueError(
            f"{name} = {depth:g} m: the theory of {scene.source} holds at no depth: "
            f"{rng.describe()}"
        )
    if not rng.contains(depth):
        side, end = ("below", rng.low) if depth < rng.low else ("above", rng.high)
        why = rng.low_reason if depth < rng.low else rng.high_reason
        raise ValueError(
            f"{name} = {depth:g} m: allowed [{rng.low:.6g}, {rng.high:.6g}] m, where the "
            f"{scene.model.closure} closure describes the steady flow of {scene.source} "
            f"({side} {end:.6g} m the theory fails the condition {why})"
        )
    return rng


# --- the Voellmy export -----------------------------------------------------------------------


@dataclass(frozen=True)
class VoellmyExport:
    """Voellmy parameters of one scene at one depth, with the ranges where they hold."""

    scene: str
    closure: str
    mapping: str  #: "exact" (frictional-collisional) or "local-tangent" (mu(I))
    mu: float  #: friction [-]
    xi_m_s2: float  #: turbulence coefficient xi [m/s^2]
    depth_m: float  #: H, where xi was fitted [m]
    slope_deg: float  #: the scene's slope [deg]
    accuracy: float  #: relative error of the steady mean velocity the ranges hold to [-]
    mean_velocity_m_s: float  #: steady depth-averaged velocity at H [m/s]
    basal_shear_stress_Pa: float  #: rho g H sin(theta) [Pa]
    valid_depth_range_m: tuple[float, float]  #: at the scene's slope [m]
    valid_depth_range_limited_by: tuple[str, str]
    valid_slope_range_deg: tuple[float, float]  #: at depth H [deg]
    valid_slope_range_limited_by: tuple[str, str]
    theory_depth_range_m: tuple[float, float]  #: where the closure itself holds [m]
    law: str  #: the exact law in words
    xi_depth_law: str  #: how xi follows the depth
    warnings: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        for key, value in d.items():
            if isinstance(value, tuple):
                d[key] = list(value)
        return d


def voellmy_export(
    scene: Scene, depth: float | None = None, accuracy: float = DEFAULT_ACCURACY
) -> VoellmyExport:
    """mu and xi of ``scene`` at ``depth`` [m] (default the scene's), and where they hold."""
    check_accuracy(accuracy)
    law = basal_law(scene)
    H = scene.channel.depth if depth is None else depth
    theory = check_depth(scene, H, accuracy)
    frozen = frozen_depth_range(law.closure, H, accuracy)
    lo, lo_why = max((frozen.low, frozen.low_reason), (theory.low, theory.low_reason))
    hi, hi_why = min((frozen.high, frozen.high_reason), (theory.high, theory.high_reason))
    V = float(law.steady_velocity(H))
    mu, xi = (float(v) for v in law.tangent_voellmy(H, V))
    if law.fc:
        slopes = _fc_slope_range(scene, law, H, accuracy)
        mapping = "exact"
        text = "tau_b = k rho' g h cos(theta) + rho h u^2/(A^2 R)"
        xi_text = "xi = g A^2 R / h (exact at every depth; the value given is at depth_m)"
    else:
        slopes = _local_slope_range(law, mu, xi, H, accuracy)
        mapping = "local-tangent"
        text = (
            "tau_b = rho' g h cos(theta) mu(I), I = (5/2) u d / (h^(3/2) sqrt(rho' g "
            "cos(theta)/rho_p))"
        )
        xi_text = (
            "no Voellmy law holds mu(I) at two depths; along the steady flows of the scene's "
            "slope the local xi grows as h^2 (u ~ h^(3/2) where a constant xi gives u ~ h^(1/2))"
        )
    return VoellmyExport(
        scene=scene.name,
        closure=law.closure,
        mapping=mapping,
        mu=mu,
        xi_m_s2=xi,
        depth_m=H,
        slope_deg=scene.channel.slope,
        accuracy=accuracy,
        mean_velocity_m_s=V,
        basal_shear_stress_Pa=law.rho * law.g * H * math.sin(law.theta),
        valid_depth_range_m=(lo, hi),
        valid_depth_range_limited_by=(lo_why, hi_why),
        valid_slope_range_deg=(slopes[0], slopes[1]),
        valid_slope_range_limited_by=(slopes[2], slopes[3]),
        theory_depth_range_m=(theory.low, theory.high),
        law=text,
        xi_depth_law=xi_text,
        warnings=tuple(export_warnings(scene)),
    )


def _fc_slope_range(
    scene: Scene, law: BasalLaw, depth: float, accuracy: float
) -> tuple[float, float, str, str]:
    """(low, high, reasons) [deg]: the window (theta1, theta2], raised where the fluid-viscosity
    deficit at ``depth`` exceeds ``accuracy`` (it grows as V^(-1/2) towards theta1)."""
    t1, t2 = law.window_deg
    low, low_why = t1, "theta1 = atan(k rho'/rho): below it the flow slides, no steady shear"
    deficit = viscous_discharge_deficit(scene) * scene.channel.depth / depth
    if deficit > 0:
        # deficit ~ V^(-1/2): V_min = V (deficit/accuracy)^2, V^2 = A^2 g R (sin - mu cos)
        v_min = float(law.steady_velocity(depth)) * (deficit / accuracy) ** 2
        t = float(law.equilibrium_slope(depth, v_min))
        if math.isfinite(t) and math.degrees(t) > low:
            low = math.degrees(t)
            low_why = (
                f"the fluid-viscosity discharge deficit at h = {depth:g} m reaches the "
                f"accuracy {accuracy:g}"
            )
    return low, t2, low_why, "theta2 (eq 33): above it the flow splashes"


def _local_slope_range(
    law: BasalLaw, mu: float, xi: float, depth: float, accuracy: float
) -> tuple[float, float, str, str]:
    """(low, high, reasons) [deg]: slopes around the scene's at which the mu(I) steady velocity
    at ``depth`` is matched by the Voellmy (mu, xi) within ``accuracy``."""
    from scipy.optimize import brentq

    def err(t: ArrayLike) -> FloatArray:
        return voellmy_velocity(mu, xi, depth, t) / law.steady_velocity(depth, t) - 1.0

    lo_w, hi_w = (math.radians(v) for v in law.window_deg)
    why = (
        f"{FROZEN_XI} = {depth:g} m: here the steady velocity at depth_m is off by the "
        f"accuracy {accuracy:g}"
    )
    ends: list[tuple[float, str]] = []
    for stop, name in ((lo_w, "theta_s"), (hi_w, "theta_2")):
        grid = np.linspace(law.theta, stop, _SLOPE_SCAN + 1)[1:-1]
        e = np.abs(err(grid)) - accuracy
        out = np.nonzero(e > 0)[0]
        if out.size == 0:
            ends.append((math.degrees(stop), f"{name}: the end of the mu(I) steady window"))
            continue
        j = int(out[0])
        a = law.theta if j == 0 else float(grid[j - 1])
        t = brentq(lambda x: abs(float(err(x))) - accuracy, a, float(grid[j]), xtol=_SLOPE_XTOL)
        ends.append((math.degrees(t), why))
    return ends[0][0], ends[1][0], ends[0][1], ends[1][1]


def export_warnings(scene: Scene) -> list[str]:
    """What a user of the exported law must know about this scene (depth-independent)."""
    out = []
    c, m = scene.channel, scene.material
    if c.is_section:
        what = f"width {c.width:g} m" if c.width is not None else "a surveyed section"
        out.append(
            f"{scene.source} is a cross-section ({what}, {c.sidewall or 'rough'} walls): the "
            "exported law is the bed law of the infinitely wide plane (the 1-D column); the "
            "resistance of the sidewalls or banks is not in it (`fricoll run` gives the "
            "section's discharge)"
        )
    if m.solid_fraction < m.percolation_threshold:
        out.append(
            f"[material] solid_fraction = {m.solid_fraction:g} is below the percolation "
            f"threshold {m.percolation_threshold:g}: friction may not carry the load"
        )
    return out


# --- the exact law as a table -----------------------------------------------------------------

TABLE_COLUMNS = (
    "depth_m",
    "velocity_m_s",
    "slope_deg",
    "basal_shear_stress_Pa",
    "basal_friction_coefficient",
    "voellmy_mu",
    "voellmy_xi_m_s2",
    "equilibrium_slope_deg",
    "steady",
)
TABLE_DEPTHS = 25  #: default number of depths (geometric)
TABLE_VELOCITIES = 21  #: default number of velocities (from 0)


def default_depths(
    scene: Scene, accuracy: float = DEFAULT_ACCURACY, depth: float | None = None
) -> FloatArray:
    """TABLE_DEPTHS geometric depths over the theory's range, at most a decade either side of
    ``depth`` (default the scene's) [m]."""
    h = scene.channel.depth if depth is None else depth
    rng = check_depth(scene, h, accuracy)
    return np.geomspace(max(rng.low, h / 10), min(rng.high, 10 * h), TABLE_DEPTHS)


def default_velocities(scene: Scene, depths: ArrayLike) -> FloatArray:
    """TABLE_VELOCITIES velocities from 0 to the fastest steady flow (frictional-collisional:
    V(theta2)) or to twice the steady velocity at the largest depth at the scene's slope
    (mu(I)) [m/s]."""
    law = basal_law(scene)
    if law.fc:
        top = float(law.steady_velocity(1.0, math.radians(law.window_deg[1])))
    else:
        top = 2.0 * float(law.steady_velocity(float(np.max(depths))))
    return np.linspace(0.0, top, TABLE_VELOCITIES)


def law_table(scene: Scene, depths: ArrayLike, velocities: ArrayLike) -> dict[str, np.ndarray]:
    """The exact law over every (depth [m], velocity [m/s]) pair, depth-major: the columns of
    :data:`TABLE_COLUMNS` at the scene's slope."""
    law = basal_law(scene)
    h, u = np.meshgrid(np.asarray(depths, float), np.asarray(velocities, float), indexing="ij")
    h, u = h.ravel(), u.ravel()
    tau = law.basal_shear_stress(h, u)
    mu, xi = law.tangent_voellmy(h, u)
    eq = law.equilibrium_slope(h, u)
    return {
        "depth_m": h,
        "velocity_m_s": u,
        "slope_deg": np.full(h.shape, scene.channel.slope),
        "basal_shear_stress_Pa": tau,
        "basal_friction_coefficient": tau / (law.rho * law.g * h * math.cos(law.theta)),
        "voellmy_mu": mu,
        "voellmy_xi_m_s2": xi,
        "equilibrium_slope_deg": np.degrees(eq),
        "steady": law.is_steady(eq) & (u > 0),
    }
