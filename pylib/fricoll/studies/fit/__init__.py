"""``fricoll fit``: calibrate model constants against measured profiles, mean velocities or
discharges (docs/calibration.md).

Modules: :mod:`.data` (reading and checking DATA.csv), :mod:`.keys` (which constants, their
bounds), :mod:`.forward` (the analytic and in-process forward models), :mod:`.lsq` (least squares,
covariance, identifiability), :mod:`.report` (fit.json, residuals.png, the summary),
:mod:`.check` (the OpenFOAM run of the fitted scene), :mod:`.calibrate` (all of it in order).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fricoll.studies.fit.forward import FORWARD_MODELS, SECTION_CELLS
from fricoll.studies.fit.lsq import MAX_REL_STD, NOISE_MODELS


def cmd_fit(args: argparse.Namespace) -> int:
    from fricoll.api import load_scene
    from fricoll.studies.fit.calibrate import fit
    from fricoll.studies.fit.report import summary_lines

    scene = load_scene(args.scene)
    if args.timeout is not None and not args.timeout > 0:
        raise ValueError(f"--timeout {args.timeout:g}: a wall-clock limit in seconds, > 0")
    out = Path(args.out or f"fricoll-out/fit-{scene.name}")
    doc = fit(
        scene,
        args.data,
        args.fit,
        out,
        check=not args.no_check,
        noise=args.noise,
        max_rel_std=args.max_rel_std,
        section_cells=args.section_cells,
        timeout_s=args.timeout,
        forward=args.forward,
    )
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print("\n".join(summary_lines(doc)))
    failed = doc["check"]["status"] == "failed" or not doc["fitted_scene"]["valid"]
    if failed:
        print("fricoll: the fit is written, but see the lines above", file=sys.stderr)
    return 1 if failed else 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``fit`` sub-command."""
    p = sub.add_parser(
        "fit",
        help="fit model constants to measured profiles, velocities or discharges "
        "(docs/calibration.md)",
        description="Fit constants of SCENE's closure to DATA.csv (a profile y_m, u_m_s; or "
        "depth_m with mean_velocity_m_s, discharge_m2_s or, in a section, discharge_m3_s; "
        "optional slope_deg, depth_m and an uncertainty column sigma or *_std_*). Writes "
        "DIR/fit.json, fitted.toml, residuals.png and check/ (one OpenFOAM run).",
    )
    p.add_argument("scene", help="scene TOML file or example name (the constants to start from)")
    p.add_argument("data", metavar="DATA.csv", help="the measurements (docs/calibration.md)")
    p.add_argument(
        "--fit",
        required=True,
        metavar="KEYS",
        help="comma-separated constants, e.g. model.A,model.friction_coefficient",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default fricoll-out/fit-NAME)")
    p.add_argument(
        "--no-check", action="store_true", help="skip the OpenFOAM run of the fitted scene"
    )
    p.add_argument("--json", action="store_true", help="print fit.json")
    p.add_argument(
        "--noise",
        choices=NOISE_MODELS,
        default="absolute",
        help="without an uncertainty column: equal absolute (default) or equal relative "
        "uncertainty of every row, its size estimated from the residuals",
    )
    p.add_argument(
        "--max-rel-std",
        type=float,
        default=MAX_REL_STD,
        metavar="R",
        help=f"a constant whose std/value exceeds R is reported as not pinned (default "
        f"{MAX_REL_STD:g})",
    )
    p.add_argument(
        "--forward",
        choices=FORWARD_MODELS,
        default="analytic",
        help="the infinitely wide channel: the analytic steady state (default, eqs 30-31) or "
        "the in-process column with the fluid's viscous stress, as OpenFOAM solves it",
    )
    p.add_argument(
        "--section-cells",
        type=int,
        default=SECTION_CELLS,
        metavar="N",
        help=f"cross-sections: cells across the half width and the depth of the in-process "
        f"forward model (default {SECTION_CELLS}, refined twice)",
    )
    p.add_argument(
        "--timeout", type=float, metavar="SECONDS", help="wall-clock limit of the check's solver"
    )
    p.set_defaults(func=cmd_fit)
