"""Continue a stopped interFoam scenario from its last written frame (``fricoll run --resume``).

A scenario run that was stopped (Ctrl-C, SIGTERM, ``--timeout``, a killed process) keeps its
case under ``OUT/failed/<stamp>/case``. Resuming writes the scene's case afresh, checks that the
kept case is the same case (every file of ``system/``, ``constant/`` and ``0.orig/`` byte for
byte, but ``startFrom``), brings in its written frames up to the last complete one, its
``postProcessing/`` records and its solver logs, and lets interFoam go on from there
(``startFrom latestTime``, the time step that frame's ``uniform/time`` holds).

What comes from the kept case is data, never code, and it is checked as such before the solver
account sees it: the kept case is opened below ``OUT/failed`` one folder at a time without
following a link, and read and copied relative to that fd (``safefs``: regular files of the
results' owner or root with one link) into the root-owned case before it is handed over; every
copied file of a frame must read as an OpenFOAM field or dictionary as interFoam writes them:
its binary lists skipped by their lengths, the text between them without ``#`` (no
``#codeStream``, ``#include``, ``#calc``), without ``$`` and without any word starting with
``code``, and every ``type`` one of the patch types the fresh case's own ``0.orig`` uses (a
``codedFixedValue`` patch is refused). A frame that ends early (a process killed while writing
it) is left out and the run continues from the frame before. A parallel run killed outright
leaves its frames in ``processor*/``: as root the rescue of its work case reconstructs them
(``FoamEnvironment.reconstruct_frames``, as the solver account), without the account
``restore`` does in the kept case, our own; later frames left there are said. The earlier
logs are replayed into the monitor (time steps, Courant number, the coded source's volume),
cut at the frame the run continues from: a run stopped and resumed reports the whole run.

interFoam's restart is not bit for bit the uninterrupted run: it rebuilds its state from the
written fields (on the small flume of tests/test_resume.py the first Courant number differs in
the tenth digit and the discharge by 5e-5 after one step), and a surge's front carries that
on; docs/model.md section 13 has what a resumed run differs by.
"""

from __future__ import annotations

import errno
import math
import os
import re
import shutil
import stat
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from fricoll.base import safefs
from fricoll.base.errors import FricollError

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
_NOT_TEXT = re.compile(rb"[^\t\n\v\f\r\x20-\x7e]")
_TYPE = re.compile(r"\btype\s+([^\s;]+)\s*;")
_CODE_WORD = re.compile(r"(?<![A-Za-z0-9_])code[A-Za-z0-9_]*")
_START_FROM = re.compile(rb"^startFrom\s+\w+\s*;", re.M)
LATEST_TIME = b"startFrom       latestTime;"
_TIME_LINE = re.compile(r"^Time = (\S+)$")
_COURANT_LINE = re.compile(r"^Courant Number mean:")


#: reconstructs a kept case's processor*/ frames (its path); None, or why not all of them
Reconstruct = Callable[[Path], str | None]


class UnsafeFrame(FricollError):
    """A kept frame holds what interFoam never writes (a directive, code, a foreign patch)."""


class IncompleteFrame(FricollError):
    """A kept frame ends early or lacks a field (its run was killed while writing it)."""


@dataclass(frozen=True)
class Resume:
    """What a run resuming asks for: ``OUT/failed`` (its path, and an fd opened without
    following a link: every kept file is read below it the same way) and the owners the kept
    files may have (root and the results' owner)."""

    failed: Path
    failed_fd: int | None  #: None: OUT has no failed/
    allowed_uids: frozenset[int]


@dataclass(frozen=True)
class Restart:
    """Where a resumed run continues from."""

    kept: Path  #: the kept case (``OUT/failed/<stamp>/case``)
    time: float  #: the frame's time [s]
    frames: tuple[str, ...]  #: the frames brought in, up to ``time``
    logs: tuple[str, ...]  #: the kept solver logs, oldest first
    skipped: tuple[str, ...]  #: later frames left out, "name: why"


class KeptCase:
    """A kept case opened below ``OUT/failed`` without following any link: its folders and
    files are listed, read and copied relative to that fd (``safefs``), never by path."""

    def __init__(self, resume: Resume, entry: str):
        assert resume.failed_fd is not None
        self.path = resume.failed / entry / "case"
        self.allowed = set(resume.allowed_uids)
        self.fd = safefs.open_subdir(resume.failed_fd, f"{entry}/case")
        if (uid := os.fstat(self.fd).st_uid) not in self.allowed:
            os.close(self.fd)
            raise safefs.UnsafePath(errno.EPERM, f"{self.path} is owned by uid {uid}")

    def close(self) -> None:
        os.close(self.fd)

    def read(self, rel: str) -> bytes | None:
        """The file ``rel``, None when it is missing or not a safe regular file."""
        data, _ = safefs.read_regular(self.fd, rel, self.allowed)
        return data

    def files(self, rel: str) -> list[str]:
        """The regular files below the folder ``rel`` (relative to the case), links skipped."""
        try:
            fd = safefs.open_subdir(self.fd, rel)
        except OSError:
            return []
        try:
            return [f"{rel}/{f}" for f in _files_below(fd)]
        finally:
            os.close(fd)

    def entries(self, rel: str = "") -> list[str]:
        """The names in the case's folder ``rel`` (its top when ""; [] when it is none)."""
        if not rel:
            return sorted(os.listdir(self.fd))
        try:
            fd = safefs.open_subdir(self.fd, rel)
        except OSError:
            return []
        try:
            return sorted(os.listdir(fd))
        finally:
            os.close(fd)

    def is_dir(self, name: str) -> bool:
        try:
            st = os.stat(name, dir_fd=self.fd, follow_symlinks=False)
        except OSError:
            return False
        return stat.S_ISDIR(st.st_mode)

    def copy(self, rel: str, dest_fd: int, name: str) -> list[str]:
        """Copy the folder ``rel`` to the new folder ``name`` of ``dest_fd``
        (safefs.copy_tree_fd); returns what it skipped."""
        fd = safefs.open_subdir(self.fd, rel)
        try:
            return safefs.copy_tree_fd(fd, dest_fd, name, self.allowed, where=str(self.path / rel))
        finally:
            os.close(fd)


def _files_below(fd: int, rel: str = "") -> list[str]:
    out = []
    for name in sorted(os.listdir(fd)):
        st = os.stat(name, dir_fd=fd, follow_symlinks=False)
        if stat.S_ISREG(st.st_mode):
            out.append(rel + name)
        elif stat.S_ISDIR(st.st_mode):
            sub = safefs.open_subdir(fd, name)
            try:
                out += _files_below(sub, f"{rel}{name}/")
            finally:
                os.close(sub)
    return out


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
    if _NOT_TEXT.search(words) is not None:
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


def check_frame(
    frame: Path,
    types: frozenset[str],
    fields: Iterable[str] = FRAME_FIELDS,
    shown: Path | None = None,
) -> None:
    """Check every file of the time folder ``frame`` (check_data), and that it holds
    ``fields``; raise UnsafeFrame or IncompleteFrame, naming the files below ``shown`` (the
    kept frame a copy was made of) or ``frame``."""
    named = shown or frame
    missing = [f for f in fields if not (frame / f).is_file()]
    if missing:
        raise IncompleteFrame(f"{named}: no {', '.join(missing)}")
    for path in sorted(p for p in frame.rglob("*") if not p.is_dir()):
        where = named / path.relative_to(frame)
        if path.is_symlink() or not path.is_file():
            raise UnsafeFrame(f"{where}: not a regular file")
        check_data(path.read_bytes(), str(where), types)


def _normalised(name: str, raw: bytes) -> bytes:
    return _START_FROM.sub(LATEST_TIME, raw) if name == "controlDict" else raw


def start_from_latest(case: Path) -> None:
    """Make ``case`` (root's, before the hand-over) start from its latest time folder."""
    control = case / "system" / "controlDict"
    control.write_bytes(_START_FROM.sub(LATEST_TIME, control.read_bytes(), count=1))


def case_difference(kept: KeptCase, fresh: Path) -> str | None:
    """The first file of SAME_FOLDERS in which the kept case differs from the fresh one (or
    that one of them lacks), None when they are the same case."""
    for folder in SAME_FOLDERS:
        ours = sorted(
            str(p.relative_to(fresh))
            for p in (fresh / folder).rglob("*")
            if p.is_file() and p.name not in FREE_FILES
        )
        theirs = sorted(
            f
            for f in kept.files(folder)
            if "/polyMesh/" not in f and f.rpartition("/")[2] not in FREE_FILES
        )
        if ours != theirs:
            extra = sorted(set(ours) ^ set(theirs))
            return f"{extra[0] if extra else folder}: in one case only"
        for rel in ours:
            name = rel.rpartition("/")[2]
            data = kept.read(rel)
            if data is None or _normalised(name, (fresh / rel).read_bytes()) != _normalised(
                name, data
            ):
                return f"{rel} differs"
    return None


def kept_logs(names: Iterable[str]) -> tuple[str, ...]:
    """The solver logs among a kept case's entries ``names``, oldest first:
    ``log.interFoam.<k>``, then ``log.interFoam``."""
    names = list(names)
    numbered = []
    for name in names:
        suffix = name[len(SOLVER_LOG) + 1 :] if name.startswith(SOLVER_LOG + ".") else ""
        if suffix.isdigit():
            numbered.append((int(suffix), name))
    logs = [name for _, name in sorted(numbered)]
    if SOLVER_LOG in names:
        logs.append(SOLVER_LOG)
    return tuple(logs)


def _time_names(kept: KeptCase, rel: str = "") -> list[tuple[float, str]]:
    """The time folders after 0 of the kept case (of its folder ``rel``), in time order."""
    out = []
    for name in kept.entries(rel):
        try:
            t = float(name)
        except ValueError:
            continue
        if t > 0 and math.isfinite(t) and kept.is_dir(f"{rel}/{name}" if rel else name):
            out.append((t, name))
    return sorted(out)


def _decomposed_only(kept: KeptCase, frames: list[tuple[float, str]]) -> str | None:
    """The newest frame of the kept case's ``processor0/`` when it is later than its own
    newest (a parallel run killed outright: as root fricoll's rescue of it reconstructs
    them, without the solver account ``restore``'s ``reconstruct`` does), else None."""
    if not kept.is_dir("processor0"):
        return None
    parts = _time_names(kept, "processor0")
    if parts and (not frames or parts[-1][0] > frames[-1][0]):
        return parts[-1][1]
    return None


def restore(
    kept: KeptCase,
    case: Path,
    notify: Callable[[str], None] | None = None,
    reconstruct: Reconstruct | None = None,
) -> Restart:
    """Bring the kept case's frames, ``postProcessing/`` and logs into ``case`` (written
    afresh from the same scene, root's, not yet handed over) and check the copies: the frames
    up to the last complete one (later ones removed), the 0/ files setFields wrote, the logs
    cut there (``log.interFoam.<k>``). FricollError when the kept case is another case or has
    no complete frame; UnsafeFrame for a frame that holds what interFoam never writes.

    ``reconstruct``: given where processor*/ holds later frames than the kept case itself (a
    parallel run killed outright), called with the kept case's path to reconstruct them
    (only where the kept case is the caller's own: a run without the solver account); it
    returns None or why it did not reconstruct them all."""
    if (diff := case_difference(kept, case)) is not None:
        raise FricollError(
            f"--resume: the case kept at {kept.path} is not the case this scene writes "
            f"({diff}): it was run from another scene, other options or another fricoll; run "
            "the scene it ran, or without --resume"
        )
    frames = _time_names(kept)
    later = _decomposed_only(kept, frames)
    if later is not None and reconstruct is not None:
        why = reconstruct(kept.path)
        if notify is not None:
            notify(
                f"--resume: reconstructed the frames of {kept.path} out of its processor*/ "
                f"folders (up to {later} s){'' if why is None else f'; {why}'}"
            )
        frames = _time_names(kept)
        later = _decomposed_only(kept, frames) if why is None else None  # said already
    if later is not None:
        how = (f"run `reconstructPar -newTimes` in {kept.path} (OpenFOAM's environment "
               "sourced), then --resume again")  # fmt: skip
        if not frames:
            raise FricollError(
                f"--resume: the frames of the run kept at {kept.path} are only in its "
                f"processor*/ folders (up to {later} s; a parallel run killed before they "
                f"were reconstructed): {how}"
            )
        if notify is not None:
            notify(
                f"--resume: the kept run has frames up to {later} s in its processor*/ "
                f"folders, later than its newest reconstructed {frames[-1][1]} s (a frame cut "
                f"short by a kill is not reconstructed); to continue from those: {how}"
            )
    types = allowed_types(case)
    case_fd = safefs.open_dir(case)
    try:
        return _restore(kept, case, case_fd, frames, types, notify)
    except BaseException:  # nothing of this kept case stays for the next one tried
        for name in (*(n for _, n in frames), "postProcessing"):
            shutil.rmtree(case / name, ignore_errors=True)
        for log in case.glob(f"{SOLVER_LOG}.*"):
            log.unlink()
        raise
    finally:
        os.close(case_fd)


def _restore(
    kept: KeptCase,
    case: Path,
    case_fd: int,
    frames: list[tuple[float, str]],
    types: frozenset[str],
    notify: Callable[[str], None] | None,
) -> Restart:
    """restore's copies and checks, into the open ``case_fd``."""
    skipped = [f"{n}/{e}" for _, n in frames for e in kept.copy(n, case_fd, n)]
    left: list[str] = []
    time = None
    for t, name in reversed(frames):
        try:
            check_frame(case / name, types, shown=kept.path / name)
        except IncompleteFrame as exc:
            left.append(f"{name}: {exc}")
            shutil.rmtree(case / name)
            continue
        time = t
        break
    if time is None:
        raise FricollError(
            f"--resume: the run kept at {kept.path} wrote no complete frame after t = 0 "
            f"({'; '.join(left) or 'no time folders'}): nothing to continue from"
        )
    for rel in kept.files("0"):  # setFields' fields: the rest is the fresh 0/ already
        if rel.count("/") != 1:
            continue
        data = kept.read(rel)
        mine = case / rel
        if data is None or (mine.is_file() and mine.read_bytes() == data):
            continue
        check_data(data, str(kept.path / rel), types)
        zero = safefs.open_subdir(case_fd, "0")
        try:
            safefs.write_atomic(zero, rel.rpartition("/")[2], data)
        finally:
            os.close(zero)
    if kept.is_dir("postProcessing"):
        skipped += [f"postProcessing/{e}" for e in kept.copy("postProcessing", case_fd,
                                                             "postProcessing")]  # fmt: skip
    logs = kept_logs(kept.entries())
    for k, name in enumerate(logs):
        data = kept.read(name)
        if data is None:
            raise FricollError(f"--resume: {kept.path / name}: not a regular file")
        text = cut_log(data.decode(errors="replace"), time)
        safefs.write_atomic(case_fd, f"{SOLVER_LOG}.{k}", text.encode())
    if notify is not None:
        for entry in left:
            notify(f"--resume: left out the frame {entry}")
        for entry in skipped:
            notify(f"--resume: not copied from the kept case: {entry}")
    names = tuple(n for t, n in frames if t <= time)
    return Restart(kept.path, time, names, logs, tuple(left))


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


def replay(monitor: Callable[[str], str | None], case: Path, logs: Sequence[str]) -> int:
    """Feed the earlier logs (``log.interFoam.<k>`` in ``case``, as restore wrote them) to the
    monitor, oldest first; FricollError if the monitor finds them diverged. Returns the lines."""
    n = 0
    for k in range(len(logs)):
        path = case / f"{SOLVER_LOG}.{k}"
        lines = path.read_text(errors="replace").splitlines()
        for i, line in enumerate(lines, 1):
            if (cause := monitor(line)) is not None:
                raise FricollError(f"--resume: {path} line {i}: the kept run had {cause}")
        n += len(lines)
    return n


_INDEX = re.compile(r"^index\s+(\d+)\s*;", re.M)


def frame_index(frame: Path) -> int | None:
    """The time steps taken up to a frame: ``index`` of its ``uniform/time`` (OpenFOAM counts
    on across restarts); None when it has none."""
    try:
        m = _INDEX.search((frame / "uniform" / "time").read_text(errors="replace"))
    except OSError:
        return None
    return int(m.group(1)) if m else None


def kept_entries(resume: Resume) -> list[str]:
    """The entries of ``OUT/failed`` (``<stamp>[-k]``), newest first."""
    if resume.failed_fd is None:
        return []
    return sorted(os.listdir(resume.failed_fd), reverse=True)


def choose(
    resume: Resume,
    case: Path,
    notify: Callable[[str], None] | None = None,
    reconstruct: Reconstruct | None = None,
) -> Restart:
    """Restore (``restore``) the newest kept case under ``OUT/failed`` that is this scene's
    case into ``case``; FricollError naming why the newest was refused when none is."""
    entries = kept_entries(resume)
    if not entries:
        raise FricollError(
            f"--resume: no kept run to continue in {resume.failed} (a stopped or failed run "
            "keeps its case under OUT/failed/<stamp>/case)"
        )
    first: FricollError | None = None
    for entry in entries:
        try:
            kept = KeptCase(resume, entry)
        except OSError as exc:  # not a folder with a case/, a link, a foreign owner
            first = first or FricollError(f"--resume: {resume.failed / entry}: {exc}")
            continue
        try:
            return restore(kept, case, notify, reconstruct)
        except (UnsafeFrame, IncompleteFrame):
            raise
        except FricollError as exc:
            first = first or exc
        finally:
            kept.close()
    assert first is not None
    raise first
