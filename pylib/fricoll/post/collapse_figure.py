"""Pictures of a granular column collapse: the final state (``final.png``) and the flow from
release to rest (``animation.gif``).

Each frame shows the volume fraction of the grains over the 2-D domain (interFoam's cells, the
initial column outlined), and under it the front's position against time with the runout of
Lajeunesse, Monnier & Homsy (2005) for the run's aspect ratio. Drawn with matplotlib on the Agg
canvas; the GIF is assembled by Pillow.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from fricoll.core.scene import Scene
from fricoll.post.mpl import gif_bytes, new_figure, save

GIF_FRAME_MS = 100  #: display time of one frame [ms]


def _draw(fig: Any, run: Any, scene: Scene, k: int) -> None:
    """Frame ``k`` of the run (the last for the final state)."""
    plan = run.plan
    s = run.summary
    ax_a, ax_f = fig.subplots(2, 1, height_ratios=(1.5, 1.0))
    t, alpha = run.frames[k]
    x = np.arange(plan.cells_x + 1) * plan.cell
    y = np.arange(plan.cells_y + 1) * plan.cell
    mesh = ax_a.pcolormesh(x, y, np.clip(alpha, 0, 1), cmap="YlOrBr", vmin=0, vmax=1)
    l0, h0 = plan.column_length, plan.column_height
    ax_a.plot([0, l0, l0], [h0, h0, 0], "k--", lw=0.8, label="initial column")
    x_law = l0 * (1.0 + s["runout_law_rel"])
    ax_a.axvline(x_law, color="C0", lw=1, ls=":", label="runout law (Lajeunesse 2005)")
    ax_a.set_aspect("equal")
    ax_a.set_xlim(0, plan.length)
    ax_a.set_ylim(0, plan.height)
    ax_a.set_xlabel("x from the back wall [m]")
    ax_a.set_ylabel("height y [m]")
    ax_a.set_title(
        f"{scene.name}: a = {s['aspect_ratio']:.3g}, t = {t:.3g} s "
        f"(t/sqrt(H0/g) = {t / plan.free_fall_time:.2f})",
        fontsize=9,
    )
    ax_a.legend(fontsize=7, loc="upper right")
    fig.colorbar(mesh, ax=ax_a, label="volume fraction [-]", shrink=0.8)
    tf, xf = run.front["t_s"], run.front["x_front_m"]
    ax_f.plot(tf / plan.free_fall_time, (xf - l0) / l0, "-o", ms=2, lw=1, label="interFoam")
    ax_f.axhline(s["runout_law_rel"], color="C0", ls=":", lw=1, label="Lajeunesse et al. 2005")
    ax_f.axvline(t / plan.free_fall_time, color="C3", lw=0.8)
    ax_f.set_xlim(0, float(tf[-1] / plan.free_fall_time))
    ax_f.set_ylim(0, 1.15 * max(float(np.nanmax((xf - l0) / l0)), s["runout_law_rel"]))
    ax_f.set_xlabel("t / sqrt(H0/g) [-]")
    ax_f.set_ylabel("front (x_f - L0)/L0 [-]")
    ax_f.legend(fontsize=7, loc="lower right")
    ax_f.grid(alpha=0.3)


def final_state_png(run: Any, scene: Scene) -> bytes:
    """``final.png``: the deposit at the end and the front's history."""
    fig = new_figure(8.0, 6.0)
    _draw(fig, run, scene, len(run.frames) - 1)
    buf = io.BytesIO()
    save(fig, buf)
    return buf.getvalue()


def animation_gif(run: Any, scene: Scene) -> bytes:
    """``animation.gif``: one frame per written time, from release to the end."""
    return gif_bytes(
        len(run.frames), lambda fig, k: _draw(fig, run, scene, k), 8.0, 6.0, GIF_FRAME_MS
    )
