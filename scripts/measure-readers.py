#!/usr/bin/env python3
"""Measure the OpenFOAM field readers fricoll could use (docs/model.md, "Libraries").

Usage: measure-readers.py ASCII_CASE BINARY_CASE TIME [--foamlib PATH]
Reads TIME/U of both cases with fricoll's reader, PyFoam's ParsedParameterFile and foamlib
(if importable, e.g. from a --target install at PATH); prints the best-of-20 time of each and
whether the values equal the binary file's doubles bit for bit.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np


def best(fn, n: int = 20) -> tuple[float, object]:
    t_best, out = float("inf"), None
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def main() -> None:
    ascii_case, binary_case, tname = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
    if "--foamlib" in sys.argv:
        sys.path.insert(0, sys.argv[sys.argv.index("--foamlib") + 1])
    from fricoll.foam.fields import read_vector_field

    exact = read_vector_field(binary_case / tname / "U")
    readers = {"fricoll.foam.fields": lambda p: read_vector_field(p)}

    def pyfoam(p: Path) -> np.ndarray:
        from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

        f = ParsedParameterFile(str(p), listLengthUnparsed=10**9)
        return np.array([list(v) for v in f["internalField"].val], dtype=float)

    readers["PyFoam ParsedParameterFile"] = pyfoam
    try:
        from foamlib import FoamFieldFile

        readers["foamlib FoamFieldFile"] = lambda p: np.asarray(
            FoamFieldFile(p).internal_field, dtype=float
        )
    except ImportError:
        pass
    print(f"{'reader':<28} {'format':<7} {'best of 20 [ms]':>16}  exact float64")
    for name, fn in readers.items():
        for fmt, case in (("ascii", ascii_case), ("binary", binary_case)):
            try:
                t, u = best(lambda fn=fn, case=case: fn(case / tname / "U"))
                ok = np.array_equal(np.asarray(u, dtype=float).reshape(exact.shape), exact)
                print(f"{name:<28} {fmt:<7} {1e3 * t:>16.2f}  {ok}")
            except Exception as exc:  # a reader that cannot read the format
                print(f"{name:<28} {fmt:<7} {'fails':>16}  {type(exc).__name__}: {exc}"[:120])


if __name__ == "__main__":
    main()
