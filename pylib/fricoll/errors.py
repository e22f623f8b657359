"""Exceptions raised by fricoll, each carrying what a user needs to fix the input or the run."""

from __future__ import annotations

from pathlib import Path


class FricollError(Exception):
    """Base class: a message meant for the user, printed by the CLI without a traceback."""


class SceneError(FricollError, ValueError):
    """A scene file that cannot describe a valid steady flow.

    ``problems`` lists one line per offending key: file, key, value, allowed range, reason.
    """

    def __init__(self, source: str, problems: list[str]):
        self.source = source
        self.problems = list(problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"invalid scene {source}:\n{lines}")


class BoundaryLayerError(FricollError):
    """The free-surface boundary-layer equations have no root for the requested input."""


class OpenFOAMNotFound(FricollError):
    """OpenFOAM, its headers or the solver account are not installed (run the setup script)."""


class SolverError(FricollError):
    """An OpenFOAM application failed or diverged; the case directory is kept."""

    def __init__(self, cause: str, command: list[str], case: Path, log: Path | None, tail: str,
                 returncode: int | None = None):
        self.cause = cause
        self.command = command
        self.case = case
        self.log = log
        self.tail = tail
        self.returncode = returncode
        status = "" if returncode is None else f" (exit status {returncode})"
        super().__init__(
            f"{cause}{status}\n  command: {' '.join(command)}\n  case kept at: {case}\n"
            f"  log: {log}\n  last lines of the log:\n{_indent(tail)}"
        )


def _indent(text: str) -> str:
    return "\n".join("    " + line for line in text.rstrip().splitlines())

