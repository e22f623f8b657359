"""Exact checks of the in-process 2-D cross-section solver (fricoll.solvers.section).

Fast, no OpenFOAM. Expected values come from closed forms derived by hand (the Fourier series of
the Newtonian open channel, the Poiseuille pipe, the Cheeger radius of a rectangle, eq (31) of
Ancey & Evesque 2000) or from a second, independent 1-D solution (the quadrature of the local law
in fricoll.solvers.direct.viscous_reference); never from the solver's own output. Each tolerance
says where it comes from. Measured numbers are printed (run with -s to see the tables).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from fricoll.core import open_channel as oc
from fricoll.core.flow import channel_flow
from fricoll.core.local_law import LocalLaw
from fricoll.core.scene import default_scene, load_scene
from fricoll.solvers.direct import viscous_reference
from fricoll.solvers.section import (
    BinghamLaw,
    Loading,
    NewtonianLaw,
    SceneLaw,
    SectionMesh,
    SectionSolution,
    polygon_mesh,
    rectangle_mesh,
    scene_loading,
    solve_section,
    trapezoid_mesh,
)

SCENES = Path(__file__).resolve().parents[1] / "scenes"
#: Force balance: the reactions at the no-slip nodes sum to G A because the P1 basis sums to
#: one; what is left is the Newton residual (driven to round-off) plus summation round-off over
#: a few thousand nodes: 1e-12 leaves three decades above double precision.
BALANCE = 1e-12
ZETA5 = 1.0369277551433699  # Riemann zeta(5), from tables


def balanced(s: SectionSolution) -> SectionSolution:
    """Every solve: converged, bed + wall shear forces equal the weight's component G A."""
    assert s.converged
    assert s.force_balance_rel_error < BALANCE, s.force_balance_rel_error
    return s


def order(e_coarse: float, e_fine: float) -> float:
    """Observed order of convergence for a halved mesh size."""
    return math.log2(abs(e_coarse) / abs(e_fine))


# --- the closed forms themselves ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("W", "h", "Q"), [(1.0, 0.5, 0.0175721), (4.0, 0.5, 0.1404065), (1.0, 1.0, 0.0571704)]
)
def test_series_discharge_check_values(W: float, h: float, Q: float) -> None:
    # the check values of the shared notes are quoted to 7 digits: half a unit of the last one
    assert oc.newtonian_discharge(W, h) == pytest.approx(Q, abs=5e-8)


def test_series_wide_channel_correction() -> None:
    # By hand: with tanh -> 1 (error exp(-lambda_0 W) ~ 1e-136 here), Q/W = sum 2/(h lambda^4)
    # - (4/(h W)) sum 1/lambda^5, sum 1/lambda^4 = (2h/pi)^4 (15/16) zeta(4) = (2h/pi)^4 pi^4/96
    # gives h^3/3; sum 1/lambda^5 = (2h/pi)^5 (31/32) zeta(5).
    h, W = 0.5, 200.0
    expected = h**3 / 3.0 - 4.0 / (h * W) * (2.0 * h / math.pi) ** 5 * (31.0 / 32.0) * ZETA5
    assert oc.newtonian_discharge(W, h) / W == pytest.approx(expected, rel=1e-12)
    assert oc.plane_discharge(h) == pytest.approx(h**3 / 3.0, rel=1e-15)


def test_series_velocity_solves_the_problem() -> None:
    W, h, G, mu = 1.0, 0.5, 2.0, 0.5
    # no slip on bed and walls
    assert (
        np.max(np.abs(oc.newtonian_velocity([0.0, 0.3, 0.1], [0.2, 0.5, -0.5], W, h, G, mu))) < 1e-9
    )
    # wide channel centre: the plane profile G (2 h y - y^2)/(2 mu) at y = h: G h^2/(2 mu) = 0.5
    assert oc.newtonian_velocity(h, 0.0, 40.0, h, G, mu) == pytest.approx(0.5, rel=1e-9)
    # mu (u_yy + u_zz) = -G by a centred 5-point difference (truncation ~ d^2 u''''/12 ~ 1e-5)
    y0, z0, d = 0.3, 0.1, 1e-3
    yy = np.array([y0, y0 + d, y0 - d, y0, y0])
    zz = np.array([z0, z0, z0, z0 + d, z0 - d])
    u = oc.newtonian_velocity(yy, zz, W, h, G, mu, terms=4000)
    lap = (u[1] + u[2] + u[3] + u[4] - 4.0 * u[0]) / d**2
    assert mu * lap == pytest.approx(-G, rel=1e-4)
    # zero shear at the surface: one-sided difference of second order
    us = oc.newtonian_velocity([h, h - d, h - 2 * d], [z0] * 3, W, h, G, mu, terms=4000)
    assert abs(3 * us[0] - 4 * us[1] + us[2]) / (2 * d) < 1e-5


def test_cheeger_radius() -> None:
    # square of side L: L/(2 + sqrt(pi)) = 0.26508 L (notes); a long strip a >> b tends to b/2
    assert oc.rectangle_cheeger_radius(1.0, 1.0) == pytest.approx(1.0 / (2.0 + math.sqrt(math.pi)))
    assert oc.open_channel_cheeger_radius(2.0, 1.0) == pytest.approx(2.0 * 0.2650794521, rel=1e-9)
    assert oc.rectangle_cheeger_radius(1e6, 1.0) == pytest.approx(0.5, rel=1e-5)
    with pytest.raises(ValueError, match="width = -1"):
        oc.newtonian_discharge(-1.0, 1.0)


# --- Newtonian rectangle: second order against the series --------------------------------------


def test_newtonian_rectangle_second_order() -> None:
    W, h = 1.0, 0.5
    Q_exact = oc.newtonian_discharge(W, h)
    rows = []
    for n in (8, 16, 32):
        m = rectangle_mesh(W, h, 2 * n, n)
        s = balanced(solve_section(m, NewtonianLaw(1.0), Loading(1.0, 0.0, h)))
        ue = oc.newtonian_velocity(m.points[:, 1], m.points[:, 0], W, h)
        rows.append((n, s.discharge - Q_exact, float(np.max(np.abs(s.u - ue)))))
        # W = 2h: the duct mirrored about the surface is a square whose four sides carry the
        # same shear force; the bed is one side, the two walls two half sides: share 1/2
        assert s.wall_load_share == pytest.approx(0.5, abs=1e-12)
    print("\nNewtonian W=1 h=0.5: cells_y, Q error, max nodal u error")
    for r in rows:
        print(f"  {r[0]:4d}  {r[1]: .3e}  {r[2]:.3e}")
    pq = [order(a[1], b[1]) for a, b in itertools.pairwise(rows)]
    pu = [order(a[2], b[2]) for a, b in itertools.pairwise(rows)]
    print(f"  observed orders: Q {pq}, u {pu}")
    # P1 elements: O(dx^2) for both; 0.1 allows for the pre-asymptotic range of the coarsest pair
    assert pq[-1] == pytest.approx(2.0, abs=0.1)
    assert pu[-1] == pytest.approx(2.0, abs=0.1)
    assert abs(rows[-1][1]) / Q_exact < 1e-3  # 32 cells: error ~ 0.07 % (second order from 8)


def test_half_section_with_symmetry_plane_equals_full() -> None:
    W, h = 4.0, 0.5
    full = balanced(
        solve_section(rectangle_mesh(W, h, 32, 8), NewtonianLaw(1.0), Loading(1.0, 0.0, h))
    )
    half = balanced(
        solve_section(
            rectangle_mesh(W, h, 16, 8, half=True), NewtonianLaw(1.0), Loading(1.0, 0.0, h)
        )
    )
    # the mirrored diagonals make the two discrete problems the same: round-off
    assert 2 * half.discharge == pytest.approx(full.discharge, rel=1e-10)
    # and against the series: 8 x 32 cells, error ~ (dx/h)^2 ~ 1 %
    assert full.discharge == pytest.approx(oc.newtonian_discharge(W, h), rel=1e-2)


def test_any_triangulation_semicircle_is_half_a_poiseuille_pipe() -> None:
    """A surveyed-like section meshed elsewhere: a half disc of radius R below the surface.

    Mirrored about the surface it is a pipe: u = G (R^2 - r^2)/(4 mu), so the open channel
    carries Q = pi G R^4/(16 mu). Meshed here with scipy's Delaunay (not the structured mesher).
    """
    from scipy.spatial import Delaunay

    R, G, mu = 0.5, 3.0, 2.0
    pts = [np.array([[0.0, R]])]
    rings = 24
    for i in range(1, rings + 1):
        rr = R * i / rings
        k = 4 * i
        a = np.linspace(math.pi, 2 * math.pi, k + 1)  # lower half, y up from the bed point
        pts.append(np.column_stack([rr * np.cos(a), R + rr * np.sin(a)]))
    p = np.concatenate(pts)
    tri = Delaunay(p).simplices
    # boundary edges: those of exactly one triangle
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    edges = uniq[count == 1]
    on_surface = np.isclose(p[edges, 1], R).all(axis=1)
    tags = tuple("surface" if s else "bed" for s in on_surface)
    mesh = SectionMesh(p, tri, edges, tags)
    s = balanced(solve_section(mesh, NewtonianLaw(mu), Loading(G, 0.0, R)))
    Q = math.pi * G * R**4 / (16 * mu)
    print(f"\nhalf pipe: Q {s.discharge:.6e} vs {Q:.6e} ({s.discharge / Q - 1:+.2e})")
    # 24 rings: the inscribed polygon loses ~ (pi/96)^2 / 3 of the area near the rim and the P1
    # error is of the same order: 1e-3 is a few times both
    assert s.discharge == pytest.approx(Q, rel=1e-3)
    assert s.wall_force == 0.0 and s.bed_force == pytest.approx(G * s.area, rel=1e-12)


def test_surveyed_polygon_v_channel_is_half_a_square_duct() -> None:
    """A surveyed V section, 45 degree banks, depth h (polygon_mesh, columns on the bed graph).

    Mirrored about the surface it is a square of side L = h sqrt(2) standing on a corner; the
    Newtonian duct flow does not care about the rotation, and the open channel carries half of
    it: Q = Q_duct(L x L)/2 = newtonian_discharge(W = L, h = L/2) (the open rectangle L x L/2 is
    half the same duct).
    """
    h = 0.5
    poly = np.array([[-h, h], [0.0, 0.0], [h, h]])
    L = h * math.sqrt(2.0)
    Q = oc.newtonian_discharge(L, L / 2)
    errs = []
    for n in (16, 32):
        m = polygon_mesh(poly, 2 * n, n)
        assert m.area == pytest.approx(h * h, rel=1e-12)  # the triangle's area, by hand
        s = balanced(solve_section(m, NewtonianLaw(1.0), Loading(1.0, 0.0, h)))
        errs.append(s.discharge / Q - 1.0)
    print(f"\nV channel: Q errors {errs}, order {order(errs[0], errs[1]):.3f}")
    # measured -2.5e-3, -6.0e-4: second order (P1); bounds from that
    assert order(errs[0], errs[1]) == pytest.approx(2.0, abs=0.1)
    assert abs(errs[1]) < 1e-3
    with pytest.raises(ValueError, match="does not advance in z"):
        polygon_mesh(np.array([[-h, h], [0.1, 0.0], [0.0, -0.1], [h, h]]), 8, 4)
    with pytest.raises(ValueError, match="both must be on the free surface"):
        polygon_mesh(np.array([[-h, h], [0.0, 0.0], [h, 0.9 * h]]), 8, 4)


# --- Bingham arrest at the Cheeger yield stress -------------------------------------------------

REGULARISATIONS = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7)  #: gd_r [1/s], towards zero


def bingham_discharges(mesh: SectionMesh, tau_y: float, h: float) -> list[float]:
    """Q for each regularisation of REGULARISATIONS, each solve started from the previous one."""
    u, out = None, []
    for eps in REGULARISATIONS:
        s = balanced(
            solve_section(mesh, BinghamLaw(tau_y, 1.0, eps), Loading(1.0, 0.0, h), initial=u)
        )
        u = s.u
        out.append(s.discharge)
    return out


def arrested(qs: list[float]) -> bool:
    """Creep only: an unyielded section flows like a fluid of viscosity tau_y/gd_r, so Q falls
    tenfold with each tenfold smaller gd_r; a flowing one tends to a finite Q. At gd_r = 1e-7
    the creep is ~1e-8 m^3/s, the Q of a section flowing 0.3 % below arrest (Q grows about
    like (tau_c - tau_y)^2 there, measured): the resolution of this test."""
    return qs[-1] < 0.5 * qs[-2]


def test_bingham_arrest_at_the_cheeger_yield_stress() -> None:
    W, h = 1.0, 0.5
    tau_c = oc.bingham_critical_yield_stress(W, h, 1.0)  # G r, r of the 1 x 1 mirrored square
    mesh = rectangle_mesh(W, h, 64, 64, half=True)
    flowing = bingham_discharges(mesh, 0.8 * tau_c, h)
    assert not arrested(flowing) and flowing[-1] > 1e-4
    assert arrested(bingham_discharges(mesh, 1.05 * tau_c, h))
    # bisection of the arrest on [0.95, 1.05] tau_c: 5 halvings locate it to 0.16 % of tau_c
    lo, hi = 0.95, 1.05
    for _ in range(5):
        mid = 0.5 * (lo + hi)
        if arrested(bingham_discharges(mesh, mid * tau_c, h)):
            hi = mid
        else:
            lo = mid
    located = 0.5 * (lo + hi)
    print(f"\nBingham arrest: tau_y/tau_c in [{lo:.4f}, {hi:.4f}], located at {located:.4f}")
    # issue 7: within 2 %. The P1 arrest converges to tau_c from below at about first order
    # (measured with this criterion: ~0.96 with 16 cells a half width, 0.985 with 32, 0.99-0.995
    # with 64), so 64 cells meet the 2 % with a margin
    assert located == pytest.approx(1.0, abs=0.02)


# --- frictionless walls reproduce the 1-D column ------------------------------------------------


def test_frictionless_walls_newtonian_is_the_plane() -> None:
    h = 0.5
    s = balanced(
        solve_section(
            rectangle_mesh(0.3, h, 4, 16),
            NewtonianLaw(1.0),
            Loading(1.0, 0.0, h),
            sidewall="frictionless",
        )
    )
    # the plane G h^3/(3 mu) to the P1 error, O((dy/h)^2) = 4e-3 for 16 cells (measured 7e-4:
    # the alternating diagonals spread the nodal loads unevenly, so u is not exactly y-only)
    assert s.discharge / 0.3 == pytest.approx(h**3 / 3.0, rel=2e-3)
    assert s.wall_force == pytest.approx(0.0, abs=1e-12)


def test_frictionless_walls_frictional_collisional_is_eq31() -> None:
    sc = default_scene()
    h = sc.channel.depth
    ld = scene_loading(sc)
    cf = channel_flow(sc)
    law = SceneLaw(LocalLaw.from_scene(sc), fluid=False)  # the law of eqs (30)-(31)
    rows = []
    for ny in (40, 80):
        m = rectangle_mesh(h, h, 2, ny, surface_grading=0.2, half=True)
        s = balanced(solve_section(m, law, ld, sidewall="frictionless"))
        y = m.points[:, 1]
        sel = (y > 0) & (y < 0.9 * h)  # the log singularity at the surface left out, as in 1-D
        ue = cf.velocity(y[sel])
        rows.append(
            (
                ny,
                s.discharge / (h / 2) / cf.discharge - 1.0,
                np.max(np.abs(s.u[sel] - ue)) / ue.max(),
            )
        )
    print(
        "\nfrictionless walls, default scene: cells_y, q/q31 - 1, max|u - u31|/max u31 (y < 0.9 h)"
    )
    for r in rows:
        print(f"  {r[0]:4d}  {r[1]: .3e}  {r[2]:.3e}")
    # measured 4.7e-6 and 4.5e-7 for 40 and 80 graded cells (more than second order: the graded
    # cells follow the log profile); 2e-5 and 2e-6 are the bounds a factor ~4 above
    assert abs(rows[0][1]) < 2e-5 and abs(rows[1][1]) < 2e-6
    # profile: second order (alternating diagonals leave an O(dy) odd-even ripple of the
    # relative error in the first cells, small against max u)
    assert order(rows[0][2], rows[1][2]) == pytest.approx(2.0, abs=0.2)
    assert rows[1][2] < 1.5e-3


# measured q/q_1D - 1 on refinement, default scene: 80 cells grading 0.2: 5.8e-4, 160: 1.3e-4,
# 320: -2.1e-6; 160 cells graded 0.02: 7.2e-7 (the fluid's thin viscous layer under the surface
# wants small top cells). mu(I): 80 cells graded 0.2: -1.8e-5, 160: -4.5e-6 (second order).
# The bounds are those values times ~3-5.
@pytest.mark.parametrize(
    ("scene_file", "cells", "grading", "tol"),
    [(None, 160, 0.02, 3e-6), ("sedfoam-avalanche-mu-i.toml", 80, 0.2, 1e-4)],
)
def test_frictionless_walls_with_fluid_viscosity_is_the_1d_reference(
    scene_file: str | None, cells: int, grading: float, tol: float
) -> None:
    """Every granular closure, fluid viscosity kept: against the quadrature of the same law."""
    sc = default_scene() if scene_file is None else load_scene(SCENES / scene_file)
    h = sc.channel.depth
    ref = viscous_reference(sc)
    m = rectangle_mesh(h, h, 2, cells, surface_grading=grading, half=True)
    s = balanced(
        solve_section(
            m, SceneLaw(LocalLaw.from_scene(sc)), scene_loading(sc), sidewall="frictionless"
        )
    )
    rel = s.discharge / (h / 2) / ref.discharge - 1.0
    print(f"\n{sc.name}: q/q_1D - 1 = {rel:.2e}")
    assert abs(rel) < tol


# --- rough walls: the wide channel tends to the 1-D column --------------------------------------


def test_rough_walls_discharge_tends_to_1d_as_the_channel_widens() -> None:
    sc = default_scene()
    h = sc.channel.depth
    ld = scene_loading(sc)
    law = SceneLaw(LocalLaw.from_scene(sc), fluid=False)
    ny = 32
    # q_1D on the same vertical mesh (frictionless walls), so the ratio carries no y error
    col = balanced(
        solve_section(
            rectangle_mesh(h, h, 1, ny, surface_grading=0.2, half=True),
            law,
            ld,
            sidewall="frictionless",
        )
    )
    q1 = col.discharge / (h / 2)
    assert q1 == pytest.approx(channel_flow(sc).discharge, rel=1e-5)
    meshes = {  # W/h: (half-width cells, wall cell / centre cell)
        0.5: (16, 1.0),
        1.0: (24, 1.0),
        2.0: (32, 0.5),
        5.0: (40, 0.2),
        10.0: (40, 0.1),
        20.0: (48, 0.05),
        50.0: (56, 0.02),
    }
    curve = []
    for r, (nz, wg) in meshes.items():
        W = r * h
        m = rectangle_mesh(W, h, nz, ny, surface_grading=0.2, wall_grading=wg, half=True)
        s = balanced(solve_section(m, law, ld))
        curve.append((r, s.discharge / (W / 2) / q1, s.wall_load_share, s.iterations))
        centre = s
    # the centreline (the symmetry plane z = 0) of the widest channel against the 1-D profile
    # (30) below 0.9 h (the log singularity at the surface left out, as in 1-D): measured 7e-4
    # at W/h = 5 to 50, the P1 profile error of 32 cells (1e-3 at 40 cells above), not a wall
    # effect; 2e-3 bounds it
    on_axis = (centre.mesh.points[:, 0] == 0.0) & (centre.mesh.points[:, 1] < 0.9 * h)
    u31 = channel_flow(sc).velocity(centre.mesh.points[on_axis, 1])
    assert np.max(np.abs(centre.u[on_axis] - u31)) / np.max(u31) < 2e-3
    print("\nrough walls, default scene: W/h, q/q_1D, wall load share, Newton iterations")
    for c in curve:
        print(f"  {c[0]:5.1f}  {c[1]:.5f}  {c[2]:.4f}  {c[3]}")
    ratios = [c[1] for c in curve]
    assert all(a < b for a, b in itertools.pairwise(ratios)) and ratios[-1] < 1.0
    # wide limit: a wall layer of fixed size makes 1 - q/q_1D ~ c h/W; measured c ~ 0.6 at
    # 10, 20 and 50, so (1 - ratio) W/h agrees within 5 % between W/h = 20 and 50 and the
    # ratio at 50 is within 2 % of 1
    c20, c50 = (1 - ratios[-2]) * 20.0, (1 - ratios[-1]) * 50.0
    assert c50 == pytest.approx(c20, rel=0.05)
    assert ratios[-1] == pytest.approx(1.0, abs=0.02)


def test_scene_closures_plug_in_through_the_local_law() -> None:
    """The scene's own laws (LocalLaw of the OpenFOAM source) through the SceneLaw adapter."""
    base = default_scene()
    h = base.channel.depth
    m = rectangle_mesh(2 * h, h, 32, 32, half=True)
    sc = base.with_values({"model.closure": "newtonian", "model.viscosity": 2.0})
    ld = scene_loading(sc)
    s = balanced(solve_section(m, SceneLaw(LocalLaw.from_scene(sc)), ld))
    # G = rho g sin(theta), mu = 2 Pa s in the series; 32 x 32 half cells of the W = 2h
    # rectangle are the 32-cell mesh of the convergence test scaled: error 7e-4 there
    Q = oc.newtonian_discharge(2 * h, h, ld.G, 2.0)
    assert 2 * s.discharge == pytest.approx(Q, rel=1e-3)
    sc = base.with_values(
        {"model.closure": "bingham", "model.viscosity": 2.0, "model.yield_stress": 200.0}
    )
    law = LocalLaw.from_scene(sc)
    via_scene = balanced(solve_section(m, SceneLaw(law), ld))
    mine = balanced(solve_section(m, BinghamLaw(200.0, 2.0, law.gd_reg), ld))
    # the same regularised law written twice (the cap is not reached: tau_y/gd_r/rho = 3.6
    # m^2/s < nu_max): the same discrete solution to round-off
    assert via_scene.discharge == pytest.approx(mine.discharge, rel=1e-10)


# --- smooth (Coulomb) walls ------------------------------------------------------------------


def test_smooth_walls_jop_relation_for_mu_i() -> None:
    """Width-averaged basal friction = (rho/rho') tan(theta) - mu_w h/W (Jop et al. 2005).

    By hand from the force balance: G A = tau_b W + 2 int_0^h mu_w sigma'(y) dy when the walls
    slide everywhere, with int_0^h sigma' dy = rho' g cos(theta) h^2/2; dividing by
    rho' g cos(theta) h W gives the relation. Where the wall does not slide the Coulomb stress is
    below mu_w sigma', so the basal friction can only be larger: a bound in every case.
    """
    sc = load_scene(SCENES / "sedfoam-avalanche-mu-i.toml")
    ld = scene_loading(sc)
    law = SceneLaw(LocalLaw.from_scene(sc))
    h = sc.channel.depth
    u_r = 1e-6 * math.sqrt(sc.channel.gravity * h)  # slip velocity rounding the sign [m/s]
    tan_b = sc.material.mixture_density / sc.material.buoyant_density * math.tan(sc.channel.theta)
    # mu_w = 0: the Coulomb term vanishes, smooth walls are frictionless walls (round-off)
    m = rectangle_mesh(h, h, 8, 40, surface_grading=0.2, half=True)
    free = balanced(solve_section(m, law, ld, sidewall="frictionless"))
    s0 = balanced(
        solve_section(m, law, ld, sidewall="smooth", wall_friction=0.0, slip_regularization=u_r)
    )
    assert s0.discharge == pytest.approx(free.discharge, rel=1e-12) and s0.wall_force == 0.0
    print("\nsmooth walls, mu(I) avalanche: W/h, mu_w, q_rough < q_smooth < q_free, mu_b - Jop")
    for ratio, mu_w in ((2.0, 0.1), (5.0, 0.3), (10.0, 0.3)):
        W = ratio * h
        m = rectangle_mesh(W, h, 40, 40, surface_grading=0.2, wall_grading=0.1, half=True)
        q = {}
        for wall in ("rough", "smooth", "frictionless"):
            smooth = wall == "smooth"
            q[wall] = balanced(
                solve_section(
                    m,
                    law,
                    ld,
                    sidewall=wall,
                    wall_friction=mu_w if smooth else None,
                    slip_regularization=u_r if smooth else None,
                )
            )
        s = q["smooth"]
        mu_b = s.bed_force / (W / 2) / (ld.overburden_gradient * h)
        dev = mu_b - (tan_b - mu_w * h / W)
        print(
            f"  {ratio:4.1f} {mu_w:.2f} {q['rough'].discharge:.4e} {s.discharge:.4e} "
            f"{q['frictionless'].discharge:.4e}  {dev:+.3e}"
        )
        assert q["rough"].discharge < s.discharge < q["frictionless"].discharge
        assert dev > -1e-12  # the bound
        if ratio == 2.0:
            # mu_w h/W = 0.05 leaves tan - mu_w h/W well inside (mu_s, mu_2): the walls slide
            # everywhere but at the bed corner, so Jop's relation holds to the rounding of the
            # sign (measured 3e-10 with u_r = 1e-6 sqrt(g h), 3e-6 with 1e-4)
            assert abs(dev) < 1e-7
    with pytest.raises(ValueError, match="wall_friction = None"):
        solve_section(m, law, ld, sidewall="smooth", slip_regularization=u_r)
    with pytest.raises(ValueError, match="smooth walls only"):
        solve_section(m, law, ld, sidewall="rough", wall_friction=0.3)


def test_trapezoid_force_balance_and_bad_input() -> None:
    sc = default_scene()
    h = sc.channel.depth
    m = trapezoid_mesh(0.2, h, 45.0, 16, 16, surface_grading=0.5, half=True)
    # area by hand: (b + h cot 45) h = (0.2 + 0.1) 0.1 = 0.03 m^2 for the full section
    assert m.area == pytest.approx(0.015, rel=1e-12)
    s = balanced(solve_section(m, SceneLaw(LocalLaw.from_scene(sc)), scene_loading(sc)))
    assert 0.0 < s.wall_load_share < 1.0
    with pytest.raises(ValueError, match=r"bank_angle = 0.0 degrees: must lie in \(0, 90\]"):
        trapezoid_mesh(0.2, h, 0.0, 4, 4)
    with pytest.raises(ValueError, match="sidewall = 'sticky'"):
        solve_section(m, NewtonianLaw(1.0), Loading(1.0, 0.0, h), sidewall="sticky")
    with pytest.raises(ValueError, match="cells_z = 3: must be even"):
        rectangle_mesh(0.2, h, 3, 4)
    # wall grading: first (wall) cell / last (centre) cell of the half width as asked
    zf = np.unique(rectangle_mesh(1.0, h, 10, 2, wall_grading=0.1, half=True).points[:, 0])
    assert zf[0] == -0.5 and zf[-1] == 0.0 and zf.size == 11
    assert (zf[1] - zf[0]) / (zf[-1] - zf[-2]) == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ValueError, match="regularization = 0"):
        BinghamLaw(1.0, 1.0, 0)
