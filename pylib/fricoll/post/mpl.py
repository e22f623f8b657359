"""The one matplotlib entry point of fricoll: figures drawn off-screen with the Agg canvas.

matplotlib is imported when a figure is made, never at import time of fricoll (the CLI must
start fast), and pyplot is not used: a :class:`matplotlib.figure.Figure` on a
``FigureCanvasAgg`` keeps no global state and needs no display.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal, TypeAlias

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Target: TypeAlias = "Path | str | IO[bytes]"  #: where a figure goes: a path or a binary file
DPI = 110  #: resolution of the saved PNG files [dots per inch]


def new_figure(
    width_in: float,
    height_in: float,
    layout: Literal["constrained", "compressed", "tight"] | None = "constrained",
) -> Figure:
    """An empty figure of ``width_in`` x ``height_in`` inches on an Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Target, dpi: int = DPI) -> Target:
    """Write ``fig`` as PNG to ``path`` (a file path, or a binary file object such as
    ``io.BytesIO``); return ``path``."""
    if isinstance(path, str | os.PathLike):
        path = Path(path)
    fig.savefig(path, dpi=dpi, format="png")
    return path


def gif_bytes(frames: int, draw: Any, width_in: float, height_in: float, frame_ms: int) -> bytes:
    """An animated GIF of ``frames`` figures of ``width_in`` x ``height_in`` inches, frame k
    drawn by ``draw(fig, k)``, each shown ``frame_ms`` ms (assembled by Pillow)."""
    import io

    import numpy as np
    from PIL import Image

    images = []
    for k in range(frames):
        fig = new_figure(width_in, height_in)
        draw(fig, k)
        canvas: Any = fig.canvas  # the Agg canvas of new_figure
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[:, :, :3]).convert("P", palette=Image.Palette.ADAPTIVE))
    buf = io.BytesIO()
    images[0].save(
        buf, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms, loop=0
    )
    return buf.getvalue()


def readable_log_ticks(axis: Any, lo: float, hi: float) -> None:
    """Tick labels of a log ``axis`` spanning [lo, hi] that never overlap: over fewer than two
    decades, majors at 1, 2 and 5 per decade in plain numbers; minor ticks never labelled."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    lo, hi = sorted((abs(lo), abs(hi)))
    if lo > 0 and math.log10(hi / lo) < 2:
        axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    else:  # plain "1e-05" text: matplotlib's default 10^n labels go through mathtext, whose
        # parser (pyparsing) cost 0.11 s of a 0.36 s profile.png
        axis.set_major_formatter(FuncFormatter(_decade_label))
    axis.set_minor_formatter(NullFormatter())


def _decade_label(v: float, _pos: int | None = None) -> str:
    return f"{v:g}" if 1e-3 <= abs(v) < 1e4 else f"{v:.0e}".replace("e-0", "e-").replace("e+0", "e")


_OFFSETS = ((4, 4), (4, -11), (-4, 4), (-4, -11), (4, 14), (4, -21), (-4, 14), (-4, -21))


def place_labels(
    ax: Axes,
    points: Sequence[tuple[float, float]],
    labels: Sequence[str],
    **text_kw: Any,
) -> int:
    """Annotate ``points`` (data coordinates) with ``labels`` without two labels overlapping.

    Each label tries a few offsets around its point (in points) and takes the first whose box
    overlaps no label placed before it and stays inside the axes; a label that fits nowhere is
    left out. Returns how many were left out.
    """
    fig = ax.get_figure(root=True)
    if fig is None:
        raise ValueError("place_labels: the axes belong to no figure")
    fig.draw_without_rendering()  # the final layout, so that the boxes are where they land
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    axes_box = ax.get_window_extent(renderer)
    placed: list[Any] = []
    skipped = 0
    for (x, y), label in zip(points, labels, strict=True):
        for dx, dy in _OFFSETS:
            t = ax.annotate(
                label,
                (x, y),
                xytext=(dx, dy),
                textcoords="offset points",
                ha="left" if dx > 0 else "right",
                **text_kw,
            )
            t.set_in_layout(False)
            box = t.get_window_extent(renderer)
            inside = (
                box.x0 >= axes_box.x0
                and box.x1 <= axes_box.x1
                and box.y0 >= axes_box.y0
                and box.y1 <= axes_box.y1
            )
            if inside and not any(box.overlaps(b) for b in placed):
                placed.append(box)
                break
            t.remove()
        else:
            skipped += 1
    return skipped
