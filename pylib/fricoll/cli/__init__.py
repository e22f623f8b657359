"""The ``fricoll`` command line (top wing: it may import every other wing)."""

from fricoll.cli.main import main

__all__ = ["main"]
