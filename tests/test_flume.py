"""The debris-flow surge down a flume (issue 8, scenario 3): interFoam on a long-section unrolled
along the USGS flume's bed, the granular stress from the solved pressure with the sidewalls'
Coulomb friction width-averaged.

Asserted here: the scene rules and defaults, the geometry of the unrolled bed (the bend, the
column map, the released wedge and its hydrostatic p_rgh), the case's dictionaries, and a real
run of a short, coarse flume: bounded, its gauges' records consistent with its own fields and
summary, its outputs written. The calibration against the flume's front speeds is a study
(scripts/flume-study.py, docs/model.md section 14), not a test.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from fricoll.api import load_scene, run
from fricoll.base.errors import FricollError, SceneError
from fricoll.core.scene import parse_scene
from fricoll.foam.case import coded_source
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.fields import read_field, time_dirs
from fricoll.foam.flume import (
    arrival_times,
    bed_layer_depth,
    cell_centres,
    corrector_check,
    expected_time_step,
    gauge_functions,
    gauge_rows,
    graded_rows,
    initial_p_rgh,
    plan_flume,
    pressure_correctors,
    read_gauges,
    thickness,
    wedge_top,
    write_flume_case,
)

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "scenes" / "usgs-flume.toml"
PNG = b"\x89PNG\r\n\x1a\n"


def _data() -> dict:
    return tomllib.loads(SCENE.read_text())


def _small(**scenario: object) -> dict:
    """A short, coarse flume that a test can run: 14 m at 31 deg onto 20 m of pad."""
    d = _data()
    d["name"] = "flume-small"
    d["scenario"].update(
        {
            "channel_length": 14.0,
            "pad_length": 20.0,
            "gauges": [4.0, 9.0],
            "cell_height": 0.05,
            "cell_size": 0.25,
            "end_time": 2.5,
            **scenario,
        }
    )
    return d


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"channel": {"width": None}}, ["[channel] width: missing", "flume"]),
        ({"channel": {"wall_friction": None}}, ["[channel] wall_friction: missing"]),
        ({"channel": {"slope": 1.0}}, ["[channel] slope = 1.0", "> [scenario] pad_slope = 2"]),
        ({"scenario": {"domain_height": 1.0}}, ["[scenario] domain_height = 1.0", "under air"]),
        ({"scenario": {"gauges": [32.0, 20.0]}}, ["[scenario] gauges", "increasing"]),
        ({"scenario": {"gauges": [94.0]}}, ["[scenario] gauges = [94.0]", "straight slope"]),
        ({"scenario": {"bend_radius": 1.0}}, ["[scenario] bend_radius = 1.0", "radius"]),
        ({"scenario": {"cell_height": 0.2}}, ["[scenario] cell_height = 0.2", "4 cells"]),
        ({"scenario": {"column_length": 1.0}}, ["[scenario] column_length", "only with kind"]),
        ({"channel": {"sidewall": "smooth"}}, ["[channel] sidewall", "width-averaged"]),
    ],
)
def test_bad_flume_scenes_are_refused_with_the_key(change: dict, words: list[str]) -> None:
    d = _data()
    for table, values in change.items():
        for k, v in values.items():
            if v is None:
                del d[table][k]
            else:
                d[table][k] = v
    with pytest.raises(SceneError) as err:
        parse_scene(d, source="f.toml")
    for w in words:
        assert w in str(err.value)


def test_shipped_scene_is_the_usgs_flume() -> None:
    s = load_scene(SCENE)
    sc, ch = s.scenario, s.channel
    assert sc.kind == "flume" and ch.slope == 31.0 and ch.width == 2.0
    assert sc.channel_length == 95.0 and sc.pad_slope == 2.0 and sc.gauges == (32.0, 66.0, 90.0)
    plan = plan_flume(s)
    assert plan.release_volume == pytest.approx(10.0, rel=1e-3)  # about 10 m^3
    assert sc.cell_height == pytest.approx(ch.depth / 64, rel=1e-2)
    assert plan.rows.sum() == pytest.approx(sc.domain_height)
    assert plan.rows[: plan.rows_fine].sum() == pytest.approx(sc.fine_height)
    t_slide = math.sqrt(2 * 95.0 / (9.81 * math.sin(math.radians(31.0))))
    assert plan.end_time == pytest.approx(3 * t_slide)


def test_graded_rows_fill_the_domain_and_grow_smoothly() -> None:
    rows, n_fine, expansion = graded_rows(0.5, 0.025, 2.0)
    assert n_fine == 20 and np.allclose(rows[:20], 0.025)
    assert rows.sum() == pytest.approx(2.0)
    ratios = rows[21:] / rows[20:-1]
    assert np.allclose(ratios, ratios[0]) and 1.0 < ratios[0] < 1.3
    assert expansion == pytest.approx(rows[-1] / rows[20])
    assert rows[20] / rows[19] == pytest.approx(ratios[0], rel=1e-6)  # no jump at the layer


def test_unrolled_bed_keeps_the_bend_and_the_distances() -> None:
    plan = plan_flume(load_scene(SCENE))
    setback = plan.radius * math.tan(math.radians(29.0) / 2)
    assert plan.setback == pytest.approx(setback)
    assert plan.bend_end - plan.bend_start == pytest.approx(plan.radius * math.radians(29.0))
    # along the nominal bed: the gauges where they are; the pad's end pad_length past the break
    assert plan.polyline_distance(32.0) == pytest.approx(32.0)
    assert plan.polyline_distance(plan.bed_end) == pytest.approx(95.0 + plan.pad_length)
    assert plan.polyline_distance(plan.bend_end) == pytest.approx(95.0 + setback)
    assert plan.slope_profile() == ((plan.bend_start, 31.0), (plan.bend_end, 2.0))
    edges = plan.column_edges()
    for g, col in zip(plan.gauges, plan.gauge_columns(), strict=True):
        assert edges[col] <= g < edges[col + 1]


def test_cell_map_and_thickness_follow_blockmesh_order() -> None:
    plan = plan_flume(parse_scene(_small(), source="s.toml"))
    index = plan.cell_index()
    assert index.shape == (len(plan.rows), plan.cells_along)
    assert sorted(index.ravel()) == list(range(plan.cells))
    assert index[0, 1] == 1 and index[1, 0] == plan.cells_along  # x fastest, then y
    alpha = np.zeros(plan.cells)
    alpha[index[:3, 5]] = 1.0
    alpha[index[3, 5]] = 0.5
    th = thickness(alpha, plan, index)
    assert th[5] == pytest.approx(plan.rows[:3].sum() + 0.5 * plan.rows[3])
    assert th.sum() == pytest.approx(th[5])


def test_released_wedge_and_its_hydrostatic_pressure() -> None:
    s = parse_scene(_small(), source="s.toml")
    plan = plan_flume(s)
    x = np.array([-6.0, -3.0, 0.0, 0.1])
    np.testing.assert_allclose(wedge_top(plan, x), [0.0, 1.667 / 2, 1.667, 0.0])
    xy = cell_centres(plan)
    p = initial_p_rgh(s, plan)
    inside = p < 0
    assert np.all(xy[inside, 0] <= 0.0) and np.all(xy[inside, 1] <= wedge_top(plan, xy[inside, 0]))
    # p = p_rgh + rho g_n (H - y) is the weight of the wedge above plus the still air's
    g_n = 9.81 * math.cos(math.radians(31.0))
    rho = s.material.mixture_density
    k = int(np.argmin(np.where(inside, xy[:, 1], np.inf)))  # a bed cell of the wedge
    top = wedge_top(plan, xy[k, 0])
    p_cell = p[k] + rho * g_n * (plan.height - xy[k, 1])
    assert p_cell == pytest.approx(rho * g_n * (top - xy[k, 1]) + 1.2 * g_n * (plan.height - top))
    area = float(np.sum(inside) and (np.diff(plan.column_edges())[0] * plan.rows[0]))
    assert area > 0


def test_case_is_an_interfoam_case_with_gauges_and_the_same_cpp(tmp_path: Path) -> None:
    s = parse_scene(_small(), source="s.toml")
    plan = plan_flume(s)
    case = write_flume_case(s, tmp_path / "f", plan)
    values = (case / "system" / "sceneValues").read_text()
    assert f"cellsAlong              {plan.cells_along};" in values
    assert "bedSlopeAngle           (31.0 2.0);" in values
    assert "sideWallFriction        0.4;" in values and "channelWidth            2.0;" in values
    topo = (case / "system" / "topoSetDict").read_text()
    functions = (case / "system" / "gaugeFunctions").read_text()
    assert functions == gauge_functions(plan)
    for g in plan.gauges:  # one probe per row of the gauge's column
        assert functions.count(f"// gauge {g:g} m") == gauge_rows(plan)
    assert "action  subset;" in topo and "type            probes;" in functions
    assert "alphaPhi0.suspension" in functions and "name            outlet;" in functions
    assert "nonuniform List<scalar>" in (case / "0.orig" / "p_rgh").read_text()
    assert "runApplication topoSet" in (case / "Allrun").read_text()
    code = (case / "system" / "granularStressCode").read_text()
    assert code == coded_source().dictionary()  # one C++ text for every scene and solver
    meta = json.loads((case / "fricoll-case.json").read_text())
    assert meta["kind"] == "flume" and "theory_discharge_m2_s" not in meta


def test_pressure_correctors_grow_with_the_time_step_over_the_bed_cells_height_squared(
    tmp_path: Path,
) -> None:
    # 4 correctors per 1.8 ms of the expected step (max_courant cell_size / 35 m/s, at most
    # 10 ms) on bed cells h_g/64, the step scaled by (h_g/64 / cell_height)^2: the shipped
    # mesh (0.26 m x h_g/64) gets 8; the stress sweep's base (0.52 m) 16, where 4 made the
    # front 6 % too fast against 32; h_g/128 (where 4 blew the wedge up) 4 x 17
    s = load_scene(SCENE)
    h = s.channel.depth
    assert plan_flume(s).correctors == 8
    assert expected_time_step(0.26, 0.5) == pytest.approx(0.26 * 0.5 / 35.0)
    assert expected_time_step(2.0, 0.5) == 0.01  # maxDeltaT
    base = 20 * h / 64
    assert [pressure_correctors(h / n, h, base, 0.5) for n in (32, 64, 128)] == [4, 16, 68]
    assert [pressure_correctors(h / 64, h, base * f, 0.5) for f in (0.25, 0.5, 2.0)] == [4, 8, 24]
    assert [pressure_correctors(h / 64, h, base, co) for co in (0.25, 0.9)] == [8, 24]
    fine = parse_scene(_small(cell_height=h / 128), source="s.toml")
    plan = plan_flume(fine)
    dt = 0.5 * plan.cell_size / 35.0
    assert plan.correctors == 4 * round(dt * 4.0 / 1.8e-3)
    values = (write_flume_case(fine, tmp_path / "f", plan) / "system" / "sceneValues").read_text()
    assert f"nCorrectors             {plan.correctors};" in values


def test_scene_sets_the_correctors_and_a_run_slower_than_the_rule_warns() -> None:
    chosen = parse_scene(_small(pressure_correctors=12), source="s.toml")
    assert plan_flume(chosen).correctors == 12
    with pytest.raises(SceneError, match=r"pressure_correctors = 0: allowed .*1"):
        parse_scene(_small(pressure_correctors=0), source="s.toml")
    collapse = tomllib.loads((REPO / "scenes" / "column-collapse.toml").read_text())
    collapse["scenario"]["pressure_correctors"] = 8
    with pytest.raises(SceneError, match=r"pressure_correctors.*only with kind = 'flume'"):
        parse_scene(collapse, source="c.toml")
    shipped = load_scene(SCENE)
    plan = plan_flume(shipped)  # 8 correctors for 0.5 x 0.26 m / 35 m/s = 3.7 ms
    expected = 0.5 * plan.cell_size / 35.0
    as_planned = corrector_check(plan, shipped, 5000, 5000 * expected)
    assert as_planned["warnings"] == []
    assert as_planned["pressure_correctors_for_mean_step"] == plan.correctors
    assert as_planned["time_step_expected_s"] == pytest.approx(expected)
    slow_air = corrector_check(plan, shipped, 1000, 1000 * 2.5 * expected)
    assert slow_air["pressure_correctors_for_mean_step"] == 4 * round(2.5 * expected / 1.8e-3)
    (warning,) = slow_air["warnings"]
    set_by_hand = shipped.with_values({"scenario.pressure_correctors": plan.correctors})
    assert "pressure_correctors = 20" in warning and "8 correctors" in warning
    assert corrector_check(plan, set_by_hand, 1000, 1000 * 2.5 * expected)["warnings"] == []
    # within STEP_SLACK (1.25) of the expected step: no warning; past it: the rule's 12
    assert corrector_check(plan, shipped, 1000, 1000 * 1.2 * expected)["warnings"] == []
    assert "= 12 " in corrector_check(plan, shipped, 1000, 1000 * 1.3 * expected)["warnings"][0]


def test_gauge_depth_is_the_layer_on_the_bed_not_the_spray_above() -> None:
    rows = np.array([0.1, 0.1, 0.1, 0.2])
    alpha = np.array(
        [
            [1.0, 1.0, 0.3, 0.0],  # two full rows and a partial one
            [1.0, 0.6, 0.0, 0.4],  # a cloud above the flow is not counted
            [0.2, 1.0, 1.0, 1.0],  # air under the flow: only the bed row's 0.2
            [1.0, 1.0, 1.0, 1.0],  # the whole column
        ]
    )
    np.testing.assert_allclose(bed_layer_depth(alpha, rows), [0.23, 0.2, 0.02, 0.5])


def test_front_arrives_when_a_gauge_holds_a_bed_cell() -> None:
    plan = plan_flume(parse_scene(_small(), source="s.toml"))
    dn = plan.rows[0]
    t = np.array([0.0, 1.0, 2.0, 0.0, 1.0, 2.0])
    gauges = {
        "t_s": t,
        "x_m": np.array([4.0] * 3 + [9.0] * 3),
        "depth_m": np.array([0.0, 0.99 * dn, dn, 0.0, 0.0, 0.5 * dn]),
    }
    assert arrival_times(gauges, plan) == [2.0, None]


@pytest.fixture(scope="module")
def small_run(foam: FoamEnvironment, tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    root = tmp_path_factory.mktemp("flume")
    return run(_small(), root / "out", env=foam, progress=False), root / "out"


@pytest.mark.openfoam
def test_small_flume_runs_bounded_and_its_gauges_see_the_surge(
    small_run: tuple[Any, Path],
) -> None:
    """A real run: bounded, the surge reaches both gauges in order, and the summary agrees
    with its own gauges.csv, front.csv and deposit.csv."""
    res, out = small_run
    s = json.loads((out / "summary.json").read_text())
    assert s == json.loads(json.dumps(res.summary))
    assert s["completed"] and s["kind"] == "flume"
    assert s["simulated_time_s"] == pytest.approx(2.5, rel=1e-9)
    assert s["alpha_min"] > -1e-3 and s["alpha_max"] < 1 + 1e-3 and s["max_courant"] <= 1.0
    assert not s["reached_domain_end"] and abs(s["mass_rel_error"]) < 1e-6
    t1, t2 = s["front_arrival_s"]
    assert 0 < t1 < t2 < 2.5
    assert s["front_speed_m_s"] == pytest.approx((9.0 - 4.0) / (t2 - t1))
    assert s["time_step_mean_s"] == pytest.approx(2.5 / s["time_steps"], rel=1e-9)
    assert s["front_body_final_m"] <= s["front_final_m"]
    assert s["runout_body_m"] == pytest.approx(s["front_body_final_m"] - 14.0)
    assert s["time_step_expected_s"] == pytest.approx(min(0.01, 0.5 * 0.25 / 35.0))
    assert isinstance(s["warnings"], list)
    # a frictionless block from rest would be faster; the surge is slower but moving
    assert 0.5 < s["front_speed_m_s"] < math.sqrt(2 * 9.81 * math.sin(math.radians(31)) * 9.0)
    gauges = pd.read_csv(out / "gauges.csv")
    assert list(gauges.columns) == ["t_s", "x_m", "depth_m"]
    assert set(gauges["x_m"]) == {4.0, 9.0}
    first = gauges[gauges["x_m"] == 4.0]
    assert first["depth_m"].max() == pytest.approx(s["peak_depth_m"][0])
    arrived = first[first["depth_m"] >= s["cell_height_m"]]["t_s"].iloc[0]
    assert arrived == pytest.approx(t1)
    front = pd.read_csv(out / "front.csv")
    assert list(front.columns) == ["t_s", "x_front_m"]
    assert front["x_front_m"].iloc[0] == pytest.approx(0.0, abs=s["cell_size_m"])
    assert front["x_front_m"].iloc[-1] > 9.0  # past the second gauge by the end
    deposit = pd.read_csv(out / "deposit.csv")
    assert list(deposit.columns) == ["x_m", "thickness_m"]
    area = float((deposit["thickness_m"] * s["cell_size_m"]).sum())
    # the suspension in the domain: the released area (as meshed) and the change measured
    released = s["release_volume_m3"] / s["channel_width_m"]
    assert area == pytest.approx(released * (1 + s["mass_rel_error"]), rel=0.05)
    for name in ("final.png", "animation.gif"):
        assert (out / name).stat().st_size > 1000
    assert (out / "final.png").read_bytes()[:8] == PNG
    assert (out / "case" / "Allrun").stat().st_mode & 0o111


def test_seed_theory_needs_follow_eqs_31_and_33() -> None:
    """A for a speed gives that speed back through V (eq 31); at the largest frictional-
    collisional A the slope is theta2 (eq 33); the USGS flume needs far more than that."""
    from fricoll.core import theory as th
    from fricoll.foam.flume import seed_theory_needs

    s = load_scene(SCENE)
    m, ch = s.material, s.channel
    ratio = m.buoyant_density / m.mixture_density
    k = s.friction_coefficient
    needs = seed_theory_needs(s, 7.5)
    a = needs["seed_theory_A_for_front_speed"]
    assert th.velocity_scale(a, m.radius, ch.gravity, ch.theta, k, ratio) == pytest.approx(7.5)
    a_max = needs["seed_theory_A_max_frictional_collisional"]
    _, tan2 = th.critical_tangents(ratio, a_max, s.model.C, k)
    assert float(tan2) == pytest.approx(math.tan(ch.theta))
    assert needs["seed_theory_A_for_published_speed"] > 50 * a_max  # far into splashing
    assert needs["seed_theory_max_mean_velocity_m_s"] < 0.5
    assert seed_theory_needs(s, None)["seed_theory_A_for_front_speed"] is None


@pytest.mark.openfoam
def test_parallel_flume_gives_the_serial_surge(
    foam: FoamEnvironment, small_run: tuple[Any, Path], tmp_path: Path
) -> None:
    """--parallel 2: strips along the bed; the gauges see the same surge as the serial run
    (the decomposed linear solvers differ, so to a few time steps, not bit for bit)."""
    res, _ = small_run
    s1 = res.summary
    s2 = run(_small(), tmp_path / "par", env=foam, progress=False, plot=False, parallel=2).summary
    assert s2["parallel"] == 2 and s2["completed"] and abs(s2["mass_rel_error"]) < 1e-6
    dt = s1["simulated_time_s"] / s1["time_steps"]
    for a, b in zip(s1["front_arrival_s"], s2["front_arrival_s"], strict=True):
        assert b == pytest.approx(a, abs=5 * dt)
    assert s2["front_final_m"] == pytest.approx(s1["front_final_m"], abs=2 * s1["cell_size_m"])
    assert (tmp_path / "par" / "gauges.csv").is_file()


def test_front_is_the_far_edge_of_the_body_not_a_patch_ahead() -> None:
    from fricoll.foam.flume import BODY_CELLS, front_position

    plan = plan_flume(parse_scene(_small(), source="s.toml"))
    edges = plan.column_edges()
    dn = plan.rows[0]
    th = np.zeros(plan.cells_along)
    th[10:20] = 5 * dn  # the body
    th[20:23] = 0.6 * dn  # its thin front, still part of it
    th[40:42] = dn  # a patch ahead
    assert front_position(th, plan, edges) == pytest.approx(edges[23])
    assert front_position(np.zeros(plan.cells_along), plan, edges) == edges[0]
    # the body's front (runout_body_m): the thin front is not the body
    assert front_position(th, plan, edges, BODY_CELLS) == pytest.approx(edges[20])


def _probe_file(path: Path, times: np.ndarray, values: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = "\n".join(
        " ".join(f"{v:.9g}" for v in (t, *vs)) for t, vs in zip(times, values, strict=True)
    )
    path.write_text("# Probe 0 (1 0 0)\n#       Probe 0 1\n#  Time\n" + rows + "\n")


def test_gauges_of_a_case_restarted_by_hand_are_joined(tmp_path: Path) -> None:
    """A case stopped at 0.55 s and restarted from its last written time 0.3 (``startFrom
    latestTime``) has postProcessing/gauges/0/ and /0.3/: the record is the first start's
    rows before 0.3 and the restart's from 0.3 on, in time order, none twice."""
    plan = plan_flume(parse_scene(_small(), source="s.toml"))
    n = len(plan.gauges) * gauge_rows(plan)
    first_t, again_t = np.arange(1, 12) * 0.05, 0.3 + np.arange(1, 9) * 0.05
    first, again = np.full((11, n), 0.25), np.full((8, n), 0.75)
    case = tmp_path / "case"
    _probe_file(case / "postProcessing" / "gauges" / "0" / "alpha.suspension", first_t, first)
    _probe_file(case / "postProcessing" / "gauges" / "0.3" / "alpha.suspension", again_t, again)
    g = read_gauges(case, plan)
    t = g["t_s"][g["x_m"] == plan.gauges[0]]
    assert np.all(np.diff(t) > 0) and t[0] == pytest.approx(0.05) and t[-1] == pytest.approx(0.7)
    assert len(t) == 6 + 8  # 0.05 .. 0.3 of the first start, 0.35 .. 0.7 of the restart
    d = g["depth_m"][g["x_m"] == plan.gauges[0]]
    assert np.all(d[t < 0.31] < d[t > 0.31].min())  # each row from its own start
    _probe_file(
        case / "postProcessing" / "gauges" / "0.6" / "alpha.suspension", again_t, again[:, :1]
    )
    with pytest.raises(FricollError, match="columns"):
        read_gauges(case, plan)


@pytest.mark.openfoam
def test_flume_continued_by_hand_keeps_its_whole_gauge_record(
    foam: FoamEnvironment, small_run: tuple[Any, Path]
) -> None:
    """A user continues the small run by hand past its end (``startFrom latestTime``, a later
    ``endTime``, interFoam as an ordinary user): OpenFOAM starts a second gauges folder at the
    restart time, and read_gauges joins the two: the run's own record unchanged to its end,
    then the continuation's, to the new end."""
    if foam.account is None:
        pytest.skip("needs the solver account (run as root)")
    res, out = small_run
    work = foam.new_work_case("continued")
    assert work is not None
    try:
        subprocess.run(["cp", "-r", f"{out / 'case'}/.", str(work)], check=True)
        control, values = work / "system" / "controlDict", work / "system" / "sceneValues"
        control.write_text(control.read_text().replace("startTime;", "latestTime;", 1))
        values.write_text(
            re.sub(r"^endTime\s+\S+;", "endTime 3.0;", values.read_text(), flags=re.M)
        )
        foam.hand_over(work)
        bashrc = json.loads((out / "case" / "fricoll-case.json").read_text())["environment"]
        script = f"{bashrc} >/dev/null 2>&1; cd {work} && interFoam > log.continued 2>&1"
        subprocess.run(
            ["/usr/sbin/runuser", "-u", foam.account, "--", "bash", "-c", script], check=True
        )
        starts = sorted(p.name for p in (work / "postProcessing" / "gauges").iterdir())
        assert starts == ["0", "2.5"]
        joined = pd.DataFrame(read_gauges(work, plan_flume(res.scene)))
        own = pd.read_csv(out / "gauges.csv")
        for x in own["x_m"].unique():
            mine, both = own[own["x_m"] == x], joined[joined["x_m"] == x]
            t = both["t_s"].to_numpy()
            assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(3.0)
            first = both[both["t_s"] <= 2.5 + 1e-9]
            # gauges.csv holds 12 digits
            assert np.allclose(first["t_s"], mine["t_s"], rtol=1e-11, atol=0)
            assert np.allclose(first["depth_m"], mine["depth_m"], rtol=1e-11, atol=1e-15)
            assert len(both) > len(mine)
    finally:
        foam.discard(work)


def test_the_air_film_drain_is_on_by_default_and_set_by_the_scene(tmp_path: Path) -> None:
    """``[scenario] percolation_velocity`` of a flume: 1 m/s unless the scene sets it (0: off,
    the C++ returns at once); refused outside its range, naming the key."""
    plan = plan_flume(load_scene(SCENE))
    assert plan.percolation_velocity == 1.0
    case = write_flume_case(load_scene(SCENE), tmp_path / "on", plan)
    assert "percolationVelocity     1.0;" in (case / "system" / "sceneValues").read_text()
    assert "$percolationVelocity" in (case / "system" / "fvOptions").read_text()
    s = parse_scene(_small(percolation_velocity=0.0), source="s.toml")
    off = write_flume_case(s, tmp_path / "off", plan_flume(s))
    assert "percolationVelocity     0.0;" in (off / "system" / "sceneValues").read_text()
    with pytest.raises(SceneError, match=r"\[scenario\] percolation_velocity = -1"):
        parse_scene(_small(percolation_velocity=-1.0), source="s.toml")


def _bed_film(out: Path, scene: Any) -> float:
    """The largest air fraction of a bed cell under a cell at least 90 % full, over the run's
    frames (on the short flume's coarse bed cells the film lives at the front)."""
    plan = plan_flume(scene)
    index = plan.cell_index()
    worst = 0.0
    for t, d in time_dirs(out / "case"):
        if t == 0.0:
            continue
        a = read_field(d / "alpha.suspension")[index]
        under = a[1] > 0.9  # the second row (nearly) full: the bed cell is under the flow
        if under.any():
            worst = max(worst, float(np.max(1.0 - a[0][under])))
    return worst


@pytest.mark.openfoam
def test_percolation_drains_the_air_film_under_the_surge(
    foam: FoamEnvironment, small_run: tuple[Any, Path], tmp_path: Path
) -> None:
    """Without the drain (``percolation_velocity = 0``) the surge overruns the bed and rides on
    air: bed cells under full cells hold a large air fraction. The default drain fills them
    (the suspension's volume kept), and the gauges then see the flow when its body arrives."""
    res, out = small_run
    s = res.summary
    assert s["percolation_velocity_m_s"] == 1.0
    assert _bed_film(out, res.scene) < 0.05
    # the first gauge's arrival: when the body's front (front.csv) passes it, within a frame
    front = pd.read_csv(out / "front.csv")
    passed = front[front["x_front_m"] >= s["gauges_m"][0]]["t_s"].iloc[0]
    frame = s["end_time_s"] / (len(front) - 1)
    assert s["front_arrival_s"][0] == pytest.approx(passed, abs=1.5 * frame)
    off = run(
        _small(percolation_velocity=0.0), tmp_path / "off", env=foam, progress=False, plot=False
    )
    assert off.summary["percolation_velocity_m_s"] == 0.0 and off.summary["completed"]
    assert abs(off.summary["mass_rel_error"]) < 1e-6
    assert _bed_film(tmp_path / "off", off.scene) > 0.3
