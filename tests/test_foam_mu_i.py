"""mu(I) as the second closure of the coded source, against SedFoam's 1DAvalancheMuI case.

SedFoam's regression test accepts an RMS velocity error of 0.09 (in its scaled units, about 5 % of
the surface velocity of 1.86); ours must stay under 0.5 % of the surface velocity (issue 4). The
same run is checked at the discretisation error, against the in-process solve and the law with
the fluid stress, in test_foam_accuracy.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fricoll.api import run_scene
from fricoll.core.mu_i import bagnold_flow
from fricoll.core.scene import load_scene
from fricoll.foam.environment import FoamEnvironment
from fricoll.studies.compare import compare

pytestmark = pytest.mark.openfoam

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "sedfoam-avalanche-mu-i.toml"
RMS_OVER_SURFACE_VELOCITY = 5e-3  # issue 4: under 0.5 % of the surface velocity
# Discharge against the Bagnold q (no fluid stress), measured 2026-12-16 at 100 cells: -1.0e-5
# (discretisation +3.1e-5, the 1e-7 Pa s fluid -4.1e-5); three times that.
BAGNOLD_DISCHARGE_TOL = 3e-5
DISCHARGE_LAW_TOL = 1e-4  #: q(h)/q(h/2) against 2 and 2^(5/2)


def test_sedfoam_avalanche_bagnold_profile(foam: FoamEnvironment, tmp_path: Path) -> None:
    scene = load_scene(SCENE)
    assert scene.model.closure == "mu-i" and scene.mesh.cells == 100
    summary = run_scene(scene, tmp_path / "run", progress=False, plot=False, env=foam)
    data = np.genfromtxt(tmp_path / "run" / "profile.csv", delimiter=",", names=True)
    flow = bagnold_flow(scene)
    # theory evaluated independently of the pipeline's own comparison: cell means of u(y)
    faces = np.r_[data["y_low_m"], data["y_high_m"][-1]]
    u_ref = flow.cell_means(faces)
    rms = float(np.sqrt(np.mean((data["u_foam_m_s"] - u_ref) ** 2)))
    assert flow.surface_velocity == pytest.approx(1.86, abs=0.01)  # SedFoam's scale
    assert rms < RMS_OVER_SURFACE_VELOCITY * flow.surface_velocity
    q = float(np.sum(data["u_foam_m_s"] * np.diff(faces)))
    assert q == pytest.approx(flow.discharge, rel=BAGNOLD_DISCHARGE_TOL)
    assert summary["iterations"] < 100  # full Newton steps: 11 measured


def test_compare_both_closures(foam: FoamEnvironment, tmp_path: Path) -> None:
    result = compare(load_scene(SCENE), tmp_path / "cmp", depth_factors=(1.0, 2.0))
    runs = {(r["closure"], r["depth_m"]): r for r in result["runs"]}
    assert set(runs) == {
        ("frictional-collisional", 0.5),
        ("frictional-collisional", 1.0),
        ("mu-i", 0.5),
        ("mu-i", 1.0),
    }
    # discharge laws: q ~ h for the frictional-collisional closure, q ~ h^(5/2) for mu(I)
    fc = (
        runs[("frictional-collisional", 1.0)]["discharge_foam_m2_s"]
        / runs[("frictional-collisional", 0.5)]["discharge_foam_m2_s"]
    )
    mi = runs[("mu-i", 1.0)]["discharge_foam_m2_s"] / runs[("mu-i", 0.5)]["discharge_foam_m2_s"]
    # measured 2026-12-16: 1.3e-5 and 1.2e-5 off (the fluid stress and the mesh do not scale
    # exactly with the depth); a wrong exponent in either law moves them by 1e-2 or more
    assert fc == pytest.approx(2.0, rel=DISCHARGE_LAW_TOL)
    assert mi == pytest.approx(2.0**2.5, rel=DISCHARGE_LAW_TOL)
    assert (tmp_path / "cmp" / "compare.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((tmp_path / "cmp" / "compare.json").read_text())["scene"] == SCENE.stem
