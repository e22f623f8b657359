"""Run one OpenFOAM application on a case: one ``log.<app>``, a progress bar, clear failures.

The application runs with the case as working directory and the environment of
:class:`~fricoll.foam.environment.FoamEnvironment`; as root through ``runuser`` with a minimal
environment of its own (:meth:`~fricoll.foam.environment.FoamEnvironment.command`,
:meth:`~fricoll.foam.environment.FoamEnvironment.popen_env`). Each output line goes to the log
and to an optional monitor, which may stop the run by returning a cause (divergence). A failure
raises :class:`~fricoll.base.errors.SolverError` with the command, exit status and the log's
tail; the case is left as it is. Ctrl-C stops the application, waits for it, and re-raises.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fricoll.base import safefs
from fricoll.base.errors import SolverError
from fricoll.foam.environment import FoamEnvironment

TAIL_LINES = 30
_TIME_LINE = re.compile(r"^Time = (\S+)$")
_FATAL = re.compile(  # not the banner's "trapFpe: Floating point exception trapping enabled"
    r"FOAM FATAL|^\s*Floating point exception\s*$|sigFpe::sigHandler|sigSegv::sigHandler"
    r"|Segmentation fault"
)

Monitor = Callable[[str], str | None]


@dataclass(frozen=True)
class AppRun:
    """A finished application run."""

    command: list[str]
    log: Path
    wall_time_s: float
    last_time: str | None  #: last ``Time = `` value seen
    tail: str


def run_app(
    env: FoamEnvironment,
    app: str,
    case: Path,
    args: tuple[str, ...] = (),
    monitor: Monitor | None = None,
    progress_total: int | None = None,
    log_name: str | None = None,
    timeout_s: float | None = None,
    launcher: tuple[str, ...] = (),
) -> AppRun:
    """Run ``app`` on ``case``; raise SolverError on failure or when ``monitor`` objects.

    With ``timeout_s`` the application is stopped after that many seconds of wall time and
    the cause is ``timed out: ...``: a run can never hang, even one that stops printing.
    ``launcher`` goes before the application, e.g. ``("stdbuf", "-oL")`` for line-buffered
    output when the monitor timestamps lines.
    """
    name = log_name or f"log.{app}"
    if "/" in name or name in ("", ".", ".."):
        raise ValueError(f"log_name {name!r}: must be a plain file name (no '/')")
    log = case / name
    as_account = env.account is not None
    # as root: runuser gets a minimal environment and cwd "/"; the child gets OpenFOAM's
    # environment and changes into the case itself (env -C), already as the account
    cmd = env.command([*launcher, app, "-case", str(case), *args], cwd=case if as_account else None)
    popen_env = env.popen_env()
    if not as_account:
        popen_env["PWD"] = str(case)
    tail: deque[str] = deque(maxlen=TAIL_LINES)
    bar = _progress(app, progress_total)
    last_time: str | None = None
    cause: str | None = None
    t0 = time.perf_counter()
    # The log is created afresh relative to the case folder's fd (a planted symlink or FIFO of
    # that name is unlinked, never followed) and line-buffered: a killed run leaves it on disk.
    case_fd = safefs.open_dir(case)
    try:
        log_fd = safefs.create_file(case_fd, name, 0o644)
    finally:
        os.close(case_fd)
    with os.fdopen(log_fd, "w", buffering=1) as fh:
        proc = subprocess.Popen(
            cmd,
            cwd="/" if as_account else case,
            env=popen_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            start_new_session=True,
        )
        timed_out = threading.Event()
        timer: threading.Timer | None = None
        if timeout_s is not None:

            def _expire() -> None:
                timed_out.set()
                _stop(proc)

            timer = threading.Timer(timeout_s, _expire)
            timer.daemon = True
            timer.start()
        try:
            assert proc.stdout is not None
            for line in proc.stdout:
                fh.write(line)
                line = line.rstrip("\n")
                tail.append(line)
                if (m := _TIME_LINE.match(line)) is not None:
                    last_time = m.group(1)
                    if bar is not None:
                        bar.update(1)
                if monitor is not None and cause is None and (cause := monitor(line)):
                    _stop(proc)
                    break
            proc.wait()
        except KeyboardInterrupt:
            _stop(proc)
            _drain(proc, fh)  # what the solver wrote before it stopped, into its log
            raise
        finally:
            if timer is not None:
                timer.cancel()
            if bar is not None:
                bar.close()
            if proc.poll() is None:
                _stop(proc)
    wall = time.perf_counter() - t0
    text = "\n".join(tail)
    if cause is None and timed_out.is_set():
        cause = (
            f"timed out: {app} stopped after {timeout_s:g} s of wall time "
            f"(last iteration {last_time})"
        )
    if cause is None and proc.returncode != 0:
        fatal = next((ln for ln in tail if _FATAL.search(ln)), None)
        cause = f"{app} failed" + (f": {fatal.strip()}" if fatal else "")
    if cause is None and any(_FATAL.search(ln) for ln in tail):
        cause = f"{app} reported a fatal error"
    if cause is not None:
        raise SolverError(
            cause,
            cmd,
            case,
            log,
            text,
            None if proc.returncode in (None, -signal.SIGTERM) else proc.returncode,
        )
    return AppRun(cmd, log, wall, last_time, text)


def run_solver(
    env: FoamEnvironment,
    app: str,
    case: Path,
    parallel: int,
    monitor: Monitor | None,
    timeout_s: float | None,
    timings: dict[str, float],
) -> AppRun:
    """Run the solver ``app`` on ``case``: serial, or decomposePar (its time into ``timings``)
    then ``mpirun -np parallel app -parallel`` (the case has its decomposeParDict)."""
    if parallel > 1:
        timings["decomposePar_s"] = run_app(env, "decomposePar", case).wall_time_s
        return run_app(
            env,
            app,
            case,
            args=("-parallel",),
            monitor=monitor,
            timeout_s=timeout_s,
            launcher=("mpirun", "-np", str(parallel)),
        )
    return run_app(env, app, case, monitor=monitor, timeout_s=timeout_s)


def _drain(proc: subprocess.Popen, fh: Any) -> None:
    """Write what is left in the stopped application's output pipe to its log, without
    waiting for more (mpirun forwards its ranks' output in blocks: the last steps before a
    stop are still in the pipe)."""
    if proc.stdout is None:
        return
    with contextlib.suppress(OSError, ValueError):
        fd = proc.stdout.fileno()
        os.set_blocking(fd, False)
        while chunk := os.read(fd, 1 << 16):
            fh.write(chunk.decode(errors="replace"))


def _stop(proc: subprocess.Popen) -> None:
    """Terminate the application's process group (runuser and the solver) and wait."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _progress(app: str, total: int | None):
    if total is None or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=app, unit="it", leave=False, dynamic_ncols=True)


def finish_case(
    env: FoamEnvironment,
    case: Path,
    vtk: bool,
    collect: Callable[[Path], Path] | None,
    timings: dict[str, float],
) -> tuple[Path, Path | None]:
    """After a converged run: ``foamToVTK`` if ``vtk``, then ``collect(case)`` (the folder the
    results are read from: as root a copy out of the solver account's case). Returns that
    folder and the VTK file relative to the case (None without ``vtk``); times both."""
    vtk_rel = None
    if vtk:
        from fricoll.foam.vtk import write_vtk

        t = time.perf_counter()
        vtk_rel = write_vtk(env, case).relative_to(case)
        timings["vtk_s"] = time.perf_counter() - t
    t = time.perf_counter()
    local = collect(case) if collect is not None else case
    timings["collect_s"] = time.perf_counter() - t
    return local, vtk_rel
