"""Command line: ``fricoll theory | run | doctor`` and the studies
``bench | stress | compare | sweep | fit | export``.

Heavy libraries (matplotlib, pyvista, pandas) are imported inside the commands that use them, so
``fricoll --help`` answers at once. Errors meant for the user are printed without a traceback and
give exit status 2 (bad input) or 1 (failed run); anything else is reported in one line as an
internal error (70). SIGTERM and SIGHUP stop a command like Ctrl-C (exit 128 + signal number),
a closed output pipe ends it quietly (141).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import traceback
from pathlib import Path
from typing import Any

from fricoll import __version__
from fricoll.base import stop_signals
from fricoll.base.errors import FricollError, Interrupted, SceneError
from fricoll.base.jsonout import json_safe
from fricoll.core.scene import Scene, default_scene


def _scene(arg: str | None) -> Scene:
    """The embedded default scene, a TOML path, or the name of a shipped example."""
    if arg is None:
        return default_scene()
    from fricoll.api import load_scene as load_any

    return load_any(arg)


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

    if scene.model.closure not in ("frictional-collisional", "mu-i"):
        raise ValueError(
            f"--composite: the collisional free-surface layer (the paper's appendix) is a "
            f"granular one; [model] closure = {scene.model.closure!r} has none"
        )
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


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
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

    add_commands(sub, argv)
    return ap


EXIT_INTERNAL = 70  #: EX_SOFTWARE (sysexits.h): a bug in fricoll, not in the input
EXIT_BROKEN_PIPE = 128 + signal.SIGPIPE  #: 141, as a shell reports a process killed by SIGPIPE
HANDLED_SIGNALS = stop_signals.HANDLED_SIGNALS  #: handled like Ctrl-C (SIGINT)


def _say(text: str) -> None:
    """Print to stderr, never raising (stderr itself may be a closed pipe)."""
    with contextlib.suppress(OSError, ValueError):
        print(text, file=sys.stderr, flush=True)


def _install_signal_handlers() -> dict[int, Any]:
    """SIGTERM and SIGHUP raise Interrupted; returns the previous handlers to restore."""
    return stop_signals.install()


def _restore_signal_handlers(previous: dict[int, Any]) -> None:
    stop_signals.restore(previous)


def _silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the interpreter's final flush is
    quiet (the recipe of the Python docs, "Note on SIGPIPE")."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # e.g. a captured stdout without a file
        pass


def _notes(exc: BaseException) -> str:
    """The notes a run attached on its way out (e.g. "case kept at: ..."), one per line."""
    return "".join(f"\n  {n}" for n in getattr(exc, "__notes__", ()))


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 failed run, 2 bad input, 70 internal
    error, 128 + n stopped by signal n: 130 Ctrl-C, 143 SIGTERM, 129 SIGHUP, 141 closed pipe).

    No traceback is shown unless FRICOLL_DEBUG=1. The signal handlers installed here are
    restored before it returns.
    """
    previous = _install_signal_handlers()
    try:
        return _main(argv)
    except BrokenPipeError:  # stdout closed by the reader (``fricoll theory | head -1``)
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except Interrupted as exc:
        _say(f"fricoll: interrupted by {_signal_name(exc.signum)}{_notes(exc)}")
        return 128 + exc.signum
    except KeyboardInterrupt as exc:
        _say(f"fricoll: interrupted{_notes(exc)}")
        return 128 + signal.SIGINT
    finally:
        _restore_signal_handlers(previous)


def _main(argv: list[str] | None) -> int:
    args = build_parser(argv).parse_args(argv)
    try:
        status = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, inside the handlers below
        return status
    except SceneError as exc:
        _say(f"fricoll: error: {exc}")
        return 2
    except FricollError as exc:
        _say(f"fricoll: error: {exc}")
        return 1
    except (KeyboardInterrupt, BrokenPipeError):
        raise
    except ValueError as exc:
        _say(f"fricoll: error: {exc}")
        return 2
    except OSError as exc:  # e.g. an output path (--profile) that cannot be written
        _say(f"fricoll: error: {exc}")
        return 1
    except Exception as exc:  # a bug: one line, the traceback only on request
        _say(f"fricoll: internal error: {type(exc).__name__}: {exc}")
        if os.environ.get("FRICOLL_DEBUG") == "1":
            _say(traceback.format_exc().rstrip("\n"))
        else:
            _say(
                "fricoll: this is a bug in fricoll; please report it with the command and the "
                "scene (FRICOLL_DEBUG=1 shows the traceback)"
            )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
