"""``fricoll export``: the depth-averaged basal resistance of a scene for shallow-flow models.

``--format voellmy`` prints the Voellmy friction mu and turbulence coefficient xi at a depth with
the depths and slopes where they hold to ``--accuracy``; ``--format table`` writes the exact law
over a grid of depths and depth-averaged velocities as CSV. The derivation is docs/model.md
section 12 and :mod:`fricoll.core.depth_averaged`.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from fricoll.core import depth_averaged as da

FORMATS = ("voellmy", "table")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``export`` sub-command."""
    p = sub.add_parser(
        "export",
        help="the depth-averaged basal resistance for shallow-flow models (Voellmy mu, xi; a "
        "table)",
        description="The basal shear stress of the steady uniform flow as a function of depth "
        "and depth-averaged velocity (docs/model.md section 12): as Voellmy parameters at one "
        "depth, with the depths and slopes where they hold, or as the exact law in a table.",
    )
    p.add_argument(
        "scene", nargs="?", help="scene TOML file or example name (default: the embedded scene)"
    )
    p.add_argument(
        "--format",
        choices=FORMATS,
        default="voellmy",
        help="voellmy: mu and xi at --depth (default); table: the exact law as CSV",
    )
    p.add_argument(
        "--depth",
        type=float,
        metavar="H",
        help="depth in m at which xi is fitted (default: the scene's [channel] depth); for "
        "the table, the centre of the default depth grid",
    )
    p.add_argument(
        "--accuracy",
        type=float,
        default=da.DEFAULT_ACCURACY,
        help="relative error of the steady depth-averaged velocity the stated ranges hold to "
        f"(default {da.DEFAULT_ACCURACY:g})",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", metavar="CSV", help="table: write it here (default: standard output)")
    p.add_argument(
        "--depths",
        metavar="SPEC",
        help="table: depths in m, a list (0.02,0.05,0.1) or LOW:HIGH:N (N values, both ends); "
        f"default {da.TABLE_DEPTHS} geometric depths over the theory's range, at most a "
        "decade either side of H",
    )
    p.add_argument(
        "--velocities",
        metavar="SPEC",
        help="table: depth-averaged velocities in m/s, as --depths; default "
        f"{da.TABLE_VELOCITIES} from 0 to the fastest steady frictional-collisional flow "
        "(V at theta2), or for mu(I) to twice the steady velocity at the largest depth",
    )
    p.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    from fricoll.cli.main import _scene, dumps

    scene = _scene(args.scene)
    da.check_accuracy(args.accuracy, "--accuracy")
    depth = scene.channel.depth if args.depth is None else args.depth
    name = "--depth" if args.depth is not None else "--depth (default: the scene's [channel] depth)"
    da.basal_law(scene)  # refuses the verification closures
    da.check_depth(scene, depth, args.accuracy, name=name)
    if args.format == "voellmy":
        for option in ("out", "depths", "velocities"):
            if getattr(args, option) is not None:
                raise ValueError(
                    f"--{option} = {getattr(args, option)}: allowed only with --format table "
                    "(--format voellmy prints mu and xi)"
                )
        result = da.voellmy_export(scene, depth, args.accuracy)
        for w in result.warnings:
            print(f"warning: {w}", file=sys.stderr)
        if args.json:
            print(dumps(result.to_dict()))
        else:
            _print_voellmy(result)
        return 0
    return _table(scene, args, depth, dumps)


def _print_voellmy(r: da.VoellmyExport) -> None:
    pct = f"{100 * r.accuracy:g} %"
    lo, hi = r.valid_depth_range_m
    s_lo, s_hi = r.valid_slope_range_deg
    print(
        f"{r.scene} ({r.closure}): Voellmy law at depth {r.depth_m:g} m, slope {r.slope_deg:g} "
        f"deg ({'exact' if r.mapping == 'exact' else 'a local mapping'})"
    )
    if r.mapping == "exact":
        print(f"  mu = {r.mu:.6g}  (k rho'/rho = tan(theta1): the same at every depth and slope)")
        print(
            f"  xi = {r.xi_m_s2:.6g} m/s^2  (g A^2 R/h: follows the depth; this is its value "
            f"at h = {r.depth_m:g} m)"
        )
    else:
        print(
            f"  mu = {r.mu:.6g}, xi = {r.xi_m_s2:.6g} m/s^2  (the Voellmy law with mu(I)'s "
            "basal stress and its velocity derivative at this depth and slope)"
        )
    print(f"  holds to {pct} in the steady depth-averaged velocity for")
    print(f"    depths {lo:.6g} ... {hi:.6g} m at {r.slope_deg:g} deg")
    print(f"      low end: {r.valid_depth_range_limited_by[0]}")
    print(f"      high end: {r.valid_depth_range_limited_by[1]}")
    print(f"    slopes {s_lo:.6g} ... {s_hi:.6g} deg at {r.depth_m:g} m")
    print(f"      low end: {r.valid_slope_range_limited_by[0]}")
    print(f"      high end: {r.valid_slope_range_limited_by[1]}")
    print(
        f"  steady flow at {r.depth_m:g} m: depth-averaged velocity {r.mean_velocity_m_s:.6g} "
        f"m/s, basal shear stress {r.basal_shear_stress_Pa:.6g} Pa"
    )
    print(f"  exact law: {r.law}")


def _table(scene: Any, args: argparse.Namespace, depth: float, dumps: Any) -> int:
    if args.json and args.out is None:
        raise ValueError(
            "--json with --format table: allowed only with --out CSV (standard output holds "
            "the JSON summary, the table goes to the file)"
        )
    if args.depths is None:
        depths = da.default_depths(scene, args.accuracy, depth)
    else:
        depths = _spec("--depths", args.depths, "m", positive=True)
        for h in depths:
            da.check_depth(scene, float(h), args.accuracy, name="--depths value")
    if args.velocities is None:
        velocities = da.default_velocities(scene, depths)
    else:
        velocities = _spec("--velocities", args.velocities, "m/s", positive=False)
    table = da.law_table(scene, depths, velocities)
    text = _csv(table)
    for w in da.export_warnings(scene):
        print(f"warning: {w}", file=sys.stderr)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    rows = len(table["depth_m"])
    law = da.basal_law(scene)
    summary = {
        "scene": scene.name,
        "closure": law.closure,
        "format": "table",
        "out": str(out),
        "rows": rows,
        "columns": list(da.TABLE_COLUMNS),
        "slope_deg": scene.channel.slope,
        "depths_m": [float(v) for v in depths],
        "velocities_m_s": [float(v) for v in velocities],
        "warnings": da.export_warnings(scene),
    }
    if args.json:
        print(dumps(summary))
    else:
        print(
            f"{scene.name}: the {law.closure} basal law at {scene.channel.slope:g} deg, "
            f"{len(depths)} depths x {len(velocities)} velocities = {rows} rows in {out}"
        )
    return 0


def _spec(option: str, text: str, unit: str, positive: bool) -> np.ndarray:
    """Values of a list ``a,b,c`` or a range ``LOW:HIGH:N`` (N values, both ends included)."""
    allowed = "> 0" if positive else ">= 0"
    form = "a list a,b,c or LOW:HIGH:N (N >= 2 values, both ends included)"
    try:
        if ":" in text:
            lo_s, hi_s, n_s = text.split(":")
            lo, hi, n = float(lo_s), float(hi_s), int(n_s)
            if n < 2 or not hi > lo:
                raise ValueError
            values = np.linspace(lo, hi, n)
        else:
            values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ValueError(f"{option} = {text!r}: allowed {form}, values in {unit}") from None
    bad = [v for v in values if not (math.isfinite(v) and (v > 0 if positive else v >= 0))]
    if bad or values.size == 0:
        raise ValueError(
            f"{option} = {text!r}: allowed finite values {allowed} {unit} ({bad[0]:g} is not: a "
            f"{'depth' if positive else 'speed'} is {'positive' if positive else 'not negative'})"
            if bad
            else f"{option} = {text!r}: allowed {form}"
        )
    return values


def _csv(table: dict[str, np.ndarray]) -> str:
    """The table as CSV text, columns :data:`fricoll.core.depth_averaged.TABLE_COLUMNS`."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(da.TABLE_COLUMNS)
    cols = [table[c] for c in da.TABLE_COLUMNS]
    for row in zip(*cols, strict=True):
        w.writerow([str(bool(v)) if isinstance(v, np.bool_) else f"{v:.12g}" for v in row])
    return buf.getvalue()
