#!/usr/bin/env python3
"""First-impression speed: the whole ``fricoll run`` against OpenFOAM alone, side by side.

Usage: .venv/bin/python scripts/measure-first-impression.py [--rounds N] [--json FILE]

Each round times, one after the other on the default scene with a warm library cache:

* ``openfoam``: ``blockMesh`` then ``simpleFoam`` run by hand on a fresh copy of the same
  case (as the solver account through runuser when root, with OpenFOAM's environment already
  set, as in a user's sourced shell; the library linked as fricoll links it);
* ``fricoll run``: the whole command, with its picture ``profile.png``;
* ``fricoll run --no-plot``.

The medians and the ratios to ``openfoam`` are printed (and written as JSON with ``--json``):
issue 10 asks for at most 2.5 and 1.5.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fricoll.base.jsonout import machine_info
from fricoll.foam.environment import find_openfoam

FRICOLL = Path(sys.executable).with_name("fricoll")


def timed(argv: list[str], **kw) -> float:
    t = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kw)
    return time.perf_counter() - t


def openfoam_alone(env, template: Path, root: Path, i: int) -> float:
    """blockMesh + simpleFoam on a fresh copy of ``template`` (0/, constant/, system/, the
    library link), as a user who has OpenFOAM's environment in their shell."""
    case = root / f"by-hand-{i}"
    case.mkdir()
    for part in ("0", "constant", "system", "dynamicCode"):
        shutil.copytree(template / part, case / part, symlinks=True)
    script = "blockMesh > log.blockMesh 2>&1 && simpleFoam > log.simpleFoam 2>&1"
    child = ["/usr/bin/env", "-i", *(f"{k}={v}" for k, v in env.env.items()), "sh", "-c", script]
    if env.account is not None:
        subprocess.run(["chown", "-R", env.account, str(case)], check=True)
        child = ["/usr/sbin/runuser", "-u", env.account, "--", *child]
    t = timed(child, cwd=case)
    if "fricoll: converged in" not in (case / "log.simpleFoam").read_text():
        raise SystemExit(f"the by-hand run in {case} did not converge")
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    env = find_openfoam()
    root = Path(tempfile.mkdtemp(prefix="fricoll-speed-"))
    root.chmod(0o755)
    try:
        timed([str(FRICOLL), "run", "--out", str(root / "warm"), "--quiet"], cwd=root)
        template = root / "warm" / "case"
        times: dict[str, list[float]] = {"openfoam": [], "run": [], "run_no_plot": []}
        for i in range(args.rounds):
            times["openfoam"].append(openfoam_alone(env, template, root, i))
            times["run"].append(
                timed([str(FRICOLL), "run", "--out", str(root / "a"), "--quiet"], cwd=root)
            )
            times["run_no_plot"].append(
                timed(
                    [str(FRICOLL), "run", "--out", str(root / "b"), "--quiet", "--no-plot"],
                    cwd=root,
                )
            )
        med = {k: statistics.median(v) for k, v in times.items()}
        result = {
            "machine": machine_info(),
            "rounds": args.rounds,
            "median_s": med,
            "all_s": times,
            "ratio_run": med["run"] / med["openfoam"],
            "ratio_run_no_plot": med["run_no_plot"] / med["openfoam"],
            "targets": {"ratio_run": 2.5, "ratio_run_no_plot": 1.5},
        }
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(
        f"median of {args.rounds} rounds: OpenFOAM alone {med['openfoam']:.3f} s, "
        f"fricoll run {med['run']:.3f} s ({result['ratio_run']:.2f}x, target 2.5x), "
        f"--no-plot {med['run_no_plot']:.3f} s ({result['ratio_run_no_plot']:.2f}x, target 1.5x)"
    )
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
