"""Exceptions raised by fricoll, each carrying what a user needs to fix the input or the run."""

from __future__ import annotations

import re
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

    def __init__(
        self,
        cause: str,
        command: list[str],
        case: Path,
        log: Path | None,
        tail: str,
        returncode: int | None = None,
    ):
        self.cause = cause
        self.command = command
        self.case = case
        self.log = log
        self.tail = tail
        self.returncode = returncode
        super().__init__(cause)

    def moved(self, case: Path) -> SolverError:
        """The same error for a case that was copied to ``case``."""
        log = case / self.log.name if self.log is not None else None
        return SolverError(self.cause, self.command, case, log, self.tail, self.returncode)

    def __str__(self) -> str:
        status = "" if self.returncode is None else f" (exit status {self.returncode})"
        return (
            f"{self.cause}{status}\n  command: {shown_command(self.command)}\n"
            f"  case kept at: {self.case}\n  log: {self.log}\n"
            f"  last lines of the log:\n{_indent(self.tail)}"
        )


_ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")


def shown_command(command: list[str]) -> str:
    """``command`` for a message: a run of ``NAME=value`` environment assignments (OpenFOAM's
    environment, handed to ``env -i``: some 50 of them) shown as their count."""
    out: list[str] = []
    run = 0
    for word in [*command, ""]:
        if word and _ASSIGNMENT.match(word):
            run += 1
            continue
        if run:
            out.append(f"[{run} OpenFOAM environment variable{'s' if run > 1 else ''}]")
            run = 0
        if word:
            out.append(word)
    return " ".join(out)


def _indent(text: str) -> str:
    return "\n".join("    " + line for line in text.rstrip().splitlines())


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal (SIGTERM, SIGHUP); handled like Ctrl-C (SIGINT).

    The CLI installs handlers that raise it, so every cleanup that runs for Ctrl-C runs for
    these too; its exit status is 128 + ``signum``.
    """

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"stopped by signal {signum}")
