"""In-process direct solve of the OpenFOAM column's discrete equations, and the viscous reference.

:func:`solve_direct` solves, with Newton's method, the same finite-volume equations that
``simpleFoam`` with the coded granular stress (``foamcase/granularStress/``) iterates to, on the
same 1-D grid (faces of :func:`fricoll.core.reference.graded_faces`, cell centres midway):

* unknowns: the cell velocities u_i (downslope component);
* face shear rate gd_f = (u_{i+1} - u_i)/(yc_{i+1} - yc_i) on interior faces, u_1/(yc_1 - 0) on
  the no-slip bed, and a zero flux on the free surface (zeroGradient);
* face flux (kinematic stress) F_f = (nu_granular(|gd_f|, sigma'(y_f)) + nu_fluid) gd_f, with
  the secant viscosity of :class:`~fricoll.core.local_law.LocalLaw` (regularised and capped
  exactly as in the C++);
* balance of each cell: F_top - F_bottom + g sin(theta) dy_i = 0.

The Jacobian is tridiagonal, built from the law's tangent viscosity (``LocalLaw.viscosities``,
the same tangent the C++ Newton linearisation uses), and solved with
``scipy.linalg.solve_banded``. Full Newton steps, as the C++ takes them with relaxation 1 (a
line search on the residual was tried: it cut the steps that the monotone face laws recover from
by themselves and multiplied the iteration count by up to 20 on fine grids). From rest the
viscosity starts at its cap; Newton then needs about 15 iterations whatever the grid.
:func:`solve_by_flux_inversion` reaches the same discrete solution without any iteration over
the grid (in 1-D every face flux is fixed by the body force above it): the cost floor.
:func:`replay_simple` re-enacts simpleFoam's SIMPLE loop with the scene's linearisation,
relaxation and initial field, and predicts its iteration count.

:func:`viscous_reference` is the continuous solution of the same local law with the fluid
viscosity kept: at every height the shear rate solves
tau_granular(gd, sigma'(y)) + mu gd = rho g sin(theta) (h - y). Eq (30)-(31) neglect mu gd; the
difference between this reference and eq (31) is the model difference, the difference between
a discrete solution and this reference its discretisation error.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fricoll.core.local_law import LocalLaw
from fricoll.core.reference import graded_faces
from fricoll.core.scene import Scene
from fricoll.core.theory import FloatArray

NEWTON_TOLERANCE = 1e-14  #: stop when max|du| <= this times max|u|
NEWTON_MAX_ITERATIONS = 200
_GAUSS_NODES = 16  #: Gauss-Legendre nodes per quadrature interval
_SURFACE_HALVINGS = 45  #: geometric breakpoints h - h 2^-k towards the free surface


@dataclass(frozen=True)
class DirectSolution:
    """Converged solution of the column's discrete equations."""

    faces: FloatArray  #: face heights, bed to surface [m]
    u: FloatArray  #: cell velocities [m/s]
    iterations: int  #: Newton iterations
    wall_time_s: float  #: time of the solve (grid and law set-up included) [s]
    residual: float  #: final max |residual| / (g sin(theta) h) [-]

    @property
    def cell_heights(self) -> FloatArray:
        return np.diff(self.faces)

    @property
    def centres(self) -> FloatArray:
        return 0.5 * (self.faces[:-1] + self.faces[1:])

    @property
    def discharge(self) -> float:
        """q = sum u_i dy_i [m^2/s] (what OpenFOAM's volIntegrate gives per unit area)."""
        return float(np.sum(self.u * self.cell_heights))


def _grid(scene: Scene, cells: int | None, grading: float | None):
    """(cells, face heights, cell centres) of the scene's column, or of an overridden mesh."""
    N = scene.mesh.cells if cells is None else cells
    grad = scene.mesh.grading if grading is None else grading
    faces = graded_faces(scene.channel.depth, N, grad)
    return N, faces, 0.5 * (faces[:-1] + faces[1:])


def _law(scene: Scene, fluid_viscosity: float | None) -> LocalLaw:
    law = LocalLaw.from_scene(scene)
    if fluid_viscosity is not None:
        law = dataclasses.replace(law, nu_fluid=fluid_viscosity / scene.material.mixture_density)
    return law


def _fluxes(
    law: LocalLaw, u: FloatArray, sig_f: FloatArray, dist: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Face fluxes F (bed and interior faces) and dF/dgd; the surface flux is zero."""
    gd = np.empty_like(dist)
    gd[0] = u[0] / dist[0]
    gd[1:] = np.diff(u) / dist[1:]
    nu_s, nu_t = law.viscosities(gd, sig_f)
    return (nu_s + law.nu_fluid) * gd, nu_t + law.nu_fluid


def _residual(F: FloatArray, source: FloatArray) -> FloatArray:
    top = np.append(F[1:], 0.0)
    return top - F + source


def solve_direct(
    scene: Scene,
    initial: str = "rest",
    cells: int | None = None,
    grading: float | None = None,
    fluid_viscosity: float | None = None,
    tolerance: float = NEWTON_TOLERANCE,
    max_iterations: int = NEWTON_MAX_ITERATIONS,
) -> DirectSolution:
    """Newton solve of the discrete column equations of ``scene`` (its mesh unless overridden).

    ``initial``: "rest" (u = 0) or "theory" (cell means of the analytic profile), as the
    scene's ``[solver] initial``. ``fluid_viscosity`` [Pa s] overrides the scene's (0 gives the
    law of eqs 30-31). Raises RuntimeError when Newton does not converge.
    """
    from scipy.linalg import solve_banded

    t0 = time.perf_counter()
    n, faces, yc = _grid(scene, cells, grading)
    law = _law(scene, fluid_viscosity)
    dy = np.diff(faces)
    dist = np.empty(n)  # centre-to-centre distance across each face, bed face included
    dist[0] = yc[0] - faces[0]
    dist[1:] = np.diff(yc)
    sig_f = law.sigma_eff(faces[:-1])
    g_s = law.g * law.sin_theta
    source = g_s * dy
    scale = g_s * scene.channel.depth
    if initial == "rest":
        u = np.zeros(n)
    elif initial in ("theory", "twice-theory"):
        from fricoll.core.reference import reference

        u = reference(scene).cell_means(faces) * (2.0 if initial == "twice-theory" else 1.0)
    else:
        raise ValueError(f"initial must be rest, theory or twice-theory, not {initial!r}")

    ab = np.zeros((3, n))
    prev = math.inf
    rnorm = math.inf
    for it in range(1, max_iterations + 1):
        F, a = _fluxes(law, u, sig_f, dist)
        r = _residual(F, source)
        rnorm = float(np.max(np.abs(r)))
        c = a / dist  # dF_f/du on either side of face f
        ab[1] = -c
        ab[1, :-1] -= c[1:]
        ab[0, 1:] = c[1:]  # dR_i/du_{i+1}
        ab[2, :-1] = c[1:]  # dR_{i+1}/du_i
        du = solve_banded((1, 1), ab, -r, check_finite=False)
        step = 1.0  # full Newton steps, as the C++ (relaxation 1); halve only on overflow
        while not np.all(np.isfinite(u + step * du)) and step > 1e-12:
            step *= 0.5
        u = u + step * du
        change = float(np.max(np.abs(step * du))) / max(float(np.max(np.abs(u))), 1e-300)
        # converged, or stalled at round-off just above the tolerance
        if change <= tolerance or (change <= 1e3 * tolerance and change >= prev):
            F, _ = _fluxes(law, u, sig_f, dist)
            rnorm = float(np.max(np.abs(_residual(F, source))))
            return DirectSolution(faces, u, it, time.perf_counter() - t0, rnorm / scale)
        prev = change
    raise RuntimeError(
        f"direct solve of {scene.name} ({n} cells, top cell {faces[-1] - faces[-2]:.3g} m) "
        "did not converge in "
        f"{max_iterations} Newton iterations (residual {rnorm / scale:.3g})"
    )


@dataclass(frozen=True)
class SimpleReplay:
    """Outcome of :func:`replay_simple`."""

    converged: bool
    iterations: int  #: iterations done (at convergence: the count simpleFoam reports)
    discharge: float  #: last q [m^2/s]
    discharge_change: float  #: last relative change of q per iteration [-]


def replay_simple(
    scene: Scene, cells: int | None = None, grading: float | None = None
) -> SimpleReplay:
    """Replay the SIMPLE loop of the OpenFOAM case in-process, with the scene's solver settings.

    One iteration: the momentum matrix of the scene's linearisation (tangent viscosity for
    newton, secant for picard), implicitly under-relaxed as ``fvMatrix::relax`` does it
    (diagonal D -> D/alpha, source + (1 - alpha)/alpha D u_old), solved exactly; the pressure
    step changes nothing in the uniform column. Convergence as the coded source decides it: the
    discharge steady to the case's discharge tolerance for ``discharge_checks`` iterations, at most
    ``max_iterations``. This is what makes the iteration counts of the benchmark's solver
    settings predictable: relaxation alpha < 1 adds (1/alpha - 1) D, a local pseudo-time step
    of the order of dy^2/nu, so the smooth error modes decay like those of a Jacobi sweep, by a
    fraction of order alpha/((1 - alpha) N^2) per iteration.
    """
    from scipy.linalg import solve_banded

    from fricoll.core.numerics import discharge_tolerance

    n, faces, yc = _grid(scene, cells, grading)
    s = scene.solver
    tol = discharge_tolerance(scene)  # the dictionary's value (raised near theta_1)
    law = _law(scene, None)
    dy = np.diff(faces)
    dist = np.concatenate([[yc[0] - faces[0]], np.diff(yc)])
    sig_f = law.sigma_eff(faces[:-1])
    source = law.g * law.sin_theta * dy
    if s.initial == "rest":
        u = np.zeros(n)
    else:
        from fricoll.core.reference import reference

        u = reference(scene).cell_means(faces) * (2.0 if s.initial == "twice-theory" else 1.0)
    ab = np.zeros((3, n))
    q_prev, change, steady = math.nan, math.inf, 0
    for it in range(1, s.max_iterations + 1):
        gd = np.concatenate([[u[0] / dist[0]], np.diff(u) / dist[1:]])
        nu_s, nu_t = law.viscosities(gd, sig_f)
        r = _residual((nu_s + law.nu_fluid) * gd, source)
        c = ((nu_t if s.linearization == "newton" else nu_s) + law.nu_fluid) / dist
        ab[1] = -c
        ab[1, :-1] -= c[1:]
        ab[1] /= s.relaxation
        ab[0, 1:] = c[1:]
        ab[2, :-1] = c[1:]
        u = u + solve_banded((1, 1), ab, -r, check_finite=False)
        if not np.all(np.isfinite(u)):
            return SimpleReplay(False, it, math.nan, math.nan)
        q = float(np.sum(u * dy))
        change = abs(q - q_prev) / max(abs(q), 1e-300) if it > 1 else math.inf
        steady = steady + 1 if change < tol else 0
        q_prev = q
        if steady >= s.discharge_checks:
            return SimpleReplay(True, it, q, change)
    return SimpleReplay(False, s.max_iterations, q_prev, change)


def solve_by_flux_inversion(
    scene: Scene,
    cells: int | None = None,
    grading: float | None = None,
    fluid_viscosity: float | None = None,
) -> DirectSolution:
    """The same discrete solution without iterating over the grid: the lower bound of cost.

    In the 1-D column the cell balances fix every face flux, F_f = g sin(theta) (h - y_f)
    (sum of the body force above the face; zero flux at the surface). Inverting the law face by
    face (a vectorised scalar root, as in :func:`viscous_reference`) gives gd_f, and the cell
    velocities follow by summing gd_f times the centre distances up from the no-slip bed.
    """
    t0 = time.perf_counter()
    _, faces, yc = _grid(scene, cells, grading)
    law = _law(scene, fluid_viscosity)
    dist = np.concatenate([[yc[0] - faces[0]], np.diff(yc)])
    u = np.cumsum(_shear_rate(law, faces[:-1]) * dist)
    F, _ = _fluxes(law, u, law.sigma_eff(faces[:-1]), dist)
    res = float(np.max(np.abs(_residual(F, law.g * law.sin_theta * np.diff(faces)))))
    return DirectSolution(
        faces, u, 0, time.perf_counter() - t0, res / (law.g * law.sin_theta * law.h)
    )


# --- the continuous solution with the fluid viscosity ----------------------------------------


def _shear_rate(law: LocalLaw, y: FloatArray) -> FloatArray:
    """gd(y) >= 0 solving rho (nu_s(gd) + nu_fluid) gd = rho g sin(theta)(h - y), vectorised.

    The left side increases with gd (the capped secant stress too), so a Newton iteration
    safeguarded by the bracket [0, tau/(rho nu_fluid)] converges for every y.
    """
    sig = law.sigma_eff(y)
    t = law.driving_stress(y) / law.rho  # kinematic driving stress
    hi = t / law.nu_fluid if law.nu_fluid > 0 else np.full_like(t, np.inf)
    lo = np.zeros_like(t)
    if law.viscous:  # the unregularised film: (t - tau_y/rho)/(eta/rho) where it shears
        gd = np.maximum(t - law.tau_y_k, 0.0) / law.eta_k
    elif law.mu_i:  # the Bagnold shear rate I sqrt(P/rho_p)/d of the inviscid law
        mu = law.rho * law.sin_theta / (law.rho_b * law.cos_theta)
        inertial = law.I_0 * (mu - law.mu_s) / (law.mu_2 - mu) if law.mu_s < mu < law.mu_2 else 1.0
        gd = np.minimum(inertial * np.sqrt(sig / law.rho_p) / law.d, 0.5 * hi)
    else:  # the quadratic b gd^2 + nu_f gd - (t - k sig/rho) = 0 (no regularisation)
        sigma = law.rho * sig / (law.rho_b * law.cos_theta)
        b = law.B * sigma**3 / (law.rho**3 * 0.5 * law.d * law.g**3)
        c = np.maximum(t - law.k * sig / law.rho, 0.0)
        disc = np.sqrt(law.nu_fluid**2 + 4.0 * b * c)
        with np.errstate(divide="ignore", invalid="ignore"):
            gd = np.where(b > 0, 2.0 * c / (law.nu_fluid + disc), 0.0)
        gd = np.where(np.isfinite(gd), gd, 0.0)
    for _ in range(200):
        nu_s, nu_t = law.viscosities(gd, sig)
        f = (nu_s + law.nu_fluid) * gd - t
        lo = np.where(f <= 0, np.maximum(lo, gd), lo)
        hi = np.where(f >= 0, np.minimum(hi, gd), hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            new = gd - f / (nu_t + law.nu_fluid)
        bad = ~np.isfinite(new) | (new <= lo) | (new >= hi)
        mid = np.where(np.isfinite(hi), 0.5 * (lo + hi), 2.0 * lo + 1.0)
        new = np.where(bad, mid, new)
        done = np.abs(new - gd) <= 1e-15 * np.abs(new)
        gd = new
        if np.all(done | (t <= 0)):
            break
    return np.where(t > 0, gd, 0.0)


@dataclass(frozen=True)
class ViscousReference:
    """Continuous steady profile of the local law with the fluid viscosity kept."""

    h: float  #: depth [m]
    law: LocalLaw
    _breaks: FloatArray  #: quadrature breakpoints, bed to surface [m]
    _u_breaks: FloatArray  #: u at the breakpoints [m/s]
    _q_breaks: FloatArray  #: int_0^y u at the breakpoints [m^2/s]

    def shear_rate(self, y: ArrayLike) -> FloatArray:
        """gd(y) [1/s]."""
        return _shear_rate(self.law, np.atleast_1d(np.asarray(y, dtype=float)))

    @property
    def discharge(self) -> float:
        """q = int_0^h u dy [m^2/s]."""
        return float(self._q_breaks[-1])

    @property
    def surface_velocity(self) -> float:
        return float(self._u_breaks[-1])

    def velocity(self, y: ArrayLike) -> FloatArray:
        """u(y) [m/s] (by quadrature from the nearest breakpoint below)."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        return np.array([self._integrals(float(v))[0] for v in y])

    def _integrals(self, y: float) -> tuple[float, float]:
        """(u(y), int_0^y u) by Gauss quadrature from the breakpoint below y."""
        j = int(np.searchsorted(self._breaks, y, side="right")) - 1
        j = min(max(j, 0), self._breaks.size - 1)
        a = self._breaks[j]
        if y <= a:
            return float(self._u_breaks[j]), float(self._q_breaks[j])
        x, w = np.polynomial.legendre.leggauss(_GAUSS_NODES)
        s = a + 0.5 * (y - a) * (x + 1.0)
        gd = self.shear_rate(s) * 0.5 * (y - a) * w
        du = float(np.sum(gd))
        dq = float(np.sum(gd * (y - s)))
        return float(self._u_breaks[j]) + du, float(self._q_breaks[j]) + self._u_breaks[j] * (
            y - a
        ) + dq

    def cell_means(self, faces: ArrayLike) -> FloatArray:
        """Mean of u over each interval between consecutive face heights [m/s]."""
        f = np.asarray(faces, dtype=float)
        Q = np.array([self._integrals(float(v))[1] for v in f])
        return np.diff(Q) / np.diff(f)

    @property
    def bed_shear_stress(self) -> float:
        """tau(0) = rho g sin(theta) h [Pa] (the momentum balance, unchanged by mu)."""
        return float(self.law.driving_stress(0.0))


def viscous_reference(
    scene: Scene, fluid_viscosity: float | None = None, faces: ArrayLike | None = None
) -> ViscousReference:
    """The continuous solution of the scene's local law with the fluid viscosity.

    Quadrature: Gauss-Legendre (16 nodes) between breakpoints made of ``faces`` (if given), a
    uniform set of 64 intervals, and heights h - h 2^-k (k = 1..45) that resolve the thin
    viscous layer under the free surface, where the fluid stress mu gd takes over from the
    vanishing granular stress. The breakpoints are accumulated exactly: u by int gd, the
    volume flux by int_a^b u = u(a)(b - a) + int_a^b (b - s) gd(s) ds.
    """
    law = _law(scene, fluid_viscosity)
    h = scene.channel.depth
    pts = [np.linspace(0.0, h, 65), h - h * 0.5 ** np.arange(1, _SURFACE_HALVINGS + 1)]
    if faces is not None:
        pts.append(np.asarray(faces, dtype=float))
    breaks = np.unique(np.clip(np.concatenate(pts), 0.0, h))
    a, b = breaks[:-1], breaks[1:]
    x, w = np.polynomial.legendre.leggauss(_GAUSS_NODES)
    half = 0.5 * (b - a)
    s = a[:, None] + half[:, None] * (x[None, :] + 1.0)
    gd = _shear_rate(law, s.ravel()).reshape(s.shape) * (half[:, None] * w[None, :])
    du = gd.sum(axis=1)
    u_b = np.concatenate([[0.0], np.cumsum(du)])
    dq_int = (gd * (b[:, None] - s)).sum(axis=1)
    dq = u_b[:-1] * (b - a) + dq_int
    q_b = np.concatenate([[0.0], np.cumsum(dq)])
    return ViscousReference(h=h, law=law, _breaks=breaks, _u_breaks=u_b, _q_breaks=q_b)


def profile_errors(
    u: ArrayLike, faces: ArrayLike, u_ref: ArrayLike, h: float, interior_fraction: float = 0.9
) -> dict[str, float]:
    """Errors of cell values against reference cell means, as ``fricoll run`` reports them.

    Interior: cells with centre y/h <= ``interior_fraction``. L2 weighted by cell height.
    """
    u, f, ur = (np.asarray(v, dtype=float) for v in (u, faces, u_ref))
    dy = np.diff(f)
    yc = 0.5 * (f[:-1] + f[1:])
    inner = yc / h <= interior_fraction
    rel = (u - ur) / ur
    return {
        "profile_max_rel_error_interior": float(np.max(np.abs(rel[inner]))),
        "profile_l2_rel_error_interior": float(
            math.sqrt(
                float(np.sum((u - ur)[inner] ** 2 * dy[inner]))
                / float(np.sum(ur[inner] ** 2 * dy[inner]))
            )
        ),
        "profile_max_rel_error_all": float(np.max(np.abs(rel))),
    }


def bed_shear_stress(law: LocalLaw, u: ArrayLike, faces: ArrayLike) -> float:
    """Total stress of the law on the discrete bed gradient u_1/(yc_1 - y_bed) [Pa]."""
    u, f = np.asarray(u, dtype=float), np.asarray(faces, dtype=float)
    gd = u[0] / (0.5 * (f[0] + f[1]) - f[0])
    return float(law.total_stress(gd, law.sigma_eff(f[0])))
