"""Where OpenFOAM is, the environment its applications run with, and who runs them.

``scripts/setup-openfoam.sh`` writes ``/opt/fricoll/openfoam-env.json`` (override with
``FRICOLL_OPENFOAM_ENV``): the variables OpenFOAM's ``etc/bashrc`` would set, so no shell is
sourced per run. OpenFOAM refuses coded objects as root (``dynamicCode::checkSecurity``); when
fricoll runs as root, applications run as the unprivileged account (``FRICOLL_USER``, default
``fricoll``) through ``runuser``, in a work folder that account owns.
"""

from __future__ import annotations

import json
import os
import pwd
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from fricoll.base.errors import OpenFOAMNotFound

DEFAULT_ENV_FILE = Path("/opt/fricoll/openfoam-env.json")
SETUP_HINT = "run scripts/setup-openfoam.sh (as root) or scripts/setup.sh"


@dataclass(frozen=True)
class FoamEnvironment:
    """An OpenFOAM installation usable for coded fvOptions."""

    env: dict[str, str]  #: complete environment for OpenFOAM applications
    version: str  #: e.g. "v1912"
    wm_options: str  #: e.g. "linux64GccDPInt32Opt" (names the dynamicCode platform folder)
    account: str | None  #: user that runs applications, None to run as ourselves
    work_root: Path | None  #: folder owned by ``account`` where cases are run (None: in place)
    cache_root: Path  #: compiled-library cache

    def command(self, argv: list[str]) -> list[str]:
        """``argv`` as run by the solver account (``runuser -u ACCOUNT --``) when needed."""
        if self.account is None:
            return list(argv)
        return ["runuser", "-u", self.account, "--", *argv]

    def hand_over(self, root: Path) -> None:
        """Give ``root`` and everything below it to the solver account (no-op without one).

        The account runs the applications, which write time folders and ``dynamicCode/``.
        """
        if self.account is None:
            return
        pw = pwd.getpwnam(self.account)
        os.chmod(root, 0o755)
        for dirpath, _dirnames, filenames in os.walk(root):
            os.chown(dirpath, pw.pw_uid, pw.pw_gid)
            for f in filenames:
                os.chown(os.path.join(dirpath, f), pw.pw_uid, pw.pw_gid)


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
            home = Path(pwd.getpwnam(account).pw_dir)
        except KeyError:
            raise OpenFOAMNotFound(
                f"running as root, but the unprivileged account {account!r} that must run "
                f"OpenFOAM's coded objects does not exist: {SETUP_HINT}"
            ) from None
        work_root = Path(os.environ.get("FRICOLL_WORK_ROOT", home / "runs"))
        cache_root = Path(os.environ.get("FRICOLL_CACHE", home / "cache"))
    else:
        xdg = os.environ.get("XDG_CACHE_HOME", str(Path.home() / ".cache"))
        cache_root = Path(os.environ.get("FRICOLL_CACHE", Path(xdg) / "fricoll"))
    env.setdefault("HOME", str(work_root.parent) if work_root else str(Path.home()))
    env["FOAM_SIGFPE"] = "true"  # a NaN stops the solver at once instead of spreading
    return FoamEnvironment(
        env=env,
        version=env["WM_PROJECT_VERSION"],
        wm_options=env["WM_OPTIONS"],
        account=account,
        work_root=work_root,
        cache_root=cache_root,
    )
