#!/usr/bin/env python3
"""Runout and final height of the granular column collapse against the aspect ratio (issue 8).

Usage: .venv/bin/python scripts/collapse-study.py [--out DIR] [--jobs N] [--quick]
       [--only STUDY,... [--aspect A,...] [--rows-from CSV]] [--replot]

Four sets of runs:

* ``lagree``: scenes/column-collapse.toml, mu(I) with the constants of Lagree, Staron & Popinet
  (2011) (mu_s 0.32, mu_2 0.60, I0 0.4, d = 5 mm, infinitely wide), on their three columns
  (a = 0.5, 1.42, 6.26 with H0 = 0.149, 0.324, 0.67 m), against the contact-dynamics deposits
  of those columns (Staron's discrete simulations, the reference of Lagree et al.: ``DISCRETE``);
* ``glass``: scenes/glass-bead-collapse.toml, the experiment of Lajeunesse, Monnier & Homsy
  (2005): glass beads of 1.15 mm (mu_s = tan 22 deg, mu_2 - mu_s 0.26, I0 0.279) in a channel
  45 mm wide (sidewall friction mu_w 0.1), H0 = 0.15 m and a = 0.5 to 7;
* ``glass-no-walls``: the same beads without the sidewalls (a = 1 and 4.5): what the walls do;
* ``fc``: the glass-bead experiment with the seed paper's frictional-collisional closure,
  k = tan 22 deg, A = 25 (docs/model.md section 13), on the same columns.

``--quick``: the first column of each set. ``--only fc [--aspect 1,3] --rows-from
docs/data/collapse-study.csv`` runs one set (or some of its columns) again and writes the new
rows into the CSV and the figure with the old file's other rows.
Each run is ``fricoll.run(scene, DIR/runs/<id>, plot=False)``; a failure is a row, never a crash.

Writes ``DIR/collapse-study.csv`` (one row per run: the summary's numbers, the laws of
Lajeunesse et al. and, for ``lagree``, the discrete deposit) and ``DIR/collapse-runout.png``, and
prints a markdown table. Run side by side with ``--jobs 2`` on the 2-core project machine.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

from study_rows import run_rows  # scripts/study_rows.py, beside this file

REPO = Path(__file__).resolve().parents[1]
SCENES = REPO / "scenes"
GLASS_COLUMNS = [(a, 0.15) for a in (0.5, 1.0, 2.0, 3.0, 4.5, 7.0)]
#: name -> (scene file, changes to its tables, (a, H0 [m]) columns)
STUDIES: dict[str, tuple[str, dict[str, dict[str, Any]], list[tuple[float, float]]]] = {
    "lagree": ("column-collapse.toml", {}, [(0.5, 0.149), (1.42, 0.324), (6.26, 0.67)]),
    "glass": ("glass-bead-collapse.toml", {}, GLASS_COLUMNS),
    "glass-no-walls": (
        "glass-bead-collapse.toml",
        {"channel": {"width": None, "wall_friction": None}},
        [(1.0, 0.15), (4.5, 0.15)],
    ),
    "fc": (
        "glass-bead-collapse.toml",
        {"model": {"closure": "frictional-collisional", "A": 25.0, "C": 0.5}},
        GLASS_COLUMNS,
    ),
}
LABELS = {
    "lagree": "mu(I) of Lagree et al., wide (mu_s 0.32, d 5 mm)",
    "glass": "glass beads, 45 mm channel (mu_s 0.404, mu_w 0.1)",
    "glass-no-walls": "glass beads, no sidewalls",
    "fc": "frictional-collisional, 45 mm channel (k 0.404, A 25)",
}
#: a -> (dL/L0, H_f/L0) of the contact-dynamics deposits of Lagree et al.'s columns (L. Staron's
#: 2-D discrete simulations, d = 5 mm): read off the final profiles ShapeTime.A-01/-04/-03.dat
#: of the Basilisk example granular_column.c (sandbox/M1EMN), the front where the deposit is
#: one grain thick, the two sides averaged
NUMBERS = {"aspect_ratio", "runout_rel", "final_height_rel"}
DISCRETE = {0.5: (0.89, 0.49), 1.42: (3.42, 0.75), 6.26: (12.37, 1.26)}
#: the solver's wall-clock limit per run [s]: the slowest column took 230 s alone and 300 s
#: was not enough for the fc a = 1 beside another run, 900 s for the glass a = 3 beside three
TIMEOUT_S = 3600.0
FIELDS = (
    "id", "study", "aspect_ratio", "initial_height_m", "initial_length_m", "status",
    "runout_rel", "runout_law_rel", "runout_over_law", "final_height_rel",
    "final_height_law_rel", "final_height_over_law", "mass_rel_error", "front_settled_time_s",
    "free_fall_time_s", "cells", "cell_size_m", "time_steps", "pressure_correctors",
    "solver_wall_time_s", "wall_time_s", "discrete_runout_rel", "discrete_height_rel",
    "channel_width_m", "wall_friction", "trapped_air_rel", "reason",
)  # fmt: skip


def scene_data(study: str, a: float, h0: float) -> dict[str, Any]:
    name, changes, _ = STUDIES[study]
    data = tomllib.loads((SCENES / name).read_text())
    data["name"] = f"collapse-{study}-a{a:g}"
    for table, values in changes.items():
        if table == "model":
            data["model"] = dict(values)
            continue
        for key, value in values.items():
            if value is None:
                data[table].pop(key, None)
            else:
                data[table][key] = value
    data["channel"]["depth"] = h0
    data["scenario"]["column_length"] = round(h0 / a, 6)
    return data


def one(args: tuple[str, float, float, Path]) -> dict[str, Any]:
    study, a, h0, out = args
    from fricoll.api import run

    rid = f"{study}-a{a:g}"
    row: dict[str, Any] = {"id": rid, "study": study, "aspect_ratio": a}
    if study == "lagree" and a in DISCRETE:
        row["discrete_runout_rel"], row["discrete_height_rel"] = DISCRETE[a]
    t = time.perf_counter()
    try:
        res = run(
            scene_data(study, a, h0),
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
    from fricoll.foam.collapse import LAW_BAND, lajeunesse_height, lajeunesse_runout
    from fricoll.post.mpl import new_figure, save

    fig = new_figure(9.0, 4.0)
    ax_r, ax_h = fig.subplots(1, 2)
    aa = np.linspace(0.3, 8.0, 200)
    ax_r.plot(aa, [lajeunesse_runout(x) for x in aa], "k-", lw=1, label="Lajeunesse et al. 2005")
    ax_h.plot(aa, [lajeunesse_height(x) for x in aa], "k-", lw=1, label="Lajeunesse et al. 2005")
    da = sorted(DISCRETE)
    for ax, j in ((ax_r, 0), (ax_h, 1)):
        ax.plot(da, [DISCRETE[x][j] for x in da], "k*", ms=8, label="discrete (Lagree et al.)")
    for k, name in enumerate(STUDIES):
        ok = [r for r in rows if r["study"] == name and r["status"] == "ok"]
        ok.sort(key=lambda r: r["aspect_ratio"])
        a = [r["aspect_ratio"] for r in ok]
        for ax, key in ((ax_r, "runout_rel"), (ax_h, "final_height_rel")):
            ax.plot(a, [r[key] for r in ok], "o--", color=f"C{k}", ms=4, label=LABELS[name])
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
    ax_r.set_title("granular column collapse, interFoam + coded mu(I) / fc", fontsize=9)
    for ax, law in ((ax_r, lajeunesse_runout), (ax_h, lajeunesse_height)):
        ref = np.array([law(x) for x in aa])
        ax.fill_between(
            aa, (1 - LAW_BAND) * ref, (1 + LAW_BAND) * ref, color="0.88", zorder=0,
            label=f"law +- {LAW_BAND:.0%}",
        )  # fmt: skip
    ax_h.legend(fontsize=6.5, loc="lower right")
    save(fig, path)


def read_rows(path: Path) -> list[dict[str, Any]]:
    """A study CSV's rows, the figure's numbers as floats."""
    with path.open() as f:
        return [
            {k: (float(v) if k in NUMBERS and v else v) for k, v in r.items()}
            for r in csv.DictReader(f)
        ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="/tmp/fricoll-collapse-study")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--replot", action="store_true", help="the figure from DIR's csv only")
    ap.add_argument("--only", help="comma-separated studies to run: " + ", ".join(STUDIES))
    ap.add_argument("--aspect", help="with --only: comma-separated aspect ratios a to run")
    ap.add_argument(
        "--rows-from",
        type=Path,
        help="a study CSV whose other rows (other ids) join the new ones",
    )
    args = ap.parse_args()
    out = Path(args.out)
    if args.replot:
        figure(read_rows(out / "collapse-study.csv"), out / "collapse-runout.png")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    only = set(args.only.split(",")) if args.only else set(STUDIES)
    if unknown := only - set(STUDIES):
        ap.error(f"--only: unknown studies {sorted(unknown)}; known: {list(STUDIES)}")
    todo = [
        (name, a, h0, out)
        for name, (_, _, cols) in STUDIES.items()
        if name in only
        for a, h0 in (cols[:1] if args.quick else cols)
        if not args.aspect or a in {float(x) for x in args.aspect.split(",")}
    ]
    rows = run_rows(
        one,
        todo,
        out / "collapse-study.csv",
        FIELDS,
        args.jobs,
        lambda row: (
            f"{row['id']}: {row['status']} runout {row.get('runout_rel')} "
            f"height {row.get('final_height_rel')}"
        ),
    )
    if args.rows_from:
        new = {r["id"] for r in rows}
        kept = [r for r in read_rows(args.rows_from) if r["id"] not in new]
        whole = sorted(
            kept + rows,
            key=lambda r: (list(STUDIES).index(r["study"]), float(r["aspect_ratio"])),
        )
        with (out / "collapse-study.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, FIELDS, extrasaction="ignore")
            w.writeheader()
            w.writerows(whole)
        figure(whole, out / "collapse-runout.png")
    else:
        figure(rows, out / "collapse-runout.png")
    print(
        "\n| run | a | H0 m | dL/L0 | law | ratio | discrete | H_f/L0 | law | ratio | discrete "
        "| trapped air | volume | cells | steps | interFoam s |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        if r["status"] != "ok":
            print(f"| {r['id']} | {r['aspect_ratio']:g} | | failed: {r['reason'][:60]} |")
            continue
        d_r, d_h = r.get("discrete_runout_rel"), r.get("discrete_height_rel")
        print(
            f"| {r['id']} | {r['aspect_ratio']:g} | {r['initial_height_m']:g} | "
            f"{r['runout_rel']:.3g} | {r['runout_law_rel']:.3g} | {r['runout_over_law']:.2f} | "
            f"{'' if d_r is None else f'{d_r:g}'} | {r['final_height_rel']:.3g} | "
            f"{r['final_height_law_rel']:.3g} | {r['final_height_over_law']:.2f} | "
            f"{'' if d_h is None else f'{d_h:g}'} | {r['trapped_air_rel']:.3f} | "
            f"{r['mass_rel_error']:.0e} | {r['cells']} | "
            f"{r['time_steps']} | {r['solver_wall_time_s']:.0f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
