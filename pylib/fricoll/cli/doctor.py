"""``fricoll doctor``: check every file, program and account a run needs; say how to fix it.

Each check is (name, status, detail, fix) with status ``ok``, ``info`` (nothing wrong, e.g. a
library not compiled yet) or ``FAIL``. The exit status is 1 when any check fails. ``--clean``
also removes the work folders that crashed runs left in the solver account's runs folder.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

from fricoll.base.errors import FricollError

SETUP = "run ./scripts/setup.sh (as root) from a fricoll checkout, or scripts/setup-openfoam.sh"
#: OpenFOAM headers the coded source includes (made by setup-openfoam.sh's wmakeLnInclude)
HEADER_DIRS = (
    "src/OpenFOAM/lnInclude",
    "src/finiteVolume/lnInclude",
    "src/meshTools/lnInclude",
    "src/fvOptions/lnInclude",
)
TEMPLATE_FILES = (
    "Allrun",
    "Allclean",
    "0/U",
    "0/p",
    "constant/transportProperties",
    "constant/turbulenceProperties",
    "system/blockMeshDict",
    "system/controlDict",
    "system/fvOptions",
    "system/fvSchemes",
    "system/fvSolution",
    "system/sceneValues",
)
CODE_FILES = ("granularStressLaw.H", "granularStressAddSup.C", "granularStressCorrect.C")
SECTION_FILES = (
    "template/0/U",
    "template/0/p",
    "template/Allrun",
    "template/Allclean",
    "template/system/fvSolution",
    "rectangular/system/blockMeshDict",
    "trapezoidal/system/blockMeshDict",
)
#: the interFoam scenarios' case templates (fricoll.foam.surge, .collapse, .flume)
SURGE_FILES = tuple(
    f"{kind}/{f}"
    for kind in ("uniform", "collapse", "flume")
    for f in (
        "0.orig/U", "0.orig/p_rgh", "0.orig/alpha.suspension", "constant/g", "constant/hRef",
        "constant/transportProperties", "constant/turbulenceProperties", "system/blockMeshDict",
        "system/controlDict", "system/fvSchemes", "system/fvSolution", "system/fvOptions",
        "system/setFieldsDict", "Allrun", "Allclean",
    )
)  # fmt: skip


@dataclass(frozen=True)
class Check:
    name: str
    status: str  #: "ok", "info" or "FAIL"
    detail: str
    fix: str = ""


def _data_checks() -> list[Check]:
    from fricoll.base.resources import data_dir

    out = []
    case_files = [f"template/{f}" for f in TEMPLATE_FILES]
    case_files += [f"granularStress/{f}" for f in CODE_FILES]
    case_files += [f"section/{f}" for f in SECTION_FILES]
    case_files += [f"surge/{f}" for f in SURGE_FILES]
    scenes = ["glass-beads-water.toml", "flume-rough-walls.toml", "surveyed-gully.toml",
              "uniform-free-surface.toml", "column-collapse.toml", "usgs-flume.toml"]  # fmt: skip
    for name, files in (("foamcase", case_files), ("scenes", scenes)):
        try:
            d = data_dir(name)
        except FricollError as exc:
            out.append(Check(f"package data {name}/", "FAIL", str(exc), "reinstall fricoll"))
            continue
        missing = [f for f in files if not (d / f).is_file()]
        out.append(
            Check(
                f"package data {name}/",
                "FAIL" if missing else "ok",
                f"{d}: missing {', '.join(missing)}" if missing else f"{d} ({len(files)} files)",
                "reinstall fricoll (pip install --force-reinstall fricoll)" if missing else "",
            )
        )
    return out


def _foam_checks(clean: bool) -> list[Check]:
    from fricoll.foam.case import coded_source
    from fricoll.foam.environment import find_openfoam
    from fricoll.foam.library_cache import verify

    try:
        env = find_openfoam()
    except FricollError as exc:
        return [Check("OpenFOAM environment", "FAIL", str(exc), SETUP)]
    top = Path(env.env["WM_PROJECT_DIR"])
    out = [Check("OpenFOAM environment", "ok", f"{env.version} ({env.wm_options}) in {top}")]
    # checkMesh, decomposePar, reconstructPar, mpirun: cross-sections (serial and --parallel)
    apps = ["simpleFoam", "blockMesh", "foamToVTK", "foamDictionary", "checkMesh"]
    apps += ["decomposePar", "reconstructPar", "mpirun"]
    apps += ["interFoam", "setFields"]  # the free-surface scenarios
    path = env.env.get("PATH", "")
    missing = [a for a in apps if shutil.which(a, path=path) is None]
    out.append(
        Check(
            "OpenFOAM applications",
            "FAIL" if missing else "ok",
            f"not on OpenFOAM's PATH: {', '.join(missing)}" if missing else ", ".join(apps),
            "apt-get install openfoam (Debian bookworm, v1912)" if missing else "",
        )
    )
    need = [top / "wmake" / "wmake", top / "bin/tools/RunFunctions"]
    need += [top / d for d in HEADER_DIRS]
    missing_paths = [str(p) for p in need if not p.exists()]
    out.append(
        Check(
            "headers and wmake (coded sources)",
            "FAIL" if missing_paths else "ok",
            "missing " + ", ".join(missing_paths) if missing_paths else f"under {top}",
            SETUP if missing_paths else "",
        )
    )
    if env.account is not None:
        out.append(
            Check(
                "solver account",
                "ok",
                f"{env.account} runs OpenFOAM (root may not run coded code); work folders in "
                f"{env.work_root}",
            )
        )
    else:
        out.append(Check("solver account", "ok", f"running as uid {os.geteuid()} (not root)"))
    lib, problem = verify(env, coded_source())
    if lib is not None:
        out.append(Check("compiled library", "ok", f"{lib} (verified size and sha256)"))
    elif problem is None:
        out.append(
            Check("compiled library", "info", "not compiled yet: the first run compiles it (~40 s)")
        )
    else:
        out.append(Check("compiled library", "info", f"{problem}: the next run rebuilds it"))
    kept: list[str] = []
    stale = env.clean_stale_work(notify=kept.append) if clean else []
    out.append(
        Check(
            "work folders",
            "ok",
            f"removed {len(stale)} left by crashed runs" + "".join(f"; {k}" for k in kept)
            if clean
            else "see --clean",
        )
    )
    return out


def doctor(clean: bool = False, as_json: bool = False) -> int:
    checks = _data_checks() + _foam_checks(clean)
    if as_json:
        print(json.dumps([asdict(c) for c in checks], indent=2))
    else:
        width = max(len(c.name) for c in checks)
        for c in checks:
            print(f"{c.status:>4}  {c.name:<{width}}  {c.detail}")
            if c.fix:
                print(f"{'':>4}  {'':<{width}}  fix: {c.fix}")
    return 1 if any(c.status == "FAIL" for c in checks) else 0
