"""Measurements a fit is made against: reading and checking ``DATA.csv``.

Three kinds, told apart by their columns (SI units, one measurement a row):

* ``profile``: ``y_m`` (height above the bed) and ``u_m_s`` (velocity), optional ``depth_m``
  (else the scene's depth) and ``u_std_m_s``;
* ``mean_velocity``: ``depth_m`` and ``mean_velocity_m_s`` (q/h, or Q/area in a section),
  optional ``mean_velocity_std_m_s``;
* ``discharge``: ``depth_m`` and ``discharge_m2_s`` (per unit width; in a section Q over the
  surface width), optional ``discharge_std_m2_s``; or, in a section, ``discharge_m3_s`` (Q)
  with ``discharge_std_m3_s``.

Every kind may carry ``slope_deg`` (else the scene's slope: a flume series at several slopes)
and ``sigma`` (the standard uncertainty of the measured value, in its unit, instead of the
named ``*_std_*`` column). Lines starting with ``#`` are comments.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fricoll.core.scene import Scene
from fricoll.core.theory import FloatArray

MAX_DATA_BYTES = 16 << 20  #: a DATA.csv is at most 16 MiB (a flume series is a few kB)

#: kind -> (measured column, its uncertainty column, unit, the quantity in words)
MEASURED: dict[str, tuple[str, str, str, str]] = {
    "u_m_s": ("profile", "u_std_m_s", "m/s", "velocity u(y)"),
    "mean_velocity_m_s": ("mean_velocity", "mean_velocity_std_m_s", "m/s", "mean velocity"),
    "discharge_m2_s": ("discharge", "discharge_std_m2_s", "m^2/s", "discharge per unit width"),
    "discharge_m3_s": ("discharge", "discharge_std_m3_s", "m^3/s", "discharge Q"),
}
KNOWN = {"y_m", "depth_m", "slope_deg", "sigma"} | set(MEASURED) | {v[1] for v in MEASURED.values()}


@dataclass(frozen=True)
class FitData:
    """Checked measurements: one entry per row, scene values filled in (SI units)."""

    source: str  #: the file, as shown in messages
    kind: str  #: profile | mean_velocity | discharge
    column: str  #: the measured column (``u_m_s``, ``discharge_m2_s``, ...)
    unit: str  #: its unit
    value: FloatArray  #: the measured values
    depth_m: FloatArray  #: flow depth of each row [m]
    slope_deg: FloatArray  #: slope of each row [deg]
    y_m: FloatArray | None  #: profile heights above the bed [m] (profiles only)
    sigma: FloatArray | None  #: given standard uncertainties (None: estimate from residuals)
    sigma_column: str | None  #: where ``sigma`` came from
    ignored_columns: tuple[str, ...]  #: columns fricoll does not read

    @property
    def n(self) -> int:
        return int(self.value.size)

    @property
    def abscissa(self) -> FloatArray:
        """What the data are plotted against: y for a profile, the depth otherwise [m]."""
        return self.y_m if self.y_m is not None else self.depth_m

    @property
    def several_slopes(self) -> bool:
        return bool(np.unique(self.slope_deg).size > 1)


def _bad(source: str, what: str, value: object, allowed: str, why: str) -> ValueError:
    return ValueError(f"{source}: {what} = {value}: allowed {allowed} ({why})")


def read_data(path: str | Path, scene: Scene) -> FitData:
    """Read and check ``path`` against ``scene`` (its depth and slope fill missing columns).

    Raises ValueError naming the file, the row, the column, the value, what is allowed and why.
    """
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise ValueError(f"{src}: no such data file (a CSV with a header line)")
    if p.stat().st_size > MAX_DATA_BYTES:
        raise ValueError(f"{src}: larger than {MAX_DATA_BYTES >> 20} MiB: not a measurement table")
    text = p.read_text(encoding="utf-8-sig", errors="replace")  # -sig: a spreadsheet's BOM
    lines = [(i, ln) for i, ln in enumerate(text.splitlines(), 1) if ln.strip()]
    lines = [(i, ln) for i, ln in lines if not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{src}: empty: expected a header line and one row per measurement")
    rows = list(csv.reader(ln for _, ln in lines))
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise ValueError(f"{src}: column {dup[0]!r} appears twice in the header")
    measured = [c for c in header if c in MEASURED]
    kinds = (
        " y_m, u_m_s (a profile); depth_m, mean_velocity_m_s; depth_m, discharge_m2_s "
        "(or discharge_m3_s in a section)"
    )
    if len(measured) != 1:
        found = ", ".join(measured) if measured else "none"
        raise ValueError(
            f"{src}: measured columns: {found}; allowed exactly one of {', '.join(MEASURED)} "
            f"(one kind of measurement a file; the kinds are{kinds})"
        )
    column = measured[0]
    kind, std_col, unit, _ = MEASURED[column]
    need = ["y_m", column] if kind == "profile" else ["depth_m", column]
    missing = [c for c in need if c not in header]
    if missing:
        raise ValueError(
            f"{src}: missing column {missing[0]!r}: a {kind.replace('_', ' ')} table needs "
            f"{', '.join(need)} (the kinds are{kinds})"
        )
    if kind != "profile" and "y_m" in header:
        raise ValueError(
            f"{src}: column 'y_m' with {column!r}: a height in the flow belongs to a velocity "
            "profile (y_m, u_m_s); depth tables give depth_m"
        )
    if std_col in header and "sigma" in header:
        raise ValueError(f"{src}: both {std_col!r} and 'sigma': give one uncertainty column")
    table: dict[str, list[float]] = {c: [] for c in header}
    for (lineno, _), row in zip(lines[1:], rows[1:], strict=True):
        if len(row) != len(header):
            raise ValueError(
                f"{src}: line {lineno}: {len(row)} fields, the header has {len(header)}"
            )
        for name, cell in zip(header, row, strict=True):
            if name not in KNOWN:
                continue
            try:
                v = float(cell)
            except ValueError:
                raise _bad(
                    src, f"line {lineno}, {name}", repr(cell.strip()), "a number", "SI units"
                ) from None
            if not math.isfinite(v):
                raise _bad(
                    src,
                    f"line {lineno}, {name}",
                    cell.strip(),
                    "a finite number",
                    "a missing or infinite measurement cannot be fitted: remove the row",
                )
            table[name].append(v)
    n = len(rows) - 1
    if n < 2:
        raise ValueError(f"{src}: {n} data rows: allowed at least 2 (and more than the constants)")
    lineno_of = [ln for ln, _ in lines[1:]]
    arr = {c: np.asarray(v, dtype=float) for c, v in table.items() if c in KNOWN}

    def check(name: str, ok: np.ndarray, allowed: str, why: str) -> None:
        bad = np.flatnonzero(~ok)
        if bad.size:
            i = int(bad[0])
            raise _bad(src, f"line {lineno_of[i]}, {name}", f"{arr[name][i]:g}", allowed, why)

    chan = scene.channel
    if "depth_m" in arr:
        check("depth_m", arr["depth_m"] > 0, "> 0 m", "a flow depth is positive")
    depth = arr.get("depth_m", np.full(n, chan.depth))
    slope = arr.get("slope_deg", np.full(n, chan.slope))
    if "slope_deg" in arr:
        check("slope_deg", (slope > 0) & (slope < 90), "(0, 90) deg", "a slope down an incline")
    y = arr.get("y_m")
    if y is not None:
        check("y_m", y >= 0, ">= 0 m", "a height above the bed")
        check(
            "y_m",
            y < depth,
            "< the depth"
            + (" (column depth_m)" if "depth_m" in arr else f" h = {chan.depth:g} m (the scene)"),
            "a measurement inside the flow; the log profile (30) is singular at the surface",
        )
    value = arr[column]
    if kind == "discharge" or kind == "mean_velocity":
        check(column, value > 0, "> 0", "a steady flow down the slope moves")
    sig_name = std_col if std_col in arr else ("sigma" if "sigma" in arr else None)
    sigma = arr.get(sig_name) if sig_name else None
    if sigma is not None and sig_name is not None:
        check(sig_name, sigma > 0, f"> 0 {unit}", "a standard uncertainty is positive")
    if column == "discharge_m3_s" and not chan.is_section:
        raise ValueError(
            f"{src}: column 'discharge_m3_s' for the infinitely wide scene {scene.name}: "
            "allowed discharge_m2_s (per unit width); Q in m^3/s needs a cross-section "
            "([channel] width)"
        )
    return FitData(
        source=src,
        kind=kind,
        column=column,
        unit=unit,
        value=value,
        depth_m=depth,
        slope_deg=slope,
        y_m=y,
        sigma=sigma,
        sigma_column=sig_name,
        ignored_columns=tuple(c for c in header if c not in KNOWN),
    )
