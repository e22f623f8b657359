"""OpenFOAM runs of the verification closures on the 1-D column: newtonian and bingham
against their exact films (test_viscoplastic.py) and against the in-process direct solve."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fricoll.api import run_scene
from fricoll.core.numerics import discharge_tolerance
from fricoll.core.reference import reference
from fricoll.core.scene import Scene
from fricoll.foam.environment import FoamEnvironment
from fricoll.solvers.direct import solve_direct
from strategies import film_scene

# the scene of test_viscoplastic.py: rho = 1750 kg/m^3, slope 25 deg, h = 0.01 m
TAU0 = 1750.0 * 9.81 * 0.42261826174 * 0.01  # bed stress G h [Pa]
#: max cell error on 640 cells, three times the measured one (test_viscoplastic.py)
DISCRETE = {"newtonian": 1e-5}


scene = film_scene


pytestmark = pytest.mark.openfoam

#: OpenFOAM against solve_direct on the newtonian column: both solve the same linear system;
#: measured 2026-12-16 within 2e-15 (round-off of PBiCGStab + 4 SIMPLE iterations)
SAME_EQUATIONS = 1e-10


def _run(
    s: Scene, foam: FoamEnvironment, out: Path
) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    summary = run_scene(s, out, progress=False, plot=False, env=foam)
    data = np.genfromtxt(out / "profile.csv", delimiter=",", names=True)
    faces = np.r_[data["y_low_m"], data["y_high_m"][-1]]
    return summary, faces, data["u_foam_m_s"]


def test_newtonian_column_second_order(foam: FoamEnvironment, tmp_path: Path) -> None:
    base = scene("newtonian", viscosity=1.0)
    errs = []
    for cells in (640, 320):
        s = base.replace(mesh={"cells": cells})
        summary, faces, u = _run(s, foam, tmp_path / f"n{cells}")
        um = reference(s).cell_means(faces)  # the exact film's cell means
        errs.append(float(np.max(np.abs(u - um)) / np.max(um)))
        d = solve_direct(s)
        assert np.max(np.abs(u - d.u)) < SAME_EQUATIONS * np.max(d.u)
        assert summary["iterations"] < 20  # a linear law: measured 4
    assert errs[0] < DISCRETE["newtonian"]  # discretisation error, see test_viscoplastic.py
    assert errs[1] / errs[0] == pytest.approx(4.0, rel=0.15)  # second order


def test_bingham_column_against_direct_and_film(foam: FoamEnvironment, tmp_path: Path) -> None:
    s = scene("bingham", viscosity=1.0, yield_stress=50.0)
    summary, faces, u = _run(s, foam, tmp_path / "b")
    d = solve_direct(s)
    # the stiff plug leaves simpleFoam's discharge steady only to its (raised) tolerance,
    # 1e-7 here (fricoll.core.numerics): the cells agree with the direct solve to that level
    tol = discharge_tolerance(s)
    assert np.max(np.abs(u - d.u)) < 10 * tol * np.max(d.u)
    um = reference(s).cell_means(faces)
    # against the exact film: the regularisation error, about 2 gd_r (h - h_p)/U_p = 6.2e-4
    # (gd_r = 1e-4 x bed shear rate), dominates the discretisation error (3.4e-5)
    r = reference(s)
    hp = s.channel.depth - 50.0 / (TAU0 / s.channel.depth)
    bound = 2.0 * 1e-4 * r.bed_shear_rate * (s.channel.depth - hp) / float(np.max(um))
    assert float(np.max(np.abs(u - um)) / np.max(um)) < bound
    assert summary["converged"] and math.isnan(summary["yield_excess"])  # granular only


def test_bingham_near_arrest_converges(foam: FoamEnvironment, tmp_path: Path) -> None:
    s = scene("bingham", viscosity=1.0, yield_stress=0.9 * TAU0)
    summary, _, u = _run(s, foam, tmp_path / "a")
    assert summary["converged"] and summary["iterations"] < 100  # measured 15
    d = solve_direct(s)
    assert np.max(np.abs(u - d.u)) < 10 * discharge_tolerance(s) * np.max(d.u)
