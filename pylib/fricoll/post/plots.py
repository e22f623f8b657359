"""Figures of OpenFOAM runs against the theory (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fricoll.core.scene import Scene


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_profile(profile: dict[str, np.ndarray], scene: Scene, path: Path) -> Path:
    """Velocity profile: OpenFOAM cell values, theory cell means and the point profile."""
    plt = _pyplot()
    fig, (ax, ax2) = plt.subplots(
        1, 2, figsize=(9, 4.8), sharey=True, gridspec_kw={"width_ratios": [2, 1]}
    )
    y = profile["y_m"]
    h = scene.channel.depth
    yy = np.linspace(0, h, 400, endpoint=False)
    from fricoll.core.reference import reference

    ax.plot(reference(scene).velocity(yy), yy, "-", color="0.6", lw=1, label="theory u(y)")
    ax.plot(profile["u_theory_m_s"], y, "k.", ms=4, label="theory, cell means")
    ax.plot(profile["u_foam_m_s"], y, "o", mfc="none", color="C3", ms=5, label="OpenFOAM")
    ax.set_xlabel("velocity u [m/s]")
    ax.set_ylabel("height above the bed y [m]")
    ax.set_title(f"{scene.name}: {scene.model.closure}, slope {scene.channel.slope:g} deg")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax2.semilogx(np.abs(profile["rel_error"]) + 1e-16, y, ".-", color="C0", ms=3)
    ax2.axhline(0.9 * h, color="0.5", ls=":", lw=1)
    ax2.set_xlabel("|u_foam - u_theory| / u_theory [-]")
    ax2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
