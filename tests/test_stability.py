"""Stability: the hardest cases of the ``fricoll stress`` sweep (docs/stability.md), kept small.

Every valid case must converge (no NaN, no iteration limit) to the same discharge from every
initial field (1e-6 relative), and change by at most 0.5 % for a 10x change of the
regularization; a configuration that cannot converge must raise SolverError with its
documented cause, never hang. The OpenFOAM tests are skipped on a machine without OpenFOAM,
except where FRICOLL_REQUIRE_OPENFOAM=1 or CI=true: there a missing OpenFOAM is a failure.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from fricoll.api import run_scene
from fricoll.base.errors import SolverError
from fricoll.core import numerics
from fricoll.core.scene import default_scene
from fricoll.foam.environment import FoamEnvironment
from fricoll.solvers.direct import viscous_reference
from fricoll.studies.stress import (
    INITIAL_SPREAD_TOL,
    REGULARIZATION_TOL,
    Spec,
    build_scene,
    checks,
    derive,
    plan,
)

# The hardest points of the sweep: (id, spec keywords)
HARDEST = [
    # thick, 0.25 deg above theta1, 1280 cells graded 100:1 towards the free surface
    (
        "dry-theta1+0.25-thick-1280-graded",
        dict(material="dry", slope="theta1+0.25", h_over_R=20000.0, cells=1280, grading=0.01),
    ),
    # thin, 0.25 deg below theta2, 20 uniform cells
    (
        "water-theta2-0.25-thin-20-uniform",
        dict(material="water", slope="theta2-0.25", h_over_R=20.0, cells=20, grading=1.0),
    ),
    # the narrowest window (1/(A^2 C) = 1e-6): the regularization's effect is largest here
    ("water-narrow-window", dict(material="water", slope="mid", h_over_R=200.0, A=10.0, C=1e4)),
    # 1e-4 deg above theta1 (E = 4e-6), 1280 cells graded 100:1: before the shear-rate floor
    # followed E, a 10x change of the regularization changed q by 2 %
    (
        "dry-theta1+1e-4-1280-graded",
        dict(material="dry", slope="theta1+0.0001", h_over_R=200.0, cells=1280, grading=0.01),
    ),
]


def _q(spec: Spec, out: Path, env: FoamEnvironment) -> float:
    summary = run_scene(build_scene(spec), out, progress=False, plot=False, env=env)
    assert summary["converged"] is True
    q = summary["discharge_foam_m2_s"]
    assert math.isfinite(q) and q > 0
    assert math.isfinite(summary["profile_max_rel_error_interior"])
    assert summary["iterations"] < build_scene(spec).solver.max_iterations
    return q


@pytest.mark.openfoam
@pytest.mark.parametrize("kw", [h[1] for h in HARDEST], ids=[h[0] for h in HARDEST])
def test_hardest_cases_converge_to_one_answer(
    foam: FoamEnvironment, tmp_path: Path, kw: dict
) -> None:
    q = {
        init: _q(Spec(group="test", initial=init, **kw), tmp_path / init, foam)
        for init in ("rest", "theory", "twice-theory")
    }
    spread = (max(q.values()) - min(q.values())) / q["rest"]
    assert spread <= INITIAL_SPREAD_TOL, q
    reg = Spec(group="test", **kw).regularization
    q10 = _q(Spec(group="test", regularization=10 * reg, **kw), tmp_path / "reg10", foam)
    assert abs(q10 / q["rest"] - 1) <= REGULARIZATION_TOL


@pytest.mark.openfoam
def test_round_off_bound_flow_converges(foam: FoamEnvironment, tmp_path: Path) -> None:
    # 1e-6 deg above theta1 (E = 4e-8): q is resolved to ~eps/E only, so the default discharge
    # tolerance 1e-11 was met by chance or not at all (iteration limit from every initial
    # field on this mesh before the tolerances followed E).
    kw = dict(material="dry", slope="theta1+1e-06", h_over_R=200.0, cells=20, grading=1.0)
    q = {}
    for init in ("rest", "theory", "twice-theory"):
        spec = Spec(group="test", initial=init, **kw)
        s = run_scene(build_scene(spec), tmp_path / init, progress=False, plot=False, env=foam)
        assert s["iterations"] < 100
        q[init] = s["discharge_foam_m2_s"]
    assert (max(q.values()) - min(q.values())) / q["rest"] <= INITIAL_SPREAD_TOL


@pytest.mark.openfoam
def test_thin_viscous_flow_differs_from_31_by_the_fluid_viscosity(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    # Water, h/R = 20, 0.25 deg above theta1: (31) neglects the fluid viscosity, which slows
    # this thin slow flow by about 1.2 %; the same law with the viscosity agrees to 1e-3.
    spec = Spec(
        group="test",
        material="water",
        slope="theta1+0.25",
        h_over_R=20.0,
        cells=1280,
        grading=0.01,
    )
    scene = build_scene(spec)
    s = run_scene(scene, tmp_path / "thin", progress=False, plot=False, env=foam)
    assert s["discharge_rel_error"] < -0.01
    q_visc = viscous_reference(scene).discharge
    assert abs(s["discharge_foam_m2_s"] / q_visc - 1) < 1e-3


@pytest.mark.openfoam
def test_iteration_limit_is_reported(foam: FoamEnvironment, tmp_path: Path) -> None:
    spec = Spec(group="test", material="dry", slope="theta1+0.25", h_over_R=20000.0)
    scene = build_scene(spec).replace(solver={"max_iterations": 5})
    with pytest.raises(SolverError) as info:
        run_scene(scene, tmp_path / "lim", progress=False, plot=False, env=foam)
    assert info.value.cause.startswith("not converged: iteration limit 5 reached")


@pytest.mark.openfoam
def test_run_that_never_settles_is_stopped_by_the_wall_clock(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    # Relaxation 1e-6 (U moves by 1e-6 of the way per iteration) with a 10-million-iteration
    # limit: without the wall-clock limit this would run for hours.
    scene = default_scene().replace(solver={"relaxation": 1e-6, "max_iterations": 9_999_999})
    t0 = time.perf_counter()
    with pytest.raises(SolverError) as info:
        run_scene(scene, tmp_path / "hang", progress=False, plot=False, env=foam, timeout_s=1.5)
    assert info.value.cause.startswith("timed out: simpleFoam stopped after 1.5 s")
    assert time.perf_counter() - t0 < 20
    # the case and its log are kept inside the output folder, where the error says
    err = info.value
    assert err.log is not None and err.log.is_file()
    assert tmp_path / "hang" in err.log.parents


@pytest.mark.openfoam
def test_residual_not_reached_is_reported(foam: FoamEnvironment, tmp_path: Path) -> None:
    # a discharge "steady" to 50 % after one iteration: the residual check catches it
    scene = default_scene().replace(solver={"discharge_tolerance": 0.5, "discharge_checks": 1})
    with pytest.raises(SolverError, match="discharge is steady but the Ux residual"):
        run_scene(scene, tmp_path / "res", progress=False, plot=False, env=foam)


# --- without OpenFOAM --------------------------------------------------------------------------


def test_numerics_leave_ordinary_scenes_alone() -> None:
    scene = default_scene()
    assert numerics.floor_factor(scene) == 1.0
    assert numerics.discharge_tolerance(scene) == scene.solver.discharge_tolerance
    assert numerics.residual_tolerance(scene) == scene.solver.tolerance
    for sl in ("theta1+0.25", "theta2-0.25"):
        for mat in ("dry", "water"):
            sc = build_scene(Spec(group="t", material=mat, slope=sl, h_over_R=200.0))
            assert numerics.floor_factor(sc) == 1.0
            assert numerics.discharge_tolerance(sc) == sc.solver.discharge_tolerance


def test_numerics_near_theta1() -> None:
    sc = build_scene(Spec(group="t", material="water", slope="theta1+1e-06", h_over_R=200.0))
    e = numerics.yield_excess(sc)
    assert 0 < e < 1e-7
    assert numerics.floor_factor(sc) == numerics.FLOOR_MIN_FACTOR
    tol = numerics.discharge_tolerance(sc)
    assert tol == pytest.approx(numerics.DISCHARGE_NOISE * numerics.EPS / e)
    assert tol <= numerics.MAX_DISCHARGE_TOLERANCE
    closer = build_scene(Spec(group="t", material="water", slope="theta1+1e-12", h_over_R=200.0))
    assert numerics.discharge_tolerance(closer) == numerics.MAX_DISCHARGE_TOLERANCE
    assert numerics.residual_tolerance(closer) == numerics.MAX_RESIDUAL_TOLERANCE


def test_plan_covers_the_issue_axes() -> None:
    specs = plan()
    axes = {
        "slope": {"theta1+0.25", "theta1+1", "mid", "theta2-1", "theta2-0.25"},
        "h_over_R": {20.0, 20000.0},
        "material": {"dry", "water"},
        "cells": {20, 1280},
        "grading": {1.0, 0.01},
        "regularization": {1e-5, 1e-4, 1e-3},
        "viscosity_cap": {10.0, 100.0, 1000.0},
        "initial": {"rest", "theory", "twice-theory"},
    }
    for key, wanted in axes.items():
        got = {getattr(s, key) for s in specs}
        assert all(
            any(math.isclose(w, g) if isinstance(w, float) else w == g for g in got) for w in wanted
        ), key
    assert len(plan(quick=True)) < len(specs) / 10


def test_derive_and_checks() -> None:
    base = dict(
        group="g",
        control="",
        material="dry",
        slope="mid",
        h_over_R=200.0,
        A=0.8,
        C=0.6,
        cells=160,
        grading=0.2,
        viscosity_cap=100.0,
        linearization="newton",
        outcome="converged",
        q_spread_initial="",
        q_change_reg_x10="",
        iterations=10,
        wall_time_s=0.2,
        cause="",
        as_expected=True,
    )
    rows = [
        {**base, "initial": i, "regularization": r, "discharge_foam_m2_s": q}
        for (i, r, q) in [
            ("rest", 1e-4, 1.0),
            ("theory", 1e-4, 1.0 + 1e-7),
            ("twice-theory", 1e-4, 1.0 - 1e-7),
            ("rest", 1e-3, 1.01),
        ]
    ]
    rows.append(
        {
            **base,
            "initial": "rest",
            "regularization": 1e-5,
            "outcome": "failed",
            "cause": "not converged: iteration limit 2000 reached",
            "as_expected": False,
            "discharge_foam_m2_s": "",
        }
    )
    derive(rows)
    assert rows[0]["q_spread_initial"] == pytest.approx(2e-7)
    assert rows[0]["q_change_reg_x10"] == pytest.approx(0.01)
    c = checks(rows)
    assert c["not_converged"] == 1 and c["iteration_limit"] == 1
    assert c["reg_over_tol"] == 1 and c["spread_over_tol"] == 0
