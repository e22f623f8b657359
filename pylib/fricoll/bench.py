"""`fricoll bench`: run time against error: refinement series and solver settings (being written)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` sub-command (module under construction)."""
    p = sub.add_parser("bench", help="run time against error: refinement series and solver settings")
    p.set_defaults(func=lambda args: (_ for _ in ()).throw(NotImplementedError("bench")))
