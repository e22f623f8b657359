"""``fricoll run --resume``: a stopped interFoam scenario continued from its last written frame
(fricoll.foam.restart). Unit tests of the checks need no OpenFOAM; the runs stop a real small
flume with SIGTERM and resume it, serial and on two processes."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricoll import run
from fricoll.base.errors import FricollError
from fricoll.core.scene import parse_scene, scene_to_toml
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.flume import plan_flume, write_flume_case
from fricoll.foam.restart import (
    IncompleteFrame,
    KeptCase,
    Resume,
    UnsafeFrame,
    allowed_types,
    case_difference,
    check_data,
    choose,
    cut_log,
    kept_logs,
    restore,
)
from fricoll.foam.surge import plan_uniform

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "scenes" / "usgs-flume.toml"
END = "// ************************************************************************* //\n"
TYPES = frozenset({"calculated", "empty", "noSlip", "zeroGradient"})


def _small(name: str, **scenario: object) -> dict:
    """The short flume of tests/test_flume.py (14 m at 31 deg onto 20 m of pad, 2.5 s)."""
    d = tomllib.loads(SCENE.read_text())
    d["name"] = name
    d["scenario"].update(
        {"channel_length": 14.0, "pad_length": 20.0, "gauges": [4.0, 9.0],
         "cell_height": 0.05, "cell_size": 0.25, "end_time": 2.5, **scenario}
    )  # fmt: skip
    return d


def _field(values: np.ndarray, patch_type: str = "noSlip", extra: str = "") -> bytes:
    """A binary volScalarField as interFoam writes it (header, a binary list, patches)."""
    head = (
        "FoamFile\n{\n    version     2.0;\n    format      binary;\n"
        "    class       volScalarField;\n    object      alpha.suspension;\n}\n"
        f"{extra}dimensions      [0 0 0 0 0 0 0];\n\n"
        f"internalField   nonuniform List<scalar> \n{values.size}\n("
    ).encode()
    tail = (
        ")\n;\n\nboundaryField\n{\n    bed\n    {\n"
        f"        type            {patch_type};\n    }}\n    frontAndBack\n    {{\n"
        f"        type            empty;\n    }}\n}}\n\n\n{END}"
    ).encode()
    return head + values.astype("<f8").tobytes() + tail


def test_a_binary_field_as_interfoam_writes_it_passes_even_with_hash_bytes_in_its_data() -> None:
    v = np.frombuffer(b"#$code##" * 4, dtype="<f8").copy()  # the text rules skip the lists
    check_data(_field(v), "U", TYPES)
    check_data(b"FoamFile\n{\n    format ascii;\n}\nvalue 1.25;\nname \"1.25\";\n" + END.encode(),
               "uniform/time", TYPES)  # fmt: skip


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=800).map(lambda b: b[: len(b) // 8 * 8]), st.integers(0, 10**6))
def test_any_binary_payload_passes_and_a_hash_in_the_text_never_does(data: bytes, at: int):
    """Whatever bytes a binary list holds, the text rules skip them; a '#' put anywhere in the
    text around the list (header, patches) is always refused."""
    raw = _field(np.frombuffer(data, dtype="<f8"))
    check_data(raw, "U", TYPES)
    start = raw.index(b"\n(") + 2
    end = start + len(data)
    text_positions = [*range(0, start - 8), *range(end + 1, len(raw) - len(END))]
    i = text_positions[at % len(text_positions)]
    with pytest.raises(UnsafeFrame):
        check_data(raw[:i] + b"#" + raw[i:], "U", TYPES)


@pytest.mark.parametrize(
    ("extra", "patch", "words"),
    [
        ('#codeStream\n{\n    code #{ system("id"); #};\n}\n', "noSlip", "a directive"),
        ('#include "/etc/passwd"\n', "noSlip", "a directive"),
        ("value $internalField;\n", "noSlip", "$variable"),
        ("", "codedFixedValue", "codedFixedValue"),
        ('codeInclude "x";\n', "noSlip", "'codeInclude'"),
        ("", "uniformFixedValue", "patch type uniformFixedValue: allowed only"),
    ],
)
def test_a_frame_with_code_or_a_foreign_patch_is_refused(extra: str, patch: str, words: str):
    with pytest.raises(UnsafeFrame, match=re.escape(words)):
        check_data(_field(np.ones(3), patch, extra), "5/U", TYPES)


def test_a_frame_cut_short_by_a_kill_is_incomplete_not_unsafe() -> None:
    whole = _field(np.arange(100.0))
    with pytest.raises(IncompleteFrame, match="binary list of 100 ends early"):
        check_data(whole[:300], "5/U", TYPES)
    with pytest.raises(IncompleteFrame, match="closing line"):
        check_data(whole[: -len(END)], "5/U", TYPES)


LOG = """Courant Number mean: 0.1 max: 0.4
deltaT = 0.1
Time = 0.1

fricoll: time 0.1 discharge 1 volume 2 alpha 0 1
Courant Number mean: 0.1 max: 0.45
deltaT = 0.1
Time = 0.2

fricoll: time 0.2 discharge 1 volume 2 alpha 0 1
Courant Number mean: 0.1 max: 0.9
deltaT = 0.1
Time = 0.3

fricoll: time 0.3 discharge 1 volume 2 alpha 0 1
"""


def test_the_kept_log_is_cut_before_the_first_step_past_the_frame() -> None:
    cut = cut_log(LOG, 0.2)
    assert cut.endswith("fricoll: time 0.2 discharge 1 volume 2 alpha 0 1\n")
    assert "max: 0.9" not in cut and cut.count("Time = ") == 2  # the step after 0.2 is redone
    assert cut_log(LOG, 0.3) == LOG


def test_kept_logs_come_oldest_first() -> None:
    names = ["log.interFoam", "log.interFoam.1", "log.interFoam.0", "log.interFoam.x", "U"]
    assert kept_logs(names) == ("log.interFoam.0", "log.interFoam.1", "log.interFoam")


def _kept(tmp_path: Path, scene: Any, entry: str = "20261224T010000") -> tuple[Path, Resume]:
    """A kept flume case of ``scene`` under tmp/out/failed/<entry>/case (no OpenFOAM run:
    written by fricoll, with hand-made frames added by the caller), and its Resume."""
    failed = tmp_path / "out" / "failed"
    case = write_flume_case(scene, failed / entry / "case", plan_flume(scene))
    shutil.copytree(case / "0.orig", case / "0")
    return case, Resume(
        failed, os.open(failed, os.O_RDONLY | os.O_DIRECTORY), frozenset({os.geteuid()})
    )


def _frame(case: Path, name: str, broken: bool = False) -> None:
    d = case / name
    (d / "uniform").mkdir(parents=True)
    for f in ("U", "p_rgh", "alpha.suspension", "phi"):
        raw = _field(np.linspace(0.0, 1.0, 7), "noSlip")
        (d / f).write_bytes(raw[: raw.index(b"\n(") + 20] if broken and f == "U" else raw)
    (d / "uniform" / "time").write_bytes(b"FoamFile\n{\n    format ascii;\n}\nvalue " +
                                         name.encode() + b";\n" + END.encode())  # fmt: skip


def _fresh(tmp_path: Path, scene: Any) -> Path:
    case = write_flume_case(scene, tmp_path / "fresh", plan_flume(scene))
    shutil.copytree(case / "0.orig", case / "0")
    control = case / "system" / "controlDict"
    control.write_text(control.read_text().replace("startTime;", "latestTime;", 1))
    return case


def test_only_the_same_case_is_resumed_and_startfrom_may_differ(tmp_path: Path) -> None:
    scene = parse_scene(_small("flume-resume"), source="s.toml")
    _, resume = _kept(tmp_path, scene)
    fresh = _fresh(tmp_path, scene)
    kept = KeptCase(resume, "20261224T010000")
    try:
        assert case_difference(kept, fresh) is None
        other = parse_scene(_small("flume-resume", percolation_velocity=3.0), source="s.toml")
        c = write_flume_case(other, tmp_path / "c", plan_flume(other))
        assert case_difference(kept, c) == "system/sceneValues differs"
        assert {"noSlip", "calculated", "empty"} <= allowed_types(fresh)
        with pytest.raises(FricollError, match=r"not the case this scene writes \(system/sceneV"):
            restore(kept, c)
        with pytest.raises(FricollError, match="wrote no complete frame after t = 0"):
            restore(kept, fresh)
    finally:
        kept.close()


def test_restore_takes_the_last_complete_frame_and_cuts_the_log_there(tmp_path: Path) -> None:
    """Frames 0.1 and 0.2 whole, 0.3 cut short (a kill while writing): the run continues from
    0.2; 0.3 is not brought in; the log is cut before the step past 0.2."""
    scene = parse_scene(_small("flume-resume"), source="s.toml")
    kept_case, resume = _kept(tmp_path, scene)
    for name in ("0.1", "0.2"):
        _frame(kept_case, name)
    _frame(kept_case, "0.3", broken=True)
    (kept_case / "log.interFoam").write_text(LOG)
    (kept_case / "postProcessing" / "gauges" / "0").mkdir(parents=True)
    (kept_case / "postProcessing" / "gauges" / "0" / "alpha.suspension").write_text("0.1 1\n")
    fresh = _fresh(tmp_path, scene)
    notes: list[str] = []
    restart = choose(resume, fresh, notes.append)
    assert restart.time == 0.2 and restart.frames == ("0.1", "0.2")
    assert restart.kept == kept_case and restart.logs == ("log.interFoam",)
    assert (fresh / "0.2" / "U").is_file() and not (fresh / "0.3").exists()
    assert any("left out the frame 0.3" in n and "ends early" in n for n in notes)
    assert (fresh / "log.interFoam.0").read_text() == cut_log(LOG, 0.2)
    assert (fresh / "postProcessing" / "gauges" / "0" / "alpha.suspension").is_file()


def test_frames_only_in_processor_folders_are_reconstructed_or_named(tmp_path: Path) -> None:
    """A parallel run killed outright: frames 0.1 in the case, 0.1 and 0.2 in processor*/.
    Without a way to reconstruct them --resume says how and continues from 0.1; with one
    (a run without the solver account: reconstructPar in its own kept case) it continues
    from what it reconstructed; with only processor frames and no way, it is refused."""
    scene = parse_scene(_small("flume-resume"), source="s.toml")
    kept_case, resume = _kept(tmp_path, scene)
    _frame(kept_case, "0.1")
    for k in (0, 1):
        for name in ("0.1", "0.2"):
            _frame(kept_case / f"processor{k}", name)
    notes: list[str] = []
    restart = choose(resume, _fresh(tmp_path / "a", scene), notes.append)
    assert restart.time == 0.1
    assert any("frames up to 0.2 s in its processor*/" in n and "reconstructPar -newTimes" in n
               for n in notes)  # fmt: skip
    asked: list[Path] = []

    def reconstruct(path: Path) -> str | None:  # what reconstructPar -newTimes leaves
        asked.append(path)
        _frame(path, "0.2")
        return None

    notes.clear()
    restart = choose(resume, _fresh(tmp_path / "b", scene), notes.append, reconstruct)
    assert asked == [kept_case] and restart.time == 0.2 and restart.frames == ("0.1", "0.2")
    assert any("reconstructed the frames of" in n for n in notes)
    shutil.rmtree(kept_case / "0.1")
    shutil.rmtree(kept_case / "0.2")
    with pytest.raises(FricollError, match=r"only in its processor\*/ folders \(up to 0\.2 s"):
        choose(resume, _fresh(tmp_path / "c", scene))


def test_restore_follows_no_link_of_the_kept_case(tmp_path: Path) -> None:
    """Links planted in a kept case (to a secret of root's): a frame's field, the log, a whole
    frame, the case itself. Nothing is read through them: a frame with a linked field is
    incomplete, a linked log refused, a linked frame or case not a kept run."""
    secret = tmp_path / "secret"
    secret.write_text("root's secret\n")
    scene = parse_scene(_small("flume-resume"), source="s.toml")
    kept_case, resume = _kept(tmp_path, scene)
    _frame(kept_case, "0.1")
    _frame(kept_case, "0.2")
    (kept_case / "0.2" / "phi").unlink()
    (kept_case / "0.2" / "phi").symlink_to(secret)
    (kept_case / "0.3").symlink_to(kept_case / "0.1")
    (kept_case / "log.interFoam").symlink_to(secret)
    fresh = _fresh(tmp_path, scene)
    with pytest.raises(FricollError, match=r"log\.interFoam: not a regular file"):
        choose(resume, fresh)
    assert not (fresh / "0.3").exists() and not (fresh / "0.2").exists()
    assert not [p for p in fresh.rglob("*") if p.is_file() and b"secret" in p.read_bytes()]
    linked = tmp_path / "out" / "failed" / "20261225T000000"
    linked.mkdir()
    (linked / "case").symlink_to(kept_case)
    with pytest.raises(FricollError, match=r"20261225T000000: .*not a folder"):
        choose(resume, _fresh(tmp_path / "again", scene))


def test_resume_is_refused_for_a_steady_run_before_anything_runs(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="resume: allowed only for the interFoam scenarios"):
        run("glass-beads-water", tmp_path / "out", resume=True)
    assert not (tmp_path / "out").exists()


# -- real runs --------------------------------------------------------------------------------


def _stopped(
    foam: FoamEnvironment,
    root: Path,
    name: str,
    parallel: int = 1,
    sig: int = signal.SIGTERM,
    data: dict | None = None,
    past: float = 1.0,
) -> Path:
    """Run the scene ``data`` (default: the small flume) named ``name`` with ``fricoll run``
    and stop it with ``sig`` once its solver is past ``past`` s (the flume's frames every
    1/24 s; it stops a few frames later); return its OUT. SIGKILL: only fricoll's process is
    killed (as the OOM killer would); its solver, in a session of its own, ends at its next
    write into the closed pipe."""
    scene, out = root / f"{name}.toml", root / "out"
    data = _small(name) if data is None else {**data, "name": name}
    scene.write_text(scene_to_toml(parse_scene(data, source="s.toml")))
    cmd = [sys.executable, "-m", "fricoll.cli", "run", str(scene), "--out", str(out), "--quiet",
           "--no-plot", "--parallel", str(parallel)]  # fmt: skip
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    where = [foam.work_root / f"{name}-*/case"] if foam.work_root is not None else []
    where.append(out / ".attempt-*/case")
    deadline = time.monotonic() + 600
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            logs = [p for w in where for p in Path("/").glob(str(w)[1:] + "/log.interFoam")]
            times = re.findall(r"^Time = (\S+)$", logs[0].read_text(), re.M) if logs else []
            if times and float(times[-1]) > past:
                break
            time.sleep(0.1)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL and not (out / "failed").exists()
        deadline = time.monotonic() + 120
        while _solver_running(name) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _solver_running(name)
        return out
    assert proc.returncode == 128 + signal.SIGTERM, err  # the shell's code of a SIGTERM
    assert "interrupted by SIGTERM" in err and "case kept at" in err
    assert "the same command with --resume" in err  # the way on, said when it stops
    return out


def _solver_running(name: str) -> bool:
    """Whether an interFoam or mpirun process of the case ``name`` is still running."""
    for status in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            argv = status.read_bytes().split(b"\0")
        except OSError:
            continue
        if any(a.endswith((b"interFoam", b"mpirun")) for a in argv[:3]) and any(
            f"/{name}-".encode() in a or f"/{name}/".encode() in a for a in argv
        ):
            return True
    return False


def _compare(
    resumed: dict[str, Any], whole: dict[str, Any], out: Path, whole_out: Path, serial: bool
) -> None:
    """A resumed run against the same scene run without a stop (serial: the frames before
    the stop are the same to the last digit; on two processes they are not)."""
    # stopped after 1.0 s; on a busy machine (mpirun's output comes in blocks) it may run on
    # for a while before the signal stops it, but not to its end (it would not be kept)
    assert resumed["completed"] and 0.95 <= resumed["resumed_from_s"] < 2.5 - 1e-9
    assert whole["resumed_from_s"] is None
    assert resumed["simulated_time_s"] == pytest.approx(2.5, rel=1e-9)
    assert abs(resumed["mass_rel_error"]) < 1e-6
    # interFoam's restart is not bit for bit; the surge stays within a frame of the other
    # (on two processes the decomposed solvers take their own steps: 2.6 % fewer on the
    # shipped flume, docs/benchmarks.md)
    steps_rel = 0.02 if serial else 0.05
    assert resumed["time_steps"] == pytest.approx(whole["time_steps"], rel=steps_rel)
    for a, b in zip(resumed["front_arrival_s"], whole["front_arrival_s"], strict=True):
        assert abs(a - b) <= 1 / 24 + 1e-9
    assert resumed["front_speed_m_s"] == pytest.approx(whole["front_speed_m_s"], rel=0.05)
    assert resumed["runout_m"] == pytest.approx(whole["runout_m"], abs=0.5)
    f1, f2 = pd.read_csv(out / "front.csv"), pd.read_csv(whole_out / "front.csv")
    assert np.allclose(f1["t_s"], f2["t_s"], rtol=1e-9)  # every frame once, the kept ones too
    early = f1["t_s"] <= resumed["resumed_from_s"] + 1e-9
    if serial:
        assert np.array_equal(f1["x_front_m"][early], f2["x_front_m"][early])
    g1, g2 = pd.read_csv(out / "gauges.csv"), pd.read_csv(whole_out / "gauges.csv")
    for x in g2["x_m"].unique():
        t1, t2 = g1[g1["x_m"] == x]["t_s"].to_numpy(), g2[g2["x_m"] == x]["t_s"].to_numpy()
        assert np.all(np.diff(t1) > 0) and t1[-1] == pytest.approx(2.5)
        assert len(t1) == pytest.approx(len(t2), rel=0.02)


@pytest.fixture(scope="module")
def uninterrupted(foam: FoamEnvironment, tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("whole") / "out"
    return run(_small("flume-resume-whole"), out, env=foam, plot=False).summary, out


@pytest.mark.openfoam
def test_a_flume_stopped_by_sigterm_resumes_to_the_uninterrupted_run(
    foam: FoamEnvironment, tmp_path: Path, uninterrupted: tuple[dict[str, Any], Path]
) -> None:
    out = _stopped(foam, tmp_path, "flume-resume-serial")
    (kept,) = (out / "failed").iterdir()
    notes: list[str] = []
    res = run(_small("flume-resume-serial"), out, env=foam, plot=False, resume=True,
              notify=notes.append)  # fmt: skip
    s = res.summary
    assert s["resumed_from_case"] == str(kept / "case")
    assert any(f"continuing the run kept at {kept / 'case'}" in n for n in notes)
    _compare(s, uninterrupted[0], out, uninterrupted[1], serial=True)
    # the earlier log is kept beside the new one, cut at the frame; the kept run untouched
    first = (out / "case" / "log.interFoam.0").read_text()
    last = float(re.findall(r"^Time = (\S+)$", first, re.M)[-1])
    assert last == pytest.approx(s["resumed_from_s"], rel=1e-12)
    assert (kept / "case" / "log.interFoam").read_text().startswith(first[:2000])
    assert json.loads((out / "summary.json").read_text())["resumed_from_s"] == s["resumed_from_s"]


@pytest.mark.openfoam
def test_a_parallel_run_stopped_is_reconstructed_and_resumes_on_two_processes(
    foam: FoamEnvironment, tmp_path: Path, uninterrupted: tuple[dict[str, Any], Path]
) -> None:
    out = _stopped(foam, tmp_path, "flume-resume-parallel", parallel=2)
    (kept,) = (out / "failed").iterdir()
    frames = [p.name for p in (kept / "case").iterdir() if re.fullmatch(r"[0-9.]+", p.name)]
    assert "1.25" in frames  # reconstructed out of processor*/ when the run stopped
    res = run(_small("flume-resume-parallel"), out, env=foam, plot=False, resume=True,
              parallel=2)  # fmt: skip
    assert res.summary["parallel"] == 2
    _compare(res.summary, uninterrupted[0], out, uninterrupted[1], serial=False)


@pytest.mark.openfoam
def test_a_parallel_run_killed_is_reconstructed_when_rescued_and_resumes(
    foam: FoamEnvironment, tmp_path: Path, uninterrupted: tuple[dict[str, Any], Path]
) -> None:
    """fricoll's process SIGKILLed (no way out: its frames are in processor*/ only): the next
    run rescues the case, reconstructing them as the solver account, and --resume goes on."""
    if foam.account is None:
        pytest.skip("the rescue of a killed run's work case is the solver account's (as root)")
    name = "flume-resume-killed"
    out = _stopped(foam, tmp_path, name, parallel=2, sig=signal.SIGKILL)
    notes: list[str] = []
    res = run(_small(name), out, env=foam, plot=False, resume=True, parallel=2,
              notify=notes.append)  # fmt: skip
    (kept,) = (out / "failed").iterdir()
    assert kept.name.endswith("-killed")
    error = (kept / "error.txt").read_text()
    assert "reconstructed out of processor*/" in error or "reconstructPar -newTimes" in error
    frames = sorted(float(p.name) for p in (kept / "case").iterdir()
                    if re.fullmatch(r"[0-9.]+", p.name) and float(p.name) > 0)  # fmt: skip
    parts = sorted(float(p.name) for p in (kept / "case" / "processor0").iterdir()
                   if re.fullmatch(r"[0-9.]+", p.name) and float(p.name) > 0)  # fmt: skip
    assert frames and frames[-1] >= 1.0  # the run was past 1.0 s when it was killed
    assert frames[-1] >= parts[-2]  # every frame but one cut short by the kill, reconstructed
    s = res.summary
    assert s["resumed_from_case"] == str(kept / "case")
    assert s["resumed_from_s"] == pytest.approx(frames[-1], rel=1e-12)
    _compare(s, uninterrupted[0], out, uninterrupted[1], serial=False)


@pytest.mark.openfoam
def test_a_uniform_channel_stopped_resumes_and_settles_to_the_analytic_core(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """The uniform free-surface scenario (mu(I), 60 cells across the depth) stopped by
    SIGTERM a third of the way and resumed: it settles as an uninterrupted run must (issue 8:
    the discharge within 1 %, the profile within 2 %), its history is of the whole run."""
    data = tomllib.loads((REPO / "scenes" / "sedfoam-avalanche-mu-i.toml").read_text())
    data["scenario"] = {"kind": "uniform", "cells_depth": 60}
    plan = plan_uniform(parse_scene({**data, "name": "u"}, source="s.toml"))
    end = plan.end_time
    name = "uniform-resume"
    out = _stopped(foam, tmp_path, name, data=data, past=end / 3)
    (kept,) = (out / "failed").iterdir()
    res = run(parse_scene({**data, "name": name}, source="s.toml"), out, env=foam, plot=False,
              resume=True)  # fmt: skip
    s = res.summary
    assert s["resumed_from_case"] == str(kept / "case")
    assert end / 3 - 1.01 * plan.write_interval <= s["resumed_from_s"] < end * (1 - 1e-9)
    assert s["completed"] and s["simulated_time_s"] == pytest.approx(end, rel=1e-9)
    assert abs(s["discharge_rel_error"]) < 0.01
    assert s["profile_max_rel_error_interior"] < 0.02
    assert abs(s["mass_rel_error"]) < 1e-6 and abs(s["discharge_drift_last_tenth"]) < 1e-3
    hist = pd.read_csv(out / "history.csv")
    assert len(hist) == s["time_steps"] and hist["t_s"].iloc[0] < s["resumed_from_s"] / 10
    assert np.all(np.diff(hist["t_s"]) > 0)  # the kept steps, then the resumed ones, once


@pytest.mark.openfoam
def test_a_tampered_kept_frame_is_refused_and_nothing_of_it_runs(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """A kept frame's field given a #codeStream that would leave a mark: --resume refuses it,
    naming the file, and no mark appears; with nothing kept it says so."""
    name = "flume-resume-tampered"
    with pytest.raises(FricollError, match="no kept run to continue"):
        run(_small(name), tmp_path / "empty", env=foam, plot=False, resume=True)
    out = _stopped(foam, tmp_path, name)
    (kept,) = (out / "failed").iterdir()
    mark = tmp_path / "pwned"
    frames = sorted(
        (float(p.name), p) for p in (kept / "case").iterdir() if re.fullmatch(r"[0-9.]+", p.name)
    )
    u = frames[-1][1] / "U"
    code = f'#codeStream\n{{\n    code #{{ system("touch {mark}"); #}};\n}}\n'
    raw = u.read_bytes()
    u.write_bytes(raw.replace(b"dimensions", code.encode() + b"dimensions", 1))
    with pytest.raises(UnsafeFrame, match=re.escape(f"{u}: holds a directive")):
        run(_small(name), out, env=foam, plot=False, resume=True)
    assert not mark.exists()
