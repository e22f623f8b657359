"""Numerical settings of a case derived from its scene: shear-rate floor and tolerances.

Both depend on the relative excess of the driving stress over the Coulomb yield stress,
E = tan(theta)/tan(theta_1) - 1 (theta_1 the lower end of the closure's steady window; E is
the same at every depth of the uniform channel). Near theta_1 (E << 1) the rate-independent
part k sigma' carries almost all the stress and the flow is set by the small rest E k sigma':

* the regularized Coulomb term k sigma' gd/sqrt(gd^2 + gd_r^2) misses k sigma' gd_r^2/(2 gd^2),
  a relative error of (gd_r/gd)^2/(2E) on the rate-dependent stress. With the floor a fixed
  fraction of the bed shear rate, the discharge's sensitivity to the regularization grows as
  1/E (measured by ``fricoll stress``: 1.2e-3 for a 10x change at 0.001 deg above theta_1,
  8.7 % at 1e-5 deg). Below E = FLOOR_EXCESS the floor is therefore reduced by sqrt(E /
  FLOOR_EXCESS), at most down to FLOOR_MIN_FACTOR (a smaller floor made Newton's first
  iterations from rest overshoot and diverge within 1e-8 deg of theta_1).
* round-off: the discrete stress balance is resolved to about eps k sigma', i.e. eps/E of the
  rate-dependent stress, so q fluctuates by about 0.1 eps/E per iteration once converged. A
  discharge tolerance below that is never met for three iterations running except by chance
  (1252 iterations at 1e-5 deg above theta_1, the iteration limit closer). The tolerances are
  raised to DISCHARGE_NOISE eps/E and RESIDUAL_NOISE eps/E (never above MAX_*: a case that
  cannot be resolved to those is reported as not converged, not accepted).

For scenes with E >= FLOOR_EXCESS and E >= DISCHARGE_NOISE eps / discharge_tolerance (all the
scenes in scenes/ and every slope at least 0.25 deg above theta_1) nothing changes: floor =
regularization x bed shear rate, tolerances as in the scene.

The verification closures (newtonian, bingham) have no Coulomb yield stress and no theta_1:
E is NaN for them and the floor is regularization x bed shear rate. For bingham the viscosity
cap is raised to the largest viscosity the regularised law reaches (at gd = 0),
(tau_y/gd_r + eta)/rho, so that the plug is held by the regularisation alone (its velocity
error is about gd_r (h - h_p)), not by the cap. The plug is then stiffer than the sheared layer
by K = tau_y/(eta gd_r), and simpleFoam's discharge does not settle below about 1e4 eps K per
iteration (measured on 640 cells: 1e-9, 7e-9, 3e-8, 7e-6 at K = 2.2e2, 2.2e3, 2.2e4, 2.2e6),
its Ux residual below about 5e2 eps K: the bingham tolerances are raised to
BINGHAM_DISCHARGE_NOISE eps K and BINGHAM_RESIDUAL_NOISE eps K (at most MAX_*). The newtonian
closure keeps the scene's tolerances.
"""

from __future__ import annotations

import math

from fricoll.core.reference import Reference, reference
from fricoll.core.scene import VISCOUS_CLOSURES, Scene, k_of, steady_window

EPS = 2.220446049250313e-16  #: double precision machine epsilon
FLOOR_EXCESS = 1e-3  #: E below which the shear-rate floor shrinks as sqrt(E)
FLOOR_MIN_FACTOR = 0.1  #: smallest reduction of the shear-rate floor
DISCHARGE_NOISE = 10.0  #: discharge tolerance floor, in eps/E
RESIDUAL_NOISE = 100.0  #: Ux residual tolerance floor, in eps/E
MAX_DISCHARGE_TOLERANCE = 1e-7  #: the noise floor never raises the discharge tolerance above
MAX_RESIDUAL_TOLERANCE = 1e-6  #: the noise floor never raises the residual tolerance above
BINGHAM_DISCHARGE_NOISE = 1e5  #: bingham discharge tolerance floor, in eps K (10x measured)
BINGHAM_RESIDUAL_NOISE = 1e4  #: bingham Ux residual tolerance floor, in eps K (20x measured)


def yield_excess(scene: Scene) -> float:
    """E = tan(theta)/tan(theta_1) - 1 [-] (> 0 for a valid scene; NaN for newtonian, bingham)."""
    if scene.model.closure in VISCOUS_CLOSURES:
        return math.nan
    lo, _ = steady_window(scene.material, scene.model, k_of(scene.material, scene.model))
    return math.tan(scene.channel.theta) / math.tan(math.radians(lo)) - 1.0


def floor_factor(scene: Scene) -> float:
    """Reduction of the shear-rate floor near theta_1: clip(sqrt(E/FLOOR_EXCESS), min, 1)."""
    if scene.model.closure in VISCOUS_CLOSURES:
        return 1.0
    e = yield_excess(scene)
    return min(1.0, max(FLOOR_MIN_FACTOR, math.sqrt(max(e, 0.0) / FLOOR_EXCESS)))


def shear_rate_floor(scene: Scene, ref: Reference | None = None) -> float:
    """gd_r [1/s] = regularization x bed shear rate x floor_factor."""
    ref = ref or reference(scene)
    return scene.solver.regularization * ref.bed_shear_rate * floor_factor(scene)


def plug_stiffness(scene: Scene, ref: Reference | None = None) -> float:
    """K = tau_y/(eta gd_r) [-]: plug over sheared-layer viscosity of bingham (0 otherwise)."""
    mod = scene.model
    if mod.closure != "bingham" or not mod.yield_stress or not mod.viscosity:
        return 0.0
    return mod.yield_stress / (mod.viscosity * shear_rate_floor(scene, ref))


def _noise(scene: Scene, factor: float, user: float, cap: float) -> float:
    if scene.model.closure in VISCOUS_CLOSURES:
        bingham = (
            BINGHAM_DISCHARGE_NOISE if cap == MAX_DISCHARGE_TOLERANCE else (BINGHAM_RESIDUAL_NOISE)
        )
        return max(user, min(bingham * EPS * plug_stiffness(scene), cap))
    e = yield_excess(scene)
    noise = factor * EPS / e if e > 0 else math.inf
    return max(user, min(noise, cap))


def discharge_tolerance(scene: Scene) -> float:
    """Relative discharge change per iteration accepted at convergence (dictionary entry)."""
    s = scene.solver
    return _noise(scene, DISCHARGE_NOISE, s.discharge_tolerance, MAX_DISCHARGE_TOLERANCE)


def residual_tolerance(scene: Scene) -> float:
    """Largest final Ux initial residual accepted at convergence."""
    return _noise(scene, RESIDUAL_NOISE, scene.solver.tolerance, MAX_RESIDUAL_TOLERANCE)


#: the bingham cap is this factor above the regularised law's largest viscosity (never reached)
BINGHAM_CAP_MARGIN = 2.0


def viscosity_cap(scene: Scene, ref: Reference | None = None) -> float:
    """nu_max [m^2/s]: viscosity_cap x the bed viscosity; for bingham at least
    BINGHAM_CAP_MARGIN x (tau_y/gd_r + eta)/rho, the regularised law's value at gd = 0."""
    ref = ref or reference(scene)
    cap = scene.solver.viscosity_cap * ref.bed_viscosity
    mod = scene.model
    if mod.closure == "bingham" and mod.yield_stress and mod.viscosity:
        top = (mod.yield_stress / shear_rate_floor(scene, ref) + mod.viscosity) / (
            scene.material.mixture_density
        )
        cap = max(cap, BINGHAM_CAP_MARGIN * top)
    return cap


def slip_velocity_floor(scene: Scene, ref: Reference | None = None) -> float:
    """u_r [m/s] rounding the sign of the slip velocity of a smooth (Coulomb) wall,
    tau_w = mu_w sigma' u/sqrt(u^2 + u_r^2): regularization x 1e-2 sqrt(g h) (1e-6 sqrt(g h) by
    default; the width-averaged Jop relation then holds to 3e-10, tests/test_section_reference)."""
    c = scene.channel
    return scene.solver.regularization * 1e-2 * math.sqrt(c.gravity * c.depth)
