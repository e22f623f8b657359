#!/usr/bin/env python3
"""Deliberate mutations of the C++ and the Python, each of which the tests must catch.

Each mutation is one small textual change, located by a short code fragment (or one of a few
alternatives, so that it survives a reorganisation of the file; a fragment that is not found
exactly once stops the script: a stale mutation is never reported as caught). The change is
made in a copy, never in the checkout:

* C++ and case template (``foamcase/...``): ``foamcase/`` is copied to a temporary folder and
  mutated there; the tests run from the source tree with ``FRICOLL_FOAMCASE=<copy>``, so the
  mutated library compiles once under its own code hash;
* Python (``pylib/...``): ``pylib/ tests/ foamcase/ scenes/ pyproject.toml`` are copied with
  ``cp -r``, mutated there, and the tests run in the copy with ``PYTHONPATH=<copy>/pylib``
  first on the path.

The tests are ``pytest -x`` on TESTS (the OpenFOAM accuracy tests first, then the theory
tests). A mutation is caught when pytest exits with status 1 (a test failed or errored); any
other status (usage error, collection error, timeout) is reported as such, not as caught. The
unmutated copy must pass first (the baseline row). Results: a JSON file and a Markdown table.

    .venv/bin/python scripts/mutations.py [--source checkout|HEAD] [--only ID ...]
        [--json docs/data/mutations.json] [--markdown table.md]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
VENV_PYTHON = ROOT / ".venv" / "bin" / "python"
COPIED = ("pylib", "tests", "foamcase", "scenes", "pyproject.toml")
TESTS = [
    "tests/test_foam_accuracy.py",
    "tests/test_theory.py",
    "tests/test_mu_i.py",
]
TIMEOUT_S = 1800.0


@dataclass(frozen=True)
class Mutation:
    """One change: in ``path``, the first of ``edits`` (regex, replacement) that matches once."""

    id: str
    path: str  #: relative to the repository
    change: str  #: what the change means, for the table
    edits: tuple[tuple[str, str], ...]

    @property
    def cpp(self) -> bool:
        return self.path.startswith("foamcase/")


def _lit(s: str) -> str:
    return re.escape(s)


MUTATIONS: list[Mutation] = [
    # --- C++ of the coded source and the case template ------------------------------------
    Mutation(
        "cpp-collisional-exponent",
        "foamcase/granularStress/granularStressLaw.H",
        "collisional stress b gd^2 -> b gd^2.001",
        ((_lit("tauOverGd = k*sig/r + b*gd;"), "tauOverGd = k*sig/r + b*Foam::pow(gd, 1.001);"),),
    ),
    Mutation(
        "cpp-friction-1.002",
        "foamcase/granularStress/granularStressLaw.H",
        "Coulomb stress k sigma' scaled by 1.002",
        ((_lit("tauOverGd = k*sig/r + b*gd;"), "tauOverGd = 1.002*k*sig/r + b*gd;"),),
    ),
    Mutation(
        "cpp-sigma-sin-for-cos",
        "foamcase/granularStress/granularStressLaw.H",
        "sigma' = rho' g sin(theta)(h - y) instead of cos(theta)",
        ((_lit("return rhoB*g*cosTheta*max("), "return rhoB*g*sinTheta*max("),),
    ),
    Mutation(
        "cpp-mu-i-exponent",
        "foamcase/granularStress/granularStressLaw.H",
        "mu(I): gd_0 = I_0 (P/rho_p)^0.501/d instead of ^0.5",
        ((_lit("I0*Foam::sqrt(sig/rhoP)/d"), "I0*Foam::pow(sig/rhoP, 0.501)/d"),),
    ),
    Mutation(
        "cpp-regularisation",
        "foamcase/granularStress/granularStressLaw.H",
        "shear-rate floor doubled in the regularised Coulomb term",
        (
            (
                _lit("const scalar r2 = gd*gd + gdReg*gdReg;"),
                "const scalar r2 = gd*gd + 4*gdReg*gdReg;",
            ),
        ),
    ),
    Mutation(
        "cpp-bed-height",
        "foamcase/granularStress/granularStressLaw.H",
        "bed 0.001 h higher in sigma'(y)",
        (
            (
                _lit('yBed = dict.get<scalar>("bedLevel");'),
                'yBed = dict.get<scalar>("bedLevel") + 1e-3*h;',
            ),
        ),
    ),
    Mutation(
        "cpp-newton-sign",
        "foamcase/granularStress/granularStressAddSup.C",
        "sign of the explicit Newton correction (nuS - nuT) flux",
        ((_lit("eqn += fvc::div((nuS - nuT)*"), "eqn -= fvc::div((nuS - nuT)*"),),
    ),
    Mutation(
        "cpp-fluid-stress-dropped",
        "foamcase/template/constant/transportProperties",
        "fluid viscosity nu -> 1e-30 in the template (fluid stress dropped)",
        ((r"(?m)^nu(\s+)\S+;", r"nu\g<1>1e-30;"),),
    ),
    # --- Python ---------------------------------------------------------------------------
    Mutation(
        "py-eq31-factor",
        "pylib/fricoll/core/theory.py",
        "eq (31) q = V h -> 1.001 V h",
        ((_lit("return _a(V) * _a(h)\n"), "return 1.001 * _a(V) * _a(h)\n"),),
    ),
    Mutation(
        "py-cell-mean-midpoint",
        "pylib/fricoll/core/theory.py",
        "cell mean of (30) replaced by its value at the cell centre",
        (
            (
                _lit(
                    "return (velocity_antiderivative(y_high, h, V) - "
                    "velocity_antiderivative(y_low, h, V)) / ("
                ),
                "return velocity(0.5 * (y_low + y_high), h, V) + 0.0 / (",
            ),
        ),
    ),
    Mutation(
        "py-density-ratio",
        "pylib/fricoll/core/flow.py",
        "rho'/rho scaled by 1.001 in the scene's flow constants",
        ((_lit("ratio = rho_b / rho\n"), "ratio = 1.001 * rho_b / rho\n"),),
    ),
    Mutation(
        "py-graded-faces",
        "pylib/fricoll/core/reference.py",
        "graded faces: ratio grading^(1/N) instead of grading^(1/(N-1))",
        ((_lit("lam = grading ** (1.0 / (cells - 1))"), "lam = grading ** (1.0 / cells)"),),
    ),
    Mutation(
        "py-law-regularisation",
        "pylib/fricoll/core/local_law.py",
        "shear-rate floor doubled in the Python law (C++ unchanged)",
        ((_lit("r2 = gd**2 + self.gd_reg**2"), "r2 = gd**2 + 4.0 * self.gd_reg**2"),),
    ),
    Mutation(
        "py-floor-x10",
        "pylib/fricoll/core/numerics.py",
        "shear-rate floor x10 (both the case and the Python law)",
        (
            (
                _lit("return scene.solver.regularization * ref.bed_shear_rate * floor_factor"),
                "return 10.0 * scene.solver.regularization * ref.bed_shear_rate * floor_factor",
            ),
        ),
    ),
    Mutation(
        "py-direct-bed-distance",
        "pylib/fricoll/solvers/direct.py",
        "in-process solve: bed gradient distance x1.01",
        ((_lit("dist[0] = yc[0] - faces[0]\n"), "dist[0] = 1.01 * (yc[0] - faces[0])\n"),),
    ),
    Mutation(
        "py-viscous-reference-flux",
        "pylib/fricoll/solvers/direct.py",
        "viscous reference: int (s - a) gd instead of int (b - s) gd in the volume flux",
        (
            (
                _lit("dq_int = (gd * (b[:, None] - s)).sum(axis=1)"),
                "dq_int = (gd * (s - a[:, None])).sum(axis=1)",
            ),
        ),
    ),
    Mutation(
        "py-case-gravity",
        "pylib/fricoll/foam/case.py",
        "case writer: downslope gravity x1.001",
        ((_lit("c.gravity * math.sin(c.theta)"), "1.001 * c.gravity * math.sin(c.theta)"),),
    ),
]


class StaleMutation(RuntimeError):
    """A mutation's fragment is not found exactly once: the list is out of date."""


def apply(m: Mutation, tree: Path) -> str:
    """Apply ``m`` to the file under ``tree``; return the fragment replaced. Raise if stale."""
    path = tree / m.path
    text = path.read_text()
    for pattern, repl in m.edits:
        found = len(re.findall(pattern, text))
        if found == 1:
            new, n = re.subn(pattern, repl, text, count=1)
            assert n == 1 and new != text
            path.write_text(new)
            return re.search(pattern, text).group(0)  # type: ignore[union-attr]
        if found > 1:
            raise StaleMutation(f"{m.id}: fragment {pattern!r} found {found} times in {m.path}")
    raise StaleMutation(f"{m.id}: none of the fragments of {m.path} found: {m.edits}")


def _copy_tree(src: Path, dst: Path) -> None:
    dst.mkdir(parents=True)
    for name in COPIED:
        if (src / name).is_dir():
            shutil.copytree(src / name, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src / name, dst / name)


def _source(kind: str, work: Path) -> Path:
    """The tree the copies are made from: a snapshot of the checkout as it is now (other
    edits during the run do not reach it), or ``git archive HEAD``."""
    if kind == "checkout":
        _copy_tree(ROOT, work / "checkout")
        return work / "checkout"
    dst = work / "head"
    dst.mkdir()
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "HEAD", *COPIED], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(dst)], input=archive.stdout, check=True)
    return dst


_SUMMARY = re.compile(r"^(FAILED|ERROR) (\S+)(?: - (.*))?$", re.M)


def run_tests(
    tree: Path,
    foamcase: Path | None,
    python_tree: Path,
    tests: list[str] = TESTS,
    keyword: str | None = None,
) -> dict[str, Any]:
    """pytest -x on ``tests`` in ``tree``; the package from ``python_tree``/pylib."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(python_tree / "pylib"), *filter(None, [env.get("PYTHONPATH")])]
    )
    env["FRICOLL_REQUIRE_OPENFOAM"] = "1"
    env["COLUMNS"] = "400"  # keep the reason on pytest's short summary line
    env.pop("FRICOLL_FOAMCASE", None)
    if foamcase is not None:
        env["FRICOLL_FOAMCASE"] = str(foamcase)
    cmd = [str(VENV_PYTHON), "-m", "pytest", "-x", "-q", "-rfE", "-p", "no:cacheprovider", *tests]
    if keyword:
        cmd += ["-k", keyword]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(
            cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=TIMEOUT_S
        )
        status, out = r.returncode, r.stdout + r.stderr
    except subprocess.TimeoutExpired as exc:
        status = None
        out = (exc.stdout or b"").decode() if isinstance(exc.stdout, bytes) else exc.stdout or ""
    wall = time.perf_counter() - t0
    m = _SUMMARY.search(out)
    by, why = (m.group(2), (m.group(3) or "")[:200]) if m else (None, None)
    if why is not None and len(why.strip()) < 20:  # numpy: the message starts on later lines
        details = [ln[1:].strip() for ln in out.splitlines() if ln.startswith("E ")]
        why = "; ".join(d for d in details if d and d != "AssertionError:")[:200] or why
    counts = re.findall(r"^=*\s*(.*(?:passed|failed|error).*?)\s*=*$", out, re.M)
    return {
        "status": status,
        "caught_by": by,
        "kind": m.group(1) if m else None,
        "reason": why,
        "counts": counts[-1] if counts else None,
        "time_s": round(wall, 1),
        "tail": out[-3000:],
    }


def run_one(
    m: Mutation | None,
    source: Path,
    work: Path,
    tests: list[str] = TESTS,
    keyword: str | None = None,
) -> dict[str, Any]:
    """Baseline (``m`` None) or one mutation, in a fresh copy under ``work``."""
    name = m.id if m else "baseline"
    dst = work / name
    if m is None or not m.cpp:
        _copy_tree(source, dst)
        fragment = apply(m, dst) if m else None
        # the baseline also pins the foamcase copy, as the C++ rows do
        res = run_tests(dst, dst / "foamcase", dst, tests, keyword)
    else:
        shutil.copytree(source / "foamcase", dst / "foamcase")
        fragment = apply(m, dst)
        res = run_tests(source, dst / "foamcase", source, tests, keyword)
    res.update(id=name, path=m.path if m else "-", change=m.change if m else "none")
    res["fragment"] = fragment
    if m is None:
        res["result"] = "pass" if res["status"] == 0 else "BASELINE FAILS"
    elif res["status"] == 1 and res["caught_by"]:
        res["result"] = "caught"
    elif res["status"] == 0:
        res["result"] = "NOT CAUGHT"
    else:
        res["result"] = f"pytest status {res['status']} (not a test failure)"
    return res


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| mutation | file | change | result | caught by (first failure) | time [s] |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        by = f"`{r['caught_by'].split('/')[-1]}`" if r["caught_by"] else r["counts"] or ""
        if r["reason"]:
            by += ": " + r["reason"][:110].replace("|", "/")
        lines.append(
            f"| {r['id']} | `{r['path']}` | {r['change']} | {r['result']} | {by} | "
            f"{r['time_s']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--source", choices=("checkout", "HEAD"), default="checkout")
    p.add_argument("--only", nargs="*", help="mutation ids (default: all)")
    p.add_argument("--json", type=Path, help="write the rows and the machine here")
    p.add_argument("--markdown", type=Path, help="write the table here")
    p.add_argument("--no-baseline", action="store_true")
    p.add_argument("--tests", nargs="+", default=TESTS, help=f"test files (default {TESTS})")
    p.add_argument("-k", dest="keyword", help="pytest -k expression")
    p.add_argument(
        "--extra-test",
        nargs="*",
        type=Path,
        default=[],
        help="test files copied into the source's tests/ first (e.g. an older version)",
    )
    p.add_argument("--check", action="store_true", help="only check that every fragment is found")
    args = p.parse_args(argv)
    chosen = [m for m in MUTATIONS if not args.only or m.id in args.only]
    if args.only and len(chosen) != len(args.only):
        known = sorted(m.id for m in MUTATIONS)
        p.error(f"--only: unknown id in {args.only}; known: {known}")
    sys.path.insert(0, str(ROOT / "pylib"))
    from fricoll.base.jsonout import machine_info

    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="fricoll-mutations-") as tmp:
        work = Path(tmp)
        os.chmod(work, 0o755)  # the solver account compiles in copies of foamcase/
        source = _source(args.source, work)
        for extra in args.extra_test:
            shutil.copy2(extra, source / "tests" / extra.name)
        if args.check:
            for m in chosen:
                probe = work / "check" / m.id
                probe.parent.mkdir(parents=True, exist_ok=True)
                (probe / m.path).parent.mkdir(parents=True)
                shutil.copy2(source / m.path, probe / m.path)
                print(f"{m.id:28s} {m.path}: {apply(m, probe)!r}")
            return 0
        todo: list[Mutation | None] = [*chosen] if args.no_baseline else [None, *chosen]
        for mut in todo:
            row = run_one(mut, source, work, args.tests, args.keyword)
            rows.append(row)
            print(
                f"{row['id']:28s} {row['result']:12s} {row['caught_by'] or ''} "
                f"({row['time_s']:.0f} s) {row['reason'] or ''}",
                flush=True,
            )
            if mut is None and row["result"] != "pass":
                print(row["tail"], file=sys.stderr)
                return 1
    table = markdown(rows)
    print(table)
    report = {
        "command": "scripts/mutations.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "source": args.source,
        "tests": args.tests,
        "keyword": args.keyword,
        "machine": machine_info(),
        "rows": [{k: v for k, v in r.items() if k != "tail"} for r in rows],
    }
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    if args.markdown:
        args.markdown.write_text(table)
    bad = [r for r in rows if r["result"] not in ("caught", "pass")]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
