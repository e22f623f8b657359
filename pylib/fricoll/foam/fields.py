"""Read OpenFOAM output at full precision, ASCII or binary (pyvista's reader gives float32).

What the cases need: the time folders, the internal field of a ``volScalarField`` or
``volVectorField``, and the mesh points (from which the column's face heights follow). Chosen
over PyFoam and foamlib by measurement (docs/model.md, "Libraries"): exact float64 values, both
formats, and the fastest of the three on a 640-cell column.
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


def function_object_rows(case: Path, name: str, file: str) -> tuple[np.ndarray, list[Path]]:
    """The rows (first column the time) a function object ``name`` wrote into ``file`` over
    every start of the run: ``postProcessing/<name>/<start time>/<file>``, one folder per start
    (``0`` first, then one per restart from a written time, as ``startFrom latestTime`` gives).
    Joined in time at each start time (the folder's name): the earlier starts' rows up to it,
    the later start's after it (the run that was stopped may have gone past the time it was
    restarted from, and a restart's steps land on other times than the first run's). Returns
    (the rows, the files read); raises FricollError when there is none or the columns differ.
    """
    root = case / "postProcessing" / name
    starts = (
        [(t, d / file) for t, d in time_dirs(root) if (d / file).is_file()] if root.is_dir() else []
    )
    files = [f for _, f in starts]
    if not files:
        raise FricollError(f"{root}/<start time>/{file}: missing (the {name} wrote nothing)")
    parts: list[np.ndarray] = []
    for start, path in starts:
        data = np.loadtxt(path, comments="#", ndmin=2)
        if parts:  # the restart's rows from its start time on, the earlier rows up to it
            cut = start * (1 + 1e-12)
            data = data[data[:, 0] > cut] if data.size else data
            parts = [q[q[:, 0] <= cut] for q in parts]
        if not data.size:
            continue
        if parts and data.shape[1] != parts[0].shape[1]:
            raise FricollError(
                f"{path}: {data.shape[1]} columns, {files[0]} has {parts[0].shape[1]} "
                "(the function object changed between restarts)"
            )
        parts.append(data)
    if not parts:
        return np.empty((0, 0)), files
    return np.concatenate(parts), files


_HEADER_FORMAT = re.compile(rb"FoamFile\s*\{[^}]*?\bformat\s+(ascii|binary)\s*;", re.S)
_ARCH = re.compile(rb'arch\s+"([^"]*)"')
_LIST_START = re.compile(rb"\s*(\d+)\s*\(")
_COMPONENTS = {b"scalar": 1, b"vector": 3}


def _format(raw: bytes, path: Path) -> str:
    """``ascii`` or ``binary`` from the FoamFile header; binary must be 64-bit scalars."""
    m = _HEADER_FORMAT.search(raw, 0, 4096)
    fmt = m.group(1).decode() if m else "ascii"
    if fmt == "binary":
        arch = _ARCH.search(raw, 0, 4096)
        if arch is not None and b"scalar=64" not in arch.group(1):
            raise FricollError(f"{path}: binary with {arch.group(1).decode()}: need scalar=64")
    return fmt


def _read_list(raw: bytes, pos: int, width: int, fmt: str, path: Path, what: str) -> np.ndarray:
    """The list ``N ( ... )`` that starts at ``pos``, as an (N, width) float64 array."""
    m = _LIST_START.match(raw, pos)
    if m is None:
        raise FricollError(f"{path}: cannot find the {what} list")
    n = int(m.group(1))
    if fmt == "binary":
        nbytes = 8 * width * n
        body = raw[m.end() : m.end() + nbytes]
        if len(body) != nbytes or raw[m.end() + nbytes : m.end() + nbytes + 1] != b")":
            raise FricollError(f"{path}: truncated binary {what} list ({n} x {width} doubles)")
        values = np.frombuffer(body, dtype="<f8").copy()
    else:
        # the list ends at the (n+1)-th ")" for vectors "(x y z)", the first for scalars; short
        # lists stand on one line ("3((0 0 0) (1 0 0) (2 0 0))"), long ones one value a line
        end = m.end() - 1
        for _ in range(n + 1 if width > 1 else 1):
            end = raw.find(b")", end + 1)
            if end < 0:
                raise FricollError(f"{path}: unterminated {what} list")
        values = np.array(raw[m.end() : end].replace(b"(", b" ").replace(b")", b" ").split(), float)
    if values.size != width * n:
        raise FricollError(f"{path}: expected {n} x {width} values, read {values.size}")
    if not np.all(np.isfinite(values)):
        raise FricollError(f"{path}: the {what} holds NaN or infinite values")
    return values.reshape(n, width) if width > 1 else values


def read_field(path: Path) -> np.ndarray:
    """Internal field of a vol{Scalar,Vector}Field file (ASCII or binary), float64: shape
    (n,) for scalars, (n, 3) for vectors; a uniform field gives one row."""
    raw = path.read_bytes()
    fmt = _format(raw, path)
    m = re.search(rb"internalField\s+(uniform|nonuniform)", raw)
    if m is None:
        raise FricollError(f"{path}: no internalField")
    if m.group(1) == b"uniform":
        u = re.compile(rb"\s*\(?([^;)]*)\)?\s*;").match(raw, m.end())
        if u is None:
            raise FricollError(f"{path}: cannot parse uniform internalField")
        return np.array([[float(v) for v in u.group(1).split()]])
    lm = re.compile(rb"\s*List<(scalar|vector)>").match(raw, m.end())
    if lm is None:
        raise FricollError(f"{path}: internalField is not a List<scalar> or List<vector>")
    return _read_list(raw, lm.end(), _COMPONENTS[lm.group(1)], fmt, path, "internalField")


def read_vector_field(path: Path) -> np.ndarray:
    """Internal field of a volVectorField file as an (n, 3) float64 array."""
    values = read_field(path)
    if values.ndim != 2 or values.shape[1] != 3:
        raise FricollError(f"{path}: not a vector field")
    return values


def read_points(case: Path) -> np.ndarray:
    """Mesh points (constant/polyMesh/points, ASCII or binary) as an (n, 3) float64 array."""
    path = case / "constant" / "polyMesh" / "points"
    raw = path.read_bytes()
    fmt = _format(raw, path)
    header_end = raw.index(b"}", raw.index(b"FoamFile")) + 1
    return _read_list(raw, header_end + _skip_comments(raw[header_end:]), 3, fmt, path, "points")


def _skip_comments(s: bytes) -> int:
    """Offset past leading whitespace and // or /* */ comments."""
    i = 0
    while True:
        while i < len(s) and s[i : i + 1].isspace():
            i += 1
        if s.startswith(b"//", i):
            i = s.index(b"\n", i) + 1
        elif s.startswith(b"/*", i):
            i = s.index(b"*/", i) + 2
        else:
            return i


def face_heights(case: Path) -> np.ndarray:
    """Distinct y of the column's mesh points: the cell faces from bed to surface [m]."""
    y = np.unique(np.round(read_points(case)[:, 1], 15))
    return y
