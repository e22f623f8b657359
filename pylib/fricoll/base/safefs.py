"""File operations for root working next to folders an unprivileged account controls.

Threat model: fricoll runs as root and hands a case to the solver account, which runs OpenFOAM's
coded (compiled, user-controlled) code. Anything running as that account may, at any moment,
replace any entry in a folder it owns by a symlink (to ``/etc/shadow``, to a root-only folder),
a FIFO (to block a reader), a hard link or a file of any size. Root must therefore never
follow, chown or open by path anything below an account-owned folder. The rules used here:

- Every path walk goes from an already open folder fd to the next entry with ``dir_fd=`` and
  ``O_NOFOLLOW``: a symlink anywhere fails the open (``ELOOP``) instead of being followed, and
  a folder renamed during the walk keeps its fd, so nothing can be swapped in between the check
  (``fstat`` of the fd) and the use (``fchown``/``fchmod``/``read`` on the same fd).
- Entries are classified with ``lstat`` first and only regular files and folders are opened
  (``O_NONBLOCK``, so a FIFO swapped in after the ``lstat`` cannot block); the fd's ``fstat`` must
  then match the ``lstat`` (same inode), be owned by an allowed uid and have ``st_nlink == 1``
  (a hard link to a root file is never read through).
- :func:`hand_over_tree` gives a tree that root wrote (everything still root-owned, so the
  account cannot touch it yet) to the account bottom-up, the top folder last and only after
  closing it to everyone (0700 root) first: the account gets write access to a folder only
  when everything below it is already done.
- Files root creates use ``O_CREAT | O_EXCL | O_NOFOLLOW`` relative to a folder fd, and are
  renamed into place (:func:`write_atomic`), so a planted name is never written through.
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Callable
from pathlib import Path

_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_FILE_FLAGS = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC
_NEW_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
CHUNK = 1 << 20


class UnsafePath(OSError):
    """A path that root refuses to use: a symlink, a foreign owner, a writable parent."""


def trust_problem(path: Path, uid: int = 0) -> str | None:
    """Why ``path`` (a folder) cannot be trusted by ``uid``, or None when it can.

    Trusted: the folder and every parent, both as written and after resolving symlinks, are
    owned by ``uid`` or root and not writable by group or others, so no other account can
    rename, replace or add anything on the way.
    """
    path = Path(os.path.abspath(path))
    seen: list[Path] = []
    for p in (path, Path(os.path.realpath(path))):
        seen.extend([p, *p.parents])
    for p in dict.fromkeys(seen):
        try:
            st = os.lstat(p)
        except FileNotFoundError:
            return f"{p} does not exist"
        except OSError as exc:
            return f"cannot stat {p}: {exc.strerror}"
        if stat.S_ISLNK(st.st_mode):
            if st.st_uid not in (0, uid):
                return f"{p} is a symlink owned by uid {st.st_uid}"
            continue
        if not stat.S_ISDIR(st.st_mode):
            return f"{p} is not a folder"
        if st.st_uid not in (0, uid):
            return f"{p} is owned by uid {st.st_uid}, not by root"
        if st.st_mode & 0o022:
            return f"{p} is writable by group or others (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def open_dir(path: Path) -> int:
    """Open folder ``path`` for ``dir_fd=`` use; its last component must not be a symlink.

    The parent is opened by its resolved path (callers pass a parent that root trusts).
    """
    path = Path(os.path.abspath(path))
    parent = os.open(os.path.realpath(path.parent), _DIR_FLAGS & ~os.O_NOFOLLOW)
    try:
        return os.open(path.name, _DIR_FLAGS, dir_fd=parent)
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.ENOTDIR):
            raise UnsafePath(exc.errno, f"{path} is not a folder (a symlink?)") from None
        raise
    finally:
        os.close(parent)


def open_regular(dir_fd: int, name: str, allowed_uids: set[int]) -> tuple[int | None, str]:
    """Open ``name`` in ``dir_fd`` for reading if it is a safe regular file.

    Returns ``(fd, "")`` or ``(None, reason)``: symlink, FIFO, device, foreign owner, hard link.
    """
    try:
        st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except OSError as exc:
        return None, f"cannot stat: {exc.strerror}"
    if not stat.S_ISREG(st.st_mode):
        return None, _kind(st.st_mode)
    try:
        fd = os.open(name, _FILE_FLAGS, dir_fd=dir_fd)
    except OSError as exc:
        return None, "symlink" if exc.errno == errno.ELOOP else f"cannot open: {exc.strerror}"
    fst = os.fstat(fd)
    reason = ""
    if (fst.st_dev, fst.st_ino) != (st.st_dev, st.st_ino) or not stat.S_ISREG(fst.st_mode):
        reason = "replaced while being opened"
    elif fst.st_uid not in allowed_uids:
        reason = f"owned by uid {fst.st_uid}"
    elif fst.st_nlink != 1:
        reason = f"has {fst.st_nlink} hard links"
    if reason:
        os.close(fd)
        return None, reason
    os.set_blocking(fd, True)
    return fd, ""


def _kind(mode: int) -> str:
    if stat.S_ISLNK(mode):
        return "symlink"
    if stat.S_ISFIFO(mode):
        return "FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "device"
    if stat.S_ISSOCK(mode):
        return "socket"
    if stat.S_ISDIR(mode):
        return "folder"
    return "not a regular file"


def hand_over_tree(top: Path, uid: int, gid: int) -> None:
    """Give ``top`` (a tree root wrote, all root-owned) to ``uid:gid`` without following links.

    Folders become 0700, files 0600 (0700 when executable). Root-owned symlinks are left as
    they are (never followed, e.g. the link to the cached library); anything not owned by root,
    or not a folder, file or symlink, raises :class:`UnsafePath` (the tree was tampered with).
    """
    fd = open_dir(top)
    try:
        st = os.fstat(fd)
        if st.st_uid != 0:
            raise UnsafePath(errno.EPERM, f"{top} is owned by uid {st.st_uid}, not by root")
        os.fchmod(fd, 0o700)  # nobody but root can enter until the walk is done
        _hand_over_fd(fd, str(top), uid, gid)
        os.fchown(fd, uid, gid)  # last: the account gets the tree only now
    finally:
        os.close(fd)


def _hand_over_fd(dfd: int, where: str, uid: int, gid: int) -> None:
    for name in os.listdir(dfd):
        st = os.stat(name, dir_fd=dfd, follow_symlinks=False)
        path = f"{where}/{name}"
        if st.st_uid != 0:
            raise UnsafePath(errno.EPERM, f"{path} is owned by uid {st.st_uid}, not by root")
        if stat.S_ISLNK(st.st_mode):
            continue
        if stat.S_ISDIR(st.st_mode):
            sub = os.open(name, _DIR_FLAGS, dir_fd=dfd)
            try:
                if os.fstat(sub).st_ino != st.st_ino:
                    raise UnsafePath(errno.EPERM, f"{path} was replaced during the hand-over")
                _hand_over_fd(sub, path, uid, gid)
                os.fchmod(sub, 0o700)
                os.fchown(sub, uid, gid)
            finally:
                os.close(sub)
        elif stat.S_ISREG(st.st_mode):
            fd, reason = open_regular(dfd, name, {0})
            if fd is None:
                raise UnsafePath(errno.EPERM, f"{path}: {reason}")
            try:
                os.fchmod(fd, 0o700 if st.st_mode & 0o111 else 0o600)
                os.fchown(fd, uid, gid)
            finally:
                os.close(fd)
        else:
            raise UnsafePath(errno.EPERM, f"{path} is a {_kind(st.st_mode)}")


KeepLink = Callable[[str, str, os.stat_result], bool]


def copy_tree(
    src: Path,
    dest: Path,
    allowed_uids: set[int],
    owner: tuple[int, int] | None = None,
    keep_link: KeepLink | None = None,
) -> list[str]:
    """Copy folder ``src`` to ``dest`` (which must not exist) without following anything.

    Only folders and regular files owned by ``allowed_uids`` with one link are copied (files
    0644, or 0755 when executable; folders 0755; all under the process umask; modification
    times kept); symlinks are skipped unless ``keep_link(relpath, target, lstat)`` accepts them,
    then they are recreated with the same target. ``owner`` (uid, gid) is given to everything
    created. Returns the skipped entries as ``"relpath: reason"``.
    """
    dest = Path(os.path.abspath(dest))
    pfd = os.open(os.path.realpath(dest.parent), _DIR_FLAGS & ~os.O_NOFOLLOW)
    try:
        return copy_tree_at(src, pfd, dest.name, allowed_uids, owner, keep_link)
    finally:
        os.close(pfd)


def copy_tree_at(
    src: Path,
    parent_fd: int,
    name: str,
    allowed_uids: set[int],
    owner: tuple[int, int] | None = None,
    keep_link: KeepLink | None = None,
) -> list[str]:
    """:func:`copy_tree` into the new folder ``name`` of the open folder ``parent_fd``."""
    sfd = open_dir(src)
    try:
        return copy_tree_fd(sfd, parent_fd, name, allowed_uids, owner, keep_link, str(src))
    finally:
        os.close(sfd)


def copy_tree_fd(
    sfd: int,
    parent_fd: int,
    name: str,
    allowed_uids: set[int],
    owner: tuple[int, int] | None = None,
    keep_link: KeepLink | None = None,
    where: str = "the source",
) -> list[str]:
    """:func:`copy_tree` of the open folder ``sfd`` into the new folder ``name`` of
    ``parent_fd``; ``where`` names the source in the error of a foreign owner."""
    skipped: list[str] = []
    st = os.fstat(sfd)
    if st.st_uid not in allowed_uids:
        raise UnsafePath(errno.EPERM, f"{where} is owned by uid {st.st_uid}")
    os.mkdir(name, 0o700, dir_fd=parent_fd)
    dfd = os.open(name, _DIR_FLAGS, dir_fd=parent_fd)
    try:
        _copy_fd(sfd, dfd, "", allowed_uids, owner, keep_link, skipped)
        _finish(dfd, 0o755, owner, st)
    finally:
        os.close(dfd)
    return skipped


def open_subdir(dir_fd: int, rel: str) -> int:
    """Open the folder ``rel`` (``a/b``) below ``dir_fd``, one component at a time without
    following a link; UnsafePath for a symlink or a non-folder on the way."""
    fd = os.dup(dir_fd)
    try:
        for part in (p for p in rel.split("/") if p):
            if part in (".", ".."):
                raise UnsafePath(errno.EPERM, f"{rel}: no . or .. in a walk")
            try:
                sub = os.open(part, _DIR_FLAGS, dir_fd=fd)
            except OSError as exc:
                if exc.errno in (errno.ELOOP, errno.ENOTDIR):
                    raise UnsafePath(exc.errno, f"{rel}: {part} is not a folder") from None
                raise
            os.close(fd)
            fd = sub
        return fd
    except BaseException:
        os.close(fd)
        raise


def read_regular(dir_fd: int, rel: str, allowed_uids: set[int]) -> tuple[bytes | None, str]:
    """The bytes of the regular file ``rel`` below ``dir_fd`` (no link followed on the way,
    :func:`open_regular` for the file), or ``(None, reason)``."""
    head, _, name = rel.rpartition("/")
    try:
        dfd = open_subdir(dir_fd, head)
    except OSError as exc:
        return None, str(exc) if isinstance(exc, UnsafePath) else f"cannot open: {exc.strerror}"
    try:
        fd, reason = open_regular(dfd, name, allowed_uids)
    finally:
        os.close(dfd)
    if fd is None:
        return None, reason
    with os.fdopen(fd, "rb") as fh:
        return fh.read(), ""


def current_umask() -> int:
    """The process umask, read without changing it (``os.umask`` would, for a moment, for
    every thread); 0o022 where ``/proc/self/status`` has no ``Umask:`` line."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    return 0o022


def _finish(fd: int, mode: int, owner: tuple[int, int] | None, st: os.stat_result) -> None:
    os.fchmod(fd, mode & ~current_umask())
    if owner is not None:
        os.fchown(fd, *owner)
    os.utime(fd, ns=(st.st_atime_ns, st.st_mtime_ns))


def _copy_fd(
    sfd: int,
    dfd: int,
    rel: str,
    allowed: set[int],
    owner: tuple[int, int] | None,
    keep_link: KeepLink | None,
    skipped: list[str],
) -> None:
    for name in sorted(os.listdir(sfd)):
        relpath = f"{rel}{name}"
        try:
            st = os.stat(name, dir_fd=sfd, follow_symlinks=False)
        except OSError as exc:
            skipped.append(f"{relpath}: cannot stat: {exc.strerror}")
            continue
        if stat.S_ISDIR(st.st_mode):
            try:
                sub = os.open(name, _DIR_FLAGS, dir_fd=sfd)
            except OSError as exc:
                skipped.append(f"{relpath}: cannot open: {exc.strerror}")
                continue
            try:
                fst = os.fstat(sub)
                if fst.st_ino != st.st_ino:
                    skipped.append(f"{relpath}: replaced while being opened")
                    continue
                if fst.st_uid not in allowed:
                    skipped.append(f"{relpath}: owned by uid {fst.st_uid}")
                    continue
                os.mkdir(name, 0o700, dir_fd=dfd)
                dsub = os.open(name, _DIR_FLAGS, dir_fd=dfd)
                try:
                    _copy_fd(sub, dsub, relpath + "/", allowed, owner, keep_link, skipped)
                    _finish(dsub, 0o755, owner, fst)
                finally:
                    os.close(dsub)
            finally:
                os.close(sub)
        elif stat.S_ISLNK(st.st_mode):
            target = os.readlink(name, dir_fd=sfd)
            if keep_link is not None and keep_link(relpath, target, st):
                os.symlink(target, name, dir_fd=dfd)
                if owner is not None:
                    os.chown(name, *owner, dir_fd=dfd, follow_symlinks=False)
            else:
                skipped.append(f"{relpath}: symlink")
        else:
            fd, reason = open_regular(sfd, name, allowed)
            if fd is None:
                skipped.append(f"{relpath}: {reason}")
                continue
            try:
                mode = 0o755 if st.st_mode & 0o111 else 0o644
                out = open_new(dfd, name)
                try:
                    while chunk := os.read(fd, CHUNK):
                        os.write(out, chunk)
                    _finish(out, mode, owner, os.fstat(fd))
                finally:
                    os.close(out)
            finally:
                os.close(fd)


def open_new(dir_fd: int, name: str, mode: int = 0o600) -> int:
    """Create ``name`` in ``dir_fd`` for writing; fail if anything (a planted symlink) is there."""
    return os.open(name, _NEW_FLAGS, mode, dir_fd=dir_fd)


def write_atomic(dir_fd: int, name: str, data: bytes, mode: int = 0o644) -> None:
    """Write ``name`` in ``dir_fd`` by a new temporary file (``O_EXCL``), fsync and rename."""
    tmp = f".{name}.{os.getpid()}.{os.urandom(4).hex()}.tmp"
    fd = open_new(dir_fd, tmp)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
        os.fchmod(fd, mode)
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        os.unlink(tmp, dir_fd=dir_fd)
        raise
    os.close(fd)
    os.replace(tmp, name, src_dir_fd=dir_fd, dst_dir_fd=dir_fd)


def create_file(dir_fd: int, name: str, mode: int = 0o644) -> int:
    """Create ``name`` in ``dir_fd`` afresh for writing: an existing entry (a symlink planted
    there, a FIFO) is unlinked first, never opened; return the fd."""
    try:
        os.unlink(name, dir_fd=dir_fd)
    except FileNotFoundError:
        pass
    except IsADirectoryError:
        raise UnsafePath(errno.EISDIR, f"{name} is a folder") from None
    return open_new(dir_fd, name, mode)
