"""``fricoll bench``: run time against error: refinement series and solver settings.

Every OpenFOAM run is the real command, ``fricoll run SCENE.toml --out DIR --quiet``, started
as a subprocess and timed from outside (interpreter start and exit included); its
``summary.json`` gives the in-process breakdown (``timings_s``). Beside each grid the same
discrete equations are solved in-process (:mod:`fricoll.solvers.direct`: Newton from rest and
from the theory, and the iteration-free flux inversion), and the analytic profile is evaluated,
so that OpenFOAM's cost can be stated as a ratio to that limit.

Errors are given twice: against the theory of eqs (30)-(31), as ``fricoll run`` reports them,
and against the viscous reference (the same local law with the fluid viscosity kept,
:func:`fricoll.solvers.direct.viscous_reference`), whose difference to a discrete solution is the
pure discretisation error. Outputs in ``--out``: ``bench.csv`` (one row per run), ``bench.json``
(machine, observed orders, timing breakdown, overhead ratios, targets, recommendation),
``pareto.png``, ``convergence.png`` and ``runs/`` (per run: scene.toml, summary.json,
profile.csv, log.simpleFoam; the cases themselves only with ``--keep-cases``).

Modules: :mod:`.plan` what to run, :mod:`.measure` running and timing, :mod:`.analyse` orders,
targets and the recommendation, :mod:`.report` bench.csv, :mod:`.figures` the figures,
:mod:`.command` the sub-command. Heavy modules (numpy, scipy, pandas, matplotlib) are imported
inside the functions that use them.
"""

from __future__ import annotations

from fricoll.studies.bench.analyse import (
    ORDER_METRICS,
    analyse,
    analyse_orders,
    observed_orders,
    recommend,
)
from fricoll.studies.bench.command import cmd_bench, register, replot, run_bench
from fricoll.studies.bench.figures import plot_convergence, plot_pareto
from fricoll.studies.bench.measure import (
    BREAKDOWN_KEYS,
    measure_breakdown,
    measure_in_process,
    measure_openfoam,
    run_cli,
    solution_errors,
)
from fricoll.studies.bench.plan import (
    DEFAULT_KEY,
    DEFAULT_OUT,
    FULL_SCENES,
    QUICK_SCENES,
    Bench,
    Variant,
    load_bench_scene,
    plan,
    scene_of,
)
from fricoll.studies.bench.report import CSV_COLUMNS, read_csv, write_csv

__all__ = [
    "BREAKDOWN_KEYS",
    "CSV_COLUMNS",
    "DEFAULT_KEY",
    "DEFAULT_OUT",
    "FULL_SCENES",
    "ORDER_METRICS",
    "QUICK_SCENES",
    "Bench",
    "Variant",
    "analyse",
    "analyse_orders",
    "cmd_bench",
    "load_bench_scene",
    "measure_breakdown",
    "measure_in_process",
    "measure_openfoam",
    "observed_orders",
    "plan",
    "plot_convergence",
    "plot_pareto",
    "read_csv",
    "recommend",
    "register",
    "replot",
    "run_bench",
    "run_cli",
    "scene_of",
    "solution_errors",
    "write_csv",
]
