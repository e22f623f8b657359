"""Integration tests: the real OpenFOAM v1912 simpleFoam with the coded granular-stress source.

The outputs, the library cache, failures, the CLI, VTK and interrupts. The accuracy of the
solved fields (against the in-process solve of the same equations, the viscous reference and
the theory) is in test_foam_accuracy.py.

Skipped on a machine without OpenFOAM, except where FRICOLL_REQUIRE_OPENFOAM=1 or CI=true: there
a missing OpenFOAM is a failure. CI runs as root, so these tests also exercise the unprivileged
solver account (runuser) and the copy of the case back into the output folder. A failed run's
case is wherever the raised SolverError says (``err.case``, ``err.log``), never assumed to be
``out/"case"``.
"""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from fricoll.api import run, run_scene
from fricoll.base.errors import SolverError
from fricoll.core.scene import default_scene, load_scene
from fricoll.foam.environment import FoamEnvironment

pytestmark = pytest.mark.openfoam

SCENES = Path(__file__).resolve().parents[1] / "scenes"
SUMMARY_KEYS = (
    "converged",
    "iterations",
    "wall_time_s",
    "compiled",
    "cells",
    "discharge_foam_m2_s",
    "discharge_theory_m2_s",
    "discharge_rel_error",
    "profile_max_rel_error_interior",
    "openfoam_version",
)
CSV_RTOL = 1e-10  #: profile.csv is written with 12 significant digits


def _discharge_from_profile(out: Path) -> float:
    """q = sum u dy from out/profile.csv [m^2/s]."""
    data = np.genfromtxt(out / "profile.csv", delimiter=",", names=True)
    return float(np.sum(data["u_foam_m_s"] * (data["y_high_m"] - data["y_low_m"])))


def test_default_scene_outputs(foam: FoamEnvironment, tmp_path: Path) -> None:
    out = tmp_path / "default"
    summary = run_scene(default_scene(), out, progress=False, env=foam)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == summary
    assert set(SUMMARY_KEYS) <= set(on_disk)
    assert on_disk["openfoam_version"] == "v1912"
    assert on_disk["cells"] == default_scene().mesh.cells
    data = np.genfromtxt(out / "profile.csv", delimiter=",", names=True)
    assert {"y_m", "u_foam_m_s", "u_theory_m_s", "y_low_m", "y_high_m"} <= set(
        data.dtype.names or ()
    )
    assert data.size == default_scene().mesh.cells
    assert (out / "profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    case = out / "case"
    assert (case / "log.blockMesh").is_file() and (case / "log.simpleFoam").is_file()
    assert (case / "scene.toml").is_file()
    assert load_scene(case / "scene.toml").to_dict() == default_scene().to_dict()


@pytest.mark.parametrize("name", ["dry-sand-chute.toml", "debris-flow.toml"])
def test_other_scenes_reuse_the_library(foam: FoamEnvironment, tmp_path: Path, name: str) -> None:
    run_scene(default_scene(), tmp_path / "warm", progress=False, plot=False, env=foam)
    summary = run_scene(
        load_scene(SCENES / name), tmp_path / "run", progress=False, plot=False, env=foam
    )
    assert summary["compiled"] is False


def test_diverging_configuration_raises_and_keeps_case(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    # Without the unidirectional projection the cross-stream round-off grows under the newton
    # linearization on a graded column (see granularStressCorrect.C): a documented divergence.
    scene = default_scene().replace(solver={"unidirectional": False}, mesh={"grading": 0.05})
    with pytest.raises(SolverError) as info:
        run_scene(scene, tmp_path / "div", progress=False, plot=False, env=foam)
    err = info.value
    assert "diverged" in err.cause
    assert err.log is not None and err.log.is_file() and err.log.name == "log.simpleFoam"
    assert "Time =" in err.tail and "Time =" in err.log.read_text()
    assert (err.case / "system" / "fvOptions").is_file()
    assert not (tmp_path / "div" / "summary.json").exists()


def test_iteration_limit_raises_and_keeps_the_previous_results(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    out = tmp_path / "lim"
    good = run_scene(default_scene(), out, progress=False, plot=False, env=foam)
    before = {p: (out / p).read_bytes() for p in ("summary.json", "profile.csv")}
    scene = default_scene().replace(solver={"max_iterations": 3})
    with pytest.raises(SolverError, match="iteration limit 3") as info:
        run_scene(scene, out, progress=False, plot=False, env=foam)
    err = info.value
    assert err.log is not None and err.log.is_file()
    assert "Time = 3" in err.log.read_text()
    # the failed run replaces nothing of the previous, successful one
    assert {p: (out / p).read_bytes() for p in before} == before
    assert Path(good["case"]) != err.case
    assert _discharge_from_profile(out) == pytest.approx(
        good["discharge_foam_m2_s"], rel=CSV_RTOL, abs=0.0
    )


def test_two_runs_at_once_compile_once(foam: FoamEnvironment, tmp_path: Path) -> None:
    env = dataclasses.replace(foam, cache_root=tmp_path / "fresh-cache")
    results: dict[int, dict] = {}
    errors: list[BaseException] = []

    def go(i: int) -> None:
        try:
            results[i] = run_scene(
                default_scene(), tmp_path / f"c{i}", progress=False, plot=False, env=env
            )
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=go, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert sorted(r["compiled"] for r in results.values()) == [False, True]
    assert results[0]["discharge_foam_m2_s"] == results[1]["discharge_foam_m2_s"]


def test_cli_run_default_and_bad_scene(foam: FoamEnvironment, tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("fricoll")
    out = tmp_path / "cli"
    r = subprocess.run(
        [str(exe), "run", "--out", str(out), "--quiet"], capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr
    assert str(out) in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scene"] == default_scene().name
    assert summary["discharge_foam_m2_s"] == pytest.approx(
        _discharge_from_profile(out), rel=CSV_RTOL, abs=0.0
    )

    bad = tmp_path / "bad.toml"
    bad.write_text(
        (SCENES / "glass-beads-water.toml").read_text().replace("slope = 25.0", "slope = 10.0")
    )
    r = subprocess.run(
        [str(exe), "run", str(bad), "--out", str(tmp_path / "bad")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert "immature sliding flow" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "bad").exists()  # failed before any OpenFOAM process started


def test_vtk_on_request(foam: FoamEnvironment, tmp_path: Path) -> None:
    out = tmp_path / "vtk"
    summary = run_scene(default_scene(), out, progress=False, plot=False, env=foam, vtk=True)
    assert summary["vtk_cells"] == default_scene().mesh.cells
    # VTK carries float32: equal to the exact ASCII values to single precision only
    assert summary["vtk_max_rel_diff_to_ascii"] < 1e-6
    assert Path(summary["vtk_file"]).is_file()
    assert (out / "column.png").read_bytes()[:4] == b"\x89PNG"
    plain = run_scene(default_scene(), tmp_path / "plain", progress=False, plot=False, env=foam)
    assert "vtk_file" not in plain and not (tmp_path / "plain" / "case" / "VTK").exists()


def _slow_scene(tmp_path: Path) -> Path:
    """Picard with strong under-relaxation just above theta1 on 2000 cells: far from
    converging within the few seconds before a test stops it."""
    slow = tmp_path / "slow.toml"
    slow.write_text(
        (SCENES / "glass-beads-water.toml").read_text().replace("slope = 25.0", "slope = 15.6")
        + '\n[mesh]\ncells = 2000\n\n[solver]\nlinearization = "picard"\nrelaxation = 0.3\n'
        "max_iterations = 1000000\n"
    )
    return slow


def _kept_case(out: Path, err: str) -> Path:
    """The stopped run's case: the path the error names, else the one case kept under out/."""
    kept = re.search(r"case kept at: (\S+)", err)
    if kept:
        case = Path(kept.group(1))
    else:
        logs = sorted(out.rglob("log.simpleFoam"))
        assert len(logs) == 1, f"expected one kept case under {out}, found {logs}"
        case = logs[0].parent
    assert (case / "log.simpleFoam").is_file() and "Time =" in (case / "log.simpleFoam").read_text()
    assert (case / "system" / "fvOptions").is_file() and (case / "scene.toml").is_file()
    assert not (out / "summary.json").exists()
    return case


def test_ctrl_c_stops_and_keeps_the_case(foam: FoamEnvironment, tmp_path: Path) -> None:
    import signal
    import time

    slow = _slow_scene(tmp_path)
    exe = Path(sys.executable).with_name("fricoll")
    out = tmp_path / "slow"
    proc = subprocess.Popen(
        [str(exe), "run", str(slow), "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a terminal's foreground run: SIGINT at its default even when these tests were started
        # in the background by a non-interactive shell (which starts them with SIGINT ignored)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(4.0)
    assert proc.poll() is None, "the slow run ended before the interrupt"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err
    _kept_case(out, err)


def test_sigterm_stops_a_scripts_run_and_keeps_the_case(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    # fricoll.run from a script that handles no signal: SIGTERM (a batch system's stop, a
    # pool's kill) stops it like Ctrl-C instead of ending the process with its case unkept
    import signal
    import time

    slow, out = _slow_scene(tmp_path), tmp_path / "slow"
    script = tmp_path / "run.py"
    script.write_text(
        "from fricoll.api import run\n"
        f"run({str(slow)!r}, {str(out)!r}, progress=False, plot=False)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    time.sleep(5.0)
    assert proc.poll() is None, "the slow run ended before SIGTERM"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "Interrupted: stopped by signal 15" in err
    case = _kept_case(out, err)
    assert case.parent.parent.name == "failed"  # out/failed/<stamp>/case


def test_a_killed_runs_case_is_kept_by_the_next_run(foam: FoamEnvironment, tmp_path: Path) -> None:
    # SIGKILL (the OOM killer, kill -9) gives fricoll no chance to keep the case itself: the
    # next run's clean-up of the solver's work folders copies it into the killed run's results
    # (out/failed/<stamp>-killed/case) before removing the work folder; without a solver
    # account the case was in the attempt folder already, moved to failed/ by the next run
    import signal
    import time

    slow, out = _slow_scene(tmp_path), tmp_path / "slow"
    script = tmp_path / "run.py"
    script.write_text(
        "from fricoll.api import run\n"
        f"run({str(slow)!r}, {str(out)!r}, progress=False, plot=False)\n"
    )
    proc = subprocess.Popen([sys.executable, str(script)], stderr=subprocess.PIPE, text=True)
    time.sleep(5.0)
    assert proc.poll() is None, "the slow run ended before SIGKILL"
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "failed").exists()  # nothing kept it yet
    said: list[str] = []
    quick = run(SCENES / "glass-beads-water.toml", out, plot=False, env=foam, notify=said.append)
    assert quick.summary["converged"]
    (failed,) = (out / "failed").iterdir()
    case = _kept_case(failed, "")
    assert case == failed / "case"
    if foam.account is not None:
        assert failed.name.endswith("-killed"), failed
        assert "ended before it finished (SIGKILL" in (failed / "error.txt").read_text()
        assert any(m.endswith(f"kept at {case}") for m in said), said
    else:
        assert failed.name.endswith("-incomplete"), failed


def test_a_solver_error_shows_the_command_without_openfoams_environment(tmp_path: Path) -> None:
    """The message names the command the user can recognise; the environment handed to
    ``env -i`` (some 50 assignments) is counted, and kept whole on the exception."""
    env = [f"FOAM_{i}=/opt/x{i}" for i in range(40)]
    cmd = ["/usr/sbin/runuser", "-u", "fricoll", "--", "/usr/bin/env", "-i", "-C", "/c", *env]
    cmd += ["interFoam", "-case", "/c"]
    err = SolverError("diverged", cmd, tmp_path, None, "last line")
    text = str(err)
    assert "command: /usr/sbin/runuser -u fricoll -- /usr/bin/env -i -C /c " in text
    assert "[40 OpenFOAM environment variables] interFoam -case /c\n" in text
    assert "FOAM_3=" not in text and err.command == cmd
    plain = SolverError("failed", ["simpleFoam", "-case", "/d"], tmp_path, None, "")
    assert "command: simpleFoam -case /d\n" in str(plain)
