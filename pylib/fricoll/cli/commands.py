"""OpenFOAM-backed sub-commands of the CLI (run, doctor, and the benchmark commands)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def cmd_run(args: argparse.Namespace) -> int:
    from fricoll.cli.main import _scene, dumps
    from fricoll.foam.column import run_scene

    scene = _scene(args.scene)  # validated before any OpenFOAM process starts
    overrides: dict[str, dict[str, object]] = {}
    if args.cells is not None:
        overrides.setdefault("mesh", {})["cells"] = args.cells
    if args.grading is not None:
        overrides.setdefault("mesh", {})["grading"] = args.grading
    if overrides:
        scene = scene.replace(**overrides)
    for w in scene.warnings:
        print(f"warning: {w}", file=sys.stderr)
    out = Path(args.out or f"fricoll-out/{scene.name}")
    summary = run_scene(scene, out, progress=not args.quiet, plot=not args.no_plot, vtk=args.vtk)
    if args.json:
        print(dumps(summary))
    else:
        print(
            f"{scene.name}: converged in {summary['iterations']} iterations, "
            f"{summary['wall_time_s']:.2f} s (compiled: {summary['compiled']})"
        )
        print(
            f"  discharge  OpenFOAM {summary['discharge_foam_m2_s']:.6g} m^2/s, theory "
            f"{summary['discharge_theory_m2_s']:.6g} m^2/s, error "
            f"{100 * summary['discharge_rel_error']:+.4f} %"
        )
        print(
            f"  interior profile max error {100 * summary['profile_max_rel_error_interior']:.4f}"
            f" %, bed shear stress error {100 * summary['bed_shear_stress_rel_error']:+.4f} %"
        )
        print(
            f"  results in {out}/ (case/, profile.csv, summary.json"
            f"{'' if args.no_plot else ', profile.png'})"
        )
    return 0


def cmd_doctor(args: argparse.Namespace) -> int:
    from fricoll.cli.main import dumps
    from fricoll.foam.environment import find_openfoam

    env = find_openfoam()
    print(
        dumps(
            {
                "openfoam_version": env.version,
                "wm_options": env.wm_options,
                "WM_PROJECT_DIR": env.env["WM_PROJECT_DIR"],
                "solver_account": env.account,
                "work_root": str(env.work_root),
                "cache_root": str(env.cache_root),
            }
        )
    )
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the OpenFOAM sub-commands on the CLI's sub-parser set."""
    r = sub.add_parser("run", help="run a scene with OpenFOAM and validate it against theory")
    r.add_argument("scene", nargs="?", help="scene TOML file (default: the embedded scene)")
    r.add_argument("--out", metavar="DIR", help="output folder (default fricoll-out/<name>)")
    r.add_argument("--cells", type=int, help="override [mesh] cells")
    r.add_argument("--grading", type=float, help="override [mesh] grading (top/bed cell height)")
    r.add_argument("--json", action="store_true", help="print the summary as JSON")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--no-plot", action="store_true", help="skip profile.png")
    r.add_argument(
        "--vtk",
        action="store_true",
        help="also write VTK (case/VTK/, checked with meshio) and column.png (pyvista)",
    )
    r.set_defaults(func=cmd_run)

    d = sub.add_parser("doctor", help="show the OpenFOAM installation fricoll will use")
    d.set_defaults(func=cmd_doctor)

    from fricoll.studies import bench, compare, stress

    bench.register(sub)
    stress.register(sub)
    compare.register(sub)
