"""Where fricoll's data folders are: inside the installed package, or beside it in a checkout.

A wheel carries ``foamcase/`` (the case template and the C++ of the coded sources) and
``scenes/`` (the example scenes) as ``fricoll/foamcase`` and ``fricoll/scenes``; an editable
install or a plain checkout finds them at the top of the repository. ``FRICOLL_FOAMCASE``
overrides the case folder (the benchmark uses it for variants of the C++).
"""

from __future__ import annotations

import os
from pathlib import Path

from fricoll.base.errors import FricollError

_PACKAGE = Path(__file__).resolve().parents[1]  # .../fricoll
_CHECKOUT = _PACKAGE.parents[1]  # .../<repo> when the package lives in <repo>/pylib/fricoll
DEFAULT_SCENE = "glass-beads-water"


def data_dir(name: str) -> Path:
    """The data folder ``name`` (``foamcase`` or ``scenes``); raise with a fix if missing."""
    if name == "foamcase" and os.environ.get("FRICOLL_FOAMCASE"):
        return Path(os.environ["FRICOLL_FOAMCASE"])
    for candidate in (_PACKAGE / name, _CHECKOUT / name):
        if candidate.is_dir():
            return candidate
    raise FricollError(
        f"fricoll's data folder {name!r} is missing (looked in {_PACKAGE / name} and "
        f"{_CHECKOUT / name}): reinstall fricoll (pip install fricoll or pip install -e .)"
    )


def foamcase_dir() -> Path:
    """The case template and C++ folder."""
    return data_dir("foamcase")


def example_scenes() -> dict[str, Path]:
    """The shipped example scenes by name (file stem)."""
    return {p.stem: p for p in sorted(data_dir("scenes").glob("*.toml"))}
