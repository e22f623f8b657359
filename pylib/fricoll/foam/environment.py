"""Where OpenFOAM is, the environment its applications run with, and who runs them.

``scripts/setup-openfoam.sh`` writes ``/opt/fricoll/openfoam-env.json`` (override with
``FRICOLL_OPENFOAM_ENV``): the variables OpenFOAM's ``etc/bashrc`` would set, so no shell is
sourced per run. OpenFOAM refuses coded objects as root (``dynamicCode::checkSecurity``); when
fricoll runs as root, applications run as the unprivileged account (``FRICOLL_USER``, default
``fricoll``).

Layout (made by ``scripts/setup-openfoam.sh``; ``FRICOLL_WORK_ROOT`` and ``FRICOLL_CACHE``
override the two folders)::

    /var/lib/fricoll          root:root    0755
    /var/lib/fricoll/home     account      0700  the account's $HOME (WM_PROJECT_USER_DIR, ...)
    /var/lib/fricoll/runs     root:root    0711  work folders, one per run
      <label>-<random>/       root:root    0711  with a root-owned owner.json (pid, start time)
        case/                 account      0700  handed over once root has written it
    /var/lib/fricoll/cache    root:root    0755  compiled libraries + manifests, root:root 0644

Threat model. The account runs OpenFOAM's coded fvOption, i.e. compiled code; assume whoever
holds the account (or any process running as it) is hostile. It can write its home (which
OpenFOAM's PATH and LD_LIBRARY_PATH name: ``$WM_PROJECT_USER_DIR/platforms/*/bin`` and
``.../lib``) and, after the hand-over, its case folder, where it may plant symlinks, FIFOs and
hard links at any moment. What root does, and why it is safe:

- Root starts exactly ``/usr/sbin/runuser -u ACCOUNT -- /usr/bin/env -i -C CASE K=V... APP``,
  both programs by absolute path (checked: root-owned, not group/world-writable, in such
  folders), with a minimal environment of its own (:meth:`FoamEnvironment.popen_env`: system
  PATH, no LD_LIBRARY_PATH) and working directory ``/``. OpenFOAM's environment reaches only the
  child, after runuser has dropped to the account: root never searches an account folder for a
  program or a library.
- The account's home is not the runs or cache folder, and the work root, the cache root and
  all their parents must be root-owned and not group/world-writable (:func:`find_openfoam`
  refuses otherwise), so the account cannot rename, replace or add anything root walks through.
- Root writes a case into a fresh root-owned work folder while everything is root-owned
  (:meth:`new_work_case`), then hands it over with fd-based, no-follow operations, bottom-up,
  the case folder last (:meth:`hand_over`, :func:`fricoll.base.safefs.hand_over_tree`).
- Root reads results back only by :meth:`retrieve` (``O_NOFOLLOW`` opens relative to folder fds,
  regular files with one link owned by the account or root), writes logs through fds it created
  with ``O_EXCL | O_NOFOLLOW``, and deletes work folders with the fd-based ``shutil.rmtree``.
- The compiled-library cache is root-owned and verified (size, sha256) before every use; a case
  gets a root-owned symlink to the cached library (see :mod:`fricoll.foam.library_cache`).
"""

from __future__ import annotations

import contextlib
import json
import os
import pwd
import re
import shutil
import stat
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from fricoll.base import results_dir, safefs
from fricoll.base.errors import FricollError, OpenFOAMNotFound

DEFAULT_ENV_FILE = Path("/opt/fricoll/openfoam-env.json")
SETUP_HINT = "run scripts/setup-openfoam.sh (as root) or scripts/setup.sh"
RUNUSER = "/usr/sbin/runuser"
ENV_PROGRAM = "/usr/bin/env"
#: environment of the processes root starts itself (runuser): nothing from OpenFOAM's
ROOT_ENV = {"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8"}
OWNER_FILE = "owner.json"
STALE_UNOWNED_S = 3600.0  #: a work folder without a readable owner.json is stale after this
RECONSTRUCT_TIMEOUT_S = 1800.0  #: reconstructPar of a killed parallel run's frames, at most
_LABEL = re.compile(r"[^A-Za-z0-9._-]")


@dataclass(frozen=True)
class FoamEnvironment:
    """An OpenFOAM installation usable for coded fvOptions."""

    env: dict[str, str]  #: complete environment for OpenFOAM applications
    version: str  #: e.g. "v1912"
    wm_options: str  #: e.g. "linux64GccDPInt32Opt" (names the dynamicCode platform folder)
    account: str | None  #: user that runs applications, None to run as ourselves
    work_root: Path | None  #: root-owned folder holding the work folders (None: in place)
    cache_root: Path  #: compiled-library cache

    def command(self, argv: list[str], cwd: Path | None = None) -> list[str]:
        """``argv`` as run by the solver account when needed.

        As root: ``/usr/sbin/runuser -u ACCOUNT -- /usr/bin/env -i [-C cwd] K=V... argv``, so
        the OpenFOAM environment (and the working directory ``cwd``) applies only to the
        child, which already runs as the account. Without an account ``argv`` unchanged.
        """
        if self.account is None:
            return list(argv)
        if not argv or "=" in argv[0]:
            raise ValueError(f"command {argv!r}: the program name must not be empty or hold '='")
        runuser, env_prog = _trusted_programs()
        chdir = ["-C", str(cwd)] if cwd is not None else []
        assign = [f"{k}={v}" for k, v in sorted(self.env.items()) if "=" not in k and k]
        if cwd is not None:
            assign.append(f"PWD={cwd}")
        return [runuser, "-u", self.account, "--", env_prog, "-i", *chdir, *assign, *argv]

    def popen_env(self) -> dict[str, str]:
        """Environment for the process fricoll starts itself.

        As root a minimal one (system PATH, no library path, nothing of OpenFOAM's: that goes
        to the child through :meth:`command`); otherwise the full OpenFOAM environment.
        """
        if self.account is None:
            return dict(self.env)
        return dict(ROOT_ENV)

    def _ids(self) -> tuple[int, int]:
        assert self.account is not None
        pw = pwd.getpwnam(self.account)
        return pw.pw_uid, pw.pw_gid

    def new_work_case(
        self,
        label: str,
        rescue_to: Path | None = None,
        rescue_owner: tuple[int, int] | None = None,
    ) -> Path | None:
        """Create a root-owned work folder ``work_root/<label>-<random>/`` (0711, with
        ``owner.json``) and return its not yet existing ``case`` subfolder, for root to write
        the case into before :meth:`hand_over`. None without an account (work in place).

        ``rescue_to``: the run's attempt folder in its results (``ResultsDir.attempt``, its
        files for ``rescue_owner``), where :meth:`clean_stale_work` copies the case should the
        run's process be killed."""
        if self.account is None or self.work_root is None:
            return None
        name = f"{_LABEL.sub('_', label)[:64] or 'case'}-{os.urandom(6).hex()}"
        root_fd = os.open(self.work_root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        try:
            os.mkdir(name, 0o700, dir_fd=root_fd)
            wfd = os.open(name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=root_fd)
            try:
                os.fchmod(wfd, 0o711)
                owner = {
                    "pid": os.getpid(),
                    "start_time": process_start_time(os.getpid()),
                    "created": time.time(),
                    "rescue_to": None if rescue_to is None else os.path.abspath(rescue_to),
                    "rescue_owner": None if rescue_owner is None else list(rescue_owner),
                }
                safefs.write_atomic(wfd, OWNER_FILE, json.dumps(owner).encode(), 0o644)
            finally:
                os.close(wfd)
        finally:
            os.close(root_fd)
        return self.work_root / name / "case"

    def hand_over(self, case: Path) -> None:
        """Give ``case`` (written by root, all root-owned) to the solver account: folders 0700,
        files 0600/0700, no-follow and fd-based, the top folder last (no-op without account).

        Raises :class:`~fricoll.base.safefs.UnsafePath` when the tree holds anything root did
        not create (a foreign owner, a FIFO, a device).
        """
        if self.account is None:
            return
        safefs.hand_over_tree(case, *self._ids())

    def _rescue(self, case: Path, owner: _Owner) -> Path | None:
        """Copy ``case`` of a killed run into its attempt folder, moved to ``failed/``; return
        where it went, None if nothing was kept (no case, the results gone or not safe)."""
        try:
            if not stat.S_ISDIR(os.lstat(case).st_mode) or owner.rescue_to is None:
                return None
        except OSError:
            return None
        started = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
        rebuilt = ""
        if _decomposed(case):  # before the copy: the frames out of processor*/
            why = self.reconstruct_frames(case)
            done = "its frames were reconstructed out of processor*/ (reconstructPar -newTimes)"
            rebuilt = f"; {why or done}"

        def fill(attempt_fd: int) -> str:
            with contextlib.suppress(OSError):  # e.g. a full disk: error.txt still says why
                safefs.copy_tree_at(
                    case, attempt_fd, "case", self._allowed(), owner.rescue_owner, self._keep
                )
            return (
                f"the run's process (pid {owner.pid}) ended before it finished (SIGKILL, a "
                f"crash or the machine's end); its case was copied out of the solver's work "
                f"folder by fricoll (pid {os.getpid()}) on {started}{rebuilt}"
            )

        return results_dir.rescue_attempt(owner.rescue_to, owner.rescue_owner, fill)

    def reconstruct_frames(self, case: Path) -> str | None:
        """``reconstructPar -newTimes`` in the decomposed ``case`` (processor0/ and
        system/decomposeParDict; lstat only), run as the solver account in its own work case,
        or by ourselves without one (then ``case`` is our own): a parallel run killed
        outright leaves its frames in processor*/ only. None when done or not decomposed;
        else why not all of them (a frame cut short by the kill fails it, the frames before
        it written)."""
        if not _decomposed(case):
            return None
        cmd = self.command(["reconstructPar", "-case", str(case), "-newTimes"], cwd=case)
        try:
            done = subprocess.run(
                cmd, cwd="/" if self.account is not None else case, env=self.popen_env(),
                stdin=subprocess.DEVNULL, capture_output=True, text=True, errors="replace",
                timeout=RECONSTRUCT_TIMEOUT_S,
            )  # fmt: skip
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"reconstructPar -newTimes did not run: {exc}"
        if done.returncode == 0:
            return None
        tail = " | ".join((done.stdout + done.stderr).strip().splitlines()[-4:])
        return (
            f"reconstructPar -newTimes ended with code {done.returncode} (a frame cut short "
            f"by the kill; the frames before it are reconstructed): {tail}"
        )

    def _allowed(self) -> set[int]:
        """The owners of what is copied out of a case: root, us, the solver account."""
        allowed = {0, os.geteuid()}
        if self.account is not None:
            allowed.add(self._ids()[0])
        return allowed

    def _keep(self, rel: str, target: str, st: os.stat_result) -> bool:
        """Keep a case's link to the cached library (root-owned, into the cache)."""
        cache = os.path.realpath(self.cache_root)
        return (
            st.st_uid == os.geteuid()
            and os.path.isabs(target)
            and os.path.normpath(target).startswith(cache + os.sep)
        )

    def retrieve(self, case: Path, dest: Path, owner: tuple[int, int] | None) -> list[str]:
        """Copy the account-owned ``case`` tree to ``dest`` (must not exist; its parent must be
        a folder root trusts) without following anything; return the skipped entries.

        Copied: folders and regular files owned by the account or root with one link; the
        root-owned link to the cached library is recreated. Skipped (``"relpath: reason"``):
        symlinks, FIFOs, devices, sockets, hard links, foreign files. Everything created gets
        ``owner`` (uid, gid) when given.
        """
        return safefs.copy_tree(case, dest, self._allowed(), owner, self._keep)

    def discard(self, case: Path) -> None:
        """Remove the work folder of ``case`` (``case.parent``) as root (no-op without an
        account). Only a direct child of ``work_root`` is removed."""
        if self.account is None or self.work_root is None:
            return
        work = Path(os.path.abspath(case)).parent
        if work.parent != Path(os.path.abspath(self.work_root)):
            raise FricollError(f"{case} is not in a work folder of {self.work_root}: not removing")
        assert shutil.rmtree.avoids_symlink_attacks
        try:
            st = os.lstat(work)
        except FileNotFoundError:
            return
        if stat.S_ISDIR(st.st_mode):
            shutil.rmtree(work)

    def clean_stale_work(self, notify: Callable[[str], None] | None = None) -> list[Path]:
        """Remove work folders whose owner process is gone (pid absent or reused), and folders
        without a readable root-owned ``owner.json`` older than an hour; return them.

        A killed run's case is first copied to the results it was for (``rescue_to`` of
        :meth:`new_work_case`: ``OUT/failed/<stamp>-killed/case``, with ``error.txt``), and
        ``notify`` is told where."""
        if self.account is None or self.work_root is None:
            return []
        removed: list[Path] = []
        try:
            entries = list(os.scandir(self.work_root))
        except FileNotFoundError:
            return []
        now = time.time()
        for entry in entries:
            path = Path(entry.path)
            try:
                st = entry.stat(follow_symlinks=False)
            except FileNotFoundError:
                continue
            if not stat.S_ISDIR(st.st_mode):
                continue
            owner = _read_owner(path)
            if owner is None:
                stale = now - st.st_mtime > STALE_UNOWNED_S
            else:
                now_start = process_start_time(owner.pid)
                stale = now_start is None or (owner.start is not None and now_start != owner.start)
            if stale:
                if owner is not None and owner.rescue_to is not None:
                    try:
                        kept = self._rescue(path / "case", owner)
                    except Exception as exc:  # never let a rescue stop the runs after it
                        kept = None
                        if notify is not None:
                            notify(f"the case of a killed run (pid {owner.pid}) not kept: {exc}")
                    if kept is not None and notify is not None:
                        notify(
                            f"the results of a run (pid {owner.pid}) killed while publishing "
                            f"them, complete, published in {kept}"
                            if kept == owner.rescue_to.parent
                            else f"the case of a killed run (pid {owner.pid}) kept at {kept}/case"
                        )
                shutil.rmtree(path, ignore_errors=True)
                removed.append(path)
        return removed


@dataclass(frozen=True)
class _Owner:
    """A work folder's ``owner.json``."""

    pid: int
    start: int | None  #: the process's start time (clock ticks since boot)
    rescue_to: Path | None  #: the attempt folder of its results (absolute)
    rescue_owner: tuple[int, int] | None  #: (uid, gid) of those results


def _decomposed(case: Path) -> bool:
    """Whether ``case`` has processor0/ and system/decomposeParDict (lstat: no last link
    followed; what runs in it runs as its owner)."""
    try:
        parts = os.lstat(case / "processor0").st_mode
        decomposed = os.lstat(case / "system" / "decomposeParDict").st_mode
    except OSError:
        return False
    return stat.S_ISDIR(parts) and stat.S_ISREG(decomposed)


def _read_owner(work: Path) -> _Owner | None:
    """The root-owned ``owner.json`` in ``work``, None if unreadable."""
    try:
        dfd = safefs.open_dir(work)
    except OSError:
        return None
    try:
        fd, _reason = safefs.open_regular(dfd, OWNER_FILE, {0})
        if fd is None:
            return None
        with os.fdopen(fd, "rb") as fh:
            data = json.loads(fh.read(4096))
        start, to, ids = data.get("start_time"), data.get("rescue_to"), data.get("rescue_owner")
        return _Owner(
            int(data["pid"]),
            None if start is None else int(start),
            Path(to) if isinstance(to, str) and os.path.isabs(to) else None,
            (int(ids[0]), int(ids[1])) if isinstance(ids, list) and len(ids) == 2 else None,
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None
    finally:
        os.close(dfd)


def process_start_time(pid: int) -> int | None:
    """Start time of process ``pid`` in clock ticks since boot (``/proc/PID/stat`` field 22),
    None when there is no such process."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(text[text.rindex(")") + 2 :].split()[19])


@lru_cache(maxsize=1)
def _trusted_programs() -> tuple[str, str]:
    for prog in (RUNUSER, ENV_PROGRAM):
        problem = _program_problem(Path(prog))
        if problem:
            raise OpenFOAMNotFound(
                f"{prog} is needed to run OpenFOAM as the solver account but {problem}; "
                "reinstall it from the distribution (util-linux / coreutils)"
            )
    return RUNUSER, ENV_PROGRAM


def _program_problem(prog: Path) -> str | None:
    try:
        st = os.lstat(prog)
    except OSError:
        return "it does not exist"
    if not stat.S_ISREG(st.st_mode):
        return "it is not a regular file"
    if st.st_uid != 0 or st.st_mode & 0o022:
        return (
            f"it is not root-owned and read-only to others (uid {st.st_uid}, mode {st.st_mode:o})"
        )
    return safefs.trust_problem(prog.parent)


def _env_file() -> Path:
    return Path(os.environ.get("FRICOLL_OPENFOAM_ENV", DEFAULT_ENV_FILE))


@lru_cache(maxsize=1)
def find_openfoam() -> FoamEnvironment:
    """Locate OpenFOAM and the solver account; raise :class:`OpenFOAMNotFound` with a hint."""
    path = _env_file()
    try:
        env = json.loads(path.read_text())
    except FileNotFoundError:
        raise OpenFOAMNotFound(
            f"OpenFOAM environment file {path} not found: {SETUP_HINT}"
        ) from None
    except (OSError, json.JSONDecodeError) as exc:
        raise OpenFOAMNotFound(f"cannot read {path}: {exc}: {SETUP_HINT}") from None
    env = {str(k): str(v) for k, v in env.items()}
    for key in ("WM_PROJECT_DIR", "WM_PROJECT_VERSION", "WM_OPTIONS"):
        if key not in env:
            raise OpenFOAMNotFound(f"{path} lacks {key}: {SETUP_HINT}")
    if not Path(env["WM_PROJECT_DIR"], "wmake").is_dir():
        raise OpenFOAMNotFound(
            f"no wmake under {env['WM_PROJECT_DIR']} (needed to compile "
            f"coded fvOptions): {SETUP_HINT}"
        )
    account: str | None = None
    work_root: Path | None = None
    if os.geteuid() == 0:
        account = os.environ.get("FRICOLL_USER", "fricoll")
        try:
            pw = pwd.getpwnam(account)
        except KeyError:
            raise OpenFOAMNotFound(
                f"running as root, but the unprivileged account {account!r} that must run "
                f"OpenFOAM's coded objects does not exist: {SETUP_HINT}"
            ) from None
        if pw.pw_uid == 0:
            raise OpenFOAMNotFound(f"FRICOLL_USER={account!r} is root: it must be unprivileged")
        base = Path("/var/lib") / account
        work_root = Path(os.environ.get("FRICOLL_WORK_ROOT", base / "runs"))
        cache_root = Path(os.environ.get("FRICOLL_CACHE", base / "cache"))
        for what, folder in (("work root", work_root), ("cache", cache_root)):
            problem = safefs.trust_problem(folder)
            if problem:
                raise OpenFOAMNotFound(
                    f"the {what} {folder} is not safe for root to use: {problem} (the solver "
                    f"account {account!r} could swap files in it); it and every parent must be "
                    f"owned by root and not writable by group or others: {SETUP_HINT}, or "
                    "chown root:root / chmod go-w the folder named"
                )
        env["HOME"] = pw.pw_dir
        env["USER"] = env["LOGNAME"] = account
    else:
        xdg = os.environ.get("XDG_CACHE_HOME", str(Path.home() / ".cache"))
        cache_root = Path(os.environ.get("FRICOLL_CACHE", Path(xdg) / "fricoll"))
        env.setdefault("HOME", str(Path.home()))
    env["FOAM_SIGFPE"] = "true"  # a NaN stops the solver at once instead of spreading
    return FoamEnvironment(
        env=env,
        version=env["WM_PROJECT_VERSION"],
        wm_options=env["WM_OPTIONS"],
        account=account,
        work_root=work_root,
        cache_root=cache_root,
    )
