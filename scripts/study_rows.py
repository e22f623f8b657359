"""The loop the study scripts share: runs side by side, each a row of one CSV file.

``run_rows(one, todo, path, fields, jobs, describe)`` maps ``one`` over ``todo`` on ``jobs``
processes and writes each returned row to ``path`` as it arrives (flushed, so a stopped study
keeps its finished rows), printing ``describe(row)``; returns the rows in ``todo``'s order.
``markdown_table(rows, columns, text, fmt)``: the rows as a markdown table.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Sequence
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


def markdown_table(
    rows: Sequence[Row],
    columns: Sequence[tuple[str, str]],
    text: Sequence[str],
    fmt: Callable[[Any, str], str],
) -> str:
    """``rows`` as a markdown table: ``columns`` are (key, heading) pairs, the keys in ``text``
    left-aligned, every cell ``fmt(value, key)``; a row whose ``outcome`` is ``failed`` shows
    its ``cause`` in the outcome column."""
    keys = [k for k, _ in columns]
    lines = [
        "| " + " | ".join(h for _, h in columns) + " |",
        "|" + "|".join("---" if k in text else "---:" for k in keys) + "|",
    ]
    for r in rows:
        cells = [fmt(r.get(k), k) for k in keys]
        if r.get("outcome") == "failed" and "outcome" in keys:
            cells[keys.index("outcome")] = f"failed: {r.get('cause', '')}"
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
