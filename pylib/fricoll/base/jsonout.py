"""Output helpers shared by the commands: JSON-safe values, a description of the machine."""

from __future__ import annotations

import math
import os
import platform
import time
from pathlib import Path
from typing import Any


def json_safe(o: Any) -> Any:
    """``o`` with non-finite floats (invalid JSON) replaced by None, recursively."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: json_safe(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [json_safe(v) for v in o]
    return o


def machine_info() -> dict[str, Any]:
    """CPU model, core count, affinity, OS, kernel, Python and the UTC date of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    osname = platform.platform()
    try:
        for line in Path("/etc/os-release").read_text().splitlines():
            if line.startswith("PRETTY_NAME="):
                osname = line.split("=", 1)[1].strip('"')
    except OSError:
        pass
    try:
        affinity: list[int] = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        affinity = []
    return {
        "nproc": os.cpu_count(),
        "cpu_model": cpu,
        "os": osname,
        "kernel": platform.release(),
        "python": platform.python_version(),
        "cpu_affinity": affinity,
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
