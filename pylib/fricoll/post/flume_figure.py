"""Pictures of a debris-flow surge down a flume: the final state (``final.png``) and the surge
from release to the deposit (``animation.gif``).

Each frame shows the flow's thickness along the unrolled bed (the slope, the bend and the pad
marked, the gauges as ticks), and under it the gauges' depth records up to the frame's time.
Drawn with matplotlib on the Agg canvas; the GIF is assembled by Pillow.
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
    ax_h, ax_g = fig.subplots(2, 1, height_ratios=(1.2, 1.0))
    t, th = run.frames[k]
    x = plan.polyline_distance(plan.column_centres())
    ax_h.fill_between(x, 0.0, th, color="saddlebrown", alpha=0.8, lw=0, label="suspension")
    ax_h.axvspan(float(x[0]), 0.0, color="0.9", lw=0, label="head box")
    ax_h.axvline(plan.channel_length, color="k", lw=0.8, ls="--", label="slope break")
    for g in plan.gauges:
        ax_h.axvline(g, color="C0", lw=0.6, ls=":")
    top = max(float(np.max([f.max() for _, f in run.frames[1:]] or [0.1])), 0.05)
    ax_h.set_xlim(float(x[0]), float(x[-1]))
    ax_h.set_ylim(0, 1.1 * min(top, plan.release_thickness))
    ax_h.set_xlabel("distance along the bed from the gate [m] (gauges dotted)")
    ax_h.set_ylabel("flow thickness [m]")
    ax_h.set_title(
        f"{scene.name}: {s['release_volume_m3']:.3g} m^3 at {s['slope_deg']:g} deg onto "
        f"{s['pad_slope_deg']:g} deg, t = {t:.3g} s",
        fontsize=9,
    )
    ax_h.legend(fontsize=7, loc="upper right")
    gauges = run.gauges
    for i, g in enumerate(plan.gauges):
        sel = (gauges["x_m"] == g) & (gauges["t_s"] <= t + 1e-12)
        ax_g.plot(gauges["t_s"][sel], gauges["depth_m"][sel], lw=1, color=f"C{i}", label=f"{g:g} m")
    ax_g.set_xlim(0, float(run.frames[-1][0]))
    peak = max(s["peak_depth_m"] or [0.1])
    ax_g.set_ylim(0, 1.1 * max(peak, 1e-3))
    ax_g.set_xlabel("t [s]")
    ax_g.set_ylabel("flow depth at the gauge [m]")
    ax_g.legend(fontsize=7, loc="upper right", title="gauge", title_fontsize=7)
    ax_g.grid(alpha=0.3)


def final_state_png(run: Any, scene: Scene) -> bytes:
    """``final.png``: the deposit at the end and the gauges' records."""
    fig = new_figure(9.0, 6.0)
    _draw(fig, run, scene, len(run.frames) - 1)
    buf = io.BytesIO()
    save(fig, buf)
    return buf.getvalue()


def animation_gif(run: Any, scene: Scene) -> bytes:
    """``animation.gif``: one frame per written time, from release to the end."""
    return gif_bytes(
        len(run.frames), lambda fig, k: _draw(fig, run, scene, k), 9.0, 6.0, GIF_FRAME_MS
    )
