"""Where a sweep keeps each point, and how it knows a point is already done.

A point's results live in ``DIR/runs/<key>/``, the ``--out`` of its ``fricoll run``. The key
is a sha256 of the point's scene (every resolved key but its name, as JSON with sorted keys) and
of the code version (:func:`code_version`: the package version, the sha1 of the coded
granular stress's C++, and a sha1 of the case templates), so a changed scene or a changed code
is a new folder and never reads an old result.

A point is done when ``DIR/runs/<key>/point.json`` exists: its worker writes it after the run
returned, through a temporary file renamed into place (:func:`write_record`), so a run stopped
half-way (Ctrl-C, a killed worker, a full disk) has no ``point.json`` and runs again; a run
whose solver failed has one with ``status: failed`` (its case is kept under ``failed/``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

from fricoll.core.scene import Scene

RECORD = "point.json"
RUNS = "runs"
KEY_CHARS = 20  #: hex digits of the key in the folder name (80 bits)


@lru_cache(maxsize=1)
def code_version() -> str:
    """``fricoll <version>; C++ <sha1>; templates <sha1>``: what a cached result depends on
    besides its scene."""
    from fricoll import __version__
    from fricoll.base.resources import foamcase_dir
    from fricoll.foam.case import coded_source

    h = hashlib.sha1()
    root = foamcase_dir()
    for p in sorted(root.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
    return f"fricoll {__version__}; C++ {coded_source().sha1}; templates {h.hexdigest()}"


def scene_content(scene: Scene) -> dict[str, Any]:
    """The scene's resolved keys without its name (two names for one scene are one result)."""
    data = scene.to_dict()
    data.pop("name", None)
    return data


def point_key(scene: Scene, code: str) -> str:
    """The cache key of one point: sha256 of its scene content and the code version."""
    text = json.dumps({"scene": scene_content(scene), "code": code}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_CHARS]


def point_dir(out: Path, key: str) -> Path:
    return out / RUNS / key


def read_record(out: Path, key: str) -> dict[str, Any] | None:
    """The finished point's record, or None (not run, stopped half-way, or unreadable)."""
    path = point_dir(out, key) / RECORD
    try:
        with path.open() as fh:
            record = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("key") != key or "status" not in record:
        return None
    return record


def write_record(directory: Path, record: dict[str, Any]) -> Path:
    """Write ``point.json`` into ``directory`` whole or not at all (temporary file, fsync,
    rename)."""
    directory.mkdir(parents=True, exist_ok=True)
    tmp = directory / f".{RECORD}.{os.getpid()}.{os.urandom(3).hex()}"
    try:
        with tmp.open("x") as fh:
            json.dump(record, fh, indent=1, default=str)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, directory / RECORD)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    return directory / RECORD


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """``path`` replaced by ``data`` whole (a reader sees the old file or the new one)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{os.urandom(3).hex()}")
    try:
        with tmp.open("xb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
