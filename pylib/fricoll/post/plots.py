"""The figure drawn on every run, profile.png: OpenFOAM against the theory (no display needed).

The fuller column figure, with the zooms on the surface and bed cells and the discretisation
error, is :func:`fricoll.post.column_figure.plot_column`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from fricoll.core.scene import Scene
from fricoll.post.mpl import Target

_ERR_FLOOR = 1e-16  #: plotted in place of an error of exactly zero


def plot_profile(profile: Mapping[str, Any], scene: Scene, path: Target) -> Target:
    """profile.png: u(y) (theory line, OpenFOAM cells thinned to about 40 markers) and the
    relative error of every cell against the theory's cell means on a log axis."""
    import numpy as np

    from fricoll.core.reference import reference
    from fricoll.post.column_figure import (
        INTERIOR_FRACTION,
        PROFILE_COLUMNS,
        theory_label,
        theory_points,
        whole_profile,
    )
    from fricoll.post.mpl import new_figure, readable_log_ticks, save

    p = {k: np.asarray(profile[k], dtype=float) for k in PROFILE_COLUMNS}
    ref = reference(scene)
    h = float(p["y_high_m"][-1])
    dy = p["y_high_m"] - p["y_low_m"]
    q = float(np.sum(p["u_foam_m_s"] * dy))
    yy, uu = theory_points(ref, h)
    u_max = 1.08 * float(max(p["u_foam_m_s"].max(), p["u_theory_m_s"].max()))
    fig = new_figure(9.0, 4.8, layout=None)
    grid = fig.add_gridspec(1, 2, width_ratios=(2, 1), left=0.08, right=0.98, bottom=0.11,
                            top=0.86, wspace=0.05)  # fmt: skip
    ax = fig.add_subplot(grid[0])
    ax2 = fig.add_subplot(grid[1], sharey=ax)
    fig.suptitle(
        f"{scene.name}: {scene.model.closure}, slope {scene.channel.slope:g} deg, "
        f"{p['y_m'].size} cells; discharge error {100 * (q - ref.discharge) / ref.discharge:+.3f} %"
        " vs the theory",
        fontsize=10,
    )
    whole_profile(ax, p, yy, uu, u_max, theory_label(scene))
    ax2.semilogx(np.maximum(np.abs(p["rel_error"]), _ERR_FLOOR), p["y_m"] * 1e3, "-",
                 color="C0", lw=1.0)  # fmt: skip
    err = np.abs(p["rel_error"])
    if np.any(err > 0):
        readable_log_ticks(ax2.xaxis, float(err[err > 0].min()), float(err.max()))
    ax2.axhline(INTERIOR_FRACTION * h * 1e3, color="0.5", ls=":", lw=1)
    ax2.set_xlabel("|u_foam - u_theory| / u_theory [-]")
    ax2.set_title("relative error of each cell", fontsize=9)
    ax2.tick_params(labelleft=False)
    ax2.grid(alpha=0.3, which="both")
    return save(fig, path)
