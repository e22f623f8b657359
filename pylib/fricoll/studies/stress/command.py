"""`fricoll stress`: the sweep and its command line."""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from fricoll.post.text import fmt as _fmt
from fricoll.studies.stress.analyse import checks, derive, num, targets_met
from fricoll.studies.stress.measure import run_one
from fricoll.studies.stress.plan import DEFAULT_TIMEOUT_S, REGULARIZATION_TOL, plan
from fricoll.studies.stress.report import machine, report, write_csv


def sweep(
    out: Path,
    quick: bool = False,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    keep: bool = False,
    command: str = "fricoll stress",
    log=sys.stderr,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Run the sweep; write ``stress.csv`` and ``stress.md`` into ``out``; return rows, checks."""
    from fricoll.foam.environment import find_openfoam

    env = find_openfoam()
    specs = plan(quick)
    out.mkdir(parents=True, exist_ok=True)
    root = out / "runs"
    if root.exists():
        shutil.rmtree(root)
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    width = len(str(len(specs)))
    invalid: set[tuple] = set()
    for i, spec in enumerate(specs, 1):
        if not spec.control and spec.point() in invalid:
            continue  # an invalid combination is recorded once, not once per initial field
        rid = f"{i:0{width}d}"
        row = run_one(spec, rid, root, timeout_s, keep)
        rows.append(row)
        if row["outcome"] == "invalid" and not spec.control:
            invalid.add(spec.point())
        if log is not None:
            print(
                f"[{rid}/{len(specs)}] {spec.group} {spec.control or ''} {spec.material} "
                f"{spec.slope} h/R={spec.h_over_R:g} A={row['A']} C={row['C']} "
                f"cells={spec.cells} grading={spec.grading:g} reg={spec.regularization:g} "
                f"cap={spec.viscosity_cap:g} {spec.initial} {spec.linearization}: "
                f"{row['outcome']} it={row['iterations']} "
                f"{_fmt(num(row['wall_time_s']), '.2f')} s {row['cause'][:120]}",
                file=log,
                flush=True,
            )
    derive(rows)
    meta = {
        "command": command,
        "machine": machine() + f"; OpenFOAM {env.version}",
        "wall_time_s": time.perf_counter() - t0,
        "timeout_s": timeout_s,
    }
    write_csv(rows, out / "stress.csv")
    (out / "stress.md").write_text(report(rows, meta))
    if root.exists() and not any(root.iterdir()):
        root.rmdir()
    return rows, {**checks(rows), "edge": checks(rows, beyond=True), **meta, "rows": len(rows)}


def cmd_stress(args: argparse.Namespace) -> int:
    out = Path(args.out)
    command = "fricoll stress" + (" --quick" if args.quick else "") + f" --out {args.out}"
    _rows, c = sweep(
        out,
        quick=args.quick,
        timeout_s=args.timeout,
        keep=args.keep,
        command=command,
        log=None if args.quiet else sys.stderr,
    )
    e = c["edge"]
    print(
        f"stress: {c['rows']} runs in {c['wall_time_s']:.0f} s; the issue's axes: "
        f"{c['converged']}/{c['valid']} valid runs converged ({c['invalid_skipped']} invalid "
        f"combinations skipped), max q spread across initial fields "
        f"{_fmt(c['max_q_spread_initial'])}, max q change for 10x regularization "
        f"{_fmt(c['max_q_change_reg_x10'])}, controls as expected "
        f"{c['controls_as_expected']}/{c['controls']}: "
        f"{'all targets met' if targets_met(c) else 'targets NOT met'}"
    )
    if e["runs"]:
        print(
            f"  beyond the axes (edge): {e['converged']}/{e['valid']} converged, max q spread "
            f"{_fmt(e['max_q_spread_initial'])}, max q change for 10x regularization "
            f"{_fmt(e['max_q_change_reg_x10'])} ({e['reg_over_tol']} runs over "
            f"{REGULARIZATION_TOL:g})"
        )
    print(f"  results in {out}/ (stress.csv, stress.md)")
    return 0 if targets_met(c) else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``stress`` sub-command."""
    p = sub.add_parser(
        "stress",
        help="stability sweep that tries to break the solver (table of converged/failed runs)",
        description="Run the stability sweep (docs/stability.md): every valid run must converge "
        "to the same discharge from every initial field; impossible configurations must fail "
        "with their documented cause. Exit status 1 when a target is missed.",
    )
    p.add_argument("--quick", action="store_true", help="a small subset of the hardest cases")
    p.add_argument(
        "--out",
        default="fricoll-out/stress",
        metavar="DIR",
        help="output folder (default fricoll-out/stress)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall-clock limit of each simpleFoam run (default {DEFAULT_TIMEOUT_S:g} s)",
    )
    p.add_argument("--keep", action="store_true", help="keep the cases of successful runs")
    p.add_argument("--quiet", action="store_true", help="no line per run on stderr")
    p.set_defaults(func=cmd_stress)
