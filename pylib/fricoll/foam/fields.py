"""Read OpenFOAM ASCII output at full precision (pyvista's reader returns float32).

Only what the 1-D column needs: the latest time folder, a ``volVectorField`` internal field, and
the mesh points (from which the cell-face heights follow).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from fricoll.base.errors import FricollError

_NUMBER_DIR = re.compile(r"^[0-9.eE+-]+$")


def time_dirs(case: Path) -> list[tuple[float, Path]]:
    """Time folders of ``case``, sorted by time (the initial ``0`` included)."""
    out = []
    for p in case.iterdir():
        if p.is_dir() and _NUMBER_DIR.match(p.name):
            try:
                out.append((float(p.name), p))
            except ValueError:
                continue
    return sorted(out)


def latest_time(case: Path) -> Path:
    dirs = time_dirs(case)
    if not dirs:
        raise FricollError(f"{case}: no time folders")
    return dirs[-1][1]


def _list_body(text: str, after: int, what: str, path: Path) -> tuple[int, str]:
    """Count and text inside the parentheses of the ASCII list that starts after ``after``."""
    m = re.compile(r"\s*(\d+)\s*\(").match(text, after)
    if m is None:
        raise FricollError(f"{path}: cannot find the {what} list")
    n = int(m.group(1))
    depth, i = 1, m.end()
    start = i
    while depth:
        c = text[i]
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        i += 1
    return n, text[start : i - 1]


def read_vector_field(path: Path) -> np.ndarray:
    """Internal field of a volVectorField file as an (n, 3) float64 array."""
    text = path.read_text()
    m = re.search(r"internalField\s+(uniform|nonuniform)", text)
    if m is None:
        raise FricollError(f"{path}: no internalField")
    if m.group(1) == "uniform":
        u = re.match(r"\s*\(([^)]*)\)", text[m.end() :])
        if u is None:
            raise FricollError(f"{path}: cannot parse uniform internalField")
        return np.array([[float(v) for v in u.group(1).split()]])
    lm = re.compile(r"\s*List<vector>").match(text, m.end())
    if lm is None:
        raise FricollError(f"{path}: internalField is not a List<vector>")
    n, body = _list_body(text, lm.end(), "internalField", path)
    values = np.array(body.replace("(", " ").replace(")", " ").split(), dtype=float)
    if values.size != 3 * n:
        raise FricollError(f"{path}: expected {n} vectors, read {values.size / 3:g}")
    if not np.all(np.isfinite(values)):
        raise FricollError(f"{path}: internalField holds NaN or infinite values")
    return values.reshape(n, 3)


def read_points(case: Path) -> np.ndarray:
    """Mesh points (constant/polyMesh/points) as an (n, 3) float64 array."""
    path = case / "constant" / "polyMesh" / "points"
    text = path.read_text()
    header_end = text.index("}", text.index("FoamFile")) + 1
    n, body = _list_body(text, header_end + _skip_comments(text[header_end:]), "points", path)
    values = np.array(body.replace("(", " ").replace(")", " ").split(), dtype=float)
    return values.reshape(n, 3)


def _skip_comments(s: str) -> int:
    """Offset past leading whitespace and // or /* */ comments."""
    i = 0
    while True:
        while i < len(s) and s[i].isspace():
            i += 1
        if s.startswith("//", i):
            i = s.index("\n", i) + 1
        elif s.startswith("/*", i):
            i = s.index("*/", i) + 2
        else:
            return i


def face_heights(case: Path) -> np.ndarray:
    """Distinct y of the column's mesh points: the cell faces from bed to surface [m]."""
    y = np.unique(np.round(read_points(case)[:, 1], 15))
    return y
