"""The benchmark: the in-process direct solver (fast, no OpenFOAM) and `fricoll bench --quick`.

The quick benchmark runs the real `fricoll run` (OpenFOAM) a dozen times. It is skipped on a
machine without OpenFOAM, except where FRICOLL_REQUIRE_OPENFOAM=1 or CI=true: there a missing
OpenFOAM is a failure. Timings are recorded by the benchmark, never asserted here.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fricoll.base.resources import example_scenes
from fricoll.core.local_law import LocalLaw
from fricoll.core.reference import reference
from fricoll.core.scene import default_scene, load_scene
from fricoll.foam.environment import FoamEnvironment
from fricoll.solvers.direct import (
    bed_shear_stress,
    profile_errors,
    replay_simple,
    solve_by_flux_inversion,
    solve_direct,
    viscous_reference,
)
from fricoll.studies.bench import CSV_COLUMNS, analyse_orders, observed_orders, read_csv

SCENES = example_scenes()  # the shipped scenes by name
# Newton stops at a relative step of 1e-14; the discrete solutions of different starts and of
# the flux inversion agree to round-off, a few 1e-15 (docs/benchmarks.md).
SAME_SOLUTION = 1e-12
# OpenFOAM and the direct solver solve the same discrete equations; OpenFOAM stops when the
# discharge is steady to 1e-11 per iteration (default discharge_tolerance).
FOAM_VS_DIRECT = 1e-9
# Discharge difference of the viscous reference (fluid viscosity kept) to eq (31) on the default
# scene: the fluid stress mu gd takes over in a layer ~0.5 mm under the free surface.
DEFAULT_MODEL_DIFFERENCE = -1.494e-3
ORDER = 1.8  # observed order of the interior L2 error (issue target)


# --- direct solver, no OpenFOAM --------------------------------------------------------------


@pytest.mark.parametrize(
    "name", ["default", "dry-sand-chute", "debris-flow", "sedfoam-avalanche-mu-i"]
)
def test_direct_newton_converges_to_the_discrete_solution(name: str) -> None:
    scene = default_scene() if name == "default" else load_scene(SCENES[name])
    for cells, grading in ((10, 1.0), (160, 0.2), (640, 1.0)):
        rest = solve_direct(scene, initial="rest", cells=cells, grading=grading)
        theory = solve_direct(scene, initial="theory", cells=cells, grading=grading)
        inv = solve_by_flux_inversion(scene, cells=cells, grading=grading)
        assert rest.u.size == cells and rest.faces.size == cells + 1
        assert rest.residual < 1e-11
        assert rest.iterations < 40  # full Newton steps: mesh-independent count from rest
        assert theory.iterations < rest.iterations
        np.testing.assert_allclose(theory.u, rest.u, rtol=SAME_SOLUTION)
        np.testing.assert_allclose(inv.u, rest.u, rtol=SAME_SOLUTION)
        # the bed stress of the discrete solution is the momentum balance rho g sin(theta) h
        law = LocalLaw.from_scene(scene)
        tau0 = float(law.driving_stress(0.0))
        assert bed_shear_stress(law, rest.u, rest.faces) == pytest.approx(tau0, rel=1e-12)


def test_direct_approaches_the_viscous_reference_at_second_order() -> None:
    scene = default_scene()
    l2 = []
    cells = (80, 160, 320, 640)
    for n in cells:
        sol = solve_direct(scene, cells=n, grading=1.0)
        vref = viscous_reference(scene, faces=sol.faces)
        err = profile_errors(sol.u, sol.faces, vref.cell_means(sol.faces), scene.channel.depth)
        l2.append(err["profile_l2_rel_error_interior"])
    assert observed_orders(list(cells), l2)["finest_pair"] >= ORDER
    fine = solve_direct(scene, cells=1280, grading=0.2)
    vref = viscous_reference(scene, faces=fine.faces)
    assert fine.discharge == pytest.approx(vref.discharge, rel=1e-6)
    err = profile_errors(fine.u, fine.faces, vref.cell_means(fine.faces), scene.channel.depth)
    assert err["profile_l2_rel_error_interior"] < 1e-6


def test_viscous_reference_is_the_fluid_viscosity_effect() -> None:
    scene = default_scene()
    q31 = reference(scene).discharge
    viscous = viscous_reference(scene)
    assert (viscous.discharge - q31) / q31 == pytest.approx(DEFAULT_MODEL_DIFFERENCE, rel=5e-3)
    # without the fluid viscosity the same law gives eq (31), up to the Coulomb regularisation
    assert viscous_reference(scene, fluid_viscosity=0.0).discharge == pytest.approx(q31, rel=1e-8)
    tiny_reg = scene.replace(solver={"regularization": 1e-9})
    assert viscous_reference(tiny_reg, fluid_viscosity=0.0).discharge == pytest.approx(
        q31, rel=1e-13
    )
    # mu(I): the Bagnold profile is the inviscid limit too (the regularisation of mu_s P,
    # 1e-4 of the bed shear rate, shifts q by 5e-8 there, where gd -> 0 at the surface)
    mu_i = load_scene(SCENES["sedfoam-avalanche-mu-i"]).replace(solver={"regularization": 1e-9})
    assert viscous_reference(mu_i, fluid_viscosity=0.0).discharge == pytest.approx(
        reference(mu_i).discharge, rel=1e-13
    )
    # the viscous law, pointwise: tau_granular + mu gd equals the driving stress
    y = np.linspace(0.0, 0.099, 50)
    law = viscous.law
    gd = viscous.shear_rate(y)
    np.testing.assert_allclose(
        law.total_stress(gd, law.sigma_eff(y)), law.driving_stress(y), rtol=1e-12
    )


def test_direct_without_fluid_viscosity_approaches_eq_30() -> None:
    scene = default_scene()
    ref = reference(scene)
    l2, dq = [], []
    for n in (160, 640):
        sol = solve_direct(scene, cells=n, grading=0.2, fluid_viscosity=0.0)
        err = profile_errors(sol.u, sol.faces, ref.cell_means(sol.faces), scene.channel.depth)
        l2.append(err["profile_l2_rel_error_interior"])
        dq.append((sol.discharge - ref.discharge) / ref.discharge)
    assert l2[1] < l2[0] / 10  # second order, no floor from the fluid viscosity
    assert l2[1] < 2e-6
    # the discharge converges at first order: the log singularity of (30) in the top cell
    assert abs(dq[1]) < abs(dq[0]) / 3
    assert abs(dq[1]) < 5e-4


def test_replay_of_the_simple_loop() -> None:
    scene = default_scene().replace(mesh={"cells": 40})
    base = replay_simple(scene)
    assert base.converged and base.iterations < 30
    direct = solve_direct(scene)
    assert base.discharge == pytest.approx(direct.discharge, rel=1e-12)
    assert replay_simple(scene.replace(solver={"initial": "theory"})).iterations < base.iterations
    # implicit under-relaxation makes the smooth modes decay like a Jacobi sweep's
    relaxed = replay_simple(scene.replace(solver={"relaxation": 0.9}))
    assert relaxed.converged and relaxed.iterations > 10 * base.iterations
    assert relaxed.discharge == pytest.approx(direct.discharge, rel=1e-8)
    capped = replay_simple(scene.replace(solver={"relaxation": 0.5, "max_iterations": 50}))
    assert not capped.converged and capped.iterations == 50


def test_observed_orders() -> None:
    o = observed_orders([10, 20, 40], [1.0, 0.25, 0.0625])
    assert o["pairwise"] == pytest.approx([2.0, 2.0])
    assert o["finest_pair"] == pytest.approx(2.0) and o["fit_last3"] == pytest.approx(2.0)
    assert math.isnan(observed_orders([10], [1.0])["finest_pair"])


# --- the quick benchmark with OpenFOAM -------------------------------------------------------


@pytest.fixture(scope="module")
def quick_bench(foam: FoamEnvironment, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from fricoll.cli.main import main

    out = tmp_path_factory.mktemp("bench")
    assert main(["bench", "--quick", "--out", str(out)]) == 0
    return out


@pytest.mark.openfoam
def test_quick_bench_outputs(quick_bench: Path) -> None:
    with (quick_bench / "bench.csv").open() as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames is not None
        assert set(CSV_COLUMNS) <= set(reader.fieldnames)
        rows = list(reader)
    methods = {r["method"] for r in rows}
    assert methods == {"openfoam", "direct", "analytic"}
    foam_rows = [r for r in rows if r["method"] == "openfoam"]
    assert len({r["scene"] for r in foam_rows}) >= 3
    for r in foam_rows:
        assert r["converged"] == "true", r
        assert int(r["iterations"]) > 0
        for col in (
            "total_wall_time_s",
            "solver_wall_time_s",
            "discharge_rel_error",
            "profile_max_rel_error_interior",
            "profile_l2_rel_error_interior",
            "bed_shear_stress_rel_error",
            "discharge_rel_error_viscous",
            "profile_l2_rel_error_interior_viscous",
        ):
            assert math.isfinite(float(r[col])), (col, r)
        # the same discrete equations: OpenFOAM and the direct solver agree
        assert float(r["direct_max_rel_diff"]) < FOAM_VS_DIRECT, r
        # and the in-process replay of the SIMPLE loop needs as many iterations
        assert r["replay_converged"] == "true"
        assert int(r["replay_iterations"]) == int(r["iterations"]), r
        assert abs(float(r["bed_shear_stress_rel_error"])) < 1e-8
    for png in ("pareto.png", "convergence.png"):
        assert (quick_bench / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.openfoam
def test_replot_from_the_csv(quick_bench: Path, tmp_path: Path) -> None:
    from fricoll.cli.main import main

    rows = read_csv(quick_bench / "bench.csv")
    assert {r["method"] for r in rows} == {"openfoam", "direct", "analytic"}
    assert all(isinstance(r["converged"], bool) for r in rows)
    # the orders computed again from the CSV are those of bench.json
    info = json.loads((quick_bench / "bench.json").read_text())
    again = analyse_orders(rows)
    assert set(again) == set(info["observed_orders"])
    for key, metrics in again.items():
        for m, o in metrics.items():
            assert o["cells"] == info["observed_orders"][key][m]["cells"]
            np.testing.assert_allclose(
                o["errors"], info["observed_orders"][key][m]["errors"], rtol=1e-15
            )
    out = tmp_path / "replot"
    assert main(["bench", "--replot", str(quick_bench / "bench.csv"), "--out", str(out)]) == 0
    for png in ("pareto.png", "convergence.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.openfoam
def test_quick_bench_orders_and_report(quick_bench: Path) -> None:
    info = json.loads((quick_bench / "bench.json").read_text())
    name = default_scene().name
    orders = info["observed_orders"][f"{name}|openfoam|grading=1"]
    assert orders["profile_l2_rel_error_interior_viscous"]["finest_pair"] >= ORDER
    assert len(orders["profile_l2_rel_error_interior_viscous"]["cells"]) >= 4
    # recorded, not asserted: the timing breakdown, overhead ratios and the targets
    for key in ("machine", "breakdown", "overhead", "targets", "recommendation"):
        assert key in info
    for key in ("python_start_s", "fricoll_imports_s", "fricoll_run", "simpleFoam_phases"):
        assert key in info["breakdown"]
    assert set(info["targets"]) == {"wall_time", "discharge", "iterations", "order"}
    assert info["targets"]["discharge"]["model_difference_rel"] == pytest.approx(
        DEFAULT_MODEL_DIFFERENCE, rel=5e-3
    )
    assert info["targets"]["order"]["met"] is True
