"""`fricoll stress`: stability sweep that tries to break the solver (being written)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``stress`` sub-command (module under construction)."""
    p = sub.add_parser("stress", help="stability sweep that tries to break the solver")
    p.set_defaults(func=lambda args: (_ for _ in ()).throw(NotImplementedError("stress")))
