"""Pictures of a free-surface scenario: the final state (``final.png``) and the flow's
development from rest (``animation.gif``).

The uniform scenario's box is one column of cells along the slope, so both show the column:
the velocity u(y) of OpenFOAM against the analytic steady profile, the volume fraction of the
suspension (the free surface where it drops from 1 to 0), and the discharge's approach to the
theory's. Drawn with matplotlib on the Agg canvas; the GIF is assembled by Pillow.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from fricoll.core.reference import reference
from fricoll.core.scene import Scene
from fricoll.post.mpl import gif_bytes, new_figure, save

GIF_FRAME_MS = 120  #: display time of one frame [ms]


def _column_axes(fig: Any) -> tuple[Any, Any]:
    ax_u, ax_q = fig.subplots(1, 2, width_ratios=(1.0, 1.3))
    return ax_u, ax_q


def _draw(ax_u: Any, ax_q: Any, surge: Any, scene: Scene, k: int) -> None:
    """Frame ``k`` of the run (the last for the final state)."""
    ref = reference(scene)
    h = scene.channel.depth
    plan = surge.plan
    y = plan.dy * (np.arange(plan.cells_y) + 0.5)
    t, u, alpha = surge.frames[k]
    yy = np.linspace(0.0, h * (1 - 1e-3), 200)
    ax_u.plot(ref.velocity(yy), yy, "k-", lw=1.2, label="steady theory")
    ax_u.plot(u, y, "o", ms=2.5, color="C0", label=f"interFoam, t = {t:.3g} s")
    ax_a = ax_u.twiny()
    ax_a.fill_betweenx(y, 0, alpha, color="C1", alpha=0.15, step="mid")
    ax_a.set_xlim(0, 4)
    ax_a.set_xticks([0, 1])
    ax_a.set_xlabel("volume fraction of the suspension [-]", color="C1", fontsize=8)
    ax_u.axhline(h, color="0.5", lw=0.8, ls=":")
    ax_u.set_xlim(0, 1.15 * max(float(ref.velocity(yy).max()), float(np.nanmax(u)), 1e-30))
    ax_u.set_ylim(0, plan.box_height)
    ax_u.set_xlabel("velocity down the slope u [m/s]")
    ax_u.set_ylabel("height above the bed y [m]")
    ax_u.legend(fontsize=7, loc="upper left")
    hist = surge.history
    tt, qq = hist["t_s"], hist["discharge_m2_s"] / ref.discharge
    ax_q.plot(tt, qq, "-", color="C0", lw=1)
    ax_q.axhline(1.0, color="k", lw=1, ls="--", label="eq (31) / Bagnold")
    ax_q.axvline(t, color="C3", lw=0.8)
    ax_q.set_xlim(0, float(tt[-1]))
    ax_q.set_ylim(0, max(1.2, float(np.nanmax(qq)) * 1.05))
    ax_q.set_xlabel("simulated time t [s]")
    ax_q.set_ylabel("discharge / steady theory [-]")
    ax_q.set_title(f"{scene.name}: released from rest", fontsize=9)
    ax_q.legend(fontsize=7, loc="lower right")
    ax_q.grid(alpha=0.3)


def final_state_png(surge: Any, scene: Scene) -> bytes:
    """``final.png``: the last written state and the discharge history."""
    fig = new_figure(9.0, 4.2)
    ax_u, ax_q = _column_axes(fig)
    _draw(ax_u, ax_q, surge, scene, len(surge.frames) - 1)
    buf = io.BytesIO()
    save(fig, buf)
    return buf.getvalue()


def animation_gif(surge: Any, scene: Scene) -> bytes:
    """``animation.gif``: one frame per written time, from rest to the end."""

    def draw(fig: Any, k: int) -> None:
        ax_u, ax_q = _column_axes(fig)
        _draw(ax_u, ax_q, surge, scene, k)

    return gif_bytes(len(surge.frames), draw, 9.0, 4.2, GIF_FRAME_MS)
