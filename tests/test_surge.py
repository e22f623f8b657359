"""The uniform free-surface scenario (issue 8, scenario 1): interFoam, the suspension under air
in a periodic inclined box, released from rest, with the granular stress computed from the
solved pressure. It must settle to the steady solution of the analytic core.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fricoll.api import load_scene, run
from fricoll.base.errors import SceneError
from fricoll.core.reference import reference
from fricoll.core.scene import parse_scene, scene_to_toml
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import latest_time, read_vector_field
from fricoll.foam.surge import DIFFUSION_NUMBER, SPINUP_TIMES, plan_uniform, write_uniform_case

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "scenes" / "uniform-free-surface.toml"
FRICOLL = str(Path(sys.executable).parent / "fricoll")
PNG = b"\x89PNG\r\n\x1a\n"


def _data(**scenario: object) -> dict:
    d = tomllib.loads(SCENE.read_text())
    d["scenario"] = {"kind": "uniform", **scenario}
    return d


def test_steady_scenes_have_no_scenario_table() -> None:
    s = load_scene("glass-beads-water")
    assert "scenario" not in s.to_dict()
    assert "[scenario]" not in scene_to_toml(s)
    assert not s.scenario.active


@pytest.mark.parametrize(
    ("scenario", "words"),
    [
        ({"kind": "avalanche"}, ["[scenario] kind = 'avalanche'", "uniform | collapse | flume"]),
        ({"kind": "collapse"}, ["[channel] slope = 25.0", "0 with [scenario] kind = 'collapse'"]),
        ({"air_height": 0.01, "kind": None}, []),
        ({"cells_depth": 2}, ["[scenario] cells_depth = 2", "cells across"]),
        ({"air_height": -1.0}, ["[scenario] air_height = -1.0"]),
        ({"max_courant": 5.0}, ["[scenario] max_courant = 5.0", "interface smears"]),
        ({"bogus": 1}, ["[scenario] bogus", "unknown key"]),
    ],
)
def test_bad_scenario_keys_are_refused_with_the_key(scenario: dict, words: list[str]) -> None:
    d = tomllib.loads(SCENE.read_text())
    d["scenario"] = {k: v for k, v in {"kind": "uniform", **scenario}.items() if v is not None}
    if "kind" not in scenario or scenario["kind"] is not None:
        with pytest.raises(SceneError) as err:
            parse_scene(d, source="s.toml")
        for w in words:
            assert w in str(err.value)
    else:  # kind missing: every given key is named
        with pytest.raises(SceneError, match=r"\[scenario\] air_height = 0.01.*kind: missing"):
            parse_scene(d, source="s.toml")


def test_a_scenario_is_a_long_section_not_a_cross_section() -> None:
    d = _data()
    d["channel"]["width"] = 0.2
    with pytest.raises(SceneError, match=r"\[channel\] width = 0.2: allowed no cross-section"):
        parse_scene(d)


def test_scenario_outside_the_steady_window_is_refused() -> None:
    d = _data()
    d["channel"]["slope"] = 10.0
    with pytest.raises(SceneError, match="immature sliding"):
        parse_scene(d)


def test_plan_follows_the_time_step_rule() -> None:
    sc = parse_scene(_data())
    ref = reference(sc)
    plan = plan_uniform(sc, ref)
    h = sc.channel.depth
    assert plan.dy == pytest.approx(h / 120)
    assert plan.cells_y * plan.dy == pytest.approx(plan.box_height)
    assert plan.box_height - h == pytest.approx(0.025, abs=plan.dy)
    # the diffusion limit of the lagged viscosity: nu_bed dt/dy^2 = DIFFUSION_NUMBER
    assert ref.bed_viscosity * plan.max_delta_t / plan.dy**2 == pytest.approx(DIFFUSION_NUMBER)
    assert plan.end_time == pytest.approx(SPINUP_TIMES * h * h / ref.bed_viscosity)
    assert sc.solver.viscosity_cap == 10.0  # the scenario default
    m = sc.material
    assert plan.pressure_surface == pytest.approx(
        1.2 * sc.channel.gravity * math.cos(sc.channel.theta) * (plan.box_height - h)
    )
    assert m.buoyant_density > 0


def test_case_is_an_interfoam_case_with_the_same_cpp(tmp_path: Path) -> None:
    from fricoll.foam.case import coded_source

    sc = parse_scene(_data())
    case = write_uniform_case(sc, tmp_path / "case", plan_uniform(sc))
    control = (case / "system" / "controlDict").read_text()
    assert "application     interFoam;" in control
    for f in (
        "0.orig/alpha.suspension",
        "0.orig/p_rgh",
        "constant/g",
        "constant/hRef",
        "system/setFieldsDict",
        "Allrun",
        "Allclean",
    ):
        assert (case / f).exists(), f
    assert not (case / "0").exists()  # Allrun restores it from 0.orig, as damBreak does
    code = (case / "system" / "granularStressCode").read_text()
    assert code == coded_source().dictionary()  # one C++ text for every scene and solver
    options = (case / "system" / "fvOptions").read_text()
    assert "normalStress            pressure;" in options
    meta = json.loads((case / "fricoll-case.json").read_text())
    assert meta["kind"] == "uniform" and meta["code_sha1"] == coded_source().sha1


def _check_settled(summary: dict, out: Path) -> None:
    for key in (
        "completed",
        "simulated_time_s",
        "time_steps",
        "max_courant",
        "mass_rel_error",
        "wall_time_s",
        "cells",
        "discharge_foam_m2_s",
    ):
        assert key in summary, key
    assert summary["completed"] is True
    assert abs(summary["discharge_rel_error"]) < 0.01  # issue 8: within 1 %
    assert summary["profile_max_rel_error_interior"] < 0.02  # within 2 %
    assert abs(summary["mass_rel_error"]) < 1e-6
    assert summary["alpha_min"] >= -1e-6 and summary["alpha_max"] <= 1 + 1e-6
    assert abs(summary["discharge_drift_last_tenth"]) < 1e-3  # steady
    assert abs(summary["surface_height_rel_error"]) < 1e-6
    assert summary["discharge_fields_m2_s"] == pytest.approx(summary["discharge_foam_m2_s"])
    prof = pd.read_csv(out / "profile.csv")
    assert len(prof) == summary["cells_depth"]
    hist = pd.read_csv(out / "history.csv")
    assert list(hist.columns) == ["t_s", "discharge_m2_s", "volume_m3"]
    assert len(hist) == summary["time_steps"]
    assert hist["t_s"].iloc[-1] == pytest.approx(summary["simulated_time_s"])
    dep = pd.read_csv(out / "deposit.csv")
    assert list(dep.columns) == ["x_m", "thickness_m"]


@pytest.mark.openfoam
def test_shipped_uniform_scenario_settles_to_the_log_profile(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """The shipped scene (frictional-collisional), through the CLI, with the pictures."""
    out = tmp_path / "run"
    done = subprocess.run(
        [FRICOLL, "run", str(SCENE), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr
    assert "uniform free-surface scenario" in done.stdout
    summary = json.loads((out / "summary.json").read_text())
    _check_settled(summary, out)
    assert (out / "final.png").read_bytes()[:8] == PNG
    gif = (out / "animation.gif").read_bytes()
    assert gif[:6] == b"GIF89a"
    from PIL import Image

    with Image.open(out / "animation.gif") as im:
        assert im.n_frames >= 20


@pytest.mark.openfoam
def test_mu_i_uniform_scenario_settles_to_the_bagnold_profile(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    d = tomllib.loads((REPO / "scenes" / "sedfoam-avalanche-mu-i.toml").read_text())
    d["scenario"] = {"kind": "uniform", "cells_depth": 60}
    out = tmp_path / "mui"
    result = run(parse_scene(d), out, env=foam, plot=False)
    _check_settled(result.summary, out)


@pytest.mark.openfoam
def test_uniform_case_reruns_by_hand_as_an_ordinary_user(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """./Allclean && ./Allrun (restore0Dir, blockMesh, setFields, interFoam) as the solver
    account gives the fricoll run's velocity bit for bit, without compiling."""
    if foam.account is None:
        pytest.skip("needs the solver account (run as root)")
    sc = parse_scene(_data(cells_depth=40))
    out = tmp_path / "run"
    result = run(sc, out, env=foam, plot=False)
    u_fricoll = read_vector_field(latest_time(result.case) / "U")
    work = foam.new_work_case("byhand")
    assert work is not None
    try:
        subprocess.run(["cp", "-r", f"{result.case}/.", str(work)], check=True)
        foam.hand_over(work)
        bashrc = json.loads((result.case / "fricoll-case.json").read_text())["environment"]
        script = f"{bashrc} >/dev/null 2>&1; cd {work} && ./Allclean && ./Allrun"
        subprocess.run(
            ["/usr/sbin/runuser", "-u", foam.account, "--", "bash", "-c", script],
            check=True,
            capture_output=True,
        )
        log = (work / "log.interFoam").read_text()
        assert "Compiling" not in log and "wmake" not in log
        assert np.array_equal(read_vector_field(latest_time(work) / "U"), u_fricoll)
    finally:
        foam.discard(work)


@pytest.mark.openfoam
def test_parallel_is_refused_for_the_periodic_column(foam: FoamEnvironment, tmp_path: Path):
    with pytest.raises(ValueError, match="parallel = 2: allowed 1 for the uniform scenario"):
        run(SCENE, tmp_path / "p", env=foam, parallel=2)


def test_a_run_away_that_reached_its_end_is_refused(tmp_path: Path) -> None:
    """check_settled on the numbers of a run away (docs/stability.md: it 'completed' with alpha
    at 2.9 and the Courant number at 1e5) and of a settled run."""
    from types import SimpleNamespace

    from fricoll.base.errors import SolverError
    from fricoll.foam.surge import InterMonitor, check_settled

    solve = SimpleNamespace(command=["interFoam"], log=tmp_path / "log", tail="")
    good = InterMonitor(1.0, 1.0, times=[0.5, 0.9, 1.0], discharges=[0.9, 1.0, 1.0])
    good.alpha_min, good.alpha_max, good.max_courant = 0.0, 1.0, 1e-4
    check_settled(good, solve, tmp_path)
    bad = InterMonitor(1.0, 1.0, times=[0.5, 0.9, 1.0], discharges=[0.9, 1.0, -1.1])
    bad.alpha_min, bad.alpha_max, bad.max_courant = 0.0, 2.9, 1e5
    with pytest.raises(SolverError) as err:
        check_settled(bad, solve, tmp_path)
    msg = str(err.value)
    assert "alpha.suspension reached [0, 2.9]" in msg and "Courant number reached 1e+05" in msg
    assert "still changes by" in msg


def test_the_courant_guard_allows_a_step_stretched_to_a_frame_not_a_burst() -> None:
    """A limit of 0.5 (the default) is refused past 1; 0.9, which adjustableRunTime stretched
    to 1.006 and 1.06 before frames on the flume (docs/stability.md), past 1.35 only, so that
    the wedge's bursts (1.4 to 3.6) still are."""
    from fricoll.foam.interfoam import InterMonitor, bound_problems, courant_allowed

    assert courant_allowed(0.5) == 1.0 and courant_allowed(0.9) == pytest.approx(1.35)

    def problems(limit: float, reached: float) -> list[str]:
        m = InterMonitor(1.0, 1.0, courant_limit=limit)
        m.alpha_min, m.alpha_max, m.max_courant = 0.0, 1.0, reached
        return bound_problems(m)

    assert problems(0.5, 0.86) == [] and problems(0.9, 1.06) == []
    assert "reached 1.01 (> 1, interFoam's control lost)" in problems(0.5, 1.01)[0]
    assert "reached 1.43 (> 1.35, 1.5 x max_courant 0.9" in problems(0.9, 1.43)[0]
    assert problems(0.0, 1.01) != []  # a limit not known: 1


@pytest.mark.openfoam
def test_too_large_a_time_step_is_a_failed_run_with_its_case(
    foam: FoamEnvironment, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """8x the time step's diffusion number ran away in the stress sweep but 'completed':
    now it is a SolverError that names the cause, with the case kept."""
    import fricoll.foam.surge as surge
    from fricoll.base.errors import SolverError

    monkeypatch.setattr(surge, "DIFFUSION_NUMBER", 320.0)
    with pytest.raises(SolverError, match="diverged") as err:
        run(parse_scene(_data(cells_depth=60)), tmp_path / "away", env=foam, plot=False)
    assert (err.value.case / "system" / "controlDict").exists()
