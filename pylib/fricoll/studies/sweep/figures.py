"""The four pictures of a sweep (matplotlib, Agg, no pyplot), each drawn when the design has
the axes it needs:

``rating_curve.png``   discharge against depth (``channel.depth`` varied), one line per closure
                       and other varied value, with the plane theory's law and the fitted
                       exponent in the legend
``regime_map.png``     slope against depth or solid fraction (``channel.slope`` varied), the
                       regions below theta1, inside the steady window and above theta2
                       shaded, each run a point coloured by its mean velocity (refused and
                       failed points marked)
``sidewall_curve.png`` discharge per unit width over the plane's against W/h
                       (``channel.width`` varied)
``sensitivity.png``    a sampled design's output spreads and Spearman rank correlations
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.core.scene import Scene
from fricoll.post.mpl import new_figure, readable_log_ticks, save
from fricoll.studies.sweep.analyse import groups, ok_rows
from fricoll.studies.sweep.table import REGIMES, window

LABELS = {
    "channel.depth": "depth h [m]",
    "channel.slope": "slope θ [deg]",
    "channel.width": "width W [m]",
    "material.solid_fraction": "solid fraction φ [-]",
    "discharge_foam_m2_s": "discharge per unit width q [m²/s]",
    "discharge_foam_m3_s": "discharge Q [m³/s]",
}


def _label(vals: dict[str, Any]) -> str:
    return ", ".join(
        f"{k.split('.')[-1]} {v:g}" if isinstance(v, float) else f"{v}" for k, v in vals.items()
    )


def _plane_discharge(scene: Scene, depth: float) -> float:
    """q of the infinitely wide plane at ``depth`` [m^2/s] (eq 31 or the Bagnold profile)."""
    from fricoll.core.flow import channel_flow
    from fricoll.core.mu_i import bagnold_flow

    if scene.model.closure == "mu-i":
        return bagnold_flow(scene, depth).discharge
    s = scene.replace(channel={"depth": depth})
    return channel_flow(s).discharge


def rating_curve(curves: list[dict[str, Any]], scenes: dict[int, Scene], path: Path) -> Path:
    """``rating_curve.png``: discharge against depth on log axes, fitted exponents printed."""
    fig = new_figure(9.5, 4.8)
    ax = fig.add_subplot()
    colors = [f"C{i % 10}" for i in range(len(curves))]
    labelled: set[str] = set()
    col = curves[0]["column"]
    for c, color in zip(curves, colors, strict=True):
        h = np.asarray(c["depth_m"])
        q = np.asarray(c["discharge"])
        p = c["fitted_exponent"]
        ax.loglog(
            h,
            q,
            "o",
            color=color,
            label=f"{_label(c['group']) or c['closure']}: fitted exponent {p:.3f}",
        )
        scene = scenes.get(c.get("scene_point", -1))
        if scene is not None and scene.model.closure in ("frictional-collisional", "mu-i"):
            hh = np.geomspace(h.min(), h.max(), 50)
            width = 1.0
            if col == "discharge_foam_m3_s" and scene.channel.width is not None:
                width = scene.channel.width
            qq = [width * _plane_discharge(scene, x) for x in hh]
            ax.loglog(
                hh,
                qq,
                "--",
                color=color,
                lw=1,
                label=None
                if c["closure"] in labelled
                else f"{c['closure']} plane theory{' × W' if width != 1.0 else ''} (dashed): "
                f"q ∝ h^{c['theory_exponent']:g}",
            )
            labelled.add(c["closure"])
    depths = [h for c in curves for h in c["depth_m"]]
    readable_log_ticks(ax.xaxis, min(depths), max(depths))
    flows = [q for c in curves for q in c["discharge"] if q > 0]
    readable_log_ticks(ax.yaxis, min(flows), max(flows))
    ax.set_xlabel(LABELS["channel.depth"])
    ax.set_ylabel(LABELS.get(col, col))
    ax.set_title("Rating curve (points: OpenFOAM runs)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    save(fig, path)
    return path


def regime_map(df: Any, base: Scene, varied: list[str], path: Path) -> Path:
    """``regime_map.png``: one panel per closure, slope against depth (or solid fraction)."""
    x_key = next(
        (k for k in ("channel.depth", "material.solid_fraction") if k in varied),
        "channel.depth",
    )
    closures = [c for c in dict.fromkeys(df["model.closure"]) if c in REGIMES]
    fig = new_figure(5.2 * max(1, len(closures)), 5.4)
    axes = fig.subplots(1, max(1, len(closures)), squeeze=False)[0]
    speeds = _mean_velocity(df)
    finite = speeds[np.isfinite(speeds)]
    from matplotlib.colors import LogNorm

    positive = finite[finite > 0]
    norm = (
        LogNorm(positive.min(), max(positive.max(), 1.0001 * positive.min()))
        if (positive.size)
        else None
    )
    mappable = None
    for ax, closure in zip(axes, closures, strict=False):
        sub = df[df["model.closure"] == closure]
        x = sub[x_key].astype(float).to_numpy()
        y = sub["channel.slope"].astype(float).to_numpy()
        xs = np.linspace(np.nanmin(x), np.nanmax(x), 60) if len(x) else np.array([0.0, 1.0])
        if np.ptp(xs) == 0:
            xs = xs[0] * np.array([0.9, 1.1])
        t1, t2 = _window_lines(base, closure, x_key, xs)
        lo, hi = _slope_range(y, t1, t2)
        names = REGIMES[closure]
        ax.fill_between(xs, lo, t1, color="0.85", label=names[0])
        ax.fill_between(xs, t1, t2, color="#d8ecd0", label=names[1])
        ax.fill_between(xs, t2, hi, color="#f3d9d0", label=names[2])
        ax.plot(xs, t1, "k-", lw=1)
        ax.plot(xs, t2, "k--", lw=1)
        ok = (sub["status"] == "ok").to_numpy()
        bad = (sub["status"] == "invalid").to_numpy()
        failed = (sub["status"] == "failed").to_numpy()
        mappable = ax.scatter(
            x[ok],
            y[ok],
            c=speeds[sub.index.to_numpy()][ok],
            cmap="viridis",
            norm=norm,
            s=36,
            edgecolors="k",
            linewidths=0.5,
            label="ran: steady flow",
            zorder=3,
        )
        ax.scatter(
            x[bad],
            y[bad],
            marker="x",
            color="0.3",
            s=30,
            label="refused (reason in table)",
            zorder=3,
        )
        if failed.any():
            ax.scatter(
                x[failed], y[failed], marker="^", color="red", s=40, label="run failed", zorder=3
            )
        ax.set_ylim(lo, hi)
        ax.set_xlabel(LABELS.get(x_key, x_key))
        ax.set_ylabel(LABELS["channel.slope"])
        ax.set_title(f"{closure}: θ1 (solid), θ2 (dashed)")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes), label="mean velocity q/h [m/s]")
    save(fig, path)
    return path


def _slope_range(y: Any, t1: Any, t2: Any) -> tuple[float, float]:
    """The slopes shown: the runs and theta1, and theta2 only when it is near them."""
    y_lo, y_hi = float(np.nanmin(y)), float(np.nanmax(y))
    pad = max(1.0, 0.12 * (y_hi - y_lo))
    lo = min(y_lo, float(np.nanmin(t1))) - pad
    hi = y_hi + pad
    if float(np.nanmax(t2)) < hi + 4 * pad:
        hi = max(hi, float(np.nanmax(t2)) + pad)
    return lo, hi


def _mean_velocity(df: Any) -> Any:
    q = df.get("discharge_per_width_m2_s")
    if q is None or q.isna().all():
        q = df.get("discharge_foam_m2_s")
    if q is None:
        return np.full(len(df), np.nan)
    return (q.astype(float) / df["channel.depth"].astype(float)).to_numpy()


def _window_lines(base: Scene, closure: str, x_key: str, xs: Any) -> tuple[Any, Any]:
    pairs = [window(base, {"model.closure": closure, x_key: float(x)})[:2] for x in xs]
    t1, t2 = (np.array(v, dtype=float) for v in zip(*pairs, strict=True))
    return t1, t2


def sidewall_curve(curves: list[dict[str, Any]], path: Path) -> Path:
    """``sidewall_curve.png``: q/q_1D against W/h, with the plane's value 1."""
    fig = new_figure(6.4, 4.4)
    ax = fig.add_subplot()
    for i, c in enumerate(curves):
        ax.semilogx(
            c["width_over_depth"],
            c["q_over_q1d"],
            "o-",
            color=f"C{i % 10}",
            label=_label(c["group"]) or "OpenFOAM",
        )
    ax.axhline(1.0, color="k", lw=1, ls="--", label="infinitely wide plane (eq 31)")
    ratios = [r for c in curves for r in c["width_over_depth"]]
    readable_log_ticks(ax.xaxis, min(ratios), max(ratios))
    ax.set_xlabel("width over depth W/h [-]")
    ax.set_ylabel("discharge per unit width / plane's q [-]")
    ax.set_title("Sidewall resistance")
    ax.set_ylim(0, 1.1)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    save(fig, path)
    return path


def sensitivity_figure(
    entries: list[dict[str, Any]], df: Any, inputs: list[str], varied: list[str], path: Path
) -> Path:
    """``sensitivity.png``: per group, each output's runs over its median (spread) and the
    Spearman correlation of each output with each sampled input (numbers in the cells)."""
    grid = [k for k in varied if k not in inputs]
    gs = groups(ok_rows(df), grid)
    fig = new_figure(11.0, 3.6 * max(1, len(gs)))
    axes = fig.subplots(max(1, len(gs)), 2, squeeze=False)
    for row, (vals, sub) in zip(axes, gs, strict=False):
        mine = [e for e in entries if e["group"] == vals]
        outputs = [e["output"] for e in mine]
        data = [
            sub[o].astype(float).to_numpy() / e["median"]
            for o, e in zip(outputs, mine, strict=True)
        ]
        # first output on top, as in the correlation table beside it
        row[0].boxplot(data[::-1], vert=False, tick_labels=outputs[::-1])
        row[0].axvline(1.0, color="k", lw=0.8)
        row[0].set_xlabel("run / median of the output [-]")
        row[0].set_title(f"spread {_label(vals)}".strip())
        rho = np.array([[e[f"spearman[{i}]"] for i in inputs] for e in mine])
        im = row[1].imshow(
            rho if rho.size else np.zeros((1, len(inputs))),
            cmap="RdBu_r",
            vmin=-1,
            vmax=1,
            aspect="auto",
        )
        row[1].set_xticks(range(len(inputs)), inputs, rotation=20, fontsize=8)
        row[1].set_yticks(range(len(outputs)), outputs, fontsize=8)
        for (r, c), v in np.ndenumerate(rho):
            if math.isfinite(v):
                row[1].text(
                    c,
                    r,
                    f"{v:+.2f}",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if abs(v) > 0.6 else "black",
                )
        row[1].set_title("Spearman rank correlation")
        fig.colorbar(im, ax=row[1])
    save(fig, path)
    return path


def draw_all(
    df: Any,
    base: Scene,
    varied: list[str],
    sampled: list[str],
    numbers: dict[str, Any],
    scenes: dict[int, Scene],
    out: Path,
) -> dict[str, str]:
    """Draw every figure the design allows; return {figure: path or the reason it is not}."""
    drawn: dict[str, str] = {}
    ok = ok_rows(df)
    curves = numbers.get("rating_curve") or []
    if curves and len(ok):
        drawn["rating_curve"] = str(rating_curve(curves, scenes, out / "rating_curve.png"))
    else:
        drawn["rating_curve"] = "not drawn: channel.depth not varied (or no run succeeded)"
    if "channel.slope" in varied and any(c in REGIMES for c in df["model.closure"]):
        drawn["regime_map"] = str(regime_map(df, base, varied, out / "regime_map.png"))
    else:
        drawn["regime_map"] = "not drawn: channel.slope not varied (or no granular closure)"
    side = numbers.get("sidewall_curve") or []
    if side:
        drawn["sidewall_curve"] = str(sidewall_curve(side, out / "sidewall_curve.png"))
    else:
        drawn["sidewall_curve"] = "not drawn: channel.width not varied (or no section ran)"
    sens = numbers.get("sensitivity") or []
    if sens:
        drawn["sensitivity"] = str(
            sensitivity_figure(sens, df, sampled, varied, out / "sensitivity.png")
        )
    else:
        drawn["sensitivity"] = "not drawn: no sampled design (--samples) with 3 or more runs"
    return drawn
