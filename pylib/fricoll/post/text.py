"""The one number formatter of fricoll's reports and printed summaries."""

from __future__ import annotations

import math
from typing import Any


def fmt(v: Any, spec: str = ".2e", missing: str = "-") -> str:
    """``v`` formatted with ``spec``, or ``missing`` when it is not a finite number."""
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return missing
    return format(v, spec)
