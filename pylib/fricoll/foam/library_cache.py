"""Compile the coded granular-stress library once per machine and reuse it in every case.

OpenFOAM looks for a coded object's library at
``<case>/dynamicCode/platforms/<WM_OPTIONS>/lib/lib<name>_<sha1>.so`` and loads it without
compiling when it is there; its sha1 covers only the code entries, which fricoll keeps identical
for every scene. The cache holds one library per (code hash, OpenFOAM version, WM_OPTIONS):
``<cache>/<key>/lib<name>_<sha1>.so``. A miss compiles it by running one SIMPLE iteration of a
throw-away copy of the case, under an exclusive file lock so that two runs starting at once
compile once; the library enters the cache by an atomic rename.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from fricoll.base.errors import SolverError
from fricoll.foam.case import CODE_NAME, CodedSource
from fricoll.foam.environment import FoamEnvironment
from fricoll.foam.runner import run_app


def cache_key(env: FoamEnvironment, code: CodedSource) -> str:
    h = hashlib.sha1(f"{code.sha1}|{env.version}|{env.wm_options}".encode()).hexdigest()
    return f"{CODE_NAME}-{env.version}-{h[:16]}"


def lib_dir(case: Path, env: FoamEnvironment) -> Path:
    return case / "dynamicCode" / "platforms" / env.wm_options / "lib"


def cached_library(env: FoamEnvironment, code: CodedSource) -> Path | None:
    d = env.cache_root / cache_key(env, code)
    libs = sorted(d.glob(f"lib{CODE_NAME}_*.so")) if d.is_dir() else []
    return libs[0] if libs else None


@contextmanager
def _locked(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _compile(env: FoamEnvironment, case: Path) -> Path:
    """Compile by one iteration of a copy of ``case``; return the built library."""
    scratch_parent = env.work_root or Path(tempfile.gettempdir())
    scratch = Path(tempfile.mkdtemp(prefix="compile-", dir=scratch_parent))
    try:
        for part in ("system", "constant", "0"):
            shutil.copytree(case / part, scratch / part)
        _one_iteration(scratch / "system" / "controlDict")
        env.hand_over(scratch)
        run_app(env, "blockMesh", scratch)
        run_app(env, "simpleFoam", scratch, log_name="log.compile")
        libs = sorted(lib_dir(scratch, env).glob(f"lib{CODE_NAME}_*.so"))
        if not libs:
            raise SolverError(
                "compilation produced no library",
                ["simpleFoam"],
                scratch,
                scratch / "log.compile",
                (scratch / "log.compile").read_text()[-3000:],
            )
        keep = Path(tempfile.mkdtemp(prefix="lib-", dir=scratch_parent))
        out = keep / libs[0].name
        shutil.copy2(libs[0], out)
        return out
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _one_iteration(control: Path) -> None:
    """Edit a controlDict (with PyFoam) to run one iteration and write nothing."""
    from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

    d = ParsedParameterFile(str(control))
    d["endTime"] = 1
    d["writeInterval"] = 1000
    d["functions"] = {}
    d.writeFile()


def ensure_library(env: FoamEnvironment, code: CodedSource, case: Path) -> bool:
    """Place the compiled library into ``case`` (owned by the solver account); compile it
    first on a cache miss.

    Returns True when this call compiled.
    """
    compiled = False
    lib = cached_library(env, code)
    if lib is None:
        key_dir = env.cache_root / cache_key(env, code)
        with _locked(env.cache_root / f"{cache_key(env, code)}.lock"):
            lib = cached_library(env, code)  # another run may have built it meanwhile
            if lib is None:
                built = _compile(env, case)
                key_dir.mkdir(parents=True, exist_ok=True)
                tmp = key_dir / f".{built.name}.{os.getpid()}.tmp"
                shutil.copy2(built, tmp)
                os.chmod(tmp, 0o755)
                os.replace(tmp, key_dir / built.name)
                shutil.rmtree(built.parent, ignore_errors=True)
                lib = key_dir / built.name
                compiled = True
    dest = lib_dir(case, env)
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(lib, dest / lib.name)
    env.hand_over(case / "dynamicCode")  # OpenFOAM writes there too
    return compiled
