"""OpenFOAM-backed sub-commands of the CLI (run, bench, stress, compare, doctor)."""

from __future__ import annotations

import argparse


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the OpenFOAM sub-commands on the CLI's sub-parser set."""
