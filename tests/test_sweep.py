"""``fricoll sweep`` end to end with real OpenFOAM runs, on a local Dask cluster and through a
real ``dask scheduler`` with ``dask worker`` processes on localhost (issue 9, "Sweeps").

The 40-point design crosses 4 slopes, 5 depths and both granular closures of the dry sand
chute: 25 points are inside a steady window and run, 15 are refused with their reason.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fricoll.api import load_scene
from fricoll.foam.environment import FoamEnvironment

pytestmark = pytest.mark.openfoam

BIN = Path(sys.executable).parent
FRICOLL = str(BIN / "fricoll")
DASK = str(BIN / "dask")
SLOPES = "channel.slope=30:36:4"  # 30, 32, 34, 36 deg
DEPTHS = "channel.depth=0.02:0.1:5"  # 0.02 ... 0.1 m
GRID = ["dry-sand-chute", "--vary", SLOPES, "--vary", DEPTHS, "--closure"]
PNG = b"\x89PNG\r\n\x1a\n"


def _sweep(*args: str, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [FRICOLL, "sweep", *args, "--quiet"], capture_output=True, text=True, timeout=timeout
    )


def _plane_discharge(slope: float, depth: float, closure: str) -> float:
    """q of the plane from the formulas themselves (eq 31; the Bagnold profile of mu(I))."""
    s = load_scene("dry-sand-chute")
    m, g, th = s.material, s.channel.gravity, math.radians(slope)
    rho, rho_b = m.mixture_density, m.buoyant_density
    if closure == "mu-i":
        mu = rho * math.tan(th) / rho_b
        mod = s.model
        inertial = mod.I_0 * (mu - mod.mu_s) / (mod.mu_2 - mu)
        c = (
            inertial
            / m.particle_diameter
            * math.sqrt(rho_b * g * math.cos(th) / m.particle_density)
        )
        return 0.4 * c * depth**2.5
    k = s.friction_coefficient
    V = s.model.A * math.sqrt(g * m.radius * math.cos(th) * (math.tan(th) - k * rho_b / rho))
    return V * depth


def _check_grid_table(df: pd.DataFrame) -> None:
    assert len(df) == 40
    assert df["status"].value_counts().to_dict() == {"ok": 25, "invalid": 15}
    for col in (
        "channel.slope",
        "channel.depth",
        "model.closure",
        "material.particle_density",
        "discharge_foam_m2_s",
        "iterations",
        "status",
        "reason",
        "regime",
    ):
        assert col in df.columns, col
    refused = df[df["status"] == "invalid"]
    assert refused["reason"].str.contains(r"\[channel\] slope = ").all()
    assert set(refused["regime"]) == {"immature sliding flow", "accelerating (above theta_2)"}
    ok = df[df["status"] == "ok"]
    for _, r in ok.iterrows():
        q = _plane_discharge(r["channel.slope"], r["channel.depth"], r["model.closure"])
        # the row is the run of its own point: its theory is the formula's at its values ...
        assert r["discharge_theory_m2_s"] == pytest.approx(q, rel=1e-9)
        # ... and OpenFOAM is close to it (mu(I) at 32 deg, near theta_2, is the worst: 1 %)
        assert r["discharge_foam_m2_s"] == pytest.approx(q, rel=2e-2)


def test_forty_point_sweep_on_the_local_cluster_then_cached(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    first = _sweep(*GRID, "--out", str(out))
    assert first.returncode == 0, first.stderr
    assert "40 points: 25 ok, 15 refused; 25 run on" in first.stdout
    df = pd.read_parquet(out / "results.parquet")
    _check_grid_table(df)
    csv = pd.read_csv(out / "results.csv")
    assert list(csv.columns) == list(df.columns) and len(csv) == 40
    numbers = json.loads((out / "sweep.json").read_text())
    for curve in numbers["rating_curve"]:
        assert curve["fitted_exponent"] == pytest.approx(curve["theory_exponent"], abs=0.01)
    assert {c["closure"] for c in numbers["rating_curve"]} == {"frictional-collisional", "mu-i"}
    for fig in ("rating_curve.png", "regime_map.png"):
        assert (out / fig).read_bytes()[:8] == PNG
    assert "not drawn" in numbers["figures"]["sensitivity"]
    assert len(list((out / "runs").iterdir())) == 25  # one folder per run, none for refusals

    again = _sweep(*GRID, "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert "25 ok, 15 refused; 0 run, 25 cached" in again.stdout
    df2 = pd.read_parquet(out / "results.parquet")
    assert df2["discharge_foam_m2_s"].equals(df["discharge_foam_m2_s"])
    assert df2["cached"].sum() == 25


def _start(cmd: list[str], log: Path) -> subprocess.Popen[bytes]:
    fh = log.open("wb")
    return subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _wait_for(cond, timeout: float, what: str) -> None:
    t = time.monotonic()
    while not cond():
        if time.monotonic() - t > timeout:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


def _done(out: Path) -> int:
    return len(list((out / "runs").glob("*/point.json"))) if (out / "runs").exists() else 0


def test_sweep_through_an_external_scheduler_survives_a_killed_worker(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    """A real ``dask scheduler`` and two ``dask worker`` processes; one worker is killed
    (SIGKILL, with its nanny) while the sweep runs: the other finishes every point, and the
    numbers are those of the local cluster's sweep bit for bit."""
    from distributed import Client

    sched_file = tmp_path / "scheduler.json"
    procs = [
        _start(
            [
                DASK,
                "scheduler",
                "--scheduler-file",
                str(sched_file),
                "--port",
                "0",
                "--no-dashboard",
            ],
            tmp_path / "scheduler.log",
        )
    ]
    try:
        _wait_for(sched_file.exists, 60, "the scheduler file")
        address = json.loads(sched_file.read_text())["address"]
        for i in range(2):
            procs.append(
                _start(
                    [
                        DASK,
                        "worker",
                        "--scheduler-file",
                        str(sched_file),
                        "--nworkers",
                        "1",
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                    ],
                    tmp_path / f"worker{i}.log",
                )
            )
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        out = tmp_path / "sweep"
        sweep = subprocess.Popen(
            [FRICOLL, "sweep", *GRID, "--out", str(out), "--scheduler", address, "--quiet"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _wait_for(lambda: _done(out) >= 4 or sweep.poll() is not None, 300, "4 finished points")
        assert sweep.poll() is None, "the sweep finished before a worker could be killed"
        os.killpg(procs[1].pid, signal.SIGKILL)
        stdout, stderr = sweep.communicate(timeout=600)
        assert sweep.returncode == 0, stderr
        assert f"25 run on 2 worker(s) ({address})" in stdout
        df = pd.read_parquet(out / "results.parquet")
        _check_grid_table(df)
        workers = {json.loads(p.read_text())["worker"] for p in (out / "runs").glob("*/point.json")}
        assert workers  # the records say where they ran
        local = tmp_path / "local"
        assert _sweep(*GRID, "--out", str(local), "--workers", "1").returncode == 0
        dl = pd.read_parquet(local / "results.parquet")
        assert np.array_equal(
            dl["discharge_foam_m2_s"].to_numpy(),
            df["discharge_foam_m2_s"].to_numpy(),
            equal_nan=True,
        )
    finally:
        for p in reversed(procs):
            _stop(p)


def test_an_interrupted_sweep_resumes_where_it_stopped(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    args = [
        FRICOLL,
        "sweep",
        "dry-sand-chute",
        "--vary",
        "channel.slope=32:36:4",
        "--vary",
        "channel.depth=0.02:0.1:4",
        "--out",
        str(out),
        "--workers",
        "1",
        "--quiet",
    ]
    proc = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a terminal's foreground run: SIGINT at its default even when these tests were started
        # in the background by a non-interactive shell (which starts them with SIGINT ignored)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    _wait_for(lambda: _done(out) >= 3 or proc.poll() is not None, 300, "3 finished points")
    assert proc.poll() is None, "the sweep finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    stopped = pd.read_parquet(out / "results.parquet")
    assert json.loads((out / "sweep.json").read_text())["interrupted"] is True
    done_before = {
        p.parent.name: json.loads(p.read_text())["started_unix_s"]
        for p in (out / "runs").glob("*/point.json")
    }
    assert 3 <= len(done_before) < 16
    assert (stopped["status"] == "pending").sum() >= 16 - len(done_before) - 1

    resumed = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    df = pd.read_parquet(out / "results.parquet")
    assert (df["status"] == "ok").all() and len(df) == 16
    assert df["cached"].sum() >= len(done_before)
    for key, started in done_before.items():  # a finished point is read back, not run again
        record = json.loads((out / "runs" / key / "point.json").read_text())
        assert record["started_unix_s"] == started


def test_a_failed_point_is_a_row_with_its_cause_and_its_case(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    args = ["dry-sand-chute", "--vary", "solver.max_iterations=3,2000", "--out", str(out)]
    r = _sweep(*args)
    assert r.returncode == 0, r.stderr
    assert "1 ok, 1 failed; 2 run" in r.stdout
    df = pd.read_parquet(out / "results.parquet").set_index("solver.max_iterations")
    assert df.loc[3, "status"] == "failed"
    assert "iteration limit 3" in df.loc[3, "reason"]
    kept = Path(df.loc[3, "case_kept"])
    assert (kept / "system" / "controlDict").exists() and list(kept.glob("log.*"))
    assert df.loc[2000, "status"] == "ok"
    assert "1 ok, 1 failed; 0 run, 2 cached" in _sweep(*args).stdout  # a failure is kept
    retried = _sweep(*args, "--retry-failed")
    assert "1 ok, 1 failed; 1 run on 2 worker(s) (local), 1 cached" in retried.stdout


def test_sampled_design_gives_the_sensitivity(foam: FoamEnvironment, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    r = _sweep(
        "dry-sand-chute",
        "--vary",
        "model.A=uniform:0.6:1.0",
        "--vary",
        "model.C=uniform:0.3:0.6",
        "--samples",
        "8",
        "--seed",
        "1",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    sens = pd.read_csv(out / "sensitivity.csv").set_index("output")
    # q = V h with V proportional to A (eq 31) and C absent from it: the rank correlation of
    # the discharge with A is 1, and C does not order it
    assert sens.loc["discharge_foam_m2_s", "spearman[model.A]"] > 0.95
    assert (out / "sensitivity.png").read_bytes()[:8] == PNG
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 8 and df["model.A"].between(0.6, 1.0).all()


def test_width_sweep_of_a_section_draws_the_sidewall_curve(
    foam: FoamEnvironment, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    r = _sweep(
        "flume-rough-walls",
        "--vary",
        "channel.width=0.1,0.3,0.9",
        "--vary",
        "mesh.cells_across=10",
        "--vary",
        "mesh.cells_depth=16",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    df = pd.read_parquet(out / "results.parquet").sort_values("channel.width")
    assert (df["status"] == "ok").all()
    ratio = df["discharge_per_width_over_1d"].to_numpy()
    assert np.all(np.diff(ratio) > 0) and np.all((ratio > 0) & (ratio < 1))
    assert (out / "sidewall_curve.png").read_bytes()[:8] == PNG
    assert "discharge_foam_m3_s" in df.columns
