"""``fricoll compare``: one scene with both closures, frictional-collisional and mu(I).

Runs OpenFOAM for each closure at the scene's depth and at ``--depths`` multiples of it, and
puts on one figure the velocity profiles (OpenFOAM cell values and the analytic profiles) and
the discharge laws q(h): linear in h for the frictional-collisional closure (eq 31), h^(5/2)
for mu(I) (Bagnold). Outputs: ``compare.png``, ``compare.csv`` (one row per run) and
``compare.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fricoll.core.scene import Scene

if TYPE_CHECKING:
    import numpy as np

CLOSURES = ("frictional-collisional", "mu-i")
DEFAULT_SCENE = "sedfoam-avalanche-mu-i"  #: a shipped scene inside both closures' windows


def _with_closure(scene: Scene, closure: str, depth: float | None = None) -> Scene:
    changes: dict[str, dict[str, Any]] = {"model": {"closure": closure}}
    if depth is not None:
        changes["channel"] = {"depth": depth}
    return scene.replace(**changes)


def compare(
    scene: Scene,
    out: Path,
    depth_factors: tuple[float, ...] = (0.5, 1.0, 2.0),
    progress: bool = False,
) -> dict[str, Any]:
    """Run both closures at the given depth multiples; write the figure, CSV and JSON."""
    import pandas as pd

    from fricoll.api import run_scene
    from fricoll.core.reference import reference

    out.mkdir(parents=True, exist_ok=True)
    # validate every variant before any OpenFOAM process starts
    variants = {
        (c, f): _with_closure(scene, c, scene.channel.depth * f)
        for c in CLOSURES
        for f in depth_factors
    }
    rows: list[dict[str, Any]] = []
    profiles: dict[str, dict[str, np.ndarray]] = {}
    for (closure, factor), sc in variants.items():
        run_dir = out / f"{closure}-h{factor:g}"
        summary = run_scene(sc, run_dir, progress=progress, plot=False)
        rows.append(
            {
                "closure": closure,
                "depth_m": sc.channel.depth,
                "discharge_foam_m2_s": summary["discharge_foam_m2_s"],
                "discharge_theory_m2_s": summary["discharge_theory_m2_s"],
                "discharge_rel_error": summary["discharge_rel_error"],
                "profile_max_rel_error_interior": summary["profile_max_rel_error_interior"],
                "iterations": summary["iterations"],
                "wall_time_s": summary["wall_time_s"],
            }
        )
        if factor == 1.0:
            data = pd.read_csv(run_dir / "profile.csv")
            profiles[closure] = {c: data[c].to_numpy() for c in ("y_m", "u_foam_m_s")}
    pd.DataFrame(rows).to_csv(out / "compare.csv", index=False)
    result = {
        "scene": scene.name,
        "runs": rows,
        "discharge_ratio_mu_i_over_fc": {
            f"{r['depth_m']:g}": r2["discharge_foam_m2_s"] / r["discharge_foam_m2_s"]
            for r in rows
            if r["closure"] == "frictional-collisional"
            for r2 in rows
            if r2["closure"] == "mu-i" and r2["depth_m"] == r["depth_m"]
        },
    }
    _plot(scene, profiles, rows, out / "compare.png", reference)
    (out / "compare.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def _plot(
    scene: Scene,
    profiles: dict[str, dict[str, np.ndarray]],
    rows: list[dict[str, Any]],
    path: Path,
    reference,
) -> None:
    import numpy as np

    from fricoll.post.column_figure import MARKERS
    from fricoll.post.mpl import new_figure, readable_log_ticks, save

    fig = new_figure(10, 4.6)
    ax, ax2 = fig.subplots(1, 2)
    h = scene.channel.depth
    yy = np.linspace(0, h, 400, endpoint=False)
    for color, closure in zip(("C0", "C3"), CLOSURES, strict=True):
        ref = reference(_with_closure(scene, closure))
        ax.plot(ref.velocity(yy), yy / h, "-", color=color, lw=1, label=f"{closure}, theory")
        p = profiles[closure]
        y = p["y_m"]
        picks = np.unique(np.searchsorted(y, np.linspace(y[0], y[-1], MARKERS)).clip(0, y.size - 1))
        ax.plot(
            p["u_foam_m_s"][picks],
            y[picks] / h,
            "o",
            mfc="none",
            ms=3,
            color=color,
            label=f"{closure}, OpenFOAM ({picks.size} of {y.size} cells)",
        )
        hs = np.geomspace(0.4 * h, 2.5 * h, 60)
        q = [reference(_with_closure(scene, closure, float(x))).discharge for x in hs]
        ax2.loglog(
            hs,
            q,
            "-",
            color=color,
            lw=1,
            label=f"{closure}: q ~ h^{'1' if closure != 'mu-i' else '5/2'} (theory)",
        )
        pts = [(r["depth_m"], r["discharge_foam_m2_s"]) for r in rows if r["closure"] == closure]
        ax2.loglog(
            *zip(*pts, strict=True), "o", mfc="none", color=color, label=f"{closure}, OpenFOAM"
        )
    ax.set_xlabel("velocity u [m/s]")
    ax.set_ylabel("y/h [-]")
    ax.set_title(f"{scene.name}: slope {scene.channel.slope:g} deg, h = {h:g} m")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    readable_log_ticks(ax2.xaxis, 0.4 * h, 2.5 * h)
    ax2.set_xlabel("depth h [m]")
    ax2.set_ylabel("discharge per unit width q [m^2/s]")
    ax2.set_title("discharge laws")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3, which="both")
    save(fig, path)


def cmd_compare(args: argparse.Namespace) -> int:
    from fricoll.api import load_scene
    from fricoll.base.jsonout import json_safe

    # the embedded default scene (25 deg) is beyond mu(I)'s steady window (theta_2 = 16.9 deg):
    # compare's own default is SedFoam's avalanche, steady under both closures
    scene = load_scene(args.scene if args.scene is not None else DEFAULT_SCENE)
    factors = tuple(float(x) for x in args.depths.split(","))
    if not factors or any(not (math.isfinite(f) and f > 0) for f in factors) or 1.0 not in factors:
        raise ValueError(f"--depths {args.depths!r}: positive factors including 1")
    out = Path(args.out or f"fricoll-out/compare-{scene.name}")
    result = compare(scene, out, factors, progress=not args.quiet)
    if args.json:
        print(json.dumps(json_safe(result), indent=2))
    else:
        for r in result["runs"]:
            print(
                f"{r['closure']:>22} h = {r['depth_m']:<8g} q_foam = "
                f"{r['discharge_foam_m2_s']:.6g} m^2/s (theory {r['discharge_theory_m2_s']:.6g},"
                f" error {100 * r['discharge_rel_error']:+.3f} %)"
            )
        print(f"figure: {out / 'compare.png'}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` sub-command."""
    p = sub.add_parser(
        "compare",
        help="run a scene with both closures (frictional-collisional, "
        "mu(I)): profiles and discharge laws on one plot",
    )
    p.add_argument(
        "scene",
        nargs="?",
        help=f"scene TOML file or example name (default: {DEFAULT_SCENE}, steady under both "
        "closures); its [model] must hold A, C and mu_s, mu_2, I_0 (defaults apply), and its "
        "slope must lie in both closures' steady windows",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default fricoll-out/compare-NAME)")
    p.add_argument(
        "--depths",
        default="0.5,1,2",
        help="depth multiples to run for the discharge law (default 0.5,1,2)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_compare)
