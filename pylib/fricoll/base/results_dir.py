"""A results folder (``--out``) that no way of stopping a run can damage.

A run writes everything into a fresh attempt folder ``OUT/.attempt-<run>/`` (``<run>`` is
``<stamp>-<random>``) and, only once it is complete, swaps it in: the previous results (every
entry the previous run published, listed in ``OUT/.fricoll-published``, and any entry of the
same name as a new one) are moved into ``OUT/.trash-<run>/``, the new ones renamed into place,
and the new list renamed over the old one (the commit); then the trash is deleted. A user's own
files in ``OUT`` are never touched. The swap is a journal (``.publishing`` in the attempt, what
moves where): a process killed in the middle of it (SIGKILL, the machine's end), when signals
cannot be blocked, leaves a state the next run over ``OUT`` completes, so a finished run's
results are published whole and the previous ones are never lost half-way.

A run that fails or is stopped before (Ctrl-C, SIGTERM, SIGHUP, a full disk) leaves the previous
results as they were and keeps its own attempt as ``OUT/failed/<stamp>/`` (with ``error.txt``).
An attempt left behind by a process killed before the swap is moved to ``failed/`` by the next
run.

Safety when fricoll runs as root: ``OUT`` must belong to the caller (root) or to the user the
results are for (``owner``: ``--owner`` or the ``sudo`` caller); one writer at a time (an
``flock`` on ``OUT/.fricoll.lock``); every file is created relative to an open folder fd with
``O_EXCL | O_NOFOLLOW`` and renamed into place, so a symlink planted in ``OUT`` is never
written through; the names read back from the lists are plain names in ``OUT``, nothing else.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import pwd
import shutil
import signal
import stat
import time
from collections.abc import Callable
from pathlib import Path

from fricoll.base import safefs
from fricoll.base.errors import FricollError

LOCK_NAME = ".fricoll.lock"
FAILED = "failed"
#: in OUT: the run that published last and its entries (JSON ``{"run", "entries"}``)
MANIFEST = ".fricoll-published"
#: in an attempt whose swap has begun: the new entries and the names they replace
JOURNAL = ".publishing"
_ATTEMPT = ".attempt-"
_TRASH = ".trash-"
_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC


def results_owner(owner: str | None = None) -> tuple[int, int] | None:
    """(uid, gid) the results are handed to when running as root: ``owner`` (a user name or
    uid), else the ``sudo`` caller (SUDO_UID/SUDO_GID), else None (root keeps them)."""
    if owner is not None:
        try:
            pw = pwd.getpwuid(int(owner)) if owner.isdigit() else pwd.getpwnam(owner)
        except (KeyError, ValueError):
            raise FricollError(f"--owner {owner!r}: no such user on this machine") from None
        if os.geteuid() != 0 and pw.pw_uid != os.geteuid():
            raise FricollError(f"--owner {owner!r}: only root can write results for another user")
        return (pw.pw_uid, pw.pw_gid) if os.geteuid() == 0 else None
    if os.geteuid() == 0 and os.environ.get("SUDO_UID", "").isdigit():
        uid = int(os.environ["SUDO_UID"])
        gid = os.environ.get("SUDO_GID", "")
        return uid, int(gid) if gid.isdigit() else pwd.getpwuid(uid).pw_gid
    return None


def _user(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return str(uid)


class ResultsDir:
    """The results folder ``out``, locked for one run; use as a context manager."""

    def __init__(self, out: Path | str, owner: tuple[int, int] | None = None):
        self.out = Path(out)
        self.owner = owner
        self.stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
        self.run_id = f"{self.stamp}-{os.urandom(3).hex()}"
        self.attempt = self.out / f"{_ATTEMPT}{self.run_id}"
        self._out_fd = -1
        self._attempt_fd = -1
        self._lock_fd = -1
        self.previous_failures: list[Path] = []
        #: the runs (``<stamp>-<random>``) killed while swapping their results in, finished now
        self.finished_publications: list[str] = []

    # -- opening --------------------------------------------------------------------------
    def __enter__(self) -> ResultsDir:
        self._open_out()
        try:
            self._lock()
            self.previous_failures = self._rescue_leftovers()
            os.mkdir(self.attempt.name, 0o700, dir_fd=self._out_fd)
            self._attempt_fd = os.open(self.attempt.name, _DIR_FLAGS, dir_fd=self._out_fd)
            self._give(self._attempt_fd, 0o755)
        except BaseException:
            self._close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._close()

    def allowed_uids(self) -> set[int]:
        """The owners ``out`` and what fricoll reads back from it may have: us, ``owner``."""
        return {os.geteuid()} | ({self.owner[0]} if self.owner else set())

    def _open_out(self) -> None:
        allowed = self.allowed_uids()
        try:
            st = os.stat(self.out)
        except FileNotFoundError:
            st = None
        if st is not None:
            if not stat.S_ISDIR(st.st_mode):
                raise FricollError(f"--out {self.out} exists and is not a folder")
            if st.st_uid not in allowed:
                raise FricollError(
                    f"--out {self.out} belongs to user {_user(st.st_uid)}, not to "
                    f"{' or '.join(_user(u) for u in sorted(allowed))}: fricoll writes results "
                    f"only into folders of the user they are for (choose another --out"
                    + (", or --owner " + _user(st.st_uid) if os.geteuid() == 0 else "")
                    + ")"
                )
        else:
            self.out.mkdir(parents=True, exist_ok=True)
        self._out_fd = os.open(self.out, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        st = os.fstat(self._out_fd)
        if st.st_uid not in allowed:  # swapped between the check and the open
            raise FricollError(f"--out {self.out} changed owner while opening it")
        if self.owner and st.st_uid == os.geteuid() and os.geteuid() == 0:
            os.fchown(self._out_fd, *self.owner)

    def _lock(self) -> None:
        fd = os.open(
            LOCK_NAME,
            os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK,
            0o644,
            dir_fd=self._out_fd,
        )
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise FricollError(f"{self.out / LOCK_NAME} is not a regular file")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise FricollError(
                    f"another fricoll run (pid {holder or '?'}) is writing into {self.out}: "
                    "wait for it to end or choose another --out"
                ) from None
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._lock_fd = fd

    def _rescue_leftovers(self) -> list[Path]:
        """Finish the swap of a run killed while publishing (its journal); move attempts of
        runs killed before it to ``failed/``; keep a trash no journal explains as
        ``failed/<run>-replaced`` (the results it held are not deleted). Returns the latter."""
        rescued = []
        names = sorted(os.listdir(self._out_fd))
        for name in names:
            if name.startswith(_ATTEMPT) and self._journal(name) is not None:
                run = name[len(_ATTEMPT) :]
                if self._swap(run):
                    self.finished_publications.append(run)
                self._clean_up(run)
        committed = self._manifest()[0]
        for name in sorted(os.listdir(self._out_fd)):
            if name.startswith(_TRASH):
                if name[len(_TRASH) :] == committed:
                    self._rmtree(name)  # the swap was complete: these were the old results
                else:
                    rescued.append(self._to_failed(name, name[len(_TRASH) :] + "-replaced"))
            elif name.startswith(_ATTEMPT) and name[len(_ATTEMPT) :] == committed:
                self._rmtree(name)  # its clean-up was stopped: nothing of it is left to keep
            elif name.startswith(_ATTEMPT):
                rescued.append(self._to_failed(name, name[len(_ATTEMPT) :] + "-incomplete"))
            elif name.startswith(f".{MANIFEST}.") and name.endswith(".tmp"):
                with contextlib.suppress(OSError):  # a manifest's write killed half-way
                    os.unlink(name, dir_fd=self._out_fd)
        return rescued

    # -- writing into the attempt ---------------------------------------------------------
    def write(self, name: str, data: bytes | str, mode: int = 0o644) -> Path:
        """Write ``name`` into the attempt folder (atomically, no-follow, owned by ``owner``)."""
        if "/" in name or name.startswith("."):
            raise ValueError(f"result file name {name!r}: a plain name is required")
        raw = data.encode() if isinstance(data, str) else data
        safefs.write_atomic(self._attempt_fd, name, raw, mode)
        if self.owner and os.geteuid() == 0:
            os.chown(name, *self.owner, dir_fd=self._attempt_fd, follow_symlinks=False)
        return self.attempt / name

    def _give(self, fd: int, mode: int) -> None:
        os.fchmod(fd, mode)
        if self.owner and os.geteuid() == 0:
            os.fchown(fd, *self.owner)

    # -- ending ---------------------------------------------------------------------------
    def publish(self) -> None:
        """Swap the attempt's entries into ``out``, replacing the previous results whole."""
        new = [n for n in sorted(os.listdir(self._attempt_fd)) if not n.startswith(".")]
        replaced = sorted(set(self._manifest()[1]) | set(new))
        journal = {"new": new, "replaced": replaced}
        safefs.write_atomic(self._attempt_fd, JOURNAL, json.dumps(journal).encode())
        old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
        try:
            self._swap(self.run_id)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        os.close(self._attempt_fd)
        self._attempt_fd = -1
        self._clean_up(self.run_id)

    def _swap(self, run: str) -> bool:
        """The swap of the attempt of ``run``, by its journal; every step checks what is done,
        so a swap stopped anywhere is finished by calling it again. The commit is the new
        manifest renamed over the old one; no other rename replaces an entry. False when it
        was committed already (only the clean-up was left)."""
        attempt, trash = f"{_ATTEMPT}{run}", f"{_TRASH}{run}"
        journal = self._journal(attempt)
        assert journal is not None
        new, replaced = journal
        if self._manifest()[0] == run:
            return False
        with contextlib.suppress(FileExistsError):
            os.mkdir(trash, 0o700, dir_fd=self._out_fd)
        afd = os.open(attempt, _DIR_FLAGS, dir_fd=self._out_fd)
        tfd = os.open(trash, _DIR_FLAGS, dir_fd=self._out_fd)
        try:
            for n in replaced:  # the old entries aside (a new one already in place stays)
                if _exists(self._out_fd, n) and not (n in new and not _exists(afd, n)):
                    os.rename(n, _free(tfd, n), src_dir_fd=self._out_fd, dst_dir_fd=tfd)
            for n in new:
                if _exists(afd, n) and not _exists(self._out_fd, n):
                    os.rename(n, n, src_dir_fd=afd, dst_dir_fd=self._out_fd)
            os.fsync(self._out_fd)
            manifest = json.dumps({"run": run, "entries": new}).encode()
            safefs.write_atomic(self._out_fd, MANIFEST, manifest)  # the commit
            if self.owner and os.geteuid() == 0:
                os.chown(MANIFEST, *self.owner, dir_fd=self._out_fd, follow_symlinks=False)
            os.fsync(self._out_fd)
        finally:
            os.close(tfd)
            os.close(afd)
        return True

    def _clean_up(self, run: str) -> None:
        """After the commit of ``run``: delete the old results and the emptied attempt."""
        self._rmtree(f"{_TRASH}{run}")
        self._rmtree(f"{_ATTEMPT}{run}")

    def _manifest(self) -> tuple[str | None, list[str]]:
        """(the run that published last, its entries) from ``out``'s manifest; without one
        (a folder of an older fricoll) the names such a run published."""
        data = self._read_json(self._out_fd, MANIFEST)
        if not isinstance(data, dict):
            return None, list(PUBLISHED)
        run, entries = data.get("run"), data.get("entries")
        if not isinstance(run, str) or not isinstance(entries, list):
            return None, list(PUBLISHED)
        return run, [n for n in entries if _plain(n)]

    def _read_json(self, dir_fd: int, name: str) -> object:
        """The JSON of ``name`` in ``dir_fd``, a regular file of ours or ``owner``'s (not
        followed, one link), None if it is not that or does not parse."""
        fd, _why = safefs.open_regular(dir_fd, name, self.allowed_uids())
        if fd is None:
            return None
        with os.fdopen(fd, "rb") as fh:
            raw = fh.read(1 << 20)
        try:
            return json.loads(raw.decode())
        except (ValueError, UnicodeDecodeError):
            return None

    def _journal(self, attempt: str) -> tuple[list[str], list[str]] | None:
        """(new entries, replaced names) of the attempt's journal, None without one."""
        try:
            afd = os.open(attempt, _DIR_FLAGS, dir_fd=self._out_fd)
        except OSError:
            return None
        try:
            data = self._read_json(afd, JOURNAL)
        finally:
            os.close(afd)
        if not isinstance(data, dict):
            return None
        new, replaced = data.get("new"), data.get("replaced")
        if not isinstance(new, list) or not isinstance(replaced, list):
            return None
        return [n for n in new if _plain(n)], [n for n in replaced if _plain(n)]

    def open_failed(self) -> int | None:
        """``OUT/failed`` opened without following a link, for a run that resumes a kept case
        (fricoll.foam.restart); None when there is none. The caller closes the fd."""
        try:
            return os.open(FAILED, _DIR_FLAGS, dir_fd=self._out_fd)
        except (FileNotFoundError, NotADirectoryError):
            return None
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise safefs.UnsafePath(exc.errno, f"{self.out / FAILED} is a symlink") from None
            raise

    def keep_failed(self, message: str) -> Path:
        """Move the attempt to ``failed/<stamp>/`` with ``error.txt``; return its path."""
        with contextlib.suppress(OSError):  # a full disk: the attempt is still kept
            self.write("error.txt", message.rstrip("\n") + "\n")
        return self._to_failed(self.attempt.name, self.stamp)

    def _to_failed(self, name: str, label: str) -> Path:
        """Rename ``out/name`` to ``out/failed/<label>`` (a free name); return the new path."""
        try:
            os.mkdir(FAILED, 0o755, dir_fd=self._out_fd)
            if self.owner and os.geteuid() == 0:
                os.chown(FAILED, *self.owner, dir_fd=self._out_fd, follow_symlinks=False)
        except FileExistsError:
            pass
        failed_fd = os.open(FAILED, _DIR_FLAGS, dir_fd=self._out_fd)
        try:
            slot, i = label, 1
            while _exists(failed_fd, slot):
                i += 1
                slot = f"{label}-{i}"
            os.rename(name, slot, src_dir_fd=self._out_fd, dst_dir_fd=failed_fd)
        finally:
            os.close(failed_fd)
        return self.out / FAILED / slot

    def _rmtree(self, name: str) -> None:
        shutil.rmtree(name, dir_fd=self._out_fd, ignore_errors=True)

    def _close(self) -> None:
        for attr in ("_attempt_fd", "_lock_fd", "_out_fd"):
            fd = getattr(self, attr)
            if fd >= 0:
                os.close(fd)  # closing the lock fd releases the flock
                setattr(self, attr, -1)


def rescue_attempt(
    attempt: Path, owner: tuple[int, int] | None, fill: Callable[[int], str]
) -> Path | None:
    """Complete the attempt folder ``attempt`` (``OUT/.attempt-*``) of a run whose process was
    killed: ``fill(attempt_fd)`` copies into it what it can (the case) and returns why the run
    ended, written as ``error.txt``; then the attempt goes to ``OUT/failed/<stamp>-killed``
    (left as it is when another run holds ``OUT``: that run's successor moves it). Returns its
    path, or None when ``OUT`` or the attempt is gone, not a plain folder, not owned by the
    caller or ``owner``, or already holds a case. An attempt killed while it was being
    published (its journal) is complete: its swap is finished and ``OUT`` returned.
    """
    if not attempt.name.startswith(_ATTEMPT):
        return None
    out = attempt.parent
    try:
        if not stat.S_ISDIR(os.lstat(out).st_mode):
            return None
    except OSError:
        return None
    rd = ResultsDir(out, owner)
    try:
        rd._open_out()
    except (OSError, FricollError):
        rd._close()
        return None
    try:
        try:
            afd = os.open(attempt.name, _DIR_FLAGS, dir_fd=rd._out_fd)
        except OSError:
            return None
        try:
            if os.fstat(afd).st_uid not in rd.allowed_uids():
                return None
            if _exists(afd, JOURNAL):  # complete, killed while publishing: finish that
                try:
                    rd._lock()
                except FricollError:
                    return None  # the run that holds OUT finished it as it took the lock
                rd._rescue_leftovers()
                return out
            if _exists(afd, "case"):
                return None
            rd._attempt_fd = afd
            message = fill(afd)
            with contextlib.suppress(OSError):  # a full disk: the case is still there
                rd.write("error.txt", message.rstrip("\n") + "\n")
        finally:
            rd._attempt_fd = -1
            os.close(afd)
        try:
            rd._lock()
        except FricollError:
            return attempt
        return rd._to_failed(attempt.name, attempt.name[len(_ATTEMPT) :] + "-killed")
    finally:
        rd._close()


#: what a run of fricoll before the manifest published; replaced where there is no manifest
PUBLISHED = ("case", "profile.csv", "summary.json", "profile.png", "column.png")


def _plain(name: object) -> bool:
    """A name a run may publish: one path component, not hidden, not ``failed``."""
    return (
        isinstance(name, str)
        and bool(name)
        and "/" not in name
        and "\0" not in name
        and not name.startswith(".")
        and name != FAILED
    )


def _free(dir_fd: int, name: str) -> str:
    """``name``, or ``name.N`` where ``name`` is taken in ``dir_fd``."""
    slot, i = name, 1
    while _exists(dir_fd, slot):
        i += 1
        slot = f"{name}.{i}"
    return slot


def _exists(dir_fd: int, name: str) -> bool:
    try:
        os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
        return True
    except FileNotFoundError:
        return False
