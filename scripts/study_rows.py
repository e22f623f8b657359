"""The loop the study scripts share: runs side by side, each a row of one CSV file.

``run_rows(one, todo, path, fields, jobs, describe)`` maps ``one`` over ``todo`` on ``jobs``
processes and writes each returned row to ``path`` as it arrives (flushed, so a stopped study
keeps its finished rows), printing ``describe(row)``; returns the rows in ``todo``'s order.
``markdown_table(rows, columns, text, fmt)``: the rows as a markdown table.
``busy_cpu()`` and ``busy_since(mark)``: the machine's busy cores over a span (/proc/stat).
``richardson(coarse, mid, fine, ratio)``: the observed order and the extrapolated value.
``attempt(data, run_dir, timeout_s, log_facts)``: one fricoll run of a stress sweep, its
failure a row's entries.
"""

from __future__ import annotations

import csv
import math
import os
import shutil
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

Row = dict[str, Any]


def run_rows(
    one: Callable[[Any], Row],
    todo: Iterable[Any],
    path: Path,
    fields: Sequence[str],
    jobs: int,
    describe: Callable[[Row], str],
) -> list[Row]:
    rows: list[Row] = []
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fields, extrasaction="ignore")
        w.writeheader()
        with ProcessPoolExecutor(jobs) as pool:
            for row in pool.map(one, todo):
                rows.append(row)
                w.writerow(row)
                f.flush()
                print(describe(row), flush=True)
    return rows


#: how a float cell is written: a format spec (``".2f"``) or a function of the value
CellFormat = str | Callable[[float], str]


def cell(v: Any, key: str, formats: Mapping[str, CellFormat]) -> str:
    """One table cell: "—" for a missing value or NaN, yes/no for a bool, a float by
    ``formats[key]`` (``.3g`` for keys not in it; ``alpha_max`` above 1 as ``1 + 3.7e-04``),
    anything else as text."""
    if v is None or v == "" or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if key == "alpha_max" and v > 1:
            return f"1 + {v - 1:.1e}"
        f = formats.get(key, ".3g")
        return f(v) if callable(f) else format(v, f)
    return str(v)


def markdown_table(
    rows: Sequence[Row],
    columns: Sequence[tuple[str, str]],
    text: Sequence[str],
    formats: Mapping[str, CellFormat],
) -> str:
    """``rows`` as a markdown table: ``columns`` are (key, heading) pairs, the keys in ``text``
    left-aligned, every cell ``cell(value, key, formats)``; a row whose ``outcome`` is
    ``failed`` shows its ``cause`` in the outcome column."""
    keys = [k for k, _ in columns]
    lines = [
        "| " + " | ".join(h for _, h in columns) + " |",
        "|" + "|".join("---" if k in text else "---:" for k in keys) + "|",
    ]
    for r in rows:
        cells = [cell(r.get(k), k, formats) for k in keys]
        if r.get("outcome") == "failed" and "outcome" in keys:
            cells[keys.index("outcome")] = f"failed: {r.get('cause', '')}"
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def busy_cpu() -> tuple[float, float]:
    """(wall clock [s], the machine's busy CPU time so far [s]) now, from /proc/stat."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    return time.perf_counter(), (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")


def busy_since(mark: tuple[float, float]) -> tuple[float, float]:
    """(wall time [s], mean busy cores) since ``mark`` (a ``busy_cpu()``): 1 when one core
    was busy all along."""
    t1, c1 = busy_cpu()
    wall = max(t1 - mark[0], 1e-9)
    return wall, (c1 - mark[1]) / wall


def richardson(
    coarse: float, mid: float, fine: float, ratio: float = 2.0
) -> tuple[float, float] | None:
    """(observed order, extrapolated value) of a measure on three meshes each refined by
    ``ratio``; None when the differences do not shrink monotonically (no asymptotic
    convergence to extrapolate)."""
    d1, d2 = mid - coarse, fine - mid
    if d1 == 0 or d2 == 0 or d2 / d1 <= 0 or abs(d2) >= abs(d1):
        return None
    p = math.log(d1 / d2) / math.log(ratio)
    return p, fine + d2 / (ratio**p - 1.0)


def attempt(
    data: dict[str, Any],
    run_dir: Path,
    timeout_s: float,
    log_facts: Callable[[Path], Row],
) -> tuple[Any, Row]:
    """``fricoll.run(data, run_dir)`` without pictures, ``run_dir`` emptied first: (its
    result, {}) or, when it fails, (None, the row's ``outcome``, ``cause``, ``checks`` and
    what ``log_facts`` reads of the kept log)."""
    from fricoll.api import run
    from fricoll.base.errors import FricollError, SolverError

    shutil.rmtree(run_dir, ignore_errors=True)
    try:
        return run(data, run_dir, plot=False, progress=False, timeout_s=timeout_s), {}
    except SolverError as exc:
        facts = log_facts(exc.log) if exc.log else {}
        return None, {"outcome": "failed", "cause": exc.cause.splitlines()[0][:200], "checks": "-",
                      **facts}  # fmt: skip
    except FricollError as exc:
        cause = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:200]
        facts = log_facts(run_dir / "case" / "log.interFoam")
        return None, {"outcome": "failed", "cause": cause, "checks": "-", **facts}
