"""Continue a stopped interFoam scenario from its last written frame (``fricoll run --resume``).

A scenario run that was stopped (Ctrl-C, SIGTERM, ``--timeout``, a killed process) keeps its
case under ``OUT/failed/<stamp>/case``. Resuming writes the scene's case afresh, checks that the
kept case is the same case (every file of ``system/``, ``constant/`` and ``0.orig/`` byte for
byte, but ``startFrom``), brings in its written frames up to the last complete one, its
``postProcessing/`` records and its solver logs, and lets interFoam go on from there
(``startFrom latestTime``, the time step that frame's ``uniform/time`` holds).

What comes from the kept case is data, never code, and it is checked as such before the solver
account sees it: the frames are copied without following links (``safefs.copy_tree``, files of
the results' owner or root only) into the root-owned case before it is handed over, and every
copied file of a frame must read as an OpenFOAM field or dictionary as interFoam writes them:
its binary lists skipped by their lengths, the text between them without ``#`` (no
``#codeStream``, ``#include``, ``#calc``), without ``$`` and without any word starting with
``code``, and every ``type`` one of the patch types the fresh case's own ``0.orig`` uses (a
``codedFixedValue`` patch is refused). A frame that ends early (a process killed while writing
it) is left out and the run continues from the frame before. The earlier logs are replayed
into the monitor (time steps, Courant number, the coded source's volume), cut at the frame the
run continues from: a run stopped and resumed reports the whole run.

interFoam's restart is not bit for bit the uninterrupted run: it rebuilds its state from the
written fields (on the small flume of tests/test_flume.py the first Courant number differs in
the tenth digit and the discharge by 5e-5 after one step), and a surge's front amplifies
that; docs/model.md section 14 has what a resumed run differs by.
"""

from __future__ import annotations

import filecmp
import os
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from fricoll.base import safefs
from fricoll.base.errors import FricollError
from fricoll.foam.fields import time_dirs

#: the solver's log; the earlier ones of a resumed run are ``log.interFoam.<k>``, oldest first
SOLVER_LOG = "log.interFoam"
#: the files a frame must hold to be continued from
FRAME_FIELDS = ("U", "p_rgh", "alpha.suspension", "phi", "uniform/time")
#: patch types any written field may carry beside those of the case's ``0.orig`` (derived
#: fields: phi, p, nuGranular...; the front-and-back planes of a 2-D case)
GENERIC_TYPES = frozenset({"calculated", "empty"})
#: the case files that must be the fresh case's byte for byte (controlDict: but startFrom;
#: decomposeParDict: a run may resume on another number of processes)
SAME_FOLDERS = ("system", "constant", "0.orig")
FREE_FILES = frozenset({"decomposeParDict"})

_LIST = re.compile(rb"List<(scalar|vector)>\s*(\d+)\s*\(")
_COMPONENTS = {b"scalar": 1, b"vector": 3}
_FORMAT = re.compile(rb"\bformat\s+(ascii|binary)\s*;")
_TYPE = re.compile(r"\btype\s+([^\s;]+)\s*;")
_CODE_WORD = re.compile(r"(?<![A-Za-z0-9_])code[A-Za-z0-9_]*")
_START_FROM = re.compile(rb"^startFrom\s+\w+\s*;", re.M)
_TIME_LINE = re.compile(r"^Time = (\S+)$")
_COURANT_LINE = re.compile(r"^Courant Number mean:")


class UnsafeFrame(FricollError):
    """A kept frame holds what interFoam never writes (a directive, code, a foreign patch)."""


class IncompleteFrame(FricollError):
    """A kept frame ends early or lacks a field (its run was killed while writing it)."""


@dataclass(frozen=True)
class Resume:
    """What a run resuming asks for: the kept cases to continue (newest first) and the owners
    their files may have (root and the results' owner)."""

    candidates: tuple[Path, ...]
    allowed_uids: frozenset[int]


@dataclass(frozen=True)
class Restart:
    """Where a resumed run continues from."""

    kept: Path  #: the kept case (``OUT/failed/<stamp>/case``)
    time: float  #: the frame's time [s]
    frames: tuple[str, ...]  #: the time folders brought in, 0 and the frames up to ``time``
    logs: tuple[str, ...]  #: the kept solver logs, oldest first
    skipped: tuple[str, ...]  #: later frames left out, "name: why"


def allowed_types(fresh: Path) -> frozenset[str]:
    """The patch types a kept frame may carry: those of the fresh case's ``0.orig``, and
    GENERIC_TYPES."""
    types = set(GENERIC_TYPES)
    for f in sorted((fresh / "0.orig").iterdir()):
        if f.is_file():
            types.update(_TYPE.findall(f.read_bytes().decode("latin-1")))
    return frozenset(types)


def check_data(raw: bytes, where: str, types: frozenset[str]) -> None:
    """Raise UnsafeFrame unless ``raw`` reads as a field or dictionary interFoam writes (the
    module's rules), IncompleteFrame when it ends inside a list or lacks its closing line."""
    fmt = _FORMAT.search(raw[:2000])
    binary = fmt is not None and fmt.group(1) == b"binary"
    text: list[bytes] = []
    pos = 0
    while binary and (m := _LIST.search(raw, pos)) is not None:
        text.append(raw[pos : m.end()])
        n = int(m.group(2)) * _COMPONENTS[m.group(1)] * 8
        end = m.end() + n
        if end >= len(raw) or raw[end : end + 1] != b")":
            raise IncompleteFrame(f"{where}: a binary list of {int(m.group(2))} ends early")
        pos = end + 1
    text.append(raw[pos:])
    words = b"".join(text)
    if any(b < 9 or 13 < b < 32 or b > 126 for b in words):
        raise UnsafeFrame(f"{where}: bytes outside an OpenFOAM field's text and binary lists")
    s = words.decode("ascii")
    for mark, why in (("#", "a directive (#include, #codeStream, #calc)"), ("$", "a $variable")):
        if mark in s:
            raise UnsafeFrame(f"{where}: holds {why}; interFoam writes none into its frames")
    if (w := _CODE_WORD.search(s)) is not None:
        raise UnsafeFrame(f"{where}: holds the word {w.group(0)!r} (coded OpenFOAM objects)")
    bad = sorted(set(_TYPE.findall(s)) - types)
    if bad:
        raise UnsafeFrame(
            f"{where}: patch type {', '.join(bad)}: allowed only {', '.join(sorted(types))} "
            "(those of the case's 0.orig)"
        )
    if "// *****" not in s[-200:]:
        raise IncompleteFrame(f"{where}: no closing line (written only in part)")


def check_frame(frame: Path, types: frozenset[str], fields: Iterable[str] = FRAME_FIELDS) -> None:
    """Check every file of the time folder ``frame`` (check_data), and that it holds
    ``fields``; raise UnsafeFrame or IncompleteFrame."""
    missing = [f for f in fields if not (frame / f).is_file()]
    if missing:
        raise IncompleteFrame(f"{frame}: no {', '.join(missing)}")
    for path in sorted(p for p in frame.rglob("*") if not p.is_dir()):
        if path.is_symlink() or not path.is_file():
            raise UnsafeFrame(f"{path}: not a regular file")
        check_data(path.read_bytes(), str(path), types)


def _normalised(path: Path) -> bytes:
    raw = path.read_bytes()
    return _START_FROM.sub(b"startFrom latestTime;", raw) if path.name == "controlDict" else raw


def case_difference(kept: Path, fresh: Path) -> str | None:
    """The first file of SAME_FOLDERS in which the kept case differs from the fresh one (or
    that one of them lacks), None when they are the same case."""
    for folder in SAME_FOLDERS:
        ours = sorted(
            p.relative_to(fresh)
            for p in (fresh / folder).rglob("*")
            if p.is_file() and p.name not in FREE_FILES
        )
        theirs_dir = kept / folder
        theirs = (
            sorted(
                p.relative_to(kept)
                for p in theirs_dir.rglob("*")
                if p.is_file() and "polyMesh" not in p.parts and p.name not in FREE_FILES
            )
            if theirs_dir.is_dir()
            else []
        )
        if ours != theirs:
            extra = sorted(set(ours) ^ set(theirs))
            return f"{extra[0] if extra else folder}: in one case only"
        for rel in ours:
            if _normalised(fresh / rel) != _normalised(kept / rel):
                return f"{rel} differs"
    return None


def kept_logs(kept: Path) -> tuple[str, ...]:
    """The solver logs of a kept case, oldest first: ``log.interFoam.<k>``, then
    ``log.interFoam``."""
    numbered = []
    for p in kept.glob(SOLVER_LOG + ".*"):
        suffix = p.name[len(SOLVER_LOG) + 1 :]
        if suffix.isdigit() and p.is_file():
            numbered.append((int(suffix), p.name))
    logs = [name for _, name in sorted(numbered)]
    if (kept / SOLVER_LOG).is_file():
        logs.append(SOLVER_LOG)
    return tuple(logs)


def plan_restart(kept: Path, fresh: Path, notify: Callable[[str], None] | None = None) -> Restart:
    """Where the kept case ``kept`` can be continued from, checked against the freshly written
    case ``fresh`` of the same scene; FricollError when it is another case or has no frame."""
    if (diff := case_difference(kept, fresh)) is not None:
        raise FricollError(
            f"--resume: the case kept at {kept} is not the case this scene writes ({diff}): "
            "it was run from another scene, other options or another fricoll; run the scene it "
            "ran, or without --resume"
        )
    if any(kept.glob("processor*")) and not [t for t, _ in time_dirs(kept) if t > 0]:
        raise FricollError(
            f"--resume: the frames of the run kept at {kept} are only in its processor*/ "
            "folders (a parallel run killed before fricoll reconstructed them): run "
            f"reconstructPar in {kept} by hand, then --resume"
        )
    types = allowed_types(fresh)
    frames = [(t, d) for t, d in time_dirs(kept) if t > 0]
    skipped: list[str] = []
    for t, d in reversed(frames):
        try:
            check_frame(d, types)
        except IncompleteFrame as exc:
            skipped.append(f"{d.name}: {exc}")
            continue
        names = ("0", *(x.name for s, x in frames if s <= t))
        if notify is not None:
            for s in skipped:
                notify(f"--resume: left out the frame {s}")
        return Restart(kept, t, names, kept_logs(kept), tuple(skipped))
    raise FricollError(
        f"--resume: the run kept at {kept} wrote no complete frame after t = 0 "
        f"({'; '.join(skipped) or 'no time folders'}): nothing to continue from"
    )


def cut_log(text: str, time: float) -> str:
    """The part of a solver log up to the step that reached ``time``: cut before the Courant
    line of the first later step (what the resumed run computes again)."""
    lines = text.splitlines(keepends=True)
    last_courant = None
    for i, line in enumerate(lines):
        if _COURANT_LINE.match(line):
            last_courant = i
        elif (m := _TIME_LINE.match(line.rstrip("\n"))) is not None:
            if float(m.group(1)) > time * (1 + 1e-12):
                return "".join(lines[: last_courant if last_courant is not None else i])
            last_courant = None  # the next step's Courant line starts what is cut
    return text


def bring_in(restart: Restart, case: Path, allowed_uids: set[int]) -> list[str]:
    """Copy the restart's frames, ``postProcessing/`` and logs (cut at its time, renamed
    ``log.interFoam.<k>``) into ``case`` (root's, before the hand-over), then check the copies
    (check_frame, the frames; a 0/ file that differs from the fresh 0/ is a setFields field and
    checked too). Returns the entries the copy skipped (links, foreign files)."""
    types = allowed_types(case)
    skipped: list[str] = []
    for name in restart.frames:
        dest = case / name
        if name == "0":
            src = restart.kept / "0"
            for f in sorted(p for p in src.iterdir() if p.is_file() and not p.is_symlink()):
                if (dest / f.name).is_file() and filecmp.cmp(f, dest / f.name, shallow=False):
                    continue
                _copy_file(f, dest / f.name, allowed_uids)
                check_data((dest / f.name).read_bytes(), str(dest / f.name), types)
            continue
        copied = safefs.copy_tree(restart.kept / name, dest, allowed_uids)
        skipped += [f"{name}/{s}" for s in copied]
        check_frame(dest, types)
    post = restart.kept / "postProcessing"
    if post.is_dir():
        skipped += [f"postProcessing/{s}" for s in safefs.copy_tree(post, case / "postProcessing",
                                                                     allowed_uids)]  # fmt: skip
    for k, name in enumerate(restart.logs):
        text = (restart.kept / name).read_text(errors="replace")
        fd = safefs.open_dir(case)
        try:
            safefs.write_atomic(fd, f"{SOLVER_LOG}.{k}", cut_log(text, restart.time).encode())
        finally:
            os.close(fd)
    return skipped


def _copy_file(src: Path, dest: Path, allowed_uids: set[int]) -> None:
    """One regular file (no link followed, owned by ``allowed_uids``) copied over ``dest``."""
    sfd = safefs.open_dir(src.parent)
    try:
        fd, why = safefs.open_regular(sfd, src.name, allowed_uids)
    finally:
        os.close(sfd)
    if fd is None:
        raise UnsafeFrame(f"{src}: {why}")
    with os.fdopen(fd, "rb") as fh:
        data = fh.read()
    dfd = safefs.open_dir(dest.parent)
    try:
        safefs.write_atomic(dfd, dest.name, data)
    finally:
        os.close(dfd)


def replay(monitor: Callable[[str], str | None], case: Path, logs: Sequence[str]) -> int:
    """Feed the earlier logs (``log.interFoam.<k>`` in ``case``, as bring_in wrote them) to the
    monitor, oldest first; FricollError if the monitor finds them diverged. Returns the lines."""
    n = 0
    for k in range(len(logs)):
        path = case / f"{SOLVER_LOG}.{k}"
        for line in path.read_text(errors="replace").splitlines():
            n += 1
            if (cause := monitor(line)) is not None:
                raise FricollError(f"--resume: {path} line {n}: the kept run had {cause}")
    return n


def kept_cases(failed: Path) -> list[Path]:
    """The kept cases under ``OUT/failed`` (``<stamp>[-k]/case``), newest first."""
    if not failed.is_dir():
        return []
    found = [d / "case" for d in failed.iterdir() if (d / "case" / "system").is_dir()]
    return sorted(found, key=lambda c: (c.parent.name.split("-")[0], c.stat().st_mtime),
                  reverse=True)  # fmt: skip


def choose(
    candidates: Sequence[Path], fresh: Path, notify: Callable[[str], None] | None = None
) -> Restart:
    """The newest of ``candidates`` that is this scene's case, planned (plan_restart);
    FricollError naming why the newest was refused when none is."""
    if not candidates:
        raise FricollError(
            "--resume: no kept run to continue (a stopped or failed run keeps its case under "
            "OUT/failed/<stamp>/case; this OUT has none)"
        )
    first: FricollError | None = None
    for kept in candidates:
        try:
            return plan_restart(kept, fresh, notify)
        except (UnsafeFrame, IncompleteFrame):
            raise
        except FricollError as exc:
            first = first or exc
    assert first is not None
    raise first
