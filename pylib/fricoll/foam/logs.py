"""Reading OpenFOAM solver logs: the last ``Time = `` line of a ``log.<app>``.

One parser for every caller (the benchmark and the stability sweep read the iteration count of
a failed run here). A steady SIMPLE run prints ``Time = 1``, ``Time = 2``, ...: its last time is
the number of iterations done.
"""

from __future__ import annotations

from pathlib import Path

_PREFIX = "Time = "


def last_time(log: Path) -> str | None:
    """The value of the last ``Time = <t>`` line of ``log`` as written, or None when the file
    is missing or has no such line."""
    if not log.is_file():
        return None
    last = None
    with log.open(errors="replace") as fh:
        for line in fh:
            if line.startswith(_PREFIX):
                last = line[len(_PREFIX) :].strip()
    return last or None


def iterations(log: Path) -> int | None:
    """Iterations of a steady run: the last ``Time = `` value as an integer (None: no line, or
    a value that is not a number)."""
    t = last_time(log)
    if t is None:
        return None
    try:
        return int(float(t))
    except ValueError:
        return None
