#!/usr/bin/env python3
"""Runout and final height of the granular column collapse against the aspect ratio (issue 8).

Usage: .venv/bin/python scripts/collapse-study.py [--out DIR] [--jobs N] [--quick]

Three rheologies, each on the same columns:

* ``lagree``: scenes/column-collapse.toml as shipped, mu(I) with the constants of Lagree, Staron
  & Popinet (2011): mu_s 0.32, mu_2 0.60, I0 0.4, d = 5 mm;
* ``jop``: mu(I) with the glass-bead constants of Jop, Forterre & Pouliquen (2005): mu_s 0.38,
  mu_2 0.64, I0 0.279 (the same grains otherwise);
* ``fc``: the frictional-collisional closure of the seed paper, k = tan(17.7 deg) = 0.32 (as
  Lagree's mu_s), A = 1.

Columns: Lagree et al.'s three (a = 0.5, 1.42, 6.26 with H0 = 0.149, 0.324, 0.67 m) and
a = 1, 2, 3, 4.5 with H0 = 0.3 m; ``--quick``: a = 0.5 and 1.42 only. Each run is
``fricoll.run(scene, DIR/runs/<id>, plot=False)``; a failure is a row, never a crash.

Writes ``DIR/collapse-study.csv`` (one row per run: the summary's numbers and the laws of
Lajeunesse, Monnier & Homsy 2005) and ``DIR/collapse-runout.png``, and prints a markdown
table. Run side by side with ``--jobs 2`` on the 2-core project machine.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "scenes" / "column-collapse.toml"
RHEOLOGIES: dict[str, dict[str, Any]] = {
    "lagree": {},
    "jop": {"model": {"closure": "mu-i", "mu_s": 0.38, "mu_2": 0.64, "I_0": 0.279}},
    "fc": {"model": {"closure": "frictional-collisional", "A": 1.0, "C": 0.5}},
}
#: (a, H0 [m]): Lagree et al.'s columns, then intermediate ones
COLUMNS = [(0.5, 0.149), (1.42, 0.324), (6.26, 0.67), (1.0, 0.3), (2.0, 0.3), (3.0, 0.3),
           (4.5, 0.3)]  # fmt: skip
QUICK = [(0.5, 0.149), (1.42, 0.324)]
#: wall-clock limit of one run [s]: a run-away holds the Courant number at its limit with a
#: tiny time step (the frictional-collisional a = 1 reached 0.11 s of 1.05 s in 3 500 steps)
TIMEOUT_S = 300.0
FIELDS = (
    "id", "rheology", "aspect_ratio", "initial_height_m", "initial_length_m", "status",
    "runout_rel", "runout_law_rel", "runout_over_law", "final_height_rel",
    "final_height_law_rel", "final_height_over_law", "mass_rel_error", "front_settled_time_s",
    "free_fall_time_s", "cells", "cell_size_m", "time_steps", "pressure_correctors",
    "solver_wall_time_s", "wall_time_s", "reason",
)  # fmt: skip


def scene_data(rheology: str, a: float, h0: float) -> dict[str, Any]:
    data = tomllib.loads(SCENE.read_text())
    data["name"] = f"collapse-{rheology}-a{a:g}"
    for table, values in RHEOLOGIES[rheology].items():
        data[table] = dict(values) if table == "model" else {**data[table], **values}
    data["channel"]["depth"] = h0
    data["scenario"]["column_length"] = round(h0 / a, 6)
    return data


def one(args: tuple[str, float, float, Path]) -> dict[str, Any]:
    rheology, a, h0, out = args
    from fricoll.api import run

    rid = f"{rheology}-a{a:g}"
    row: dict[str, Any] = {"id": rid, "rheology": rheology, "aspect_ratio": a}
    t = time.perf_counter()
    try:
        res = run(
            scene_data(rheology, a, h0),
            out / "runs" / rid,
            plot=False,
            progress=False,
            timeout_s=TIMEOUT_S,
        )
        s = res.summary
        row.update({k: s.get(k) for k in FIELDS if k in s})
        row["status"] = "ok"
    except Exception as exc:  # a failed run is a row of the table
        row.update({"status": "failed", "reason": f"{type(exc).__name__}: {exc}"[:300]})
        row["initial_height_m"], row["initial_length_m"] = h0, round(h0 / a, 6)
    row["wall_time_s"] = time.perf_counter() - t
    return row


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    import numpy as np

    sys.path.insert(0, str(REPO / "pylib"))
    from fricoll.foam.collapse import lajeunesse_height, lajeunesse_runout
    from fricoll.post.mpl import new_figure, save

    fig = new_figure(9.0, 4.0)
    ax_r, ax_h = fig.subplots(1, 2)
    aa = np.linspace(0.3, 8.0, 200)
    ax_r.plot(aa, [lajeunesse_runout(x) for x in aa], "k-", lw=1, label="Lajeunesse et al. 2005")
    ax_h.plot(aa, [lajeunesse_height(x) for x in aa], "k-", lw=1, label="Lajeunesse et al. 2005")
    for k, name in enumerate(RHEOLOGIES):
        ok = [r for r in rows if r["rheology"] == name and r["status"] == "ok"]
        ok.sort(key=lambda r: r["aspect_ratio"])
        a = [r["aspect_ratio"] for r in ok]
        ax_r.plot(a, [r["runout_rel"] for r in ok], "o--", color=f"C{k}", ms=4, label=name)
        ax_h.plot(a, [r["final_height_rel"] for r in ok], "o--", color=f"C{k}", ms=4, label=name)
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    for ax, lab in ((ax_r, "runout (L_f - L0)/L0 [-]"), (ax_h, "final height H_f/L0 [-]")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks([0.5, 1, 2, 4, 7])
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("aspect ratio a = H0/L0 [-]")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    ax_r.set_title("granular column collapse, interFoam + coded mu(I) / fc", fontsize=9)
    save(fig, path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="/tmp/fricoll-collapse-study")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cols = QUICK if args.quick else COLUMNS
    todo = [(r, a, h0, out) for r in RHEOLOGIES for a, h0 in cols]
    rows: list[dict[str, Any]] = []
    with (out / "collapse-study.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, FIELDS, extrasaction="ignore")
        w.writeheader()
        with ProcessPoolExecutor(args.jobs) as pool:
            for row in pool.map(one, todo):
                rows.append(row)
                w.writerow(row)
                f.flush()
                print(f"{row['id']}: {row['status']} runout {row.get('runout_rel')} "
                      f"height {row.get('final_height_rel')}", flush=True)  # fmt: skip
    figure(rows, out / "collapse-runout.png")
    print("\n| run | a | H0 m | dL/L0 | law | H_f/L0 | law | mass | cells | steps | solver s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        if r["status"] != "ok":
            print(f"| {r['id']} | {r['aspect_ratio']:g} | | failed: {r['reason'][:60]} |")
            continue
        print(
            f"| {r['id']} | {r['aspect_ratio']:g} | {r['initial_height_m']:g} | "
            f"{r['runout_rel']:.3g} | {r['runout_law_rel']:.3g} | {r['final_height_rel']:.3g} | "
            f"{r['final_height_law_rel']:.3g} | {r['mass_rel_error']:.1e} | {r['cells']} | "
            f"{r['time_steps']} | {r['solver_wall_time_s']:.0f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
