"""``fricoll sweep``: many real runs of one scene, on dask.distributed, as one tidy table.

Modules, one job each: :mod:`.design` the ``--vary`` axes and sampled designs, :mod:`.cache`
the point folders and keys, :mod:`.point` one run on a worker, :mod:`.engine` Dask and the
points' fate, :mod:`.table` results.parquet / .csv, :mod:`.analyse` the numbers a table
gives (rating-curve exponents, the sidewall ratio, the sensitivity), :mod:`.figures` the four
pictures, :mod:`.command` the command line. docs/sweeps.md is the user's account.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fricoll sweep`` to the CLI."""
    from fricoll.studies.sweep.command import register as add

    add(sub)
