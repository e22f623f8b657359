"""The benchmark's figures: error against wall time (pareto.png), against cells (convergence.png).

Drawn with :mod:`fricoll.post.mpl` (Agg canvas, no pyplot). Legends sit outside the axes and
the Pareto front's labels are placed so that none overlaps another.
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Any

from fricoll.post.mpl import new_figure, place_labels, readable_log_ticks, save
from fricoll.studies.bench.plan import DEFAULT_U_SOLVER, GRADINGS

_FLOOR = 1e-13  # plotted in place of an error of exactly zero
_SHOWN_WALL_S = 3.0  # the default scene's panels show `fricoll run` times up to this [s]
# (or 1.5 times the median, when runs are slower), and the Pareto front of what is shown
_METRICS = (
    ("discharge_rel_error_viscous", "|discharge error|", "discharge"),
    ("profile_l2_rel_error_interior_viscous", "interior L2 error", "interior (y/h <= 0.9)"),
)


def _front(points: list[tuple[float, float, Any]]) -> list[tuple[float, float, Any]]:
    """Pareto front (time, error, label): the runs that no faster run beats on error."""
    front, best = [], math.inf
    for t, e, lab in sorted(points, key=lambda p: (p[0], p[1])):
        if e < best:
            front.append((t, e, lab))
            best = e
    return front


def _label(r: dict[str, Any]) -> str:
    """cells/grading of a run, and what differs from the default settings."""
    out = f"{r['cells']}/{r['grading']:g}"
    if r["linearization"] != "newton":
        out += f" {r['linearization']}"
    if r["relaxation"] != 1.0:
        out += f" relax {r['relaxation']:g}"
    if r["initial"] != "rest":
        out += f" from {r['initial']}"
    if r["linear_solver"] != DEFAULT_U_SOLVER:
        out += f" {r['linear_solver']}"
    return out


def _err(r: dict[str, Any], m: str) -> float:
    return max(abs(r[m]), _FLOOR)


def plot_pareto(rows: list[dict[str, Any]], path: Path, default_name: str) -> Path:
    """Error against wall time. Top: every scene and method (log time). Bottom: the default
    scene's `fricoll run` runs, linear time, with the Pareto front and its meshes labelled."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullFormatter

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    colors = {s: f"C{i}" for i, s in enumerate(scenes)}
    fig = new_figure(13, 11.5)
    axes = fig.subplots(2, 2)
    for col, (mv, label, title) in enumerate(_METRICS):
        ax = axes[0, col]
        for s in scenes:
            c = colors[s]
            of = [
                r for r in rows if r["scene"] == s and r["method"] == "openfoam" and r["converged"]
            ]
            dn = [
                r
                for r in rows
                if r["scene"] == s
                and r["method"] == "direct"
                and r["linearization"] == "newton"
                and r["initial"] == "rest"
            ]
            ys = [_err(r, mv) for r in of]
            ax.loglog([r["total_wall_time_s"] for r in of], ys, "o", color=c, ms=4)
            ax.loglog([r["solver_wall_time_s"] for r in of], ys, ".", color=c, ms=3, alpha=0.5)
            ax.loglog(
                [r["solver_wall_time_s"] for r in dn], [_err(r, mv) for r in dn], "x", color=c, ms=4
            )
            model = [
                abs(r[mv])
                for r in rows
                if r["scene"] == s and r["method"] == "analytic" and r["cells"] >= 160
            ]
            if model:
                ax.axhline(statistics.median(model), color=c, ls="--", lw=0.8)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_title(f"{title}: all scenes", fontsize=10)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(f"{label} vs the viscous reference [-]")
        ax.grid(alpha=0.3, which="both")

        ax = axes[1, col]
        of = [
            r
            for r in rows
            if r["scene"] == default_name and r["method"] == "openfoam" and r["converged"]
        ]
        walls = [r["total_wall_time_s"] for r in of]
        limit = max(_SHOWN_WALL_S, 1.5 * statistics.median(walls)) if walls else _SHOWN_WALL_S
        shown = [r for r in of if r["total_wall_time_s"] <= limit]
        for series, marker in (("refinement", "o"), ("grading", "s"), ("settings", "^")):
            rs = [r for r in shown if r["series"] == series]
            ax.semilogy(
                [r["total_wall_time_s"] for r in rs],
                [_err(r, mv) for r in rs],
                marker,
                color="C0",
                mfc="none",
                ms=5,
                label=f"{series} series",
            )
        front = _front([(r["total_wall_time_s"], _err(r, mv), r) for r in shown])
        ax.step(
            [p[0] for p in front],
            [p[1] for p in front],
            where="post",
            color="C3",
            lw=1.2,
            label="Pareto front (cells/grading, settings)",
        )
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_title(f"{title}: {default_name}", fontsize=10)
        off = len(of) - len(shown)
        if off:
            ax.text(
                0.99,
                0.01,
                f"{off} run(s) beyond {limit:.3g} s not shown",
                fontsize=7,
                ha="right",
                transform=ax.transAxes,
            )
        ax.set_xlabel("wall time of `fricoll run` [s]")
        ax.set_ylabel(f"{label} vs the viscous reference [-]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4)
        place_labels(
            ax,
            [(p[0], p[1]) for p in front],
            [_label(p[2]) for p in front],
            fontsize=7,
            color="C3",
        )
    handles = [Line2D([], [], color=colors[s], ls="-", lw=6, label=s) for s in scenes]
    handles += [
        Line2D([], [], color="0.3", ls="none", marker="o", ms=5, label="`fricoll run`, whole"),
        Line2D([], [], color="0.3", ls="none", marker=".", ms=5, label="simpleFoam alone"),
        Line2D([], [], color="0.3", ls="none", marker="x", ms=5, label="direct Newton, in-process"),
        Line2D([], [], color="0.3", ls="--", lw=0.8, label="(30)-(31) vs the viscous reference"),
    ]
    fig.legend(
        handles=handles,
        loc="outside upper center",
        ncol=4,
        fontsize=8,
        frameon=False,
        title="top row: colour = scene, marker = what is timed",
        title_fontsize=8,
    )
    save(fig, path)
    return path


def plot_convergence(rows: list[dict[str, Any]], orders: dict[str, Any], path: Path) -> Path:
    """Error against cell count per scene; the observed order of the finest pair of each
    series in the legend beside its panel."""
    from matplotlib.ticker import NullFormatter

    scenes = list(dict.fromkeys(k.split("|")[0] for k in orders)) or ["(no refinement series)"]
    ncol = 2 if len(scenes) > 1 else 1
    nrow = math.ceil(len(scenes) / ncol)
    fig = new_figure(8.2 * ncol, 4.4 * nrow)
    axes = fig.subplots(nrow, ncol, squeeze=False)
    styles = (
        ("profile_l2_rel_error_interior_viscous", "o-", "L2 interior"),
        ("profile_max_rel_error_interior_viscous", "s--", "max interior"),
        ("discharge_rel_error_viscous", "^:", "|discharge|"),
    )
    for ax, s in zip(axes.ravel(), scenes, strict=False):
        cells: list[int] = []
        for gi, g in enumerate(GRADINGS):
            key = f"{s}|openfoam|grading={g:g}"
            if key not in orders:
                continue
            for metric, style, label in styles:
                o = orders[key][metric]
                if not o["cells"]:
                    continue
                cells += o["cells"]
                ax.loglog(
                    o["cells"],
                    [max(e, _FLOOR) for e in o["errors"]],
                    style,
                    color=f"C{gi}",
                    ms=4,
                    label=f"{label}, grading {g:g}: p = {o['finest_pair']:.2f}",
                )
        th = orders.get(f"{s}|openfoam|grading=1")
        if th is not None and th["discharge_rel_error"]["cells"]:
            ax.loglog(
                th["discharge_rel_error"]["cells"],
                th["discharge_rel_error"]["errors"],
                ":",
                color="0.5",
                label="|discharge| vs (31), grading 1",
            )
        if cells:
            readable_log_ticks(ax.xaxis, min(cells), max(cells))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_title(f"{s} (against the viscous reference)", fontsize=10)
        ax.set_xlabel("cells")
        ax.set_ylabel("relative error [-]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(
            fontsize=7,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            borderaxespad=0.0,
            title="p: order, finest pair",
            title_fontsize=7,
        )
    for ax in axes.ravel()[len(scenes) :]:
        ax.axis("off")
    save(fig, path)
    return path
