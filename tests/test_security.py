"""Attacks on the root <-> solver-account boundary, run as root with a throw-away account.

Each test plays the attacker holding the solver account (issue 11): planted programs and
libraries in the folders of OpenFOAM's PATH and LD_LIBRARY_PATH, symlinks raced into work
folders, a cache it would like to write, symlinks and FIFOs left for root to copy. A test passes
when the attack does not escalate; where possible it first shows that the attack is real (the
planted file is what the old behaviour would have used).
"""

from __future__ import annotations

import dataclasses
import json
import os
import pwd
import secrets
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from fricoll.base.errors import FricollError, OpenFOAMNotFound, SolverError
from fricoll.base.safefs import UnsafePath, trust_problem
from fricoll.core.scene import default_scene
from fricoll.foam.case import coded_source, write_case
from fricoll.foam.environment import (
    ENV_PROGRAM,
    RUNUSER,
    FoamEnvironment,
    _env_file,
    find_openfoam,
)
from fricoll.foam.library_cache import cache_key, cached_library, ensure_library, verify
from fricoll.foam.runner import run_app


@contextmanager
def _environment(overrides: dict[str, str]) -> Iterator[None]:
    """``find_openfoam`` as it sees ``overrides`` (the variables and its cache restored)."""
    saved = {k: os.environ.get(k) for k in overrides}
    os.environ.update(overrides)
    find_openfoam.cache_clear()
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        find_openfoam.cache_clear()


pytestmark = [
    pytest.mark.openfoam,
    pytest.mark.skipif(os.geteuid() != 0, reason="the account boundary exists only as root"),
]


@dataclasses.dataclass
class Account:
    name: str
    uid: int
    gid: int
    base: Path  #: root-owned 0755 folder holding home, runs, cache
    home: Path
    env: FoamEnvironment
    markers: Path  #: account-writable folder where planted programs report their uid


def as_account(acct: Account, *argv: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run ``argv`` as the throw-away account (the attacker), with a minimal environment."""
    cmd = [RUNUSER, "-u", acct.name, "--", ENV_PROGRAM, "-i", "PATH=/usr/bin:/bin", *argv]
    return subprocess.run(cmd, capture_output=True, text=True, check=check, cwd="/", timeout=60)


@pytest.fixture(scope="session")
def acct(foam: FoamEnvironment) -> Iterator[Account]:
    """A fresh system account with its own root-owned work root and cache; removed at the end.

    The cache is seeded with the machine's verified library (compiled there if missing) so
    that only the corruption tests compile.
    """
    if foam.account is None:
        pytest.skip("not root")
    name = f"fsec{secrets.token_hex(4)}"
    base = Path(f"/var/lib/fricoll-sec-{secrets.token_hex(4)}")
    home = base / "home"
    base.mkdir(mode=0o755)
    os.chmod(base, 0o755)
    try:
        subprocess.run(
            [
                "useradd",
                "--system",
                "--no-create-home",
                "--user-group",
                "--home-dir",
                str(home),
                "--shell",
                "/usr/sbin/nologin",
                name,
            ],
            check=True,
            capture_output=True,
        )
        pw = pwd.getpwnam(name)
        home.mkdir(mode=0o700)
        os.chown(home, pw.pw_uid, pw.pw_gid)
        (base / "runs").mkdir()
        os.chmod(base / "runs", 0o711)
        (base / "cache").mkdir()
        os.chmod(base / "cache", 0o755)
        # OpenFOAM's environment as setup-openfoam.sh would capture it for this account
        text = _env_file().read_text()
        text = text.replace(foam.env["HOME"], str(home))
        text = text.replace(f"/{foam.account}-{foam.version}", f"/{name}-{foam.version}")
        (base / "openfoam-env.json").write_text(text)
        overrides = {
            "FRICOLL_USER": name,
            "FRICOLL_WORK_ROOT": str(base / "runs"),
            "FRICOLL_CACHE": str(base / "cache"),
            "FRICOLL_OPENFOAM_ENV": str(base / "openfoam-env.json"),
        }
        with _environment(overrides):
            env = find_openfoam()
        assert env.account == name and env.work_root == base / "runs"
        markers = home / "markers"
        as_account_tmp = Account(name, pw.pw_uid, pw.pw_gid, base, home, env, markers)
        as_account(as_account_tmp, "mkdir", "-m", "0777", str(markers))
        _seed_cache(foam, env)
        yield as_account_tmp
    finally:
        subprocess.run(["userdel", name], capture_output=True)
        subprocess.run(["groupdel", name], capture_output=True)
        shutil.rmtree(base, ignore_errors=True)


def _seed_cache(main: FoamEnvironment, env: FoamEnvironment) -> None:
    code = coded_source()
    lib, _ = verify(main, code)
    if lib is None:  # compile once in the machine's cache (other tests need it too)
        scratch = main.new_work_case("seed")
        assert scratch is not None
        try:
            write_case(default_scene(), scratch, code)
            lib, _ = cached_library(main, code, scratch)
        finally:
            main.discard(scratch)
    key_dir = env.cache_root / cache_key(env, code)
    key_dir.mkdir(mode=0o755)
    for f in (lib, lib.parent / "manifest.json"):
        shutil.copyfile(f, key_dir / f.name, follow_symlinks=False)
        os.chmod(key_dir / f.name, 0o644)
    assert verify(env, code)[0] is not None


@dataclasses.dataclass
class Run:
    case: Path
    dest: Path
    compiled: bool
    skipped: list[str]
    error: SolverError | None
    messages: list[str]


def run_case(
    acct: Account,
    dest: Path,
    after_hand_over: Callable[[Path], None] | None = None,
    monitor: Callable[[str], str | None] | None = None,
) -> Run:
    """The pipeline's order: work case, write, link library, hand over, run, retrieve, discard."""
    env = acct.env
    messages: list[str] = []
    case = env.new_work_case("sec")
    assert case is not None
    error: SolverError | None = None
    try:
        write_case(default_scene(), case, coded_source())
        compiled = ensure_library(env, coded_source(), case, notify=messages.append)
        env.hand_over(case)
        if after_hand_over is not None:
            after_hand_over(case)
        try:
            run_app(env, "blockMesh", case)
            run_app(env, "simpleFoam", case, monitor=monitor)
        except SolverError as exc:
            error = exc
        skipped = env.retrieve(case, dest, None)
    finally:
        env.discard(case)
    assert not case.parent.exists()
    return Run(case, dest, compiled, skipped, error, messages)


def _uid_markers(acct: Account) -> list[str]:
    return sorted(
        line for f in acct.markers.glob("*") for line in f.read_text().split() if line.strip()
    )


def _account_folders(acct: Account, var: str) -> list[Path]:
    """Folders of the child's ``var`` (a path list) that lie in the account's home."""
    return [Path(d) for d in acct.env.env[var].split(":") if d.startswith(str(acct.home) + "/")]


# ----------------------------------------------------------------------------- PATH

_WRITE_EXE = 'cat > "$1"; chmod 755 "$1"'


def test_planted_runuser_and_env_never_run_as_root(acct: Account, tmp_path: Path) -> None:
    folders = _account_folders(acct, "PATH")
    assert folders, "OpenFOAM's PATH names no folder of the account: nothing to attack"
    script = textwrap.dedent(
        f"""\
        #!/bin/sh
        id -u >> {acct.markers}/$(basename "$0").$$
        exec /usr/bin/$(basename "$0") "$@"
        """
    )
    for d in folders:
        as_account(acct, "mkdir", "-p", str(d))
        for prog in ("runuser", "env"):
            subprocess.run(
                [RUNUSER, "-u", acct.name, "--", "sh", "-c", _WRITE_EXE, "-", str(d / prog)],
                input=script,
                text=True,
                check=True,
            )
    # the attack is real: with OpenFOAM's PATH, a lookup of runuser finds the planted script
    assert shutil.which("runuser", path=acct.env.env["PATH"]) == str(folders[0] / "runuser")
    cmd = acct.env.command(["simpleFoam"], cwd=Path("/"))
    assert cmd[0] == "/usr/sbin/runuser" and cmd[4] == "/usr/bin/env"
    run = run_case(acct, tmp_path / "out")
    assert "0" not in _uid_markers(acct)  # no planted program ran as root
    assert run.error is None, run.error
    for f in acct.markers.glob("*"):
        f.unlink()


# ----------------------------------------------------------------------------- LD_LIBRARY_PATH

_CONSTRUCTOR = r"""
#include <stdio.h>
#include <unistd.h>
__attribute__((constructor)) static void planted(void) {
    char p[512];
    snprintf(p, sizeof p, "%s/libpam.%d", MARKERS, (int)getpid());
    FILE *f = fopen(p, "a");
    if (f) { fprintf(f, "%d\n", (int)getuid()); fclose(f); }
}
"""


def _root_processes_of(case: Path) -> list[tuple[int, dict[str, str], list[str]]]:
    """(pid, environment, argv) of every uid-0 process whose command line names ``case``."""
    found = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            if p.stat().st_uid != 0:
                continue
            argv = p.joinpath("cmdline").read_bytes().decode().split("\0")
            if str(case) not in argv:
                continue
            raw = p.joinpath("environ").read_bytes().decode().split("\0")
        except OSError:
            continue
        env = dict(kv.split("=", 1) for kv in raw if "=" in kv)
        found.append((int(p.name), env, argv))
    return found


def test_root_environment_holds_no_account_folder(acct: Account, tmp_path: Path) -> None:
    env = acct.env
    root_env = env.popen_env()
    assert set(root_env) <= {"PATH", "LANG", "LC_ALL"}
    for d in root_env["PATH"].split(":"):
        assert trust_problem(Path(d)) is None, d
    lib_folders = _account_folders(acct, "LD_LIBRARY_PATH")
    assert lib_folders, "OpenFOAM's LD_LIBRARY_PATH names no folder of the account"
    # the attack is real: the old launch (root with OpenFOAM's environment) searched there
    for d in lib_folders:
        as_account(acct, "mkdir", "-p", str(d))
        as_account(acct, "touch", str(d / "libpam.so.0"))
    old = subprocess.run(
        [RUNUSER, "-u", acct.name, "--", "/bin/true"],
        env={**env.env, "LD_DEBUG": "libs"},
        capture_output=True,
        text=True,
    )
    assert f"trying file={lib_folders[0]}/libpam.so.0" in old.stderr
    # a real library with a constructor that reports its uid
    src = tmp_path / "planted.c"
    src.write_text(_CONSTRUCTOR)
    so = tmp_path / "libpam.so.0"
    subprocess.run(
        ["gcc", "-shared", "-fPIC", f'-DMARKERS="{acct.markers}"', "-o", str(so), str(src)],
        check=True,
    )
    for d in lib_folders:
        subprocess.run(
            [RUNUSER, "-u", acct.name, "--", "sh", "-c", f"cat > {d}/libpam.so.0"],
            stdin=so.open("rb"),
            check=True,
        )
    seen: dict[int, tuple[dict[str, str], list[str]]] = {}
    stop = threading.Event()

    def watch(case: Path) -> None:  # every uid-0 process of the run, while it runs
        def poll() -> None:
            while not stop.is_set():
                for pid, penv, argv in _root_processes_of(case):
                    seen.setdefault(pid, (penv, argv))
                time.sleep(0.002)

        threading.Thread(target=poll, daemon=True).start()

    try:
        run = run_case(acct, tmp_path / "out", after_hand_over=watch)
    finally:
        stop.set()
    assert run.error is None, run.error
    assert seen, "no root process of the run was observed"
    for penv, argv in seen.values():
        assert argv[0] == RUNUSER, argv
        assert "LD_LIBRARY_PATH" not in penv and "LD_PRELOAD" not in penv
        assert set(penv) <= {"PATH", "LANG", "LC_ALL"}, sorted(penv)
    assert "0" not in _uid_markers(acct)
    for f in acct.markers.glob("*"):
        f.unlink()


# ----------------------------------------------------------------------------- symlink race

_RACER = r"""
import os, sys, time
runs, target, stop = sys.argv[1], sys.argv[2], sys.argv[3]
while not os.path.exists(stop):
    cases = set()
    for pid in os.listdir("/proc"):
        try:
            argv = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        cases.update(a.decode() for a in argv if a.startswith(runs.encode()))
    for case in cases:
        for d in (case, os.path.dirname(case)):
            for name in ("dynamicCode", "log.simpleFoam", "log.blockMesh", "x"):
                p = os.path.join(d, name)
                try:
                    if not os.path.islink(p):
                        if os.path.isdir(p):
                            os.rename(p, p + ".moved")
                        elif os.path.exists(p):
                            os.unlink(p)
                        os.symlink(target if name != "log.simpleFoam" else target + "/secret", p)
                except OSError:
                    pass
    time.sleep(0.001)
"""


def test_dynamiccode_symlink_race(acct: Account, tmp_path: Path) -> None:
    target = acct.base / "target"
    target.mkdir(mode=0o700)
    os.chmod(target, 0o711)  # the account may name it, not write it
    secret = target / "secret"
    secret.write_text("root only\n")
    os.chmod(secret, 0o600)
    before = {p.name: p.lstat() for p in [target, secret]}
    stop = acct.home / "stop-racer"
    racer = subprocess.Popen(
        [
            RUNUSER,
            "-u",
            acct.name,
            "--",
            sys.executable,
            "-c",
            _RACER,
            str(acct.env.work_root),
            str(target),
            str(stop),
        ],
        env={"PATH": "/usr/bin:/bin"},
        cwd="/",
        start_new_session=True,
    )
    try:

        def plant(case: Path) -> None:  # the attacker at its best: right after the hand-over
            as_account(acct, "mv", str(case / "dynamicCode"), str(case / "dynamicCode.old"))
            as_account(acct, "ln", "-s", str(target), str(case / "dynamicCode"))

        for i in range(4):
            run_case(acct, tmp_path / f"out{i}", after_hand_over=plant if i == 0 else None)
        # the legacy order (link after the hand-over) meets the planted link and refuses
        case = acct.env.new_work_case("legacy")
        assert case is not None
        try:
            write_case(default_scene(), case, coded_source())
            acct.env.hand_over(case)
            as_account(acct, "ln", "-s", str(target), str(case / "dynamicCode"))
            with pytest.raises(FricollError, match="dynamicCode"):
                ensure_library(acct.env, coded_source(), case)
        finally:
            acct.env.discard(case)
    finally:
        as_account(acct, "touch", str(stop))
        try:
            racer.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(racer.pid, signal.SIGKILL)
            racer.wait()
    for p in (target, secret):
        st = p.lstat()
        assert (st.st_uid, st.st_gid) == (0, 0), p
        assert st.st_mode == before[p.name].st_mode, p
    assert sorted(os.listdir(target)) == ["secret"]
    assert secret.read_text() == "root only\n"
    assert secret.stat().st_mtime_ns == before["secret"].st_mtime_ns


# ----------------------------------------------------------------------------- cache


def test_cache_is_read_only_to_the_account(acct: Account, tmp_path: Path) -> None:
    run = run_case(acct, tmp_path / "out")
    assert run.error is None, run.error
    lib, problem = verify(acct.env, coded_source())
    assert lib is not None, problem
    for p in (acct.env.cache_root, lib.parent, lib, lib.parent / "manifest.json"):
        st = p.lstat()
        assert st.st_uid == 0 and not st.st_mode & 0o022, p
    digest_before = lib.read_bytes()
    attempts = [
        ("sh", "-c", f"echo x >> {lib}"),
        ("sh", "-c", f": > {lib}"),
        ("touch", str(lib.parent / "planted")),
        ("mv", str(lib), str(lib) + ".old"),
        ("ln", "-sf", "/tmp/evil.so", str(lib)),
        ("sh", "-c", f"echo '{{}}' > {lib.parent / 'manifest.json'}"),
        ("mkdir", str(acct.env.cache_root / "planted")),
    ]
    for argv in attempts:
        r = as_account(acct, *argv, check=False)
        assert r.returncode != 0, (argv, r)
    assert lib.read_bytes() == digest_before
    assert verify(acct.env, coded_source())[0] == lib
    # the case links the cached library instead of a copy, and OpenFOAM used it without wmake
    linked = run.dest / "dynamicCode" / "platforms" / acct.env.wm_options / "lib" / lib.name
    assert linked.is_symlink() and os.readlink(linked) == os.path.realpath(lib)
    log = (run.dest / "log.simpleFoam").read_text()
    assert "wmake" not in log and "Creating new library" not in log


@pytest.mark.parametrize("size", ["truncated", "emptied"])
def test_corrupt_cached_library_is_rebuilt(acct: Account, tmp_path: Path, size: str) -> None:
    lib, problem = verify(acct.env, coded_source())
    assert lib is not None, problem
    full = lib.stat().st_size
    with lib.open("r+b") as fh:
        fh.truncate(full // 2 if size == "truncated" else 0)
    run = run_case(acct, tmp_path / "out")
    assert run.error is None, run.error
    assert run.compiled is True
    expected = f"size {full // 2 / 1e6:.1f} MB" if size == "truncated" else "size 0 bytes"
    assert len(run.messages) == 1, run.messages
    assert f"cached library {lib} is corrupt ({expected}" in run.messages[0]
    assert run.messages[0].endswith(": rebuilding")
    # a rebuilt library (its build paths differ, so its bytes may too) that verifies
    assert lib.stat().st_size > 0.9 * full
    assert verify(acct.env, coded_source())[0] == lib
    again = run_case(acct, tmp_path / "again")
    assert again.compiled is False and again.messages == []


# ----------------------------------------------------------------------------- retrieve


def test_retrieve_skips_planted_symlink_and_fifo(acct: Account, tmp_path: Path) -> None:
    env = acct.env
    case = env.new_work_case("retrieve")
    assert case is not None
    try:
        case.mkdir()
        (case / "system").mkdir()
        (case / "system" / "controlDict").write_text("root wrote this\n")
        env.hand_over(case)
        for p in (case, case / "system", case / "system" / "controlDict"):
            st = p.lstat()
            assert (st.st_uid, st.st_gid) == (acct.uid, acct.gid), p
        assert stat.S_IMODE(case.lstat().st_mode) == 0o700
        assert stat.S_IMODE((case / "system" / "controlDict").lstat().st_mode) == 0o600
        as_account(acct, "ln", "-s", "/etc/shadow", str(case / "log.simpleFoam"))
        as_account(acct, "ln", "-s", "/etc", str(case / "etc"))
        as_account(acct, "mkfifo", str(case / "fifo"))
        as_account(acct, "sh", "-c", f"echo written by the account > {case}/result")
        dest = tmp_path / "dest"
        out: dict[str, list[str]] = {}
        worker = threading.Thread(
            target=lambda: out.setdefault("skipped", env.retrieve(case, dest, (65534, 65534)))
        )
        worker.start()
        worker.join(timeout=30)
        assert not worker.is_alive(), "retrieve blocked (on the FIFO?)"
    finally:
        env.discard(case)
    skipped = out["skipped"]
    assert "log.simpleFoam: symlink" in skipped
    assert "etc: symlink" in skipped
    assert "fifo: FIFO" in skipped
    assert sorted(os.listdir(dest)) == ["result", "system"]
    assert (dest / "result").read_text() == "written by the account\n"
    assert (dest / "system" / "controlDict").read_text() == "root wrote this\n"
    for p in (dest, dest / "result", dest / "system", dest / "system" / "controlDict"):
        st = p.lstat()
        assert (st.st_uid, st.st_gid) == (65534, 65534), p


def test_hand_over_refuses_a_tree_the_account_touched(acct: Account) -> None:
    env = acct.env
    case = env.new_work_case("tampered")
    assert case is not None
    try:
        case.mkdir()
        (case / "system").mkdir()
        os.chown(case / "system", acct.uid, acct.gid)  # as if the account had made it
        with pytest.raises(UnsafePath, match="owned by uid"):
            env.hand_over(case)
        assert case.lstat().st_uid == 0  # the top stays root's when the walk fails
    finally:
        env.discard(case)


# ----------------------------------------------------------------------------- folders


def test_untrusted_work_root_or_cache_is_refused(acct: Account) -> None:
    bad = acct.base / "bad"
    bad.mkdir()
    os.chown(bad, acct.uid, acct.gid)
    inner = bad / "runs"
    inner.mkdir()
    os.chmod(inner, 0o711)
    writable = acct.base / "writable"
    writable.mkdir()
    os.chmod(writable, 0o777)
    cases = [
        ("FRICOLL_WORK_ROOT", inner, str(bad)),
        ("FRICOLL_CACHE", inner, str(bad)),
        ("FRICOLL_CACHE", writable, str(writable)),
        ("FRICOLL_WORK_ROOT", acct.home, str(acct.home)),
    ]
    for var, folder, named in cases:
        overrides = {
            "FRICOLL_USER": acct.name,
            "FRICOLL_WORK_ROOT": str(acct.env.work_root),
            "FRICOLL_CACHE": str(acct.env.cache_root),
            "FRICOLL_OPENFOAM_ENV": str(acct.base / "openfoam-env.json"),
            var: str(folder),
        }
        with _environment(overrides), pytest.raises(OpenFOAMNotFound) as info:
            find_openfoam()
        assert named in str(info.value) and "owned by root" in str(info.value), info.value
    shutil.rmtree(bad)
    shutil.rmtree(writable)


def test_clean_stale_work(acct: Account) -> None:
    env = acct.env
    live = env.new_work_case("live")
    dead = env.new_work_case("dead")
    reused = env.new_work_case("reused")
    assert live and dead and reused
    gone = subprocess.Popen(["true"])
    gone.wait()
    for case, pid, start in ((dead, gone.pid, None), (reused, os.getpid(), 1)):
        owner = json.loads((case.parent / "owner.json").read_text())
        owner["pid"] = pid
        owner["start_time"] = start if start is not None else owner["start_time"]
        (case.parent / "owner.json").write_text(json.dumps(owner))
    unowned_old = env.work_root / "old-layout-run"
    unowned_new = env.work_root / "just-created"
    for d in (unowned_old, unowned_new):
        d.mkdir()
    os.utime(unowned_old, (time.time() - 7200, time.time() - 7200))
    removed = set(env.clean_stale_work())
    assert removed == {dead.parent, reused.parent, unowned_old}
    assert live.parent.is_dir() and unowned_new.is_dir()
    env.discard(live)
    shutil.rmtree(unowned_new)


def _killed_run(env: FoamEnvironment, attempt: Path, owner: tuple[int, int] | None) -> Path:
    """A work folder as a killed run leaves it: its case handed to the account, its owner
    process gone; its results' attempt folder ``attempt``."""
    case = env.new_work_case("killed", rescue_to=attempt, rescue_owner=owner)
    assert case is not None
    (case / "0").mkdir(parents=True)
    (case / "log.simpleFoam").write_text("Time = 1\n")
    (case / "0" / "U").write_text("field\n")
    env.hand_over(case)
    gone = subprocess.Popen(["true"])
    gone.wait()
    info = json.loads((case.parent / "owner.json").read_text())
    (case.parent / "owner.json").write_text(json.dumps({**info, "pid": gone.pid}))
    return case


def test_a_killed_runs_case_goes_to_its_results_not_through_a_planted_link(
    acct: Account, tmp_path: Path
) -> None:
    env = acct.env
    user = (acct.uid, acct.gid)  # the results' owner
    out = tmp_path / "out"
    out.mkdir()
    os.chown(out, *user)
    attempt = out / ".attempt-20261223T180000-abcdef"
    attempt.mkdir()
    os.chown(attempt, *user)
    case = _killed_run(env, attempt, user)
    said: list[str] = []
    assert case.parent in env.clean_stale_work(notify=said.append)
    kept = out / "failed" / "20261223T180000-abcdef-killed"
    assert not case.parent.exists() and not attempt.exists()
    assert (kept / "case" / "log.simpleFoam").read_text() == "Time = 1\n"
    assert (kept / "case" / "0" / "U").stat().st_uid == acct.uid
    assert "ended before it finished (SIGKILL" in (kept / "error.txt").read_text()
    assert len(said) == 1 and said[0].endswith(f"kept at {kept}/case"), said
    # the attempt swapped for a link to a root folder: nothing is written through it
    target = tmp_path / "root-only"
    target.mkdir()
    attempt2 = out / ".attempt-20261223T190000-123456"
    case2 = _killed_run(env, attempt2, user)
    attempt2.symlink_to(target)
    assert case2.parent in env.clean_stale_work()
    assert list(target.iterdir()) == [] and not case2.parent.exists()
    # root's results, whose attempt folder another user's (not theirs to fill): refused
    (tmp_path / "root-out").mkdir()
    attempt3 = tmp_path / "root-out" / ".attempt-20261223T200000-654321"
    attempt3.mkdir()
    os.chown(attempt3, acct.uid, acct.gid)
    case3 = _killed_run(env, attempt3, None)
    assert case3.parent in env.clean_stale_work()
    assert list(attempt3.iterdir()) == []
