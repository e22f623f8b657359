"""The column figure: an OpenFOAM 1-D column against the theory, readable at hundreds of cells.

Four panels on one figure (``plot_column``):

* the whole profile u(y): the point profile of eqs (30)-(31), OpenFOAM cell values as markers
  (thinned to about 40 evenly spaced in y), the interior limit y/h = 0.9 and the zoomed bands;
* the top 10 %, with the depth below the free surface h - y on a log axis, so that the cells
  under the surface, where (30) has its log singularity, are each visible;
* the bed cells, OpenFOAM and the theory's cell means as steps over each cell;
* the relative error of every cell against y, on a log axis: against the theory's cell means,
  and against the viscous reference (the same local law with the fluid viscosity, which (31)
  neglects), whose difference is the discretisation error; its interior L2 level is marked.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from fricoll.core.scene import Scene
from fricoll.foam.column import INTERIOR_FRACTION
from fricoll.post.mpl import Target

if TYPE_CHECKING:
    import pandas as pd

PROFILE_COLUMNS = ("y_m", "u_foam_m_s", "u_theory_m_s", "rel_error", "y_low_m", "y_high_m")
TOP_FRACTION = 0.1  #: the top panel shows h - y <= 0.1 h
BED_CELLS = 8  #: cells shown in the bed panel
MARKERS = 40  #: OpenFOAM cells marked in the whole-profile panel
_ERR_FLOOR = 1e-16  #: plotted in place of an error of exactly zero


def _columns(profile: pd.DataFrame | Mapping[str, Any]) -> dict[str, Any]:
    import numpy as np

    missing = [c for c in PROFILE_COLUMNS if c not in profile]
    if missing:
        raise ValueError(
            f"plot_column: profile lacks the column(s) {', '.join(missing)} (the columns of "
            f"profile.csv: {', '.join(PROFILE_COLUMNS)})"
        )
    return {c: np.asarray(profile[c], dtype=float) for c in PROFILE_COLUMNS}


def theory_label(scene: Scene) -> str:
    """Legend name of the analytic profile of the scene's closure."""
    return {
        "frictional-collisional": "theory (30)",
        "mu-i": "theory (Bagnold)",
    }.get(scene.model.closure, "theory (exact film)")


def theory_points(ref: Any, h: float, n: int = 300) -> tuple[Any, Any]:
    """(y, u) of the theory's point profile [m, m/s]: uniform in y plus points packed towards
    the free surface, where u has its log singularity."""
    import numpy as np

    yy = np.unique(np.concatenate([np.linspace(0.0, h, n), h - np.geomspace(h * 1e-7, h, n)]))
    return yy, ref.velocity(yy)


def whole_profile(
    ax: Any, p: Mapping[str, Any], yy: Any, uu: Any, u_max: float, label: str = "theory"
) -> None:
    """u(y) over the whole depth on ``ax``: the theory line, OpenFOAM cells thinned to about
    MARKERS markers evenly spaced in y, and the interior limit."""
    import numpy as np

    y, u = p["y_m"], p["u_foam_m_s"]
    n = y.size
    h = float(p["y_high_m"][-1])
    mm = 1e3
    picks = np.unique(np.searchsorted(y, np.linspace(y[0], y[-1], MARKERS)).clip(0, n - 1))
    ax.plot(uu, yy * mm, "-", color="0.35", lw=1.2, label=f"{label}, u(y)")
    ax.plot(
        u[picks], y[picks] * mm, "o", mfc="none", color="C3", ms=5,
        label=f"OpenFOAM, {picks.size} of {n} cells",
    )  # fmt: skip
    ax.axhline(INTERIOR_FRACTION * h * mm, color="0.5", ls=":", lw=1)
    ax.text(0.98, INTERIOR_FRACTION * h * mm, "y/h = 0.9 ", ha="right", va="bottom",
            fontsize=8, transform=ax.get_yaxis_transform())  # fmt: skip
    ax.set_xlabel("velocity u [m/s]")
    ax.set_ylabel("height above the bed y [mm]")
    ax.set_ylim(0.0, h * mm)
    ax.set_xlim(0.0, u_max)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)


def plot_column(profile: pd.DataFrame | Mapping[str, Any], scene: Scene, path: Target) -> Target:
    """Draw the column figure of ``profile`` (the columns of profile.csv, SI units) for
    ``scene`` into ``path`` (PNG); return the path."""
    import numpy as np

    from fricoll.core.reference import reference
    from fricoll.post.mpl import new_figure, readable_log_ticks, save
    from fricoll.solvers.direct import viscous_reference

    p = _columns(profile)
    y, u = p["y_m"], p["u_foam_m_s"]
    faces = np.concatenate([p["y_low_m"][:1], p["y_high_m"]])
    h = float(faces[-1])
    n = y.size
    dy = np.diff(faces)
    ref = reference(scene)
    vref = viscous_reference(scene, faces=faces)
    u_visc = vref.cell_means(faces)
    err_th = np.abs(p["rel_error"])
    err_vi = np.abs(u - u_visc) / np.abs(u_visc)
    inner = y / h <= INTERIOR_FRACTION
    l2_vi = float(
        np.sqrt(np.sum(((u - u_visc) ** 2 * dy)[inner]) / np.sum((u_visc**2 * dy)[inner]))
    )
    q = float(np.sum(u * dy))
    mm = 1e3

    yy, uu = theory_points(ref, h)

    # a fixed layout: constrained layout would double the drawing time of the log axes
    fig = new_figure(13.0, 7.2, layout=None)
    grid = fig.add_gridspec(
        2, 3, width_ratios=(1.25, 1.0, 1.0), left=0.055, right=0.99, bottom=0.075, top=0.895,
        wspace=0.25, hspace=0.33,
    )  # fmt: skip
    u_max = 1.08 * float(max(u.max(), p["u_theory_m_s"].max()))
    ax = fig.add_subplot(grid[:, 0])
    ax_top = fig.add_subplot(grid[0, 1])
    ax_bed = fig.add_subplot(grid[1, 1])
    ax_err = fig.add_subplot(grid[:, 2], sharey=ax)
    fig.suptitle(
        f"{scene.name}: {scene.model.closure}, slope {scene.channel.slope:g} deg, h = "
        f"{h * mm:g} mm, {n} cells (grading {scene.mesh.grading:g}); discharge error "
        f"{100 * (q - ref.discharge) / ref.discharge:+.3f} % vs the theory, "
        f"{(q - vref.discharge) / vref.discharge:+.1e} vs the viscous reference",
        fontsize=10,
        y=0.985,
    )

    # whole profile
    name = theory_label(scene)
    whole_profile(ax, p, yy, uu, u_max, name)
    ax.axhspan((1 - TOP_FRACTION) * h * mm, h * mm, color="C0", alpha=0.08, lw=0)
    ax.axhspan(0.0, faces[min(BED_CELLS, n)] * mm, color="C2", alpha=0.15, lw=0)
    ax.set_title("whole depth (shaded: the zoomed bands)", fontsize=9)

    # top 10 %: depth below the surface on a log axis
    top = (h - y) <= TOP_FRACTION * h
    d_top = (h - y[top]) * mm
    sel = (h - yy) <= TOP_FRACTION * h
    ax_top.plot(uu[sel], np.maximum(h - yy[sel], h * 1e-7) * mm, "-", color="0.35", lw=1.2,
                label=f"{name}, u(y)")  # fmt: skip
    ax_top.plot(p["u_theory_m_s"][top], d_top, "+", color="0.2", ms=5,
                label="theory, cell means")  # fmt: skip
    ax_top.plot(u[top], d_top, "o", mfc="none", color="C3", ms=4, label="OpenFOAM cells")
    ax_top.set_yscale("log")
    ax_top.set_xlim(right=u_max)
    readable_log_ticks(ax_top.yaxis, TOP_FRACTION * h * mm, 0.3 * d_top.min())
    ax_top.set_ylim(TOP_FRACTION * h * mm, 0.3 * d_top.min())
    ax_top.set_xlabel("velocity u [m/s]")
    ax_top.set_ylabel("depth below the surface h - y [mm]")
    ax_top.set_title(f"top {100 * TOP_FRACTION:g} % ({int(top.sum())} cells)", fontsize=9)
    ax_top.grid(alpha=0.3, which="both")
    ax_top.legend(loc="upper left", fontsize=7.5)

    # bed cells as steps
    k = min(BED_CELLS, n)
    edges = faces[: k + 1] * mm
    ax_bed.stairs(p["u_theory_m_s"][:k], edges, orientation="horizontal", color="0.2",
                  lw=1.0, ls="--", label="theory, cell means")  # fmt: skip
    ax_bed.stairs(u[:k], edges, orientation="horizontal", color="C3", lw=1.4,
                  label="OpenFOAM cells")  # fmt: skip
    sel = yy <= faces[k]
    ax_bed.plot(uu[sel], yy[sel] * mm, "-", color="0.35", lw=1.0, label=f"{name}, u(y)")
    ax_bed.set_ylim(0.0, edges[-1])
    ax_bed.set_xlim(left=0.0)
    ax_bed.set_xlabel("velocity u [m/s]")
    ax_bed.set_ylabel("height above the bed y [mm]")
    ax_bed.set_title(f"the {k} bed cells", fontsize=9)
    ax_bed.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    ax_bed.grid(alpha=0.3)
    ax_bed.legend(loc="upper left", fontsize=7.5)

    # relative error of every cell
    ax_err.semilogx(np.maximum(err_th, _ERR_FLOOR), y * mm, "-", color="C0", lw=1.0,
                    label=f"vs {name}, cell means")  # fmt: skip
    ax_err.semilogx(np.maximum(err_vi, _ERR_FLOOR), y * mm, "-", color="C1", lw=1.0,
                    label="vs viscous reference")  # fmt: skip
    ax_err.axvline(l2_vi, color="C1", ls="--", lw=1.0,
                   label=f"discretisation error: interior L2 {l2_vi:.1e}")  # fmt: skip
    e_all = np.concatenate([err_th, err_vi, [l2_vi]])
    e_pos = e_all[e_all > 0]
    if e_pos.size:
        readable_log_ticks(ax_err.xaxis, float(e_pos.min()), float(e_pos.max()))
    ax_err.axhline(INTERIOR_FRACTION * h * mm, color="0.5", ls=":", lw=1)
    ax_err.set_xlabel("|u_foam - u_ref| / u_ref [-]")
    ax_err.set_title("relative error of each cell", fontsize=9)
    ax_err.tick_params(labelleft=False)
    ax_err.grid(alpha=0.3, which="both")
    ax_err.legend(loc="center right", fontsize=7.5)
    return save(fig, path)
