"""Command line: ``fricoll theory | run | bench | stress | compare | doctor``.

Heavy libraries (matplotlib, pyvista, PyFoam) are imported inside the commands that use them, so
``fricoll --help`` answers at once. Errors meant for the user are printed without a traceback and
give exit status 2 (bad input) or 1 (failed run).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from fricoll import __version__
from fricoll.base.errors import FricollError, SceneError
from fricoll.base.jsonout import json_safe
from fricoll.core.scene import Scene, default_scene, load_scene


def _scene(arg: str | None) -> Scene:
    return default_scene() if arg is None else load_scene(arg)


def _json_default(o: Any) -> Any:
    return str(o)


def dumps(obj: Any) -> str:
    return json.dumps(json_safe(obj), indent=2, default=_json_default)


def cmd_theory(args: argparse.Namespace) -> int:
    from fricoll.core.summary import theory_summary, write_profile_csv

    scene = _scene(args.scene)
    summary = theory_summary(scene)
    if args.profile:
        summary["profile_csv"] = str(write_profile_csv(scene, Path(args.profile), args.points))
    if args.composite:
        summary["composite_csv"] = str(_write_composite(scene, Path(args.composite), args.points))
    for w in scene.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(dumps(summary))
    return 0


def _write_composite(scene: Scene, path: Path, points: int) -> Path:
    import csv

    from fricoll.core.boundary_layer import LayerParameters, composite_profile, for_depth

    p = LayerParameters.from_scene(scene)
    prof = composite_profile(p, for_depth(p, scene.channel.depth), n=points)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["y_m", "u_m_s", "solid_fraction", "region"])
        for y, u, phi, layer in zip(
            prof.y_m, prof.u_m_s, prof.solid_fraction, prof.in_layer, strict=True
        ):
            w.writerow([f"{y:.10g}", f"{u:.10g}", f"{phi:.10g}", "layer" if layer else "core"])
    return path


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="fricoll",
        description="Frictional-collisional granular suspension flows down rough inclines: "
        "analytic theory (Ancey & Evesque 2000) and OpenFOAM cases validated against it.",
    )
    ap.add_argument("--version", action="version", version=f"fricoll {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    t = sub.add_parser("theory", help="print the theory's JSON summary of a scene")
    t.add_argument("scene", nargs="?", help="scene TOML file (default: the embedded scene)")
    t.add_argument("--json", action="store_true", help="JSON output (the default and only format)")
    t.add_argument("--profile", metavar="CSV", help="also write the depth profile to CSV")
    t.add_argument(
        "--composite", metavar="CSV", help="also write the core + collisional-layer profile to CSV"
    )
    t.add_argument("--points", type=int, default=101, help="points in the profile (default 101)")
    t.set_defaults(func=cmd_theory)

    from fricoll.cli.commands import add_commands

    add_commands(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except SceneError as exc:
        print(f"fricoll: error: {exc}", file=sys.stderr)
        return 2
    except FricollError as exc:
        print(f"fricoll: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("fricoll: interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:
        print(f"fricoll: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. an output path (--profile) that cannot be written
        print(f"fricoll: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
