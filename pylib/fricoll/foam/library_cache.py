"""Compile the coded granular-stress library once per machine and reuse it in every case.

OpenFOAM looks for a coded object's library at
``<case>/dynamicCode/platforms/<WM_OPTIONS>/lib/lib<name>_<sha1>.so`` and loads it without
compiling when it is there; its sha1 covers only the code entries, which fricoll keeps identical
for every scene. The cache holds one library per (code hash, OpenFOAM version, WM_OPTIONS)::

    <cache>/<key>/lib<name>_<sha1>.so   owner 0644 (root:root as root)
    <cache>/<key>/manifest.json         owner 0644: file, size, sha256, created, OpenFOAM version
    <cache>/<key>.lock                  serialises compiles of one key

The cache folders belong to the process owner (root as root) and are read-only to everyone
else, so the solver account can read and load the library but never change it. Before every use
the library is verified against the manifest (size, then sha256: about 10 ms for the 8.5 MB
library); a missing, truncated, emptied or altered library or manifest is reported through
``notify`` (by default a :class:`LibraryCacheWarning`) and rebuilt, which counts as a compile.

A case gets a symlink to the cached library (made by root while the case is still root-owned,
i.e. before :meth:`~fricoll.foam.environment.FoamEnvironment.hand_over`), not a copy; OpenFOAM
loads it without compiling. Only when the solver account could not follow the link (a cache
below a 0700 folder, as in tests) the case gets a read-only copy instead. A miss
compiles the library by one SIMPLE iteration of a throw-away copy of the case in its own work
folder; the library is read out of that account-owned tree with no-follow opens
(:mod:`fricoll.base.safefs`) and enters the cache by an atomic rename, then the manifest.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
import stat
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from fricoll.base import safefs
from fricoll.base.errors import FricollError, SolverError
from fricoll.foam.case import CODE_NAME, CodedSource
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.runner import run_app

MANIFEST = "manifest.json"
_LIB_NAME = re.compile(rf"^lib{CODE_NAME}_[0-9a-f]{{40}}\.so$")
Notify = Callable[[str], None]


class LibraryCacheWarning(UserWarning):
    """A cached library was missing, corrupt or untrusted and is being rebuilt."""


def cache_key(env: FoamEnvironment, code: CodedSource) -> str:
    h = hashlib.sha1(f"{code.sha1}|{env.version}|{env.wm_options}".encode()).hexdigest()
    return f"{CODE_NAME}-{env.version}-{h[:16]}"


def lib_dir(case: Path, env: FoamEnvironment) -> Path:
    return case / "dynamicCode" / "platforms" / env.wm_options / "lib"


def _mb(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 100_000 else f"{n} bytes"


def _dir_problem(fd: int, what: str) -> str | None:
    st = os.fstat(fd)
    if st.st_uid != os.geteuid():
        return f"{what} is owned by uid {st.st_uid}"
    if st.st_mode & 0o022:
        return f"{what} is writable by group or others"
    return None


def verify(env: FoamEnvironment, code: CodedSource) -> tuple[Path | None, str | None]:
    """Check the cached library of ``code``: ``(path, None)`` when it is intact, else
    ``(None, problem)`` (``problem`` None when there is simply no entry yet)."""
    key = cache_key(env, code)
    key_dir = env.cache_root / key
    try:
        dfd = safefs.open_dir(key_dir)
    except FileNotFoundError:
        return None, None
    except OSError as exc:
        return None, f"cache folder {key_dir} is unusable ({exc.strerror or exc})"
    try:
        if problem := _dir_problem(dfd, f"cache folder {key_dir}"):
            return None, problem
        fd, reason = safefs.open_regular(dfd, MANIFEST, {os.geteuid()})
        if fd is None:
            return None, f"manifest {key_dir / MANIFEST} is missing or unsafe ({reason})"
        try:
            if os.fstat(fd).st_mode & 0o022:
                return None, f"manifest {key_dir / MANIFEST} is writable by group or others"
            with os.fdopen(os.dup(fd), "rb") as fh:
                man = json.loads(fh.read(65536))
            name, size, digest = str(man["file"]), int(man["size"]), str(man["sha256"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            return None, f"manifest {key_dir / MANIFEST} is corrupt ({exc})"
        finally:
            os.close(fd)
        if not _LIB_NAME.match(name):
            return None, f"manifest {key_dir / MANIFEST} names an unexpected file {name!r}"
        lib = key_dir / name
        fd, reason = safefs.open_regular(dfd, name, {os.geteuid()})
        if fd is None:
            return None, f"cached library {lib} is missing or unsafe ({reason})"
        try:
            st = os.fstat(fd)
            if st.st_mode & 0o022:
                return None, f"cached library {lib} is writable by group or others"
            if st.st_size != size:
                return None, (
                    f"cached library {lib} is corrupt (size {_mb(st.st_size)}, expected "
                    f"{_mb(size)})"
                )
            h = hashlib.sha256()
            while chunk := os.read(fd, safefs.CHUNK):
                h.update(chunk)
            if h.hexdigest() != digest:
                return None, f"cached library {lib} is corrupt (sha256 differs from the manifest)"
        finally:
            os.close(fd)
        return lib, None
    finally:
        os.close(dfd)


@contextmanager
def _locked(cache_root: Path, name: str) -> Iterator[None]:
    cache_root.mkdir(parents=True, exist_ok=True, mode=0o755)
    dfd = safefs.open_dir(cache_root)
    try:
        fd = os.open(name, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644, dir_fd=dfd)
    finally:
        os.close(dfd)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _fresh_key_dir(env: FoamEnvironment, key: str) -> int:
    """Open ``cache_root/key`` (created 0755), replacing a folder the process does not own or
    others may write; return its fd."""
    rfd = safefs.open_dir(env.cache_root)
    try:
        for _ in range(2):
            with suppress(FileExistsError):
                os.mkdir(key, 0o755, dir_fd=rfd)
            try:
                fd = os.open(key, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=rfd)
            except OSError as exc:
                if exc.errno not in (errno.ELOOP, errno.ENOTDIR):
                    raise
                os.unlink(key, dir_fd=rfd)
                continue
            if _dir_problem(fd, key) is None:
                os.fchmod(fd, 0o755)
                return fd
            os.close(fd)
            aside = f".{key}.untrusted-{os.urandom(4).hex()}"
            os.rename(key, aside, src_dir_fd=rfd, dst_dir_fd=rfd)
            shutil.rmtree(env.cache_root / aside, ignore_errors=True)
        raise FricollError(f"cannot create a trusted cache folder {env.cache_root / key}")
    finally:
        os.close(rfd)


def _compile(env: FoamEnvironment, case: Path, key_dir_fd: int) -> str:
    """Compile by one iteration of a copy of ``case`` and store the library (then its
    manifest) in the open cache folder; return the library's file name."""
    scratch = env.new_work_case("compile")
    tmp_parent: Path | None = None
    if scratch is None:
        tmp_parent = Path(tempfile.mkdtemp(prefix="fricoll-compile-"))
        scratch = tmp_parent / "case"
    try:
        os.mkdir(scratch, 0o755)
        for part in ("system", "constant", "0"):
            skipped = safefs.copy_tree(case / part, scratch / part, {os.geteuid()})
            if skipped:
                raise FricollError(f"cannot copy {case / part} to compile: {skipped}")
        _one_iteration(scratch / "system" / "controlDict")
        env.hand_over(scratch)
        run_app(env, "blockMesh", scratch)
        run_app(env, "simpleFoam", scratch, log_name="log.compile")
        allowed = {os.geteuid()}
        if env.account is not None:
            import pwd

            allowed.add(pwd.getpwnam(env.account).pw_uid)
        dfd = _open_beneath(scratch, ("dynamicCode", "platforms", env.wm_options, "lib"))
        if dfd is None:
            names: list[str] = []
        else:
            names = sorted(n for n in os.listdir(dfd) if _LIB_NAME.match(n))
        if dfd is None or not names:
            raise SolverError(
                "compilation produced no library",
                ["simpleFoam"],
                scratch,
                scratch / "log.compile",
                _tail(scratch / "log.compile"),
            )
        try:
            fd, reason = safefs.open_regular(dfd, names[0], allowed)
            if fd is None:
                raise FricollError(f"compiled library {names[0]} is unsafe to read: {reason}")
        finally:
            os.close(dfd)
        try:
            _store(env, key_dir_fd, names[0], fd)
        finally:
            os.close(fd)
        return names[0]
    finally:
        if tmp_parent is not None:
            shutil.rmtree(tmp_parent, ignore_errors=True)
        else:
            env.discard(scratch)


def _tail(log: Path) -> str:
    """Last 3000 characters of a root-written log (root created it with O_EXCL)."""
    try:
        with log.open("rb") as fh:
            fh.seek(max(0, log.stat().st_size - 3000))
            return fh.read().decode(errors="replace")
    except OSError:
        return ""


def _open_beneath(top: Path, parts: tuple[str, ...]) -> int | None:
    """Open folder ``top/parts...`` component by component with O_NOFOLLOW; None if absent."""
    fd = safefs.open_dir(top)
    for part in parts:
        try:
            nxt = os.open(part, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=fd)
        except OSError:
            os.close(fd)
            return None
        os.close(fd)
        fd = nxt
    return fd


def _store(env: FoamEnvironment, key_dir_fd: int, name: str, src_fd: int) -> None:
    """Copy the library from ``src_fd`` into the cache (atomic rename), then the manifest."""
    tmp = f".{name}.{os.getpid()}.{os.urandom(4).hex()}.tmp"
    out = safefs.open_new(key_dir_fd, tmp)
    h = hashlib.sha256()
    size = 0
    try:
        while chunk := os.read(src_fd, safefs.CHUNK):
            h.update(chunk)
            size += len(chunk)
            os.write(out, chunk)
        os.fchmod(out, 0o644)
        os.fsync(out)
    finally:
        os.close(out)
    if size == 0:
        os.unlink(tmp, dir_fd=key_dir_fd)
        raise FricollError(f"the compiled library {name} is empty")
    for old in os.listdir(key_dir_fd):  # a library of another name, or the manifest
        if old != tmp and not old.startswith("."):
            os.unlink(old, dir_fd=key_dir_fd)
    os.replace(tmp, name, src_dir_fd=key_dir_fd, dst_dir_fd=key_dir_fd)
    manifest = {
        "file": name,
        "size": size,
        "sha256": h.hexdigest(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "openfoam_version": env.version,
        "wm_options": env.wm_options,
    }
    safefs.write_atomic(key_dir_fd, MANIFEST, (json.dumps(manifest, indent=2) + "\n").encode())


def _one_iteration(control: Path) -> None:
    """Make a controlDict run one iteration and write nothing: entries appended at the end
    override the earlier ones (OpenFOAM keeps the last of a repeated keyword)."""
    with control.open("a") as fh:
        fh.write("\n// fricoll: compile only\nendTime         1;\nwriteInterval   1000;\n")


def _warn(message: str) -> None:
    warnings.warn(message, LibraryCacheWarning, stacklevel=3)


def cached_library(
    env: FoamEnvironment, code: CodedSource, case: Path, notify: Notify | None = None
) -> tuple[Path, bool]:
    """The verified cached library of ``code``, compiled first (from ``case``) when missing
    or corrupt; returns ``(library, compiled)``."""
    notify = notify or _warn
    lib, problem = verify(env, code)
    if lib is not None:
        return lib, False
    key = cache_key(env, code)
    with _locked(env.cache_root, f"{key}.lock"):
        lib, problem2 = verify(env, code)  # another run may have built it meanwhile
        if lib is not None:
            return lib, False
        problem = problem2 or problem
        if problem:
            notify(f"{problem}: rebuilding")
        key_fd = _fresh_key_dir(env, key)
        try:
            name = _compile(env, case, key_fd)
        finally:
            os.close(key_fd)
    lib, problem = verify(env, code)
    if lib is None:
        raise FricollError(f"the library just compiled does not verify: {problem}")
    assert lib.name == name
    return lib, True


def ensure_library(
    env: FoamEnvironment,
    code: CodedSource,
    case: Path,
    notify: Notify | None = None,
    compile_from: Path | None = None,
) -> bool:
    """Link the verified cached library into ``case``; compile (or rebuild) it first when it
    is missing or corrupt, saying why through ``notify`` (default: a LibraryCacheWarning).

    Call it before ``env.hand_over(case)`` (the ``dynamicCode`` folders are then created
    root-owned and handed over with the rest); it is also safe after. Returns True when this
    call compiled. ``compile_from``: a simpleFoam case of the same code to compile with (one
    iteration of it), when ``case`` is another solver's (an interFoam scenario).
    """
    lib, compiled = cached_library(env, code, compile_from or case, notify)
    _link_library(case, env, lib)
    return compiled


def _link_library(case: Path, env: FoamEnvironment, lib: Path) -> None:
    """Create ``dynamicCode/platforms/<WM_OPTIONS>/lib/<lib name> -> lib`` in ``case``.

    Every step is relative to the previous folder's fd with O_NOFOLLOW, so it is safe even in a
    case the solver account already owns (a planted ``dynamicCode`` symlink makes it fail);
    folders created get the case folder's owner (0755, or 0700 when that is the account).
    """
    fd = safefs.open_dir(case)
    st = os.fstat(fd)
    foreign = st.st_uid != os.geteuid()
    try:
        for part in ("dynamicCode", "platforms", env.wm_options, "lib"):
            try:
                os.mkdir(part, 0o700 if foreign else 0o755, dir_fd=fd)
                made = True
            except FileExistsError:
                made = False
            try:
                nxt = os.open(part, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=fd)
            except OSError as exc:
                raise FricollError(
                    f"{case}: cannot use {part!r} for the library link ({exc.strerror}; a "
                    "symlink or file planted there?)"
                ) from None
            os.close(fd)
            fd = nxt
            if made and foreign:
                os.fchown(fd, st.st_uid, st.st_gid)
        with suppress(FileNotFoundError):
            os.unlink(lib.name, dir_fd=fd)
        if env.account is not None and not _reachable(lib):
            # the account could not follow the link (e.g. a cache under a 0700 folder): copy
            _copy_into(lib, fd)
        else:
            os.symlink(os.path.realpath(lib), lib.name, dir_fd=fd)
    finally:
        os.close(fd)


def _reachable(lib: Path) -> bool:
    """Whether any user can read ``lib`` through its resolved path (o+x folders, o+r file)."""
    real = Path(os.path.realpath(lib))
    try:
        if not os.stat(real).st_mode & stat.S_IROTH:
            return False
        return all(os.stat(p).st_mode & stat.S_IXOTH for p in real.parents)
    except OSError:
        return False


def _copy_into(lib: Path, dest_fd: int) -> None:
    """A read-only (0444) copy of the cached library ``lib`` in folder ``dest_fd``."""
    sfd = safefs.open_dir(lib.parent)
    try:
        fd, reason = safefs.open_regular(sfd, lib.name, {os.geteuid()})
    finally:
        os.close(sfd)
    if fd is None:
        raise FricollError(f"cannot copy the cached library {lib}: {reason}")
    try:
        out = safefs.create_file(dest_fd, lib.name, 0o600)
        try:
            while chunk := os.read(fd, safefs.CHUNK):
                os.write(out, chunk)
            os.fchmod(out, 0o444)
        finally:
            os.close(out)
    finally:
        os.close(fd)
