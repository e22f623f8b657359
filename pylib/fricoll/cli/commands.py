"""OpenFOAM-backed sub-commands of the CLI (run, doctor, and the benchmark commands)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def cmd_run(args: argparse.Namespace) -> int:
    from fricoll.api import run
    from fricoll.cli.main import _scene, dumps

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
    if args.timeout is not None and not args.timeout > 0:
        raise ValueError(f"--timeout {args.timeout:g}: a wall-clock limit in seconds, > 0")
    out = Path(args.out or f"fricoll-out/{scene.name}")
    result = run(
        scene,
        out,
        progress=not args.quiet,
        plot=not args.no_plot,
        vtk=args.vtk,
        timeout_s=args.timeout,
        owner=args.owner,
        notify=lambda msg: print(f"fricoll: {msg}", file=sys.stderr),
        parallel=args.parallel,
        resume=args.resume,
    )
    summary = result.summary
    if args.json:
        print(dumps(summary))
    elif summary.get("kind") == "section":
        _print_section(scene.name, summary, out, args.no_plot)
    elif summary.get("kind") in ("uniform", "collapse", "flume"):
        _print_scenario(scene.name, summary, out, args.no_plot)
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
        pictures = ("" if args.no_plot else ", profile.png") + (", column.png" if args.vtk else "")
        print(f"  results in {out}/ (case/, profile.csv, summary.json{pictures})")
    return 0


def _print_section(name: str, summary: dict[str, object], out: Path, no_plot: bool) -> None:
    s: dict[str, Any] = dict(summary)
    print(
        f"{name}: {s['shape']} section, {s['sidewall']} walls, converged in "
        f"{s['iterations']} iterations on {s['cells']} cells, {s['wall_time_s']:.2f} s "
        f"(compiled: {s['compiled']}, processes: {s['parallel']})"
    )
    print(
        f"  discharge  OpenFOAM {s['discharge_foam_m3_s']:.6g} m^3/s, in-process reference "
        f"{s['discharge_reference_m3_s']:.6g} m^3/s, error {100 * s['discharge_rel_error']:+.4f} %"
    )
    print(
        f"  per unit width {s['discharge_per_width_m2_s']:.6g} m^2/s = "
        f"{s['discharge_per_width_over_1d']:.4f} x eq (31); walls carry "
        f"{100 * s['wall_load_share']:.2f} % of the weight, force balance "
        f"{s['force_balance_rel_error']:.2e}"
    )
    pictures = "" if no_plot else ", section.png"
    print(f"  results in {out}/ (case/, section.csv, summary.json{pictures})")


def _print_scenario(name: str, summary: dict[str, object], out: Path, no_plot: bool) -> None:
    s: dict[str, Any] = dict(summary)
    if s.get("kind") == "collapse":
        _print_collapse(name, s, out, no_plot)
        return
    if s.get("kind") == "flume":
        _print_flume(name, s, out, no_plot)
        return
    print(
        f"{name}: uniform free-surface scenario, {s['simulated_time_s']:.4g} s simulated in "
        f"{s['time_steps']} time steps on {s['cells']} cells, {s['wall_time_s']:.1f} s "
        f"(compiled: {s['compiled']}, max Courant {s['max_courant']:.3g})"
    )
    print(
        f"  discharge  interFoam {s['discharge_foam_m2_s']:.6g} m^2/s, theory "
        f"{s['discharge_theory_m2_s']:.6g} m^2/s, error {100 * s['discharge_rel_error']:+.4f} % "
        f"(drift over the last tenth {s['discharge_drift_last_tenth']:.2e})"
    )
    print(
        f"  interior profile max error {100 * s['profile_max_rel_error_interior']:.4f} %, "
        f"suspension volume change {s['mass_rel_error']:.2e}, alpha in "
        f"[{s['alpha_min']:.3g}, {s['alpha_max']:.6g}]"
    )
    pictures = "" if no_plot else ", final.png, animation.gif"
    print(
        f"  results in {out}/ (case/, profile.csv, history.csv, deposit.csv, summary.json"
        f"{pictures})"
    )


def _print_collapse(name: str, s: dict[str, Any], out: Path, no_plot: bool) -> None:
    print(
        f"{name}: granular column collapse (a = {s['aspect_ratio']:.3g}), "
        f"{s['simulated_time_s']:.4g} s simulated in {s['time_steps']} time steps on "
        f"{s['cells']} cells, {s['wall_time_s']:.1f} s (compiled: {s['compiled']}, max "
        f"Courant {s['max_courant']:.3g})"
    )
    print(
        f"  runout dL/L0 {s['runout_rel']:.3g} (Lajeunesse et al. 2005: "
        f"{s['runout_law_rel']:.3g}), final height H_f/L0 {s['final_height_rel']:.3g} "
        f"(law {s['final_height_law_rel']:.3g}); front speed over the last tenth "
        f"{s['front_speed_final_m_s']:.3g} m/s"
    )
    print(
        f"  suspension volume change {s['mass_rel_error']:.2e}, alpha in "
        f"[{s['alpha_min']:.3g}, {s['alpha_max']:.6g}]"
    )
    if not s["within_law_band"]:
        print(
            f"  note: more than {100 * s['law_band']:.0f} % from the laws, which are those of "
            "glass beads in a narrow channel (scenes/glass-bead-collapse.toml reproduces them; "
            "docs/model.md section 13)"
        )
    if s["reached_domain_end"]:
        print("  note: the front reached the end of the bed: raise [scenario] domain_length")
    pictures = "" if no_plot else ", final.png, animation.gif"
    print(f"  results in {out}/ (case/, front.csv, deposit.csv, summary.json{pictures})")


def cmd_doctor(args: argparse.Namespace) -> int:
    from fricoll.cli.doctor import doctor

    return doctor(clean=args.clean, as_json=args.json)


def add_commands(sub: argparse._SubParsersAction, argv: list[str] | None = None) -> None:
    """Register the OpenFOAM sub-commands on the CLI's sub-parser set."""
    r = sub.add_parser("run", help="run a scene with OpenFOAM and validate it against theory")
    r.add_argument("scene", nargs="?", help="scene TOML file (default: the embedded scene)")
    r.add_argument("--out", metavar="DIR", help="output folder (default fricoll-out/<name>)")
    r.add_argument("--cells", type=int, help="override [mesh] cells")
    r.add_argument("--grading", type=float, help="override [mesh] grading (top/bed cell height)")
    r.add_argument("--json", action="store_true", help="print the summary as JSON")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--no-plot", action="store_true", help="skip profile.png / section.png")
    r.add_argument(
        "--vtk",
        action="store_true",
        help="also write VTK (case/VTK/, checked with meshio) and column.png",
    )
    r.add_argument(
        "--timeout",
        type=float,
        metavar="SECONDS",
        help="stop simpleFoam after this much wall time (the case is kept under failed/)",
    )
    r.add_argument(
        "--owner",
        metavar="USER",
        help="as root: hand the results to USER (default: the sudo caller, else root)",
    )
    r.add_argument(
        "--parallel",
        type=int,
        default=1,
        metavar="N",
        help="cross-sections and scenarios: decomposePar, mpirun -np N, reconstructPar",
    )
    r.add_argument(
        "--resume",
        action="store_true",
        help="scenarios: continue the newest stopped run of this case kept under "
        "OUT/failed/ from its last written frame",
    )
    r.set_defaults(func=cmd_run)

    d = sub.add_parser(
        "doctor", help="check every file, program and account a run needs, and say how to fix"
    )
    d.add_argument(
        "--clean", action="store_true", help="also remove work folders left by crashed runs"
    )
    d.add_argument("--json", action="store_true", help="print the checks as JSON")
    d.set_defaults(func=cmd_doctor)

    # The studies import pandas, scipy and their own packages (0.2 s): a study's real parser is
    # built only when the command line names it; otherwise a stub lists it in --help.
    wanted = _command_word(argv)
    for name, (module, help_text) in STUDIES.items():
        if name == wanted:
            import importlib

            importlib.import_module(module).register(sub)
        else:
            sub.add_parser(name, help=help_text, add_help=False)


#: the study commands: the module whose ``register(sub)`` builds the real parser, and the
#: one-line help of the stub shown in ``fricoll --help``
STUDIES = {
    "bench": ("fricoll.studies.bench", "benchmark run time against error (docs/benchmarks.md)"),
    "stress": (
        "fricoll.studies.stress",
        "sweep that tries to break the solver (docs/stability.md)",
    ),
    "compare": (
        "fricoll.studies.compare",
        "run both closures at three depths and draw both discharge laws",
    ),
    "sweep": (
        "fricoll.studies.sweep",
        "run a scene over a grid or a sampled design of its keys, on Dask (docs/sweeps.md)",
    ),
    "fit": (
        "fricoll.studies.fit",
        "fit model constants to measured profiles, velocities or discharges (docs/calibration.md)",
    ),
    "export": (
        "fricoll.cli.export",
        "the depth-averaged basal resistance for shallow-flow models (Voellmy mu, xi; a table)",
    ),
}


def _command_word(argv: list[str] | None) -> str | None:
    """The sub-command named on the command line (the first word that is not an option)."""
    import sys

    words = sys.argv[1:] if argv is None else argv
    return next((w for w in words if not w.startswith("-")), None)


def _print_flume(name: str, s: dict[str, Any], out: Path, no_plot: bool) -> None:
    print(
        f"{name}: debris-flow surge, {s['release_volume_m3']:.3g} m^3 down "
        f"{s['channel_length_m']:g} m at {s['slope_deg']:g} deg onto a "
        f"{s['pad_slope_deg']:g} deg pad, "
        f"{s['simulated_time_s']:.4g} s simulated in {s['time_steps']} time steps on "
        f"{s['cells']} cells, {s['wall_time_s']:.1f} s (compiled: {s['compiled']}, max Courant "
        f"{s['max_courant']:.3g})"
    )
    arrivals = ", ".join(
        f"{g:g} m: " + (f"{t:.2f} s" if t is not None else "not reached")
        for g, t in zip(s["gauges_m"], s["front_arrival_s"], strict=True)
    )
    speed = s["front_speed_m_s"]
    print(
        f"  front arrival {arrivals}; front speed "
        + (f"{speed:.3g} m/s" if speed is not None else "n/a (fewer than two gauges reached)")
    )
    print(
        f"  runout on the pad {s['runout_m']:.3g} m beyond the slope break, deposit on the pad "
        f"{s['deposit_on_pad_m3']:.3g} m^3 (max {s['deposit_max_thickness_on_pad_m']:.3g} m "
        f"thick); suspension volume change {s['mass_rel_error']:.2e}"
    )
    if s["reached_domain_end"]:
        print("  note: grains reached the outlet at the pad's end: raise [scenario] pad_length")
    pictures = "" if no_plot else ", final.png, animation.gif"
    print(
        f"  results in {out}/ (case/, front.csv, deposit.csv, gauges.csv, history.csv, "
        f"summary.json{pictures})"
    )
